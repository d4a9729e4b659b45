"""run_scenario.py end to end: output files, byte-identical reruns, bad input, collisions."""

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from sumo_vring.io.export import COLUMNS, read_trajectories

ROOT = Path(__file__).resolve().parent.parent


def run(*args, cwd=ROOT):
    return subprocess.run([sys.executable, str(ROOT / "run_scenario.py"), *args], cwd=cwd,
                          capture_output=True, text=True, timeout=1800)


def test_outputs_and_byte_identical_reruns(tmp_path):
    args = ["fig1c", "--set", "duration=8", "--no-plots"]
    a, b = run(*args, "--out", str(tmp_path / "a")), run(*args, "--out", str(tmp_path / "b"), "--fcd")
    assert a.returncode == 0 and b.returncode == 0, a.stderr + b.stderr
    ta, tb = tmp_path / "a/fig1c/trajectories.csv", tmp_path / "b/fig1c/trajectories.csv"
    assert ta.read_bytes() == tb.read_bytes()
    assert (tmp_path / "b/fig1c/fcd.xml").stat().st_size > 0
    with open(ta) as fh:
        header = next(csv.reader(fh))
    assert tuple(header) == COLUMNS
    traj = read_trajectories(ta)
    assert traj["speed"].shape == (801, 12)
    summary = json.loads((tmp_path / "a/fig1c/summary.json").read_text())
    assert summary["scenario"] == "fig1c" and summary["collisions"] == [] and summary["status"] == "ok"
    assert [v["id"] for v in summary["vehicles"]][:2] == ["lead", "cav"]
    assert set(summary["vehicles"][1]) >= {"id", "role", "min_speed", "min_headway", "energy"}
    assert summary["vehicles"][1]["energy"] == pytest.approx(traj["energy"][-1, 1], rel=1e-12)
    assert "sumo" in summary["versions"] and summary["settings"]["step"] == 0.01


def test_default_run_writes_fig5_and_figures(tmp_path):
    r = run("--out", str(tmp_path), "--set", "duration=5")
    assert r.returncode == 0, r.stderr
    for name in ("fig5-acc", "fig5-atc"):
        assert (tmp_path / name / "figure.png").stat().st_size > 10_000
    assert str(tmp_path) in r.stdout


@pytest.mark.parametrize("args, match", [
    (["fig9"], "unknown scenario 'fig9'"),
    (["fig1c", "--set", "cav.beta_b=-0.2"], r"ATC.beta_b = -0.2: must be in \[0, 10\] 1/s"),
    (["fig1c", "--set", "cav.beta_b=abc"], r"ATC.beta_b = 'abc': must be a finite number"),
    (["fig1c", "--set", "cav.typo=1"], "unknown key 'typo'"),
    (["fig1c", "--set", "cav.connected=['nobody']"], "'nobody' is not in the scenario"),
    (["fig1c", "--set", "human.tau=0.005"], "shorter than the step"),
    (["fig1c", "--set", "perturbation.vehicle='hv3'", "--set", "perturbation.position=30"],
     r"vehicles\[hv3\]: would overlap the vehicle ahead at insertion"),
    (["fig1c", "--set", "network.length=500"], r"network.length = 500.0 m: too short"),
    (["fig1a", "fig1c", "--set", "cav.beta=1"], "unknown key 'cav.beta'"),
])
def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path, args, match):
    import re
    r = run(*args, "--out", str(tmp_path / "out"))
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and re.search(match, lines[0]), r.stderr
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_collision_is_recorded_and_the_next_scenario_still_runs(tmp_path):
    # drivers that ignore the lead (alpha_H = beta_H = 0) run into it when it brakes
    crash = tmp_path / "fig1a.toml"
    crash.write_text((ROOT / "sumo_vring/presets/fig1a.toml").read_text()
                     + "\n[human]\nalpha = 0.0\nbeta = 0.0\n")
    r = run(str(crash), "fig5-atc", "--set", "duration=20", "--no-plots", "--out", str(tmp_path))
    assert r.returncode == 1, r.stderr
    s = json.loads((tmp_path / "fig1a/summary.json").read_text())
    assert s["status"] == "collision" and s["collisions"][0]["vehicle"] == "hv1"
    assert s["collisions"][0]["leader"] == "lead" and s["collisions"][0]["headway"] <= 0
    traj = read_trajectories(tmp_path / "fig1a/trajectories.csv")
    assert traj["time"][-1, 0] == pytest.approx(s["collisions"][0]["time"])
    assert json.loads((tmp_path / "fig5-atc/summary.json").read_text())["status"] == "ok"


def test_engine_batch_is_not_a_single_run_engine(tmp_path):
    # one name per engine: the array engine is "array"; "batch" (many runs) is a sweep engine only
    r = run("fig1c", "--set", "duration=2", "--no-plots", "--engine", "batch", "--out", str(tmp_path / "o"))
    assert r.returncode == 2 and r.stdout == ""
    assert len(r.stderr.strip().splitlines()) == 1 and "--engine" in r.stderr and "'batch'" in r.stderr
    assert not (tmp_path / "o").exists()


def test_entry_points_run_numpy_with_one_blas_thread_unless_told_otherwise():
    """run_scenario.py and `python -m sumo_vring.<module>` set the BLAS thread variables before numpy's import
    (sumo_vring/core/threads.py); a value the user set stays; a library import changes nothing."""
    from sumo_vring.core.threads import BLAS_THREAD_VARIABLES
    clean = {k: v for k, v in os.environ.items() if k not in BLAS_THREAD_VARIABLES}
    show = "import json, os; print(json.dumps([os.environ.get(v) for v in %r]))" % (BLAS_THREAD_VARIABLES,)

    def seen(code: str, env: dict) -> list:
        out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True,
                             timeout=600, check=True).stdout
        return json.loads(out.strip().splitlines()[-1])

    entry = "import runpy; runpy.run_path('run_scenario.py', run_name='not_main')\n"   # its imports, not main()
    assert seen(entry + show, clean) == ["1", "1", "1"]
    assert seen(entry + show, {**clean, "OPENBLAS_NUM_THREADS": "2"}) == ["2", "1", "1"]
    assert seen("import sumo_vring\n" + show, clean) == [None, None, None]
    # python -m: the package's face sets them while sys.argv[0] is still "-m" (the module is being found)
    code = "import sys; sys.argv[:1] = ['-m']; import sumo_vring\n" + show
    assert seen(code, clean) == ["1", "1", "1"]
