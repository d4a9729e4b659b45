"""Bridge to :mod:`sumo_vring.scenario` (imported lazily): a scenario's vehicles as a chain, or as chart
parameters (ego = first AV/CAV, N = vehicles behind it, kappa from the policy slope at v*)."""

from __future__ import annotations

import dataclasses
from typing import Mapping

from sumo_vring.analysis.chain import LinearChain
from sumo_vring.analysis.errors import AnalysisError
from sumo_vring.analysis.linearise import linearise
from sumo_vring.analysis.params import ChainParams

HUMAN_ROLES = ("HV", "CHV")
EGO_ROLES = ("AV", "CAV")
#: chart parameter -> (roles it applies to, field of the law); kappa / kappa_h replace the gradient V'(h*)
OVERRIDE_FIELDS: dict[str, tuple[tuple[str, ...], str]] = {
    "alpha": (EGO_ROLES, "alpha"), "beta": (EGO_ROLES, "beta"), "beta_b": (EGO_ROLES, "beta_b"),
    "sigma": (EGO_ROLES, "sigma"), "kappa": (EGO_ROLES, "kappa"), "gamma": (EGO_ROLES, "gamma"),
    "alpha_h": (HUMAN_ROLES, "alpha"), "beta_h": (HUMAN_ROLES, "beta"), "tau": (HUMAN_ROLES, "tau"),
    "kappa_h": (HUMAN_ROLES, "kappa"),
}


def load(path: str):
    try:
        from sumo_vring.scenario import load_scenario
    except ImportError as exc:  # the scenario module is another engineer's; report clearly
        raise AnalysisError(f"--scenario: sumo_vring.scenario is not available ({exc})") from None
    try:
        return load_scenario(path)
    except ValueError as exc:
        raise AnalysisError(f"--scenario {path}: {exc}") from None


def _override_law(v, changes: dict[str, float]):
    """The vehicle's law with its gains / delay replaced (dataclasses.replace, so the law validates them)."""
    law = v.law
    kw = {}
    for name, value in changes.items():
        if name == "beta_b" and not hasattr(law, "beta_b") and len(getattr(law, "betas_behind", ())) == 1:
            kw["betas_behind"] = (value,)     # TC with one connected vehicle
        elif name == "gamma" and not getattr(law, "ACCEL_FEEDBACK", False):   # (PISaturation's gamma is a width)
            raise AnalysisError(f"--scenario: vehicle {v.id!r} ({type(law).__name__}) has no acceleration "
                                f"feedback gamma")
        elif dataclasses.is_dataclass(law) and name in {f.name for f in dataclasses.fields(law)}:
            kw[name] = value
        else:
            raise AnalysisError(f"--scenario: vehicle {v.id!r} ({type(law).__name__}) has no parameter {name!r}")
    try:
        return dataclasses.replace(law, **kw)
    except ValueError as exc:
        raise AnalysisError(f"--scenario: vehicle {v.id!r}: {exc}") from None


def _link(v, v_star: float, overrides: Mapping[str, float]):
    """Linearised link of one vehicle; chart parameters in ``overrides`` replace the law's own values.

    kappa (kappa_h) replaces the range-policy gradient V'(h*): c_h = alpha kappa, eq. (ACC_matrices) /
    (HV_matrices); only laws with a headway gain alpha have one.
    """
    mine = {OVERRIDE_FIELDS[k][1]: float(x) for k, x in overrides.items() if v.role in OVERRIDE_FIELDS[k][0]}
    kappa = mine.pop("kappa", None)
    law = _override_law(v, mine) if mine else v.law
    link = linearise(law, v_star)
    if kappa is not None:
        if not hasattr(law, "alpha"):
            raise AnalysisError(f"--scenario: vehicle {v.id!r} ({type(law).__name__}) has no range-policy "
                                f"gradient to override (no headway gain alpha)")
        link = dataclasses.replace(link, c_h=float(law.alpha) * kappa)
    return link


def scenario_chain(sc, overrides: Mapping[str, float] | None = None) -> LinearChain:
    """Followers of the lead (straight road) or all vehicles (ring, no lead), linearised at v*.

    ``overrides``: chart parameters (names of :class:`ChainParams`) applied to every automated vehicle
    (alpha, beta, beta_b, sigma, kappa, gamma) or every human driver (alpha_h, beta_h, tau, kappa_h) of the
    scenario.
    """
    overrides = dict(overrides or {})
    for k in overrides:
        if k not in OVERRIDE_FIELDS:
            raise AnalysisError(f"--scenario: unknown parameter {k!r}; allowed: {', '.join(OVERRIDE_FIELDS)}")
    vehicles = [v for v in sc.vehicles if v.role != "lead"]
    ring = getattr(getattr(sc, "network", None), "kind", "straight") == "ring"
    if not ring and (not sc.vehicles or sc.vehicles[0].role != "lead"):
        raise AnalysisError("--scenario: a straight-road scenario needs the lead as its first vehicle")
    ids = [v.id for v in vehicles]
    behind = []
    for v in vehicles:
        try:
            behind.append(tuple(ids.index(c) for c in v.connected))
        except ValueError:
            raise AnalysisError(f"--scenario: vehicle {v.id!r} connects to unknown ids {v.connected}") from None
    for k in overrides:
        if not any(v.role in OVERRIDE_FIELDS[k][0] for v in vehicles):
            raise AnalysisError(f"--scenario: {k!r} applies to {'/'.join(OVERRIDE_FIELDS[k][0])} vehicles; "
                                f"the scenario has none")
    links = tuple(_link(v, float(sc.v_star), overrides) for v in vehicles)
    return LinearChain(links, tuple(behind), ring)


def scenario_params(sc) -> tuple[str, ChainParams, int]:
    """(controller, params, N) of the chart generated by a lead + ego + humans scenario."""
    vehicles = [v for v in sc.vehicles if v.role != "lead"]
    egos = [i for i, v in enumerate(vehicles) if v.role in ("AV", "CAV")]
    humans = [v.law for v in vehicles if v.role in ("HV", "CHV")]
    p = ChainParams()
    if humans:
        h = humans[0]
        p = p.with_(alpha_h=h.alpha, beta_h=h.beta, tau=h.tau,
                    kappa_h=float(h.policy.slope(h.equilibrium_headway(sc.v_star))))
    if not egos:
        return "human", p, len(vehicles) - 1
    i = egos[0]
    law = vehicles[i].law
    name = type(law).__name__.lower()
    if name not in ("acc", "atc", "tc", "cc"):
        raise AnalysisError(f"--scenario: ego law {type(law).__name__} has no chart; allowed: ACC, ATC, TC, CC")
    kw = {k: getattr(law, k) for k in ("alpha", "beta", "beta_b", "sigma", "gamma") if hasattr(law, k)}
    if name == "tc":
        kw["beta_b"] = float(sum(law.betas_behind))
    p = p.with_(**kw, kappa=float(law.policy.slope(law.equilibrium_headway(sc.v_star))))
    return name, p, len(vehicles) - 1 - i


def scenario_ego_chain(sc, values: Mapping[str, object] | None = None):
    """(ego law name, EgoChain) of a scenario for a chart: the first AV/CAV is the ego, the vehicles between
    the lead and it are ``ahead``, those after it ``behind``, its connected ids their distances; chart
    parameters ``values`` (arrays allowed) set on the ego (alpha, beta, beta_b, sigma, kappa) or on every
    human driver (alpha_h, beta_h, tau, kappa_h), as in :mod:`sumo_vring.analysis.laws`. Any registered law."""
    from sumo_vring.analysis.ego_chain import EgoChain
    from sumo_vring.analysis.laws import HUMAN_PARAMS, link_of, split
    from controllers import registry
    values = dict(values or {})
    ring = getattr(getattr(sc, "network", None), "kind", "straight") == "ring"
    vehicles = [v for v in sc.vehicles if v.role != "lead"]
    if not ring and (not sc.vehicles or sc.vehicles[0].role != "lead"):
        raise AnalysisError("--scenario: a straight-road scenario needs the lead as its first vehicle")
    egos = [i for i, v in enumerate(vehicles) if v.role in EGO_ROLES]
    if not egos:
        raise AnalysisError("--scenario: a chart needs an automated vehicle (AV/CAV) as its ego; this scenario "
                            "has none (use point --scenario, or chart --controller human)")
    i = egos[0]
    if ring:       # the ego first, its followers around the ring
        vehicles = vehicles[i:] + vehicles[:i]
        i = 0
    ego_v, human_v = split(values)
    if human_v and not any(v.role in HUMAN_ROLES for v in vehicles):
        raise AnalysisError(f"--scenario: {', '.join(k for k in values if k in HUMAN_PARAMS)} applies to HV/CHV "
                            f"vehicles; the scenario has none")
    v_star = float(sc.v_star)

    def link(v):
        mine = ego_v if v is vehicles[i] else (human_v if v.role in HUMAN_ROLES else {})
        return link_of(v.law, mine, v_star, f"--scenario: vehicle {v.id!r}")

    ego = link(vehicles[i])
    ahead = tuple(link(v) for v in reversed(vehicles[:i]))
    behind = tuple(link(v) for v in vehicles[i + 1:])
    ids = [v.id for v in vehicles]
    try:
        connected = tuple(ids.index(c) - i for c in vehicles[i].connected)
    except ValueError:
        raise AnalysisError(f"--scenario: vehicle {vehicles[i].id!r} connects to unknown ids "
                            f"{vehicles[i].connected}") from None
    return registry.name_of(vehicles[i].law), EgoChain(ego, ahead, behind, connected, ring)
