"""Ctrl-C at any moment (issue 20 §5): while Python imports the entry point, during the clean-up of a first
Ctrl-C (a second one), and while the process exits. Always one line (or none, when the process had already
ended), exit 130 / 143, no traceback, nothing left behind. Real signals, sent when an event is seen: an
import line of ``python -X importtime``, a temporary folder appearing, a line printed; never after a delay."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from harness import (EXIT_FOR, HANG, POLL, ROOT, Result, appears, assert_one_line, leftovers, snapshot, start,
                     wait_for)

#: an entry point each, with arguments that would run for a while and write into the work folder
COMMANDS = [
    ("run", ["fig5-acc", "--out", "out"]),
    ("run-open", ["highway-onramp", "--out", "out"]),
    ("sweep", ["fig5-atc", "--grid", "cav.beta=0:1:0.1", "--out", "new"]),
    ("energy", ["--out", "new"]),
    ("analysis", ["chart", "--size", "401", "--out", "new"]),
    ("compare", [str(ROOT / "no-such-run"), str(ROOT / "sumo_vring/presets/realdata-demo.csv"), "--vehicle", "cav"]),
    ("identify", ["realdata-demo", "--vehicle", "cav", "--fit", "alpha,beta", "--recording",
                  str(ROOT / "sumo_vring/presets/realdata-demo.csv"), "--time", "time_s", "--speed", "cav_speed_mps",
                  "--start", "3605"]),
    ("study", ["highway-onramp", "--penetration", "0", "--seeds", "1", "--out", "new"]),
]
#: modules whose import line means "the start-up is under way": the guard's own module (the earliest
#: moment it covers) and the error module (imported later, in the middle of the imports)
MARKERS = ("sumo_vring.core.interrupts", "sumo_vring.core.errors")


def _module(line: str) -> str:
    """The module of a ``-X importtime`` line ("import time: self | cumulative | module")."""
    return line.rsplit("|", 1)[-1].strip() if line.startswith("import time:") else ""


def _not_import_lines(text: str) -> str:
    return "".join(line for line in text.splitlines(True) if not line.startswith("import time:"))


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    (tmp_path / "out").mkdir()
    return tmp_path


@pytest.mark.parametrize("marker", MARKERS)
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("name, args", COMMANDS, ids=[c[0] for c in COMMANDS])
def test_a_signal_during_the_imports_is_one_line(workdir, name, args, sig, marker):
    before = snapshot(workdir)
    proc = start(name.split("-")[0], *args, cwd=workdir, python_flags=("-X", "importtime"))
    seen = []
    for line in proc.stderr:                  # the child goes on importing while the line is read
        seen.append(line)
        if _module(line) == marker:
            proc.send_signal(sig)
            break
    assert seen and _module(seen[-1]) == marker, "".join(seen)[-2000:]
    out, err = proc.communicate(timeout=HANG)
    result = Result(proc.returncode, out, _not_import_lines("".join(seen) + err))
    assert_one_line(result, r"interrupted( while starting)?: nothing written$", code=EXIT_FOR[sig])
    assert snapshot(workdir) == before


def test_a_second_ctrl_c_during_the_clean_up_is_ignored(workdir):
    # the first Ctrl-C lands while the run streams into its temporary folder; more follow at once, as from an
    # impatient user, while that folder is removed: still one line, 130, nothing left
    before = snapshot(workdir)
    proc = start("run", "ring-human", "--set", "duration=3000", "--no-plots", "--out", "out", cwd=workdir)
    wait_for(proc, appears(workdir, "out/.ring-human.tmp-*/*trajectories*"), "the run streams its trajectories")
    proc.send_signal(signal.SIGINT)
    while proc.poll() is None:
        try:
            proc.send_signal(signal.SIGINT)
        except ProcessLookupError:
            break
        time.sleep(POLL / 2)                  # pacing only: the loop ends on the event (the process ended)
    out, err = proc.communicate(timeout=HANG)
    assert_one_line(Result(proc.returncode, out, err), r"interrupted: nothing written$", code=130)
    assert snapshot(workdir) == before and leftovers(workdir) == []


def test_a_second_ctrl_c_to_a_sweep_pool_is_ignored(workdir):
    # the pool's workers are up (their process group gets every Ctrl-C too, as in a terminal); the second and
    # later ones come while the pool is being stopped
    proc = start("sweep", "fig5-atc", "--grid", "cav.beta=0:1:0.1", "--set", "duration=20", "--workers", "2",
                 "--chunk-size", "1", "--out", "new", cwd=workdir, session=True)
    tasks = Path(f"/proc/{proc.pid}/task")
    wait_for(proc, lambda: any(p.read_text().split() for p in tasks.glob("*/children")), "the workers started")
    os.killpg(proc.pid, signal.SIGINT)
    while proc.poll() is None:
        try:
            os.killpg(proc.pid, signal.SIGINT)
        except ProcessLookupError:
            break
        time.sleep(POLL / 2)                  # pacing only
    out, err = proc.communicate(timeout=HANG)
    assert_one_line(Result(proc.returncode, out, err), r"^sumo_vring\.sweep: interrupted: ", code=130)
    assert leftovers(workdir) == []
    with pytest.raises(ProcessLookupError):                   # no worker left running
        os.killpg(proc.pid, 0)


def test_a_ctrl_c_while_exiting_keeps_the_complete_outputs(workdir):
    # the signal comes once the command printed its last line: either the process had already ended (exit 0,
    # no line) or it says so in one line and exits 130; the run folder is complete either way
    proc = start("run", "fig1a", "--engine", "array", "--set", "duration=1", "--no-plots", "--out", "out",
                 cwd=workdir)
    lines = []
    for line in proc.stdout:
        lines.append(line)
        if line.startswith("output in "):
            try:
                proc.send_signal(signal.SIGINT)
            except ProcessLookupError:
                pass
            break
    out, err = proc.communicate(timeout=HANG)
    assert any(line.startswith("output in ") for line in lines), (lines, err)
    if proc.returncode == 0:
        assert err == ""
    else:
        assert_one_line(Result(proc.returncode, out, err), r"run_scenario\.py: interrupted( while exiting: every "
                        r"output was already complete|: 1 finished run\(s\) kept in out: fig1a)$", code=130)
    assert {p.name for p in (workdir / "out" / "fig1a").iterdir()} >= {"summary.json", "trajectories.csv"}
    assert leftovers(workdir) == []


def test_the_guard_leaves_a_plain_import_alone():
    # importing the package (a library user, a test) installs no handler: only entry points are guarded
    # (compared with the handler before the import: a CI runner may start the suite with SIGINT ignored)
    code = ("import signal; before = signal.getsignal(signal.SIGINT); import sumo_vring.core.interrupts, "
            "sumo_vring.core.cli_common; print(signal.getsignal(signal.SIGINT) is before)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=HANG,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert proc.stdout.strip() == "True", proc.stderr


def test_ctrl_c_while_the_figure_worker_draws_the_energy_study_leaves_nothing(workdir, monkeypatch):
    # one worker with the figure process forced on: Ctrl-C to the whole group (as a terminal sends it) once the
    # study's temporary files exist, i.e. while its figures are being drawn by the second process, which is
    # ended before the temporary files are removed: one line, 130, nothing left, no worker left running
    monkeypatch.setenv("SUMO_VRING_FIGURES", "process")
    before = snapshot(workdir)
    proc = start("energy", "--workers", "1", "--out", "new", cwd=workdir, session=True)
    wait_for(proc, appears(workdir, "new/.energy_map.*.png"), "the study writes its files")
    os.killpg(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=HANG)
    assert_one_line(Result(proc.returncode, out, err), r"interrupted: nothing written$", code=130)
    assert snapshot(workdir) == before and leftovers(workdir) == []
    with pytest.raises(ProcessLookupError):      # the group is gone: the figure worker too
        os.killpg(proc.pid, 0)
