"""Shared checks of the hostile-input tests: run a CLI in a subprocess as a user would, and assert that bad
input is one line naming the field, exit 2, no traceback, and the disk byte-identical before and after."""

from __future__ import annotations

import hashlib
import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
COMMANDS = {
    "run": [str(ROOT / "run_scenario.py")],
    "sweep": ["-m", "sumo_vring.sweep"],
    "energy": ["-m", "sumo_vring.energy_study"],
    "analysis": ["-m", "sumo_vring.analysis"],
    "study": ["-m", "sumo_vring.study"],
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


def run(cli: str, *args: str, cwd: Path, timeout: float = 300, env: dict | None = None) -> Result:
    proc = subprocess.run(command(cli, *args), cwd=cwd, capture_output=True, text=True, timeout=timeout,
                          env={**os.environ, **(env or {})}, stdin=subprocess.DEVNULL)
    return Result(proc.returncode, proc.stdout, proc.stderr)


def assert_one_line(result: Result, pattern: str, code: int = 2) -> None:
    """Exit ``code``, exactly one line on stderr matching ``pattern`` (a regex), no traceback."""
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert result.returncode == code, (result.returncode, result.stderr[-2000:])
    assert "Traceback" not in result.stderr, result.stderr[-2000:]
    assert len(lines) == 1, result.stderr[-2000:]
    assert re.search(pattern, lines[0]), (pattern, lines[0])


def assert_refused(cli: str, args: list[str], pattern: str, workdir: Path, *, code: int = 2,
                   timeout: float = 300) -> Result:
    """Run ``cli args`` in ``workdir``: one line matching ``pattern``, exit ``code``, and nothing below
    ``workdir`` (which holds --out and everything around it) changed."""
    before = snapshot(workdir)
    result = run(cli, *args, cwd=workdir, timeout=timeout)
    assert_one_line(result, pattern, code)
    assert snapshot(workdir) == before, "bad input changed the disk"
    return result


def interrupt(cli: str, args: list[str], workdir: Path, sig: int, *, after: float = 3.0,
              timeout: float = 300) -> Result:
    """Start ``cli args``, send ``sig`` after ``after`` seconds, and return what it printed."""
    proc = subprocess.Popen(command(cli, *args), cwd=workdir, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, stdin=subprocess.DEVNULL)
    time.sleep(after)
    proc.send_signal(sig)
    out, err = proc.communicate(timeout=timeout)
    return Result(proc.returncode, out, err)


EXIT_FOR = {signal.SIGINT: 130, signal.SIGTERM: 143}


def leftovers(top: Path) -> list[str]:
    """Hidden temporary entries (``.<name>.tmp-*``, ``.<name>.old-*``, ``.<stem>.*`` of atomic files)."""
    return [str(p.relative_to(top)) for p in top.rglob(".*")]
