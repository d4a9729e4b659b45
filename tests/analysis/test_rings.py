"""Ring roots (roots.chain_spectrum) against an independent count of right-half-plane roots.

Reference, derived here and computed without collocation or Newton: a homogeneous ring of M OVM drivers
(eq. HV_matrices: c_h = alpha_H kappa_H, c_v = -(alpha_H + beta_H), c_ahead = beta_H) has, per Fourier mode
omega_k = e^{2 pi i k / M} (x_j = omega_k^j x), the characteristic function

    F_k(s) = s^2 + e^{-s tau} ((alpha_H + beta_H) s + alpha_H kappa_H - omega_k^{-1} (beta_H s + alpha_H kappa_H)),

the e^{-s tau}-scaled form of den - num omega_k^{-1} (eq. homogeneous_ring_chareq: T_H(s) = omega_k); mode 0 is
s (s + alpha_H e^{-s tau}), whose factor s is the trivial root (fixed ring length). The number of roots with
Re s > c is counted by the argument principle on the line Re s = c (both directions: F_k is not conjugate
symmetric), closed by a right half circle of radius R on which F_k / (s - c)^deg stays within 0.5 of 1 (so it cannot wind):
Z(c) = (deg pi + arg ratio(c + iR) - arg ratio(c - iR) - Delta_{w: -R..R} arg F_k(c + i w)) / (2 pi).
The phase along the line is accumulated on a grid fine against the largest delay (no whole turn between two
points) and bisected until every increment is below pi/8.

Tolerances: the rightmost real part re of the method is right if Z(re + 1e-6) = 0 and Z(re - 1e-6) >= 1 (the
line must stay clear of the root for the phase to be resolved; Newton-refined roots are good to ~1e-12).
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from sumo_vring.analysis.chain import LinearChain, chain_dde
from sumo_vring.analysis.closed_forms import human_link, link_from_gains
from sumo_vring.analysis.roots import chain_spectrum
from sumo_vring.analysis.stability import analyse_chain

KAPPA_H = 0.6928203230   # V_H'(h*) of the Appendix OVM at v* = 20 m/s [1/s]
TAU = 0.8                # [s]
R = 20.0                 # radius of the closing half circle [1/s]
PHASE_MAX = np.pi / 8    # largest accepted phase increment between grid points [rad]
TOL = 1e-6               # tolerance of the rightmost real part [1/s]


def mode_function(a, b, kappa, tau, omega_inv, deflate):
    """F_k (deflate=False) or F_0 / s (deflate=True); returns (F, degree)."""
    if deflate:
        return (lambda s: s + a * np.exp(-s * tau)), 1
    return (lambda s: s * s + np.exp(-s * tau) * ((a + b) * s + a * kappa - omega_inv * (b * s + a * kappa))), 2


def phase_along(f, c, r=R, delay=TAU):
    """Delta arg f(c + i w) for w from -r to r, every increment resolved to below PHASE_MAX. The starting grid
    is fine enough that no exponential e^{-s T}, T <= ``delay`` (the largest total delay in f), turns by more
    than PHASE_MAX / 2 between points, so a whole turn cannot hide between two of them."""
    w = np.linspace(-r, r, int(2 * r / min(0.005, PHASE_MAX / (2 * delay))) + 1)
    vals = f(c + 1j * w)
    a, b, fa, fb = w[:-1], w[1:], vals[:-1], vals[1:]
    total = 0.0
    for _ in range(60):
        d = np.angle(fb / fa)
        ok = np.abs(d) < PHASE_MAX
        total += d[ok].sum()
        if ok.all():
            return total
        a, b, fa, fb = a[~ok], b[~ok], fa[~ok], fb[~ok]
        m = 0.5 * (a + b)
        fm = f(c + 1j * m)
        a, b, fa, fb = np.r_[a, m], np.r_[m, b], np.r_[fa, fm], np.r_[fm, fb]
    raise AssertionError(f"phase of the mode function not resolved on Re s = {c}")


def rhp_count(f, deg, c, r=R, delay=TAU):
    """Roots of f with Re s > c (module docstring)."""
    ends = np.array([c + 1j * r, c - 1j * r])
    ratio = f(ends) / (ends - c) ** deg
    arc = np.linspace(-np.pi / 2, np.pi / 2, 401)
    on_arc = c + r * np.exp(1j * arc)
    assert np.max(np.abs(f(on_arc) / (on_arc - c) ** deg - 1.0)) < 0.5   # Re > 0: no winding on the arc
    z = (deg * np.pi + np.angle(ratio[0]) - np.angle(ratio[1]) - phase_along(f, c, r, delay)) / (2 * np.pi)
    assert abs(z - round(z)) < 1e-6
    return int(round(z))


def ring_count(m, a, b, c, kappa=KAPPA_H, tau=TAU):
    """Roots with Re s > c of the whole homogeneous ring of m drivers, trivial root removed."""
    total = 0
    for k in range(m):
        f, deg = mode_function(a, b, kappa, tau, np.exp(-2j * np.pi * k / m), deflate=k == 0)
        total += rhp_count(f, deg, c)
    return total


SMALL_GAINS = [(a, b) for a in (0.005, 0.02, 0.05) for b in (0.05, 0.2)]


@pytest.mark.parametrize("m", [5, 24, 40, 100])
@pytest.mark.parametrize("a,b", SMALL_GAINS + [(0.1, 0.6)])
def test_ring_rightmost_root_against_argument_principle(m, a, b):
    # the rings of issue 8 (N = 24, 40, alpha_H <= 0.05, beta_H <= 0.2 crashed), up to 100 cars
    ring = LinearChain((human_link(a, b, KAPPA_H, TAU),) * m, ring=True)
    spec = chain_spectrum(ring, 1)
    lam = spec.roots[0]
    assert spec.verified[0] and lam.imag >= 0
    assert ring_count(m, a, b, lam.real + TOL) == 0          # nothing to the right of the reported root
    assert ring_count(m, a, b, lam.real - TOL) >= 1          # and the reported root is there
    res = analyse_chain(ring)
    assert res.plant_stable == (ring_count(m, a, b, 0.0) == 0)
    assert_allclose(res.rightmost_root, [lam.real, abs(lam.imag)], rtol=0, atol=0)


@pytest.mark.parametrize("m", [3, 8])
def test_stable_rings_are_stable(m):
    # string-stable drivers (alpha_H = 0.5, beta_H = 0.8 1/s, tau = 0.3 s) make a stable ring: the verdict True
    a, b, tau = 0.5, 0.8, 0.3
    res = analyse_chain(LinearChain((human_link(a, b, KAPPA_H, tau),) * m, ring=True))
    assert ring_count(m, a, b, 0.0, tau=tau) == 0 and res.plant_stable
    assert ring_count(m, a, b, res.rightmost_root[0] + TOL, tau=tau) == 0
    assert ring_count(m, a, b, res.rightmost_root[0] - TOL, tau=tau) >= 1


def test_mode_factorisation_equals_whole_ring_determinant():
    # det Delta(s) of the whole ring DDE = s * prod_k F_k(s) (F_0 deflated), times e^{...}: both sides scaled
    # the same way, so they agree to rounding (the modes are what the method solves; this checks them)
    m, a, b = 7, 0.03, 0.15
    dde = chain_dde(LinearChain((human_link(a, b, KAPPA_H, TAU),) * m, ring=True))
    for s in (0.3 + 0.4j, -0.2 + 1.1j, 0.05 + 0.01j):
        prod = s
        for k in range(m):
            f, _ = mode_function(a, b, KAPPA_H, TAU, np.exp(-2j * np.pi * k / m), deflate=k == 0)
            prod *= f(s)
        assert_allclose(np.linalg.det(dde.char_matrix(s)), prod, rtol=1e-10)


def test_heterogeneous_ring_against_argument_principle():
    # one ACC vehicle among 21 humans (the ring-acc preset's structure): not circulant, so the whole ring DDE
    # is solved with the trivial root removed exactly. Reference: each vehicle reads the one ahead, so
    # det Delta = prod_k den_k - prod_k num_k (den_k = s^2 + e_k (c_h - c_v s), num_k = e_k (c_a s + c_h),
    # e_k = e^{-s delay_k}); with den_k - num_k = s p_k, p_k = s - e_k (c_v + c_a), telescoping gives the
    # trivial root's factor s out exactly and without cancellation near s = 0:
    # det Delta / s = sum_j (prod_{k<j} den_k) p_j (prod_{k>j} num_k), conjugate symmetric, degree 2M - 1.
    acc = link_from_gains(0.4, 0.5, 0.6, 0.6)
    human = human_link(0.1, 0.6, KAPPA_H, TAU)
    links = (acc,) + (human,) * 21
    spec = chain_spectrum(LinearChain(links, ring=True), 1)

    def f(s):
        e = [np.exp(-s * l.delay) for l in links]
        den = [s * s + ek * (l.c_h - l.c_v * s) for l, ek in zip(links, e)]
        num = [ek * (l.c_ahead[0] * s + l.c_h) for l, ek in zip(links, e)]
        p = [s - ek * (l.c_v + l.c_ahead[0]) for l, ek in zip(links, e)]
        total, before = 0.0, np.ones_like(s)
        after = [np.ones_like(s)] * len(links)
        for j in range(len(links) - 2, -1, -1):
            after[j] = after[j + 1] * num[j + 1]
        for j in range(len(links)):
            total = total + before * p[j] * after[j]
            before = before * den[j]
        return total

    s = np.array([0.3 + 0.2j, -0.1 + 0.7j])
    assert_allclose(f(s) * s, np.linalg.det(chain_dde(LinearChain(links, ring=True)).char_matrix(s)), rtol=1e-9)
    deg = 2 * len(links) - 1
    lam = spec.roots[0]
    assert spec.verified[0]
    for c, expected in ((lam.real + TOL, 0), (lam.real - TOL, 2 if lam.imag > 0 else 1)):
        assert rhp_count(f, deg, c, r=200.0, delay=sum(l.delay for l in links)) == expected, c


def test_small_gain_ring_scenario_cli_is_strict_json(capsys):
    # the reproduction of issue 8: exit 0 and a strict JSON object (null, never NaN)
    import json
    from sumo_vring.analysis.__main__ import main

    def strict(text):
        return json.loads(text, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(f"token {c}")))

    rc = main(["point", "--scenario", "ring-human", "--alpha-h", "0.02", "--beta-h", "0.05"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    d = strict(out)
    assert d["max_gain"] is None and d["low_frequency_index"] is None and d["plant_stable"] is False
    ring = LinearChain((human_link(0.02, 0.05, KAPPA_H, TAU),) * 22, ring=True)
    # the scenario linearises its OVM laws (kappa_H by central differences, ~1e-10 off the closed form)
    assert_allclose(d["rightmost_root"], analyse_chain(ring).rightmost_root, rtol=0, atol=1e-7)


@pytest.mark.parametrize("with_headway", [True, False])
def test_fourier_modes_equal_the_whole_ring_with_connections_behind(with_headway):
    # a homogeneous ring whose vehicles also read the vehicle 2 places behind (ATC-like, or TC-like without
    # a headway term): the Fourier modes (offsets, signs) against the whole ring DDE, reached by making one
    # vehicle differ by 1e-13 (roots move by ~1e-12); plus the ring's trivial root handled alike
    from dataclasses import replace
    link = link_from_gains(0.3 if with_headway else 0.0, 0.5, 0.6, 0.6, beta_b=(0.2,))
    if not with_headway:
        link = replace(link, headway_term=False)
    m = 7
    behind = tuple(((k + 2) % m,) for k in range(m))
    modes = chain_spectrum(LinearChain((link,) * m, behind, ring=True), 4)
    other = (replace(link, c_v=link.c_v * (1 + 1e-13)),) + (link,) * (m - 1)
    whole = chain_spectrum(LinearChain(other, behind, ring=True), 4)
    assert modes.verified.all() and whole.verified.all()
    assert_allclose(modes.roots, whole.roots, rtol=0, atol=1e-8)
