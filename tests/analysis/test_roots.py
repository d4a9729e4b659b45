"""Spectral roots vs Newton-refined roots of the paper's scalar quasi-polynomials."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from types import SimpleNamespace

from sumo_vring.analysis import chain_dde
from sumo_vring.analysis.roots import ring_rightmost_root, rightmost_roots, spectral_roots
from sumo_vring.analysis.stability import decomposition
from sumo_vring.analysis.chain import LinearChain
from sumo_vring.analysis.closed_forms import human_link, link_from_gains, t_atc, t_h

from sumo_vring.analysis.ego_chain import EgoChain

from analysis_helpers import P as SYMBOLS

P = SimpleNamespace(**SYMBOLS)       # the paper's symbols, as attributes for the formulas below


def linear(controller, p, n):
    """The ego (ATC, or ACC: beta_B = 0) and N humans from the closed-form coefficients (eqs. ATC_matrices,
    HV_matrices), the tail connected for ATC."""
    bb = (p.beta_b,) if controller == "atc" else ()
    links = (link_from_gains(p.alpha, p.beta, p.kappa, p.sigma, bb),) + (human_link(p.alpha_h, p.beta_h, p.kappa_h, p.tau),) * n
    return LinearChain(links, ((n,) if bb else (),) + ((),) * n)


def quasi_poly(s, p, n):
    """Whole ATC chain: D_F(s) D_H(s)^N - beta_B s N_H(s)^N (times e^{-s(sigma + N tau)}), derived from
    eqs. (ATC_TF), (HV_TF), (ATC_H2TTF): the denominator of G; N_H = beta_H s + alpha_H kappa_H."""
    df = s**2 + np.exp(-s * p.sigma) * ((p.alpha + p.beta + p.beta_b) * s + p.alpha * p.kappa)
    dh = s**2 + np.exp(-s * p.tau) * ((p.alpha_h + p.beta_h) * s + p.alpha_h * p.kappa_h)
    nh = np.exp(-s * p.tau) * (p.beta_h * s + p.alpha_h * p.kappa_h)
    return df * dh**n - p.beta_b * s * np.exp(-s * p.sigma) * nh**n


def newton_scalar(f, s, h=1e-7, it=50):
    for _ in range(it):
        d = (f(s + h) - f(s - h)) / (2 * h)
        step = f(s) / d
        s -= step
        if abs(step) < 1e-15:
            break
    return s


@pytest.mark.parametrize("n,beta_b", [(1, 0.2), (3, 0.2), (5, 0.4)])
def test_spectral_roots_match_newton_on_quasi_polynomial(n, beta_b):
    p = SimpleNamespace(**{**SYMBOLS, "beta_b": beta_b})
    f = lambda s: quasi_poly(s, p, n)
    ev = spectral_roots(chain_dde(linear("atc", p, n)), 32)
    ev = ev[ev.imag >= 0][:4]
    for s0 in ev:
        s_ref = newton_scalar(f, complex(s0))
        assert abs(f(s_ref)) < 1e-12
        assert_allclose(s0, s_ref, rtol=0, atol=1e-8)


def test_refined_roots_are_roots():
    p = P
    roots = rightmost_roots(chain_dde(linear("atc", p, 4)), 5)
    assert_allclose(np.abs(quasi_poly(roots, p, 4)), 0.0, atol=1e-12)


def test_multiple_human_root_is_exact():
    # ACC + N humans: D_H^N has the human root with multiplicity N (eq. ACC_plant_stability)
    roots, mult = rightmost_roots(chain_dde(linear("acc", P, 4)), 3, with_multiplicity=True)
    dh = lambda s: s**2 + np.exp(-s * P.tau) * ((P.alpha_h + P.beta_h) * s + P.alpha_h * P.kappa_h)
    human = [r for r, m in zip(roots, mult) if m == 4]
    assert human and abs(dh(human[0])) < 1e-12


def test_homogeneous_ring_matches_eq_homogeneous_ring_chareq():
    # eq. (homogeneous_ring_chareq): the ring of N + 1 humans has T_H(s)^(N+1) = 1
    from controllers import OVM
    lam = ring_rightmost_root([OVM()] * 6, 20.0)
    kh = 2 * 30 * np.sqrt(1 / 3) / 50
    o = OVM()
    th = (o.beta * lam + o.alpha * kh) / (lam**2 * np.exp(lam * o.tau) + (o.alpha + o.beta) * lam + o.alpha * kh)
    assert_allclose(th**6, 1.0, atol=1e-8)


def test_decomposition_roots_are_roots_of_their_factors():
    # eq. (ATC_plant_stability_decomposition), each factor in closed form (eqs. ATC_TF, HV_TF), not the DDE:
    # the chain's rightmost root solves the virtual ring 1 - T_B(s) Gamma(s) = 0, the ego's root
    # D_FB(s) = s^2 e^{s sigma} + (alpha + beta + beta_B) s + alpha kappa = 0, the human's D_H(s) = 0
    n = 4
    ego = link_from_gains(P.alpha, P.beta, P.kappa, P.sigma, (P.beta_b,))     # closed-form coefficients
    d = decomposition(EgoChain(ego, (), (human_link(P.alpha_h, P.beta_h, P.kappa_h, P.tau),) * n, (n,)))
    lam = complex(*d.chain_root)
    _, tb = t_atc(lam, P.alpha, P.beta, P.beta_b, P.kappa, P.sigma)
    assert abs(1 - tb * t_h(lam, P.alpha_h, P.beta_h, P.kappa_h, P.tau) ** n) < 1e-9
    ego = complex(*d.ego_root)
    assert abs(ego**2 * np.exp(ego * P.sigma) + (P.alpha + P.beta + P.beta_b) * ego + P.alpha * P.kappa) < 1e-9
    hum = complex(*d.human_root)
    assert abs(hum**2 * np.exp(hum * P.tau) + (P.alpha_h + P.beta_h) * hum + P.alpha_h * P.kappa_h) < 1e-9
    # the paper's condition (ego, human and ring stable) and the whole chain agree at the table's point
    assert d.paper_plant_stable == d.chain_plant_stable
