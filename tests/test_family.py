"""The controller family of Sec. 2 (issue 5, part 1): reductions, IDM, several CAVs, CCC's G(s) vs SUMO.

Reference values:
* eq. (CCC) with beta_2.. = 0 is eq. (ACC); eq. (CTC_multi) with one gain ahead is eq. (ATC_multi), with
  every gain behind 0 it is eq. (CCC); eq. (TC_multi) with zero gains is eq. (CC) (Sec. 2.3 remark
  "Relationships between control strategies"). speed_feedback skips zero gains, so these hold bit for bit.
* IDM (Treiber et al. 2000): u = 0 at the equilibrium h*(v) = s*(v,0)/sqrt(1-(v/v0)^4) and at standstill
  with h = s0; on a free road u = a (1 - (v/v0)^4), e.g. a 15/16 at v = v0/2.
* |G(i omega)| of the linearised chain (analysis.chain_tf) against a SUMO run with a small sinusoidal lead:
  the ratio of steady-state speed amplitudes tail/lead, within 3 % (the issue's tolerance). SUMO holds the
  delayed command over a step (ballistic update), an extra dt/2 of delay on average, so the analysis uses
  tau + dt/2 and sigma + dt/2 (see tests/test_sim_vs_analysis.py for the same correction).
"""

import numpy as np
import pytest

from controllers import ACC, ATC, CC, CCC, CTC, IDM, OVM, TC
from sumo_vring.analysis import chain_from_laws, chain_tf
from sumo_vring.engines.single import simulate
from sumo_vring.scenario import ScenarioError, Scenario, load_scenario, read_raw

RNG = np.random.default_rng(5)
H = RNG.uniform(4.0, 60.0, 200)
V = RNG.uniform(0.0, 32.0, (6, 200))   # own speed and neighbours, some above v_max = 30 m/s


# --------------------------------------------------------------------------------------------- pure laws
def test_ccc_with_zero_extra_gains_is_acc_bit_for_bit():
    acc = ACC(alpha=0.4, beta=0.5)
    ccc = CCC(alpha=0.4, betas=(0.5, 0.0, 0.0))
    assert np.array_equal(ccc.accel(H, V[0], (V[1], V[2], V[3])), acc.accel(H, V[0], (V[1],)))


def test_ctc_reduces_to_atc_and_ccc_bit_for_bit():
    atc = ATC(alpha=0.4, beta=0.5, beta_b=0.2)
    ctc = CTC(alpha=0.4, betas=(0.5, 0.0), betas_behind=(0.0, 0.2))
    assert np.array_equal(ctc.accel(H, V[0], (V[1], V[2]), (V[3], V[4])), atc.accel(H, V[0], (V[1],), (V[4],)))
    ccc = CCC(alpha=0.4, betas=(0.3, 0.2))
    ctc0 = CTC(alpha=0.4, betas=(0.3, 0.2), betas_behind=(0.0,))
    assert np.array_equal(ctc0.accel(H, V[0], (V[1], V[2]), (V[3],)), ccc.accel(H, V[0], (V[1], V[2])))


def test_atc_multi_list_gains():
    single = ATC(beta_b=0.2)
    listed = ATC(beta_b=[0.2])
    assert listed.beta_b == (0.2,) and listed.n_connected == 1 and single.n_connected == 1
    assert np.array_equal(listed.accel(H, V[0], (V[1],), (V[4],)), single.accel(H, V[0], (V[1],), (V[4],)))
    two = ATC(beta_b=(0.1, 0.0))
    assert two.n_connected == 2
    assert np.array_equal(two.accel(H, V[0], (V[1],), (V[4], V[5])),
                          ATC(beta_b=0.1).accel(H, V[0], (V[1],), (V[4],)))
    # ATC_multi is CTC with a single gain ahead, eq. (ATC_multi) vs eq. (CTC_multi)
    ctc = CTC(betas=(0.5,), betas_behind=(0.1, 0.15))
    assert np.array_equal(ATC(beta_b=(0.1, 0.15)).accel(H, V[0], (V[1],), (V[4], V[5])),
                          ctc.accel(H, V[0], (V[1],), (V[4], V[5])))
    with pytest.raises(ValueError, match=r"ATC.beta_b\[1\] = -0.1"):
        ATC(beta_b=(0.1, -0.1))


def test_tc_with_zero_gains_is_cc():
    assert np.array_equal(TC(betas_behind=(0.0, 0.0)).accel(H, V[0], (V[1],), (V[2], V[3])),
                          CC().accel(H, V[0], (V[1],)))


def test_idm_reference_values():
    idm = IDM()   # a = 0.73, b = 1.67, T = 1.6, s0 = 2, delta = 4, v0 = 30 m/s
    v = np.array([1.0, 5.0, 10.0, 20.0, 25.0, 29.0])
    h = idm.equilibrium_headway(v)
    np.testing.assert_allclose(idm.accel(h, v, (v,)), 0.0, atol=1e-12)   # equilibrium: u = 0
    np.testing.assert_allclose(h[3], (2.0 + 20.0 * 1.6) / np.sqrt(1.0 - (20.0 / 30.0) ** 4), rtol=1e-15)
    assert float(idm.accel(2.0, 0.0, (0.0,))) == pytest.approx(0.0, abs=1e-15)   # standstill at s0
    assert float(idm.accel(1e12, 15.0, (15.0,))) == pytest.approx(0.73 * 15.0 / 16.0, rel=1e-12)  # free road
    # approaching a slower leader brakes harder than following an equally fast one; a faster leader
    # does not make the desired gap negative (max(0, .) of Treiber & Kesting)
    assert idm.accel(30.0, 20.0, (15.0,)) < idm.accel(30.0, 20.0, (20.0,))
    assert float(idm.desired_gap(20.0, -100.0)) == 2.0
    assert idm.equilibrium_headway(30.0) == np.inf


def test_idm_in_a_scenario_and_bad_policy_key():
    raw, _ = read_raw("fig1a")
    raw["human"] = {"law": "idm", "T": 1.2, "v_max": 32.0}
    sc = Scenario.from_dict(raw)
    law = sc.vehicles[1].law
    assert isinstance(law, IDM) and law.T == 1.2 and law.v0 == 32.0 and law.delay == 0.8
    raw["human"]["h_go"] = 50.0
    with pytest.raises(ScenarioError, match=r"unknown key 'h_go'"):
        Scenario.from_dict(raw)


# --------------------------------------------------------------------------------------------- SUMO
def _ccc_scenario(betas, overrides=()):
    return load_scenario("ccc", [f"cav.betas={list(betas)}", "duration=30", *overrides])


def test_ccc_scenario_with_zero_gains_equals_acc_in_sumo():
    ccc = simulate(_ccc_scenario([0.5, 0.0, 0.0]))
    acc = simulate(_acc_version())
    assert ccc.status == acc.status == "ok"
    assert np.array_equal(ccc.position, acc.position) and np.array_equal(ccc.accel_cmd, acc.accel_cmd)


def _acc_version() -> Scenario:
    raw, _ = read_raw("ccc")
    raw["duration"] = 30.0
    cav = next(e for e in raw["vehicles"] if e["id"] == "cav")
    cav.pop("betas")
    cav.update(law="acc", beta=0.5)
    return Scenario.from_dict(raw)


def test_several_cavs_each_follow_their_own_law():
    """Two traffic-controlling CAVs (ATC_multi and CTC) and a CCC CAV in one chain: each command equals
    its law evaluated on the recorded SUMO snapshot (same step, same arithmetic: 1e-12 m/s^2)."""
    raw = {"name": "three-cavs", "duration": 20.0, "vehicles": [
        {"id": "lead", "role": "lead"}, {"id": "chv0", "role": "CHV"},
        {"id": "c1", "role": "CAV", "law": "ccc", "betas": [0.3, 0.2]},
        {"id": "c2", "role": "CAV", "law": "atc", "beta_b": [0.1, 0.1], "connected": ["chv1", "chv2"]},
        {"id": "hv", "role": "HV", "count": 2}, {"id": "chv1", "role": "CHV"},
        {"id": "c3", "role": "CAV", "law": "ctc", "betas": [0.4, 0.1], "betas_behind": [0.2],
         "connected": ["chv2"]},
        {"id": "hv_b", "role": "HV", "count": 2}, {"id": "chv2", "role": "CHV"}]}
    sc = Scenario.from_dict(raw)
    r = simulate(sc)
    assert r.status == "ok"
    ids = sc.ids
    for cav in ("c1", "c2", "c3"):
        i = ids.index(cav)
        law = sc.vehicles[i].law
        ahead = [r.speed[:, i - m] for m in range(1, law.n_ahead + 1)]
        behind = [r.speed[:, ids.index(c)] for c in sc.vehicles[i].connected]
        expect = law.accel(r.headway[:, i], r.speed[:, i], ahead, behind)
        np.testing.assert_allclose(r.accel_cmd[:, i], expect, rtol=0, atol=1e-12)
    assert set(r.mode) == {"c2", "c3"} and r.feedback_missing_s == {"c2": 0.0, "c3": 0.0}


# The CCC head-to-tail gain against a SUMO run: tests/test_sim_vs_analysis.py (preset 'ccc').


# --------------------------------------------------------------------------------------------- bad input
def test_gain_vector_must_match_the_connected_vehicles():
    with pytest.raises(ScenarioError, match=r"vehicles\[cav\].connected = \['chv5', 'chv10'\]: law tc needs "
                                            r"exactly 3 connected"):
        load_scenario("tc", ["cav.betas_behind=[0.1, 0.1, 0.1]"])
    with pytest.raises(ScenarioError, match=r"vehicles\[cav\]: law ccc reads 5 vehicle\(s\) ahead but only 4"):
        load_scenario("ccc", ["cav.betas=[0.1, 0.1, 0.1, 0.1, 0.1]"])


def test_connected_vehicle_must_be_behind():
    with pytest.raises(ScenarioError, match=r"vehicles\[cav\].connected: 'chv_ahead' must be behind 'cav'"):
        load_scenario("ctc", ["cav.connected=['chv_ahead', 'chv10']"])


# --------------------------------------------------------------------------------------------- analysis
def test_analysis_covers_heterogeneous_humans_idm_and_tc():
    """Gamma(s) of a heterogeneous human chain is the product of the individual T_H,n (paper, after
    eq. HV_H2TTF); every law's link TF has T(0) = 1 (V(h*) = v*: a steady speed change passes unchanged)."""
    from sumo_vring.analysis import t_h
    humans = [OVM(alpha=0.1, beta=0.6, tau=0.8), OVM(alpha=0.12, beta=0.5, tau=0.7), OVM(alpha=0.08, beta=0.7, tau=0.9)]
    s = 1j * np.linspace(0.05, 2.0, 40)
    product = np.ones_like(s)
    for law in humans:
        kappa = float(law.policy.slope(law.equilibrium_headway(20.0)))
        product = product * t_h(s, law.alpha, law.beta, kappa, law.tau)
    # linearise() uses central differences (step 1e-4 on a quadratic policy: exact up to rounding ~1e-10)
    np.testing.assert_allclose(chain_tf(chain_from_laws(humans, 20.0), s), product, rtol=1e-8)
    for law in (IDM(), CC(), CCC(betas=(0.3, 0.2)), OVM()):
        followers = [OVM(), OVM(), law] if law.n_ahead > 1 else [law]
        assert abs(chain_tf(chain_from_laws(followers, 20.0), 1e-9j) - 1.0) < 1e-6
    tc = load_scenario("tc")   # Fig. 8 last row: TC with connected vehicles behind (virtual ring)
    followers = tc.vehicles[1:]
    ids = [v.id for v in followers]
    behind = [[ids.index(c) for c in v.connected] for v in followers]
    g = chain_tf(chain_from_laws([v.law for v in followers], tc.v_star, behind=behind), 1j * np.array([1e-9, 0.5]))
    assert abs(g[0] - 1.0) < 1e-6 and np.isfinite(g[1])
