"""Rings of several CAVs (issue 16 §2, sumo_vring.analysis.platoon_ring) against the paper's closed-form link
transfer functions (eqs. HV_TF, ATC_TF) assembled by hand:

* ring of M = 2 units (ATC CAV + n OVM humans, each CAV connected to the next CAV behind): with CAV speeds
  C_j = z^j C_0 (z^2 = 1, the ring's two Bloch modes), CAV_j reads the vehicle ahead, T_H^n C_{j-1}, and the next
  CAV behind, C_{j+1}: C_j = T_F T_H^n C_{j-1} + T_B C_{j+1}, so every root of the ring (other than the humans'
  own, which are stable here) solves 1 - T_F T_H^n / z - T_B z = 0 for z = 1 or z = -1;
* straight platoon of M = 2 units behind a lead: C_0 = T_F V_L + T_B C_1, C_1 = T_F T_H^n C_0 + T_B T_H^n C_1
  (the last CAV reads the tail), tail = T_H^n C_1: G = T_H^n C_1 / V_L solved by hand.

The gradients are the policies' slopes at v* = 20 m/s, derived from their formulas (linear: v_max / (h_go - h_st);
quadratic: 2 v_max (h_go - h*) / (h_go - h_st)^2 with V_H(h*) = v*)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from controllers.human import OVM
from controllers.traffic import ATC
from sumo_vring.analysis.closed_forms import t_atc, t_h
from sumo_vring.analysis.errors import AnalysisError
from sumo_vring.analysis.platoon_ring import platoon_chain, platoon_chart, platoon_point
from sumo_vring.analysis.transfer import chain_tf

V_STAR = 20.0


def _parts(beta: float = 0.5, beta_b: float = 0.2):
    atc, ovm = ATC(), OVM()
    pa, ph = atc.policy, ovm.policy
    kappa = pa.v_max / (pa.h_go - pa.h_st)
    h_star = ph.h_go - (ph.h_go - ph.h_st) * math.sqrt(1.0 - V_STAR / ph.v_max)   # V_H(h*) = v*
    kappa_h = 2.0 * ph.v_max * (ph.h_go - h_star) / (ph.h_go - ph.h_st) ** 2

    def tf(s):
        t_f, t_b = t_atc(s, atc.alpha, beta, beta_b, kappa, atc.sigma)
        return t_f, t_b, t_h(s, ovm.alpha, ovm.beta, kappa_h, ovm.tau)
    return tf


@pytest.mark.parametrize("n, beta_b", [(4, 0.2), (9, 0.2), (4, 0.6)])
def test_ring_of_two_cavs_has_the_roots_of_its_bloch_modes(n: int, beta_b: float) -> None:
    pt = platoon_point("atc", n, 2, {"beta_b": beta_b})
    s = pt.ring_root
    t_f, t_b, th = _parts(beta_b=beta_b)(np.array([s]))
    g = th ** n
    residual = min(abs(1.0 - t_f * g / z - t_b * z)[0] for z in (1.0, -1.0))
    # |1 - ...| is O(1) away from a root; a Newton-refined root leaves round-off (1e-8 allows the
    # central-difference linearisation's 1e-10 relative error in the coefficients)
    assert residual < 1e-6, (s, residual)
    assert pt.ring_stable == (s.real < 0)


@pytest.mark.parametrize("n", [3, 9])
def test_straight_platoon_head_to_tail_equals_the_hand_solved_system(n: int) -> None:
    w = np.array([0.05, 0.2, 0.5, 1.0, 2.0])
    s = 1j * w
    t_f, t_b, th = _parts()(s)
    g = th ** n
    c0_over_vl = t_f / (1.0 - t_b * t_f * g / (1.0 - t_b * g))
    c1_over_vl = t_f * g * c0_over_vl / (1.0 - t_b * g)
    expected = g * c1_over_vl
    got = chain_tf(platoon_chain("atc", n, 2, ring=False), s)
    # both are the same rational functions of exp(-s sigma), exp(-s tau): agreement to the linearisation's
    # central differences (relative 1e-8)
    np.testing.assert_allclose(got, expected, rtol=1e-7)


def test_chart_is_the_points_and_one_cav_ring_is_refused() -> None:
    chart = platoon_chart("atc", 4, 2, ("beta", "beta_b"), [0.3, 0.6], [0.4])
    for iy, by in enumerate([0.4]):
        for ix, bx in enumerate([0.3, 0.6]):
            p = platoon_point("atc", 4, 2, {"beta": bx, "beta_b": by})
            assert chart.ring_real[iy, ix] == p.ring_root.real
            assert chart.string_stable[iy, ix] == p.string_stable
    with pytest.raises(AnalysisError, match=r"needs M >= 2"):
        platoon_chain("atc", 4, 1, ring=True)
    with pytest.raises(AnalysisError, match=r"reads no vehicle behind"):
        platoon_chain("acc", 4, 2)
