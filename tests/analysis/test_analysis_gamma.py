"""Acceleration feedback gamma in the linear analysis (issue 9): u~ += gamma a~_1, a~_1 = s V_1.

Every number is checked against a computation written here from the derivation, not through the package:

* c_accel of the linearised ACC / CCC / ATC is gamma (1e-9);
* |T(i w)| of ACC with gamma: T = e^{-s sigma} (gamma s^2 + beta s + alpha kappa) / (s^2 + e^{-s sigma}
  (alpha kappa + (alpha + beta) s)) written in numpy, rtol 1e-9 (closed form, linearised law, chain DDE solve);
* gamma = 0 is the retarded analysis (no neutral terms at all), and gamma = 1e-12 through the neutral code
  gives the same roots to 1e-9;
* the rightmost root of neutral rings against an explicit-Euler simulation of the linear neutral DDE (history
  buffer, dt = 1 ms): growth rate within 2e-3 1/s; the roots solve the hand-written characteristic equation;
* the string-stable region of ACC (N = 0) at sigma = 0.1 s grows with gamma (counted on a grid with the
  hand-written |T|), and the package's chart counts agree with that count within 2 pixels.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from controllers import ACC, ATC, CCC, OVM
from sumo_vring.analysis.chain import LinearChain, chain_dde, chain_from_laws
from sumo_vring.analysis.charts import classify
from sumo_vring.analysis.closed_forms import t_acc
from sumo_vring.analysis.ego_chain import EgoChain
from sumo_vring.analysis.errors import AnalysisError
from sumo_vring.analysis.linearise import LinearLink, linearise, unchecked
from sumo_vring.analysis.roots import chain_spectrum
from analysis_helpers import P, chart, point
from sumo_vring.analysis.transfer import chain_tf, predecessor_tfs

V_STAR = 20.0
KAPPA = 0.6          # V'(h*) of the shipped range policy at 20 m/s (tests/analysis: linearised kappa = 0.6)
W = np.array([0.05, 0.3, 1.0, 2.5, 6.0, 30.0])


def t_hand(w, alpha, beta, kappa, sigma, gamma):
    s = 1j * np.asarray(w, float)
    e = np.exp(-s * sigma)
    return e * (gamma * s * s + beta * s + alpha * kappa) / (s * s + e * (alpha * kappa + (alpha + beta) * s))


def th_hand(w, alpha_h, beta_h, kappa_h, tau):
    return t_hand(w, alpha_h, beta_h, kappa_h, tau, 0.0)


# ---- (1) c_accel ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("gamma", [0.0, 0.1, 0.35, 1.0])
def test_c_accel_is_gamma(gamma):
    for law in (ACC(gamma=gamma), CCC(gamma=gamma, betas=(0.4, 0.2)), ATC(gamma=gamma)):
        assert abs(linearise(law, V_STAR).c_accel - gamma) <= 1e-9
    assert linearise(OVM(), V_STAR).c_accel == 0.0


def test_c_accel_of_array_gammas():
    g = np.array([[0.0, 0.2], [0.5, 0.9]])
    c = linearise(unchecked(ACC(), gamma=g), V_STAR).c_accel
    np.testing.assert_allclose(c, g, rtol=0, atol=1e-9)


# ---- (2) transfer functions ----------------------------------------------------------------------------------

@pytest.mark.parametrize("gamma, sigma", [(0.2, 0.6), (0.5, 0.3), (0.9, 0.1)])
def test_acc_link_tf_against_the_formula(gamma, sigma):
    a, b = 0.4, 0.5
    want = t_hand(W, a, b, KAPPA, sigma, gamma)
    np.testing.assert_allclose(t_acc(1j * W, a, b, KAPPA, sigma, gamma), want, rtol=1e-12)
    link = linearise(ACC(alpha=a, beta=b, sigma=sigma, gamma=gamma), V_STAR)
    np.testing.assert_allclose(predecessor_tfs(link, 1j * W)[0], want, rtol=1e-9)
    res = point("acc", dict(alpha=a, beta=b, sigma=sigma, gamma=gamma), 0, omegas=list(W))
    np.testing.assert_allclose(res.gain, np.abs(want), rtol=1e-9)
    assert abs(np.abs(want[-1]) - gamma) < 0.05       # |T(i w)| -> gamma: the neutral high-frequency gain


def test_head_to_tail_with_gamma_against_the_product():
    p = {**P, "gamma": 0.3}
    want = (t_hand(W, p["alpha"], p["beta"], p["kappa"], p["sigma"], 0.3)
            * th_hand(W, p["alpha_h"], p["beta_h"], p["kappa_h"], p["tau"]) ** 2)
    res = point("acc", {"gamma": 0.3}, 2, omegas=list(W))
    np.testing.assert_allclose(res.gain, np.abs(want), rtol=1e-9)


def test_chain_dde_with_gamma_vehicles_against_the_product():
    """Lead -> ACC(gamma 0.3) -> ACC(gamma 0.6, sigma 0.4) -> OVM: the DDE solve (neutral E and F terms)."""
    laws = [ACC(gamma=0.3), ACC(gamma=0.6, sigma=0.4, alpha=0.5), OVM()]
    chain = chain_from_laws(laws, V_STAR)
    ovm = linearise(OVM(), V_STAR)
    kh = ovm.c_h / OVM().alpha
    want = (t_hand(W, 0.4, 0.5, KAPPA, 0.6, 0.3) * t_hand(W, 0.5, 0.5, KAPPA, 0.4, 0.6)
            * th_hand(W, OVM().alpha, OVM().beta, kh, OVM().tau))
    np.testing.assert_allclose(chain_tf(chain, 1j * W), want, rtol=1e-9)


def test_chain_dde_with_gamma_and_no_delay():
    """sigma = 0: (I - E_0) x' = ... is premultiplied; G is still the product of the link TFs."""
    chain = LinearChain((LinearLink(0.24, -0.9, (0.5,), (), 0.0, True, 0.4),
                         LinearLink(0.24, -0.9, (0.5,), (), 0.0, True, 0.7)))
    want = t_hand(W, 0.4, 0.5, KAPPA, 0.0, 0.4) * t_hand(W, 0.4, 0.5, KAPPA, 0.0, 0.7)
    np.testing.assert_allclose(chain_tf(chain, 1j * W), want, rtol=1e-9)


# ---- (3) gamma = 0 -------------------------------------------------------------------------------------------

def test_gamma_zero_is_the_retarded_analysis():
    link = linearise(ACC(gamma=0.0), V_STAR)
    assert link.c_accel == 0.0 and not link.neutral
    dde = chain_dde(chain_from_laws([ACC(), OVM(), OVM()], V_STAR))
    assert dde.e == () and dde.f == () and dde.f0 is None
    a = point("atc", {}, 3, omegas=[0.5]).to_dict()
    b = point("atc", {"gamma": 0.0}, 3, omegas=[0.5]).to_dict()
    assert a == b


@pytest.mark.parametrize("laws", [[ACC()] * 5, [ACC(), ACC(alpha=0.5), OVM(), ACC(sigma=0.4)]],
                         ids=["homogeneous", "mixed"])
def test_tiny_gamma_through_the_neutral_code_gives_the_retarded_roots(laws):
    retarded = chain_from_laws(laws, V_STAR, ring=True)
    r0 = chain_spectrum(retarded, 6).roots
    # (linearise rounds |c| < 1e-9 to 0, so the tiny gamma is set on the links themselves)
    chain = LinearChain(tuple(replace(l, c_accel=1e-12) if isinstance(law, ACC) else l
                              for l, law in zip(retarded.links, laws)), (), True)
    assert chain_dde(chain).neutral
    r1 = chain_spectrum(chain, 6).roots
    np.testing.assert_allclose(r1, r0, rtol=0, atol=1e-9)


# ---- (4) neutral rings against a simulation ------------------------------------------------------------------

def simulate_ring(links, dt, t_end, seed=0):
    """Explicit Euler of v_k'(t) = c_h h_k + c_v v_k + c_a v_{k-1} + gamma v_{k-1}' (all at t - tau_k),
    h_k' = v_{k-1} - v_k, vehicle 0 following vehicle n - 1; history constant, sum h = 0 (no trivial mode).
    Returns (t, |x(t)|)."""
    n = len(links)
    ch = np.array([l.c_h for l in links])
    cv = np.array([l.c_v for l in links])
    ca = np.array([l.c_ahead[0] for l in links])
    g = np.array([l.c_accel for l in links])
    d = np.array([int(round(l.delay / dt)) for l in links])
    assert np.allclose(d * dt, [l.delay for l in links])
    steps, top = int(round(t_end / dt)), int(d.max())
    rng = np.random.default_rng(seed)
    h = np.zeros((steps + top + 1, n))
    v = np.zeros_like(h)
    a = np.zeros_like(h)
    h0 = rng.normal(size=n)
    h[:top + 1] = h0 - h0.mean()
    v[:top + 1] = rng.normal(size=n)
    idx = np.arange(n)
    up = (idx - 1) % n
    for i in range(top, top + steps):
        j = i - d
        a[i] = ch * h[j, idx] + cv * v[j, idx] + ca * v[j, up] + g * a[j, up]
        v[i + 1] = v[i] + dt * a[i]
        h[i + 1] = h[i] + dt * (v[i, up] - v[i])
    return (np.arange(h.shape[0]) - top) * dt, np.sqrt((h ** 2).sum(1) + (v ** 2).sum(1))


def growth_rate(t, x, t1, t2, window):
    """ln of the envelope's ratio (maxima over a window before t1 and t2) over t2 - t1 [1/s]."""
    m1 = x[(t > t1 - window) & (t <= t1)].max()
    m2 = x[(t > t2 - window) & (t <= t2)].max()
    return float(np.log(m2 / m1) / (t2 - t1))


RINGS = {
    "5 ACC gamma 0.9 (unstable)": [ACC(gamma=0.9)] * 5,
    "5 ACC gamma 0.5": [ACC(gamma=0.5)] * 5,
    "4 ACC, mixed gamma and sigma, 1 OVM": [ACC(gamma=0.6, sigma=0.6), ACC(gamma=0.3, sigma=0.4, alpha=0.5), OVM(),
                                            ACC(gamma=0.8, sigma=0.5), ACC(gamma=0.7, sigma=0.3, beta=0.3)],
}


@pytest.mark.parametrize("name", list(RINGS))
def test_neutral_ring_rightmost_root_against_a_simulation(name):
    chain = chain_from_laws(RINGS[name], V_STAR, ring=True)
    spec = chain_spectrum(chain, 6)
    lam = spec.roots[0]
    t, x = simulate_ring(chain.links, 1e-3, 80.0)
    rate = growth_rate(t, x, 50.0, 80.0, 6.0)
    assert abs(rate - lam.real) < 2e-3, (rate, lam)
    # the neutral asymptote: ln|prod gamma| / sum sigma around the ring, -inf with a human in it
    gammas = [l.c_accel for l in chain.links]
    want = -np.inf if 0.0 in gammas else np.log(np.prod(gammas)) / sum(l.delay for l in chain.links)
    assert spec.neutral == pytest.approx(want, rel=1e-12) if np.isfinite(want) else spec.neutral == -np.inf


def test_homogeneous_neutral_ring_roots_solve_the_mode_equation():
    """Each root solves s^2 + e (c_h - c_v s) = omega_k^-1 e (gamma s^2 + c_a s + c_h) for some mode k."""
    m = 5
    chain = chain_from_laws([ACC(gamma=0.5)] * m, V_STAR, ring=True)
    l = chain.links[0]
    for s in chain_spectrum(chain, 8).roots:
        e = np.exp(-s * l.delay)
        f = [s * s + e * (l.c_h - l.c_v * s) - e * (l.c_accel * s * s + l.c_ahead[0] * s + l.c_h)
             * np.exp(-2j * np.pi * k / m) for k in range(m)]
        assert min(abs(v) for v in f) < 1e-9 * max(1.0, abs(s) ** 2)


def test_a_ring_of_gamma_one_is_refused():
    chain = chain_from_laws([ACC(gamma=1.0)] * 4, V_STAR, ring=True)
    with pytest.raises(AnalysisError, match="neutral part is not stable"):
        chain_spectrum(chain, 1)


def test_neutral_ring_chart_agrees_with_the_roots():
    """Argument principle (charts, neutral omega_end) against the root finder, pixel by pixel: an ego ACC with
    (beta, gamma) on the axes followed by 5 ACC vehicles with gamma = 0.6 around a ring."""
    x, y = np.linspace(0.0, 1.0, 9), np.linspace(0.0, 0.95, 8)
    bb, gg = np.meshgrid(x, y)
    ego = linearise(unchecked(ACC(), beta=bb, gamma=gg), V_STAR)
    other = linearise(ACC(gamma=0.6), V_STAR)
    grid = classify(EgoChain(ego, (), (other,) * 5, (), True, "acc"), ("beta", "gamma"), x, y)
    for i, g in enumerate(y):
        for j, b in enumerate(x):
            links = (linearise(ACC(beta=b, gamma=g), V_STAR),) + (other,) * 5
            lam = chain_spectrum(LinearChain(links, (), True), 1).roots[0]
            assert grid.classes[i, j] == (2 if lam.real < 0 else 0), (b, g, lam)


# ---- (5) the string-stable region ----------------------------------------------------------------------------

def test_gamma_enlarges_the_string_stable_region_at_a_small_delay():
    """ACC, N = 0, sigma = 0.1 s, (beta, alpha) in [0, 2] x [0.01, 1.5]: pixels with sup |T(i w)| <= 1 (hand
    computed on w in [1e-3, 2 pi]; every pixel is plant stable there) grow with gamma = 0, 0.2, 0.4; the
    package's string-stable counts agree within 2 pixels (a boundary pixel's refined peak)."""
    x, y = np.linspace(0.0, 2.0, 41), np.linspace(0.01, 1.5, 31)
    w = np.concatenate([np.geomspace(1e-3, 0.1, 100), np.linspace(0.1, 2 * np.pi, 3000)])
    bb, aa = np.meshgrid(x, y)
    counts = []
    for g in (0.0, 0.2, 0.4):
        mag = np.abs(t_hand(w[None, None, :], aa[..., None], bb[..., None], KAPPA, 0.1, g)).max(axis=-1)
        hand = int((mag <= 1.0 + 1e-12).sum())
        grid = chart("acc", ("beta", "alpha"), x, y, 0, dict(sigma=0.1, gamma=g))
        assert (grid.classes >= 1).all()
        assert abs(int((grid.classes == 2).sum()) - hand) <= 2
        counts.append(hand)
    assert counts[0] < counts[1] < counts[2], counts


# ---- the CLI -------------------------------------------------------------------------------------------------

def test_cli_point_and_chart_of_a_scenario_with_gamma(tmp_path, capsys):
    """fig5-atc with gamma = 0.3 on its CAV: point and chart --scenario run (before issue 9: refused)."""
    import json
    from pathlib import Path
    from sumo_vring.analysis.__main__ import main
    root = Path(__file__).resolve().parents[2]
    text = (root / "sumo_vring" / "presets" / "fig5-atc.toml").read_text().replace('law = "atc"',
                                                                                   'law = "atc"\ngamma = 0.3')
    assert "gamma = 0.3" in text
    path = tmp_path / "gamma.toml"
    path.write_text(text)
    assert main(["point", "--scenario", str(path), "--omega", "0.5"]) == 0
    with_gamma = json.loads(capsys.readouterr().out)
    assert main(["point", "--scenario", str(path), "--gamma", "0", "--omega", "0.5"]) == 0
    without = json.loads(capsys.readouterr().out)
    assert with_gamma["gain"] != without["gain"]
    assert main(["chart", "--scenario", str(path), "--size", "11", "--out", str(tmp_path / "chart")]) == 0
    assert main(["point", "--controller", "acc", "--gamma", "0.3", "--omega", "6"]) == 0
    out = json.loads(capsys.readouterr().out.splitlines()[-1])
    p = P
    assert out["gain"][0] == pytest.approx(abs(t_hand(6.0, p["alpha"], p["beta"], p["kappa"], p["sigma"], 0.3)),
                                           rel=1e-9)
