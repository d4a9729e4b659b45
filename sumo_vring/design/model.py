"""What the design starts from: the scenario's human drivers (their ``[[types]]`` laws, or an ``identify`` fit),
the speeds at which the scenario runs, and the share of CAVs (how many humans follow each CAV)."""

from __future__ import annotations

import dataclasses
import json
import math
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from sumo_vring.core.errors import DesignError, ScenarioError

#: the quantile levels of the recorded human speeds the design linearises at (each stands for 10 % of them)
SPEED_QUANTILES = tuple(round(0.05 + 0.1 * k, 2) for k in range(10))
#: speeds closer than this to 0 or to the human's v_max are moved inside (the linearisation needs 0 < v < v_max)
SPEED_EDGE = 0.5
#: at most this many --speeds values
SPEEDS_MAX = 50
HUMAN_ROLES = ("HV", "CHV")


@dataclass(frozen=True)
class Human:
    """One human vType of the scenario and the law it is linearised with."""

    vtype: str
    law: Any
    source: str           #: where the law comes from ("[[types]] law ovm", "identify fit FIT.json")

    @property
    def v_max(self) -> float:
        policy = getattr(self.law, "policy", None)
        return float(policy.v_max) if policy is not None else float(getattr(self.law, "v0"))

    def headway(self, v):
        """The human's equilibrium headway h_H(v) [m]."""
        return np.asarray(self.law.equilibrium_headway(np.asarray(v, dtype=float)), dtype=float)


def load(scenario: str, overrides: Sequence[str] = ()):
    """The open scenario (DesignError naming it: closed scenarios have no [[types]])."""
    from sumo_vring.scenario.open import load_open
    from sumo_vring.scenario.reader import read_scenario
    try:
        kind = read_scenario(scenario, want="open")[2]
    except ScenarioError as exc:
        raise DesignError(f"scenario: {exc}") from None
    if kind != "open":
        raise DesignError(f"scenario {scenario!r} is a closed (chain/ring) scenario: the design reads the human "
                          f"model of an open scenario's [[types]] (a TOML file with a [sumo] table)")
    try:
        return load_open(scenario, list(overrides))
    except ScenarioError as exc:
        raise DesignError(f"scenario {Path(scenario).name}: {exc}") from None


def read_fit(path: str) -> dict[str, float]:
    """The ``estimates`` of a JSON object ``python -m sumo_vring.identify`` printed (saved to a file)."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise DesignError(f"--human-fit {path!r}: cannot be read: {exc.strerror or exc}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DesignError(f"--human-fit {path!r}: not the JSON identify prints: {exc}") from None
    est = data.get("estimates") if isinstance(data, dict) else None
    if not isinstance(est, dict) or not est or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in est.values()):
        raise DesignError(f"--human-fit {path!r}: needs 'estimates', an object of finite numbers (identify's output)")
    return {str(k): float(v) for k, v in est.items()}


def _with_fit(law, fit: Mapping[str, float], where: str):
    """The law with the fitted numbers set: its own fields, its range policy's (h_st, h_go, v_max); the body's
    (a_min, a_max, power_limit) do not enter the linearisation and are left out."""
    fields = {f.name for f in dataclasses.fields(law)}
    policy = getattr(law, "policy", None)
    pfields = {f.name for f in dataclasses.fields(policy)} if policy is not None else set()
    own = {k: v for k, v in fit.items() if k in fields and k != "policy"}
    pol = {k: v for k, v in fit.items() if k in pfields and k not in fields}
    unknown = [k for k in fit if k not in own and k not in pol and k not in ("a_min", "a_max", "power_limit")]
    if unknown:
        raise DesignError(f"--human-fit: {unknown[0]!r} is not a parameter of {where}'s law "
                          f"{type(law).__name__} (fit its own parameters)")
    try:
        if pol:
            own["policy"] = dataclasses.replace(policy, **pol)
        return dataclasses.replace(law, **own)
    except (TypeError, ValueError) as exc:
        raise DesignError(f"--human-fit: {exc}") from None


def humans(sc, fit: Mapping[str, float] | None = None, fit_name: str = "") -> tuple[Human, ...]:
    """The human vTypes of the scenario (role HV / CHV) with their laws (DesignError if one is SUMO's own)."""
    out = []
    for t in sc.types:
        if t.role not in HUMAN_ROLES:
            continue
        if t.law is None:
            raise DesignError(f"types[{t.label}].law = {t.law_name!r}: the design linearises the humans' law, and "
                              f"SUMO's own car following has none here: give the humans a law (ovm, idm) or "
                              f"fit one to a recording (python -m sumo_vring.identify, then --human-fit)")
        law, source = t.law, f"[[types]] law {t.law_name}"
        if fit:
            law, source = _with_fit(law, fit, f"types[{t.label}]"), f"identify fit {fit_name}"
        out.append(Human(t.label, law, source))
    if not out:
        raise DesignError("scenario: no [[types]] entry with role = 'HV' or 'CHV': the design needs the humans' model")
    return tuple(out)


def parse_speeds(text: str, v_max: float) -> tuple[float, ...]:
    """``--speeds``: a list ``V1,V2,...`` or a range ``LO:HI:STEP`` [m/s], each in (0, v_max)."""
    flag = f"--speeds {text}"
    try:
        if ":" in text:
            lo, hi, step = (float(x) for x in text.split(":"))
            if not all(math.isfinite(x) for x in (lo, hi, step)) or step <= 0 or hi < lo:
                raise ValueError
            stop = hi + 1e-9 * max(1.0, hi)
            # np.arange makes ceil((stop - lo) / step) values: counted before any is made (inf: too many)
            values = list(np.arange(lo, stop, step)) if (stop - lo) / step <= SPEEDS_MAX else None
        else:
            values = [float(x) for x in text.split(",")]
    except ValueError:
        raise DesignError(f"{flag}: must be V1,V2,... or LO:HI:STEP (LO <= HI, STEP > 0) in m/s") from None
    if not values or len(values) > SPEEDS_MAX:           # None: a range of too many
        raise DesignError(f"{flag}: give 1 to {SPEEDS_MAX} speeds")
    for v in values:
        if not math.isfinite(v) or not 0.0 < v < v_max:
            raise DesignError(f"{flag}: {v:g} is outside (0, {v_max:g}) m/s (the humans' v_max)")
    if len(set(values)) != len(values):                   # as the sweep's and the study's axes refuse it
        raise DesignError(f"{flag}: {next(v for v in values if values.count(v) > 1):g} is given twice: give "
                          f"each speed once")
    return tuple(sorted(float(v) for v in values))


def probe_speeds(sc, duration: float, v_max: float) -> tuple[tuple[float, ...], str]:
    """The speeds the scenario runs at: the humans' recorded speeds of one run of the scenario at 0 % CAVs
    (``roles.cav = 0``, the first ``duration`` seconds, SUMO's own seed), at the quantile levels
    :data:`SPEED_QUANTILES`; each moved into [SPEED_EDGE, v_max - SPEED_EDGE]."""
    from sumo_vring.open.command import sumo_command
    from sumo_vring.open.loop import OpenLoop
    probe = dataclasses.replace(sc, duration=float(duration),
                                roles=None if sc.roles is None else dataclasses.replace(sc.roles, cav=0.0))
    with tempfile.TemporaryDirectory(prefix="sumo-vring-design-") as tmp:
        res = OpenLoop(probe, record=True).run(sumo_command(probe, Path(tmp)))
    rows = res.rows
    if not rows or rows["time"].size == 0:
        raise DesignError(f"scenario {sc.name}: no human vehicle drove in {duration:g} s: give a longer --probe, "
                          f"or --speeds")
    human = np.isin(rows["role"].astype(str), HUMAN_ROLES)
    speeds = rows["speed"][human].astype(float)
    if speeds.size == 0:
        raise DesignError(f"scenario {sc.name}: no human vehicle drove in {duration:g} s: give a longer --probe, "
                          f"or --speeds")
    q = np.quantile(speeds, SPEED_QUANTILES)
    q = np.clip(q, SPEED_EDGE, v_max - SPEED_EDGE)
    how = (f"the humans' speeds of a {duration:g} s run at 0 % CAVs ({speeds.size} samples), quantiles "
           f"{SPEED_QUANTILES[0]:g}..{SPEED_QUANTILES[-1]:g}")
    return tuple(float(round(x, 3)) for x in q), how


def followers(penetration: float) -> int:
    """M = round((1 - p) / p): the humans behind each CAV when CAVs are spread evenly at share p."""
    return max(1, int(round((1.0 - penetration) / penetration)))
