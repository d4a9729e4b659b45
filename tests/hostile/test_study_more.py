"""More hostile input to ``python -m sumo_vring.study``, on a user's open scenario (a TOML file whose [sumo]
table names a copy of the shipped highway's configuration, duration 5 s):

* a configuration or [sumo] args that already ask SUMO for a tripinfo output: the study runs (SUMO quits on an
  option given twice) and reads the user's own tripinfo, which SUMO writes into the run folder;
* ``--grid`` / ``--set`` of a key inside ``roles.cav`` (``roles.cav.<vtype>``, one vType's penetration) is
  refused, as ``roles.cav`` is: the penetration is the study's own axis (--penetration);
* a key both swept (--grid) and fixed (--set) is refused, as the sweep refuses it.

Every refusal: one line naming the key, exit 2, nothing written (no output folder), before any SUMO starts."""

from __future__ import annotations

import csv
import shutil
from pathlib import Path

import pytest
from harness import ROOT, assert_refused, run

NETWORK = ROOT / "networks" / "highway-onramp"
CONFIG = "highway-onramp.sumocfg"
TYPES = '''
[[types]]
vtype = "human"
role = "HV"
law = "ovm"
safety = "sumo"

[[types]]
vtype = "cav"
role = "CAV"
law = "atc"
connected = { behind = 2, range = 300.0 }

[roles]
seed = 1
cav = 0.1
'''
CHEAP = ["--seeds", "1", "--penetration", "0.1", "--workers", "1", "--no-progress"]


def _scenario(folder: Path, *, config_tripinfo: str | None = None, args: tuple[str, ...] = ()) -> Path:
    """A copy of the highway's files in ``folder`` and scen.toml naming them; ``config_tripinfo``: the
    configuration asks for ``<output><tripinfo-output value=.../></output>``; ``args``: [sumo] args."""
    folder.mkdir(parents=True, exist_ok=True)
    for f in NETWORK.iterdir():
        shutil.copy(f, folder / f.name)
    if config_tripinfo is not None:
        cfg = folder / CONFIG
        text = cfg.read_text()
        cfg.write_text(text.replace("</processing>", "</processing>\n    <output>\n        <tripinfo-output "
                                                     f'value="{config_tripinfo}"/>\n    </output>'))
        assert "tripinfo-output" in cfg.read_text()
    sumo = f'[sumo]\nconfig = "{CONFIG}"\n'
    if args:
        sumo += "args = [" + ", ".join(f'"{a}"' for a in args) + "]\n"
    (folder / "scen.toml").write_text("duration = 5\n" + sumo + TYPES)
    return folder / "scen.toml"


VARIANTS = [("config", {"config_tripinfo": "x.xml"}, "x.xml"),
            ("args", {"args": ("--tripinfo-output", "t.xml")}, "t.xml"),
            ("config-and-args", {"config_tripinfo": "x.xml", "args": ("--tripinfo-output", "t.xml")}, "t.xml"),
            ("neither", {}, "tripinfo.xml")]


@pytest.mark.parametrize("variant, wanted", [c[1:] for c in VARIANTS], ids=[c[0] for c in VARIANTS])
def test_the_study_reads_the_users_own_tripinfo_output(tmp_path, variant, wanted):
    """Both SUMO command lines (the driven run's and the configuration as written) carry one
    --tripinfo-output, in the run folder: the user's (under its own name) if the configuration or [sumo] args
    ask for one, else the study's; the study reads that file."""
    from sumo_vring.open.command import sumo_command
    from sumo_vring.scenario.open import load_open
    from sumo_vring.study.point import as_written_command, study_options, tripinfo_file
    sc = load_open(str(_scenario(tmp_path / "user", **variant)), ["roles.cav=0.1"])
    run_folder = tmp_path / "run"
    run_folder.mkdir()
    driven = sumo_command(sc, run_folder, extra=("--seed", "1"))
    driven += study_options(driven, run_folder, True)
    for cmd in (driven, as_written_command(sc, run_folder, 1, True)):
        assert cmd.count("--tripinfo-output") == 1, cmd
        assert tripinfo_file(cmd) == run_folder / wanted
        for name in ("--tripinfo-output.write-unfinished", "--tripinfo-output.write-undeparted",
                     "--device.emissions.probability", "--seed", "--no-step-log"):
            assert cmd.count(name) == 1, (name, cmd)


def test_an_option_the_study_adds_that_sumo_args_set_keeps_the_users_value(tmp_path):
    """[sumo] args setting the study's other options: each once on both command lines, with the user's value."""
    from sumo_vring.open.command import sumo_command
    from sumo_vring.scenario.open import load_open
    from sumo_vring.study.point import as_written_command, study_options
    own = {"--tripinfo-output.write-undeparted": "false", "--device.emissions.probability": "0.5",
           "--no-step-log": "true"}
    sc = load_open(str(_scenario(tmp_path / "user", args=tuple(x for kv in own.items() for x in kv))),
                   ["roles.cav=0.1"])
    run_folder = tmp_path / "run"
    run_folder.mkdir()
    driven = sumo_command(sc, run_folder, extra=("--seed", "1"))
    driven += study_options(driven, run_folder, True)
    for cmd in (driven, as_written_command(sc, run_folder, 1, True)):
        for name, value in own.items():
            assert cmd.count(name) == 1 and cmd[cmd.index(name) + 1] == value, (name, cmd)
        assert cmd[cmd.index("--tripinfo-output.write-unfinished") + 1] == "true"
        assert cmd[cmd.index("--tripinfo-output") + 1] == str(run_folder / "tripinfo.xml")


@pytest.mark.parametrize("variant", ["config", "args"])
def test_a_configuration_with_its_own_tripinfo_output_runs(tmp_path, variant):
    """The real command: exit 0, both rows (as written, p = 0.1) with the tripinfo columns filled (the user's
    file was written in the run folder and read), nothing written beside the user's files."""
    given = {"config": {"config_tripinfo": "x.xml"}, "args": {"args": ("--tripinfo-output", "t.xml")}}[variant]
    scen = _scenario(tmp_path / "user", **given)
    before = sorted(p.name for p in scen.parent.iterdir())
    result = run("study", scen, *CHEAP, "--out", tmp_path / "out", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    assert "Traceback" not in result.stderr
    rows = list(csv.DictReader((tmp_path / "out" / "study.csv").open()))
    assert [(r["setting"], r["penetration"]) for r in rows] == [("as-written", ""), ("", "0.1")]
    for r in rows:
        assert r["status"] == "ok"
        assert r["depart_delay_s"] != "" and r["not_inserted"] != "" and r["stopped_vehicles"] != "", r
    assert int(rows[0]["vehicles"]) > 0        # the as-written row counts its vehicles from the tripinfo
    assert (tmp_path / "out" / "study_summary.csv").is_file()
    assert sorted(p.name for p in scen.parent.iterdir()) == before   # no x.xml / t.xml beside the user's files


REFUSED = [
    ("grid-roles-cav-vtype", ["--grid", "roles.cav.human=0.1,0.2"],
     r"^sumo_vring\.study: error: --grid roles\.cav\.human: the study sets it per point \(--penetration, --seeds\)$"),
    ("grid-roles-cav-other-vtype", ["--grid", "roles.cav.cav=0.1,0.2"],
     r"--grid roles\.cav\.cav: the study sets it per point \(--penetration"),
    ("grid-roles-seed-inside", ["--grid", "roles.seed.x=1,2"],
     r"--grid roles\.seed\.x: the study sets it per point \(--penetration, --seeds\)"),
    ("set-roles-cav-vtype", ["--set", "roles.cav.human=0.3"],
     r"^sumo_vring\.study: error: --set roles\.cav\.human: the study sets it per point \(--penetration, --seeds\)$"),
    ("swept-and-fixed", ["--grid", "cav.h_go=40,55", "--set", "cav.h_go=40"],
     r"^sumo_vring\.study: error: --grid cav\.h_go and --set cav\.h_go: the key is both swept and fixed: give one "
     r"of them$"),
    ("swept-and-fixed-set-first", ["--set", "cav.h_go=40", "--grid", "human.alpha=0.5,0.6", "--grid",
                                   "cav.h_go=40:55:15"],
     r"--grid cav\.h_go and --set cav\.h_go: the key is both swept and fixed"),
    ("swept-and-fixed-inside", ["--grid", "cav.connected=1,2", "--set", "cav.connected.behind=3"],
     r"--grid cav\.connected and --set cav\.connected\.behind: the key is both swept and fixed"),
    ("swept-and-fixed-around", ["--grid", "cav.connected.behind=1,2", "--set", "cav.connected={behind=1}"],
     r"--grid cav\.connected\.behind and --set cav\.connected: the key is both swept and fixed"),
]


@pytest.mark.parametrize("args, pattern", [c[1:] for c in REFUSED], ids=[c[0] for c in REFUSED])
def test_refused_before_any_run_one_line_no_output_folder(tmp_path, args, pattern):
    scen = _scenario(tmp_path / "user")
    result = assert_refused("study", [scen, *CHEAP, *args, "--out", "new"], pattern, tmp_path)
    assert "Traceback" not in result.stderr
    assert not (tmp_path / "new").exists()


def test_a_grid_beside_a_set_of_another_key_runs(tmp_path):
    """Not refused: --set of one key, --grid of another (each grid setting is its own CAV share 0.1 run)."""
    scen = _scenario(tmp_path / "user")
    result = run("study", scen, *CHEAP, "--set", "cav.h_go=40", "--grid", "cav.beta_b=0.1,0.2", "--out",
                 tmp_path / "out", cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    rows = list(csv.DictReader((tmp_path / "out" / "study.csv").open()))
    assert [(r["setting"], r["cav.beta_b"]) for r in rows] == [("as-written", ""), ("g0", "0.1"), ("g1", "0.2")]
