"""One run, step by step (the co-simulation loop): observe -> decide -> delay -> apply -> step -> record.

At step k (t_k = k dt) every vehicle is read once, every commanded acceleration u_n(t_k) is computed from
that one snapshot (:meth:`Chain.decide`), pushed into its delay line, and the realised acceleration
a_k = sat(u_n(t_k - tau_n)) is applied over [t_k, t_{k+1}) (eq. dyn). The lead follows its prescribed
acceleration without delay or saturation. The engine (SUMO or the array engine) then moves the vehicles.

A run ends early, cleanly, when two vehicles collide (a headway <= 0) or the state stops being finite; the
result then says so in ``status`` and lists the collisions.
"""

from __future__ import annotations

import time as _time
from typing import Any

import numpy as np

from controllers import registry
from sumo_vring import engines
from sumo_vring.model.connectivity import V2X
from sumo_vring.engines import kernel
from sumo_vring.engines.array import ArrayEngine
from sumo_vring.engines.prepare import PreparedRun, prepare_run
from sumo_vring.engines.recorder import Recorder, Sink
from sumo_vring.engines.result import RunResult
from sumo_vring.engines.roads import Road
from sumo_vring.engines.step import Collisions, Engine, StepModel, replayed_vehicles
from sumo_vring.scenario import Scenario


def simulate(scenario: Scenario, engine: str = "sumo", *, gui: bool = False, fcd_file=None,
             api: Any = None, road: Road | None = None, prepared: PreparedRun | None = None,
             record_every: int = 1, sink: Sink | None = None) -> RunResult:
    """Run one scenario on the SUMO engine (default) or the array engine and return its trajectories.

    ``prepared`` is the scenario's :func:`sumo_vring.engines.prepare.prepare_run` (made here if not given);
    ``record_every`` and ``sink`` thin and stream the trajectories (:class:`sumo_vring.engines.recorder.Recorder`)."""
    engine = engines.resolve(engine)
    run = prepared or prepare_run(scenario, road)
    if engine == "sumo":
        from sumo_vring.engines.sumo import SumoEngine
        eng: Engine = SumoEngine(run, api=api, gui=gui, fcd_file=fcd_file)
    else:
        eng = ArrayEngine()
    started = _time.perf_counter()
    eng.start(run.s0, run.v0)
    try:
        result = run_steps(scenario, run.chain, eng, run.v_star, record_every=record_every, sink=sink)
    finally:
        eng.close()
    result.wall_time = _time.perf_counter() - started
    result.road_length, result.net_file, result.engine = run.road.length, str(run.road.net_file), engine
    return result


def run_steps(sc: Scenario, chain: Chain, eng: Engine, v_star: float, *, record_every: int = 1,
              sink: Sink | None = None) -> RunResult:
    """Step a started engine through the scenario (see the module docstring) and collect the result;
    ``record_every`` and ``sink`` as in :func:`simulate`."""
    n, K, dt = chain.n, sc.n_steps, sc.step
    rows = K + 1
    # V2X link models only where a link table or "auto" asks for one: an ideal link is the law itself,
    # exactly as the batch engine computes it
    v2x = V2X(sc, chain, dt) if any(x.link is not None or x.candidates for x in sc.vehicles) else None
    replays = replayed_vehicles(sc, rows)
    model = StepModel(chain, dt, sc.lead.accel_series(rows, dt) if chain.has_lead else None, (n,), v2x, replays)
    rec = Recorder(rows, 1, n, [sc.ids], chain.leader, dt, minima=False, every=record_every, sink=sink)
    if sink is not None and hasattr(sink, "bind_modes"):   # the per-step modes of V2X-linked vehicles
        sink.bind_modes(v2x)
    collisions = Collisions(sc, chain, replays) if sc.collisions == "report" or replays else None
    fast = kernel.single_run(model, sc.energy, model.lead_accel, K, dt, collisions)
    w = np.zeros(n)
    for k in range(rows):
        s, v = eng.read()
        if fast is not None:   # the same step compiled (sumo_vring.engines.kernel, optional numba)
            h, u, a_real, s_next, v_next, w, ended = fast.step(k, s, v)
            rec.record(k, s, v, u, a_real, h, w)
            if ended:          # the recorder's own check says why (and must agree)
                rec.check(k, h[None], s, v, u, s_next, v_next)
                if rec.any_alive:
                    raise RuntimeError(f"step {k}: the compiled loop ended the run, the recorder's check did not")
            if k == K or not (rec.all_alive or rec.any_alive):
                break
            eng.advance(s_next, v_next)
            continue
        with np.errstate(over="ignore", invalid="ignore"):   # an overflow is reported as "unstable"
            h, u, a_real, s_next, v_next = model.step(k, s, v)
        rec.record(k, s, v, u, a_real, h, w)
        rec.check(k, (h if collisions is None else collisions.screen(k, h))[None], s, v, u, s_next, v_next)
        if k == K or not rec.any_alive:
            break
        w = w + sc.energy.step_energy(v, v_next, a_real, dt)
        eng.advance(s_next, v_next)
    summary = rec.finish()
    tr = rec.trajectories(0)
    last = int(rec.last_step[0])
    modes, missing = v2x.results(last + 1, sc.ids) if v2x is not None else ({}, {})
    for x in sc.vehicles:   # an ideal link never misses: the law's own mode throughout
        if x.law is not None and x.law.n_connected and x.id not in missing:
            missing[x.id] = 0.0
            modes[x.id] = np.full(last + 1, registry.name_of(x.law))
    steps = rec.steps if summary is not None else None
    if steps is not None:
        modes = {vid: m[steps] for vid, m in modes.items()}
    status, listed = rec.status[0], rec.collisions[0]
    if collisions is not None and collisions.report:
        listed = collisions.listed
        status = "collision" if listed and status == "ok" else status
    return RunResult(scenario=sc, time=(np.arange(last + 1) if steps is None else steps) * dt, position=tr["s"],
                     speed=tr["v"], accel_cmd=tr["u"], accel=tr["a"], headway=tr["h"], energy=tr["w"],
                     status=status, collisions=listed, v_star=v_star,
                     mode=modes, feedback_missing_s=missing, steps=steps, summary=summary)
