"""Issue 12: charts and points from LinearLink coefficients of any registered law, cross-checked against
the paper's closed forms (closed_forms.py) where both can express a case."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from controllers import CCC, OVM
from sumo_vring.analysis import closed_forms as cf
from sumo_vring.analysis import ego_chain as ec
from sumo_vring.analysis.charts import classify, grid_values
from sumo_vring.analysis.laws import law_chain
from sumo_vring.analysis.linearise import LinearLink, linearise
from sumo_vring.analysis.scenario_link import load, scenario_chain, scenario_ego_chain
from sumo_vring.analysis.stability import analyse as analyse_ego_chain
from sumo_vring.analysis.transfer import chain_tf, predecessor_tfs

from analysis_helpers import P, closed, closed_chain

S = 1j * np.linspace(0.01, 3.0, 40)
#: the shipped OVM linearised at v* = 20 m/s: kappa_H = V_H'(h*) (the chart row's 0.7 is a different case)
KAPPA_H = float(OVM().policy.slope(OVM().equilibrium_headway(20.0)))


@pytest.mark.parametrize("law", ["acc", "atc", "tc", "cc"])
@pytest.mark.parametrize("n", [0, 1, 4])
def test_linearised_law_equals_closed_form(law, n):
    # central differences of laws that are linear in h and the speeds near h*: exact up to the step's
    # rounding, ~1e-11 relative; 1e-8 leaves room
    p = closed(law, {**P, "kappa_h": KAPPA_H})
    assert_allclose(ec.head_to_tail(law_chain(law, n), S), cf.head_to_tail(S, n, **p), rtol=1e-8, atol=1e-10)


def test_chart_from_linearised_law_equals_closed_form_chart():
    x, y = np.linspace(0.05, 1.5, 9), np.linspace(0.05, 1.2, 8)
    p = {**P, "kappa_h": KAPPA_H}
    plane = ("beta", "alpha")
    closed_grid = classify(closed_chain("atc", {**p, **grid_values(plane, x, y)}, 2), plane, x, y)
    xx, yy = np.meshgrid(x, y)
    lin = classify(law_chain("atc", 2, {"beta": xx, "alpha": yy}), ("beta", "alpha"), x, y)
    assert (closed_grid.classes == lin.classes).all()
    assert (closed_grid.unstable_roots == lin.unstable_roots).all()
    assert_allclose(lin.max_gain, closed_grid.max_gain, rtol=1e-7, equal_nan=True)   # round-off of the derivatives


def test_ccc_predecessor_tfs_match_the_linearised_eq_ccc():
    # eq. (CCC) by hand: u = alpha (V(h) - v) + sum_m beta_m (v_m - v) linearises to
    # s^2 e^{s sigma} H... -> T_01 = (beta_1 s + alpha kappa) / (s^2 e^{s sigma} + (alpha + sum beta) s + alpha kappa),
    # T_0m = beta_m s / (same), m >= 2; kappa = v_max / (h_go - h_st) = 0.6 1/s for the linear F
    law = CCC(alpha=0.4, betas=(0.3, 0.0, 0.2), sigma=0.6)
    link = linearise(law, 20.0)
    a, b, sig, kap = 0.4, np.array([0.3, 0.0, 0.2]), 0.6, 0.6
    d = S**2 * np.exp(S * sig) + (a + b.sum()) * S + a * kap
    hand = [(b[0] * S + a * kap) / d, b[1] * S / d, b[2] * S / d]
    got = predecessor_tfs(link, S)
    for m in range(3):
        assert_allclose(got[m], hand[m], rtol=1e-8, atol=1e-12)


def test_ccc_head_to_tail_is_the_sum_over_predecessors():
    # lead -> 2 humans -> CCC reading 3 ahead: G = T_01 T_H^2 + T_02 T_H + T_03, against the whole chain's DDE
    sc = load("ccc")
    _, chain = scenario_ego_chain(sc)
    g_struct = ec.head_to_tail(chain, S)
    assert_allclose(g_struct, chain_tf(scenario_chain(sc), S), rtol=1e-9, atol=1e-12)


def test_atc_multi_scenario_chain(tmp_path):
    f = tmp_path / "atc_multi.toml"
    f.write_text('duration = 10.0\nstep = 0.01\nv_star = 20.0\n[network]\nkind = "straight"\nlength = 3000.0\n'
                 '[lead]\naccel = [[0.0, 0.0]]\n[[vehicles]]\nid = "lead"\nrole = "lead"\n'
                 '[[vehicles]]\nid = "cav"\nrole = "CAV"\nlaw = "atc"\nbeta_b = [0.1, 0.1]\nconnected = ["h2", "h4"]\n'
                 + "".join(f'[[vehicles]]\nid = "h{k}"\nrole = "{"CHV" if k % 2 == 0 else "HV"}"\n' for k in range(1, 5)))
    sc = load(str(f))
    name, chain = scenario_ego_chain(sc)
    assert name == "atc" and chain.connected == (2, 4)
    assert_allclose(ec.head_to_tail(chain, S), chain_tf(scenario_chain(sc), S), rtol=1e-9, atol=1e-12)
    x, y = np.linspace(0.1, 1.0, 3), np.linspace(0.1, 1.0, 3)
    xx, yy = np.meshgrid(x, y)
    grid = classify(scenario_ego_chain(sc, {"beta": xx, "alpha": yy})[1], ("beta", "alpha"), x, y)
    assert grid.classes.shape == (3, 3)


def test_no_delay_acc_alone_has_the_quadratics_roots():
    # sigma = 0, N = 0: s^2 + (alpha + beta) s + alpha kappa = 0 -> s = -0.45 +- i sqrt(0.24 - 0.45^2)
    res = analyse_ego_chain(closed_chain("acc", {**P, "sigma": 0.0}, 0))
    assert_allclose(res.rightmost_root, (-0.45, np.sqrt(0.24 - 0.45**2)), atol=1e-9)


def test_ring_chart_agrees_with_ring_points():
    p = P
    x, y = np.array([0.2, 0.6, 1.2]), np.array([0.1, 0.5])
    plane = ("beta", "alpha")
    grid = classify(closed_chain("acc", {**p, **grid_values(plane, x, y)}, 4, ring=True), plane, x, y)
    for i, a in enumerate(y):
        for j, b in enumerate(x):
            res = analyse_ego_chain(closed_chain("acc", {**p, "alpha": a, "beta": b}, 4, ring=True))
            assert (grid.classes[i, j] == 2) == res.plant_stable


def test_negative_gain_point():
    # alpha < 0: a real root crosses through s = 0 (Fig. 7, point E): plant unstable with a real root
    res = analyse_ego_chain(closed_chain("acc", {**P, "alpha": -0.25, "beta": 1.0}, 0))
    assert not res.plant_stable and res.rightmost_root[1] == 0.0
