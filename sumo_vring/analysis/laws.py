"""Charts and points for any registered law (:mod:`controllers.registry`): the ego's and the humans'
LinearLink coefficients come from linearising the law objects at v* (:func:`linearise.linearise`), with
the chart parameters (names of :class:`~sumo_vring.analysis.params.ChainParams`) set on unchecked copies
(:func:`linearise.unchecked`: arrays, negative gains and tau = 0 allowed; the simulation bounds stay the
simulation's).

Parameter names on a law: a field of that name (``alpha``, ``beta``, ``sigma``, ``beta_b``, ``gamma``: the
acceleration feedback of ACC, CCC, ATC); ``beta`` on a law
with ``betas`` (CCC, CTC) is beta_1; ``beta_b`` on a law with a tuple ``beta_b`` (ATC_multi) or
``betas_behind`` (TC, CTC) sets every gain on the connected vehicles behind; ``kappa`` replaces the range-policy
gradient: c_h = alpha kappa (eq. ACC_matrices; laws with a headway gain alpha only). The humans (OVM) take
``alpha_h``, ``beta_h``, ``tau`` as alpha, beta, tau and ``kappa_h`` as their gradient.

Chain without a scenario (:func:`law_chain`): the ego reads M vehicles ahead, so M - 1 humans drive between
the lead and the ego; N humans follow; K connected vehicles behind sit at the distances round(j N / K),
j = 1..K (the tail -N for K = 1, as ATC's; distinct, so N >= K unless K = 1 and N = 0).
"""

from __future__ import annotations

import dataclasses
from typing import Mapping

import numpy as np

from sumo_vring.analysis.ego_chain import EgoChain
from sumo_vring.analysis.errors import AnalysisError
from sumo_vring.analysis.linearise import linearise, unchecked
from sumo_vring.analysis.params import V_STAR, check_n

EGO_PARAMS = ("alpha", "beta", "beta_b", "sigma", "kappa", "gamma")
HUMAN_PARAMS = {"alpha_h": "alpha", "beta_h": "beta", "tau": "tau", "kappa_h": "kappa"}


def _fields(law) -> set[str]:
    return {f.name for f in dataclasses.fields(law)} if dataclasses.is_dataclass(law) else set()


def law_params(law) -> tuple[str, ...]:
    """The chart parameters the law takes (see the module docstring)."""
    f = _fields(law)
    out = [n for n in ("alpha", "beta", "beta_b", "sigma") if n in f]
    if "beta" not in f and "betas" in f:
        out.insert(1 if "alpha" in f else 0, "beta")
    if "beta_b" not in f and "betas_behind" in f:
        out.append("beta_b")
    if "alpha" in f:
        out.append("kappa")
    if "gamma" in f and getattr(law, "ACCEL_FEEDBACK", False):
        out.append("gamma")
    return tuple(out)


def set_params(law, values: Mapping[str, object], who: str = "law"):
    """(unchecked copy of ``law`` with the values set, kappa or None) -- see the module docstring."""
    f = _fields(law)
    kw, kappa = {}, None
    for name, value in values.items():
        if name == "kappa":
            if "alpha" not in f:
                raise AnalysisError(f"{who} ({type(law).__name__}) has no range-policy gradient kappa "
                                    f"(no headway gain alpha)")
            kappa = value
        elif name == "beta" and "beta" not in f and "betas" in f:
            kw["betas"] = (value,) + tuple(law.betas[1:])
        elif name == "beta_b" and "beta_b" in f and isinstance(law.beta_b, tuple):
            kw["beta_b"] = (value,) * len(law.beta_b)
        elif name == "beta_b" and "beta_b" not in f and "betas_behind" in f:
            kw["betas_behind"] = (value,) * len(law.betas_behind)
        elif name == "gamma" and not getattr(law, "ACCEL_FEEDBACK", False):
            raise AnalysisError(f"{who} ({type(law).__name__}) has no acceleration feedback gamma; it has "
                                f"{', '.join(law_params(law)) or 'none of the chart parameters'}")
        elif name in f:
            kw[name] = value
        else:
            raise AnalysisError(f"{who} ({type(law).__name__}) has no parameter {name!r}; it has "
                                f"{', '.join(law_params(law)) or 'none of the chart parameters'}")
    return unchecked(law, **kw), kappa


def link_of(law, values: Mapping[str, object], v_star: float = V_STAR, who: str = "law"):
    """LinearLink of the law with the chart parameters ``values`` set (arrays: one per pixel)."""
    law, kappa = set_params(law, values, who)
    link = linearise(law, v_star)
    if kappa is not None:
        link = dataclasses.replace(link, c_h=np.asarray(law.alpha) * np.asarray(kappa))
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


def law_chain(name: str, n: int, values: Mapping[str, object] = {}, ring: bool = False,
              v_star: float = V_STAR) -> EgoChain:
    """The registered law ``name`` (its defaults, the Appendix table) as the ego among OVM humans."""
    from controllers import registry
    try:
        info = registry.get(name)
    except KeyError as exc:
        raise AnalysisError(str(exc.args[0])) from None
    n = check_n(n)
    ego_v, human_v = split(values)
    ego = link_of(info.cls(), ego_v, v_star, name)
    human = link_of(registry.get("ovm").cls(), human_v, v_star, "human driver")
    m = len(ego.c_ahead)
    if ring and m > n:
        raise AnalysisError(f"ring: {name} reads {m} vehicles ahead; needs N >= {m}")
    ahead = () if ring else (human,) * max(0, m - 1)
    return EgoChain(ego, ahead, (human,) * n, connected_distances(len(ego.c_behind), n), ring)
