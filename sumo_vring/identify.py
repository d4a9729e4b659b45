"""``python -m sumo_vring.identify``: the parameters of one simulated vehicle that explain its recording.

    python -m sumo_vring.identify SCENARIO --vehicle ID --recording FILE --fit alpha,beta,sigma,power_limit
                                  [--window T0 T1] [--engine batch|sumo] [--time COL] [--speed COL]
                                  [--start T] [--set KEY=VALUE ...] [--progress | --quiet]

SCENARIO (a preset or a TOML file, with ``--set`` overrides as in ``run_scenario.py``) is the study: usually
the recorded neighbours replayed and the vehicle ``ID`` driven by its law. FILE is that vehicle's recording
(columns ``--time``, ``--speed``, defaults ``time`` and ``speed``; ``--start``: its time at the run's t = 0,
default its first row, as ``start`` in a replay table). ``--fit`` names parameters of the vehicle that its
law really uses: its law's numbers (``alpha``, ``beta``, ``gamma``, ``sigma`` or ``tau``, ...; an entry of a
gain list by index, ``betas[0]``, ``beta_b[1]``), its range policy's (``h_st``, ``v_max``, and ``h_go`` or
``kappa`` as its shape uses them) and its body's (``a_min``, ``a_max``, ``power_limit``); the scenario's
values are the starting point, and each stays within its bounds of ``docs/limits.md`` (a delay at least one
step, and at most what the recordings hold for its ``history``: :func:`delay_bound`).

The fit is nonlinear least squares (``scipy.optimize.least_squares``, trust region reflective, bounded):
the residuals are v_sim(t_i) - v_rec(t_i) on the recording's own samples t_i inside ``--window`` (run
time; default: from the vehicle's ``replay.until``, if it has one, to the end of the run), the run
interpolated linearly to them. Delays are continuous: a delay that is not a whole number of steps
interpolates the delay line linearly (:mod:`sumo_vring.model.dynamics`), so the residuals are continuous in it.
Every run of the fit goes on through collisions (``collisions = "report"``), so every sample has a residual.

The Jacobian is by forward differences (relative step 1e-6, backward at an upper bound): with
``--engine batch`` (default) the point and its p shifted copies are one batch of p + 1 runs on the batch
engine's arrays ([runs, vehicles], a delay per run), the scenario and its recordings read once for the whole
fit; ``--engine sumo`` runs SUMO for each of them in turn (the same numbers to 1e-6 m).

Standard errors are those of the linearised model at the optimum: cov = s^2 (J^T J)^-1 with
s^2 = sum r^2 / (m - p) (m samples, p parameters, J the Jacobian of the residuals), valid for independent
speed noise; ``correlation`` is cov_ij / sqrt(cov_ii cov_jj). The command prints one JSON object:
``estimates``, ``standard_errors``, ``correlation`` (by name), ``start`` (the starting values), ``bounds``,
``notes`` (e.g. a delay bounded by the history), ``rms_speed_before`` and ``rms_speed_after`` [m/s],
``samples``, ``evaluations`` (runs), ``batches``, ``wall_time_s``, ``engine``, ``converged`` and the
optimizer's ``message``. Progress goes to stderr, one line per batch, when stderr is a terminal or with
``--progress`` (``--quiet``: never). It writes nothing.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import re
import sys
import time as _time
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from controllers import registry
from controllers.validate import LIMITS
from sumo_vring.model import history as histories
from sumo_vring.core.cli_common import EXIT_OK, OneLineParser, run_command
from sumo_vring.compare import check_start, check_window
from sumo_vring.core.errors import DataError, ScenarioError
from sumo_vring.model.replay import Recording, load_recording
from sumo_vring.scenario import Scenario, apply_override, read_raw

PROG = "python -m sumo_vring.identify"
ENGINES = ("batch", "sumo")
BODY = ("a_min", "a_max", "power_limit")
DELAYS = ("sigma", "tau")
#: residual [m/s] of a sample where the run is not finite, or of every sample for parameters a law refuses
#: (a cross-field bound such as h_go > h_st): far above any speed error, so the fit moves away
PENALTY = 1e3
#: relative step of the finite-difference Jacobian
DIFF_STEP = 1e-6
MAX_EVALUATIONS = 400
_INDEXED = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\[(\d+)\]$")


@dataclass(frozen=True)
class Parameter:
    """One fitted parameter: its name (``betas[1]`` for an entry of a gain list), where it lives (law,
    policy or body), the field and index, start value and bounds."""

    name: str
    where: str        #: "law", "policy" or "body"
    start: float
    lo: float
    hi: float
    field: str = ""   #: the dataclass field (default: name)
    index: int | None = None   #: the entry of a tuple field

    @property
    def key(self) -> str:
        return self.field or self.name


@dataclass(frozen=True)
class Fit:
    """The result of :func:`identify` (see the module docstring for the keys of :meth:`as_json`)."""

    vehicle: str
    parameters: tuple[Parameter, ...]
    estimates: np.ndarray
    standard_errors: np.ndarray
    rms_before: float
    rms_after: float
    samples: int
    evaluations: int
    engine: str
    converged: bool
    message: str
    correlation: np.ndarray | None = None
    batches: int = 0
    wall_time: float = 0.0
    notes: tuple[str, ...] = ()

    def as_json(self) -> dict[str, Any]:
        names = [p.name for p in self.parameters]
        num = lambda x: float(x) if math.isfinite(x) else None
        corr = self.correlation if self.correlation is not None else np.full((len(names),) * 2, np.nan)
        return {"vehicle": self.vehicle, "fit": names,
                "estimates": {n: float(x) for n, x in zip(names, self.estimates)},
                "standard_errors": {n: num(x) for n, x in zip(names, self.standard_errors)},
                "correlation": {a: {b: num(corr[i, j]) for j, b in enumerate(names)} for i, a in enumerate(names)},
                "start": {p.name: p.start for p in self.parameters},
                "bounds": {p.name: [num(p.lo), num(p.hi)] for p in self.parameters}, "notes": list(self.notes),
                "rms_speed_before": self.rms_before, "rms_speed_after": self.rms_after, "samples": self.samples,
                "evaluations": self.evaluations, "batches": self.batches, "wall_time_s": round(self.wall_time, 3),
                "engine": self.engine, "converged": self.converged, "message": self.message}


def _policy_uses(shape: str) -> tuple[str, ...]:
    """The range-policy numbers a shape reads (controllers.policies: idm has no h_go, only idm a kappa)."""
    return ("h_st", "v_max", "kappa") if shape == "idm" else ("h_st", "h_go", "v_max")


def fittable(veh) -> dict[str, tuple[str, str, int | None]]:
    """name -> (where, field, index) of every number the vehicle's law, policy and body really use."""
    law = veh.law
    info = registry.info(law)
    out: dict[str, tuple[str, str, int | None]] = {}
    for n in info.parameters:
        value = getattr(law, n)
        if isinstance(value, bool):
            continue
        if isinstance(value, (int, float)):
            out[n] = ("law", n, None)
        elif isinstance(value, tuple) and all(isinstance(x, (int, float)) for x in value):
            for i in range(len(value)):
                out[f"{n}[{i}]"] = ("law", n, i)
    uses = _policy_uses(law.policy.shape) if hasattr(law, "policy") else ()
    for n in info.policy_keys():
        if n in uses:
            out[n] = ("policy", n, None)
    for n in BODY:
        out[n] = ("body", n, None)
    return out


def fit_parameters(sc: Scenario, vehicle: str, names: Sequence[str]) -> tuple[Parameter, ...]:
    """The fitted parameters of ``vehicle`` with their starting values and bounds; DataError naming a
    parameter that cannot be fitted."""
    veh = sc.vehicles[sc.index(vehicle)]
    law = veh.law
    cls = type(law).__name__
    info = registry.info(law)
    allowed = fittable(veh)
    out = []
    for name in names:
        if name not in allowed:
            hint = ""
            m = _INDEXED.match(name)
            base = m.group(1) if m else name
            if isinstance(getattr(law, base, None), tuple):
                hint = f" ({base} is a list of {len(getattr(law, base))}: name an entry, {base}[0])"
            raise DataError(f"--fit {name!r}: not a number vehicles[{vehicle}] ({info.name}"
                            f"{', shape ' + law.policy.shape if hasattr(law, 'policy') else ''}) uses{hint}: "
                            f"choose from {', '.join(allowed)}")
        where, key, index = allowed[name]
        if where == "law":
            value, bound = getattr(law, key), LIMITS.get(f"{cls}.{key}")
            if index is not None:
                value = value[index]
        elif where == "policy":
            value, bound = getattr(law.policy, key), LIMITS.get(f"RangePolicy.{key}")
        else:
            value, bound = getattr(veh.body, key), LIMITS.get(f"vehicle.{key}")
        if value is None:
            raise DataError(f"--fit {name!r}: vehicles[{vehicle}] has no {name}: give a starting value in the "
                            f"scenario or with --set {vehicle}.{name}=...")
        lo = -math.inf if bound is None or bound.lo is None else bound.lo
        hi = math.inf if bound is None or bound.hi is None else bound.hi
        if index is not None and bound is None:
            lo = 0.0                       # a gain vector's entries: [0, GAIN_MAX] (controllers.validate)
        if bound is not None and bound.lo_open:
            lo = lo + max(1e-9, 1e-6 * abs(hi - lo) if math.isfinite(hi) else 1e-6)
        if name in DELAYS:
            lo = max(lo, sc.step)
        out.append(Parameter(name, where, float(value), lo, hi, key, index))
    if len(set(names)) != len(names):
        raise DataError(f"--fit {','.join(names)}: names a parameter twice")
    return tuple(out)


def delay_bound(sc: Scenario, vehicle: str) -> tuple[float, str]:
    """The largest delay the recordings hold for the vehicle's ``history`` (inf: no limit) and why.

    ``"law"``: every vehicle its law reads must be recorded from (d + 1) steps before its law starts
    (:mod:`sumo_vring.model.history`), so tau <= until - first - dt; ``"recording"``: its recorded acceleration
    must reach until + tau - dt, so tau <= the recording's end - until + dt."""
    i = sc.index(vehicle)
    x = sc.vehicles[i]
    dt = sc.step
    if x.history not in (histories.RECORDING, histories.LAW) or x.replay is None:
        return math.inf, ""
    until = x.replay.replayed_steps(dt, sc.n_steps) * dt if math.isfinite(x.replay.until) else 0.0
    if x.history == histories.LAW:
        from sumo_vring.model.chain import Chain
        chain = Chain(sc, lap_length=1.0) if sc.network.is_ring else Chain(sc)
        reads = [i] + histories.read_by(chain, i)
        first = max(sc.vehicles[j].replay.first for j in reads)
        bound = until - first - dt
        return bound, (f"the delay <= {bound:.4g} s: history = "
                       f"'law' reads the recorded states from (delay + step) before the law starts, and the "
                       f"recordings begin {until - first:.4g} s before it")
    bound = x.replay.duration - until + dt
    return bound, (f"the delay <= {bound:.4g} s: history = 'recording' reads the recorded acceleration up to "
                   f"until + delay - step, and the recording ends {x.replay.duration - until:.4g} s after until")


def _with_values(raw: dict[str, Any], vehicle: str, params: Sequence[Parameter], x: np.ndarray,
                 lists: dict[str, tuple] | None = None) -> dict:
    """The raw scenario with the vehicle's entry set to x; ``lists`` are the law's gain lists (the entries
    not fitted keep their values)."""
    out = copy.deepcopy(raw)
    entry = next(e for e in out["vehicles"] if e.get("id") == vehicle)
    for p, value in zip(params, x):
        if p.index is None:
            entry[p.key] = float(value)
        else:
            current = entry.get(p.key, (lists or {}).get(p.key))
            values = list(current) if isinstance(current, (list, tuple)) else [current]
            values[p.index] = float(value)
            entry[p.key] = values
    out["collisions"] = "report"
    return out


def variant(sc: Scenario, i: int, params: Sequence[Parameter], x: np.ndarray) -> Scenario:
    """The scenario with vehicle i's parameters set to x (the law and the body revalidated by their
    dataclasses; the recordings are the same objects); ValueError where a law refuses the values."""
    veh = sc.vehicles[i]
    law, body, policy = veh.law, veh.body, getattr(veh.law, "policy", None)
    law_kw: dict[str, Any] = {}
    pol_kw: dict[str, Any] = {}
    body_kw: dict[str, Any] = {}
    for p, value in zip(params, x):
        value = float(value)
        if p.where == "law":
            if p.index is None:
                law_kw[p.key] = value
            else:
                entries = list(law_kw.get(p.key, getattr(law, p.key)))
                entries[p.index] = value
                law_kw[p.key] = tuple(entries)
        elif p.where == "policy":
            pol_kw[p.key] = value
        else:
            body_kw[p.key] = value
    if pol_kw:
        law_kw["policy"] = dataclasses.replace(policy, **pol_kw)
    new = dataclasses.replace(veh, law=dataclasses.replace(law, **law_kw) if law_kw else law,
                              body=dataclasses.replace(body, **body_kw) if body_kw else body)
    vehicles = sc.vehicles[:i] + (new,) + sc.vehicles[i + 1:]
    return dataclasses.replace(sc, vehicles=vehicles, collisions="report")


class BatchEvaluator:
    """Speeds of vehicle i at every step for many parameter vectors at once: the scenarios of one fit as
    one batch ([runs, vehicles] arrays, a delay per run), on the :class:`~sumo_vring.engines.step.StepModel` every
    engine steps, with the scenario's recordings read once (:func:`variant` shares them)."""

    def __init__(self, sc: Scenario, i: int, params: Sequence[Parameter]):
        from sumo_vring.engines.roads import resolve_road
        self.sc, self.i, self.params = sc, i, tuple(params)
        self.road = resolve_road(sc)
        self.rows = sc.n_steps + 1
        self.lead = sc.lead.accel_series(self.rows, sc.step) if not sc.network.is_ring and sc.vehicles[0].is_lead \
            else None

    def speeds(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """v_i(t_k) [steps, runs] (NaN where a run is not finite or a law refuses its values) and the
        run times t_k [s]."""
        from sumo_vring.engines.step import StepModel, replayed_vehicles
        from sumo_vring.engines.prepare import prepare_run

        sc, dt = self.sc, self.sc.step
        good, scenarios = [], []
        for r, x in enumerate(X):
            try:
                scenarios.append(variant(sc, self.i, self.params, x))
                good.append(r)
            except ValueError:
                pass
        out = np.full((self.rows, len(X)), np.nan)
        times = np.arange(self.rows) * dt
        if not scenarios:
            return out, times
        inits = [prepare_run(s, self.road) for s in scenarios]
        chain = _FitChain(scenarios, np.array([p.road.length for p in inits]) if sc.network.is_ring else None)
        R, n = len(scenarios), chain.n
        s = np.stack([p.s0 for p in inits])
        v = np.stack([p.v0 for p in inits])
        replays = replayed_vehicles(sc, self.rows, chain.delays)
        model = StepModel(chain, dt, self.lead, (R, n), None, replays)
        col = np.empty((self.rows, R))
        i = self.i
        with np.errstate(all="ignore"):
            for k in range(self.rows):
                col[k] = v[:, i]
                if k == self.rows - 1:
                    break
                _, _, _, s, v = model.step(k, s, v)
                if k % 200 == 0 and not np.isfinite(v[:, i]).any():
                    col[k + 1:] = np.nan
                    break
        out[:, good] = np.where(np.isfinite(col), col, np.nan)
        return out, times


def _fit_chain_class():
    from sumo_vring.engines.batch import BatchChain

    class FitChain(BatchChain):
        """A BatchChain whose runs may differ in the delays (a delay per run and vehicle, [runs, n]) and
        that keeps the single-run chain's virtual headways and chosen speed sources (headway_to,
        speeds_from: the same in every run of a fit)."""

        def __init__(self, scenarios, laps):
            super().__init__(scenarios, laps)
            self.delays = np.array([[x.delay for x in row] for row in self.specs])
            self.has_lead = not self.ring and self.scenario.vehicles[0].is_lead   # a virtual ring has none
            ids = self.scenario.ids
            for i, x in enumerate(self.scenario.vehicles):
                if x.headway_to is not None:
                    self.leader[i] = ids.index(x.headway_to.vehicle)
                    self.wrap[:, i] = x.headway_to.offset
            groups = []
            for g in self.groups:
                if all(_replayed_throughout(self.scenario, int(j)) for j in g.members):
                    continue           # its commands are never used: the recording drives it every step
                n_ahead = g.ahead.shape[0]
                ahead = np.array([self.ahead_of(int(j), n_ahead) for j in g.members], dtype=int).T
                groups.append(dataclasses.replace(g, ahead=ahead.reshape(n_ahead, g.members.size)))
            self.groups = tuple(groups)

    return FitChain


def _replayed_throughout(sc: Scenario, j: int) -> bool:
    rec = sc.vehicles[j].replay
    return rec is not None and rec.replayed_steps(sc.step, sc.n_steps) > sc.n_steps


class _LazyFitChain:
    cls = None

    def __call__(self, scenarios, laps):
        if self.cls is None:
            self.cls = _fit_chain_class()
        return self.cls(scenarios, laps)


_FitChain = _LazyFitChain()


def batchable(sc: Scenario) -> bool:
    """Whether a fit's runs can share one batch: not with V2X link models (per-run message streams)."""
    return not any(getattr(x, "link", None) is not None or x.candidates for x in sc.vehicles)


def _simulator(engine: str) -> Callable[[Scenario, Any], Any]:
    from sumo_vring.engines.single import simulate
    from sumo_vring.engines.prepare import prepare_run

    def run(sc: Scenario, road):
        return simulate(sc, "sumo" if engine == "sumo" else "array", prepared=prepare_run(sc, road))
    return run


def _steps(x: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Forward-difference steps h_i = DIFF_STEP max(1, |x_i|), backward where x_i + h_i passes its bound."""
    h = DIFF_STEP * np.maximum(1.0, np.abs(x))
    return np.where(x + h > hi, -h, h)


def identify(raw: dict[str, Any], base_dir, vehicle: str, names: Sequence[str], rec: Recording,
             window: tuple[float, float] | None = None, engine: str = "batch",
             progress: Callable[[str], None] | None = None) -> Fit:
    """Fit ``names`` of ``vehicle`` in the raw scenario to the recording (see the module docstring);
    ``progress(line)`` is told about every batch of runs."""
    from scipy.optimize import least_squares

    from sumo_vring.engines.roads import resolve_road

    started = _time.perf_counter()
    if engine not in ENGINES:
        raise DataError(f"--engine {engine!r}: must be one of {', '.join(ENGINES)}")
    raw = copy.deepcopy(raw)
    raw["collisions"] = "report"
    sc = Scenario.from_dict(copy.deepcopy(raw), base_dir=base_dir)
    if vehicle not in sc.ids:
        raise DataError(f"--vehicle {vehicle!r}: not in the scenario (vehicles: {', '.join(sc.ids)})")
    veh = sc.vehicles[sc.index(vehicle)]
    if veh.law is None:
        raise DataError(f"--vehicle {vehicle!r}: the lead follows a prescribed motion: no parameters to fit")
    if veh.replay is not None and veh.replay.replayed_steps(sc.step, sc.n_steps) > sc.n_steps:
        raise DataError(f"--vehicle {vehicle!r}: is replayed for the whole run: set its replay.until to let its "
                        f"law drive it")
    params = list(fit_parameters(sc, vehicle, names))
    if not any(e.get("id") == vehicle for e in raw.get("vehicles", [])):
        raise DataError(f"--vehicle {vehicle!r}: a member of a count group or a composition: give it its own "
                        f"[[vehicles]] entry to fit it alone")
    notes = []
    bound, why = delay_bound(sc, vehicle)
    for k, p in enumerate(params):
        if p.name in DELAYS and bound < p.hi:
            if bound < p.lo:
                raise DataError(f"--fit {p.name}: {why}: below the smallest delay {p.lo:g} s (a later replay.start)")
            params[k] = dataclasses.replace(p, hi=bound)
            notes.append(f"{p.name} bounded by the history: {why}")
    params = tuple(params)
    replayed_until = 0.0 if veh.replay is None else min(veh.replay.until, sc.duration)
    lo, hi = (replayed_until, sc.duration) if window is None else (window[0], min(window[1], sc.duration))
    keep = (rec.time >= lo - 1e-9) & (rec.time <= hi + 1e-9)
    t, v_rec = rec.time[keep], rec.speed[keep]
    if t.size <= len(params):
        raise DataError(f"--window: {t.size} sample(s) of the recording inside the run: need more than the "
                        f"{len(params)} parameter(s)")
    j = sc.index(vehicle)
    lo_b, hi_b = np.array([p.lo for p in params]), np.array([p.hi for p in params])
    x0 = np.clip(np.array([p.start for p in params]), lo_b, hi_b)
    count, batches = [0], [0]

    def residual_of(times: np.ndarray, speed: np.ndarray) -> np.ndarray:
        v = np.interp(t, times, speed) if times.size > 1 else np.full(t.size, np.nan)
        if times[-1] < t[-1] - 1e-9:   # the run ended early (unstable): no residual after its end
            v = np.where(t <= times[-1], v, np.nan)
        return np.nan_to_num(v - v_rec, nan=PENALTY, posinf=PENALTY, neginf=-PENALTY)

    if engine == "batch" and batchable(sc):
        evaluator = BatchEvaluator(sc, j, params)

        def run_points(X: np.ndarray) -> np.ndarray:
            V, times = evaluator.speeds(X)
            return np.stack([residual_of(times, V[:, r]) for r in range(X.shape[0])])
    else:
        road = resolve_road(sc)
        run = _simulator(engine)
        lists = {p.key: tuple(getattr(veh.law, p.key)) for p in params if p.index is not None}

        def run_points(X: np.ndarray) -> np.ndarray:
            out = []
            for x in X:
                try:
                    s = Scenario.from_dict(_with_values(raw, vehicle, params, x, lists), base_dir=base_dir)
                except ScenarioError:
                    out.append(np.full(t.size, PENALTY))
                    continue
                r = run(s, road)
                out.append(residual_of(r.time, r.speed[:, j]))
            return np.stack(out)

    rms = lambda r: float(np.sqrt(np.mean(np.square(r))))
    cache: dict[str, Any] = {}

    def evaluate(x: np.ndarray) -> None:
        """r(x) and the forward-difference Jacobian at x, from one batch of p + 1 runs."""
        h = _steps(x, hi_b)
        X = np.vstack([x, x + np.diag(h)])
        R = run_points(X)
        count[0] += X.shape[0]
        batches[0] += 1
        cache.update(x=x.copy(), r=R[0], jac=((R[1:] - R[0]) / h[:, None]).T)
        if progress is not None:
            values = ", ".join(f"{p.name}={value:.6g}" for p, value in zip(params, x))
            progress(f"identify: batch {batches[0]} ({X.shape[0]} runs): rms_speed {rms(R[0]):.4g} m/s at "
                     f"{values} ({_time.perf_counter() - started:.1f} s)")

    def fun(x: np.ndarray) -> np.ndarray:
        if "x" not in cache or not np.array_equal(cache["x"], x):
            evaluate(x)
        return cache["r"]

    def jac(x: np.ndarray) -> np.ndarray:
        if "x" not in cache or not np.array_equal(cache["x"], x):
            evaluate(x)
        return cache["jac"]

    r0 = fun(x0).copy()
    # steps scaled by the starting values (a gain of 0 by 0.1 of its unit): a Jacobian-based scale chases
    # the steepest parameter into local minima
    scale = np.maximum(np.abs(x0), 0.1)
    res = least_squares(fun, x0, jac=jac, bounds=(lo_b, hi_b), method="trf", x_scale=scale,
                        max_nfev=MAX_EVALUATIONS)
    m, p = t.size, len(params)
    jac_opt = jac(res.x)
    fun_opt = fun(res.x)
    s2 = float(np.sum(fun_opt ** 2)) / max(m - p, 1)
    with np.errstate(all="ignore"):
        cov = s2 * np.linalg.pinv(jac_opt.T @ jac_opt)
        se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
        corr = cov / np.outer(se, se)
    singular = np.linalg.matrix_rank(jac_opt) < p
    if singular:
        se = np.where(np.abs(np.diag(jac_opt.T @ jac_opt)) > 0, se, np.inf)
    return Fit(vehicle, params, res.x, se, rms(r0), rms(fun_opt), int(m), count[0], engine, bool(res.success),
               str(res.message) + ("; the recording does not determine every parameter" if singular else ""),
               correlation=np.clip(corr, -1.0, 1.0), batches=batches[0], wall_time=_time.perf_counter() - started,
               notes=tuple(notes))


# ----------------------------------------------------------------------------------------------------------
def parser() -> OneLineParser:
    p = OneLineParser(prog=PROG, description="Fit parameters of one vehicle to its recording.")
    p.add_argument("scenario", metavar="SCENARIO", help="preset name or TOML file")
    p.add_argument("--vehicle", required=True, metavar="ID", help="the simulated vehicle to fit")
    p.add_argument("--recording", required=True, metavar="FILE", help="CSV recording of that vehicle")
    p.add_argument("--fit", required=True, metavar="NAMES", help="comma-separated parameters, e.g. alpha,beta,sigma")
    p.add_argument("--window", type=float, nargs=2, default=None, metavar=("T0", "T1"),
                   help="fit only T0 <= t <= T1, in run time [s] (default: the whole run)")
    p.add_argument("--engine", default="batch", metavar="ENGINE", help="batch (numpy, default) or sumo")
    p.add_argument("--time", default="time", metavar="COL", help="time column [s] (default: time)")
    p.add_argument("--speed", default=None, metavar="COL", help="speed column [m/s] (default: speed)")
    p.add_argument("--start", type=float, default=None, metavar="T",
                   help="the recording's time at the run's t = 0 [s] (default: its first row)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario parameter (starting values too), as in run_scenario.py")
    p.add_argument("--progress", dest="progress", action="store_true", default=None,
                   help="a progress line per batch on stderr (default: when stderr is a terminal)")
    p.add_argument("--quiet", dest="progress", action="store_false", help="no progress lines")
    return p


def _body(args) -> int:
    if args.engine not in ENGINES:
        raise DataError(f"--engine {args.engine!r}: must be one of {', '.join(ENGINES)}")
    names = [n.strip() for n in args.fit.split(",")]
    if not all(names):
        raise DataError(f"--fit {args.fit!r}: must be comma-separated parameter names, e.g. alpha,beta,sigma")
    window = check_window(args.window)
    check_start(args.start)
    raw, base = read_raw(args.scenario)
    for item in args.overrides:
        apply_override(raw, item)
    rec = load_recording(args.recording, "--recording", time=args.time, speed=args.speed, start=args.start,
                         label=lambda key: f"--{key}")
    show = sys.stderr.isatty() if args.progress is None else args.progress
    say = (lambda line: print(line, file=sys.stderr, flush=True)) if show else None
    fit = identify(raw, base, args.vehicle, names, rec, window, args.engine, progress=say)
    print(json.dumps(fit.as_json(), allow_nan=False))
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    return run_command(PROG, lambda: _body(args))


if __name__ == "__main__":
    sys.exit(main())
