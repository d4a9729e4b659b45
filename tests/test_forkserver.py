"""The tests' warm interpreter (tests/forkserver.py) runs a command as a fresh ``python`` process does: the same
exit code, stdout and stderr, byte for byte, for every command's refusal, its help, a run that writes files
and one that fails inside its imports' reach; and the child is a process of its own (its pid, cwd and
environment)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import forkserver

ROOT = Path(__file__).resolve().parents[1]
CASES = {
    "run-refused": [str(ROOT / "run_scenario.py"), "fig5-atc", "--set", "cav.beta=99", "--out", "o"],
    "run-flag": [str(ROOT / "run_scenario.py"), "--no-such-flag"],
    "run-help": [str(ROOT / "run_scenario.py"), "--help"],
    "run-writes": [str(ROOT / "run_scenario.py"), "fig5-atc", "--set", "duration=2", "--no-plots", "--out", "o"],
    "sweep-refused": ["-m", "sumo_vring.sweep", "fig5-atc", "--grid", "cav.beta=0:1:abc", "--out", "o"],
    "analysis-point": ["-m", "sumo_vring.analysis", "point", "--controller", "acc", "--N", "2"],
    "analysis-refused": ["-m", "sumo_vring.analysis", "point", "--controller", "acc", "--beta-b", "0.1"],
    "energy-refused": ["-m", "sumo_vring.energy_study", "--workers", "0", "--out", "o"],
    "study-refused": ["-m", "sumo_vring.study", "highway-onramp", "--penetration", "2", "--out", "o"],
    "compare-refused": ["-m", "sumo_vring.compare", "nowhere", "rec.csv", "--out", "o"],
    "identify-refused": ["-m", "sumo_vring.identify", "fig5-atc", "rec.csv", "--out", "o"],
    "module-missing": ["-m", "sumo_vring.no_such_module"],
}


def _same(text: str, folder: Path) -> str:
    """``text`` with its run folder and wall times (``steps in 0.53 s``) taken out."""
    return re.sub(r" in \d+\.\d+ s", " in T s", text.replace(str(folder), "DIR"))


def _files(top: Path) -> dict[str, bytes]:
    return {str(p.relative_to(top)): p.read_bytes() for p in sorted(top.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("case", CASES)
def test_a_forked_command_is_the_fresh_process(case, tmp_path):
    argv = CASES[case]
    env = {**os.environ, "SUMO_VRING_FIGURES": "inline"}
    fresh_dir, fork_dir = tmp_path / "fresh", tmp_path / "fork"
    fresh_dir.mkdir()
    fork_dir.mkdir()
    fresh = subprocess.run([sys.executable, *argv], cwd=fresh_dir, env=env, capture_output=True, text=True,
                           stdin=subprocess.DEVNULL, timeout=1800)
    forked = forkserver.run(argv, cwd=fork_dir, env=env, timeout=1800)
    assert forked.returncode == fresh.returncode, (forked.stderr, fresh.stderr)
    for stream in ("stdout", "stderr"):
        assert _same(getattr(forked, stream), fork_dir) == _same(getattr(fresh, stream), fresh_dir), stream
    fresh_files, fork_files = _files(fresh_dir), _files(fork_dir)
    assert sorted(fork_files) == sorted(fresh_files)
    if case == "run-writes":
        assert fork_files["o/fig5-atc/trajectories.csv"] == fresh_files["o/fig5-atc/trajectories.csv"]


def test_the_child_is_a_process_of_its_own(tmp_path):
    script = tmp_path / "who.py"
    script.write_text("import os, sys\nprint(os.getpid(), os.getppid(), os.getcwd(), os.environ.get('MARK'), "
                      "sys.argv[1:], sys.stdin.read() == '')\nsys.exit(3)\n")
    a = forkserver.run([str(script), "x"], cwd=tmp_path, env={**os.environ, "MARK": "a"}, timeout=1800)
    b = forkserver.run([str(script), "y"], cwd=tmp_path, env={**os.environ, "MARK": "b"}, timeout=1800)
    pid_a, parent_a, cwd_a, mark_a, argv_a, empty_a = a.stdout.split(" ", 5)
    pid_b, parent_b, *_ = b.stdout.split(" ", 5)
    assert a.returncode == b.returncode == 3
    assert pid_a != pid_b and int(pid_a) != os.getpid() and parent_a == parent_b
    assert cwd_a == str(tmp_path) and mark_a == "a" and argv_a == "['x']" and empty_a.strip() == "True"
    assert "'y'" in b.stdout and " b " in b.stdout
