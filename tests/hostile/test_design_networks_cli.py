"""Hostile input to ``python -m sumo_vring.design`` and ``python -m sumo_vring.networks``: an unusable --out
and a --speeds range of too many values are one line naming the flag, exit 2, no traceback, nothing written
anywhere -- refused before any work (the design used to compute in full and then crash in tempfile.mkstemp;
the networks command crashed beside netconvert; ``--speeds 1:29:1e-9`` ran out of memory building the range).
A valid invocation of each still exits 0.

Tests run as root, for whom a chmod'ed read-only folder is still writable: the unwritable locations are a path
under a file (a file in the work folder, ``/proc/version/x``) and ``/proc`` / ``/sys`` themselves, where not
even root can create a file (and where the writability check of check_out passes)."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
from harness import COMMANDS, assert_one_line, assert_refused, leftovers, run, snapshot

COMMANDS.setdefault("design", ["-m", "sumo_vring.design"])
COMMANDS.setdefault("networks", ["-m", "sumo_vring.networks"])

#: a design that is quick once past the checks (two speeds, two positions, no refinement)
FAST = ["highway-onramp-10", "--speeds", "20,25", "--no-refine", "--behind", "1,2"]
#: a design that is slow once past the checks: a SUMO run measures the speeds, then the refinement
SLOW = ["highway-onramp"]
RING = ["ring", "--circumference", "300"]


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    """tmp/a_file, tmp/adir, tmp/adir.toml (a folder), tmp/outside (must never change)."""
    (tmp_path / "a_file").write_text("not a folder\n")
    (tmp_path / "adir").mkdir()
    (tmp_path / "adir.toml").mkdir()
    (tmp_path / "outside").mkdir()
    (tmp_path / "outside" / "precious.csv").write_text("a,b\n1,2\n")
    return tmp_path


def _no_temporary_in(folder: str) -> None:
    assert not [p for p in Path(folder).iterdir() if p.name.startswith(".x.")]


# ---- defect 1: the design's --out ------------------------------------------------------------------------

DESIGN_OUT = [
    ("in-proc", "/proc/x.toml", r"--out '/proc/x\.toml': cannot write in the folder '/proc'"),
    ("in-sys", "/sys/x.toml", r"--out '/sys/x\.toml': cannot write in the folder '/sys'"),
    ("new-folder-in-proc", "/proc/new/x.toml", r"--out '/proc/new': cannot be written"),
    ("under-proc-file", "/proc/version/x.toml", r"--out '/proc/version': is an existing file, not a folder"),
    ("under-a-file", "a_file/x.toml", r"--out 'a_file': is an existing file, not a folder"),
    ("deep-under-a-file", "a_file/sub/x.toml", r"--out 'a_file/sub': '.*a_file' is a file"),
    ("a-folder", "adir.toml", r"--out 'adir\.toml': exists and is not a regular file"),
    ("a-folder-no-suffix", "adir", r"--out 'adir': must name a \.toml file"),
    ("empty", "", r"--out '': must name a \.toml file"),
    ("name-too-long", "a" * 251 + ".toml", r"--out 'a+\.toml': cannot write in the folder '\.' \(File name too long"),
    ("name-far-too-long", "a" * 260 + ".toml", r"--out 'a+\.toml': cannot write in the folder '\.' \(File name too"),
    ("folder-name-too-long", "a" * 260 + "/x.toml", r"--out 'a+': cannot be used \(File name too long"),
]


@pytest.mark.parametrize("out, pattern", [c[1:] for c in DESIGN_OUT], ids=[c[0] for c in DESIGN_OUT])
def test_design_bad_out_is_one_line_and_nothing_written(workdir, out, pattern):
    assert_refused("design", [*FAST, "--out", out], pattern, workdir)
    assert not leftovers(workdir)
    _no_temporary_in("/proc")
    _no_temporary_in("/sys")
    assert not Path("/proc/new").exists()


@pytest.mark.parametrize("out", ["/proc/x.toml", "/sys/x.toml", "a_file/x.toml"])
def test_design_bad_out_is_refused_before_the_slow_design(workdir, out):
    """Without --speeds the design first runs the scenario in SUMO, then refines: a refusal that waited for
    them would end in a traceback; the refusal comes first."""
    assert_refused("design", [*SLOW, "--out", out], r"--out '", workdir)


def test_design_bad_input_after_out_leaves_no_new_out_folder(workdir):
    """--out in a folder not there yet: made up front, removed again when a later flag is refused."""
    assert_refused("design", [*FAST, "--behind", "0", "--out", "new/deeper/x.toml"], r"--behind 0: each must be",
                   workdir)


def test_design_valid_relative_out_with_dotdot_is_written(workdir):
    sub = workdir / "adir"
    result = run("design", "highway-onramp-10", "--speeds", "20:25:5", "--no-refine", "--behind", "1", "--out",
                 "../designs/cav.toml", cwd=sub)
    assert result.returncode == 0, result.stderr[-2000:]
    (table,) = tomllib.loads((workdir / "designs" / "cav.toml").read_text())["types"]
    assert table["role"] == "CAV" and table["law"] in ("atc", "acc")
    assert not leftovers(workdir)


def test_design_out_of_the_longest_name_is_written(workdir):
    """A name of 255 bytes, the most the file system takes: its temporary file beside it has a shorter stem."""
    name = "a" * 250 + ".toml"
    result = run("design", *FAST, "--out", name, cwd=workdir)
    assert result.returncode == 0, result.stderr[-2000:]
    assert tomllib.loads((workdir / name).read_text())["types"]
    assert not [p for p in workdir.iterdir() if p.name.startswith(".")]


# ---- defect 2: the networks command's --out --------------------------------------------------------------

def _sources_folder(workdir: Path) -> None:
    (workdir / "adir" / "r.nod.xml").mkdir()        # a folder where a source file must go


NETWORKS_OUT = [
    ("in-proc", "/proc/x.net.xml", r"--out '/proc/x\.net\.xml': cannot write in the folder '/proc'"),
    ("in-sys", "/sys/x.net.xml", r"--out '/sys/x\.net\.xml': cannot write in the folder '/sys'"),
    ("new-folder-in-proc", "/proc/new/x.net.xml", r"--out '/proc/new': cannot be written"),
    ("under-proc-file", "/proc/version/x.net.xml", r"--out '/proc/version': is an existing file, not a folder"),
    ("under-a-file", "a_file/x.net.xml", r"--out 'a_file': is an existing file, not a folder"),
    ("deep-under-a-file", "a_file/sub/x.net.xml", r"--out 'a_file/sub': '.*a_file' is a file"),
    ("a-folder", "adir.net.xml", r"--out '\.': 'adir\.net\.xml' exists and is not a regular file"),
    ("source-is-a-folder", "adir/r.net.xml", r"--out 'adir': 'adir/r\.nod\.xml' exists and is not a regular file"),
    ("name-too-long", "a" * 248 + ".net.xml", r"--out '\.': 'a+\.nod\.xml' cannot be used \(File name too long"),
    ("name-far-too-long", "a" * 260 + ".net.xml", r"--out '\.': 'a+\.nod\.xml' cannot be used \(File name too long"),
    ("folder-name-too-long", "a" * 260 + "/x.net.xml", r"--out 'a+': cannot be used \(File name too long"),
]


@pytest.mark.parametrize("out, pattern", [c[1:] for c in NETWORKS_OUT], ids=[c[0] for c in NETWORKS_OUT])
def test_networks_bad_out_is_one_line_and_nothing_written(workdir, out, pattern):
    (workdir / "adir.net.xml").mkdir()
    _sources_folder(workdir)
    assert_refused("networks", [*RING, "--out", out], pattern, workdir)
    assert not leftovers(workdir)
    _no_temporary_in("/proc")
    _no_temporary_in("/sys")
    assert not Path("/proc/new").exists()


def test_networks_out_of_the_longest_name_is_written(workdir):
    """NAME.net.xml with NAME.nod.xml and NAME.edg.xml of 255 bytes each: netconvert's temporary folder beside
    them has a shorter name."""
    stem = "a" * 247
    result = run("networks", *RING, "--out", stem + ".net.xml", cwd=workdir)
    assert result.returncode == 0, result.stderr[-2000:]
    assert sorted(p.name for p in workdir.iterdir() if p.name.startswith(stem)) == \
        [stem + x for x in (".edg.xml", ".net.xml", ".nod.xml")]
    assert not [p for p in workdir.iterdir() if p.name.startswith(".")]


def test_networks_bad_input_after_out_leaves_no_new_out_folder(workdir):
    assert_refused("networks", ["ring", "--circumference", "-5", "--out", "new/deeper/r.net.xml"],
                   r"circumference must be in", workdir)


@pytest.mark.parametrize("kind", [RING, ["straight", "--length", "100"]], ids=["ring", "straight"])
def test_networks_valid_out_writes_the_net_and_its_sources(workdir, kind):
    result = run("networks", *kind, "--out", "../new/r.net.xml", cwd=workdir / "adir")
    assert result.returncode == 0, result.stderr[-2000:]
    assert sorted(p.name for p in (workdir / "new").iterdir()) == ["r.edg.xml", "r.net.xml", "r.nod.xml"]
    assert not leftovers(workdir)


# ---- defect 3: --speeds LO:HI:STEP counted before it is built ----------------------------------------------

SPEEDS = [
    ("tiny-step", "1:29:1e-9", r"--speeds 1:29:1e-9: give 1 to 50 speeds"),
    ("subnormal-step", "1:29:1e-320", r"--speeds 1:29:1e-320: give 1 to 50 speeds"),
    ("huge-range", "-1e308:1e308:1", r"--speeds -1e308:1e308:1: give 1 to 50 speeds"),
    ("many", "1:29:0.01", r"--speeds 1:29:0\.01: give 1 to 50 speeds"),
    ("step-zero", "1:29:0", r"--speeds 1:29:0: must be V1,V2,\.\.\. or LO:HI:STEP \(LO <= HI, STEP > 0\)"),
    ("step-negative", "1:29:-1", r"--speeds 1:29:-1: must be V1,V2,\.\.\. or LO:HI:STEP"),
    ("step-nan", "1:29:nan", r"--speeds 1:29:nan: must be V1,V2,\.\.\. or LO:HI:STEP"),
    ("step-inf", "1:29:inf", r"--speeds 1:29:inf: must be V1,V2,\.\.\. or LO:HI:STEP"),
    ("start-above-stop", "29:1:1", r"--speeds 29:1:1: must be V1,V2,\.\.\. or LO:HI:STEP \(LO <= HI"),
    ("twice", "20,25,20", r"--speeds 20,25,20: 20 is given twice: give each speed once"),
]


@pytest.mark.parametrize("speeds, pattern", [c[1:] for c in SPEEDS], ids=[c[0] for c in SPEEDS])
def test_speeds_range_is_counted_before_it_is_built(workdir, speeds, pattern):
    result = assert_refused("design", [*SLOW, f"--speeds={speeds}"], pattern, workdir)
    assert "out of memory" not in result.stderr


def test_out_and_speeds_together_are_refused_and_nothing_written(workdir):
    before = snapshot(workdir)
    result = run("design", *SLOW, "--speeds", "1:29:1e-9", "--out", "new/x.toml", cwd=workdir)
    assert_one_line(result, r"--speeds 1:29:1e-9: give 1 to 50 speeds")
    assert snapshot(workdir) == before
