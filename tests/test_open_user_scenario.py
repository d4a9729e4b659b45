"""A SUMO user's scenario runs as SUMO would run it (issue 17), on the small scenario shipped in
tests/scenarios/mixed-road/: a vTypeDistribution of two vehicle classes (passenger, truck), a 0.2 s step, an
<end> of 120 s, SUMO's default Euler update, no detector. Every test runs real SUMO."""

from __future__ import annotations

import csv
import json
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from sumo_vring.core.sumo_home import sumo_binary
from sumo_vring.core.errors import ScenarioError
from sumo_vring.open.command import sumo_command
from sumo_vring.open.loop import OpenLoop
from sumo_vring.scenario.open import load_open

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ROOT / "tests" / "scenarios" / "mixed-road"


@pytest.fixture
def road(tmp_path: Path) -> Path:
    """A copy of the shipped scenario (tests edit it)."""
    folder = tmp_path / "mixed-road"
    shutil.copytree(SHIPPED, folder)
    return folder


def edit(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text)
    return path


def trips(path: Path) -> dict[str, tuple[str, str, str, str]]:
    """SUMO's tripinfo output: id -> (vType, depart, arrival, duration), as SUMO printed them."""
    return {t.get("id"): (t.get("vType"), t.get("depart"), t.get("arrival"), t.get("duration"))
            for t in ET.parse(path).getroot().iter("tripinfo")}


def run_cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(ROOT / "run_scenario.py"), *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, timeout=1800)


def plain_sumo(folder: Path, *args: str) -> dict:
    """Plain ``sumo -c road.sumocfg`` of the same files, with SUMO's tripinfo output."""
    out = folder / "plain-trips.xml"
    subprocess.run([sumo_binary(False), "-c", str(folder / "road.sumocfg"), "--tripinfo-output", str(out),
                    "--no-step-log", "true", *args], check=True, capture_output=True, timeout=1800)
    return trips(out)


class Recording:
    """A libsumo proxy counting simulationStep calls and reading vType attributes before SUMO closes."""

    def __init__(self, ask: tuple[str, ...] = ()):
        import libsumo
        self._api, self.ask, self.steps, self.final_time, self.vtypes = libsumo, ask, 0, None, {}

    def __getattr__(self, name):
        return getattr(self._api, name)

    def simulationStep(self, *a):
        self.steps += 1
        return self._api.simulationStep(*a)

    def close(self):
        self.final_time = self._api.simulation.getTime()
        for vt in self.ask:
            self.vtypes[vt] = {"length": self._api.vehicletype.getLength(vt),
                               "vclass": self._api.vehicletype.getVehicleClass(vt),
                               "colour": tuple(self._api.vehicletype.getColor(vt))}
        return self._api.close()


# ----------------------------------------------------------------------------------------------------------
def test_defaults_are_the_configurations_and_a_changed_one_is_said(road: Path) -> None:
    """Step, begin/end and the integration method come from road.sumocfg (0.2 s, 0..120 s, Euler); a
    scenario that sets another step or duration says so in the first line and in summary.json."""
    sc = load_open(road / "mixed-road.toml")
    assert (sc.step, sc.begin, sc.duration, sc.n_steps) == (0.2, 0.0, 120.0, 600)
    assert sc.changes == () and not sc.sumo.ballistic
    assert "--step-length" not in sumo_command(sc, None) and "--end" not in sumo_command(sc, None)
    assert "--step-method.ballistic" not in sumo_command(sc, None)

    proc = run_cli(road / "mixed-road.toml", "--out", "out", "--set", "step=0.1", "--set", "duration=30", cwd=road)
    assert proc.returncode == 0, proc.stderr
    first = proc.stdout.splitlines()[0]
    assert first == ("mixed-road: step 0.1 s replaces road.sumocfg's 0.2 s; end 30 s (duration 30 s) replaces "
                     "road.sumocfg's <end> 120 s"), first
    summary = json.loads((road / "out" / "mixed-road" / "summary.json").read_text())
    assert summary["settings"]["changed"] == first.split(": ", 1)[1].split("; ")
    assert summary["settings"]["step_method"] == "euler"
    assert summary["settings"]["steps_run"] == 300            # 30 s / 0.1 s, exactly


def test_exactly_the_steps_asked(road: Path) -> None:
    """duration / step SUMO steps, no more: SUMO's clock ends at begin + duration, as plain sumo -c does at
    <end>; the trajectories hold the states before each step (t = 0 .. duration - step)."""
    sc = load_open(road / "mixed-road.toml", ["duration=10"])
    api = Recording()
    res = OpenLoop(sc, api=api).run(sumo_command(sc, None))
    assert api.steps == sc.n_steps == 50 and res.steps_run == 50
    assert api.final_time == pytest.approx(10.0, abs=1e-9)
    assert res.rows["time"].max() == pytest.approx(10.0 - 0.2, abs=1e-9)


@pytest.mark.parametrize("extra", [(), ("--step-method.ballistic", "true")], ids=["euler", "ballistic"])
def test_nothing_driven_equals_plain_sumo_trip_for_trip(road: Path, extra: tuple[str, ...]) -> None:
    """Every type law = "sumo" (and [roles] at 0 %): the run equals plain `sumo -c` of the same files, trip for
    trip (ids, vTypes, departures, arrivals, travel times as SUMO's tripinfo prints them), under the
    configuration's Euler update and under ballistic set by the user."""
    args = ", ".join(f'"{a}"' for a in ("--tripinfo-output", "trips.xml", *extra))
    text = (road / "mixed-road.toml").read_text().replace('config = "road.sumocfg"',
                                                         f'config = "road.sumocfg"\nargs = [{args}]')
    text += '\n[[types]]\nvtype = "cav"\nrole = "CAV"\nlaw = "acc"\n\n[roles]\nseed = 3\ncav = 0.0\n'
    edit(road, "zero.toml", text)
    proc = run_cli("zero.toml", "--out", "out", cwd=road)
    assert proc.returncode == 0, proc.stderr
    ours = trips(road / "out" / "mixed-road" / "trips.xml")
    plain = plain_sumo(road, *extra)
    assert len(plain) > 25 and {v[0] for v in plain.values()} == {"passenger", "truck"}
    assert ours == plain


def fcd_rows(path: Path) -> dict[tuple[int, str], tuple[str, float]]:
    """SUMO's FCD output: (time in ms, vehicle) -> (lane, speed as SUMO printed it)."""
    out = {}
    for _, el in ET.iterparse(path):
        if el.tag == "timestep":
            t = round(float(el.get("time")) * 1000)
            for veh in el.iter("vehicle"):
                out[(t, veh.get("id"))] = (veh.get("lane"), float(veh.get("speed")))
            el.clear()
    return out


def test_nothing_driven_rows_are_sumos_and_its_totals_do_not_depend_on_what_is_recorded(road: Path) -> None:
    """0 % CAVs, every type law = "sumo": trajectories.csv has one row per vehicle SUMO has in the network at each
    step and nothing else, with SUMO's lane and speed (plain `sumo -c --fcd-output` of the same files, to the
    6 decimals it prints), mode "sumo", no command, acceleration or headway, and the edge of its lane;
    record = "driven" writes only the header, and summary.json is the same but for ``record`` (and the
    ``source`` naming the --set)."""
    text = (road / "mixed-road.toml").read_text()
    text += '\n[[types]]\nvtype = "cav"\nrole = "CAV"\nlaw = "acc"\n\n[roles]\nseed = 3\ncav = 0.0\n'
    edit(road, "zero.toml", text)
    for out, extra in (("all", ()), ("driven", ("--set", "record=driven"))):
        proc = run_cli("zero.toml", "--out", out, *extra, cwd=road)
        assert proc.returncode == 0, proc.stderr
    every, driven = (road / out / "mixed-road" for out in ("all", "driven"))
    fcd = road / "plain-fcd.xml"
    subprocess.run([sumo_binary(False), "-c", str(road / "road.sumocfg"), "--fcd-output", str(fcd), "--precision",
                    "6", "--no-step-log", "true"], check=True, capture_output=True, timeout=1800)
    plain = fcd_rows(fcd)
    with open(every / "trajectories.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(plain) > 10_000
    for row in rows:   # our snapshot at t is the state FCD prints at t
        lane, speed = plain[(round(float(row["time"]) * 1000), row["id"])]
        assert (row["lane"], row["mode"], row["accel_cmd"], row["accel"], row["headway"]) == (lane, "sumo", "", "", "")
        assert row["edge"] == lane.rsplit("_", 1)[0] and abs(float(row["speed"]) - speed) <= 5e-7
    assert (driven / "trajectories.csv").read_text().count("\n") == 1
    a, b = (json.loads((d / "summary.json").read_text()) for d in (every, driven))
    assert a["settings"].pop("record") == "all" and b["settings"].pop("record") == "driven"
    a.pop("source"), b.pop("source")   # the scenario as given: b's with its --set
    assert a == b and sum(t["vehicles"] for t in a["types"].values()) > 25


def test_euler_and_ballistic_position_updates(road: Path) -> None:
    """The laws drive under either update: the speed is v_k+1 = v_k + a dt either way, and SUMO moves a
    driven vehicle by dt v_k+1 (Euler, the configuration's) or dt (v_k + v_k+1) / 2 (ballistic): checked on
    every driven vehicle's consecutive rows on one lane (positions from SUMO's odometer), to 1e-6 m."""
    for extra, update in (([], lambda v0, v1: v1), (['"--step-method.ballistic"', '"true"'],
                                                    lambda v0, v1: 0.5 * (v0 + v1))):
        text = (road / "mixed-road.toml").read_text().replace('law = "sumo"', 'law = "ovm"')
        if extra:
            text = text.replace('config = "road.sumocfg"', f'config = "road.sumocfg"\nargs = [{", ".join(extra)}]')
        sc = load_open(edit(road, "drive.toml", text), ["duration=40"])
        assert sc.sumo.ballistic == bool(extra)
        r = OpenLoop(sc).run(sumo_command(sc, None)).rows
        checked = 0
        for vid in np.unique(r["id"]):
            m = np.flatnonzero(r["id"] == vid)
            x, v, lane = r["position"][m], r["speed"][m], r["lane"][m]
            same = lane[1:] == lane[:-1]
            np.testing.assert_allclose((x[1:] - x[:-1])[same], 0.2 * update(v[:-1], v[1:])[same], rtol=0, atol=1e-6)
            checked += same.sum()
        assert checked > 1000


def test_no_warnings_false_runs_and_safety_is_counted_per_vtype(road: Path) -> None:
    """args = ["--no-warnings", "false"] runs (it crashed: SUMO quits on an option given twice). A lead that
    brakes at 9 m/s^2 makes SUMO's followers brake in an emergency: summary.json's sumo_safety has SUMO's totals
    (statistics output) and the split per vType, equal to the warnings in the run folder's sumo.log counted
    here by vehicle (each vehicle's vType from trajectories.csv); one line on stdout says so."""
    rou = (road / "road.rou.xml").read_text().replace(
        "</routes>", '    <vehicle id="lead" type="passenger" route="main" depart="20" departLane="0" '
                     'departSpeed="20"/>\n</routes>')
    edit(road, "road.rou.xml", rou)
    text = (road / "mixed-road.toml").read_text().replace(
        'config = "road.sumocfg"', 'config = "road.sumocfg"\nargs = ["--no-warnings", "false"]')
    text += '\n[[types]]\nids = ["lead"]\nrole = "lead"\n\n[lead]\naccel = [[0.0, 0.0], [10.0, -9.0]]\n'
    edit(road, "brake.toml", text)
    proc = run_cli("brake.toml", "--out", "out", "--set", "duration=40", cwd=road)
    assert proc.returncode in (0, 1), proc.stderr
    assert "Traceback" not in proc.stderr
    folder = road / "out" / "mixed-road"
    summary = json.loads((folder / "summary.json").read_text())
    safety = summary["sumo_safety"]
    stats = ET.parse(folder / "statistics.xml").getroot().find("safety")
    assert safety["emergency_braking"] == int(stats.get("emergencyBraking")) > 0
    assert safety["collisions"] == int(stats.get("collisions"))
    import csv
    with open(folder / "trajectories.csv") as handle:
        vtype_of = {row["id"]: row["vtype"] for row in csv.DictReader(handle)}
    counted: dict[str, int] = {}
    for line in (folder / "sumo.log").read_text().splitlines():
        m = re.search(r"Vehicle '([^']+)' performs emergency braking", line)
        if m:
            counted[vtype_of[m.group(1)]] = counted.get(vtype_of[m.group(1)], 0) + 1
    assert {vt: row["emergency_braking"] for vt, row in safety["by_type"].items()
            if row["emergency_braking"]} == counted
    assert sum(counted.values()) == safety["emergency_braking"]
    lines = [x for x in proc.stdout.splitlines() if "SUMO reported" in x]
    assert len(lines) == 1 and f"{safety['emergency_braking']} emergency braking" in lines[0]
    assert "sumo.log" in lines[0]


def test_a_distribution_drives_every_member_and_a_member_entry_wins(road: Path) -> None:
    """[[types]] vtype = "mix" (the vTypeDistribution) drives passengers and trucks, each with its own length
    (SUMO's vType's); an entry for the member "truck" takes the trucks back (law = "sumo")."""
    sc = load_open(road / "mixed-road.toml", ["mix.law=ovm", "duration=60"])
    assert sc.types[0].members == ("passenger", "truck")
    r = OpenLoop(sc).run(sumo_command(sc, None)).rows
    for vt in ("passenger", "truck"):
        assert set(r["mode"][r["vtype"] == vt]) == {"ovm"}
    text = (road / "mixed-road.toml").read_text().replace('law = "sumo"', 'law = "ovm"')
    text += '\n[[types]]\nvtype = "truck"\nrole = "HV"\nlaw = "sumo"\n'
    sc = load_open(edit(road, "member.toml", text), ["duration=60"])
    r = OpenLoop(sc).run(sumo_command(sc, None)).rows
    assert set(r["mode"][r["vtype"] == "truck"]) == {"sumo"}
    assert set(r["mode"][r["vtype"] == "passenger"]) == {"ovm"}


def test_a_vtype_no_vehicle_can_have_is_refused(road: Path) -> None:
    """A declared vType that no vehicle, trip or flow of the demand can get (nor a member of a distribution
    they use): refused, naming what the demand has."""
    rou = (road / "road.rou.xml").read_text().replace("<route ", '<vType id="bus" vClass="bus"/>\n    <route ')
    edit(road, "road.rou.xml", rou)
    text = (road / "mixed-road.toml").read_text().replace('vtype = "mix"', 'vtype = "bus"')
    with pytest.raises(ScenarioError, match=r"types\[bus\]\.vtype = 'bus': no vehicle of the demand can have this "
                                            r"vType .*passenger, truck"):
        load_open(edit(road, "bus.toml", text))
    with pytest.raises(ScenarioError, match=r"DEFAULT_VEHTYPE.*no vehicle of the demand"):
        load_open(edit(road, "default.toml", text.replace('vtype = "bus"', 'vtype = "DEFAULT_VEHTYPE"')))


def test_penetration_per_vtype_and_the_derived_cav_vtype(road: Path) -> None:
    """[roles] cav = { passenger = 0.5 }: only passengers become CAVs (trucks stay human); the CAV entry's
    vtype "cav" is declared nowhere, so it is derived: the passenger vType copied under the id "cav", coloured
    red (read back from SUMO before it closes)."""
    text = (road / "mixed-road.toml").read_text().replace('law = "sumo"', 'law = "ovm"')
    text += '\n[[types]]\nvtype = "cav"\nrole = "CAV"\nlaw = "acc"\n\n[roles]\nseed = 2\ncav = { passenger = 0.5 }\n'
    sc = load_open(edit(road, "pen.toml", text), ["duration=100"])
    assert dict(sc.derived_cav) == {"passenger": "cav"}
    api = Recording(ask=("cav", "passenger"))
    r = OpenLoop(sc, api=api).run(sumo_command(sc, None)).rows
    cav = r["role"] == "CAV"
    assert cav.any() and set(r["vtype"][cav]) == {"cav"} and set(r["mode"][cav]) == {"acc"}
    assert set(r["role"][r["vtype"] == "truck"]) == {"HV"}
    n_cav = np.unique(r["id"][cav]).size
    n_pass = np.unique(r["id"][(r["vtype"] == "passenger") | cav]).size
    assert 0.2 < n_cav / n_pass < 0.8          # a seeded draw of 0.5 per passenger, ~40 passengers
    assert api.vtypes["cav"]["length"] == api.vtypes["passenger"]["length"] == 5.0
    assert api.vtypes["cav"]["vclass"] == "passenger"
    assert api.vtypes["cav"]["colour"] == (255, 0, 0, 255)
    again = load_open(road / "pen.toml", ["duration=100", "roles.cav.truck=0.25"])
    assert dict(again.roles.per_vtype) == {"passenger": 0.5, "truck": 0.25}
    assert dict(again.derived_cav) == {"passenger": "cav.passenger", "truck": "cav.truck"}   # two converted vTypes
    with pytest.raises(ScenarioError, match=r"roles\.cav\.bus: not the vType of an HV/CHV"):
        load_open(edit(road, "pen2.toml", text.replace("passenger = 0.5", "bus = 0.5")))


def test_every_vehicle_is_recorded_unless_only_the_driven_are_asked(road: Path) -> None:
    """By default every vehicle in the network is a trajectory row (driven or not, with its vType; mode "sumo"
    for the undriven); record = "driven" keeps only the driven."""
    text = (road / "mixed-road.toml").read_text().replace('vtype = "mix"', 'vtype = "passenger"').replace(
        'law = "sumo"', 'law = "ovm"')
    sc = load_open(edit(road, "rec.toml", text), ["duration=60"])
    r = OpenLoop(sc).run(sumo_command(sc, None)).rows
    assert set(r["mode"][r["vtype"] == "truck"]) == {"sumo"} and set(r["mode"][r["vtype"] == "passenger"]) == {"ovm"}
    sc = load_open(road / "rec.toml", ["duration=60", "record=driven"])
    r2 = OpenLoop(sc).run(sumo_command(sc, None)).rows
    assert set(r2["vtype"]) == {"passenger"}
    assert r2["time"].size == (r["vtype"] == "passenger").sum()


def test_a_driven_vehicles_v_max_is_the_smaller_of_its_laws_and_its_lanes(road: Path) -> None:
    """One passenger on a free road: the OVM's V(h) and W saturate at v_max = min(law's 30, lane's, vType's
    40): on "in" (25 m/s) it settles at 25 m/s, never above (free road: v_ahead = v, so only alpha (v_max - v)
    drives it, monotonically), on "out" (33.33 m/s) at the law's 30; speed_limit = "law" ignores the lane."""
    edit(road, "one.rou.xml", '<routes><vType id="car" length="5" maxSpeed="40"/><route id="r" edges="in out"/>'
                              '<vehicle id="v" type="car" route="r" depart="0" departSpeed="10"/></routes>')
    toml = ('name = "one"\nduration = 80.0\n[sumo]\nnet = "road.net.xml"\nroutes = ["one.rou.xml"]\n'
            '[[types]]\nvtype = "car"\nrole = "HV"\nlaw = "ovm"\n')
    for limit, v_in in (("lane", 25.0), ("law", 30.0)):
        sc = load_open(edit(road, "one.toml", toml + f'speed_limit = "{limit}"\n'), ["step=0.2"])
        r = OpenLoop(sc).run(sumo_command(sc, None)).rows
        on_in = r["edge"] == "in"
        assert r["speed"][on_in].max() <= v_in + 1e-9
        if limit == "lane":
            assert r["speed"][on_in][-1] > 24.0      # 25 - 15 exp(-alpha t) after ~30 s on "in"
        else:
            assert r["speed"][on_in].max() > 27.0
        out = r["edge"] == "out"
        assert r["speed"][out].max() <= 30.0 + 1e-9 and r["speed"][out][-1] > 29.5
