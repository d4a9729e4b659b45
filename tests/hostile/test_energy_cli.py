"""Hostile input to the Fig. 6 energy study, ``python -m sumo_vring.energy_study``, issue 8: bad input is one
line naming the flag or path, exit 2, no traceback, nothing written -- refused before the study runs (it used to run in full and then crash on an
unusable folder). SIGINT / SIGTERM mid-study: "nothing written", exit 130 / 143, no partial file set, no
temporary file, no new empty --out, and an earlier complete file set left as it was.

Tests run as root, for whom a chmod'ed read-only folder is still writable: the unwritable locations are a
path under a file (``/proc/version/x``, a file in the work folder) and ``/proc/...``."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
from pathlib import Path

import pytest
from harness import (EXIT_FOR, HANG, Result, assert_one_line, assert_refused, command, leftovers, snapshot,
                     wait_for)

from sumo_vring.energy_study import OUTPUT_FILES


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    """tmp/study (an earlier complete file set), tmp/a_file, tmp/outside (must never change)."""
    (tmp_path / "study").mkdir()
    for name in OUTPUT_FILES:
        (tmp_path / "study" / name).write_text(f"earlier {name}\n")
    (tmp_path / "a_file").write_text("not a folder\n")
    (tmp_path / "outside").mkdir()
    (tmp_path / "outside" / "precious.csv").write_text("a,b\n1,2\n")
    return tmp_path


def unused_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


CASES = [
    ("out-is-a-file", ["--out", "a_file"], r"--out 'a_file': is an existing file, not a folder"),
    ("out-under-a-file", ["--out", "a_file/study"], r"--out 'a_file/study': '.*a_file' is a file"),
    ("out-under-proc-file", ["--out", "/proc/version/x"], r"--out '/proc/version/x': '/proc/version' is a file"),
    ("out-in-proc", ["--out", "/proc/energy-out"], r"--out '/proc/energy-out': .*(not writable|cannot write)"),
    ("out-empty", ["--out", ""], r"--out '': must name a folder"),
    ("out-missing", [], r"the following arguments are required: --out"),
    ("workers-zero", ["--out", "new", "--workers", "0"], r"--workers 0: must be >= 1"),
    ("workers-negative", ["--out", "new", "--workers", "-2"], r"--workers -2: must be >= 1"),
    ("workers-text", ["--out", "new", "--workers", "all"], r"--workers: invalid int value: 'all'"),
    ("workers-million", ["--out", "new", "--workers", "1000000"], r"--workers 1000000: at most 4 local"),
    ("engine", ["--out", "new", "--engine", "gpu"], r"--engine: invalid choice: 'gpu'"),
    ("unknown-flag", ["--out", "new", "--grid", "cav.beta=0:1"], r"unrecognized arguments: --grid"),
]


def _folder(workdir: Path, name: str) -> None:
    (workdir / "study" / name).unlink()
    (workdir / "study" / name).mkdir()


@pytest.mark.parametrize("args, pattern", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_is_one_line_before_the_study_runs(workdir, args, pattern):
    # refused up front (one line, nothing written), whatever the load: no clock in the test
    assert_refused("energy", args, pattern, workdir)
    assert not Path("/proc/energy-out").exists()


@pytest.mark.parametrize("name", ["energy_map.csv", "savings.png"])
def test_a_folder_where_an_output_file_goes_is_refused(workdir, name):
    _folder(workdir, name)
    assert_refused("energy", ["--out", "study"], rf"--out 'study': 'study/{name}' exists and is not a regular file",
                   workdir)



@pytest.mark.parametrize("address, pattern", [
    ("tcp://127.0.0.1:{port}", r"--scheduler 'tcp://127\.0\.0\.1:\d+': cannot connect within 5 s"),
    ("tcp://", r"--scheduler 'tcp://': cannot connect within 5 s"),
], ids=["unused-port", "no-port"])
def test_unreachable_scheduler_fails_in_seconds(workdir, address, pattern):
    pytest.importorskip("dask.distributed")
    # the line names the 5 s connection timeout: it gives up instead of waiting for a scheduler (no clock here)
    assert_refused("energy", ["--out", "new", "--scheduler", address.format(port=unused_port())], pattern, workdir)


# ----------------------------------------------------------------------------------------------------------
def _workers_started(pid: int) -> bool:
    return any(p.read_text().split() for p in Path(f"/proc/{pid}/task").glob("*/children"))


@pytest.mark.parametrize("sig, group, out", [(signal.SIGINT, True, "new/study"), (signal.SIGTERM, False, "study")],
                         ids=["SIGINT-new-out", "SIGTERM-earlier-study"])
def test_interrupted_study_writes_nothing(workdir, sig, group, out):
    # the signal goes in once the study's process pool is up, i.e. mid-study (the map alone takes seconds);
    # SIGINT to the whole session as Ctrl-C in a terminal does (the workers must not print tracebacks)
    before = snapshot(workdir)
    proc = subprocess.Popen(command("energy", "--out", out, "--workers", "2"), cwd=workdir,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL,
                            start_new_session=True)
    wait_for(proc, lambda: _workers_started(proc.pid), "the pool's workers started")   # the signal lands mid-study
    (os.killpg if group else os.kill)(proc.pid, sig)
    stdout, stderr = proc.communicate(timeout=HANG)
    assert_one_line(Result(proc.returncode, stdout, stderr),
                    r"^sumo_vring\.energy_study: interrupted: nothing written$", code=EXIT_FOR[sig])
    assert snapshot(workdir) == before            # no partial set, no temporary file, no empty new/ or new/study
    assert leftovers(workdir) == []
    with pytest.raises(ProcessLookupError):       # no worker left behind
        os.killpg(proc.pid, 0)

