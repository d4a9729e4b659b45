"""Sweeps: grid parsing, validation before any run, the tidy CSV, resume, determinism, executors."""

import csv
import json
import math
import os
import signal
import subprocess
import sys
import threading
import tracemalloc
from concurrent.futures import Future, ProcessPoolExecutor

import numpy as np
import pytest
from numpy.testing import assert_allclose

from sumo_vring.engines.single import simulate
from sumo_vring.scenario import load_scenario
from sumo_vring.core import errors
from sumo_vring.core.cli_common import pending_signals, signals_deferred
from sumo_vring.sweep import (CSV_NAME, MAX_POINTS, META_NAME, InlineExecutor, SweepError, grid_points, parse_axis,
                              parse_grid, prepare, run_sweep)
from sumo_vring.sweep.cli import main

SMALL = ["cav.beta=0.4:0.6:0.1", "cav.beta_b=0,0.2"]


def _csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


# ----------------------------------------------------------------------------------------------------------
def test_ranges_are_inclusive_decimal_grids():
    beta = parse_axis("cav.beta=0:1:0.05")
    assert len(beta) == 21 and beta.values[0] == 0.0 and beta.values[-1] == 1.0
    assert beta.values[3] == 0.15 and beta.values[7] == 0.35     # what --set cav.beta=0.15 gives, not 3*0.05
    assert len(parse_axis("cav.beta_b=0:0.3:0.01")) == 31       # 21 x 31 = 651 runs for Fig. 6
    n = parse_axis("n_behind=1:20")
    assert n.values == tuple(range(1, 21)) and all(type(v) is int for v in n.values)
    assert parse_axis("cav.beta_b=0, 0.2").values == (0, 0.2)
    assert parse_axis("cav.law=acc,atc").values == ("acc", "atc")
    pts = grid_points([parse_axis("a=1:2"), parse_axis("b=5,6")])
    assert pts == [{"a": 1, "b": 5}, {"a": 1, "b": 6}, {"a": 2, "b": 5}, {"a": 2, "b": 6}]  # first slowest


def test_sweep_error_is_the_shared_input_error():
    # one error module (sumo_vring.core.errors); the old import path keeps working
    assert SweepError is errors.SweepError and issubclass(SweepError, errors.InputError)


def test_points_are_counted_before_any_value_is_made():
    # floor((stop - start) / step) + 1 in decimal arithmetic: 0:1e12:1e-12 has 1e24 + 1 values; bounded by the
    # memory the refusals take (no values made: well under 1 MB), not by a clock
    tracemalloc.start()
    with pytest.raises(SweepError, match=r"--grid cav.beta=0:1e12:1e-12: about 1.000E\+24 points, more than "
                                         r"the limit of 100000 \(--max-points N allows more"):
        parse_axis("cav.beta=0:1e12:1e-12")
    with pytest.raises(SweepError, match="too many points to count"):
        parse_axis("cav.beta=0:1e999999:1e-999999")        # the count itself overflows the decimal context
    # three axes of 1000: 1e9 points, refused from the product of the lengths without making the points
    with pytest.raises(SweepError, match=r"--grid 1000 x 1000 x 1000: 1000000000 points, more than the limit"):
        parse_grid(["a=1:1000", "b=1:1000", "c=1:1000"])
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 1_000_000, peak       # 1000 values of one axis are ~30 kB; 1e9 points would be ~1e11 B
    assert MAX_POINTS == 100_000
    assert len(parse_axis("cav.beta=1:100000")) == 100_000                 # the limit itself is allowed
    assert len(parse_axis("cav.beta=0:1:0.1", max_points=11)) == 11
    with pytest.raises(SweepError, match="11 points, more than the limit of 10"):
        parse_axis("cav.beta=0:1:0.1", max_points=10)
    with pytest.raises(SweepError, match="6 points, more than the limit of 5"):
        prepare("fig5-atc", ["cav.beta=0.4,0.5,0.6", "cav.beta_b=0,0.2"], max_points=5)


@pytest.mark.parametrize("grid, message", [
    ("cav.beta=0:x:0.05", r"--grid cav.beta=0:x:0.05: 'x' is not a number"),
    ("cav.beta=1:0:0.05", r"empty range \(stop 0 < start 1\)"),
    ("cav.beta=0:1:0", r"step 0 must be > 0"),
    ("cav.beta=0:1:-0.1", r"step -0.1 must be > 0"),
    ("cav.beta=0:1:2:3", r"a range is START:STOP"),
    ("cav.beta", r"must be KEY=START:STOP\[:STEP\] or KEY=V1,V2"),
    ("cav.beta=1,,2", r"empty value"),
    ("cav.bta=0:1:0.5", r"--grid cav.bta=0.0: .*unknown key 'bta'"),
    ("nosuch.beta=0:1", r"unknown key 'nosuch.beta'"),
    # the bounds themselves are scenario.py's: only that the axis and the field are named is checked here
    ("cav.beta=-1:1:0.5", r"--grid cav.beta=-1.0: vehicles\[cav\]: ATC.beta = -1.0: must be in \[0, "),
    ("n_behind=0:3", r"--grid n_behind=0: n_behind = 0: must be an integer"),
    ("n_behind=1:3:0.5", r"--grid n_behind=1.0: n_behind = 1.0: must be an integer"),
])
def test_bad_grids_are_one_clear_error(grid, message):
    with pytest.raises(SweepError, match=message):
        prepare("fig5-atc", [grid])


def test_bad_grid_on_the_command_line_exits_2_before_anything_runs(tmp_path, capsys):
    out = tmp_path / "never"
    assert main(["fig5-atc", "--grid", "cav.beta=0:x:1", "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["sumo_vring.sweep: error: --grid cav.beta=0:x:1: 'x' is not a number"]
    assert not out.exists()
    assert main(["fig5-atc", "--grid", "cav.beta=0:1", "--grid", "cav.beta=0,1", "--out", str(out)]) == 2
    assert "swept twice" in capsys.readouterr().err
    assert main(["nosuch", "--grid", "cav.beta=0:1", "--out", str(out)]) == 2
    assert "unknown scenario 'nosuch'" in capsys.readouterr().err
    assert not out.exists()


def test_module_entry_point_exits_2(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "sumo_vring.sweep", "fig5-atc", "--grid", "cav.beta=1:0",
                           "--out", str(tmp_path / "x")], capture_output=True, text=True)
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines() == [
        "sumo_vring.sweep: error: --grid cav.beta=1:0: empty range (stop 0 < start 1)"]


# ----------------------------------------------------------------------------------------------------------
def test_rows_are_the_runs_summaries(tmp_path):
    res = run_sweep("fig5-atc", SMALL, executor=InlineExecutor(), out=tmp_path, progress=False)
    rows = _csv(tmp_path / CSV_NAME)
    assert len(rows) == 6 and res.computed == 6
    assert list(rows[0])[:5] == ["cav.beta", "cav.beta_b", "status", "collision", "collision_time"]
    ids = load_scenario("fig5-atc").ids
    assert list(rows[0])[5:] == ([f"energy_{i}" for i in ids] + [f"min_speed_{i}" for i in ids]
                                 + [f"min_headway_{i}" for i in ids])
    assert [(r["cav.beta"], r["cav.beta_b"]) for r in rows] == [
        ("0.4", "0"), ("0.4", "0.2"), ("0.5", "0"), ("0.5", "0.2"), ("0.6", "0"), ("0.6", "0.2")]
    # the row of (0.5, 0.2) is the fig5-atc preset run on its own (written with round-trip precision)
    ref = simulate(load_scenario("fig5-atc"), engine="array")
    row = rows[3]
    assert row["status"] == "ok" and row["collision"] == "false" and row["collision_time"] == ""
    for j, vid in enumerate(ids):
        assert float(row[f"energy_{vid}"]) == ref.energy[-1, j]
        assert float(row[f"min_speed_{vid}"]) == ref.speed[:, j].min()
    assert row["min_headway_lead"] == ""
    assert float(row["min_headway_cav"]) == np.min(ref.headway[:, 1])
    assert_allclose(res.column("energy_cav")[3], ref.energy[-1, 1], rtol=0, atol=0)


def test_a_collision_is_recorded_and_the_sweep_goes_on(tmp_path):
    # ACC (beta_B = 0) with N = 20 crashes at t = 40.48 s (see tests/test_batch_engine.py)
    res = run_sweep("fig5-atc", ["n_behind=19,20", "cav.beta_b=0,0.2"], executor=InlineExecutor(),
                    out=tmp_path, progress=False)
    status = [r["status"] for r in res.rows]
    assert status == ["ok", "ok", "collision", "ok"]
    rows = _csv(tmp_path / CSV_NAME)
    assert rows[2]["collision"] == "true" and float(rows[2]["collision_time"]) == 40.48
    assert rows[2]["energy_hv19"] != ""      # energy up to the crash is kept
    assert rows[0]["energy_hv19"] == ""      # N = 19 has no hv19: empty cell
    assert rows[3]["collision"] == "false"


def test_resume_skips_finished_points_and_ends_byte_identical(tmp_path):
    fresh = tmp_path / "fresh"
    run_sweep("fig5-atc", SMALL, executor=InlineExecutor(), out=fresh, progress=False)
    reference = (fresh / CSV_NAME).read_bytes()
    # an interrupted sweep: keep the header, two finished rows and half of a third line
    part = tmp_path / "part"
    run_sweep("fig5-atc", SMALL, executor=InlineExecutor(), out=part, progress=False)
    lines = (part / CSV_NAME).read_bytes().split(b"\n")
    (part / CSV_NAME).write_bytes(b"\n".join(lines[:3]) + b"\n" + lines[5][:40])
    res = run_sweep("fig5-atc", SMALL, executor=InlineExecutor(), out=part, progress=False)
    assert res.computed == 4
    assert (part / CSV_NAME).read_bytes() == reference
    again = run_sweep("fig5-atc", SMALL, executor=InlineExecutor(), out=part, progress=False)
    assert again.computed == 0 and (part / CSV_NAME).read_bytes() == reference
    assert [r["energy_cav"] for r in again.rows] == [r["energy_cav"] for r in res.rows]


class _InterruptAfter(InlineExecutor):
    """Completes ``n`` tasks; the next one fails with KeyboardInterrupt a moment later (Ctrl-C mid-sweep),
    after the finished ones have been handed back; later tasks never start."""

    def __init__(self, n):
        self.n = n

    def submit(self, fn, /, *args, **kwargs):
        self.n -= 1
        if self.n >= 0:
            return super().submit(fn, *args, **kwargs)
        fut = Future()
        if self.n == -1:
            threading.Timer(0.2, fut.set_exception, (KeyboardInterrupt(),)).start()
        return fut


def test_an_interrupted_sweep_keeps_what_it_did(tmp_path):
    fresh = tmp_path / "fresh"
    run_sweep("fig5-atc", SMALL, executor=InlineExecutor(), out=fresh, progress=False)
    out = tmp_path / "cut"
    with pytest.raises(KeyboardInterrupt):
        run_sweep("fig5-atc", SMALL, executor=_InterruptAfter(2), out=out, chunk_size=1, progress=False)
    assert len(_csv(out / CSV_NAME)) == 2                  # appended as they finished
    with pytest.raises(KeyboardInterrupt):
        run_sweep("fig5-atc", SMALL, executor=_InterruptAfter(1), out=out, chunk_size=1, progress=False)
    assert len(_csv(out / CSV_NAME)) == 3
    res = run_sweep("fig5-atc", SMALL, executor=InlineExecutor(), out=out, chunk_size=1, progress=False)
    assert res.computed == 3
    assert (out / CSV_NAME).read_bytes() == (fresh / CSV_NAME).read_bytes()


def test_another_sweep_in_the_same_folder_is_refused(tmp_path):
    run_sweep("fig5-atc", ["cav.beta=0.5"], executor=InlineExecutor(), out=tmp_path, progress=False)
    with pytest.raises(SweepError, match="holds a different sweep"):
        run_sweep("fig5-atc", ["cav.beta=0.6"], executor=InlineExecutor(), out=tmp_path, progress=False)


def test_process_pool_gives_the_same_bytes(tmp_path):
    run_sweep("fig5-atc", SMALL, executor=InlineExecutor(), out=tmp_path / "a", progress=False)
    with ProcessPoolExecutor(2) as pool:
        run_sweep("fig5-atc", SMALL, executor=pool, out=tmp_path / "b", chunk_size=2, progress=False)
    run_sweep("fig5-atc", SMALL, out=tmp_path / "c", progress=False)   # default: local pool, all cores
    ref = (tmp_path / "a" / CSV_NAME).read_bytes()
    assert (tmp_path / "b" / CSV_NAME).read_bytes() == ref
    assert (tmp_path / "c" / CSV_NAME).read_bytes() == ref


def test_sumo_engine_sweep_agrees_with_the_batch_engine(tmp_path):
    grid = ["cav.beta_b=0,0.2"]
    batch = run_sweep("fig5-atc", grid, executor=InlineExecutor(), progress=False)
    sumo = run_sweep("fig5-atc", grid, engine="sumo", workers=2, out=tmp_path, progress=False)
    assert [r["status"] for r in sumo.rows] == ["ok", "ok"]
    for col in ("energy_cav", "energy_chv", "min_speed_chv", "min_headway_cav"):
        # trajectories agree to 1e-6 m / 1e-9 m/s (test_batch_engine); energies and extremes follow
        assert_allclose(sumo.column(col), batch.column(col), rtol=1e-9, err_msg=col)


def test_dask_local_cluster(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        ex = client.get_executor()
        run_sweep("fig5-atc", SMALL, executor=ex, out=tmp_path / "batch", chunk_size=2, progress=False)
        # one SUMO per worker process (threads_per_worker=1): libsumo allows one instance per process
        sumo = run_sweep("fig5-atc", ["cav.beta_b=0,0.2"], engine="sumo", executor=ex, progress=False)
    ref = tmp_path / "ref"
    run_sweep("fig5-atc", SMALL, executor=InlineExecutor(), out=ref, progress=False)
    assert (tmp_path / "batch" / CSV_NAME).read_bytes() == (ref / CSV_NAME).read_bytes()
    assert [r["status"] for r in sumo.rows] == ["ok", "ok"]
    assert not math.isnan(sumo.column("energy_chv")[1])


# ----------------------------------------------------------------------------------------------------------
# the --out folder: read and checked before anything is written
def test_a_last_line_cut_inside_its_last_cell_is_recomputed(tmp_path):
    # a cut inside the last cell leaves the right number of cells but a wrong number: the line has no
    # newline, so it is the one an interruption cut, and it is recomputed
    run_sweep("fig5-atc", SMALL, executor=InlineExecutor(), out=tmp_path, progress=False)
    reference = (tmp_path / CSV_NAME).read_bytes()
    (tmp_path / CSV_NAME).write_bytes(reference[:-3])
    res = run_sweep("fig5-atc", SMALL, executor=InlineExecutor(), out=tmp_path, progress=False)
    assert res.computed == 1 and (tmp_path / CSV_NAME).read_bytes() == reference


@pytest.mark.parametrize("name, content, message", [
    (META_NAME, b"\xff\xfe\x00garbage", r"sweep.json' is corrupt \(not UTF-8 text at byte 0\)"),
    (META_NAME, b'{"scenario": "fig5-atc", "grid": {', r"sweep.json' is corrupt \(invalid JSON: .* line 1"),
    (META_NAME, b"[1, 2]", r"sweep.json' is corrupt \(not a sweep record"),
    (CSV_NAME, b"\x89PNG\r\n\x1a\n\x00\x00", r"sweep.csv' is corrupt \(not UTF-8 text at byte 0\)"),
    (CSV_NAME, b"a,b,c\n1,2,3\n", r"sweep.csv': its header has other columns than this sweep"),
])
def test_a_corrupt_store_is_one_error_and_left_untouched(tmp_path, name, content, message):
    run_sweep("fig5-atc", ["cav.beta=0.5"], executor=InlineExecutor(), out=tmp_path, progress=False)
    (tmp_path / name).write_bytes(content)
    before = {p.name: p.read_bytes() for p in tmp_path.iterdir()}
    with pytest.raises(SweepError, match=message):
        run_sweep("fig5-atc", ["cav.beta=0.5"], executor=InlineExecutor(), out=tmp_path, progress=False)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_corrupt_rows_are_refused_not_skipped(tmp_path):
    run_sweep("fig5-atc", SMALL, executor=InlineExecutor(), out=tmp_path, progress=False)
    lines = (tmp_path / CSV_NAME).read_text().splitlines(keepends=True)
    for bad, message in ((lines[2].replace(",ok,", ",ok,x,", 1), r"line 3 has \d+ cells, the header \d+"),
                         (lines[2].replace(",false,", ",maybe,", 1), r"line 3: collision = 'maybe'"),
                         ("0.9" + lines[2][3:], r"line 3: cav.beta=0.9;cav.beta_b=0.2 is not a point"),
                         (lines[2][:-20] + "\0" + lines[2][-19:], r"line 3: min_headway_hv9 = .* not a number")):
        (tmp_path / CSV_NAME).write_text("".join(lines[:2] + [bad] + lines[3:]))
        with pytest.raises(SweepError, match=message):
            run_sweep("fig5-atc", SMALL, executor=InlineExecutor(), out=tmp_path, progress=False)


def test_a_refused_folder_gets_nothing_written(tmp_path):
    # a folder with another sweep's CSV but no sweep.json: refused, and no sweep.json appears in it
    (tmp_path / CSV_NAME).write_text("x,y\n1,2\n")
    with pytest.raises(SweepError, match="header has other columns"):
        run_sweep("fig5-atc", ["cav.beta=0.5"], executor=InlineExecutor(), out=tmp_path, progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == [CSV_NAME]
    meta = tmp_path / "other"
    run_sweep("fig5-atc", ["cav.beta=0.5"], executor=InlineExecutor(), out=meta, progress=False)
    assert json.loads((meta / META_NAME).read_text())["grid"] == {"cav.beta": ["0.5"]}


def test_no_finished_run_leaves_no_folder(tmp_path):
    out = tmp_path / "a" / "b"
    with pytest.raises(KeyboardInterrupt):
        run_sweep("fig5-atc", SMALL, executor=_InterruptAfter(0), out=out, chunk_size=1, progress=False)
    assert list(tmp_path.iterdir()) == []            # not even the folders it made for --out


def _until(event) -> None:
    """Run Python bytecode until ``event()`` (a signal handler runs between bytecodes), without a clock."""
    for _ in range(10_000_000):
        if event():
            return
    raise AssertionError("the event never happened")


@pytest.fixture
def python_sigint():
    """Python's own Ctrl-C handler for the test, also when the suite was started with SIGINT ignored (a
    background job); the previous handler afterwards."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def test_signals_are_deferred_to_the_end_of_the_block(python_sigint):
    with pytest.raises(KeyboardInterrupt):
        with signals_deferred():
            os.kill(os.getpid(), signal.SIGINT)
            _until(lambda: pending_signals)            # the handler runs meanwhile and only records it
            reached = True
    assert reached
    with signals_deferred(deliver=False):
        os.kill(os.getpid(), signal.SIGINT)
        _until(lambda: pending_signals)
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
