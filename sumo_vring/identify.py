"""``python -m sumo_vring.identify``: the parameters of one simulated vehicle that explain its recording.

    python -m sumo_vring.identify SCENARIO --vehicle ID --recording FILE --fit alpha,beta,sigma,power_limit
                                  [--window T0 T1] [--engine batch|sumo] [--time COL] [--speed COL]
                                  [--start T] [--set KEY=VALUE ...]

SCENARIO (a preset or a TOML file, with ``--set`` overrides as in ``run_scenario.py``) is the study: usually
the recorded neighbours replayed and the vehicle ``ID`` driven by its law. FILE is that vehicle's recording
(columns ``--time``, ``--speed``, defaults ``time`` and ``speed``; ``--start``: its time at the run's t = 0,
default its first row, as ``start`` in a replay table). ``--fit`` names parameters of the vehicle: its law's
numbers (``alpha``, ``beta``, ``beta_b``, ``gamma``, ``sigma`` or ``tau``, ...), its range policy's (``h_st``,
``h_go``, ``v_max``) and its body's (``a_min``, ``a_max``, ``power_limit``); the scenario's values are the
starting point, and each stays within its bounds of ``docs/limits.md`` (a delay at least one step).

The fit is nonlinear least squares (``scipy.optimize.least_squares``, trust region reflective, bounded):
the residuals are v_sim(t_i) - v_rec(t_i) on the recording's own samples t_i inside ``--window`` (run
time; default: from the vehicle's ``replay.until``, if it has one, to the end of the run), the run
interpolated linearly to them. Delays are continuous: a delay that
is not a whole number of steps interpolates the delay line linearly (:mod:`sumo_vring.dynamics`), so the
residuals are continuous in it. Every run of the fit goes on through collisions (``collisions =
"report"``), so every sample has a residual.

Standard errors are those of the linearised model at the optimum: cov = s^2 (J^T J)^-1 with
s^2 = sum r^2 / (m - p) (m samples, p parameters, J the Jacobian of the residuals), valid for independent
speed noise. The command prints one JSON object: ``estimates`` and ``standard_errors`` (by name),
``start`` (the starting values), ``rms_speed_before`` and ``rms_speed_after`` [m/s], ``samples``,
``evaluations`` (runs), ``engine``, ``converged`` and the optimizer's ``message``. It writes nothing.

``--engine batch`` (default) runs the numpy engine (a scenario with replayed vehicles runs one by one, bit
for bit the batch engine's numbers), ``--engine sumo`` runs SUMO for every evaluation (slower, the same
numbers to 1e-6 m).
"""

from __future__ import annotations

import copy
import json
import math
import sys
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from controllers import registry
from controllers.validate import LIMITS
from sumo_vring.cli_common import EXIT_OK, OneLineParser, run_command
from sumo_vring.compare import check_start, check_window
from sumo_vring.errors import DataError, ScenarioError
from sumo_vring.replay import Recording, load_recording
from sumo_vring.scenario import Scenario, apply_override, read_raw

PROG = "python -m sumo_vring.identify"
ENGINES = ("batch", "sumo")
BODY = ("a_min", "a_max", "power_limit")
#: residual [m/s] of a sample where the run is not finite, or of every sample for parameters the scenario
#: refuses (a cross-field bound such as h_go > h_st): far above any speed error, so the fit moves away
PENALTY = 1e3
#: relative step of the finite-difference Jacobian
DIFF_STEP = 1e-6
MAX_EVALUATIONS = 400


@dataclass(frozen=True)
class Parameter:
    """One fitted parameter: its name, where it lives (law, policy or body), start value and bounds."""

    name: str
    where: str        #: "law", "policy" or "body"
    start: float
    lo: float
    hi: float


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

    def as_json(self) -> dict[str, Any]:
        names = [p.name for p in self.parameters]
        num = lambda x: float(x) if math.isfinite(x) else None
        return {"vehicle": self.vehicle, "fit": names,
                "estimates": {n: float(x) for n, x in zip(names, self.estimates)},
                "standard_errors": {n: num(x) for n, x in zip(names, self.standard_errors)},
                "start": {p.name: p.start for p in self.parameters},
                "rms_speed_before": self.rms_before, "rms_speed_after": self.rms_after, "samples": self.samples,
                "evaluations": self.evaluations, "engine": self.engine, "converged": self.converged,
                "message": self.message}


def fit_parameters(sc: Scenario, vehicle: str, names: Sequence[str]) -> tuple[Parameter, ...]:
    """The fitted parameters of ``vehicle`` with their starting values and bounds; DataError naming a
    parameter that cannot be fitted."""
    veh = sc.vehicles[sc.index(vehicle)]
    law = veh.law
    cls = type(law).__name__
    info = registry.info(law)
    own = [n for n in info.parameters if isinstance(getattr(law, n), (int, float)) and not isinstance(getattr(law, n), bool)]
    policy = [n for n in info.policy_keys() if n != "shape"]
    allowed = own + policy + list(BODY)
    out = []
    for name in names:
        if name not in allowed:
            raise DataError(f"--fit {name!r}: not a numeric parameter of vehicles[{vehicle}] ({info.name}): "
                            f"choose from {', '.join(allowed)}")
        if name in own:
            where, value, bound = "law", getattr(law, name), LIMITS.get(f"{cls}.{name}")
        elif name in policy:
            where, value, bound = "policy", getattr(law.policy, name), LIMITS.get(f"RangePolicy.{name}")
        else:
            where, value, bound = "body", getattr(veh.body, name), LIMITS.get(f"vehicle.{name}")
        if value is None:
            raise DataError(f"--fit {name!r}: vehicles[{vehicle}] has no {name}: give a starting value in the "
                            f"scenario or with --set {vehicle}.{name}=...")
        lo = -math.inf if bound is None or bound.lo is None else bound.lo
        hi = math.inf if bound is None or bound.hi is None else bound.hi
        if bound is not None and bound.lo_open:
            lo = lo + max(1e-9, 1e-6 * abs(hi - lo) if math.isfinite(hi) else 1e-6)
        if name in ("sigma", "tau"):
            lo = max(lo, sc.step)
        out.append(Parameter(name, where, float(value), lo, hi))
    if len(set(names)) != len(names):
        raise DataError(f"--fit {','.join(names)}: names a parameter twice")
    return tuple(out)


def _with_values(raw: dict[str, Any], vehicle: str, params: Sequence[Parameter], x: np.ndarray) -> dict:
    out = copy.deepcopy(raw)
    entry = next(e for e in out["vehicles"] if e.get("id") == vehicle)
    for p, value in zip(params, x):
        entry[p.name] = float(value)
    out["collisions"] = "report"
    return out


def _simulator(engine: str) -> Callable[[Scenario, Any], Any]:
    from sumo_vring.loop import simulate
    from sumo_vring.prepare import prepare_run

    def run(sc: Scenario, road):
        return simulate(sc, "sumo" if engine == "sumo" else "array", prepared=prepare_run(sc, road))
    return run


def identify(raw: dict[str, Any], base_dir, vehicle: str, names: Sequence[str], rec: Recording,
             window: tuple[float, float] | None = None, engine: str = "batch") -> Fit:
    """Fit ``names`` of ``vehicle`` in the raw scenario to the recording (see the module docstring)."""
    from scipy.optimize import least_squares

    from sumo_vring.roads import resolve_road

    if engine not in ENGINES:
        raise DataError(f"--engine {engine!r}: must be one of {', '.join(ENGINES)}")
    raw = copy.deepcopy(raw)
    sc = Scenario.from_dict(copy.deepcopy(raw), base_dir=base_dir)
    if vehicle not in sc.ids:
        raise DataError(f"--vehicle {vehicle!r}: not in the scenario (vehicles: {', '.join(sc.ids)})")
    veh = sc.vehicles[sc.index(vehicle)]
    if veh.law is None:
        raise DataError(f"--vehicle {vehicle!r}: the lead follows a prescribed motion: no parameters to fit")
    if veh.replay is not None and veh.replay.replayed_steps(sc.step, sc.n_steps) > sc.n_steps:
        raise DataError(f"--vehicle {vehicle!r}: is replayed for the whole run: set its replay.until to let its "
                        f"law drive it")
    params = fit_parameters(sc, vehicle, names)
    if not any(e.get("id") == vehicle for e in raw.get("vehicles", [])):
        raise DataError(f"--vehicle {vehicle!r}: a member of a count group or a composition: give it its own "
                        f"[[vehicles]] entry to fit it alone")
    replayed_until = 0.0 if veh.replay is None else min(veh.replay.until, sc.duration)
    lo, hi = (replayed_until, sc.duration) if window is None else (window[0], min(window[1], sc.duration))
    keep = (rec.time >= lo - 1e-9) & (rec.time <= hi + 1e-9)
    t, v_rec = rec.time[keep], rec.speed[keep]
    if t.size <= len(params):
        raise DataError(f"--window: {t.size} sample(s) of the recording inside the run: need more than the "
                        f"{len(params)} parameter(s)")
    road = resolve_road(sc)
    run = _simulator(engine)
    j = sc.index(vehicle)
    count = [0]

    def residuals(x: np.ndarray) -> np.ndarray:
        count[0] += 1
        try:
            s = Scenario.from_dict(_with_values(raw, vehicle, params, x), base_dir=base_dir)
        except ScenarioError:
            return np.full(t.size, PENALTY)
        r = run(s, road)
        v = np.interp(t, r.time, r.speed[:, j]) if r.time.size > 1 else np.full(t.size, np.nan)
        if r.time[-1] < t[-1] - 1e-9:   # the run ended early (unstable): no residual after its end
            v = np.where(t <= r.time[-1], v, np.nan)
        return np.nan_to_num(v - v_rec, nan=PENALTY, posinf=PENALTY, neginf=-PENALTY)

    x0 = np.array([p.start for p in params])
    lo_b, hi_b = np.array([p.lo for p in params]), np.array([p.hi for p in params])
    x0 = np.clip(x0, lo_b, hi_b)
    r0 = residuals(x0)
    # steps scaled by the starting values (a gain of 0 by 0.1 of its unit): a Jacobian-based scale chases
    # the steepest parameter into local minima
    scale = np.maximum(np.abs(x0), 0.1)
    res = least_squares(residuals, x0, bounds=(lo_b, hi_b), method="trf", x_scale=scale, diff_step=DIFF_STEP,
                        max_nfev=MAX_EVALUATIONS)
    m, p = t.size, len(params)
    jac = np.asarray(res.jac, dtype=float)
    s2 = float(np.sum(res.fun ** 2)) / max(m - p, 1)
    with np.errstate(all="ignore"):
        cov = s2 * np.linalg.pinv(jac.T @ jac)
        se = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    singular = np.linalg.matrix_rank(jac) < p
    if singular:
        se = np.where(np.abs(np.diag(jac.T @ jac)) > 0, se, np.inf)
    rms = lambda r: float(np.sqrt(np.mean(np.square(r))))
    return Fit(vehicle, params, res.x, se, rms(r0), rms(res.fun), int(m), count[0], engine, bool(res.success),
               str(res.message) + ("; the recording does not determine every parameter" if singular else ""))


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
    fit = identify(raw, base, args.vehicle, names, rec, window, args.engine)
    print(json.dumps(fit.as_json(), allow_nan=False))
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    return run_command(PROG, lambda: _body(args))


if __name__ == "__main__":
    sys.exit(main())
