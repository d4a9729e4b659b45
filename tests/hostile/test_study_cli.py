"""Hostile input to the open-highway study, ``python -m sumo_vring.study`` (issue 11 section 3): every case is
one line naming the flag (and its allowed range), field or file, exit 2, no traceback, and the whole work
folder byte-identical after -- refused before any SUMO starts. Then a study whose --out holds another study or
a corrupt run folder, and a valid short study that does run.

Tests run as root, for whom a chmod'ed read-only folder is still writable: the unwritable locations are a path
under a file (a file in the work folder, ``/proc/version/x``)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from harness import assert_refused, run, snapshot

from sumo_vring.study import META_NAME, RUNS, prepare

SHORT = ["--set", "duration=10", "--no-progress"]


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    """tmp/a_file, tmp/outside (must never change), tmp/other (another study's record)."""
    (tmp_path / "a_file").write_text("not a folder\n")
    (tmp_path / "outside").mkdir()
    (tmp_path / "outside" / "precious.csv").write_text("a,b\n1,2\n")
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / META_NAME).write_text(json.dumps({"study": "open", "scenario": "elsewhere"}) + "\n")
    (tmp_path / "closed.toml").write_text('name = "x"\n[[vehicles]]\nid = "lead"\nrole = "lead"\n')
    return tmp_path


CASES = [
    ("penetration-above-1", ["--penetration", "0", "1.5"], r"--penetration 1\.5: must be a number in \[0, 1\]"),
    ("penetration-negative", ["--penetration", "-0.1"], r"--penetration -0\.1: must be a number in \[0, 1\]"),
    ("penetration-nan", ["--penetration", "nan"], r"--penetration nan: must be a number in \[0, 1\]"),
    ("penetration-inf", ["--penetration", "inf"], r"--penetration inf: must be a number in \[0, 1\]"),
    ("penetration-text", ["--penetration", "lots"], r"--penetration 'lots': not a number: must be in \[0, 1\]"),
    ("penetration-twice", ["--penetration", "0.1", "0.10"], r"--penetration 0\.10: given twice"),
    ("seeds-zero", ["--seeds", "0"], r"--seeds 0: must be an integer in \[1, 1000\]"),
    ("seeds-above", ["--seeds", "1001"], r"--seeds 1001: must be an integer in \[1, 1000\]"),
    ("seeds-text", ["--seeds", "five"], r"--seeds: invalid int value: 'five'"),
    ("warmup", ["--warmup", "10"], r"--warmup 10: must be in \[0, 10\) s"),
    ("road-edge", ["--road", "up,nosuch"], r"--road up,nosuch: the network highway-onramp\.net\.xml has no edge 'nosuch'"),
    ("road-gap", ["--road", "up,down"], r"--road up,down: no connection from edge 'up' to 'down'"),
    ("set-key", ["--set", "nosuch=1"], r"--set nosuch: unknown key"),
    ("set-roles", ["--set", "roles.cav=0.3"], r"--set roles\.cav: the study sets it per point \(--penetration"),
    ("sumo-seed", ["--set", 'sumo.args=["--seed", "3"]'], r"sumo\.args: the study sets SUMO's --seed per seed"),
    ("set-range", ["--set", "duration=-5"], r"scenario.duration = -5"),
    ("workers", ["--workers", "0"], r"--workers 0: must be >= 1"),
    ("unknown-flag", ["--nosuch", "a=1"], r"unrecognized arguments: --nosuch"),
    ("grid-empty", ["--grid", "cav.h_go="], r"--grid cav\.h_go=: no values"),
    ("grid-no-key", ["--grid", "=1,2"], r"--grid '=1,2': the parameter name is empty"),
    ("grid-range", ["--grid", "cav.h_go=50:40"], r"--grid cav\.h_go=50:40: empty range"),
    ("grid-roles", ["--grid", "roles.cav=0.1,0.2"], r"--grid roles\.cav: the study sets it per point"),
    ("grid-twice", ["--grid", "cav.h_go=40", "--grid", "cav.h_go=50"], r"--grid cav\.h_go: given twice"),
    ("grid-unknown-key", ["--grid", "nosuch.alpha=1"], r"--set nosuch\.alpha: unknown key"),
    ("grid-bad-value", ["--grid", "cav.h_go=40,2"], r"\(--grid cav\.h_go=2\): .*h_go = 2: must be in \(5"),
    ("grid-bad-law", ["--grid", "cav.law=atc,nosuch"], r"\(--grid cav\.law=\"nosuch\"\): .*law = 'nosuch'"),
]


@pytest.mark.parametrize("args, pattern", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_flag_is_one_line_and_nothing_written(workdir, args, pattern):
    assert_refused("study", ["highway-onramp", *SHORT, *args, "--out", "new"], pattern, workdir)


SCENARIOS = [
    ("unknown-preset", "highway-nosuch", r"scenario: unknown open scenario 'highway-nosuch': must be a TOML file or "
                                         r"one of highway-onramp"),
    ("closed-preset", "fig5-atc", r"scenario 'fig5-atc' is a closed \(chain/ring\) scenario: the study runs open"),
    ("closed-file", "closed.toml", r"scenario 'closed\.toml' is a closed \(chain/ring\) scenario"),
    ("missing-file", "nosuch.toml", r"scenario file 'nosuch\.toml' does not exist"),
]


@pytest.mark.parametrize("scenario, pattern", [c[1:] for c in SCENARIOS], ids=[c[0] for c in SCENARIOS])
def test_bad_scenario_is_one_line(workdir, scenario, pattern):
    assert_refused("study", [scenario, *SHORT, "--out", "new"], pattern, workdir)


OUTS = [
    ("out-under-a-file", "a_file/study", r"--out 'a_file/study': '.*a_file' is a file, so no folder can be made"),
    ("out-is-a-file", "a_file", r"--out 'a_file': is an existing file, not a folder"),
    ("out-under-proc", "/proc/version/x", r"--out '/proc/version/x': '/proc/version' is a file"),
    ("out-empty", "", r"--out '': must name a folder"),
    ("out-holds-another-study", "other", r"--out 'other': holds a different study \('elsewhere'"),
]


@pytest.mark.parametrize("out, pattern", [c[1:] for c in OUTS], ids=[c[0] for c in OUTS])
def test_unusable_out_is_refused_before_anything_runs(workdir, out, pattern):
    assert_refused("study", ["highway-onramp", *SHORT, "--out", out], pattern, workdir)


def test_a_folder_where_a_figure_goes_and_a_corrupt_run_are_refused(workdir):
    (workdir / "new").mkdir()
    (workdir / "new" / "travel_time.png").mkdir()
    assert_refused("study", ["highway-onramp", *SHORT, "--out", "new"],
                   r"--out 'new': 'new/travel_time\.png' exists and is not a regular file", workdir)
    (workdir / "new" / "travel_time.png").rmdir()
    plan = prepare("highway-onramp", ["0.1"], 1, ["duration=10"])
    (workdir / "new" / META_NAME).write_text(json.dumps(plan.meta(), indent=1) + "\n")
    (workdir / "new" / RUNS / "p0.1-s1").mkdir(parents=True)
    (workdir / "new" / RUNS / "p0.1-s1" / "result.json").write_text("{ not json")
    assert_refused("study", ["highway-onramp", "--penetration", "0.1", "--seeds", "1", "--set", "duration=10",
                             "--out", "new"], r"'new/runs/p0\.1-s1' is corrupt \(", workdir)


def test_a_valid_short_study_runs_and_touches_nothing_else(workdir):
    outside = snapshot(workdir / "outside")
    result = run("study", "highway-onramp", "--penetration", "0", "--seeds", "1", *SHORT, "--workers", "1",
                 "--out", "new", cwd=workdir)
    assert result.returncode == 0, result.stderr[-2000:]
    assert sorted(p.name for p in (workdir / "new").iterdir()) == [
        "energy_per_km.png", "runs", "study.csv", "study.json", "study_summary.csv", "timespace_p0.0.png",
        "tradeoff.png", "travel_time.png"]
    assert sorted(p.name for p in (workdir / "new" / "runs").iterdir()) == ["as-written-s1", "p0.0-s1"]
    assert snapshot(workdir / "outside") == outside
    assert not [p for p in (workdir / "new").rglob(".*")]
