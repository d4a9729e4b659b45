"""``python -m sumo_vring.design`` with the CAV ahead in the design space (issue 16 §2-3): a CAV that reads, besides
the N-th vehicle behind, the CAV ahead (the previous period's CAV, M + 1 vehicles ahead) with its own gain beta_A
(eq. ATC_multi, ``beta_b = [beta_B, beta_A]``, ``pick = [.., "cav-ahead"]``).

* The period: with C_j the CAV of period j, C_j = T_F T_H^M C_{j-1} + T_B T_H^N C_j + T_A C_{j-1}, so one period
  is G = (T_F T_H^M + T_A) / (1 - T_B T_H^N), T_A = beta_A s / D sharing ATC's D (eq. ATC_TF with the gains
  behind summed). The design's G is checked against this closed form written here (tests/test_design.py's
  period_gain), against the analysis' straight platoon of CAVs reading the CAV ahead
  (:func:`sumo_vring.analysis.platoon_ring.platoon_chain`, ``ahead=True``: its head-to-tail G_K = T_H^n (T_F +
  T_A) z^(K - 1), so G_3 / G_2 = z, the per-unit factor), and on the ring of K such periods: every root s of
  the ring (the analysis' root finder) has G(s) = w with w^K = 1 (the Bloch modes C_j = w^j C_0).
* The written table (beta_b list, pick list) is accepted by the scenario pasted as written and as --set flags,
  and runs in SUMO (libsumo) with the CAV-ahead term live.
"""

from __future__ import annotations

import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from sumo_vring.analysis.ego_chain import EgoChain
from sumo_vring.analysis.linearise import linearise
from sumo_vring.analysis.platoon_ring import platoon_chain, platoon_point
from sumo_vring.analysis.roots import chain_spectrum
from sumo_vring.analysis.transfer import chain_tf
from sumo_vring.design import humans
from sumo_vring.design.model import load
from sumo_vring.design.search import OMEGA_MAX, OMEGA_MIN, Candidate, _period, evaluate, gain_curve, period_gain
from test_design import period_gain as closed_form, policy_closed_form, own_response, human_tf
from design_helpers import check_pasted_and_flagged

ROOT = Path(__file__).resolve().parents[1]
M = 9
SIGMA = 0.6
#: both terms: the 2nd vehicle behind (beta_B) and the CAV ahead (beta_A)
BOTH = Candidate("quadratic", 2.5, 55.0, 30.0, 0.05, 0.6, 0.1, 0.4, 2, 0.2)
#: the CAV ahead alone (the ATC's one term reads it)
AHEAD = Candidate("linear", 2.5, 36.753, 30.0, 0.2, 0.8, 0.0, 0.2, 0, 0.3)
OMEGA = np.concatenate([np.geomspace(OMEGA_MIN, 0.1, 2000), np.linspace(0.1, OMEGA_MAX, 10000)])


@pytest.fixture(scope="module")
def shipped():
    return humans(load("highway-onramp"))


@pytest.mark.parametrize("c", [BOTH, AHEAD], ids=["behind+ahead", "ahead"])
@pytest.mark.parametrize("v", [1.92, 14.8, 27.0])
def test_the_period_with_the_cav_ahead_is_the_closed_form(shipped, c, v):
    # the same rational functions of exp(-s sigma), exp(-s tau); the linearisation's slopes are the policies'
    # derivatives by central differences (relative ~1e-8), hence rtol 1e-7
    np.testing.assert_allclose(gain_curve(c, shipped[0], v, SIGMA, M, OMEGA), closed_form(c, SIGMA, M, v, OMEGA),
                               rtol=1e-7)


@pytest.mark.parametrize("c", [BOTH, AHEAD], ids=["behind+ahead", "ahead"])
def test_the_reported_suprema_are_the_closed_forms(shipped, c):
    d = evaluate(c, shipped, (1.92, 14.8, 27.0), SIGMA, M)
    for r in d.results:
        g = closed_form(c, SIGMA, M, r.speed, OMEGA)
        # refined supremum: never below the dense grid's maximum (its spacing), above it by < 1e-3
        assert g.max() - 1e-5 <= r.gain < g.max() + 1e-3, (r.speed, r.gain, g.max())
        own = own_response(c, SIGMA, r.speed, OMEGA).max()
        assert r.own_gain == pytest.approx(own, abs=1e-3)
        assert r.own_bound == pytest.approx(np.abs(human_tf(r.speed, OMEGA)).max(), abs=1e-3)


@pytest.mark.parametrize("v", [5.0, 20.0])
def test_the_period_is_the_unit_factor_of_the_analysis_straight_platoon(shipped, v):
    """The analysis' platoon of K CAVs reading the CAV ahead, n = M humans between (its default humans, the
    shipped highway's OVM), the CAV's slope kappa = V'(h*) of the candidate's policy: G_3 / G_2 = z."""
    from controllers import registry
    assert shipped[0].law == registry.get(registry.default_for("HV")).cls()
    c = AHEAD
    _, kappa = policy_closed_form(c.shape, c.h_st, c.h_go, c.v_max, v)
    values = {"alpha": c.alpha, "beta": c.beta, "beta_b": c.beta_a, "gamma": c.gamma, "sigma": SIGMA,
              "kappa": float(kappa)}
    s = 1j * np.array([0.02, 0.1, 0.3, 0.7, 1.5, 3.0])
    g = [chain_tf(platoon_chain("atc", M, k, values, ring=False, v_star=v, ahead=True), s) for k in (2, 3)]
    np.testing.assert_allclose(g[1] / g[0], gain_curve(c, shipped[0], v, SIGMA, M, s.imag)
                               * np.exp(1j * np.angle(g[1] / g[0])), rtol=1e-7)
    hl = linearise(shipped[0].law, v)
    z = period_gain(_period(linearise(c.law(SIGMA), v), hl, M, c.behind, True), hl, M, s)
    np.testing.assert_allclose(z, g[1] / g[0], rtol=1e-7)       # the complex factor, not only its modulus


@pytest.mark.parametrize("c", [BOTH, AHEAD], ids=["behind+ahead", "ahead"])
def test_every_root_of_the_ring_of_periods_is_a_bloch_mode_of_the_period(shipped, c):
    """A ring of K = 3 periods (the design's period chain around a ring, EgoChain copies): C_j = w^j C_0 with
    w^3 = 1 gives G(s) = w at every root s (Newton-refined roots: residual 1e-6)."""
    k, v = 3, 14.8
    hl = linearise(shipped[0].law, v)
    ego = linearise(c.law(SIGMA), v)
    conn = ((c.behind,) if c.reads_behind else ()) + (-(M + 1),)
    ring = EgoChain(ego, (), (hl,) * M, conn, ring=True, copies=k).linear_chain()
    roots = chain_spectrum(ring, 8).roots
    zs = np.exp(2j * np.pi * np.arange(k) / k)
    straight = _period(ego, hl, M, c.behind, True)
    checked = 0
    for s in roots:
        if abs(s) < 1e-6:                 # the ring's trivial root (a uniform shift of the positions)
            continue
        g = complex(period_gain(straight, hl, M, np.array([s]))[0])
        assert min(abs(g - w) for w in zs) < 1e-6, (s, g)
        checked += 1
    assert checked >= 5
    if not c.reads_behind:                 # the analysis' own ring of CAVs reading the CAV ahead: the same ring
        _, kappa = policy_closed_form(c.shape, c.h_st, c.h_go, c.v_max, v)
        pt = platoon_point("atc", M, k, {"alpha": c.alpha, "beta": c.beta, "beta_b": c.beta_a, "gamma": c.gamma,
                                         "sigma": SIGMA, "kappa": float(kappa)}, v_star=v, ahead=True)
        assert pt.ring_root.real == pytest.approx(max(r.real for r in roots if abs(r) >= 1e-6), abs=1e-8)


def _run(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "sumo_vring.design", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=1800)


def test_the_written_table_with_the_cav_ahead_loads_and_runs_in_sumo(tmp_path):
    out = tmp_path / "cav.toml"
    # --ahead 0.3 alone: every candidate reads the CAV ahead
    proc = _run("highway-onramp", "--speeds", "5,12,28", "--behind", "2", "--ahead", "0.3", "--no-refine",
                "--out", str(out))
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "beta_a=0.3 (the CAV ahead, pick = 'cav-ahead')" in proc.stdout
    table = tomllib.loads(out.read_text())["types"][0]
    conn = table["connected"]
    assert table["law"] == "atc" and table["beta_b"][-1] == 0.3
    if isinstance(conn["behind"], list):
        assert conn["behind"] == [2, 1] and conn["pick"] == ["edge", "cav-ahead"] and len(table["beta_b"]) == 2
    else:
        assert conn == {"behind": 1, "pick": "cav-ahead", "range": 300.0}
    check_pasted_and_flagged(proc.stdout, out, tmp_path, "ahead", 120, "cav-ahead", 0.3)


def test_a_connected_term_ahead_must_name_a_vehicle_ahead(shipped):
    from sumo_vring.analysis.errors import AnalysisError
    hl = linearise(shipped[0].law, 20.0)
    ego = linearise(AHEAD.law(SIGMA), 20.0)
    with pytest.raises(AnalysisError, match=r"connected vehicle at distance 3 ahead, only 2 \(incl\. the lead\)"):
        EgoChain(ego, (hl,), (hl,) * 2, (-3,))
    with pytest.raises(AnalysisError, match=r"distance 6 ahead, only 5 besides the ego on the ring"):
        EgoChain(ego, (), (hl,) * 2, (-6,), ring=True, copies=2)
    assert EgoChain(ego, (hl,), (hl,) * 2, (-2,)).linear_chain().behind[1] == (-1,)     # the lead
