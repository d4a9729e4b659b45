"""The two laws of the ring-road field experiment (Stern et al. 2018): FollowerStopper and PI with
saturation. Reference values are worked out by hand from the paper's definitions (Sec. 3.1, 3.2); the ring
presets run in SUMO and in the array and batch engines, and their wave dissipation is measured against
ring-human."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from controllers import registry
from controllers.followerstopper import FollowerStopper
from controllers.pi_saturation import PISaturation
from controllers.policies import RangePolicy
from sumo_vring.engines import batch as batch_engine
from sumo_vring.engines.single import simulate
from sumo_vring.scenario import load_scenario


def test_both_are_registered_with_their_roles():
    assert registry.get("followerstopper").cls is FollowerStopper
    assert registry.get("pi_saturation").cls is PISaturation and registry.get("pi_saturation").stateful
    assert not registry.get("followerstopper").stateful
    assert "followerstopper" in registry.laws_for("AV") and "pi_saturation" not in registry.laws_for("HV")


def test_followerstopper_command_regions():
    fs = FollowerStopper(policy=RangePolicy(v_max=8.0))   # U = 8 m/s, published envelopes
    # no closing speed: x1, x2, x3 = 4.5, 5.25, 6.0 m; r = min(v_1, U) = 6
    v, v1 = 6.0, 6.0
    assert fs.command(4.0, v, v1) == 0.0                                   # inside the stopping envelope
    assert fs.command(4.875, v, v1) == pytest.approx(6.0 * 0.375 / 0.75)  # halfway up the first ramp
    assert fs.command(5.25, v, v1) == pytest.approx(6.0)                  # r at x2
    assert fs.command(5.625, v, v1) == pytest.approx(6.0 + 2.0 * 0.5)     # halfway from r to U
    assert fs.command(50.0, v, v1) == pytest.approx(8.0)                  # U beyond x3
    # closing at 3 m/s widens every envelope by 9 / (2 d_k): x1 = 7.5, x2 = 9.75, x3 = 15 m
    assert fs.command(7.5, 9.0, 6.0) == pytest.approx(0.0, abs=1e-12)
    assert fs.command(9.75, 9.0, 6.0) == pytest.approx(6.0)
    assert fs.command(15.0, 9.0, 6.0) == pytest.approx(8.0)
    # tracking: u = k_v (v_cmd - v)
    assert fs.accel(5.25, 5.0, [6.0]) == pytest.approx(fs.k_v * 1.0)
    assert fs.equilibrium_headway(6.0) == pytest.approx(5.25)
    assert fs.equilibrium_headway(8.0) == pytest.approx(6.0) and fs.equilibrium_headway(8.5) == np.inf


def test_pi_saturation_average_and_command():
    pi = PISaturation(window=1.0, policy=RangePolicy(v_max=30.0))
    dt = 0.1
    h, v1 = np.array([20.0]), [np.array([10.0])]
    state = pi.init_state(h, np.array([10.0]), v1, dt)
    assert state.shape == (1, 3 + 10)
    speeds = 10.0 + 0.1 * np.arange(25)
    for k, vk in enumerate(speeds):
        # U_j is the mean of the 10 samples before t_j (10 m/s where the history has not filled yet)
        history = np.concatenate([np.full(10, 10.0), speeds[:k]])[-10:]
        U = history.mean()
        target = U + 1.0 * (20.0 - 7.0) / 23.0
        alpha = min(max((20.0 - max(2 * (10.0 - vk), 4.0)) / 2.0, 0.0), 1.0)
        beta = 1 - alpha / 2
        expected = beta * (alpha * target + (1 - alpha) * 10.0) + (1 - beta) * state[0, 0]
        assert pi.command(h, np.array([vk]), v1[0], state)[0] == pytest.approx(expected, rel=1e-12)
        state = pi.update(state, h, np.array([vk]), v1, None, dt)
    # equilibrium: U = v_1 = v and h <= g_l hold the speed
    eq = pi.init_state(np.array([7.0]), np.array([20.0]), [np.array([20.0])], dt)
    assert pi.accel(np.array([7.0]), np.array([20.0]), [np.array([20.0])], state=eq)[0] == pytest.approx(0.0)
    assert pi.equilibrium_headway(20.0) == pytest.approx(7.0)


@pytest.mark.parametrize("preset", ["ring-followerstopper", "ring-pi"])
def test_ring_presets_dissipate_the_wave_in_sumo(preset):
    sc = load_scenario(preset, ["duration=240"])
    human = load_scenario("ring-human", ["duration=240"])
    r_sumo, r_array = simulate(sc, "sumo"), simulate(sc, "array")
    r_human = simulate(human, "array")
    assert r_sumo.status == "ok" and r_array.status == "ok"
    # the SUMO engine and the array engine integrate the same model (1e-6 m, as every other law)
    assert_allclose(r_sumo.position, r_array.position, rtol=0, atol=1e-6)
    # the batch engine (stateful laws carried per run) gives the same minima
    b = batch_engine.simulate_batch([sc, sc])
    assert_allclose(b.min_speed[0], np.min(r_array.speed, axis=0), atol=1e-9)
    assert_allclose(b.min_speed[1], b.min_speed[0], atol=0)
    # Stern et al. 2018: one such AV dissipates the stop-and-go wave that 22 humans alone grow
    last = slice(-3000, None)   # the last 30 s
    spread = np.ptp(r_array.speed[last], axis=0).max()
    human_spread = np.ptp(r_human.speed[last], axis=0).max()
    assert human_spread > 5.0       # ring-human: stop-and-go (8.9 m/s swing in 210-240 s, measured)
    assert spread < 1.0             # with the AV: within 1 m/s of each other
