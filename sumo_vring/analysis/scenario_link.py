"""Bridge to :mod:`sumo_vring.scenario` (imported lazily): a scenario's vehicles as a chain
(:func:`scenario_chain`, any number of laws) or as the EgoChain of a chart around its first AV/CAV
(:func:`scenario_ego_chain`); parameters are set with the names of :mod:`sumo_vring.analysis.laws`."""

from __future__ import annotations

from typing import Mapping

from sumo_vring.analysis.chain import LinearChain
from sumo_vring.analysis.errors import AnalysisError

HUMAN_ROLES = ("HV", "CHV")
EGO_ROLES = ("AV", "CAV")


def load(path: str):
    try:
        from sumo_vring.scenario import load_scenario
    except ImportError as exc:  # the scenario module is another engineer's; report clearly
        raise AnalysisError(f"--scenario: sumo_vring.scenario is not available ({exc})") from None
    try:
        return load_scenario(path)
    except ValueError as exc:
        raise AnalysisError(f"--scenario {path}: {exc}") from None


def _roles(name: str) -> tuple[str, ...]:
    """The roles a parameter applies to: the humans' (alpha_h, beta_h, tau, kappa_h) or the automated ones'."""
    from sumo_vring.analysis.laws import HUMAN_PARAMS
    return HUMAN_ROLES if name in HUMAN_PARAMS else EGO_ROLES


def drag_of(sc, v) -> float:
    """d = p'(v*) = 2 c_r v* [1/s] of a vehicle with ``resistance = true`` (p(v) = a_r + c_r v^2, eq.
    resistance, the scenario's [energy] coefficients), else 0."""
    body = getattr(v, "body", None)
    if body is None or not getattr(body, "resistance", False):
        return 0.0
    return 2.0 * float(sc.energy.c_r) * float(sc.v_star)


def _link(v, v_star: float, overrides: Mapping[str, object], drag: float = 0.0):
    """Linearised link of one vehicle; the parameters in ``overrides`` that apply to its role replace the law's
    own values, with the names of :mod:`sumo_vring.analysis.laws` (``beta`` on CCC/CTC is beta_1, kappa /
    kappa_h replace the gradient V'(h*): c_h = alpha kappa, eqs. ACC_matrices, HV_matrices)."""
    from sumo_vring.analysis.laws import HUMAN_PARAMS, link_of
    mine = {HUMAN_PARAMS.get(k, k): x for k, x in overrides.items() if v.role in _roles(k)}
    return link_of(v.law, mine, v_star, f"--scenario: vehicle {v.id!r}", drag=drag)


def _check_roles(vehicles, overrides) -> None:
    for k in overrides:
        if not any(v.role in _roles(k) for v in vehicles):
            raise AnalysisError(f"--scenario: {k!r} applies to {'/'.join(_roles(k))} vehicles; the scenario has none")


def scenario_chain(sc, overrides: Mapping[str, object] | None = None) -> LinearChain:
    """Followers of the lead (straight road) or all vehicles (ring, no lead), linearised at v*.

    ``overrides``: parameters (names of :mod:`sumo_vring.analysis.laws`) applied to every automated vehicle
    (alpha, beta, betas, beta_b, sigma, kappa, gamma, ...) or every human driver (alpha_h, beta_h, tau,
    kappa_h) of the scenario.
    """
    overrides = dict(overrides or {})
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
    _check_roles(vehicles, overrides)
    links = tuple(_link(v, float(sc.v_star), overrides, drag_of(sc, v)) for v in vehicles)
    return LinearChain(links, tuple(behind), ring)


def ego_index(sc) -> int | None:
    """Index in :func:`scenario_chain`'s links of the first automated vehicle (AV/CAV), None if none."""
    vehicles = [v for v in sc.vehicles if v.role != "lead"]
    return next((i for i, v in enumerate(vehicles) if v.role in EGO_ROLES), None)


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
    _check_roles(vehicles, {k: v for k, v in values.items() if k in HUMAN_PARAMS})
    v_star = float(sc.v_star)

    def link(v):
        mine = ego_v if v is vehicles[i] else (human_v if v.role in HUMAN_ROLES else {})
        return link_of(v.law, mine, v_star, f"--scenario: vehicle {v.id!r}", drag=drag_of(sc, v))

    ego = link(vehicles[i])
    ahead = tuple(link(v) for v in reversed(vehicles[:i]))
    behind = tuple(link(v) for v in vehicles[i + 1:])
    ids = [v.id for v in vehicles]
    try:
        connected = tuple(ids.index(c) - i for c in vehicles[i].connected)
    except ValueError:
        raise AnalysisError(f"--scenario: vehicle {vehicles[i].id!r} connects to unknown ids "
                            f"{vehicles[i].connected}") from None
    name = registry.name_of(vehicles[i].law)
    return name, EgoChain(ego, ahead, behind, connected, ring, name)
