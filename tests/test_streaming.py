"""Long runs: ``--record-every K`` keeps every K-th step (and the last), ``--format csv|parquet``, and the
trajectories are streamed to disk in chunks while the run goes on.

References: the same scenario held in memory, every step (the recorder as it was). Thinning and streaming
only select and move rows, so the kept rows must equal the full run's bit for bit, and the summaries
(minima, final energy, steps run) must be the full run's: they count every step. The array engine is used
(the recorder is the same for every engine); one CLI run goes through SUMO.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from numpy.testing import assert_array_equal, assert_allclose

from sumo_vring.io import export
from sumo_vring.engines import recorder
from sumo_vring.cli import main as run_cli
from sumo_vring.core.errors import ScenarioError
from sumo_vring.engines.single import simulate
from sumo_vring.engines.prepare import prepare_run
from sumo_vring.scenario import Scenario, load_scenario

FIELDS = ("position", "speed", "accel_cmd", "accel", "headway", "energy")
QUANTITY = dict(zip(FIELDS, ("s", "v", "u", "a", "h", "w")))


def _kept(steps_run: int, every: int) -> np.ndarray:
    """Steps 0, K, 2K, ... and the last one."""
    kept = np.arange(0, steps_run + 1, every)
    return kept if kept[-1] == steps_run else np.append(kept, steps_run)


class Collect:
    """A sink that keeps what it is given, chunk by chunk."""

    def __init__(self):
        self.chunks: list[tuple[np.ndarray, dict]] = []

    def write(self, steps, data):
        self.chunks.append((steps.copy(), {k: v.copy() for k, v in data.items()}))

    def joined(self):
        steps = np.concatenate([s for s, _ in self.chunks])
        return steps, {k: np.concatenate([d[k] for _, d in self.chunks]) for k in self.chunks[0][1]}


@pytest.fixture(scope="module")
def full():
    return simulate(load_scenario("fig5-atc", ["duration=20"]), engine="array")


@pytest.mark.parametrize("every", [1, 7, 100, 5000])
def test_record_every_keeps_every_kth_step_and_the_last(full, every):
    got = simulate(full.scenario, engine="array", record_every=every)
    kept = _kept(2000, every)
    if every == 1:   # every step in memory: the arrays as they always were
        assert got.steps is None and got.summary is None
    else:
        assert_array_equal(got.steps, kept)
    assert_array_equal(got.time, kept * 0.01)
    for f in FIELDS:
        assert_array_equal(getattr(got, f), getattr(full, f)[kept], err_msg=f)
    a, b = export.summary(full), export.summary(got)
    a["settings"].pop("wall_time_s"), b["settings"].pop("wall_time_s")
    assert a == b
    if every == 1:
        return
    # the summary counts every step, whatever was kept
    s = got.summary
    assert s.steps_run == 2000
    assert_array_equal(s.min_speed, full.speed.min(axis=0))
    assert_array_equal(s.min_headway[1:], full.headway[:, 1:].min(axis=0))
    assert s.min_headway[0] == np.inf                     # the lead of a straight road has no headway
    assert_array_equal(s.energy, full.energy[-1])


def test_streamed_chunks_are_the_run_and_memory_holds_a_preview(full, monkeypatch):
    # tiny chunks (4 steps of 12 vehicles) and a tiny preview (at most ~100 steps) to exercise the flushes
    monkeypatch.setattr(recorder, "CHUNK_CELLS", 50)
    monkeypatch.setattr(recorder, "PREVIEW_CELLS", 1200)
    sink = Collect()
    got = simulate(full.scenario, engine="array", record_every=3, sink=sink)
    assert len(sink.chunks) > 100 and all(len(s) <= 2 for s, _ in sink.chunks)   # 4-step chunks, every 3rd
    steps, data = sink.joined()
    kept = _kept(2000, 3)
    assert_array_equal(steps, kept)
    for f in FIELDS:
        assert_array_equal(data[QUANTITY[f]], getattr(full, f)[kept], err_msg=f)
    # in memory: every M-th kept step with M as small as fits 1200 values, and the last step
    assert got.steps.size <= 1200 // 12 + 1 and got.steps[-1] == 2000
    stride = got.steps[1] - got.steps[0]
    assert stride % 3 == 0 and np.all(np.diff(got.steps[:-1]) == stride)
    for f in FIELDS:
        assert_array_equal(getattr(got, f), getattr(full, f)[got.steps], err_msg=f)
    assert_array_equal(got.summary.min_speed, full.speed.min(axis=0))
    assert recorder.held_rows(2001, 12, 3, streamed=True) <= 4 + 101


def test_a_collision_keeps_its_step():
    # ACC with a 20-vehicle string-unstable chain behind it crashes at t = 40.48 s (tests/test_batch_engine.py)
    sc = load_scenario("fig5-atc", ["cav.beta_b=0.0", "n_behind=20"])
    ref = simulate(sc, engine="array")
    got = simulate(sc, engine="array", record_every=100)
    assert ref.status == got.status == "collision" and got.collisions == ref.collisions
    assert got.steps[-1] == 4048 and got.steps[-2] == 4000
    for f in FIELDS:
        assert_array_equal(getattr(got, f), getattr(ref, f)[got.steps], err_msg=f)
    assert export.summary(got)["vehicles"] == export.summary(ref)["vehicles"]
    assert export.summary(got)["settings"]["steps_run"] == 4048


def test_write_trajectories_of_a_thinned_run_equals_the_streamed_file(full, tmp_path):
    got = simulate(full.scenario, engine="array", record_every=9)
    path = export.write_trajectories(got, tmp_path / "trajectories.csv")
    (tmp_path / "streamed").mkdir()
    writer = export.trajectory_writer(tmp_path / "streamed", full.scenario, "csv")
    simulate(full.scenario, engine="array", record_every=9, sink=writer)
    streamed = writer.close()
    assert path.read_bytes() == streamed.read_bytes()
    back = export.read_trajectories(path)
    assert back["time"].shape == (_kept(2000, 9).size, 12)
    assert_allclose(back["position"], got.position, rtol=1e-12, atol=0)   # 13 significant digits


def test_memory_check_counts_the_steps_held():
    # 250 vehicles x 3600 s at 0.01 s = 90e6 values: too many to hold, fine to stream
    sc = Scenario.from_dict({"name": "long", "duration": 3600.0,
                             "network": {"kind": "straight", "length": 120000.0},
                             "vehicles": [{"id": "lead", "role": "lead"}, {"id": "hv", "role": "HV", "count": 249}]})
    with pytest.raises(ScenarioError, match=r"scenario\.duration = 3600: .* exceed the limit"):
        prepare_run(sc)
    held = recorder.held_rows(sc.n_steps + 1, 250, 1, streamed=True)
    assert held * 250 <= recorder.CHUNK_CELLS + recorder.PREVIEW_CELLS + 2 * 250
    prepare_run(sc, held_rows=held)
    prepare_run(sc, held_rows=recorder.held_rows(sc.n_steps + 1, 250, 10))   # every 10th: 9e6 values


# --------------------------------------------------------------------------------------------------------
# run_scenario.py
def test_cli_default_is_the_old_csv_and_record_every_thins_it(tmp_path, capsys):
    args = ["fig5-atc", "--set", "duration=5", "--no-plots", "--engine", "array"]
    assert run_cli([*args, "--out", str(tmp_path / "a")]) == 0
    assert run_cli([*args, "--out", str(tmp_path / "b"), "--record-every", "50"]) == 0
    ref = simulate(load_scenario("fig5-atc", ["duration=5"]), engine="array")
    export.write_trajectories(ref, tmp_path / "ref.csv")
    a, b = tmp_path / "a" / "fig5-atc", tmp_path / "b" / "fig5-atc"
    assert (a / "trajectories.csv").read_bytes() == (tmp_path / "ref.csv").read_bytes()
    text = (b / "trajectories.csv").read_text().splitlines()
    assert text[0] == ",".join(export.COLUMNS) and len(text) == 1 + 11 * 12
    assert [line.split(",")[0] for line in text[1::12]] == [f"{k * 0.5:.13g}" for k in range(11)]
    sa, sb = json.loads((a / "summary.json").read_text()), json.loads((b / "summary.json").read_text())
    assert sa["vehicles"] == sb["vehicles"] and sb["settings"]["steps_run"] == 500


def test_cli_parquet_holds_the_csv_rows(tmp_path):
    pytest.importorskip("pyarrow")
    args = ["fig5-atc", "v2x-lossy", "--set", "duration=5", "--no-plots", "--engine", "array"]
    assert run_cli([*args, "--out", str(tmp_path / "csv")]) == 0
    assert run_cli([*args, "--out", str(tmp_path / "pq"), "--format", "parquet", "--record-every", "3"]) == 0
    for name in ("fig5-atc", "v2x-lossy"):
        assert not (tmp_path / "pq" / name / "trajectories.csv").exists()
        csv = export.read_trajectories(tmp_path / "csv" / name / "trajectories.csv")
        pq = export.read_trajectories(tmp_path / "pq" / name / "trajectories.parquet")
        kept = _kept(500, 3)
        assert pq["ids"] == csv["ids"]
        for col in ("time", *FIELDS):
            # the CSV has 13 significant digits, the parquet file every bit; NaN (an empty field) is null
            assert_allclose(pq[col], csv[col][kept], rtol=1e-12, atol=1e-13, equal_nan=True, err_msg=col)
        modes = [line.rsplit(",", 1)[1] for line in
                 (tmp_path / "csv" / name / "trajectories.csv").read_text().splitlines()[1:]]
        assert_array_equal(pq["mode"], np.array(modes, dtype=object).reshape(-1, 12)[kept])
    assert {"acc", "atc"} <= set(pq["mode"][:, 1])   # v2x-lossy: the CAV's mode changes with the link


def test_parquet_without_pyarrow_is_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(export, "has_parquet", lambda: False)
    code = run_cli(["fig5-atc", "--format", "parquet", "--out", str(tmp_path / "out"), "--no-plots"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "--format parquet: needs pyarrow" in err[0]
    assert not (tmp_path / "out").exists()


def test_sumo_engine_streams_the_same_rows(tmp_path):
    args = ["fig5-atc", "--set", "duration=3", "--no-plots", "--record-every", "20"]
    assert run_cli([*args, "--out", str(tmp_path / "sumo")]) == 0
    assert run_cli([*args, "--out", str(tmp_path / "array"), "--engine", "array"]) == 0
    a = export.read_trajectories(tmp_path / "sumo" / "fig5-atc" / "trajectories.csv")
    b = export.read_trajectories(tmp_path / "array" / "fig5-atc" / "trajectories.csv")
    assert a["time"].shape == (16, 12)
    assert_allclose(a["position"], b["position"], rtol=0, atol=1e-6)   # the engines' 1e-6 m
