"""Shared checks of the hostile-input tests: run a CLI in a process of its own as a user would (forked from a
warm interpreter, tests/forkserver.py; a fresh interpreter where a test measures the start-up or sends a
signal), and assert that bad input is one line naming the field, exit 2, no traceback, and the disk
byte-identical before and after."""

from __future__ import annotations

import hashlib
import os
import re
import resource
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
import forkserver  # noqa: E402  (tests/forkserver.py)

ROOT = Path(__file__).resolve().parents[2]
COMMANDS = {
    "run": [str(ROOT / "run_scenario.py")],
    "sweep": ["-m", "sumo_vring.sweep"],
    "energy": ["-m", "sumo_vring.energy_study"],
    "analysis": ["-m", "sumo_vring.analysis"],
    "study": ["-m", "sumo_vring.study"],
    "compare": ["-m", "sumo_vring.compare"],
    "identify": ["-m", "sumo_vring.identify"],
}


@dataclass
class Result:
    returncode: int
    stdout: str
    stderr: str


def snapshot(top: Path) -> dict[str, tuple]:
    """Every entry below ``top`` (hidden ones too): its kind, mode and content hash."""
    out: dict[str, tuple] = {}
    if not top.exists():
        return out
    for path in sorted(top.rglob("*")):
        rel = str(path.relative_to(top))
        st = path.lstat()
        if path.is_symlink():
            out[rel] = ("link", os.readlink(path))
        elif path.is_dir():
            out[rel] = ("dir", st.st_mode)
        else:
            out[rel] = ("file", st.st_mode, hashlib.sha1(path.read_bytes()).hexdigest())
    return out


def command(cli: str, *args: str) -> list[str]:
    return [sys.executable, *COMMANDS[cli], *map(str, args)]


def run(cli: str, *args: str, cwd: Path, timeout: float = 1800, env: dict | None = None,
        fresh: bool = False) -> Result:
    """``cli args`` in a process of its own, stdin /dev/null, its output captured: forked from the warm
    interpreter of :mod:`forkserver` (the same process a user starts, without its 0.3 s of imports), or with
    ``fresh`` (or ``SUMO_VRING_TEST_FORK=0``) a new interpreter."""
    full_env = {**os.environ, **(env or {})}
    if fresh or not forkserver.enabled():
        proc = subprocess.run(command(cli, *args), cwd=cwd, capture_output=True, text=True, timeout=timeout,
                              env=full_env, stdin=subprocess.DEVNULL)
    else:
        proc = forkserver.run([*COMMANDS[cli], *map(str, args)], cwd=cwd, env=full_env, timeout=timeout)
    return Result(proc.returncode, proc.stdout, proc.stderr)


def assert_one_line(result: Result, pattern: str, code: int = 2) -> None:
    """Exit ``code``, exactly one line on stderr matching ``pattern`` (a regex), no traceback."""
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.returncode == code, (result.returncode, result.stderr[-2000:])
    assert "Traceback" not in result.stderr, result.stderr[-2000:]
    assert len(lines) == 1, result.stderr[-2000:]
    assert re.search(pattern, lines[0]), (pattern, lines[0])


def assert_refused(cli: str, args: list[str], pattern: str, workdir: Path, *, code: int = 2,
                   timeout: float = 1800) -> Result:
    """Run ``cli args`` in ``workdir``: one line matching ``pattern``, exit ``code``, and nothing below
    ``workdir`` (which holds --out and everything around it) changed."""
    before = snapshot(workdir)
    result = run(cli, *args, cwd=workdir, timeout=timeout)
    assert_one_line(result, pattern, code)
    assert snapshot(workdir) == before, "bad input changed the disk"
    return result


def start(cli: str, *args: str, cwd: Path, session: bool = False, python_flags: tuple[str, ...] = ()
          ) -> subprocess.Popen:
    """Start ``cli args`` with pipes (``session``: in its own session, so that a signal can go to the group
    as Ctrl-C in a terminal sends it; ``python_flags``: e.g. ("-X", "importtime"))."""
    cmd = command(cli, *args)
    return subprocess.Popen([cmd[0], *python_flags, *cmd[1:]], cwd=cwd, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL, start_new_session=session)


#: polling interval of :func:`wait_for`; the wait ends on the event, never on a clock
POLL = 0.01
#: a guard against a hang only (an event that never comes): far beyond any load, not a speed bound
HANG = 1800.0


def wait_for(proc: subprocess.Popen, event, what: str) -> None:
    """Wait until ``event()`` is true (a file appeared, a worker started, ...) while ``proc`` still runs;
    fail if it ends first (then the signal could not land where the test wants it)."""
    deadline = time.monotonic() + HANG
    while not event():
        if proc.poll() is not None:
            out, err = proc.communicate()
            raise AssertionError(f"the command ended (exit {proc.returncode}) before {what}: {err[-2000:]}")
        assert time.monotonic() < deadline, f"hung: {what} never happened"
        time.sleep(POLL)


def appears(top: Path, pattern: str):
    """An event: a path matching the glob ``pattern`` exists below ``top``."""
    return lambda: any(top.glob(pattern))


def cpu_seconds(pid: int) -> float:
    """User + system CPU time a live process has used [s] (/proc/PID/stat; 0 once it is gone)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def startup_cpu(cli: str, cwd: Path) -> float:
    """CPU seconds a start-up of ``cli`` costs (a refused flag: imports, parsing, the one line)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    run(cli, "--no-such-flag", cwd=cwd, timeout=HANG, fresh=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def working(proc: subprocess.Popen, cli: str, cwd: Path):
    """An event: ``proc`` has used more CPU than three start-ups of ``cli`` (plus 0.5 s), so it is past its
    imports and inside the command's work. CPU time is the process's own progress, whatever the load."""
    need = 3.0 * startup_cpu(cli, cwd) + 0.5
    return lambda: cpu_seconds(proc.pid) > need


def interrupt(cli: str, args: list[str], workdir: Path, sig: int, *, when=None, timeout: float = HANG) -> Result:
    """Start ``cli args``, send ``sig`` once ``when(proc)`` (an event, see :func:`wait_for`; default: the
    command is past its start-up, :func:`working`) and return what it printed."""
    proc = start(cli, *args, cwd=workdir)
    event = (when or (lambda p: working(p, cli, workdir)))(proc)
    wait_for(proc, event, "the event the signal waits for")
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=timeout)
    return Result(proc.returncode, out, err)


EXIT_FOR = {signal.SIGINT: 130, signal.SIGTERM: 143}


def leftovers(top: Path) -> list[str]:
    """Hidden temporary entries (``.<name>.tmp-*``, ``.<name>.old-*``, ``.<stem>.*`` of atomic files)."""
    return [str(p.relative_to(top)) for p in top.rglob(".*")]
