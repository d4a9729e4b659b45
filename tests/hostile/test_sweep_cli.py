"""Hostile input to ``python -m sumo_vring.sweep`` (issue 8): every case is one line naming the flag, field or
file, exit 2, no traceback, and the whole work folder byte-identical after (a refused --out is not even
created). Then SIGINT / SIGTERM on a running sweep: one line saying what was kept, exit 130 / 143, no
temporary files, and a resume that ends with the CSV an uninterrupted sweep writes.

Tests run as root, for whom a chmod'ed read-only folder is still writable (and os.access says so): the
unwritable locations are therefore a path under a file (``/proc/version/x``, and a file in the work folder)
and ``/proc/...``, where not even root can make a folder."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
from pathlib import Path

import pytest
from harness import (EXIT_FOR, HANG, Result, assert_one_line, assert_refused, command, leftovers, run, snapshot,
                     wait_for)

from sumo_vring.sweep import CSV_NAME, META_NAME, InlineExecutor, run_sweep

EARLIER = ["--grid", "cav.beta=0.5"]        # the sweep already in workdir/done (one run)


@pytest.fixture(scope="module")
def earlier(tmp_path_factory) -> dict[str, bytes]:
    """The files of a finished one-run sweep (fig5-atc, cav.beta=0.5)."""
    out = tmp_path_factory.mktemp("earlier")
    run_sweep("fig5-atc", ["cav.beta=0.5"], executor=InlineExecutor(), out=out, progress=False)
    return {name: (out / name).read_bytes() for name in (META_NAME, CSV_NAME)}


@pytest.fixture
def workdir(tmp_path: Path, earlier) -> Path:
    """tmp/done (a finished sweep), tmp/a_file, tmp/outside (must never change)."""
    (tmp_path / "done").mkdir()
    for name, data in earlier.items():
        (tmp_path / "done" / name).write_bytes(data)
    (tmp_path / "a_file").write_text("not a folder\n")
    (tmp_path / "outside" / "data").mkdir(parents=True)
    (tmp_path / "outside" / "data" / "precious.csv").write_text("a,b\n1,2\n")
    return tmp_path


def unused_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


G = ["--grid", "cav.beta=0:1:0.5"]           # a valid grid for the cases that break something else

# (id, args after the scenario, pattern naming the flag / field / file); --out new unless the args say
CASES = [
    # grids
    ("unknown-key", ["--grid", "nosuch.beta=0:1"], r"--grid nosuch\.beta=0: unknown key 'nosuch\.beta'"),
    ("unknown-param", ["--grid", "cav.bta=0:1:0.5"], r"--grid cav\.bta=0\.0: vehicles\[cav\].*unknown key 'bta'"),
    ("not-a-number", ["--grid", "cav.beta=0:x:0.1"], r"--grid cav\.beta=0:x:0\.1: 'x' is not a number"),
    ("empty-range", ["--grid", "cav.beta=1:0"], r"--grid cav\.beta=1:0: empty range"),
    ("step-zero", ["--grid", "cav.beta=0:1:0"], r"--grid cav\.beta=0:1:0: step 0 must be > 0"),
    ("step-negative", ["--grid", "cav.beta=0:1:-0.1"], r"--grid cav\.beta=0:1:-0\.1: step -0\.1 must be > 0"),
    ("four-parts", ["--grid", "cav.beta=0:1:2:3"], r"--grid cav\.beta=0:1:2:3: a range is START:STOP"),
    ("no-equals", ["--grid", "cav.beta"], r"--grid 'cav\.beta': must be KEY=START:STOP"),
    ("empty-list-item", ["--grid", "cav.beta=1,,2"], r"--grid cav\.beta=1,,2: empty value"),
    ("nan-bound", ["--grid", "cav.beta=0:nan:0.1"], r"--grid cav\.beta=0:nan:0\.1: 'nan' is not a finite"),
    ("inf-step", ["--grid", "cav.beta=0:1:inf"], r"--grid cav\.beta=0:1:inf: 'inf' is not a finite"),
    ("nan-value", ["--grid", "cav.beta=nan"], r"--grid cav\.beta=nan: vehicles\[cav\]: ATC\.beta = nan"),
    ("inf-value", ["--grid", "cav.beta=0.5,inf"], r"--grid cav\.beta=inf: vehicles\[cav\]: ATC\.beta = inf"),
    ("out-of-range", ["--grid", "cav.beta=-1:1:0.5"], r"--grid cav\.beta=-1\.0: vehicles\[cav\]: ATC\.beta"),
    ("n-behind-zero", ["--grid", "n_behind=0:3"], r"--grid n_behind=0: n_behind = 0"),
    ("swept-twice", ["--grid", "cav.beta=0:1", "--grid", "cav.beta=0,1"], r"--grid cav\.beta: swept twice"),
    ("no-grid", [], r"give at least one --grid"),
    # counted before anything is made: none of these may hang
    ("1e24-points", ["--grid", "cav.beta=0:1e12:1e-12"], r"--grid cav\.beta=0:1e12:1e-12: about 1\.000E\+24 "
                                                          r"points, more than the limit of 100000"),
    ("uncountable", ["--grid", "cav.beta=0:1e999999:1e-999999"], r"--grid cav\.beta=0:1e999999:1e-999999: "
                                                                  r"the range has too many points"),
    ("1e6-product", ["--grid", "cav.beta=0:1:0.001", "--grid", "cav.beta_b=0:1:0.001"],
     r"--grid 1001 x 1001: 1002001 points, more than the limit of 100000 \(--max-points N"),
    ("1e9-product", ["--grid", "a=1:1000", "--grid", "b=1:1000", "--grid", "c=1:1000"],
     r"--grid 1000 x 1000 x 1000: 1000000000 points"),
    ("over-max-points", ["--grid", "cav.beta=0:1:0.1", "--max-points", "5"], r"11 points, more than the limit of 5"),
    ("max-points-zero", [*G, "--max-points", "0"], r"--max-points 0: must be >= 1"),
    ("max-points-text", [*G, "--max-points", "many"], r"--max-points: invalid int value: 'many'"),
    # workers and chunks
    ("workers-zero", [*G, "--workers", "0"], r"--workers 0: must be >= 1"),
    ("workers-negative", [*G, "--workers", "-3"], r"--workers -3: must be >= 1"),
    ("workers-text", [*G, "--workers", "two"], r"--workers: invalid int value: 'two'"),
    ("workers-float", [*G, "--workers", "1.5"], r"--workers: invalid int value: '1\.5'"),
    ("workers-million", [*G, "--workers", "1000000"], r"--workers 1000000: at most 4 local processes per core"),
    ("chunk-zero", [*G, "--chunk-size", "0"], r"--chunk-size 0: must be >= 1"),
    ("chunk-negative", [*G, "--chunk-size", "-1"], r"--chunk-size -1: must be >= 1"),
    ("engine", [*G, "--engine", "warp"], r"--engine: invalid choice: 'warp'"),
    ("unknown-flag", [*G, "--fast"], r"unrecognized arguments: --fast"),
    # --set and the scenario
    ("set-out-of-range", [*G, "--set", "cav.sigma=-1"], r"scenario 'fig5-atc': vehicles\[cav\]: .*sigma = -1"),
    ("set-unknown-key", [*G, "--set", "nosuch=1"], r"scenario 'fig5-atc': unknown key 'nosuch'"),
    ("set-no-equals", [*G, "--set", "garbage"], r"--set 'garbage': must be KEY=VALUE"),
    ("set-nan", [*G, "--set", "duration=nan"], r"scenario 'fig5-atc': scenario\.duration = nan"),
    ("set-huge-duration", [*G, "--set", "duration=1e9"], r"scenario 'fig5-atc': scenario\.duration"),
    ("set-bad-name", [*G, "--set", "name=../x"], r"scenario\.name"),
]

# the scenario argument replaced (pattern names the scenario)
SCENARIO_CASES = [
    ("unknown-scenario", "nosuch", r"scenario 'nosuch': unknown scenario 'nosuch'"),
    ("missing-file", "inputs/none.toml", r"scenario 'inputs/none\.toml': .*does not exist"),
    ("binary-toml", "inputs/garbage.toml", r"scenario 'inputs/garbage\.toml': .*(UTF-8|TOML)"),
]

# --out problems: (id, --out, pattern)
OUT_CASES = [
    ("out-is-a-file", "a_file", r"--out 'a_file': is an existing file, not a folder"),
    ("out-under-a-file", "a_file/sweep", r"--out 'a_file/sweep': '.*a_file' is a file"),
    ("out-under-proc-file", "/proc/version/x", r"--out '/proc/version/x': '/proc/version' is a file"),
    ("out-in-proc", "/proc/sweep-out", r"--out '/proc/sweep-out': .*(not writable|cannot write there)"),
    ("out-empty", "", r"--out '': must name a folder"),
]


@pytest.mark.parametrize("args, pattern", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_and_nothing_written(workdir, args, pattern):
    assert_refused("sweep", ["fig5-atc", *args, "--out", "new"], pattern, workdir)


@pytest.mark.parametrize("scenario, pattern", [c[1:] for c in SCENARIO_CASES], ids=[c[0] for c in SCENARIO_CASES])
def test_bad_scenario_is_one_line(workdir, scenario, pattern):
    (workdir / "inputs").mkdir()
    (workdir / "inputs" / "garbage.toml").write_bytes(b"\xff\xfe\x00\x01 = [[[\n")
    assert_refused("sweep", [scenario, *G, "--out", "new"], pattern, workdir)


@pytest.mark.parametrize("out, pattern", [c[1:] for c in OUT_CASES], ids=[c[0] for c in OUT_CASES])
def test_unusable_out_is_refused_before_anything_runs(workdir, out, pattern):
    assert_refused("sweep", ["fig5-atc", *G, "--out", out], pattern, workdir)
    assert not Path("/proc/sweep-out").exists()


def _garbage(path: Path) -> None:
    path.write_bytes(b"\x00\xff\xfe garbage \x89PNG\r\n")


def _truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[:20])          # cut inside the JSON


def _other_header(path: Path) -> None:
    path.write_text("beta,energy\n0.5,300\n")


def _bad_cell(path: Path) -> None:
    head, row = path.read_text().splitlines()[:2]
    path.write_text(f"{head}\n{row.replace(',ok,false,', ',ok,perhaps,', 1)}\n")


def _json_list(path: Path) -> None:
    path.write_text("[1, 2, 3]\n")


def _make_folder(path: Path) -> None:
    path.unlink()
    path.mkdir()
    (path / "inside").write_text("x\n")


# a corrupt or foreign store in --out done: (id, file, how it is spoiled, pattern naming the file)
STORE_CASES = [
    ("json-garbage", META_NAME, _garbage, r"'done/sweep\.json' is corrupt \(not UTF-8"),
    ("json-truncated", META_NAME, _truncate, r"'done/sweep\.json' is corrupt \(invalid JSON"),
    ("json-not-a-record", META_NAME, _json_list, r"'done/sweep\.json' is corrupt \(not a sweep record"),
    ("json-is-a-folder", META_NAME, _make_folder, r"'done/sweep\.json' exists and is not a regular file"),
    ("csv-garbage", CSV_NAME, _garbage, r"'done/sweep\.csv' is corrupt \(not UTF-8"),
    ("csv-other-header", CSV_NAME, _other_header, r"'done/sweep\.csv': its header has other columns"),
    ("csv-bad-cell", CSV_NAME, _bad_cell, r"'done/sweep\.csv' is corrupt \(line 2: collision = 'perhaps'"),
    ("csv-is-a-folder", CSV_NAME, _make_folder, r"'done/sweep\.csv' exists and is not a regular file"),
]


@pytest.mark.parametrize("name, spoil, pattern", [c[1:] for c in STORE_CASES], ids=[c[0] for c in STORE_CASES])
def test_corrupt_store_is_one_line_naming_the_file_and_left_untouched(workdir, name, spoil, pattern):
    spoil(workdir / "done" / name)
    assert_refused("sweep", ["fig5-atc", *EARLIER, "--out", "done"], pattern, workdir)


def test_another_sweep_in_the_folder_is_refused(workdir):
    assert_refused("sweep", ["fig5-atc", "--grid", "cav.beta=0.6", "--out", "done"],
                   r"--out 'done': holds a different sweep \('fig5-atc', engine 'batch', grid cav\.beta\)", workdir)


def test_a_foreign_csv_gets_no_sweep_json_beside_it(workdir):
    (workdir / "theirs").mkdir()
    _other_header(workdir / "theirs" / CSV_NAME)
    assert_refused("sweep", ["fig5-atc", *G, "--out", "theirs"], r"'theirs/sweep\.csv': its header", workdir)


@pytest.mark.parametrize("address, pattern", [
    ("tcp://127.0.0.1:{port}", r"--scheduler 'tcp://127\.0\.0\.1:\d+': cannot connect within 5 s"),
    ("not-an-address", r"--scheduler 'not-an-address': cannot connect within 5 s: missing port"),
    ("", r"--scheduler '': cannot connect"),
], ids=["unused-port", "garbage", "empty"])
def test_unreachable_scheduler_fails_in_seconds(workdir, address, pattern):
    pytest.importorskip("dask.distributed")
    # the line names the 5 s connection timeout: it gives up instead of waiting for a scheduler (no clock here)
    assert_refused("sweep", ["fig5-atc", *G, "--out", "new", "--scheduler", address.format(port=unused_port())],
                   pattern, workdir)


def test_a_valid_sweep_still_runs(workdir):
    # the control case: the same options, valid, exit 0 and write the files
    result = run("sweep", "fig5-atc", *G, "--set", "duration=5", "--out", "new", "--workers", "1",
                 "--no-progress", cwd=workdir)
    assert result.returncode == 0, result.stderr
    written = sorted(p.name for p in (workdir / "new").iterdir())
    assert written in ([CSV_NAME, META_NAME], [CSV_NAME, META_NAME, "sweep.parquet"])   # parquet with pyarrow
    assert result.stderr == ""


# ----------------------------------------------------------------------------------------------------------
# interruption
GRID = ["--grid", "cav.beta=0:1:0.1", "--set", "duration=20"]      # 11 runs of 2000 steps
RUN = ["fig5-atc", *GRID, "--out", "out", "--chunk-size", "1"]


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> bytes:
    """The CSV of the same sweep, uninterrupted, in this process (executors give the same bytes)."""
    out = tmp_path_factory.mktemp("reference")
    run_sweep("fig5-atc", ["cav.beta=0:1:0.1"], overrides=["duration=20"], executor=InlineExecutor(), out=out,
              progress=False)
    return (out / CSV_NAME).read_bytes()


def _rows(path: Path) -> int:
    try:
        return max(0, path.read_bytes().count(b"\n") - 1)
    except OSError:
        return 0


def start_then_signal(args: list[str], workdir: Path, sig: int, ready, *, group: bool) -> subprocess.Popen:
    """Start the sweep in its own session, wait until ``ready()``, then send ``sig`` to it (group: to every
    process of the session, as Ctrl-C in a terminal does)."""
    proc = subprocess.Popen(command("sweep", *args), cwd=workdir, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, stdin=subprocess.DEVNULL, start_new_session=True)
    wait_for(proc, ready, "the event the signal waits for")
    (os.killpg if group else os.kill)(proc.pid, sig)
    return proc


@pytest.mark.parametrize("sig, group, workers", [(signal.SIGINT, True, 2), (signal.SIGTERM, False, 2),
                                                 (signal.SIGTERM, False, 1)],
                         ids=["SIGINT-pool", "SIGTERM-pool", "SIGTERM-serial"])
def test_interrupted_sweep_keeps_its_runs_and_resumes_to_the_same_csv(tmp_path, reference, sig, group, workers):
    # serial (--workers 1) too: each run's row is written as it finishes, not after the last one
    csv_path = tmp_path / "out" / CSV_NAME
    args = [*RUN, "--workers", str(workers)]
    proc = start_then_signal(args, tmp_path, sig, lambda: _rows(csv_path) >= 1, group=group)
    out, err = proc.communicate(timeout=HANG)
    kept = _rows(csv_path)
    assert_one_line(Result(proc.returncode, out, err),
                    rf"^sumo_vring\.sweep: interrupted: {kept} finished runs? kept in out: re-run the same "
                    rf"command to resume$", code=EXIT_FOR[sig])
    assert 1 <= kept < 11
    assert leftovers(tmp_path) == []                          # no hidden temporary file
    with pytest.raises(ProcessLookupError):                   # no worker left running
        os.killpg(proc.pid, 0)
    result = run("sweep", *args, "--no-progress", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert f"11 runs ({11 - kept} computed, {kept} resumed, 0 not ok)" in result.stdout
    assert csv_path.read_bytes() == reference


def test_interrupted_before_any_run_finished_leaves_no_folder(tmp_path):
    # SIGTERM once the pool's workers exist but before a run can have finished: nothing written, no --out
    def workers_started() -> bool:
        return any(p.read_text().split() for p in Path(f"/proc/{proc_pid[0]}/task").glob("*/children"))

    proc_pid = [0]
    proc = subprocess.Popen(command("sweep", "fig5-atc", "--grid", "cav.beta=0:1:0.5", "--out", "a/out",
                                    "--workers", "2", "--chunk-size", "1"),
                            cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            stdin=subprocess.DEVNULL, start_new_session=True)
    proc_pid[0] = proc.pid
    wait_for(proc, workers_started, "the pool's workers started")
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=HANG)
    assert_one_line(Result(proc.returncode, out, err), r"^sumo_vring\.sweep: interrupted: nothing written$",
                    code=143)
    assert snapshot(tmp_path) == {}                           # not even the folders made for --out
