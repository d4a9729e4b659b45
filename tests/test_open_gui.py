"""``run_scenario.py --gui`` with an open scenario (issue 11): the same loop in sumo-gui through TraCI, under
a virtual display (xvfb-run; skipped without it). TraCI carries doubles exactly, so the trajectories equal
the headless libsumo run's byte for byte."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="needs xvfb-run (apt-get install xvfb)")
def test_gui_run_equals_the_headless_run(tmp_path: Path) -> None:
    base = [sys.executable, str(ROOT / "run_scenario.py"), "highway-onramp-10", "--set", "duration=8"]
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    gui = subprocess.run(["xvfb-run", "-a", *base, "--gui", "--out", str(tmp_path / "gui")], env=env,
                         capture_output=True, text=True, timeout=1800, stdin=subprocess.DEVNULL)
    assert gui.returncode == 0, gui.stderr[-2000:]
    plain = subprocess.run([*base, "--out", str(tmp_path / "plain")], capture_output=True, text=True, timeout=1800)
    assert plain.returncode == 0, plain.stderr[-2000:]
    a = (tmp_path / "gui" / "highway-onramp-10" / "trajectories.csv").read_bytes()
    b = (tmp_path / "plain" / "highway-onramp-10" / "trajectories.csv").read_bytes()
    assert a == b and a.count(b"\n") > 100
