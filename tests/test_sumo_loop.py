"""The libsumo loop against eq. (dyn): delays, saturation, equilibrium, an independent integration,
the paper's qualitative results, ring geometry. Every run here goes through real SUMO."""

from collections import deque

import numpy as np
import pytest
from numpy.testing import assert_allclose

from sumo_vring.engines.single import simulate
from sumo_vring.engines.prepare import prepare_run
from sumo_vring.scenario import load_scenario
from sumo_vring.engines.sumo import SumoEngine

DT = 0.01


@pytest.fixture(scope="module")
def fig1a():
    return simulate(load_scenario("fig1a"))


def test_delay_shows_up_exactly_tau_later(fig1a):
    # the lead brakes from step 0; hv1 sees it in its command from step 1 (one step of motion later)
    # and, with tau = 0.8 s = 80 steps, applies it from step 81 on -- not one step earlier.
    a, u = fig1a.accel[:, 1], fig1a.accel_cmd[:, 1]
    d = 80
    # (at the equilibrium the command is 0 up to rounding of V(h*) - v*: |u| ~ 1e-15)
    assert np.all(np.abs(a[:d + 1]) < 1e-14)
    assert abs(a[d + 1]) > 1e-4 and abs(u[1]) > 1e-4 and np.all(np.abs(u[:1]) < 1e-14)
    assert_allclose(a[d:], np.clip(u[:-d], -7.0, 3.0), rtol=0, atol=1e-15)
    # the lead's acceleration step at t = 10 s (-1 -> +0.5 m/s^2) reaches hv1's applied acceleration
    # exactly 80 steps later: a kink in u at step 1001, in a at 1081 (second differences jump there)
    jump_u = np.argmax(np.abs(np.diff(u[900:1200], 2))) + 900 + 1
    jump_a = np.argmax(np.abs(np.diff(a[900:1300], 2))) + 900 + 1
    assert jump_a - jump_u == d


def test_speed_change_equals_applied_acceleration_times_dt(fig1a):
    # eq. (dyn) in SUMO: v_{k+1} - v_k = a_k dt for every vehicle and step (no clamp at 0 here)
    assert_allclose(np.diff(fig1a.speed, axis=0), fig1a.accel[:-1] * DT, rtol=0, atol=1e-12)
    # and the ballistic position update s_{k+1} - s_k = dt (v_k + v_{k+1}) / 2
    assert_allclose(np.diff(fig1a.position, axis=0), DT * 0.5 * (fig1a.speed[1:] + fig1a.speed[:-1]),
                    rtol=0, atol=1e-9)


def test_saturation_at_both_limits():
    r = simulate(load_scenario("fig1a", ["hv.a_min=1.5", "hv.a_max=0.4", "duration=40"]))
    assert r.status == "ok"
    delayed = np.vstack([np.zeros((80, 12)), r.accel_cmd[:-80]])
    assert_allclose(r.accel[:, 1:], np.clip(delayed[:, 1:], -1.5, 0.4), rtol=0, atol=1e-15)
    assert r.accel[:, 1:].min() == -1.5 and r.accel[:, 1:].max() == 0.4
    assert np.sum(r.accel[:, 1:] == -1.5) > 100 and np.sum(r.accel[:, 1:] == 0.4) > 100   # both limits active


def test_fractional_delay_is_interpolated():
    r = simulate(load_scenario("fig1a", ["human.tau=0.805", "duration=5"]))
    u, a = r.accel_cmd[:, 1], r.accel[:, 1]
    # tau = 80.5 steps: u(t - tau) = (u_{k-80} + u_{k-81}) / 2 (documented in sumo_vring/model/dynamics.py)
    assert_allclose(a[81:], 0.5 * (u[1:-80] + u[:-81]), rtol=0, atol=1e-15)


def test_equilibrium_is_held_for_60_s():
    r = simulate(load_scenario("fig1c", ["lead.accel=[[0.0, 0.0]]"]))
    assert r.time[-1] == pytest.approx(60.0)
    assert np.max(np.abs(r.speed - 20.0)) < 1e-9
    assert np.nanmax(np.abs(r.headway[:, 1:] - r.headway[0, 1:])) < 1e-7


def _independent_integration(scenario, n_steps):
    """eq. (dyn) integrated vehicle by vehicle with deques as delay lines (none of the loop's code)."""
    veh = scenario.vehicles
    n = len(veh)
    ids = list(scenario.ids)
    h0 = [0.0] + [v.law.equilibrium_headway(20.0) for v in veh[1:]]
    s = [0.0] * n
    for i in range(1, n):
        s[i] = s[i - 1] - h0[i] - veh[i].body.length
    s = [x - s[-1] + 10.0 for x in s]
    v = [20.0] * n
    # a deque of d + 1 commands: after appending u_k its first entry is u_{k-d} (0 before t = 0)
    lines = [deque([0.0] * (round(x.law.delay / DT) + 1), maxlen=round(x.law.delay / DT) + 1) if x.law else None
             for x in veh]
    lead = scenario.lead.accel_series(n_steps, DT)
    traj = np.zeros((n_steps + 1, n))
    for k in range(n_steps + 1):
        traj[k] = s
        if k == n_steps:
            break
        acc = [lead[k]] + [0.0] * (n - 1)
        for i in range(1, n):
            law = veh[i].law
            h = s[i - 1] - s[i] - veh[i].body.length
            behind = [v[ids.index(c)] for c in veh[i].connected]
            u = float(law.accel(h, v[i], [v[i - 1]], behind))
            lines[i].append(u)
            delayed = lines[i][0]
            acc[i] = min(max(-veh[i].body.a_min, delayed), veh[i].body.a_max)
        for i in range(n):
            v_new = v[i] + acc[i] * DT
            s[i] += DT * (v[i] + v_new) / 2
            v[i] = v_new
    return traj


@pytest.mark.parametrize("name", ["fig1b", "fig1c"])
def test_sumo_equals_independent_integration(name):
    sc = load_scenario(name, ["duration=30"])
    ref = _independent_integration(sc, sc.n_steps)
    r = simulate(sc)
    assert_allclose(r.position, ref, rtol=0, atol=1e-6)   # 1e-6 m, the tolerance


def test_paper_qualitative_results(fig1a):
    # Fig. 1(a): the tail of the human chain brakes below the lead's minimum (string instability)
    assert fig1a.speed[:, -1].min() < fig1a.speed[:, 0].min() - 1.0
    acc, atc = simulate(load_scenario("fig5-acc")), simulate(load_scenario("fig5-atc"))
    # Fig. 5: with ATC every follower brakes less than with ACC
    assert np.all(atc.speed[:, 1:].min(axis=0) > acc.speed[:, 1:].min(axis=0) + 0.3)
    # ... and the ego CAV uses less energy (paper: about 2-3 % for N >= 5)
    saving = 1 - atc.energy[-1, 1] / acc.energy[-1, 1]
    assert 0.01 < saving < 0.05


def test_two_runs_are_identical():
    sc = load_scenario("fig1c", ["duration=10"])
    a, b = simulate(sc), simulate(sc)
    assert np.array_equal(a.position, b.position) and np.array_equal(a.speed, b.speed)


# --------------------------------------------------------------------------------------------------------
# ring
def test_ring_headway_equals_sumo_leader_gap_and_odometer_lap():
    import libsumo
    from sumo_vring.model.networks import lane_offset

    sc = load_scenario("ring-human", ["perturbation.speed=0.0"])
    run = prepare_run(sc)
    road, chain, v_star, s0, v0 = run.road, run.chain, run.v_star, run.s0, run.v0
    assert v_star == pytest.approx(20.0, abs=1e-4)      # the shipped ring is built for 20 m/s
    eng = SumoEngine(run)
    eng.start(s0, v0)
    try:
        min_gap = libsumo.vehicletype.getMinGap("t_hv1")
        lap_steps = int(round(road.length / v_star / DT))
        shift = run.insert_shift
        for k in range(lap_steps + 1):
            s, v = eng.read()
            h = chain.headways(s)
            if k % 97 == 0 or k == lap_steps:
                for i, vid in enumerate(sc.ids):
                    leader, gap = libsumo.vehicle.getLeader(vid, 100.0)
                    assert leader == sc.ids[(i - 1) % chain.n]
                    # getLeader's gap omits the follower's minGap; across the wrap too (i = 0)
                    assert gap + min_gap == pytest.approx(h[i], abs=1e-6)
                    # our coordinate agrees with SUMO's lane position, internal lanes included
                    front = lane_offset(road.geometry, libsumo.vehicle.getLaneID(vid),
                                        libsumo.vehicle.getLanePosition(vid))
                    offset = (front - s[i] - 5.0 - shift) % road.length
                    assert min(offset, road.length - offset) < 1e-6
            eng.advance(s + DT * v, v)
        odometer = s - s0
        assert_allclose(odometer, v_star * lap_steps * DT, rtol=1e-12)
        # past one lap, SUMO's lane position still maps onto our odometer coordinate modulo the lap
        # (checked above to 1e-6 m): one lap of odometer is the circumference to 1e-6 / 685 relative
        assert np.all(odometer > road.length)
    finally:
        eng.close()


def test_ring_human_perturbation_grows():
    r = simulate(load_scenario("ring-human"))   # 300 s
    dev = np.abs(r.speed - r.v_star).max(axis=1)
    assert r.status == "ok"
    assert dev[0] == pytest.approx(0.5)
    assert dev[-1000:].max() > 10 * 0.5            # grown into stop-and-go ...
    assert r.speed[-1000:].min() < 10.0            # ... with vehicles braking to half speed and less


def test_traci_client_gives_the_same_run_as_libsumo():
    # --gui drives sumo-gui through the traci socket client; the same client on headless sumo must give
    # the libsumo run exactly (subscriptions instead of getters, same SUMO underneath)
    import traci
    sc = load_scenario("fig1c", ["duration=3"])
    a, b = simulate(sc), simulate(sc, api=traci)
    assert np.array_equal(a.position, b.position) and np.array_equal(a.speed, b.speed)
