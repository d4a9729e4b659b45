"""V2X links (issue 5, part 3) in SUMO: ideal link = ideal ATC bit for bit, zero-order hold and delay,
fallback to ACC within one timeout of leaving range, seeded loss, dynamic choice, bad input.

Reference values come from the laws themselves: whatever the link delivers, the CAV's command must equal
its law (ATC, or ACC in fallback) evaluated on the recorded snapshot with the speed the link model says
was received -- the same arithmetic on the same numbers, so 1e-12 m/s^2.
"""
import numpy as np
import pytest

from controllers import ACC
from sumo_vring.engines import single
from sumo_vring.engines.single import simulate
from sumo_vring.scenario import Scenario, ScenarioError, load_scenario, read_raw

DT = 0.01


def _fig5(link=None, **top):
    raw, _ = read_raw("fig5-atc")
    raw.update(top)
    if link is not None:
        next(e for e in raw["vehicles"] if e["id"] == "cav")["link"] = link
    return Scenario.from_dict(raw)


def test_ideal_link_reproduces_ideal_atc_bit_for_bit(monkeypatch):
    """loss 0, period = step, no delay, unlimited range: identical to the plain ATC loop (no V2X layer)."""
    linked = simulate(_fig5({"loss": 0.0, "period": DT, "delay": 0.0}, duration=30.0))
    monkeypatch.setattr(single, "V2X", lambda *args: None)   # the loop without any link model
    plain = simulate(_fig5(duration=30.0))
    assert linked.status == plain.status == "ok"
    for field in ("position", "speed", "accel_cmd", "accel"):
        assert np.array_equal(getattr(linked, field), getattr(plain, field)), field
    assert set(linked.mode["cav"]) == {"atc"} and linked.feedback_missing_s == {"cav": 0.0}


def _atc_with_received(r, sc, received):
    i, law = 1, sc.vehicles[1].law
    return law.accel(r.headway[:, i], r.speed[:, i], (r.speed[:, 0],), (received,))


def test_zero_order_hold_and_communication_delay():
    """10 Hz messages, 0.05 s delay: at t_k the CAV uses v_CHV(t_g), t_g the newest multiple of 0.1 s with
    t_g + 0.05 <= t_k; before the first arrival the equilibrium history (v_CHV(0))."""
    sc = _fig5({"period": 0.1, "delay": 0.05, "timeout": 0.2}, duration=20.0)
    r = simulate(sc)
    assert r.status == "ok" and set(r.mode["cav"]) == {"atc"}
    k = np.arange(r.time.size)
    k_gen = np.floor((k - 5) / 10 + 1e-9).astype(int) * 10   # step of the newest message that has arrived
    chv = r.speed[:, -1]
    received = np.where(k_gen >= 0, chv[np.maximum(k_gen, 0)], chv[0])
    np.testing.assert_allclose(r.accel_cmd[:, 1], _atc_with_received(r, sc, received), rtol=0, atol=1e-12)
    # and the hold matters: the command differs from ideal ATC where the CHV's speed moved
    ideal = _atc_with_received(r, sc, chv)
    assert np.max(np.abs(ideal - r.accel_cmd[:, 1])) > 1e-4


def _range_scenario():
    """The CHV drifts out of a 140 m range while traffic speeds up 20 -> 25 m/s and back in as it slows."""
    raw = {"name": "v2x-range", "duration": 50.0, "v_star": 20.0,
           "lead": {"accel": [[0.0, 1.0], [5.0, 0.0], [20.0, -1.0], [25.0, 0.0]]},
           "vehicles": [{"id": "lead", "role": "lead"},
                        {"id": "cav", "role": "CAV", "law": "atc", "connected": ["chv"],
                         "link": {"range": 140.0, "period": 0.1, "timeout": 0.3}},
                        {"id": "hv", "role": "HV", "count": 3}, {"id": "chv", "role": "CHV"}]}
    return Scenario.from_dict(raw)


def test_fallback_within_one_timeout_of_leaving_range_and_back():
    sc = _range_scenario()
    r = simulate(sc)
    assert r.status == "ok"
    dist = r.position[:, 1] - r.position[:, -1]
    out = dist > 140.0
    k_leave = int(np.argmax(out))
    k_back = k_leave + int(np.argmax(~out[k_leave:]))
    assert 0 < k_leave < k_back < r.time.size - 1    # it does leave and come back
    mode = r.mode["cav"]
    k_fb = int(np.argmax(mode != "atc"))
    k_resume = k_fb + int(np.argmax(mode[k_fb:] == "atc"))
    # the last message left at t_g in (t_leave - period, t_leave]; fallback once it is older than the timeout
    assert 0.3 - 0.1 < (k_fb - k_leave) * DT <= 0.3 + DT
    # resumes with the first message generated back in range (period 0.1 s, no delay)
    assert 0 <= (k_resume - k_back) * DT <= 0.1
    assert set(mode[k_fb:k_resume]) == {"acc"}
    assert r.feedback_missing_s["cav"] == pytest.approx(np.count_nonzero(mode != "atc") * DT, abs=1e-9)
    # in fallback the CAV drives exactly ACC (beta_B taken as 0)
    law = sc.vehicles[1].law
    acc = ACC(alpha=law.alpha, beta=law.beta, sigma=law.sigma, policy=law.policy)
    seg = slice(k_fb, k_resume)
    np.testing.assert_allclose(r.accel_cmd[seg, 1], acc.accel(r.headway[seg, 1], r.speed[seg, 1], (r.speed[seg, 0],)),
                               rtol=0, atol=1e-12)


def test_lossy_preset_is_seeded_and_reports_missing_feedback():
    sc = load_scenario("v2x-lossy")
    r = simulate(sc)
    again = simulate(sc, engine="array")
    assert r.status == again.status == "ok"
    assert np.array_equal(r.mode["cav"], again.mode["cav"])      # same seed, same losses
    missing = r.feedback_missing_s["cav"]
    assert missing == pytest.approx(np.count_nonzero(r.mode["cav"] == "acc") * DT, abs=1e-9)
    assert 0.5 < missing < 10.0            # 20 % loss, two in a row needed: about 3 % of the 60 s
    other = simulate(load_scenario("v2x-lossy", ["cav.link.seed=2"]), engine="array")
    assert not np.array_equal(other.mode["cav"], r.mode["cav"])


def test_auto_choice_takes_the_farthest_live_connected_vehicle():
    """connected = "auto", max_behind = 4: CHVs 2 and 4 behind; while the far one is out of range the
    CAV listens to the near one and stays in ATC."""
    raw = {"name": "v2x-auto", "duration": 50.0, "v_star": 20.0,
           "lead": {"accel": [[0.0, 1.0], [5.0, 0.0], [20.0, -1.0], [25.0, 0.0]]},
           "vehicles": [{"id": "lead", "role": "lead"},
                        {"id": "cav", "role": "CAV", "law": "atc", "connected": "auto",
                         "link": {"range": 140.0, "max_behind": 4}},
                        {"id": "hv1", "role": "HV"}, {"id": "near", "role": "CHV"}, {"id": "hv2", "role": "HV"},
                        {"id": "far", "role": "CHV"}]}
    sc = Scenario.from_dict(raw)
    assert sc.vehicles[1].candidates == ("near", "far") and sc.vehicles[1].connected == ("far",)
    r = simulate(sc)
    assert r.status == "ok" and set(r.mode["cav"]) == {"atc"} and r.feedback_missing_s["cav"] == 0.0
    dist = r.position[:, 1] - r.position[:, -1]
    # until the far CHV leaves range the CAV uses it; a timeout (0.5 s) later it uses the near one
    k_leave = int(np.argmax(dist > 140.0))
    assert k_leave > 0
    k = k_leave + 60   # 0.6 s later
    np.testing.assert_allclose(r.accel_cmd[k, 1], _atc_with_received(r, sc, r.speed[:, 3])[k], rtol=0, atol=1e-12)
    np.testing.assert_allclose(r.accel_cmd[:k_leave, 1], _atc_with_received(r, sc, r.speed[:, -1])[:k_leave],
                               rtol=0, atol=1e-12)


@pytest.mark.parametrize("link, message", [
    ({"loss": 1.5}, r"vehicles\[cav\].link: link.loss = 1.5: must be in \[0, 1\]"),
    ({"loss": -0.1}, r"link.loss = -0.1: must be in \[0, 1\]"),
    ({"range": 0.0}, r"link.range = 0.0: must be a number > 0 m"),
    ({"period": 0.005}, r"vehicles\[cav\].link.period = 0.005 s: must be 0 \(every step\) or >= step"),
    ({"delay": 0.5, "timeout": 0.3}, r"link.timeout = 0.3 s: must be >= delay \+ period = 0.51 s"),
    ({"rate": 10}, r"vehicles\[cav\].link: unknown key 'rate'"),
])
def test_bad_link_is_one_clear_line(link, message):
    with pytest.raises(ScenarioError, match=message):
        _fig5(link)


def test_auto_without_candidates_or_max_behind():
    raw, _ = read_raw("fig1c")
    cav = next(e for e in raw["vehicles"] if e["id"] == "cav")
    cav["connected"] = "auto"
    with pytest.raises(ScenarioError, match=r"vehicles\[cav\].link.max_behind: connected = 'auto' needs"):
        Scenario.from_dict(raw)
    cav["link"] = {"max_behind": 3}   # the CHV is 10 behind
    with pytest.raises(ScenarioError, match=r"no CHV or CAV among the 3 vehicle\(s\) behind it"):
        Scenario.from_dict(raw)
    with pytest.raises(ScenarioError, match=r"vehicles\[av1\].link: law 'acc' reads no vehicle behind"):
        load_scenario("fig1b", ["av1.link.loss=0.1"])
