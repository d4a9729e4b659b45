"""The co-simulation loop: observe -> decide -> delay -> apply -> step -> record.

At step k (t_k = k dt) every vehicle is read once, every commanded acceleration u_n(t_k) is computed from
that one snapshot (:meth:`Chain.decide`), pushed into its delay line, and the realised acceleration
a_k = sat(u_n(t_k - tau_n)) is applied over [t_k, t_{k+1}) (eq. dyn). The lead follows its prescribed
acceleration without delay or saturation. The engine (SUMO or the array engine) then moves the vehicles.

A run ends early, cleanly, when two vehicles collide (a headway <= 0) or the state stops being finite; the
result then says so in ``status`` and lists the collisions.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from controllers import registry
from sumo_vring import engines
from sumo_vring.chain import Chain
from sumo_vring.connectivity import V2X
from sumo_vring.dynamics import DelayLine, ballistic_step, saturate
from sumo_vring.engines.array import ArrayEngine
from sumo_vring.prepare import PreparedRun, prepare_run
from sumo_vring.recorder import Recorder
from sumo_vring.roads import Road
from sumo_vring.scenario import Scenario

#: the engines of sweeps (sumo_vring.sweep): SUMO, or the multi-run batch engine; single runs: engines.ENGINES
ENGINES = ("sumo", "batch")


class Engine(Protocol):
    """What run_steps needs of an engine: start it, read the snapshot, move it by one step, close it."""

    def start(self, s0: np.ndarray, v0: np.ndarray) -> None: ...
    def read(self) -> tuple[np.ndarray, np.ndarray]: ...
    def advance(self, s_next: np.ndarray, v_next: np.ndarray) -> None: ...
    def close(self) -> None: ...


@dataclass
class RunResult:
    """Trajectories of one run, arrays [steps, vehicles] in chain order (lead first)."""

    scenario: Scenario
    time: np.ndarray
    position: np.ndarray     #: rear-bumper coordinate s [m]
    speed: np.ndarray        #: v [m/s]
    accel_cmd: np.ndarray    #: u(t_k) [m/s^2] (the lead: its prescribed acceleration)
    accel: np.ndarray        #: realised sat(u(t_k - tau)) over [t_k, t_k+1) [m/s^2]
    headway: np.ndarray      #: h [m] (NaN for the lead of a straight road)
    energy: np.ndarray       #: w(t_k) [J/kg], eq. (energy_consumption)
    status: str = "ok"       #: "ok", "collision" or "unstable"
    collisions: list[dict[str, Any]] = field(default_factory=list)
    v_star: float = 0.0
    road_length: float = 0.0
    net_file: str = ""
    engine: str = "sumo"
    wall_time: float = 0.0
    #: per vehicle whose law reads vehicles behind: its mode at each step, e.g. "atc" (every V2X term live),
    #: "acc" (fallback: none live), "partial" (some) -- see sumo_vring.connectivity
    mode: dict[str, np.ndarray] = field(default_factory=dict)
    #: per such vehicle: the time during which at least one of its V2X terms was missing [s]
    feedback_missing_s: dict[str, float] = field(default_factory=dict)

    @property
    def ids(self) -> tuple[str, ...]:
        return self.scenario.ids

    @property
    def roles(self) -> tuple[str, ...]:
        return tuple(v.role for v in self.scenario.vehicles)


def simulate(scenario: Scenario, engine: str = "sumo", *, gui: bool = False, fcd_file=None,
             api: Any = None, road: Road | None = None, prepared: PreparedRun | None = None) -> RunResult:
    """Run one scenario on the SUMO engine (default) or the array engine and return its trajectories.

    ``prepared`` is the scenario's :func:`sumo_vring.prepare.prepare_run` (made here if not given)."""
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
        result = run_steps(scenario, run.chain, eng, run.v_star)
    finally:
        eng.close()
    result.wall_time = _time.perf_counter() - started
    result.road_length, result.net_file, result.engine = run.road.length, str(run.road.net_file), engine
    return result


class StepModel:
    """The model of one step, shared by every loop: snapshot (s, v) at t_k -> what moves the vehicles.

    headways -> commanded accelerations u(t_k) (through the V2X links, if any) -> delay lines ->
    a_k = sat(u(t_k - tau)) -> the prescribed lead and replayed vehicles -> eq. (dyn) over one step.
    Works on arrays of shape ``batch + (n,)``; ``lead_accel`` is [steps] or [steps, runs].
    """

    def __init__(self, chain: Chain, dt: float, lead_accel: np.ndarray | None, shape: tuple[int, ...],
                 v2x: V2X | None = None, replays: tuple[tuple[int, np.ndarray], ...] = ()):
        self.chain, self.dt, self.lead_accel, self.v2x, self.replays = chain, dt, lead_accel, v2x, replays
        self.delay = DelayLine(np.where(chain.controlled, chain.delays, dt), dt, shape)
        self.stateful = chain.stateful
        self.states: list | None = None

    def step(self, k: int, s: np.ndarray, v: np.ndarray):
        """(h, u, a_realised, s_next, v_next) of step k."""
        chain = self.chain
        h = chain.headways(s)
        if self.v2x is not None:
            if k == 0:
                self.v2x.start(s, v)
            self.v2x.observe(k, s, v)
        if self.stateful and k == 0:
            self.states = chain.init_states(h, v, self.dt)
        u = chain.decide(h, v, links=self.v2x, states=self.states)
        if self.stateful:
            self.states = chain.update_states(self.states, h, v, u, self.dt)
        self.delay.push(u)
        a = saturate(self.delay.delayed(), chain.a_min, chain.a_max)
        if self.lead_accel is not None:
            u[..., 0] = a[..., 0] = self.lead_accel[k]
        for i, v_rec in self.replays:   # follow the recording exactly: v_{k+1} = v_rec(t_{k+1})
            u[..., i] = a[..., i] = (v_rec[k + 1] - v[..., i]) / self.dt
        s_next, v_next, a_real = ballistic_step(s, v, a, self.dt)
        return h, u, a_real, s_next, v_next


def run_steps(sc: Scenario, chain: Chain, eng: Engine, v_star: float) -> RunResult:
    """Step a started engine through the scenario (see the module docstring) and collect the result."""
    n, K, dt = chain.n, sc.n_steps, sc.step
    rows = K + 1
    # V2X link models only where a link table or "auto" asks for one: an ideal link is the law itself,
    # exactly as the batch engine computes it
    v2x = V2X(sc, chain, dt) if any(x.link is not None or x.candidates for x in sc.vehicles) else None
    replays = tuple((i, x.replay.speed_series(rows + 1, dt)) for i, x in enumerate(sc.vehicles)
                    if x.replay is not None)
    model = StepModel(chain, dt, sc.lead.accel_series(rows, dt) if chain.has_lead else None, (n,), v2x, replays)
    rec = Recorder(rows, 1, n, [sc.ids], chain.leader, dt, minima=False)
    w = np.zeros(n)
    for k in range(rows):
        s, v = eng.read()
        with np.errstate(over="ignore", invalid="ignore"):   # an overflow is reported as "unstable"
            h, u, a_real, s_next, v_next = model.step(k, s, v)
        rec.record(k, s, v, u, a_real, h, w)
        rec.check(k, h[None], s, v, u, s_next, v_next)
        if k == K or not rec.any_alive:
            break
        w = w + sc.energy.step_energy(v, v_next, a_real, dt)
        eng.advance(s_next, v_next)
    tr = rec.trajectories(0)
    last = int(rec.last_step[0])
    modes, missing = v2x.results(last + 1, sc.ids) if v2x is not None else ({}, {})
    for x in sc.vehicles:   # an ideal link never misses: the law's own mode throughout
        if x.law is not None and x.law.n_connected and x.id not in missing:
            missing[x.id] = 0.0
            modes[x.id] = np.full(last + 1, registry.name_of(x.law))
    return RunResult(scenario=sc, time=np.arange(last + 1) * dt, position=tr["s"], speed=tr["v"],
                     accel_cmd=tr["u"], accel=tr["a"], headway=tr["h"], energy=tr["w"],
                     status=rec.status[0], collisions=rec.collisions[0], v_star=v_star,
                     mode=modes, feedback_missing_s=missing)
