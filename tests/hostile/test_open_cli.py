"""Hostile input to run_scenario.py with open scenarios (issue 11): one line naming the field, exit 2, nothing
written (assert_refused checks the whole work folder byte for byte)."""

from __future__ import annotations

from pathlib import Path

import pytest
from harness import HANG, assert_refused

NET = """<net version="1.20"><edge id="road" from="a" to="b"><lane id="road_0" index="0" speed="30" length="100"
shape="0,0 100,0"/></edge><junction id="a" type="dead_end" x="0" y="0" incLanes="" intLanes="" shape=""/>
<junction id="b" type="dead_end" x="100" y="0" incLanes="road_0" intLanes="" shape=""/></net>
"""
ROUTES = """<routes><vType id="car"/><flow id="f" type="car" from="{edge}" to="{edge}" begin="0" end="10"
period="2"/></routes>
"""
CFG = """<configuration><input><net-file value="n.net.xml"/><route-files value="r.rou.xml"/></input></configuration>
"""
BASE = """name = "bad"
duration = 10.0
step = 0.1
[sumo]
config = "{config}"
[[types]]
vtype = "{vtype}"
role = "HV"
law = "ovm"
{extra}
"""


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    (tmp_path / "out").mkdir()
    (tmp_path / "n.net.xml").write_text(NET)
    (tmp_path / "r.rou.xml").write_text(ROUTES.format(edge="road"))
    (tmp_path / "bad.rou.xml").write_text(ROUTES.format(edge="nowhere"))
    (tmp_path / "c.sumocfg").write_text(CFG)
    (tmp_path / "bad.sumocfg").write_text(CFG.replace("r.rou.xml", "bad.rou.xml"))
    return tmp_path


CASES = [
    ({"vtype": "truck"}, r"types\[truck\]\.vtype = 'truck': no such vType .*known: car"),
    ({"config": "missing.sumocfg"}, r"sumo\.config = 'missing\.sumocfg': file does not exist"),
    ({"config": "bad.sumocfg"}, r"flow 'f' names edge 'nowhere', which the network n\.net\.xml does not have"),
    ({"extra": "alpha = -1.0"}, r"alpha"),
    ({"extra": "safety = 'maybe'"}, r"types\[car\]\.safety = 'maybe': must be one of none, sumo"),
    ({"extra": "colour = 'red'"}, r"types\[0\]: unknown key 'colour'"),
    ({"extra": "tau = 0.05"}, r"shorter than one step"),
]


@pytest.mark.parametrize("fields, pattern", CASES, ids=[c[1][:30] for c in CASES])
def test_bad_open_scenario_is_one_line_exit_2(workdir: Path, fields, pattern) -> None:
    values = {"config": "c.sumocfg", "vtype": "car", "extra": ""} | fields
    (workdir / "bad.toml").write_text(BASE.format(**values))
    assert_refused("run", ["bad.toml", "--out", "out"], pattern, workdir)


def test_bad_connected_and_roles(workdir: Path) -> None:
    text = BASE.format(config="c.sumocfg", vtype="car", extra="")
    (workdir / "a.toml").write_text(text.replace('role = "HV"\nlaw = "ovm"',
                                                 'role = "CAV"\nlaw = "atc"\nconnected = { behind = 0 }'))
    assert_refused("run", ["a.toml", "--out", "out"], r"connected\.behind = 0: must be an integer in \[1, 100\]",
                   workdir)
    for bad in ("inf", "-inf", "nan"):   # no limit is the range left out: summary.json holds finite numbers only
        (workdir / "r.toml").write_text(text.replace('role = "HV"\nlaw = "ovm"',
                                                     f'role = "CAV"\nlaw = "atc"\nconnected = {{ behind = 2, range = {bad} }}'))
        assert_refused("run", ["r.toml", "--out", "out"], r"connected\.range = [-a-z]+: must be a finite number in "
                       r"\(0, 10000\] m \(leave range out for no limit\)", workdir)
    (workdir / "b.toml").write_text(text + "[roles]\ncav = 1.5\n")
    assert_refused("run", ["b.toml", "--out", "out"], r"roles\.cav = 1\.5: must be in \[0, 1\]", workdir)
    (workdir / "d.toml").write_text(text.replace('law = "ovm"', 'law = "atc"'))
    assert_refused("run", ["d.toml", "--out", "out"], r"law = 'atc': a HV may use", workdir)
    (workdir / "c.toml").write_text(text)
    assert_refused("run", ["c.toml", "--out", "out", "--engine", "array"], r"open scenarios run in SUMO only",
                   workdir)


def test_empty_out_is_refused_not_the_current_folder(workdir: Path) -> None:
    """``--out ""`` (an unset shell variable) names no folder: refused before SUMO starts, the current folder
    (which Path("") would be) untouched."""
    (workdir / "c.toml").write_text(BASE.format(config="c.sumocfg", vtype="car", extra=""))
    assert_refused("run", ["c.toml", "--out", ""], r"--out: '': must name a folder", workdir)


def test_bad_multi_behind_and_accel_feedback(workdir: Path) -> None:
    """``behind`` as a list: one position per gain on vehicles behind, each in [1, 100], none twice; an
    acceleration feedback gamma outside [0, 1] s (the closed mode's bound)."""
    text = BASE.format(config="c.sumocfg", vtype="car", extra="")
    cases = [
        ('law = "atc"\nbeta_b = [0.1, 0.2]\nconnected = { behind = [5] }',
         r"connected: law 'atc' has 2 gain\(s\) on vehicles behind but 1 connected vehicle\(s\)"),
        ('law = "ctc"\nconnected = { behind = [3, 3] }', r"connected\.behind = \[3, 3\]: names a position twice"),
        ('law = "ctc"\nbetas_behind = [0.1, 0.1]\nconnected = { behind = [0, 101] }',
         r"connected\.behind = \[0, 101\]: must be an integer in \[1, 100\] or a non-empty list"),
        ('law = "ctc"\nconnected = { behind = [] }', r"connected\.behind = \[\]: must be an integer"),
        ('law = "ccc"\ngamma = 1.5', r"types\[car\]: CCC\.gamma = 1\.5: must be in \[0, 1\] s"),
        ('law = "atc"\ngamma = -0.1\nconnected = { behind = 3 }',
         r"types\[car\]: ATC\.gamma = -0\.1: must be in \[0, 1\] s"),
    ]
    for n, (law, pattern) in enumerate(cases):
        (workdir / f"m{n}.toml").write_text(text.replace('role = "HV"\nlaw = "ovm"', 'role = "CAV"\n' + law))
        assert_refused("run", [f"m{n}.toml", "--out", "out"], pattern, workdir)


def test_gui_without_display_fails_at_once(workdir: Path) -> None:
    """--gui with an open scenario and no display: one line, exit 2, before SUMO starts, nothing written."""
    import os
    import subprocess

    from harness import assert_one_line, command, snapshot
    (workdir / "g.toml").write_text(BASE.format(config="c.sumocfg", vtype="car", extra=""))
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    before = snapshot(workdir)
    proc = subprocess.run(command("run", "g.toml", "--gui", "--out", "out"), cwd=workdir, env=env,
                          capture_output=True, text=True, timeout=HANG)
    assert_one_line(proc, r"--gui: no display")
    assert snapshot(workdir) == before
