"""``python -m sumo_vring.design --ring-cav``: CAVs reading the next CAV behind (the open world's ``pick = "cav"``),
M + 1 vehicles behind in the period model, so that the CAVs and the humans between them are one virtual ring.

* The factor per period: with CAV speeds C_j (j increasing upstream), C_j = T_F T_H^M C_{j-1} + T_B T_H^N C_j
  + T_R C_{j+1}; a Bloch wave C_j = z^j C_0 solves T_R z^2 - (1 - T_B T_H^N) z + T_F T_H^M = 0. Written here
  from the closed forms of eqs. (HV_TF), (ATC_TF) (tests/test_design.py's, with T_R = beta_R s / D and beta_R in
  D), solved with numpy's polynomial roots, the root of smaller modulus equals the design's factor to rtol 1e-7
  (the linearisation's central-difference slopes).
* That root is the physical one: in the analysis' straight platoon of 12 CAVs reading the next CAV behind
  (``platoon_ring.platoon_chain(ring=False)``, its humans the shipped highway's), the ratio of consecutive CAVs'
  speeds C_{j+1} / C_j equals it up to the wave reflected at the tail, which decays by |z_u / z_d| per period
  towards the head (the tolerance is that bound); the other root z_d is far from it; and so is the ratio of the
  head-to-tail gains of the platoons of 12 and 11 CAVs.
* The ring of K periods: every root s of the analysis' ring (root finder) solves 1 - T_B T_H^N - T_F T_H^M / w
  - T_R w = 0 with w^K = 1 (closed forms, residual < 1e-6), and the in-phase mode w = 1 does not depend on beta_R.
* Plant stability: the straight platoon whose last CAV's term reads no one (the tridiagonal Toeplitz platoon,
  ``platoon_links(held_last=True)``) has its roots where 1 - 4 cos^2(pi k / (K + 1)) rho G_0 = 0 (closed forms);
  the design's test (:func:`branch_crossed`, the two Bloch roots meeting on the axis) says which of the periods
  give a platoon of 8 plant-unstable (the root finder).
* The written table (pick "cav", alone and with the edge term) is accepted pasted and as --set flags and runs 90 s
  in SUMO (libsumo) on the shipped highway at 10 % CAVs, its connected terms live part of the time.
"""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from sumo_vring.analysis.chain import chain_dde
from sumo_vring.analysis.linearise import linearise
from sumo_vring.analysis.platoon_ring import platoon_chain, platoon_links
from sumo_vring.analysis.roots import chain_spectrum
from sumo_vring.analysis.transfer import chain_tf
from sumo_vring.design import humans
from sumo_vring.design.model import load
from sumo_vring.design.search import (OMEGA_MAX, OMEGA_MIN, PLANT_OMEGA, Candidate, branch_crossed, evaluate, factor,
                                      gain_curve)
from test_design import ALPHA_H, BETA_H, TAU, human_slope, human_tf, policy_closed_form
from design_helpers import check_pasted_and_flagged

ROOT = Path(__file__).resolve().parents[1]
M = 9
SIGMA = 0.6
#: the next CAV behind alone (ATC's one term reads it)
RING = Candidate("linear", 2.5, 36.753, 30.0, 0.2, 0.8, 0.0, 0.2, 0, 0.0, 0.4)
#: the 2nd vehicle behind (beta_B) and the next CAV behind (beta_R)
BOTH = Candidate("quadratic", 2.5, 55.0, 30.0, 0.05, 0.6, 0.1, 0.4, 2, 0.0, 0.1)
OMEGA = np.concatenate([np.geomspace(OMEGA_MIN, 0.1, 2000), np.linspace(0.1, OMEGA_MAX, 10000)])


@pytest.fixture(scope="module")
def shipped():
    return humans(load("highway-onramp"))


def closed_links(c: Candidate, v: float, s):
    """(T_F, T_B T_H^N, T_R, T_H) at complex s: eqs. (HV_TF), (ATC_TF), D with every gain on a connected vehicle."""
    s = np.asarray(s, dtype=complex)
    k_h = human_slope(v)
    t_h = (BETA_H * s + ALPHA_H * k_h) / (s * s * np.exp(s * TAU) + (ALPHA_H + BETA_H) * s + ALPHA_H * k_h)
    _, kappa = policy_closed_form(c.shape, c.h_st, c.h_go, c.v_max, v)
    bb = c.beta_b if c.reads_behind else 0.0
    den = s * s * np.exp(s * SIGMA) + (c.alpha + c.beta + bb + c.beta_a + c.beta_r) * s + c.alpha * kappa
    t_f = (c.gamma * s * s + c.beta * s + c.alpha * kappa) / den
    return t_f, bb * s / den * t_h ** c.behind, c.beta_r * s / den, t_h


def closed_roots(c: Candidate, v: float, s) -> tuple[np.ndarray, np.ndarray]:
    """(z_u, z_d): the roots of T_R z^2 - (1 - T_B T_H^N) z + T_F T_H^M = 0 at each s, by modulus."""
    t_f, loop, t_r, t_h = closed_links(c, v, s)
    pairs = [np.roots([a, b, cc]) for a, b, cc in zip(t_r, -(1.0 - loop), t_f * t_h ** M)]
    pairs = np.array([sorted(p, key=abs) for p in pairs])
    return pairs[:, 0], pairs[:, 1]


@pytest.mark.parametrize("c", [RING, BOTH], ids=["ring", "behind+ring"])
@pytest.mark.parametrize("v", [1.92, 14.8, 27.0])
def test_the_factor_is_the_smaller_root_of_the_bloch_quadratic(shipped, c, v):
    s = 1j * OMEGA[::20]
    z_u, _ = closed_roots(c, v, s)
    hl = linearise(shipped[0].law, v)
    z = factor(linearise(c.law(SIGMA), v), hl, M, c.behind, False, True, s)
    # the same rational functions of exp(-s sigma), exp(-s tau); the slopes by central differences: rtol 1e-7
    np.testing.assert_allclose(z, z_u, rtol=1e-7)
    np.testing.assert_allclose(gain_curve(c, shipped[0], v, SIGMA, M, s.imag), np.abs(z_u), rtol=1e-7)


@pytest.mark.parametrize("v", [5.0, 20.0])
def test_the_factor_is_the_ratio_of_consecutive_cavs_in_a_long_platoon(shipped, v):
    """The analysis' straight platoon of K = 12 CAVs reading the next CAV behind, n = M humans between (its
    default humans, the shipped highway's OVM; the CAV's slope kappa = V'(h*) of the candidate's policy): the
    speeds C_j solve the chain's linear system at each s. C_j = A z_u^j + B z_d^j between the ends, with B z_d^j
    the wave reflected at the tail: |C_{j+1} / C_j / z_u - 1| <= 4 |z_u / z_d|^(K - 2 - j) (the reflection
    relative to the incident wave is at most of order 1 at the tail, and shrinks by |z_u / z_d| per period),
    plus 1e-9 for the round-off of the 240-state solve where that bound is below it."""
    from controllers import registry
    assert shipped[0].law == registry.get(registry.default_for("HV")).cls()
    c, k = RING, 12
    _, kappa = policy_closed_form(c.shape, c.h_st, c.h_go, c.v_max, v)
    values = {"alpha": c.alpha, "beta": c.beta, "beta_b": c.beta_r, "gamma": c.gamma, "sigma": SIGMA,
              "kappa": float(kappa)}
    s = 1j * np.array([0.02, 0.1, 0.3, 0.5, 0.7, 1.0, 1.5, 3.0])
    dde = chain_dde(platoon_chain("atc", M, k, values, ring=False, v_star=v))
    x = np.linalg.solve(dde.char_matrix(s), dde.input_vector(s)[..., None])[..., 0]
    cav = x[:, [2 * j * (M + 1) + 1 for j in range(k)]]        # (headway, speed) per vehicle: the CAVs' speeds
    z_u, z_d = closed_roots(c, v, s)
    hl = linearise(shipped[0].law, v)
    z = factor(linearise(c.law(SIGMA), v), hl, M, 0, False, True, s)
    np.testing.assert_allclose(z, z_u, rtol=1e-7)
    q = np.abs(z_u / z_d)
    assert np.all(q < 0.5)                                     # the two waves are well apart here
    for j in range(k // 2):
        err = np.abs(cav[:, j + 1] / cav[:, j] / z - 1.0)
        assert np.all(err <= 4.0 * q ** (k - 2 - j) + 1e-9), (j, err, q)      # + the solve's round-off
        assert np.all(np.abs(cav[:, j + 1] / cav[:, j] - z_d) > 0.5 * np.abs(z_d))     # not the other root
    # and the head-to-tail gain per period: G_K / G_(K-1) of the analysis' platoons of 12 and 11 CAVs (both end
    # with a tail reflection, the same at both lengths up to |z_u / z_d|^(K - 2))
    g = [chain_tf(platoon_chain("atc", M, kk, values, ring=False, v_star=v), s) for kk in (k - 1, k)]
    assert np.all(np.abs(g[1] / g[0] / z - 1.0) <= 4.0 * q ** (k - 2) + 1e-9)


@pytest.mark.parametrize("c", [RING, BOTH], ids=["ring", "behind+ring"])
def test_every_root_of_the_ring_of_periods_is_a_bloch_mode(shipped, c):
    """A ring of K = 3 periods (platoon_links, ring=True): C_j = w^j C_0, w^3 = 1, at every root s; the roots of
    the in-phase mode w = 1 solve the same equation with beta_R doubled (its term beta_R (v_{j+1} - v_j) vanishes
    when every CAV moves alike)."""
    import dataclasses
    k, v = 3, 14.8
    hl = linearise(shipped[0].law, v)
    terms = ((c.behind,) if c.reads_behind else ()) + ("cav",)
    roots = chain_spectrum(platoon_links(linearise(c.law(SIGMA), v), hl, M, k, True, terms), 8).roots
    ws = np.exp(2j * np.pi * np.arange(k) / k)
    doubled = dataclasses.replace(c, beta_r=2 * c.beta_r)
    checked = in_phase = 0
    for s in roots:
        if abs(s) < 1e-6:                 # the ring's trivial root (a uniform shift of the positions)
            continue
        t_f, loop, t_r, t_h = (complex(x[0]) for x in closed_links(c, v, np.array([s])))
        res = [abs(1.0 - loop - t_f * t_h ** M / w - t_r * w) for w in ws]
        # |1 - ...| is O(1) away from a root; a Newton-refined root leaves round-off and the linearisation's
        # central differences (relative 1e-10 in the coefficients)
        assert min(res) < 1e-6, (s, res)
        checked += 1
        if int(np.argmin(res)) == 0:
            t_f, loop, t_r, t_h = (complex(x[0]) for x in closed_links(doubled, v, np.array([s])))
            assert abs(1.0 - loop - t_f * t_h ** M - t_r) < 1e-6
            in_phase += 1
    assert checked >= 5 and in_phase >= 1


@pytest.mark.parametrize("c, v, crossed", [(RING, 14.8, True), (RING, 27.0, False), (BOTH, 1.92, True),
                                           (BOTH, 14.8, False)])
def test_plant_stability_is_the_toeplitz_platoon(shipped, c, v, crossed):
    """The platoon of K periods whose last CAV reads no CAV behind: R C_j = num C_{j-1} + back C_{j+1}, a
    tridiagonal Toeplitz system, so each root s solves 1 - 4 cos^2(pi k / (K + 1)) rho G_0 = 0 for some k, with
    rho G_0 = T_R T_F T_H^M / (1 - T_B T_H^N)^2 (closed forms; residual < 1e-6), or is a human's own root. As K
    grows the roots fill the curve where the two Bloch roots have equal modulus: the platoon of 8 is plant
    unstable where the design's test finds them meeting on the axis, and every platoon up to 8 is plant stable
    where it does not."""
    hl = linearise(shipped[0].law, v)
    ego = linearise(c.law(SIGMA), v)
    assert bool(branch_crossed(ego, hl, M, c.behind, False, PLANT_OMEGA)) == crossed
    terms = ((c.behind,) if c.reads_behind else ()) + ("cav",)
    for k in (2, 4, 8):
        spec = chain_spectrum(platoon_links(ego, hl, M, k, False, terms, held_last=True), 6)
        roots = spec.roots
        if k == 4:
            cos2 = np.cos(np.pi * np.arange(1, k + 1) / (k + 1)) ** 2
            # the roots Newton confirmed (a human's root, M K times over, leaves unconfirmed collocation copies)
            for s in roots[spec.verified]:
                t_f, loop, t_r, t_h = (complex(x[0]) for x in closed_links(c, v, np.array([s])))
                rho_g0 = t_r * t_f * t_h ** M / (1.0 - loop) ** 2
                # or a human's own root (T_H has a pole there: |1 / T_H| ~ 0)
                assert min(abs(1.0 - 4.0 * q * rho_g0) for q in cos2) < 1e-6 or abs(1.0 / t_h) < 1e-6, s
        if not crossed:
            assert roots[0].real < 0, (k, roots[0])
    assert (roots[0].real > 0) == crossed, roots[0]


@pytest.mark.parametrize("c", [RING, BOTH], ids=["ring", "behind+ring"])
def test_the_reported_suprema_are_the_closed_forms(shipped, c):
    """Where the period is plant stable (the two Bloch roots apart on the axis, z_u analytic there); where they
    meet, |z_u| has a cusp that a grid misses, and the design counts the speed as plant unstable anyway."""
    d = evaluate(c, shipped, (1.92, 14.8, 27.0), SIGMA, M)
    assert 0 < sum(r.plant_stable for r in d.results) < len(d.results)
    for r in d.results:
        hl = linearise(shipped[0].law, r.speed)
        crossed = bool(branch_crossed(linearise(c.law(SIGMA), r.speed), hl, M, c.behind, False, PLANT_OMEGA))
        assert r.plant_stable == (not crossed and r.rightmost < 0)
        if not r.plant_stable:
            continue
        z_u, _ = closed_roots(c, r.speed, 1j * OMEGA)
        g = np.abs(z_u)
        # refined supremum: never below the dense grid's maximum (its spacing), above it by < 1e-3
        assert g.max() - 1e-5 <= r.gain < g.max() + 1e-3, (r.speed, r.gain, g.max())
        t_f, loop, _, _ = closed_links(c, r.speed, 1j * OMEGA)          # the next CAV held, beta_R in D
        assert r.own_gain == pytest.approx(np.abs(t_f / (1.0 - loop)).max(), abs=1e-3)
        assert r.own_bound == pytest.approx(np.abs(human_tf(r.speed, OMEGA)).max(), abs=1e-3)


def _run(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "sumo_vring.design", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=1800)


@pytest.mark.parametrize("behind", ["2", None], ids=["behind+ring", "ring"])
def test_the_written_table_with_the_next_cav_behind_loads_and_runs_in_sumo(tmp_path, behind):
    out = tmp_path / "cav.toml"
    # --ring-cav 0.3 alone: every candidate reads the next CAV behind; "--behind 2" or the default positions
    args = ["highway-onramp", "--speeds", "5,12,28", "--ring-cav", "0.3", "--no-refine", "--out", str(out)]
    proc = _run(*args, *(["--behind", behind] if behind else []))
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "beta_r=0.3 (the next CAV behind, pick = 'cav')" in proc.stdout
    table = tomllib.loads(out.read_text())["types"][0]
    conn = table["connected"]
    assert table["law"] == "atc"
    if isinstance(conn["behind"], list):
        assert conn["pick"] == ["edge", "cav"] and conn["behind"][1] == 1 and table["beta_b"][-1] == 0.3
    else:
        assert conn == {"behind": 1, "pick": "cav", "range": 300.0} and table["beta_b"] == 0.3
    check_pasted_and_flagged(proc.stdout, out, tmp_path, "ring", 90, "cav", 0.3)
