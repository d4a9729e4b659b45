"""The one way from names to a system: :func:`law_chain` puts any registered law (:mod:`controllers.registry`)
as the ego among human drivers and returns its :class:`~sumo_vring.analysis.ego_chain.EgoChain`, the system
every point (:func:`stability.analyse`) and chart (:func:`charts.classify`) is computed on.

Every link comes from linearising the law objects at v* (:func:`linearise.linearise`), with the parameters
``values`` set on unchecked copies (:func:`linearise.unchecked`: arrays, negative gains and tau = 0 allowed;
the simulation bounds stay the simulation's; the analysis bounds are :mod:`sumo_vring.analysis.params`).

Parameter names (:func:`parameters` lists them per law):

* the law's own numeric fields (``alpha``, ``beta``, ``sigma``, ``betas``, ``T``, ...); a list gain as a
  whole (``betas = (0.5, 0.3)`` sets M = 2 vehicles ahead) or by index (``betas[1]``, 0-based: beta_2);
* ``beta`` on a law with ``betas`` (CCC, CTC) is beta_1 = ``betas[0]``; ``beta_b`` on a law with a list
  ``beta_b`` (ATC_multi) or ``betas_behind`` (TC, CTC) sets every gain on the connected vehicles behind;
* ``gamma`` is the acceleration feedback u += gamma a_1 of the laws that have one (``ACCEL_FEEDBACK``: ACC,
  ATC, CCC); a law whose field ``gamma`` means something else (PI with saturation: a width) does not take it;
* ``kappa`` replaces the ego's range-policy gradient: c_h = alpha kappa (eq. ACC_matrices; laws with a
  headway gain alpha only);
* ``d`` [1/s] is the ego vehicle's drag derivative p'(v*), its linearised road resistance (a property of the
  vehicle, not of its law; 0, the paper's vehicles, by default): v~' = -d v~ + u~(t - sigma). A scenario
  vehicle with ``resistance = true`` has d = 2 c_r v* from its ``[energy]`` c_r;
* the human drivers (the registered default HV law, OVM) take ``alpha_h``, ``beta_h``, ``tau`` as their
  alpha, beta, tau and ``kappa_h`` as their gradient. The name ``human`` puts a human driver in the ego's
  place: it takes only these four, for the ego and its followers alike. (An ego law's own field ``tau``, as
  OVM's or IDM's, is therefore not a parameter: ``tau`` is the human drivers' delay.)

Chain: the ego reads M vehicles ahead, so M - 1 humans drive between the lead and the ego; N humans follow;
K connected vehicles behind sit at the distances round(j N / K), j = 1..K (the tail -N for K = 1, as ATC's;
distinct, so N >= K unless K = 1 and N = 0). On a ring the ego and its N followers close the loop.

The paper's charts (Figs. 7, 8) take the Appendix table's chart row, kappa_H = 0.7 and kappa = 0.6 1/s,
instead of the laws' own gradients at v* = 20 m/s (kappa_H = 0.6928 for the shipped OVM, kappa = 0.6): that
is the named preset :data:`PAPER_CHART` (:func:`paper_chart` gives it for one law).
"""

from __future__ import annotations

import dataclasses
import re
from numbers import Real
from typing import Mapping

import numpy as np

from sumo_vring.analysis.ego_chain import EgoChain
from sumo_vring.analysis.errors import AnalysisError
from sumo_vring.analysis.linearise import linearise, unchecked
from sumo_vring.analysis.params import BOUNDS, V_STAR, check_n

HUMAN = "human"                                   #: a human driver as the ego (see the module docstring)
PAPER_LAWS = ("acc", "atc", "tc", "cc", HUMAN)    #: the paper's chart controllers (Sec. 4), listed first
HUMAN_PARAMS = {"alpha_h": "alpha", "beta_h": "beta", "tau": "tau", "kappa_h": "kappa"}
DRAG = "d"                                        #: the ego vehicle's drag derivative (module docstring)
#: fields that are no parameters of the linearisation: the policy object, CC/TC's reference mode and its
#: constant set speed (the linearisation follows the vehicle ahead)
NOT_PARAMETERS = ("policy", "reference", "v_ref")
#: the Appendix table's stability-chart row [1/s]: the paper's Figs. 7-8 (kappa only for laws with alpha)
PAPER_CHART: dict[str, float] = {"kappa_h": 0.7, "kappa": 0.6}

_INDEX = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)\[(\d+)\]$")


def names() -> tuple[str, ...]:
    """Every name :func:`law_chain` takes: the paper's controllers first, then every other registered law."""
    from controllers import registry
    return PAPER_LAWS + tuple(n for n in registry.laws() if n not in PAPER_LAWS)


def _human_law():
    from controllers import registry
    return registry.get(registry.default_for("HV")).cls()


def default_law(name: str):
    """The law object of ``name`` with its defaults (the Appendix table); ``human``: the human driver."""
    from controllers import registry
    if name == HUMAN:
        return _human_law()
    try:
        return registry.get(name).cls()
    except KeyError:
        raise AnalysisError(f"controller = {name!r}: must be one of {', '.join(names())}") from None


def _fields(law) -> dict[str, object]:
    return {f.name: getattr(law, f.name) for f in dataclasses.fields(law)} if dataclasses.is_dataclass(law) else {}


def _takes_list(law, name: str) -> bool:
    """Whether the law's field ``name`` is a list gain, or a gain that may be one (ATC's ``beta_b``: beta_B,
    or beta_{-1..-N} of eq. ATC_multi; its annotation admits a tuple)."""
    if isinstance(_fields(law).get(name), tuple):
        return True
    types = {f.name: str(f.type) for f in dataclasses.fields(law)} if dataclasses.is_dataclass(law) else {}
    return "tuple" in types.get(name, "")


def _is_number(x) -> bool:
    return isinstance(x, Real) and not isinstance(x, bool)


def ego_parameters(law) -> tuple[str, ...]:
    """The parameter names of one law object as an ego (see the module docstring)."""
    out = []
    f = _fields(law)
    for name, value in f.items():
        if name in NOT_PARAMETERS:
            continue
        if name == "gamma" and not getattr(law, "ACCEL_FEEDBACK", False):
            continue
        if _is_number(value) or (isinstance(value, tuple) and all(_is_number(x) for x in value)):
            out.append(name)
    if "beta" not in f and "betas" in f:
        out.insert(out.index("betas"), "beta")
    if "beta_b" not in f and "betas_behind" in f:
        out.insert(out.index("betas_behind"), "beta_b")
    if "alpha" in f:
        out.append("kappa")
    return tuple(out)


def parameters(name: str) -> tuple[str, ...]:
    """Every parameter name :func:`law_chain` takes for ``name``: the ego's, then the humans'."""
    if name == HUMAN:
        return tuple(HUMAN_PARAMS)
    ego = tuple(p for p in ego_parameters(default_law(name)) if p not in HUMAN_PARAMS)  # tau: the humans'
    return ego + (DRAG,) + tuple(HUMAN_PARAMS)


def paper_chart(name: str) -> dict[str, float]:
    """:data:`PAPER_CHART` for one law: kappa_h always, kappa where the law has it."""
    return {k: v for k, v in PAPER_CHART.items() if k in parameters(name)}


def split_key(key: str) -> tuple[str, int | None]:
    """'betas[1]' -> ('betas', 1); 'alpha' -> ('alpha', None)."""
    m = _INDEX.match(key)
    return (m.group(1), int(m.group(2))) if m else (key, None)


def bound_of(key: str):
    """The analysis bound of a parameter name (params.BOUNDS), None where the law's own check applies."""
    return BOUNDS.get(split_key(key)[0])


def _check_array(key: str, value, who: str, law) -> None:
    a = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(a)):
        raise AnalysisError(f"{who}: {key} must be finite")
    b = bound_of(key)
    if b is not None:
        if not (b.holds(float(a.min())) and b.holds(float(a.max()))):
            raise AnalysisError(f"{who}: {key} must lie in {b.text()}")
        return
    base, _ = split_key(key)
    try:               # the simulation's bound, checked by the law's own dataclass at both ends
        for x in (float(a.min()), float(a.max())):
            dataclasses.replace(law, **{base: x})
    except ValueError as exc:
        raise AnalysisError(f"{who}: {exc}") from None


def set_params(law, values: Mapping[str, object], who: str = "law"):
    """(unchecked copy of ``law`` with the values set, kappa or None): the names of the module docstring."""
    f = _fields(law)
    known = ego_parameters(law)
    kw: dict[str, object] = {}
    kappa = None
    indexed = []
    for key, value in values.items():
        base, index = split_key(key)
        if base not in known or (index is not None and not isinstance(f.get(base), tuple)):
            raise AnalysisError(f"{who} ({type(law).__name__}) has no parameter {key!r}; it has "
                                f"{', '.join(known) or 'no parameters'}")
        if isinstance(value, (list, tuple)):
            if not _takes_list(law, base) or index is not None:
                raise AnalysisError(f"{who}: {key} = {value!r}: a list is only for a list gain ({base} is one "
                                    f"number)")
            if not value:
                raise AnalysisError(f"{who}: {key} = []: needs at least one entry")
            for i, x in enumerate(value):
                _check_array(f"{base}[{i}]", x, who, law)
            kw[base] = tuple(value)
            continue
        _check_array(key, value, who, law)
        if index is not None:
            indexed.append((base, index, value))
        elif base == "kappa":
            kappa = value
        elif base == "beta" and "beta" not in f:
            indexed.append(("betas", 0, value))
        elif base == "beta_b" and "beta_b" not in f:
            kw["betas_behind"] = (value,) * len(law.betas_behind)
        elif base == "beta_b" and isinstance(law.beta_b, tuple):
            kw["beta_b"] = (value,) * len(law.beta_b)
        else:
            kw[base] = value
    for base, index, value in indexed:
        current = list(kw.get(base, f[base]))
        if index >= len(current):
            raise AnalysisError(f"{who}: {base}[{index}]: {base} has {len(current)} entries "
                                f"({base}[0]..{base}[{len(current) - 1}]); give the whole list to set more")
        current[index] = value
        kw[base] = tuple(current)
    return unchecked(law, **kw), kappa


def link_of(law, values: Mapping[str, object], v_star: float = V_STAR, who: str = "law", drag=0.0):
    """LinearLink of the law with the parameters ``values`` set (arrays: one per pixel); ``d`` in ``values``
    (or ``drag``) is the vehicle's drag derivative."""
    values = dict(values)
    if DRAG in values:
        _check_array(DRAG, values[DRAG], who, law)
        drag = values.pop(DRAG)
    law, kappa = set_params(law, values, who)
    link = linearise(law, v_star)
    if kappa is not None:
        link = dataclasses.replace(link, c_h=np.asarray(law.alpha) * np.asarray(kappa))
    if np.any(np.asarray(drag) != 0.0):
        link = dataclasses.replace(link, drag=drag)
    return link


def split(values: Mapping[str, object]) -> tuple[dict, dict]:
    """(ego values, human values renamed to the human law's fields)."""
    ego = {k: v for k, v in values.items() if k not in HUMAN_PARAMS}
    human = {HUMAN_PARAMS[k]: v for k, v in values.items() if k in HUMAN_PARAMS}
    return ego, human


def connected_distances(k: int, n: int) -> tuple[int, ...]:
    if k == 0:
        return ()
    if k == 1:
        return (n,)
    d = tuple(int(round(j * n / k)) for j in range(1, k + 1))
    if len(set(d)) != k or min(d) < 1:
        raise AnalysisError(f"N = {n}: the law reads {k} connected vehicles behind; needs N >= {k}")
    return d


def _check_names(name: str, values: Mapping[str, object]) -> None:
    allowed = parameters(name)
    for key in values:
        base, _ = split_key(key)
        if base not in allowed:
            raise AnalysisError(f"controller {name!r}: unknown parameter {key!r}; it has {', '.join(allowed)}")


def law_chain(name: str, n: int, values: Mapping[str, object] = {}, ring: bool = False,
              v_star: float = V_STAR, cavs: int = 1) -> EgoChain:
    """The law ``name`` (a registered law or ``human``; its defaults, the Appendix table) as the ego of a chain
    or ring with N human drivers behind it, parameters ``values`` set (module docstring; arrays broadcast
    together: one value per chart pixel). ``cavs`` = K > 1 (rings only): K such egos evenly around the ring,
    each followed by its N humans (K (N + 1) vehicles; e.g. the book's rings of CCC vehicles)."""
    if name not in names():
        raise AnalysisError(f"controller = {name!r}: must be one of {', '.join(names())}")
    n = check_n(n)
    _check_names(name, values)
    ego_v, human_v = split(values)
    human = link_of(_human_law(), human_v, v_star, "human driver")
    ego = human if name == HUMAN else link_of(default_law(name), ego_v, v_star, name)
    m = len(ego.c_ahead)
    if isinstance(cavs, bool) or not isinstance(cavs, int) or cavs < 1:
        raise AnalysisError(f"cavs = {cavs!r}: must be an integer >= 1")
    if cavs > 1 and not ring:
        raise AnalysisError(f"cavs = {cavs}: several egos only on a ring")
    if ring and m > cavs * (n + 1) - 1:
        raise AnalysisError(f"ring: {name} reads {m} vehicles ahead; the ring has {cavs * (n + 1) - 1} besides it"
                            f" (needs N >= {m}{' with one ego' if cavs == 1 else ''})")
    ahead = () if ring else (human,) * max(0, m - 1)
    return EgoChain(ego, ahead, (human,) * n, connected_distances(len(ego.c_behind), n), ring, name, cavs)


def symbols(name: str, values: Mapping[str, object] = {}, v_star: float = V_STAR) -> dict[str, object]:
    """The paper's symbols of :func:`law_chain(name, ., values) <law_chain>` for its closed forms
    (:mod:`closed_forms`, :mod:`boundaries`): the ego's alpha, beta, beta_b (the sum of its gains behind),
    sigma, kappa, gamma (0 where the law has none) and the humans' alpha_h, beta_h, tau, kappa_h."""
    _check_names(name, values)
    ego_v, human_v = split({k: v for k, v in values.items() if k != DRAG})
    hum, kappa_h = set_params(_human_law(), human_v, "human driver")
    slope = lambda law: float(law.policy.slope(law.equilibrium_headway(v_star)))
    out = {"alpha_h": hum.alpha, "beta_h": hum.beta, "tau": hum.tau,
           "kappa_h": slope(hum) if kappa_h is None else kappa_h}
    if name == HUMAN:
        return {"alpha": out["alpha_h"], "beta": out["beta_h"], "beta_b": 0.0, "sigma": out["tau"],
                "kappa": out["kappa_h"], "gamma": 0.0, **out}
    law, kappa = set_params(default_law(name), ego_v, name)
    f = _fields(law)
    beta = f["beta"] if "beta" in f else f["betas"][0]
    behind = f.get("beta_b", f.get("betas_behind", 0.0))
    beta_b = sum(behind) if isinstance(behind, tuple) else behind
    gamma = f["gamma"] if getattr(law, "ACCEL_FEEDBACK", False) else 0.0
    return {"alpha": f.get("alpha", 0.0), "beta": beta, "beta_b": beta_b, "sigma": law.delay,
            "kappa": slope(law) if kappa is None else kappa, "gamma": gamma, **out}
