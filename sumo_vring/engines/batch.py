"""The batch engine: many runs of one scenario structure at once, every array of shape [runs, vehicles].

It is the loop of :mod:`sumo_vring.engines.step` (observe -> decide -> delay -> apply -> step -> record) with a run
axis in front: every step is the same :class:`~sumo_vring.engines.step.StepModel` (the laws from ``controllers/``,
called once per law class and step with arrays of all runs and members, the delay lines, saturation, lead
profile and ballistic update), with the same :class:`~sumo_vring.model.energy.EnergyModel` and the initial
state of :meth:`Chain.initial_state <sumo_vring.model.chain.Chain.initial_state>`. Every operation is elementwise
over runs, so a run's numbers do not depend on which other runs share its batch: they equal the
single-run array engine's bit for bit, and SUMO's to its 1e-12 m.

Per-run parameters. Runs batch together when they have the same *structure*: step and duration, road kind,
and, vehicle by vehicle, the law class, its non-numeric fields (range-policy shape, CC reference), the
length of its gain vectors and its delay tau_n (delay lines are indexed per vehicle). Numeric parameters
may differ between runs: a law is rebuilt with each differing field as an array [runs, members] (or
[runs, 1]) that broadcasts against h[:, members]; fields equal in every run stay the original scalar.

Different chain lengths on a straight road: vehicles only read the vehicles ahead and the connected ones,
so vehicles appended behind the tail change nobody's motion. A run with fewer vehicles is padded with
"ghost" copies of its last vehicle, placed behind it at equilibrium; ghosts are left out of every result
(energy, minima, collisions). The Fig. 6 savings study (N = 1..20) is thus one batch, not twenty.
Connected vehicles may sit at different indices in different runs (per-run gather).
"""

from __future__ import annotations

import dataclasses
import time as _time
import warnings
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from sumo_vring.model.chain import Chain, LawGroup
from sumo_vring.model.stacking import signature, stack_params, stack_value
from sumo_vring.engines import kernel
from sumo_vring.engines.adapter import collision_record
from sumo_vring.engines.result import RunResult
from sumo_vring.engines.step import StepModel
from sumo_vring.engines.single import simulate as simulate_one
from sumo_vring.engines.prepare import one_by_one_reason, prepare_run
from sumo_vring.engines.recorder import Recorder
from sumo_vring.engines.roads import Road
from sumo_vring.scenario import Scenario
from sumo_vring.scenario.views import scenario_view

ENGINE = "batch"


# ----------------------------------------------------------------------------------------------------------
# structure and parameter stacking
_LAW_KEYS: dict[Any, Any] = {}


def _vehicle_key(veh) -> Any:
    if veh.law is None:
        return ("lead",)
    try:   # laws are frozen dataclasses: the 651 runs of a map share a few keys, worked out once each
        return _LAW_KEYS[veh.law]
    except TypeError:        # an unhashable field: no cache
        return _law_key(veh.law)
    except KeyError:
        if len(_LAW_KEYS) > 100_000:
            _LAW_KEYS.clear()
        key = _LAW_KEYS[veh.law] = _law_key(veh.law)
        return key


def _law_key(law) -> Any:
    return (signature(law), float(law.delay), law.n_ahead, law.n_connected)


def structure_key(scenario: Scenario) -> tuple:
    """Runs with equal keys can share one batch (see the module docstring).

    On a straight road trailing vehicles of one kind collapse to one entry: a shorter run is padded.
    """
    keys = [_vehicle_key(v) for v in scenario.vehicles]
    if not scenario.network.is_ring:
        while len(keys) > 1 and keys[-1] == keys[-2]:
            keys.pop()
    return (scenario.step, scenario.n_steps, scenario.network.is_ring, tuple(keys))


def plan_batches(scenarios: Sequence[Scenario]) -> list[list[int]]:
    """Indices of the scenarios grouped into batches of one structure, in order of first appearance."""
    groups: dict[tuple, list[int]] = {}
    for i, sc in enumerate(scenarios):
        groups.setdefault(structure_key(sc), []).append(i)
    return list(groups.values())


# ----------------------------------------------------------------------------------------------------------
class BatchChain(Chain):
    """A :class:`Chain` over runs: lengths, bounds and laps are [runs, n]; laws are stacked per law class.

    :meth:`Chain.headways` is inherited unchanged; :meth:`decide` calls each group's law once per step with
    arrays [runs, members], gathering connected vehicles per run where their index differs between runs.
    """

    def __init__(self, scenarios: Sequence[Scenario], laps: np.ndarray | None):
        template = max(scenarios, key=lambda sc: len(sc.vehicles))
        self.scenario = template
        self.scenarios = tuple(scenarios)
        self.runs = len(scenarios)
        self.n = len(template.vehicles)
        self.ring = template.network.is_ring
        self.has_lead = not self.ring
        self.lap = 0.0
        # vehicle j of run r; ghosts (j >= the run's count) copy the run's last vehicle
        self.n_real = np.array([len(sc.vehicles) for sc in scenarios])
        self.specs = [[sc.vehicles[min(j, len(sc.vehicles) - 1)] for j in range(self.n)] for sc in scenarios]
        self.real = np.arange(self.n)[None, :] < self.n_real[:, None]
        lead_template = template.vehicles
        self.controlled = np.array([v.law is not None for v in lead_template])
        self.delays = np.array([v.delay for v in lead_template])
        self.lengths = stack_value([[v.body.length for v in row] for row in self.specs])
        self.a_min = stack_value([[v.body.a_min for v in row] for row in self.specs])
        self.a_max = stack_value([[v.body.a_max for v in row] for row in self.specs])
        self.lengths = np.broadcast_to(np.asarray(self.lengths, dtype=float), (self.runs, self.n))
        self.leader = (np.arange(self.n) - 1) % self.n
        self.wrap = np.zeros((self.runs, self.n))
        if self.ring:
            self.wrap[:, 0] = laps
        self.groups = self._stack_groups()
        self.init_vehicle_model(self.specs, [sc.energy for sc in scenarios])   # power limit, resistance, history

    def _stack_groups(self) -> tuple[LawGroup, ...]:
        by_key: dict[Any, list[int]] = {}
        for j, veh in enumerate(self.specs[0]):
            if veh.law is not None:
                by_key.setdefault(_vehicle_key(veh), []).append(j)
        groups = []
        for members in by_key.values():
            m = np.array(members)
            law = stack_params([[row[j].law for j in members] for row in self.specs])
            n_ahead, n_behind = self.specs[0][members[0]].law.n_ahead, self.specs[0][members[0]].law.n_connected
            ahead = np.array([(m - k) % self.n for k in range(1, n_ahead + 1)]).reshape(n_ahead, m.size)
            # behind[b, r, j]: index in run r of member j's b-th connected vehicle
            behind = np.zeros((n_behind, self.runs, m.size), dtype=int)
            for r, sc in enumerate(self.scenarios):
                ids = sc.ids
                for col, j in enumerate(members):
                    for b, cid in enumerate(self.specs[r][j].connected):
                        behind[b, r, col] = ids.index(cid)
            rows = tuple(row[0] if np.all(row == row[:1]) else row for row in behind)
            groups.append(LawGroup(law, m, ahead, rows))
        return tuple(groups)

    def neighbours(self, v: np.ndarray, g: LawGroup) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """As :meth:`Chain.neighbours`, gathering per run where a connected vehicle's index differs."""
        va = [v[:, row] for row in g.ahead]
        vb = [v[:, row] if row.ndim == 1 else np.take_along_axis(v, row, axis=1) for row in g.behind]
        return va, vb


# ----------------------------------------------------------------------------------------------------------
@dataclass
class BatchResult:
    """Per-run outcome of one batch; arrays [runs, n] in chain order (NaN beyond a run's vehicle count)."""

    scenarios: tuple[Scenario, ...]
    energy: np.ndarray          #: w_n at the last recorded step [J/kg]
    min_speed: np.ndarray       #: min_k v_n(t_k) [m/s]
    min_headway: np.ndarray     #: min_k h_n(t_k) [m] (NaN for the lead of a straight road)
    status: list[str]           #: "ok", "collision" or "unstable" per run
    last_step: np.ndarray       #: index of the last recorded step per run
    collisions: list[list[dict[str, Any]]]
    v_star: np.ndarray          #: equilibrium speed per run [m/s]
    road_length: np.ndarray     #: road or lap length per run [m]
    net_file: list[str]
    wall_time: float = 0.0
    trajectories: dict[str, np.ndarray] | None = field(default=None, repr=False)  #: [steps, runs, n]

    def __len__(self) -> int:
        return len(self.scenarios)

    def run(self, i: int) -> RunResult:
        """Run i as a :class:`RunResult` (needs ``record=True``)."""
        if self.trajectories is None:
            raise ValueError("BatchResult.run: the batch was simulated with record=False")
        sc = self.scenarios[i]
        n, last = len(sc.vehicles), int(self.last_step[i])
        tr = {k: a[: last + 1, i, :n].copy() for k, a in self.trajectories.items()}
        return RunResult(scenario=sc, time=np.arange(last + 1) * sc.step, position=tr["s"], speed=tr["v"],
                         accel_cmd=tr["u"], accel=tr["a"], headway=tr["h"], energy=tr["w"],
                         status=self.status[i], collisions=self.collisions[i], v_star=float(self.v_star[i]),
                         road_length=float(self.road_length[i]), net_file=self.net_file[i], engine=ENGINE,
                         wall_time=self.wall_time / len(self))


_ROADS: dict[Any, Road] = {}


def _initial(sc: Scenario) -> tuple[np.ndarray, np.ndarray, float, Road]:
    """The state the SUMO loop starts from, with the same checks (:func:`sumo_vring.engines.prepare.prepare_run`);
    roads are resolved once per distinct network."""
    key = (sc.network, sc.vehicles, sc.v_star)
    run = prepare_run(sc, _ROADS.get(key))
    _ROADS[key] = run.road
    return run.s0, run.v0, run.v_star, run.road


def unsupported(scenario: Scenario) -> str:
    """Why a scenario cannot share a vectorised batch ("" if it can): V2X link models (per-run message
    streams) and replayed vehicles. Such runs go one by one through the single-run array engine of
    :mod:`sumo_vring.engines.step`, which implements them exactly as the SUMO loop does."""
    for veh in scenario.vehicles:
        if getattr(veh, "link", None) is not None:
            return f"vehicles[{veh.id}].link: V2X link models run one by one"
        if getattr(veh, "replay", None) is not None:
            return f"vehicles[{veh.id}].replay: replayed vehicles run one by one"
    return one_by_one_reason(scenario)   # headway_to, speeds_from, collisions = "report"


def _one_by_one(scenarios: tuple[Scenario, ...], record: bool) -> BatchResult:
    """The BatchResult of runs simulated separately by the single-run array engine (NaN-padded)."""
    started = _time.perf_counter()
    runs = [simulate_one(sc, engine="array") for sc in scenarios]
    R, n = len(runs), max(len(sc.vehicles) for sc in scenarios)
    rows = max(r.time.size for r in runs)

    def per_run(values) -> np.ndarray:
        out = np.full((R, n), np.nan)
        for i, x in enumerate(values):
            out[i, : x.size] = x
        return out

    with warnings.catch_warnings():   # the lead's all-NaN headway column
        warnings.simplefilter("ignore", RuntimeWarning)
        result = BatchResult(
            scenarios=scenarios, energy=per_run([r.energy[-1] for r in runs]),
            min_speed=per_run([np.nanmin(r.speed, axis=0) for r in runs]),
            min_headway=per_run([np.nanmin(r.headway, axis=0) if r.headway.size else r.headway for r in runs]),
            status=[r.status for r in runs], last_step=np.array([r.time.size - 1 for r in runs]),
            collisions=[r.collisions for r in runs], v_star=np.array([r.v_star for r in runs]),
            road_length=np.array([r.road_length for r in runs]), net_file=[r.net_file for r in runs])
    if record:
        result.trajectories = {}
        for key, attr in (("s", "position"), ("v", "speed"), ("u", "accel_cmd"), ("a", "accel"),
                          ("h", "headway"), ("w", "energy")):
            arr = np.full((rows, R, n), np.nan)
            for i, r in enumerate(runs):
                x = getattr(r, attr)
                arr[: x.shape[0], i, : x.shape[1]] = x
            result.trajectories[key] = arr
    result.wall_time = _time.perf_counter() - started
    return result


def simulate_batch(scenarios: Sequence[Scenario], *, record: bool = False) -> BatchResult:
    """Simulate scenarios of one structure (see :func:`structure_key`) together.

    ``record=True`` keeps every trajectory ([steps, runs, n] per quantity, for :meth:`BatchResult.run`);
    otherwise only the per-run summaries are kept, in O(runs x n) memory.
    """
    scenarios = tuple(scenarios)
    if not scenarios:
        raise ValueError("simulate_batch: needs at least one scenario")
    if any(unsupported(sc) for sc in scenarios):
        return _one_by_one(scenarios, record)
    keys = {structure_key(sc) for sc in scenarios}
    if len(keys) > 1:
        raise ValueError("simulate_batch: scenarios of different structure: group them with plan_batches")
    started = _time.perf_counter()
    placed: dict[Any, tuple] = {}      # scenarios alike but for gains the placement never reads: placed once
    inits = [placed[key] if key in placed else placed.setdefault(key, _initial(sc))
             for sc, key in ((sc, scenario_view(sc)) for sc in scenarios)]
    ring = scenarios[0].network.is_ring
    laps = np.array([road.length for *_, road in inits]) if ring else None
    chain = BatchChain(scenarios, laps)
    R, n = chain.runs, chain.n
    s = np.zeros((R, n))
    v = np.zeros((R, n))
    for r, (s0, v0, v_star, _) in enumerate(inits):
        k = s0.size
        s[r, :k], v[r, :k] = s0, v0
        if k < n:  # ghosts behind the tail at the tail law's equilibrium
            last = scenarios[r].vehicles[-1]
            spacing = float(last.law.equilibrium_headway(v_star)) + last.body.length
            s[r, k:] = s0[-1] - spacing * np.arange(1, n - k + 1)
            v[r, k:] = v_star
    result = _run(scenarios, chain, s, v, record)
    result.v_star = np.array([x[2] for x in inits])
    result.road_length = np.array([x[3].length for x in inits])
    result.net_file = [str(x[3].net_file) for x in inits]
    result.wall_time = _time.perf_counter() - started
    return result


def simulate(scenario: Scenario) -> RunResult:
    """One scenario on the batch engine, as :func:`sumo_vring.engines.single.simulate` returns it."""
    if unsupported(scenario):
            return simulate_one(scenario, engine="array")
    return simulate_batch([scenario], record=True).run(0)


def _lead_series(scenarios: Sequence[Scenario], rows: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Prescribed lead accelerations: each distinct profile once, [rows, profiles], and each run's column."""
    column: dict[Any, int] = {}
    profiles = []
    for sc in scenarios:
        if sc.lead not in column:
            column[sc.lead] = len(profiles)
            profiles.append(sc.lead.accel_series(rows, dt))
    return np.stack(profiles, axis=1), np.array([column[sc.lead] for sc in scenarios], dtype=np.int64)


def _run(scenarios: tuple[Scenario, ...], chain: BatchChain, s: np.ndarray, v: np.ndarray,
         record: bool) -> BatchResult:
    sc0 = scenarios[0]
    R, n, K, dt = chain.runs, chain.n, sc0.n_steps, sc0.step
    rows = K + 1
    lead_a = lead = None
    if chain.has_lead:   # [rows, runs] for the numpy loop: a view where the runs share one profile
        lead = profiles, column = _lead_series(scenarios, rows, dt)
        lead_a = np.broadcast_to(profiles, (rows, R)) if profiles.shape[1] == 1 else profiles[:, column]
    energy = stack_params([[sc.energy] for sc in scenarios])
    model = StepModel(chain, dt, lead_a, (R, n))
    plan = kernel.plan(model, energy, R)
    if plan is not None:   # the same loop compiled (sumo_vring.engines.kernel)
        return _run_compiled(scenarios, chain, model, plan, energy, s, v, lead, record)
    rec = Recorder(rows, R, n, [sc.ids for sc in scenarios], chain.leader, dt,
                   real=None if chain.real.all() else chain.real, record=record)
    w = np.zeros((R, n))
    with np.errstate(all="ignore"):  # ghosts and finished runs may run off; nothing reads them
        for k in range(rows):
            h, u, a_real, s_next, v_next = model.step(k, s, v)
            rec.record(k, s, v, u, a_real, h, w)
            rec.check(k, h, s, v, u, s_next, v_next)
            if k == K or not rec.any_alive:
                break
            dw = energy.step_energy(v, v_next, a_real, dt)
            if rec.all_alive:
                w = w + dw
                s, v = s_next, v_next
            else:
                live = rec.alive[:, None]
                w = np.where(live, w + dw, w)
                s, v = np.where(live, s_next, s), np.where(live, v_next, v)
    mask = chain.real
    nan = np.nan
    result = BatchResult(scenarios=scenarios, energy=np.where(mask, w, nan), min_speed=np.where(mask, rec.min_v, nan),
                         min_headway=np.where(mask, rec.min_h, nan), status=rec.status, last_step=rec.last_step,
                         collisions=rec.collisions, v_star=np.zeros(R), road_length=np.zeros(R), net_file=[""] * R,
                         trajectories=rec.out)
    if chain.has_lead:
        result.min_headway[:, 0] = nan
    return result


def _run_compiled(scenarios, chain: BatchChain, model: StepModel, plan, energy, s, v, lead,
                  record: bool) -> BatchResult:
    """:func:`_run` through the compiled loop: the same numbers (tests/test_perf_equivalence.py); ``lead``:
    the lead's (profiles, each run's column) of :func:`_lead_series`, or None."""
    sc0 = scenarios[0]
    R, K, dt = chain.runs, sc0.n_steps, sc0.step
    real = None if chain.real.all() else chain.real
    lead_a, column = (None, None) if lead is None else lead
    w, min_v, min_h, code, last, h_end, out = kernel.run(plan, model, energy, s, v, lead_a, real, K, dt, record,
                                                         column)
    status = [("ok", "collision", "unstable")[c] for c in code]
    collisions: list[list[dict[str, Any]]] = [[] for _ in range(R)]
    bad = (h_end <= 0.0) & chain.real
    for r in np.flatnonzero(code == kernel.COLLISION):
        ids = scenarios[r].ids
        collisions[r] = [collision_record(int(last[r]), dt, ids[i], ids[chain.leader[i]], h_end[r, i])
                         for i in np.flatnonzero(bad[r])]
    mask, nan = chain.real, np.nan
    trajectories = None if out is None else dict(zip(("s", "v", "u", "a", "h", "w"), out))
    result = BatchResult(scenarios=scenarios, energy=np.where(mask, w, nan), min_speed=np.where(mask, min_v, nan),
                         min_headway=np.where(mask, min_h, nan), status=status, last_step=np.asarray(last),
                         collisions=collisions, v_star=np.zeros(R), road_length=np.zeros(R), net_file=[""] * R,
                         trajectories=trajectories)
    if chain.has_lead:
        result.min_headway[:, 0] = nan
    return result
