"""The compiled loops built ahead of time (sumo_vring.engines.kernel_aot) against the numpy paths, the reference.

The module is built here, into the test's own folder (numba's pycc and the machine's C compiler, ~15 s), so
the check does not depend on whether the set-up built one; the loop it exports then runs the batch engine's
cases of test_perf_equivalence (its CASES) and single runs, and must give the numpy loop's numbers bit for bit (the same
operations in the same order, no fused multiply-add)."""

from __future__ import annotations

import importlib.util
import shutil

import numpy as np
import pytest

from sumo_vring.scenario import load_scenario
from test_perf_equivalence import CASES, _batch_both   # the batch engine's cases, numpy loop first

pytest.importorskip("numba")
if shutil.which("cc") is None and shutil.which("gcc") is None:
    pytest.skip("no C compiler: the loop cannot be built ahead of time here", allow_module_level=True)


@pytest.fixture(scope="module")
def aot_module(tmp_path_factory):
    from sumo_vring import kernel_build
    from sumo_vring.engines import kernel_aot
    folder = tmp_path_factory.mktemp("aot")
    (folder / f"{kernel_aot.PREFIX}000000000000_{kernel_aot.cpu_tag()}.so").write_text("an older build")
    other = folder / f"{kernel_aot.module_name()[:-8]}0badc0de.so"   # these sources, another processor's
    other.write_text("another processor's build")
    built = kernel_build.build(folder)
    assert built.name.startswith(kernel_aot.module_name() + ".")
    assert sorted(p.name for p in folder.iterdir()) == sorted([built.name, other.name])   # the older one removed
    spec = importlib.util.spec_from_file_location(kernel_aot.module_name(), built)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert {"run", "slow_all", "rows"} <= set(dir(module))
    return module


@pytest.fixture(scope="module")
def aot_run(aot_module):
    return aot_module.run


@pytest.fixture
def with_aot(aot_run, monkeypatch):
    """kernel.compiled() answering the module built here; the list of its calls (one per kernel call)."""
    from sumo_vring.engines import kernel
    calls: list[int] = []

    def counted(*args):
        calls.append(1)
        return aot_run(*args)
    monkeypatch.setattr(kernel, "_compiled", counted)
    monkeypatch.delenv("SUMO_VRING_KERNEL", raising=False)
    return calls


FIELDS = ("position", "speed", "accel_cmd", "accel", "headway", "energy")


@pytest.mark.parametrize("case", CASES)
def test_loop_built_ahead_of_time_is_the_numpy_loop_bit_for_bit(case, with_aot, monkeypatch):
    sets, gains = CASES[case]
    scs = [load_scenario("fig5-atc", [*sets, f"cav.beta={b}", f"cav.beta_b={bb}"]) for b, bb in gains]
    ref, got = _batch_both(scs, monkeypatch)
    assert with_aot == [1]                      # the whole batch in one call of the built loop
    assert got.status == ref.status and got.collisions == ref.collisions
    assert np.array_equal(got.last_step, ref.last_step)
    for f in ("energy", "min_speed", "min_headway"):
        assert np.array_equal(getattr(got, f), getattr(ref, f), equal_nan=True), f
    for i in range(len(scs)):
        for f in FIELDS:
            assert np.array_equal(getattr(got.run(i), f), getattr(ref.run(i), f), equal_nan=True), (i, f)


@pytest.mark.parametrize("name", ["ring-acc", "ccc", "tc"])
def test_single_run_on_the_loop_built_ahead_of_time(name, with_aot, monkeypatch):
    """A single run (one kernel call per step) takes the built loop however short it is (nothing to load) and
    records the numpy loop's trajectories."""
    from sumo_vring.engines import kernel
    from sumo_vring.engines.single import simulate
    sc = load_scenario(name, ["duration=20"])
    monkeypatch.setattr(kernel, "_aot_ready", lambda: True)
    assert kernel.worth_loading(10, 3)
    got = simulate(sc, engine="array")
    assert len(with_aot) == sc.n_steps + 1      # one call per step
    monkeypatch.setenv("SUMO_VRING_KERNEL", "numpy")
    ref = simulate(sc, engine="array")
    for f in FIELDS:
        assert np.array_equal(getattr(got, f), getattr(ref, f), equal_nan=True), f


def test_a_build_belongs_to_its_sources_and_its_processor(tmp_path, monkeypatch):
    """The module is named after kernel.py's and csvtext.py's bytes and the processor's model and flags: an
    edited source, or another processor, finds no build of its name."""
    from sumo_vring.engines import kernel_aot
    kernel_py, csvtext_py = kernel_aot.SOURCES
    edited = tmp_path / "csvtext.py"
    edited.write_bytes(csvtext_py.read_bytes() + b"\n# edited\n")
    assert kernel_aot.module_name((kernel_py, edited)) != kernel_aot.module_name()
    name = kernel_aot.module_name()
    assert name.startswith(kernel_aot.PREFIX) and len(name) == len(kernel_aot.PREFIX) + 12 + 1 + 8
    assert name.endswith("_" + kernel_aot.cpu_tag())
    kernel_aot.module_name.cache_clear()
    monkeypatch.setattr(kernel_aot, "cpu_tag", lambda: "0badc0de")   # another processor
    try:
        assert kernel_aot.module_name() == name[:-8] + "0badc0de"
    finally:
        kernel_aot.module_name.cache_clear()
    from sumo_vring import kernel_build
    assert kernel_build.main(["--bogus"]) == 2


def test_csv_writer_built_ahead_of_time_is_pythons_text(aot_module, monkeypatch):
    """csvtext.rows_compiled on the built passes: Python's f"{x:.13g}" of every value (the values of
    test_csvtext: every layout of %g, ties in the 13th digit, signed zeros, infinities, NaN, subnormals)."""
    from sumo_vring.io import csvtext
    from test_csvtext import assert_compiled_rows_are_pythons_text
    monkeypatch.setattr(csvtext, "_slow_all", aot_module.slow_all)
    monkeypatch.setattr(csvtext, "_rows", aot_module.rows)
    monkeypatch.setattr(csvtext, "_jitted", True)
    assert_compiled_rows_are_pythons_text()
