"""The batch engine against SUMO and against the single-run loop.

References: SUMO (every preset, every step) and the single-run array engine of sumo_vring.engines.single, an
independent loop over one run. The batch engine's operations are elementwise over runs, so a run's numbers
must not depend on the other runs of its batch: that is checked bit for bit.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from sumo_vring.engines import batch as be
from sumo_vring.engines.single import simulate
from sumo_vring.scenario import load_scenario, preset_names

#: presets with V2X link models or replayed vehicles: not vectorised, run one by one (same model)
ONE_BY_ONE = [p for p in preset_names() if be.unsupported(load_scenario(p))]
STRAIGHT = [p for p in preset_names() if not load_scenario(p).network.is_ring]
RING = [p for p in preset_names() if load_scenario(p).network.is_ring]
FIELDS = ("position", "speed", "accel_cmd", "accel", "headway", "energy")


def test_presets_cover_both_roads():
    assert {"fig1a", "fig1b", "fig1c", "fig5-acc", "fig5-atc"} <= set(STRAIGHT)
    assert {"ring-human", "ring-acc"} <= set(RING)


@pytest.mark.parametrize("name", STRAIGHT + RING)
def test_batch_engine_matches_sumo_at_every_step_and_the_single_run_loop_bitwise(name):
    # One batch run per preset serves both references (SUMO and the single-run loop): the run is the
    # suite's most expensive (mixed-traffic, 300 s with V2X links), and one test keeps the two checks on the
    # same worker.
    sc = load_scenario(name)
    got = be.simulate(sc)
    # the tolerance: 1e-6 m in position and 1e-9 m/s in speed at every step (SUMO itself follows
    # eq. (dyn) to ~1e-12 m, see tests/test_sumo_loop.py)
    ref = simulate(sc, engine="sumo")
    assert got.status == ref.status == "ok"
    assert got.position.shape == ref.position.shape
    assert_allclose(got.position, ref.position, rtol=0, atol=1e-6)
    assert_allclose(got.speed, ref.speed, rtol=0, atol=1e-9)
    assert got.road_length == ref.road_length and got.v_star == ref.v_star
    # bit for bit the single-run array loop
    ref = simulate(sc, engine="array")
    for f in FIELDS:
        assert_array_equal(getattr(got, f), getattr(ref, f), err_msg=f)


def test_link_and_replay_presets_run_one_by_one_in_a_batch():
    assert {"v2x-lossy", "replay-demo"} <= set(ONE_BY_ONE)
    scs = [load_scenario("v2x-lossy", ["duration=10", f"cav.link.seed={seed}"]) for seed in (1, 2)]
    batch = be.simulate_batch(scs, record=True)
    for i, sc in enumerate(scs):
        alone = simulate(sc, engine="array")
        for f in FIELDS:
            assert_array_equal(getattr(batch.run(i), f), getattr(alone, f), err_msg=f)
        assert batch.energy[i, 1] == alone.energy[-1, 1]


def _fig5(beta, beta_b, n=10):
    return load_scenario("fig5-atc", [f"cav.beta={beta}", f"cav.beta_b={beta_b}", f"n_behind={n}"])


def test_a_run_does_not_depend_on_its_batch():
    gains = [(0.5, 0.2), (0.0, 0.0), (1.0, 0.3), (0.25, 0.05)]
    scs = [_fig5(b, bb) for b, bb in gains]
    together = be.simulate_batch(scs, record=True)
    for i, sc in enumerate(scs):
        alone = be.simulate_batch([sc], record=True)
        for f in ("energy", "min_speed", "min_headway"):
            assert_array_equal(getattr(together, f)[i], getattr(alone, f)[0], err_msg=f)
        for f in FIELDS:
            assert_array_equal(getattr(together.run(i), f), getattr(alone.run(0), f), err_msg=f)
    # and the summaries are the trajectories' own extremes and final energy
    r = together.run(2)
    assert_array_equal(together.energy[2], r.energy[-1])
    assert_array_equal(together.min_speed[2], r.speed.min(axis=0))
    assert_array_equal(together.min_headway[2, 1:], r.headway[:, 1:].min(axis=0))
    assert np.isnan(together.min_headway[2, 0])          # the lead has no vehicle ahead


def test_chains_of_different_length_share_one_batch():
    scs = [_fig5(0.5, 0.2, n) for n in (1, 2, 5, 3)]
    assert be.plan_batches(scs) == [[0, 1, 2, 3]]
    batch = be.simulate_batch(scs, record=True)
    for i, sc in enumerate(scs):
        ref = simulate(sc, engine="array")
        got = batch.run(i)
        for f in FIELDS:
            assert_array_equal(getattr(got, f), getattr(ref, f), err_msg=f"N index {i}: {f}")
        assert np.all(np.isnan(batch.energy[i, len(sc.vehicles):]))   # padding is not reported


def test_structures_that_differ_are_separate_batches():
    scs = [load_scenario("fig1a"), load_scenario("fig1b"), _fig5(0.5, 0.2), load_scenario("fig1a", ["step=0.02"])]
    assert be.plan_batches(scs) == [[0], [1], [2], [3]]
    with pytest.raises(ValueError, match="different structure"):
        be.simulate_batch(scs[:2])
    # a different delay is a different structure (delay lines are indexed per vehicle)
    assert be.plan_batches([load_scenario("fig1a"), load_scenario("fig1a", ["human.tau=0.7"])]) == [[0], [1]]


def test_a_collision_ends_only_its_own_run():
    # ACC with a 20-vehicle string-unstable human chain behind it: the tail crashes into hv19 at
    # t = 40.48 s (found by the single-run loop, the reference here); ATC at N = 20 does not crash
    scs = [_fig5(0.5, 0.0, 20), _fig5(0.5, 0.2, 20)]
    ref = simulate(scs[0], engine="array")
    assert ref.status == "collision" and ref.collisions[0]["vehicle"] == "chv"
    batch = be.simulate_batch(scs, record=True)
    assert batch.status == ["collision", "ok"]
    assert batch.collisions[0] == ref.collisions
    got = batch.run(0)
    for f in FIELDS:
        assert_array_equal(getattr(got, f), getattr(ref, f), err_msg=f)
    assert_array_equal(batch.energy[0], ref.energy[-1])
    assert_array_equal(batch.energy[1], simulate(scs[1], engine="array").energy[-1])


def test_differing_parameters_become_arrays_equal_ones_stay_scalars():
    laws = [[_fig5(b, bb).vehicles[1].law] for b, bb in ((0.5, 0.2), (0.5, 0.1), (0.5, 0.0))]
    law = be.stack_params(laws)
    assert law.beta == 0.5 and isinstance(law.beta, float)
    assert law.beta_b.shape == (3, 1) and list(law.beta_b[:, 0]) == [0.2, 0.1, 0.0]
    assert law.policy.shape == "linear" and law.policy.v_max == 30.0


def test_per_run_body_and_energy_parameters():
    scs = [load_scenario("fig1a", ["hv.a_min=1.5"]), load_scenario("fig1a"),
           load_scenario("fig1a", ["energy.c_r=0.0005", "hv.length=4.5"])]
    batch = be.simulate_batch(scs, record=True)
    for i, sc in enumerate(scs):
        ref = simulate(sc, engine="array")
        for f in FIELDS:
            assert_array_equal(getattr(batch.run(i), f), getattr(ref, f), err_msg=f)


def test_deterministic():
    scs = [_fig5(0.3, 0.1), _fig5(0.7, 0.25)]
    a, b = be.simulate_batch(scs), be.simulate_batch(scs)
    assert_array_equal(a.energy, b.energy)
    assert_array_equal(a.min_headway, b.min_headway)
