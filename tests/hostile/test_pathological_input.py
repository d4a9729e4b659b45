"""Hostile input, round two (issue 20 §3, §4): pathological TOML at every entry point that reads a scenario,
and values that were coerced, conflicting or without effect. Each is one line naming the file, flag or field,
exit 2, and the work folder byte-identical (harness.assert_refused)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from harness import ROOT, assert_refused, run

from sumo_vring.scenario.load import NESTING_MAX

BOM = "\ufeff"
FIG1A = (ROOT / "sumo_vring/presets/fig1a.toml").read_text(encoding="utf-8")
FIG1B = (ROOT / "sumo_vring/presets/fig1b.toml").read_text(encoding="utf-8")   # HV groups and ACC AVs
OPEN_PRESET = ROOT / "sumo_vring/open/presets/highway-onramp.toml"
DEEP_FILE = "x = " + "[" * 5000 + "]" * 5000 + "\n"       # tomllib recurses once per level
DEEP_SET = "[" * 3000 + "]" * 3000
DEPTH = rf"nested more than {NESTING_MAX} levels deep"
SHORT_STUDY = ["--penetration", "0", "--seeds", "1", "--set", "duration=10"]
IDENTIFY = ["--vehicle", "cav", "--fit", "alpha", "--recording", str(ROOT / "sumo_vring/presets/realdata-demo.csv"),
            "--time", "time_s", "--speed", "cav_speed_mps", "--start", "3605"]


def open_text() -> str:
    """The shipped open preset with its sumocfg made absolute (so that the copy works from any folder)."""
    text = OPEN_PRESET.read_text(encoding="utf-8")
    config = re.search(r'config = "([^"]+)"', text).group(1)
    return text.replace(config, str((OPEN_PRESET.parent / config).resolve()))


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    (tmp_path / "out").mkdir()
    (tmp_path / "deep.toml").write_text(DEEP_FILE)
    (tmp_path / "deep-open.toml").write_text(open_text() + DEEP_FILE)
    (tmp_path / "bom.toml").write_text(BOM + FIG1A, encoding="utf-8")
    (tmp_path / "bom-open.toml").write_text(BOM + open_text(), encoding="utf-8")
    (tmp_path / "realdata.toml").write_text(
        (ROOT / "sumo_vring/presets/realdata-demo.toml").read_text(encoding="utf-8")
        .replace('"realdata-demo', f'"{ROOT}/sumo_vring/presets/realdata-demo'))
    return tmp_path


# ----------------------------------------------------------------------------------------------------------
# §3: nesting deeper than any scenario key, in a file or a --set value, at every entry point reading one
DEEP_CASES = [
    ("run-file", "run", ["deep.toml", "--out", "out"], rf"scenario 'deep\.toml': tables and arrays {DEPTH}"),
    ("run-set", "run", ["fig1a", "--set", f"x={DEEP_SET}", "--out", "out"], rf"--set x: tables and arrays {DEPTH}"),
    ("run-open-file", "run", ["deep-open.toml", "--out", "out"], rf"'deep-open\.toml': tables and arrays {DEPTH}"),
    ("run-open-set", "run", ["highway-onramp", "--set", f"x={DEEP_SET}", "--out", "out"], rf"--set.*{DEPTH}"),
    ("sweep-file", "sweep", ["deep.toml", "--grid", "duration=1,2", "--out", "new"], rf"'deep\.toml'.*{DEPTH}"),
    ("sweep-set", "sweep", ["fig1a", "--grid", "duration=1,2", "--set", f"x={DEEP_SET}", "--out", "new"],
     rf"--set x: .*{DEPTH}"),
    ("sweep-grid", "sweep", ["fig1a", "--grid", f"duration={DEEP_SET}", "--out", "new"], rf"--grid duration: .*{DEPTH}"),
    ("analysis", "analysis", ["point", "--scenario", "deep.toml"], rf"'deep\.toml'.*{DEPTH}"),
    ("identify-file", "identify", ["deep.toml", *IDENTIFY], rf"'deep\.toml'.*{DEPTH}"),
    ("identify-set", "identify", ["realdata.toml", *IDENTIFY, "--set", f"x={DEEP_SET}"], rf"--set x: .*{DEPTH}"),
    ("study-file", "study", ["deep-open.toml", *SHORT_STUDY, "--out", "new"], rf"'deep-open\.toml'.*{DEPTH}"),
    ("study-set", "study", ["highway-onramp", *SHORT_STUDY, "--set", f"x={DEEP_SET}", "--out", "new"],
     rf"--set.*{DEPTH}"),
]


@pytest.mark.parametrize("cli, args, pattern", [c[1:] for c in DEEP_CASES], ids=[c[0] for c in DEEP_CASES])
def test_deep_nesting_is_one_line_at_every_entry_point(workdir, cli, args, pattern):
    assert_refused(cli, args, pattern, workdir)


def test_nesting_up_to_the_limit_reaches_the_key_checks(workdir):
    # NESTING_MAX levels parse and then meet the ordinary unknown-key check: the limit refuses only deeper input
    value = "[" * (NESTING_MAX - 1) + "]" * (NESTING_MAX - 1)
    assert_refused("run", ["fig1a", "--set", f"x={value}", "--out", "out"], r"unknown key 'x'", workdir)


# ----------------------------------------------------------------------------------------------------------
# §3: a UTF-8 byte-order mark (Notepad, Excel's "CSV UTF-8") is dropped: the file means what it says
def test_a_byte_order_mark_is_dropped_closed(workdir):
    # parsed: the next check is the field's own (v_star), and the file runs as the preset does
    assert_refused("run", ["bom.toml", "--set", "v_star=100", "--out", "out"], r"v_star = 100", workdir)
    result = run("run", "bom.toml", "--engine", "array", "--set", "duration=1", "--no-plots", "--out", "out",
                 cwd=workdir)
    assert result.returncode == 0, result.stderr
    assert (workdir / "out" / "bom" / "summary.json").is_file()


def test_a_byte_order_mark_is_dropped_open(workdir):
    # the open reader too: the file is seen as open (its [sumo] table) and reaches the roles check
    assert_refused("run", ["bom-open.toml", "--set", "roles.cav=1.5", "--out", "out"],
                   r"roles\.cav = 1\.5: must be in \[0, 1\]", workdir)
    assert_refused("study", ["bom-open.toml", *SHORT_STUDY, "--workers", "0", "--out", "new"],
                   r"--workers 0: must be >= 1", workdir)


# ----------------------------------------------------------------------------------------------------------
# §4: what the docs promise is enforced, what is given is used, nothing is coerced
CLOSED_CASES = [
    ("lead-reverses", ["fig5-acc", "--set", "lead.accel=[[0,-1]]"],
     r"lead\.accel = \[\[0\.0, -1\.0\]\]: the lead's prescribed speed \(from v_star = 20 m/s\) reaches 0 m/s at "
     r"t = 20 s and -40 m/s by t = 60 s: it must stay in \[0, 50\] m/s"),
    ("lead-reverses-later", ["fig5-acc", "--set", "lead.accel=[[0,0],[50,-3]]"],
     r"lead\.accel = .*reaches 0 m/s at t = 56\.67 s and -10 m/s by t = 60 s"),
    ("lead-too-fast", ["fig5-acc", "--set", "lead.accel=[[0,1]]"], r"lead: its prescribed speed reaches 80 m/s"),
    ("kappa-unused-group", ["fig1a", "--set", "human.kappa=0.5"],
     r"human\.kappa = 0\.5: only used with shape = 'idm', but vehicles\[\w+\] has shape = 'quadratic'"),
    ("kappa-unused-vehicle", ["fig5-acc", "--set", "cav.kappa=0.5"],
     r"vehicles\[cav\]\.kappa = 0\.5: only used with shape = 'idm', but vehicles\[cav\] has shape = 'linear'"),
    ("h_go-unused-idm", ["fig5-acc", "--set", "cav.shape='idm'", "--set", "cav.h_go=40"],
     r"vehicles\[cav\]\.h_go = 40(\.0)?: only used with shape = 'linear' or 'quadratic' or 'cubic'"),
    ("name-number", ["fig1a", "--set", "name=5"], r"scenario\.name = 5: must be a string"),
    ("description-number", ["fig1a", "--set", "description=42"], r"scenario\.description = 42: must be a string"),
    ("connected-bare-id", ["fig5-atc", "--set", "cav.connected='chv'"],
     r"vehicles\[cav\]\.connected = 'chv': must be a list of vehicle ids \(e\.g\. connected = \['chv'\]\)"),
]


@pytest.mark.parametrize("args, pattern", [c[1:] for c in CLOSED_CASES], ids=[c[0] for c in CLOSED_CASES])
def test_closed_values_without_effect_or_coerced_are_refused(workdir, args, pattern):
    assert_refused("run", [*args, "--out", "out"], pattern, workdir)
    # the same scenario, the same line, through the sweep (one validation for every entry point)
    assert_refused("sweep", [*args, "--grid", "duration=30,40", "--out", "new"], pattern, workdir)


FILE_CASES = [
    ("count-zero", FIG1B.replace("count = 3", "count = 0", 1),
     r"vehicles\[hv_b\]\.count = 0: must be an integer in \[1, \d+\] \(a group of 0 would vanish"),
    ("speeds-from-bare-id", FIG1B.replace('role = "AV"', 'role = "AV"\nspeeds_from = "lead"', 1),
     r"speeds_from = 'lead': must be a list of vehicle ids, in the order of the gains \(e\.g\. speeds_from = "
     r"\['lead'\]\)"),
    ("name-table", 'name = { a = 1 }\n' + FIG1A.split("\n", 1)[1], r"scenario\.name = \{'a': 1\}: must be a string"),
]


@pytest.mark.parametrize("text, pattern", [c[1:] for c in FILE_CASES], ids=[c[0] for c in FILE_CASES])
def test_closed_files_without_effect_or_coerced_are_refused(workdir, text, pattern):
    assert "count = 3" in FIG1B and 'role = "AV"' in FIG1B       # the edits above apply
    (workdir / "case.toml").write_text(text)
    assert_refused("run", ["case.toml", "--out", "out"], pattern, workdir)


def test_n_behind_of_one_still_drops_the_group(workdir):
    # n_behind = 1 (connected vehicle right behind the CAV) is not a count of 0: the group goes, the run runs
    result = run("run", "fig5-atc", "--set", "n_behind=1", "--set", "duration=1", "--engine", "array", "--no-plots",
                 "--out", "out", cwd=workdir)
    assert result.returncode == 0, result.stderr


SWEEP_CASES = [
    ("same-point-twice", ["--grid", "cav.beta=0.1,0.1"],
     r"--grid cav\.beta: the value 0\.1 is listed twice \(the same point would run twice\)"),
    ("same-number-spelt-twice", ["--grid", "cav.beta=1,1.0"], r"--grid cav\.beta: the value 1 is listed twice"),
    ("grid-and-set", ["--grid", "cav.beta=0,0.1", "--set", "cav.beta=0.3"],
     r"--grid cav\.beta and --set cav\.beta: the key is both swept and fixed: give one of them"),
]


@pytest.mark.parametrize("args, pattern", [c[1:] for c in SWEEP_CASES], ids=[c[0] for c in SWEEP_CASES])
def test_sweep_points_given_twice_or_in_conflict_are_refused(workdir, args, pattern):
    assert_refused("sweep", ["fig5-atc", *args, "--out", "new"], pattern, workdir)


# ----------------------------------------------------------------------------------------------------------
# an --out name longer than the system allows (255 bytes a name): the system refuses even to look at it
LONG = "a" * 300
LONG_OUT_CASES = [
    ("run", ["fig1a", "--out", f"{LONG}/x"]),
    ("run", ["highway-onramp", "--set", "duration=1", "--out", LONG]),
    ("sweep", ["fig1a", "--grid", "duration=1,2", "--out", LONG]),
    ("energy", ["--out", LONG]),
    ("analysis", ["chart", "--controller", "acc", "--ring", "--N", "5", "--out", LONG]),
    ("study", ["highway-onramp", *SHORT_STUDY, "--out", LONG]),
]


@pytest.mark.parametrize("cli, args", LONG_OUT_CASES, ids=[f"{c}-{i}" for i, (c, _) in enumerate(LONG_OUT_CASES)])
def test_an_out_name_too_long_is_one_line(workdir, cli, args):
    assert_refused(cli, args, r"--out 'a{300}.*': cannot be used \(File name too long\)", workdir)
