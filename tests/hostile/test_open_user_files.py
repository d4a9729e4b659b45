"""A SUMO user's own files and options (issue 20 sections 1, 2, 6): every output stays in the run folder,
broken files are one line naming the file and the element (exit 2, before any step, nothing written), and two
identical runs record identical summaries. Same assertions as the other hostile tests (harness.py)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from harness import assert_refused, run, snapshot

from sumo_vring.scenario.sumo_options import parse_args, redirected_args, sumo_options, writes_file

#: two edges "up" (a -> b) and "down" (c -> d) with no connection between them, 100 m, 30 m/s, 1 lane
NET = """<net version="1.20">
<edge id="up" from="a" to="b"><lane id="up_0" index="0" speed="30" length="100" shape="0,0 100,0"/></edge>
<edge id="down" from="c" to="d"><lane id="down_0" index="0" speed="30" length="100" shape="200,0 300,0"/></edge>
<junction id="a" type="dead_end" x="0" y="0" incLanes="" intLanes="" shape=""/>
<junction id="b" type="dead_end" x="100" y="0" incLanes="up_0" intLanes="" shape=""/>
<junction id="c" type="dead_end" x="200" y="0" incLanes="" intLanes="" shape=""/>
<junction id="d" type="dead_end" x="300" y="0" incLanes="down_0" intLanes="" shape=""/>
</net>
"""
ROUTES = """<routes><vType id="car" maxSpeed="40"/><route id="r" edges="{edges}"/>
<flow id="f" type="{type}" route="r" begin="0" end="10" period="2" {depart}/></routes>
"""
CFG = '<configuration><input><net-file value="n.net.xml"/><route-files value="r.rou.xml"/>{adds}</input>' \
      '<time><step-length value="0.1"/><end value="10"/></time></configuration>\n'
TOML = """name = "user"
[sumo]
config = "c.sumocfg"
{args}
[[types]]
vtype = "car"
role = "HV"
law = "ovm"
"""


def workdir(tmp_path: Path, *, edges: str = "up", type: str = "car", depart: str = "", args: str = "",
            adds: str = "") -> Path:
    (tmp_path / "out").mkdir(parents=True, exist_ok=True)
    (tmp_path / "n.net.xml").write_text(NET)
    (tmp_path / "r.rou.xml").write_text(ROUTES.format(edges=edges, type=type, depart=depart))
    (tmp_path / "c.sumocfg").write_text(CFG.format(adds=adds))
    (tmp_path / "user.toml").write_text(TOML.format(args=args))
    return tmp_path


BROKEN = [
    ({"edges": "up down"}, r"^run_scenario\.py: error: sumo: r\.rou\.xml: route 'r': edge 'down' does not follow "
                           r"edge 'up': the network has no connection"),
    ({"type": "truck"}, r"sumo: r\.rou\.xml: flow 'f': type 'truck' is declared in no route or additional file"),
    ({"args": 'args = ["--frobnicate"]'}, r"sumo\.args: '--frobnicate': SUMO has no such option"),
    ({"args": 'args = ["--step-length", "1"]'}, r"sumo\.args: --step-length is set by the scenario: use step"),
    ({"args": 'args = ["--end=20"]'}, r"sumo\.args: --end is set by the scenario: use duration"),
    ({"args": 'args = ["--save-configuration", "x.sumocfg"]'}, r"--save-configuration makes SUMO stop without"),
    ({"args": 'args = ["--output-prefix", "/tmp/"]'}, r"--output-prefix would move every output out of the run"),
    ({"depart": 'departSpeed="100"'}, r"sumo: r\.rou\.xml: flow 'f': departSpeed = 100 m/s is above the vType's "
                                      r"maxSpeed 40 m/s"),
    ({"depart": 'departPos="500"'}, r"sumo: r\.rou\.xml: flow 'f': departPos = 500 m is beyond edge 'up' \(100 m"),
    ({"depart": 'departLane="2"'}, r"sumo: r\.rou\.xml: flow 'f': departLane = 2: edge 'up' has 1 lane"),
    # the sumo binary quits on an invalid option value; libsumo prints the same Error: and would run on
    ({"args": 'args = ["--collision.action", "explode"]'},
     r"^run_scenario\.py: error: sumo: SUMO refused it at start: Invalid collision\.action 'explode'"),
]


@pytest.mark.parametrize("fields, pattern", BROKEN, ids=[p[:40] for _, p in BROKEN])
def test_a_users_broken_files_are_one_line_before_any_step(tmp_path: Path, fields, pattern) -> None:
    """Checked beforehand (sumolib, SUMO's option list): one line naming the file and element, exit 2,
    nothing written."""
    work = workdir(tmp_path, **fields)
    assert_refused("run", ["user.toml", "--out", "out"], pattern, work, timeout=1800)


def test_what_sumo_still_refuses_at_start_is_one_line_naming_the_element(tmp_path: Path) -> None:
    """A vehicle in an additional file whose vType a route file declares: SUMO loads additional files first
    and quits ("Process Error" from libsumo); the line gives SUMO's own reason and the element, exit 2, with
    the run folder removed (the disk byte-identical)."""
    work = workdir(tmp_path, adds='<additional-files value="v.add.xml"/>')
    (work / "v.add.xml").write_text('<additional><vehicle id="early" type="car" route="r" depart="1"/>'
                                    '</additional>')
    assert_refused("run", ["user.toml", "--out", "out"],
                   r"sumo: v\.add\.xml: vehicle 'early': SUMO refused it at start: The vehicle type 'car' for "
                   r"vehicle 'early' is not known", work, timeout=1800)


def test_the_study_refuses_the_same_broken_files(tmp_path: Path) -> None:
    """The study validates through the same checks (scenario.open.from_dict -> sumo_files.check_demand)."""
    work = workdir(tmp_path, edges="up down")
    with open(work / "user.toml", "a") as handle:
        handle.write('[[types]]\nvtype = "cav"\nrole = "CAV"\nlaw = "acc"\n[roles]\ncav = 0.0\n')
    assert_refused("study", ["user.toml", "--penetration", "0", "--seeds", "1", "--no-progress", "--out", "s"],
                   r"route 'r': edge 'down' does not follow edge 'up'", work, timeout=1800)


def test_the_study_refuses_what_sumo_refuses_at_start(tmp_path: Path) -> None:
    """An option value SUMO prints an Error: for while starting: libsumo would run on with a default, in the
    study's as-written run (plain libsumo, SUMO driving) as in its controlled ones: one line, exit 2."""
    work = workdir(tmp_path, args='args = ["--collision.action", "explode"]')
    with open(work / "user.toml", "a") as handle:
        handle.write('[[types]]\nvtype = "cav"\nrole = "CAV"\nlaw = "acc"\n[roles]\ncav = 0.0\n')
    assert_refused("study", ["user.toml", "--penetration", "0", "--seeds", "1", "--no-progress", "--out", "s"],
                   r"^sumo_vring\.study: error: sumo: SUMO refused it at start: Invalid collision\.action 'explode'",
                   work, timeout=1800)


def test_every_output_option_of_sumos_list_is_redirected() -> None:
    """Every option SUMO's own list marks as writing a file (not a hand list) goes into the run folder under
    its base name; the decision covers logs and save options too."""
    options, _ = sumo_options()
    written = [o for o in options.values() if writes_file(o)]
    names = {o.name for o in written}
    assert {"tripinfo-output", "fcd-output", "log", "error-log", "statistic-output", "netstate-dump",
            "save-state.files", "device.rerouting.output"} <= names
    assert not {"net-file", "route-files", "fcd-output.filter-edges.input-file", "configuration-file"} & names
    allowed = [o for o in written if o.name not in ("save-configuration", "save-template", "save-schema")]
    args = tuple(x for o in allowed for x in (f"--{o.name}", f"/elsewhere/{o.name}.xml"))
    out = redirected_args(args, Path("/run"))
    assert [v for v in out[1::2]] == [f"/run/{o.name}.xml" for o in allowed]
    assert len(parse_args(args)) == len(allowed)


def test_outputs_named_in_args_land_in_the_run_folder(tmp_path: Path) -> None:
    """--tripinfo-output and --error-log with absolute paths elsewhere: written in the run folder, nothing at
    the named paths (a folder outside --out stays byte-identical)."""
    outside = tmp_path / "outside"
    outside.mkdir()
    work = workdir(tmp_path / "w", args=f'args = ["--tripinfo-output", "{outside}/x.xml", '
                                        f'"--error-log={outside}/err.txt"]')
    before = snapshot(outside)
    result = run("run", "user.toml", "--out", "out", cwd=work, timeout=1800)
    assert result.returncode == 0, result.stderr
    assert snapshot(outside) == before
    folder = work / "out" / "user"
    assert (folder / "x.xml").is_file() and (folder / "err.txt").is_file()
    assert not (folder / "sumo.log").exists()      # the user's log replaces ours


def test_two_identical_runs_record_identical_summaries(tmp_path: Path) -> None:
    """The summary names files relative to the final run folder (not the temporary one it was written in):
    two identical runs into two folders give identical summaries."""
    work = workdir(tmp_path, args='args = ["--tripinfo-output", "trips.xml"]')
    for out in ("a", "b"):
        result = run("run", "user.toml", "--out", out, cwd=work, timeout=1800)
        assert result.returncode == 0, result.stderr
    a, b = (json.loads((work / out / "user" / "summary.json").read_text()) for out in ("a", "b"))
    assert a == b
    text = json.dumps(a)
    assert ".tmp-" not in text and str(work / "a") not in text
    assert "trips.xml" in a["settings"]["sumo_args"] and "sumo.log" in a["settings"]["sumo_args"]
    assert os.path.isfile(work / "a" / "user" / a["settings"]["sumo_args"][a["settings"]["sumo_args"].index("--log") + 1])


DEVICE_OUTPUTS = [
    # (fields of workdir, extra files {name: text}, files expected in the run folder)
    ({"args": 'args = ["--device.ssm.probability", "1"]'}, {}, ["ssm_f.0.xml", "ssm_f.1.xml"]),
    ({"args": 'args = ["--device.ssm.probability", "1", "--device.ssm.file", "own/ssm.xml"]'}, {}, ["ssm.xml"]),
    ({}, {"r.rou.xml": '<routes><vType id="car" maxSpeed="40"><param key="has.ssm.device" value="true"/>'
                       '<param key="device.ssm.file" value="vt_ssm.xml"/></vType><route id="r" edges="up"/>'
                       '<flow id="f" type="car" route="r" begin="0" end="10" period="2"/></routes>'}, ["vt_ssm.xml"]),
    ({"adds": '<additional-files value="outer.add.xml"/>'},
     {"outer.add.xml": '<additional><include href="inner.add.xml"/></additional>',
      "inner.add.xml": '<additional><inductionLoop id="d" lane="up_0" pos="50" period="5" file="loop.xml"/>'
                       '</additional>'}, ["loop.xml"]),
]


@pytest.mark.parametrize("fields, files, expected", DEVICE_OUTPUTS, ids=["ssm-default", "ssm-file", "ssm-param",
                                                                          "include"])
def test_device_and_included_outputs_land_in_the_run_folder(tmp_path: Path, fields, files, expected) -> None:
    """Files no output option names: the SSM device's per-vehicle files (SUMO writes them in its working
    directory: the run folder), ``device.ssm.file`` (typed STR in SUMO's list) as an option or a vType's
    ``<param>`` in a route file, a detector in a file an additional file ``<include>``s. Everything beside the
    user's files stays byte-identical."""
    work = workdir(tmp_path, **fields)
    for name, text in files.items():
        (work / name).write_text(text)
    before = snapshot(work)
    result = run("run", "user.toml", "--out", "out", cwd=work, timeout=1800)
    assert result.returncode == 0, result.stderr
    after = {k: v for k, v in snapshot(work).items() if not k.startswith("out")}
    assert after == {k: v for k, v in before.items() if not k.startswith("out")}
    folder = work / "out" / "user"
    for name in expected:
        assert (folder / name).is_file() and (folder / name).stat().st_size > 0, sorted(os.listdir(folder))


STOPPING_CONFIG = [
    ('<traci_server><remote-port value="9999"/></traci_server>', r"sumo\.config: c\.sumocfg sets remote-port = "
                                                                 r"'9999', which would make SUMO wait for a TraCI"),
    ('<report><version value="true"/></report>', r"sumo\.config: c\.sumocfg sets version = 'true', which makes "
                                                 r"SUMO stop without running"),
]


@pytest.mark.parametrize("section, pattern", STOPPING_CONFIG, ids=["remote-port", "version"])
def test_a_configuration_that_would_not_run_is_one_line(tmp_path: Path, section: str, pattern: str) -> None:
    """A configuration whose SUMO would wait for a TraCI client forever, or stop without running: refused
    before SUMO starts (the same options in [sumo] args already were)."""
    work = workdir(tmp_path)
    cfg = work / "c.sumocfg"
    cfg.write_text(cfg.read_text().replace("</configuration>", section + "</configuration>"))
    assert_refused("run", ["user.toml", "--out", "out"], pattern, work)


def test_emissions_beside_the_users_own_emission_output_is_one_line(tmp_path: Path) -> None:
    """--emissions reads emissions.xml; a configuration writing its own emission output keeps it (in the run
    folder), so asking for both is refused before anything runs."""
    work = workdir(tmp_path, args='args = ["--emission-output", "em.xml"]')
    assert_refused("run", ["user.toml", "--out", "out", "--emissions"],
                   r"--emissions: the SUMO configuration of scenario 'user' already writes emission-output", work)


SCENARIO_FIELDS = [
    ("step=0.0005", r"scenario\.step = 0\.0005: must be a whole number of milliseconds"),
    ("step=0.0015", r"scenario\.step = 0\.0015: must be a whole number of milliseconds"),
    ("duration=1e-12", r"scenario\.duration = 1e-12: must be at least one step \(0\.1 s\)"),
    ("duration=abc", r"scenario\.duration = 'abc': must be a finite number in \(0, 86400\] s"),   # the open range
    ("duration=1e5", r"scenario\.duration = 100000\.0: must be in \(0, 86400\] s"),
    ("name=5", r"scenario\.name = 5: must be a string"),
    ("description=[1]", r"scenario\.description = \[1\]: must be a string"),
    ("car.kappa=0.5", r"types\[car\]\.kappa = 0\.5: only used with shape = 'idm'"),
]


@pytest.mark.parametrize("setting, pattern", SCENARIO_FIELDS, ids=[s for s, _ in SCENARIO_FIELDS])
def test_open_scenario_fields_are_checked_as_in_closed_mode(tmp_path: Path, setting: str, pattern: str) -> None:
    """A step finer than SUMO's 1 ms clock (SUMO would run another step than the records say), no whole step,
    a name or description that is not a string, a range-policy key the shape does not use: one line, exit 2."""
    work = workdir(tmp_path)
    assert_refused("run", ["user.toml", "--out", "out", "--set", setting], pattern, work)


EXTRA_TYPES = [
    ('[[types]]\nids = ["f.0", "f.0"]\nrole = "AV"\nlaw = "acc"\n', r"types\[1\]\.ids: vehicle 'f\.0' is listed twice"),
    ('[[types]]\nids = ["f.0"]\nrole = "AV"\nlaw = "acc"\n[[types]]\nids = ["f.0"]\nrole = "AV"\nlaw = "cc"\n',
     r"types\[2\]\.ids: vehicle 'f\.0' is also in types\[1\]: a vehicle has one type entry"),
    ('[[types]]\nids = ["f.1"]\nrole = "CAV"\nlaw = "atc"\nconnected = ["nope"]\n',
     r"types\[1\]\.connected: no vehicle 'nope' in the SUMO route files"),
    ('[[types]]\nvtype = "cav"\nrole = "CAV"\nlaw = "acc"\n[roles]\ncav = {}\n', r"roles\.cav = \{\}: names no vType"),
]


@pytest.mark.parametrize("extra, pattern", EXTRA_TYPES, ids=["twice-in-one", "in-two-entries", "connected-id",
                                                              "roles-cav-empty"])
def test_given_input_that_would_silently_do_nothing_is_one_line(tmp_path: Path, extra: str, pattern: str) -> None:
    """A vehicle in two type entries (one would be ignored), a connected id no vehicle has (its term would
    always be missing), an empty per-vType CAV share: refused, not ignored."""
    work = workdir(tmp_path)
    (work / "user.toml").write_text((work / "user.toml").read_text() + extra)
    assert_refused("run", ["user.toml", "--out", "out"], pattern, work)


BAD_INCLUDES = [
    ({"outer.add.xml": '<additional><include href="nope.add.xml"/></additional>'},
     r"sumo: outer\.add\.xml: include 'nope\.add\.xml': file does not exist"),
    ({"outer.add.xml": '<additional><include href="outer.add.xml"/></additional>'},
     r"sumo: outer\.add\.xml: include 'outer\.add\.xml': an include cycle \(outer\.add\.xml includes itself\)"),
    ({"outer.add.xml": '<additional><include href="b.add.xml"/></additional>',
      "b.add.xml": '<additional><include href="outer.add.xml"/></additional>'},
     r"sumo: b\.add\.xml: include 'outer\.add\.xml': an include cycle \(outer\.add\.xml includes itself\)"),
    ({"outer.add.xml": '<additional><include href="g.txt"/></additional>', "g.txt": "garbage"},
     r"include 'g\.txt': '.*g\.txt' is not readable SUMO XML"),
]


@pytest.mark.parametrize("files, pattern", BAD_INCLUDES, ids=["missing", "itself", "cycle", "not-xml"])
def test_a_bad_include_is_one_line_before_sumo_starts(tmp_path: Path, files, pattern) -> None:
    """An included file that does not exist or is not XML, and an include cycle (on which SUMO 1.28
    crashes): one line naming the file and the include, before anything runs."""
    work = workdir(tmp_path, adds='<additional-files value="outer.add.xml"/>')
    for name, text in files.items():
        (work / name).write_text(text)
    assert_refused("run", ["user.toml", "--out", "out"], pattern, work)
