"""The fast paths give the numbers of the plain ones.

* The SUMO engine no longer reads speeds back (SUMO applies the commanded speed exactly under speed mode 0):
  its trajectories must equal those of a loop that reads every speed from SUMO (the engine as it was, with
  the wrapped getters), to 1e-9 m (the issue's bound; measured: bit for bit), on a straight road and on a
  ring with junctions; and a command SUMO did not apply must fail loudly at the next check.
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from sumo_vring.engines import sumo as se
from sumo_vring.engines.single import run_steps
from sumo_vring.engines.prepare import prepare_run
from sumo_vring.scenario import load_scenario


class ReadingEngine(se.SumoEngine):
    """The SUMO engine as it was: every speed and odometer read through the ``libsumo.vehicle`` getters."""

    def read(self):
        api, n = self.api, len(self.ids)
        v = np.fromiter(map(api.vehicle.getSpeed, self.ids), float, n)
        odo = np.fromiter(map(api.vehicle.getDistance, self.ids), float, n)
        return self.s_start + (odo - self.odo_start), v


def _run(sc, cls=se.SumoEngine, **kw):
    run = prepare_run(sc)
    eng = cls(run, **kw)
    eng.start(run.s0, run.v0)
    try:
        return run_steps(sc, run.chain, eng, run.v_star)
    finally:
        eng.close()


@pytest.mark.parametrize("name, sets", [("fig5-atc", ["duration=20"]), ("ring-acc", ["duration=20"])])
def test_commanded_speeds_give_the_trajectories_of_read_speeds(name, sets):
    sc = load_scenario(name, sets)
    ref = _run(sc, ReadingEngine)
    fast = _run(sc)
    checked = _run(sc, verify_every=1)
    for got in (fast, checked):
        assert got.status == ref.status == "ok"
        assert_allclose(got.position, ref.position, rtol=0, atol=1e-9)   # metres
        assert_allclose(got.speed, ref.speed, rtol=0, atol=1e-9)         # m/s
    assert np.array_equal(fast.position, checked.position) and np.array_equal(fast.speed, checked.speed)


class CappedEngine(se.SumoEngine):
    """From step 30 on hv2 drives 0.1 m/s slower than commanded (as if SUMO capped it there)."""

    def advance(self, s_next, v_next):
        if self._k >= 30:
            set_speed = self._set_speed
            self._set_speed = lambda vid, v: set_speed(vid, v - 0.1 if vid == "hv2" else v)
            try:
                super().advance(s_next, v_next)
            finally:
                self._set_speed = set_speed
            return
        super().advance(s_next, v_next)


def test_a_speed_sumo_did_not_apply_fails_at_the_next_check():
    sc = load_scenario("fig5-atc", ["duration=2"])
    assert sc.ids[3] == "hv2" and sc.v_star == 20.0
    with pytest.raises(se.SumoDivergence, match=r"vehicles\[hv2\]: SUMO's speed 19\.9\d* m/s differs from "
                                                r"the commanded 20\.0\d* m/s at t = 0\.4 s"):
        _run(sc, CappedEngine, verify_every=40, resend=True)
    with pytest.raises(se.SumoDivergence, match=r"at t = 0\.31 s"):   # checked every step: at once
        _run(sc, CappedEngine, verify_every=1, resend=True)


@pytest.mark.parametrize("name", ["fig5-atc", "ring-acc"])
def test_unchanged_speeds_need_no_command(name):
    # a speed set stays in force: sending only the changed ones gives the run of sending all, bit for bit
    sc = load_scenario(name, ["duration=10"])
    run = prepare_run(sc)
    sent = {}
    for resend in (False, True):
        eng = se.SumoEngine(run, resend=resend, verify_every=1)
        eng.start(run.s0, run.v0)
        try:
            sent[resend] = (run_steps(sc, run.chain, eng, run.v_star), eng.sent)
        finally:
            eng.close()
    (a, n_a), (b, n_b) = sent[False], sent[True]
    assert np.array_equal(a.position, b.position) and np.array_equal(a.speed, b.speed)
    assert n_b == 1000 * len(sc.vehicles) and n_a < n_b


def test_verify_every_is_checked():
    run = prepare_run(load_scenario("fig5-atc", ["duration=1"]))
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="verify_every"):
            se.SumoEngine(run, verify_every=bad)


def test_controlled_vehicles_get_a_one_second_action_step():
    import libsumo
    sc = load_scenario("fig5-atc", ["duration=1"])
    run = prepare_run(sc)
    eng = se.SumoEngine(run)
    eng.start(run.s0, run.v0)
    try:
        assert all(libsumo.vehicle.getActionStepLength(v) == pytest.approx(se.ACTION_STEP) for v in sc.ids)
        assert all(libsumo.vehicle.getSpeedMode(v) == 0 for v in sc.ids)
    finally:
        eng.close()


# --------------------------------------------------------------------------------------------------------
# the compiled batch loop (sumo_vring.engines.kernel) against the numpy loop, the reference
def _batch_both(scs, monkeypatch, record=True, loop=""):
    """(the numpy loop's batch, the compiled one's); ``loop``: SUMO_VRING_KERNEL for the second ("": the
    loops built ahead of time where they are, else numba's; "jit": numba's)."""
    from sumo_vring.engines import batch as be
    monkeypatch.setenv("SUMO_VRING_KERNEL", "numpy")
    ref = be.simulate_batch(scs, record=record)
    monkeypatch.setenv("SUMO_VRING_KERNEL", loop)
    return ref, be.simulate_batch(scs, record=record)


CASES = {
    "fig6-chain": ([], ((0.5, 0.2), (0.1, 0.05), (0.9, 0.3))),                     # fig5-atc, the Fig. 6 chain
    "collision": (["n_behind=20"], ((0.5, 0.0), (0.5, 0.2), (0.3, 0.0))),          # ACC: crash at 40.48 s
    "saturating": (["human.tau=0.805", "hv.a_min=1.5", "hv.a_max=0.4"], ((0.5, 0.2), (0.2, 0.1), (0.7, 0.0))),
}


@pytest.mark.parametrize("case", CASES)
def test_compiled_batch_loop_equals_the_numpy_loop(case, monkeypatch):
    pytest.importorskip("numba")
    from sumo_vring.engines import kernel
    sets, gains = CASES[case]
    scs = [load_scenario("fig5-atc", [*sets, f"cav.beta={b}", f"cav.beta_b={bb}"]) for b, bb in gains]
    assert kernel.available()
    ref, got = _batch_both(scs, monkeypatch)
    assert got.status == ref.status and got.collisions == ref.collisions
    assert np.array_equal(got.last_step, ref.last_step)
    # the 1e-12 (measured: bit for bit, the same operations in the same order)
    for f in ("energy", "min_speed", "min_headway"):
        assert_allclose(getattr(got, f), getattr(ref, f), rtol=1e-12, atol=1e-12, equal_nan=True, err_msg=f)
    for i in range(len(scs)):
        a, b = ref.run(i), got.run(i)
        for f in ("position", "speed", "accel_cmd", "accel", "headway", "energy"):
            assert_allclose(getattr(b, f), getattr(a, f), rtol=1e-12, atol=1e-12, equal_nan=True, err_msg=f)


def test_numbas_jit_loop_equals_the_numpy_loop(monkeypatch):
    """The loop numba compiles at run time (SUMO_VRING_KERNEL=jit: a machine where the loops built ahead of time
    are missing or stale) gives the numpy loop's numbers too; the tests above take the built loop where dev.sh
    built it."""
    pytest.importorskip("numba")
    from sumo_vring.engines import kernel
    monkeypatch.setattr(kernel, "_compiled", None)
    scs = [load_scenario("fig5-atc", [f"cav.beta={b}", f"cav.beta_b={bb}"]) for b, bb in CASES["fig6-chain"][1]]
    ref, got = _batch_both(scs, monkeypatch, loop="jit")
    assert kernel.loaded()                       # numba's dispatcher ran, not the built module
    for i in range(len(scs)):
        for f in ("position", "speed", "accel_cmd", "accel", "headway", "energy"):
            assert np.array_equal(getattr(got.run(i), f), getattr(ref.run(i), f), equal_nan=True), (i, f)


@pytest.mark.parametrize("name", ["ring-acc", "ccc", "ctc", "tc", "fig1b"])
def test_compiled_batch_loop_equals_the_numpy_loop_for_every_kernel_law(name, monkeypatch):
    pytest.importorskip("numba")
    from sumo_vring.engines import kernel
    from sumo_vring.engines.step import StepModel
    sc = load_scenario(name, ["duration=20"])
    run = prepare_run(sc)
    assert kernel.plan(StepModel(run.chain, sc.step, None if run.chain.ring else np.zeros(sc.n_steps + 1),
                                 (run.chain.n,)), sc.energy, 1) is not None
    ref, got = _batch_both([sc], monkeypatch)
    for f in ("position", "speed", "accel_cmd", "accel", "headway", "energy"):
        assert_allclose(getattr(got.run(0), f), getattr(ref.run(0), f), rtol=1e-12, atol=1e-12, equal_nan=True)


def test_laws_the_kernel_does_not_know_run_the_numpy_loop(monkeypatch):
    pytest.importorskip("numba")
    from sumo_vring.engines import kernel
    from sumo_vring.engines.step import StepModel
    for name in ("ring-pi", "ring-followerstopper"):
        sc = load_scenario(name)
        run = prepare_run(sc)
        assert kernel.plan(StepModel(run.chain, sc.step, None, (run.chain.n,)), sc.energy, 1) is None
    monkeypatch.setenv("SUMO_VRING_KERNEL", "numpy")
    assert not kernel.available()
