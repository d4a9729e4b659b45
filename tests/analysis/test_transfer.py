"""Transfer functions and linearisation; references are the paper's closed forms (cited per test)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from controllers import ACC, ATC, CC, OVM, TC
from types import SimpleNamespace

from sumo_vring.analysis import chain_from_laws, chain_tf, linearise, t_acc, t_atc, t_h
from sumo_vring.analysis.stability import low_frequency_index

from analysis_helpers import P as SYMBOLS, closed_chain
from analysis_helpers import g as _g

P = SimpleNamespace(**SYMBOLS)       # the paper's symbols, as attributes for the formulas below


def head_to_tail(controller, p, n, s):
    return _g(controller, vars(p), n, s)
S = np.array([0.3j, 1.0 + 0.5j, 2.5j, -0.2 + 1j])


def test_link_tfs_are_one_at_zero():
    # T_H(0) = T(0) = 1 from eqs. (HV_TF), (ACC_TF): numerator and denominator both alpha kappa at s = 0
    assert_allclose(t_h(0j, P.alpha_h, P.beta_h, P.kappa_h, P.tau), 1.0, rtol=0, atol=1e-15)
    assert_allclose(t_acc(0j, P.alpha, P.beta, P.kappa, P.sigma), 1.0, rtol=0, atol=1e-15)
    tf, tb = t_atc(0j, P.alpha, P.beta, P.beta_b, P.kappa, P.sigma)
    assert_allclose((tf, tb), (1.0, 0.0), rtol=0, atol=1e-15)


@pytest.mark.parametrize("controller", ["acc", "atc", "tc", "cc", "human"])
@pytest.mark.parametrize("n", [0, 1, 4])
def test_head_to_tail_is_one_at_zero(controller, n):
    # G(0) = 1: eq. (ring_chareq) remark "G(0) = 1 automatically holds"
    assert_allclose(head_to_tail(controller, P, n, np.array([0j])), 1.0, rtol=0, atol=1e-12)


def test_hv_tf_matches_paper_formula():
    # eq. (HV_TF) written out literally
    s = S
    ref = (P.beta_h * s + P.alpha_h * P.kappa_h) / (
        s**2 * np.exp(s * P.tau) + (P.alpha_h + P.beta_h) * s + P.alpha_h * P.kappa_h)
    assert_allclose(t_h(s, P.alpha_h, P.beta_h, P.kappa_h, P.tau), ref, rtol=1e-13)


@pytest.mark.parametrize("controller", ["acc", "atc", "tc", "cc", "human"])
def test_general_chain_solve_equals_closed_form(controller):
    # eq. (ATC_H2TTF) G = T_F Gamma / (1 - T_B Gamma) vs the batched solve of the whole chain DDE
    g_closed = head_to_tail(controller, P, 3, S)
    g_chain = chain_tf(closed_chain(controller, SYMBOLS, 3).linear_chain(), S)
    assert_allclose(g_chain, g_closed, rtol=1e-10)


def test_atc_tf_matches_paper_formula():
    # eq. (ATC_TF) written out literally: T_F = (beta s + alpha kappa) / D, T_B = beta_B s / D with
    # D = s^2 e^{s sigma} + (alpha + beta + beta_B) s + alpha kappa
    s = S
    d = s**2 * np.exp(s * P.sigma) + (P.alpha + P.beta + P.beta_b) * s + P.alpha * P.kappa
    tf, tb = t_atc(s, P.alpha, P.beta, P.beta_b, P.kappa, P.sigma)
    assert_allclose(tf, (P.beta * s + P.alpha * P.kappa) / d, rtol=1e-13)
    assert_allclose(tb, P.beta_b * s / d, rtol=1e-13)


def test_atc_relates_to_acc():
    # Example 4: T(s) = T_F(s) / (1 - T_B(s)), T the ACC link TF of eq. (ACC_TF) with the same alpha, beta
    tf, tb = t_atc(S, P.alpha, P.beta, P.beta_b, P.kappa, P.sigma)
    t = t_acc(S, P.alpha, P.beta, P.kappa, P.sigma)
    assert_allclose(tf / (1 - tb), t, rtol=1e-13)


def test_linearisation_of_laws():
    # eq. (ACC_matrices): c_h = alpha kappa with kappa = v_max / (h_go - h_st) = 0.6 1/s;
    # eq. (HV_matrices) with kappa_H = V_H'(h*) = 2 v_max sqrt(1 - v*/v_max) / (h_go - h_st) at v* = 20 m/s
    acc, ovm = linearise(ACC(), 20.0), linearise(OVM(), 20.0)
    assert_allclose([acc.c_h, acc.c_v, acc.c_ahead[0]], [0.4 * 0.6, -0.9, 0.5], rtol=1e-8)
    kappa_h = 2 * 30 * np.sqrt(1 - 20 / 30) / 50
    assert_allclose(kappa_h, 0.6928203230, rtol=1e-9)
    assert_allclose([ovm.c_h, ovm.c_v, ovm.c_ahead[0]], [0.1 * kappa_h, -0.7, 0.6], rtol=1e-8)
    atc = linearise(ATC(), 20.0)
    assert_allclose([atc.c_v, atc.c_behind[0]], [-1.1, 0.2], rtol=1e-8)
    assert linearise(CC(), 20.0).c_h == 0.0 and linearise(TC(), 20.0).c_h == 0.0


def test_chain_of_law_objects_matches_closed_form():
    # ATC + 3 OVM with the tail connected: same G as eq. (ATC_H2TTF) with the linearised kappa's
    chain = chain_from_laws([ATC(), OVM(), OVM(), OVM()], 20.0)
    p = SimpleNamespace(**{**SYMBOLS, "kappa": 0.6, "kappa_h": 2 * 30 * np.sqrt(1 / 3) / 50})
    assert_allclose(chain_tf(chain, S), head_to_tail("atc", p, 3, S), rtol=1e-7)


@pytest.mark.parametrize("beta", [0.1, 0.3, 0.5])
def test_acc_n0_omega0_boundary(beta):
    # Appendix, "ACC without considering the traffic behind": omega = 0 boundary alpha = 2 (kappa - beta)
    a0 = 2 * (P.kappa - beta)
    g = lambda a: (lambda s: head_to_tail("acc", SimpleNamespace(**{**SYMBOLS, **dict(alpha=a, beta=beta)}), 0, s))
    assert low_frequency_index(g(a0 * 1.05)) > 0 > low_frequency_index(g(a0 * 0.95))
    assert_allclose(low_frequency_index(g(a0), 1e-4), 0.0, atol=1e-6)  # O(step^2) truncation
