"""Shared by the analysis tests: the paper's symbols at the Appendix table with its chart row, and the
paper's special cases of them (Sec. 4), written out here independently of the package.

``P`` is the symbol set of the ATC chain of the paper's charts (kappa = 0.6, kappa_H = 0.7 1/s, the table's
gains); :func:`closed` applies a controller's special case to it for the closed forms (ACC: beta_B = 0;
TC: alpha = 0; CC: alpha = beta_B = 0; a human ego: the human's symbols), :func:`chain` builds the system the
package analyses through its one door (``law_chain`` with the named preset ``paper_chart``).
"""

from __future__ import annotations

from sumo_vring.analysis import closed_forms as cf
from sumo_vring.analysis.charts import classify, grid_values
from sumo_vring.analysis.laws import law_chain, paper_chart, symbols
from sumo_vring.analysis.stability import analyse

P = symbols("atc", paper_chart("atc"))


def closed(controller: str, p: dict) -> dict:
    """The paper's special case of the symbols ``p`` (Sec. 4)."""
    if controller == "acc":
        return {**p, "beta_b": 0.0}
    if controller == "tc":
        return {**p, "alpha": 0.0, "gamma": 0.0}
    if controller == "cc":
        return {**p, "alpha": 0.0, "beta_b": 0.0, "gamma": 0.0}
    if controller == "human":
        return {**p, "alpha": p["alpha_h"], "beta": p["beta_h"], "beta_b": 0.0, "sigma": p["tau"],
                "kappa": p["kappa_h"], "gamma": 0.0}
    return dict(p)


def g(controller: str, p: dict, n: int, s):
    """G(s) in closed form, eqs. (ACC_H2TTF), (ATC_H2TTF)."""
    return cf.head_to_tail(s, n, **closed(controller, p))


def parts(controller: str, p: dict, n: int, s):
    return cf.chain_parts(s, n, **closed(controller, p))


def chain(controller: str, n: int, values: dict | None = None, ring: bool = False):
    """law_chain with the paper's chart row and ``values`` (only parameters the law has)."""
    return law_chain(controller, n, {**paper_chart(controller), **(values or {})}, ring)


def point(controller: str, values: dict, n: int, **kw):
    """analyse() of :func:`chain` (what ``point`` prints)."""
    return analyse(chain(controller, n, values), **kw)


def chart(controller: str, plane, x, y, n: int, values: dict | None = None, ring: bool = False, **kw):
    """classify() of :func:`chain` on the grid x by y."""
    return classify(chain(controller, n, {**(values or {}), **grid_values(plane, x, y)}, ring), plane, x, y, **kw)


def closed_chain(controller: str, p: dict, n: int, ring: bool = False):
    """The paper's chain as an EgoChain from its closed-form coefficients (eqs. ACC_matrices, ATC_matrices,
    HV_matrices; array symbols allowed): exact, where the linearised laws carry ~1e-11 of round-off."""
    import numpy as np

    from sumo_vring.analysis.ego_chain import EgoChain
    from sumo_vring.analysis.linearise import LinearLink
    p = closed(controller, p)
    a, b, bb = (np.asarray(p[k], float) for k in ("alpha", "beta", "beta_b"))
    ego = LinearLink(a * p["kappa"], -(a + b + bb), (b,), () if controller in ("acc", "cc", "human") else (bb,),
                     p["sigma"], controller in ("acc", "atc", "human"), p["gamma"])
    human = cf.human_link(p["alpha_h"], p["beta_h"], p["kappa_h"], p["tau"])
    return EgoChain(ego, (), (human,) * n, (n,) * len(ego.c_behind), ring, controller)
