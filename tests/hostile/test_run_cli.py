"""Hostile input to run_scenario.py (issue 8): every case is one line naming the field, exit 2, no traceback,
and the whole work folder (--out with an earlier run in it, and a folder beside it) byte-identical after.
Real SUMO runs wherever a run is involved (interruption, concurrency)."""

from __future__ import annotations

import os
import signal
import subprocess
from pathlib import Path

import pytest
from harness import (EXIT_FOR, HANG, ROOT, Result, appears, assert_one_line, assert_refused, command, interrupt,
                     leftovers, run, snapshot, wait_for)

SHORT = ["--set", "duration=2", "--no-plots"]


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    """tmp/out (holding an earlier run and a stray file) and tmp/outside (must never change)."""
    (tmp_path / "out" / "fig5-atc").mkdir(parents=True)
    (tmp_path / "out" / "fig5-atc" / "summary.json").write_text('{"earlier": true}\n')
    (tmp_path / "out" / "notes.txt").write_text("mine\n")
    (tmp_path / "outside" / "data").mkdir(parents=True)
    (tmp_path / "outside" / "data" / "precious.csv").write_text("a,b\n1,2\n")
    (tmp_path / "a_file").write_text("not a folder\n")
    return tmp_path


def write(workdir: Path, name: str, text: str | bytes) -> str:
    path = workdir / "inputs" / name
    path.parent.mkdir(exist_ok=True)
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return str(path)


# (id, args, pattern naming the field) -- fig5-atc unless the args name another scenario
SET_CASES = [
    # 1. a scenario name is an identifier, never a path
    ("name-abs-path", ["name={outside}"], r"scenario\.name"),
    ("name-dot", ["name=."], r"scenario\.name"),
    ("name-dotdot", ["name=.."], r"scenario\.name"),
    ("name-parent", ["name=../x"], r"scenario\.name"),
    ("name-empty", ['name=""'], r"scenario\.name"),
    ("name-subdir", ["name=a/b"], r"scenario\.name"),
    ("name-dash", ["name=-rf"], r"scenario\.name"),
    ("name-too-long", ["name=" + "a" * 101], r"scenario\.name"),
    ("name-space", ['name="a b"'], r"scenario\.name"),
    # 2. physical bounds of every parameter
    ("v-star-100", ["v_star=100"], r"v_star"),
    ("v-star-above-v-max", ["v_star=35"], r"v_star"),
    ("v-star-zero", ["v_star=0"], r"v_star"),
    ("lane-speed-below-v-star", ["network.speed=10"], r"network\.speed"),
    ("sigma-huge", ["cav.sigma=1e9"], r"sigma"),
    ("sigma-negative", ["cav.sigma=-0.1"], r"sigma"),
    ("tau-negative", ["human.tau=-1"], r"tau"),
    ("tau-below-step", ["human.tau=0.001"], r"delay|tau"),
    ("road-1e12", ["network.length=1e12"], r"network\.length"),
    ("road-too-short", ["network.length=500"], r"network\.length"),
    ("n-behind-huge", ["n_behind=100000"], r"n_behind"),
    ("n-behind-float", ["n_behind=2.5"], r"n_behind"),
    ("alpha-1e308", ["cav.alpha=1e308"], r"alpha"),
    ("beta-nan", ["cav.beta=nan"], r"beta"),
    ("beta-b-inf", ["cav.beta_b=inf"], r"beta_b"),
    ("beta-b-string", ['cav.beta_b="x"'], r"beta_b"),
    ("beta-b-list-bad", ["cav.beta_b=[0.1, -1]"], r"beta_b"),
    ("duration-1e9", ["duration=1e9"], r"duration"),
    ("duration-memory", ["duration=1e5", "step=0.01"], r"duration"),
    ("duration-zero", ["duration=0"], r"duration"),
    ("duration-negative", ["duration=-5"], r"duration"),
    ("duration-bool", ["duration=true"], r"duration"),
    ("step-zero", ["step=0"], r"step"),
    ("step-two", ["step=2"], r"step"),
    ("v-max-below-v-star", ["cav.v_max=10"], r"v_star|v_max"),
    ("h-go-below-h-st", ["cav.h_go=1"], r"h_go"),
    ("length-huge", ["cav.length=1e6"], r"length"),
    ("a-min-zero", ["cav.a_min=0"], r"a_min"),
    ("a-max-huge", ["hv1.a_max=1e9"], r"a_max"),
    ("sine-amplitude-huge", ["lead.sine_amplitude=1e9"], r"sine_amplitude"),
    ("sine-below-zero", ["lead.sine_amplitude=25", "lead.sine_omega=0.5"], r"lead"),
    ("lead-accel-huge", ["lead.accel=[[0.0, 100.0]]"], r"lead\.accel"),
    ("lead-accel-string", ['lead.accel="fast"'], r"lead\.accel"),
    ("lead-too-fast", ["lead.accel=[[0.0, 3.0]]", "duration=60"], r"lead"),
    ("energy-negative", ["energy.c_r=-1"], r"energy\.c_r"),
    ("perturbation-backwards", ["perturbation.vehicle=\"hv3\"", "perturbation.speed=-50"], r"perturbation\.speed"),
    ("perturbation-unknown-vehicle", ['perturbation.vehicle="nobody"'], r"perturbation\.vehicle"),
    ("perturbation-overlap", ['perturbation.vehicle="hv3"', "perturbation.position=200"], r"overlap|hv3|position"),
    ("link-loss-2", ["cav.link.loss=2"], r"link\.loss"),
    ("link-period-below-step", ["cav.link.period=0.001"], r"period"),
    ("link-max-behind-ignored", ["cav.link.max_behind=3"], r"max_behind"),
    ("connected-unknown", ['cav.connected=["ghost"]'], r"connected"),
    ("connected-twice", ['cav.connected=["chv", "chv"]'], r"connected"),
    ("unknown-top-key", ["speed=3"], r"speed"),
    ("unknown-vehicle-key", ["cav.gain=3"], r"gain"),
    ("unknown-human-key", ["human.gain=3"], r"^run_scenario\.py: error: human"),
    ("unknown-automated-key", ["automated.gain=3"], r"^run_scenario\.py: error: automated"),
    ("wrong-law-for-role", ['hv1.law="atc"'], r"law"),
    ("set-without-equals", ["duration"], r"duration"),
]


@pytest.mark.parametrize("case, sets, pattern", SET_CASES, ids=[c[0] for c in SET_CASES])
def test_bad_set_values_are_refused(workdir, case, sets, pattern):
    args = ["fig5-atc", "--out", "out", "--no-plots"]
    for item in sets:
        args += ["--set", item.format(outside=workdir / "outside")]
    assert_refused("run", args, pattern, workdir)


RING_CASES = [
    ("ring-too-short", ["network.length=50"], r"network\.length"),
    ("ring-too-long", ["network.length=1e6"], r"network\.length"),
    ("ring-duration-disk", ["duration=1e6", "step=0.01"], r"--out .*trajectories need about .* GB"),
]


@pytest.mark.parametrize("case, sets, pattern", RING_CASES, ids=[c[0] for c in RING_CASES])
def test_bad_ring_values_are_refused(workdir, case, sets, pattern):
    args = ["ring-human", "--out", "out", "--no-plots", "--set", "human.tau=1.0"]
    for item in sets:
        args += ["--set", item]
    assert_refused("run", args, pattern, workdir)


FILE_CASES = [
    ("binary-garbage", b"\x00\xff\xfe garbage \x89PNG\r\n", r"invalid TOML|TOML|scenario"),
    ("name-is-path", 'name = "../../evil"\nduration = 1.0\n[[vehicles]]\nid = "lead"\nrole = "lead"\n'
     '[[vehicles]]\nid = "hv"\nrole = "HV"\n', r"scenario\.name"),
    ("vehicle-id-path", 'name = "ok"\nduration = 1.0\n[[vehicles]]\nid = "lead"\nrole = "lead"\n'
     '[[vehicles]]\nid = "../hv"\nrole = "HV"\n', r"id"),
    ("vehicle-id-comma", 'name = "ok"\nduration = 1.0\n[[vehicles]]\nid = "lead"\nrole = "lead"\n'
     '[[vehicles]]\nid = "a,b"\nrole = "HV"\n', r"id"),
    ("duplicate-ids", 'name = "ok"\nduration = 1.0\n[[vehicles]]\nid = "lead"\nrole = "lead"\n'
     '[[vehicles]]\nid = "hv"\nrole = "HV"\n[[vehicles]]\nid = "hv"\nrole = "HV"\n', r"duplicate"),
    ("count-negative", 'name = "ok"\nduration = 1.0\n[[vehicles]]\nid = "lead"\nrole = "lead"\n'
     '[[vehicles]]\nid = "hv"\nrole = "HV"\ncount = -1\n', r"count"),
    ("count-huge", 'name = "ok"\nduration = 1.0\n[[vehicles]]\nid = "lead"\nrole = "lead"\n'
     '[[vehicles]]\nid = "hv"\nrole = "HV"\ncount = 1000000000\n', r"count"),
    ("no-vehicles", 'name = "ok"\nduration = 1.0\n', r"vehicles"),
    ("bad-network-file", 'name = "ok"\nduration = 1.0\n[network]\nfile = "garbage.net.xml"\n'
     '[[vehicles]]\nid = "lead"\nrole = "lead"\n[[vehicles]]\nid = "hv"\nrole = "HV"\n', r"network\.file"),
    ("missing-network-file", 'name = "ok"\nduration = 1.0\n[network]\nfile = "nope.net.xml"\n'
     '[[vehicles]]\nid = "lead"\nrole = "lead"\n[[vehicles]]\nid = "hv"\nrole = "HV"\n', r"network\.file"),
    ("ring-net-as-straight", f'name = "ok"\nduration = 1.0\n[network]\nfile = "{ROOT / "networks/ring.net.xml"}"\n'
     '[[vehicles]]\nid = "lead"\nrole = "lead"\n[[vehicles]]\nid = "hv"\nrole = "HV"\n', r"network\.file"),
    ("missing-replay", 'name = "ok"\nduration = 1.0\n[[vehicles]]\nid = "lead"\nrole = "lead"\n'
     '[[vehicles]]\nid = "hv"\nrole = "HV"\nreplay = "nope.csv"\n', r"replay"),
    ("replay-too-fast", 'name = "ok"\nduration = 1.0\n[[vehicles]]\nid = "lead"\nrole = "lead"\n'
     '[[vehicles]]\nid = "hv"\nrole = "HV"\nreplay = "fast.csv"\n', r"replay"),
    ("replay-leaves-road", 'name = "ok"\nduration = 30.0\n[network]\nlength = 2000.0\n[[vehicles]]\nid = "lead"\n'
     'role = "lead"\n[[vehicles]]\nid = "hv"\nrole = "HV"\nreplay = "quick.csv"\n', r"replay"),
    ("table-not-table", 'name = "ok"\nnetwork = 3\n[[vehicles]]\nid = "lead"\nrole = "lead"\n', r"network"),
]


@pytest.mark.parametrize("case, text, pattern", FILE_CASES, ids=[c[0] for c in FILE_CASES])
def test_bad_scenario_files_are_refused(workdir, case, text, pattern):
    write(workdir, "garbage.net.xml", "<net><edge id='e'>\x00 not xml")
    write(workdir, "fast.csv", "time,speed\n0,1e9\n10,1e9\n")
    write(workdir, "quick.csv", "time,speed\n0,60\n40,60\n")
    path = write(workdir, f"{case.replace('-', '_')}.toml", text)
    assert_refused("run", [path, "--out", "out", "--no-plots"], pattern, workdir)


def test_bad_file_name_is_refused(workdir):
    path = write(workdir, "my scenario.toml", (ROOT / "sumo_vring/presets/fig1a.toml").read_text())
    assert_refused("run", [path, "--out", "out"], r"scenario\.name", workdir)


FLAG_CASES = [
    ("fcd-with-array-engine", ["fig5-atc", "--fcd", "--engine", "array"], r"--fcd"),
    ("gui-with-array-engine", ["fig5-atc", "--gui", "--engine", "array"], r"--gui"),
    ("unknown-engine", ["fig5-atc", "--engine", "warp"], r"--engine"),
    ("unknown-flag", ["fig5-atc", "--fast"], r"--fast"),
    ("unknown-preset", ["fig99"], r"fig99"),
    ("missing-toml", ["nope.toml"], r"nope\.toml"),
    ("given-twice", ["fig5-atc", "fig5-atc"], r"twice"),
    ("second-bad", ["fig5-acc", "fig5-atc", "--set", "cav.beta_b=-1"], r"beta_b"),
    ("out-is-file", ["fig5-atc", "--out", "a_file"], r"--out"),
    ("out-under-file", ["fig5-atc", "--out", "a_file/sub"], r"--out"),
    ("run-folder-is-file", ["fig5-atc", "--out", "out", "--set", "name=notes.txt"], r"notes\.txt"),
    ("out-under-proc", ["fig5-atc", "--out", "/proc/version/x"], r"--out"),
    ("out-empty", ["fig5-atc", "--out", ""], r"--out"),
]


@pytest.mark.parametrize("case, args, pattern", FLAG_CASES, ids=[c[0] for c in FLAG_CASES])
def test_bad_flags_are_refused(workdir, case, args, pattern):
    if "--out" not in args:
        args = [*args, "--out", "out"]
    assert_refused("run", [*args, "--no-plots"], pattern, workdir)


def test_gui_without_display_fails_at_once(workdir):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    before = snapshot(workdir)
    proc = subprocess.run(command("run", "fig5-atc", "--gui", "--out", "out"), cwd=workdir, env=env,
                          capture_output=True, text=True, timeout=HANG)
    assert_one_line(proc, r"--gui.*display")
    assert snapshot(workdir) == before


@pytest.mark.parametrize("scenario", ["fig5-atc", "highway-onramp-10"])
def test_gui_with_a_display_nobody_serves_fails_at_once(workdir, scenario):
    """DISPLAY names an X server that does not exist: sumo-gui could not open its window and TraCI would
    start it again and again; refused before anything runs (a display number no test machine serves)."""
    env = {**{k: v for k, v in os.environ.items() if k != "WAYLAND_DISPLAY"}, "DISPLAY": ":987"}
    before = snapshot(workdir)
    proc = subprocess.run(command("run", scenario, "--gui", "--out", "out"), cwd=workdir, env=env,
                          capture_output=True, text=True, timeout=HANG)
    assert_one_line(proc, r"--gui: no X server answers at DISPLAY = ':987'")
    assert snapshot(workdir) == before


def test_new_out_is_not_created_on_bad_input(workdir):
    assert_refused("run", ["fig5-atc", "--out", "new/deeper", "--set", "v_star=100"], r"v_star", workdir)
    assert not (workdir / "new").exists()


# ----------------------------------------------------------------------------------------------------------
# interruption and concurrency (real SUMO)
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_interrupted_run_leaves_nothing_behind(tmp_path, sig):
    # the signal comes once the run streams its trajectories into its temporary folder
    res = interrupt("run", ["ring-human", "--out", "new_out", "--set", "duration=3000", "--no-plots"],
                    tmp_path, sig, when=lambda proc: appears(tmp_path, "new_out/.ring-human.tmp-*/*trajectories*"))
    assert_one_line(res, r"interrupted: nothing written", code=EXIT_FOR[sig])
    assert not (tmp_path / "new_out").exists()
    assert leftovers(tmp_path) == []


def test_interrupt_keeps_finished_runs_and_the_old_folder(workdir):
    before = snapshot(workdir / "out/fig5-atc")
    fig1a = (ROOT / "sumo_vring/presets/fig1a.toml").read_text()
    quick = write(workdir, "quick.toml", fig1a.replace("duration = 60.0", "duration = 2.0"))
    long = write(workdir, "fig5-atc.toml", (ROOT / "sumo_vring/presets/fig5-atc.toml").read_text()
                 .replace("duration = 60.0", "duration = 3000.0"))
    proc = subprocess.Popen(command("run", quick, long, "--out", "out", "--no-plots"), cwd=workdir,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    first = proc.stdout.readline()          # printed when the quick run's folder is in place
    assert first.startswith("quick: ok"), first
    wait_for(proc, appears(workdir, "out/.fig5-atc.tmp-*/*trajectories*"), "the long run is under way")
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=HANG)
    assert_one_line(Result(proc.returncode, out, err), r"interrupted: 1 finished run\(s\) kept in out: quick",
                    code=130)
    assert snapshot(workdir / "out/fig5-atc") == before   # the earlier run is not replaced by a half run
    assert leftovers(workdir / "out") == []


def test_concurrent_writers_of_one_out(tmp_path):
    procs = [subprocess.Popen(command("run", "fig1c", "--out", "out", *SHORT), cwd=tmp_path,
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(4)]
    results = [p.communicate(timeout=HANG) + (p.returncode,) for p in procs]
    assert all(code == 0 for _, _, code in results), results
    assert sorted(p.name for p in (tmp_path / "out/fig1c").iterdir()) == ["summary.json", "trajectories.csv"]
    assert leftovers(tmp_path / "out") == []


def test_a_good_run_touches_only_its_folder(workdir):
    outside = snapshot(workdir / "outside")
    notes = (workdir / "out/notes.txt").read_bytes()
    res = run("run", "fig5-atc", "--out", "out", *SHORT, cwd=workdir)
    assert res.returncode == 0, res.stderr
    assert snapshot(workdir / "outside") == outside
    assert (workdir / "out/notes.txt").read_bytes() == notes
    assert sorted(os.listdir(workdir / "out")) == ["fig5-atc", "notes.txt"]
    assert leftovers(workdir / "out") == []


@pytest.mark.parametrize("sets", [["v_star=100"], ["cav.sigma=1e9"], ["network.length=500"],
                                  ['lead.replay="nope.csv"'], ["duration=1e9"]], ids=lambda s: s[0])
def test_both_engines_refuse_alike(workdir, sets):
    """One validation for every engine: the same line whichever engine would have run."""
    lines = []
    for engine in ("sumo", "array"):
        args = ["fig5-atc", "--out", "out", "--engine", engine]
        for item in sets:
            args += ["--set", item]
        lines.append(assert_refused("run", args, r"error", workdir).stderr)
    assert lines[0] == lines[1]
