"""The open-highway study, ``python -m sumo_vring.study`` (issue 11 section 3), with real SUMO but short runs
(140 s: the first vehicles pass the downstream detectors at 3500 m after about 117 s): the table's rows and
columns, the throughput against the detector file parsed here and against a run of the same point made here,
the summary against the table, the figures, identical tables for identical inputs (pool, in-process, resumed),
and an interrupted study that keeps its finished points and resumes."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
import xml.etree.ElementTree as ET
from concurrent.futures import Future
from pathlib import Path

import numpy as np
import pytest

from sumo_vring.study import CSV_NAME, RUNS, SUMMARY_NAME, Point, main, prepare, road_of, run_study, throughput
from sumo_vring.sweep import InlineExecutor

ROOT = Path(__file__).resolve().parents[1]
DURATION = 140
ARGS = ["highway-onramp", "--penetration", "0", "0.2", "--seeds", "2", "--set", f"duration={DURATION}",
        "--no-progress"]
FIGURES = ("timespace_p0.0.png", "timespace_p0.2.png", "travel_time.png", "energy_per_km.png", "tradeoff.png")


def _study(out: Path, *extra: str) -> subprocess.CompletedProcess:
    proc = subprocess.run([sys.executable, "-m", "sumo_vring.study", *ARGS, "--out", str(out), *extra],
                          cwd=ROOT, capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc


def _rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Path:
    """2 penetrations x 2 seeds on a 2-worker process pool."""
    out = tmp_path_factory.mktemp("study") / "out"
    _study(out, "--workers", "2")
    return out


def _driven(path: Path) -> list[dict[str, str]]:
    """The rows of the driven points (without the configuration as written)."""
    return [r for r in _rows(path) if r["setting"] != "as-written"]


def test_table_has_a_row_per_point_with_the_columns(study):
    everything = _rows(study / CSV_NAME)
    assert [(r["setting"], r["penetration"], r["seed"]) for r in everything[:2]] == [("as-written", "", "1"),
                                                                                      ("as-written", "", "2")]
    rows = everything[2:]
    assert [(r["penetration"], r["seed"]) for r in rows] == [("0.0", "1"), ("0.0", "2"), ("0.2", "1"), ("0.2", "2")]
    for col in ("status", "collisions", "teleports", "throughput_veh_h", "mean_travel_time_s", "speed_std",
                "energy_per_km", "vehicles", "arrived", "cav_share", "vehicles_human", "vehicles_cav",
                "arrived_human", "arrived_cav", "energy_per_km_human", "energy_per_km_cav"):
        assert col in rows[0], col
    for r in rows:
        assert r["status"] == "ok" and r["collisions"] == "0"
        assert int(r["vehicles_human"]) + int(r["vehicles_cav"]) == int(r["vehicles"]) > 100
        assert float(r["throughput_veh_h"]) > 0 and float(r["speed_std"]) >= 0
        # steady 30 m/s costs ~370 J/kg/km (eq. energy_consumption); stop-and-go adds, an order more would be a bug
        assert 300 < float(r["energy_per_km"]) < 800 and 60 < float(r["mean_travel_time_s"]) < DURATION
    zero, cav = rows[0], rows[2]
    assert zero["vehicles_cav"] == "0" and zero["cav_share"] == "0.0"      # 0 % works: no CAV at all
    assert 0.1 < float(cav["cav_share"]) < 0.3
    assert rows[2]["vehicles_cav"] != rows[3]["vehicles_cav"] or rows[2]["energy_per_km"] != rows[3]["energy_per_km"]
    # the demand is Poisson arrivals: SUMO's seed draws another realisation even without CAVs
    assert rows[0]["vehicles"] != rows[1]["vehicles"] and rows[0]["energy_per_km"] != rows[1]["energy_per_km"]


def _count(path: Path) -> float:
    """Vehicles per hour over the downstream loops down_0..2, from SUMO's detector XML (parsed here)."""
    n, begin, end = 0, math.inf, -math.inf
    for el in ET.parse(path).getroot().iter("interval"):
        if el.get("id").startswith("down_"):
            n += int(el.get("nVehContrib"))
            begin, end = min(begin, float(el.get("begin"))), max(end, float(el.get("end")))
    assert n > 0
    return n / (end - begin) * 3600.0


def test_throughput_is_the_downstream_detectors_count(study):
    for r in _rows(study / CSV_NAME):
        folder = study / RUNS / (f"p{r['penetration']}-s{r['seed']}" if r["penetration"] else
                                 f"as-written-s{r['seed']}")
        assert float(r["throughput_veh_h"]) == pytest.approx(_count(folder / "detectors.xml"), rel=1e-12)


def test_a_point_is_the_scenario_with_that_share_and_seed(study, tmp_path):
    """The point (0.2, seed 2) run here by hand: roles.cav, roles.seed and SUMO's --seed."""
    from sumo_vring.open.command import sumo_command
    from sumo_vring.open.loop import OpenLoop
    from sumo_vring.scenario.open import load_open
    sc = load_open("highway-onramp", [f"duration={DURATION}", "roles.cav=0.2", "roles.seed=2"])
    res = OpenLoop(sc, record=False).run(sumo_command(sc, tmp_path, extra=("--seed", "2")))
    row = _driven(study / CSV_NAME)[3]
    kept = study / RUNS / "p0.2-s2" / "detectors.xml"
    intervals = [[el.attrib for el in ET.parse(f).getroot().iter("interval")] for f in (tmp_path / "detectors.xml", kept)]
    assert intervals[0] == intervals[1] and len(intervals[0]) == 9 * 3     # (the header comment has the date)
    assert float(row["throughput_veh_h"]) == pytest.approx(_count(tmp_path / "detectors.xml"), rel=1e-12)
    assert int(row["vehicles_cav"]) == res.types["cav"].vehicles
    assert float(row["energy_per_km_cav"]) == pytest.approx(res.types["cav"].as_dict()["energy_per_km"], rel=1e-12)
    total = sum(s.energy for s in res.types.values()) / (sum(s.distance for s in res.types.values()) / 1000)
    assert float(row["energy_per_km"]) == pytest.approx(total, rel=1e-12)


#: Student t quantile t_{0.975, 1} (two-sided 95 %, one degree of freedom), from any t table
T_975_DF1 = 12.7062047


def test_summary_is_mean_std_and_95_interval_over_the_seeds(study):
    rows = _rows(study / CSV_NAME)
    summary = _rows(study / SUMMARY_NAME)
    assert [(s["setting"], s["penetration"]) for s in summary] == [("as-written", ""), ("", "0.0"), ("", "0.2")]
    for s in summary:
        mine = [r for r in rows if r["penetration"] == s["penetration"] and r["setting"] == s["setting"]]
        assert s["runs"] == s["ok_runs"] == "2"
        metrics = ("throughput_veh_h", "mean_travel_time_s", "stopped_vehicles", "travel_time_through_s")
        if s["setting"] != "as-written":
            metrics += ("energy_per_km", "speed_std")
        for m in metrics:
            if any(r[m] == "" for r in mine):           # e.g. no through trip finished in a run
                assert s[f"{m}_ci95"] == "" or len([r for r in mine if r[m] != ""]) > 1
                continue
            vals = [float(r[m]) for r in mine]
            assert float(s[f"{m}_mean"]) == pytest.approx(np.mean(vals), rel=1e-12)
            std = np.std(vals, ddof=1)
            assert float(s[f"{m}_std"]) == pytest.approx(std, rel=1e-9, abs=1e-12)
            # 95 % Student t interval over 2 seeds: t_{0.975, 1} std / sqrt(2)
            assert float(s[f"{m}_ci95"]) == pytest.approx(T_975_DF1 * std / math.sqrt(2), rel=1e-6, abs=1e-12)


def test_figures_are_written_and_runs_keep_only_aggregates(study):
    for name in FIGURES:
        assert (study / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    assert len(list((study / RUNS).iterdir())) == 6           # 2 x (as written, 0, 0.2)
    for folder in (study / RUNS).iterdir():
        assert sorted(p.name for p in folder.iterdir()) == ["aggregates.npz", "detectors.xml", "result.json"]
        assert sum(p.stat().st_size for p in folder.iterdir()) < 200_000        # no trajectories on disk
    with np.load(study / RUNS / "p0.2-s1" / "aggregates.npz") as z:
        assert z["speed_sum"].shape == z["count"].shape == (4, 80, 14)         # 4 lanes x 50 m x 10 s cells
        assert z["count"].sum() > 0 and z["travel_times"].size > 0
    assert not [p for p in study.rglob(".*")], "temporary files left"
    assert json.loads((study / "study.json").read_text())["scenario"] == "highway-onramp"


def test_same_inputs_give_the_same_table(study, tmp_path):
    _study(tmp_path / "inline", "--workers", "1")
    for name in (CSV_NAME, SUMMARY_NAME):
        assert (tmp_path / "inline" / name).read_bytes() == (study / name).read_bytes(), name
    before = (study / CSV_NAME).read_bytes()
    again = _study(study, "--workers", "2")                                  # resumed: nothing to run
    assert "(0 computed, 6 resumed, 0 not ok)" in again.stdout
    assert (study / CSV_NAME).read_bytes() == before


def test_road_of_the_shipped_highway():
    plan = prepare("highway-onramp", [0.1], 1, [f"duration={DURATION}"])
    road = plan.road
    assert road.edges == ("up", "acc", "down") and road.upstream == ("up",)
    assert road.tracks == (("up_2", "acc_3", "down_2"), ("up_1", "acc_2", "down_1"), ("up_0", "acc_1", "down_0"),
                           ("acc_0",))
    assert road.starts[0] == 0 and 2466 < road.starts[1] < 2475 and 2790 < road.starts[2] < 2810
    assert road.detectors == ("down_0", "down_1", "down_2") and road.detector_files == ("detectors.xml",)
    with pytest.raises(ValueError, match=r"--road up,down: no connection from edge 'up' to 'down'"):
        road_of(plan.scenarios[("", 0.1)], ["up", "down"])


def test_throughput_of_a_detector_file():
    text = ('<detector><interval begin="0.00" end="60.00" id="d_0" nVehContrib="10"/>'
            '<interval begin="0.00" end="60.00" id="d_1" nVehContrib="5"/>'
            '<interval begin="0.00" end="60.00" id="other" nVehContrib="99"/>'
            '<interval begin="60.00" end="90.00" id="d_0" nVehContrib="3"/></detector>')
    assert throughput([text], ["d_0", "d_1"]) == pytest.approx(18 * 3600 / 90)
    assert throughput([text], ["d_0", "d_1"], warmup=60) == pytest.approx(3 * 3600 / 30)
    assert math.isnan(throughput([text], ["d_0"], warmup=100))


class _StopAfter(InlineExecutor):
    """Runs ``n`` tasks, then Ctrl-C (as a KeyboardInterrupt from the next submit)."""

    def __init__(self, n: int):
        self.n = n

    def submit(self, fn, /, *args, **kwargs) -> Future:
        if self.n == 0:
            raise KeyboardInterrupt
        self.n -= 1
        return super().submit(fn, *args, **kwargs)


def test_an_interrupted_study_keeps_its_finished_points_and_resumes(tmp_path):
    plan = prepare("highway-onramp", [0, 0.5], 2, ["duration=20"])
    out = tmp_path / "out"
    with pytest.raises(KeyboardInterrupt):
        run_study(plan, out, executor=_StopAfter(3))
    assert sorted(p.name for p in (out / RUNS).iterdir()) == ["as-written-s1", "as-written-s2", "p0.0-s1"]
    assert len(_rows(out / CSV_NAME)) == 3 and not (out / "travel_time.png").exists()
    assert not [p for p in out.rglob(".*")], "temporary files left"
    res = run_study(plan, out, executor=InlineExecutor())
    assert res.computed == 3 and len(_rows(out / CSV_NAME)) == 6 and (out / "travel_time.png").exists()
    fresh = run_study(plan, tmp_path / "fresh", executor=InlineExecutor())
    assert fresh.computed == 6
    assert (tmp_path / "fresh" / CSV_NAME).read_bytes() == (out / CSV_NAME).read_bytes()


def test_interrupted_command_says_what_it_kept(tmp_path, monkeypatch, capsys):
    import sumo_vring.study.run as study_run
    monkeypatch.setattr(study_run, "InlineExecutor", lambda: _StopAfter(1))
    code = main(["highway-onramp", "--penetration", "0", "--seeds", "2", "--set", "duration=10", "--workers", "1",
                 "--no-progress", "--out", str(tmp_path / "o")])
    assert code == 130
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"sumo_vring.study: interrupted: 1 finished run kept in {tmp_path / 'o'}: re-run the same "
                   f"command to resume"]
    assert Point(None, 1).name == "as-written-s1" and (tmp_path / "o" / RUNS / "as-written-s1").is_dir()
    assert Point(0.0, 1).name == "p0.0-s1" and Point(0.1, 2, "g3").name == "g3-p0.1-s2"


def test_the_configuration_as_written_is_plain_sumo(study, tmp_path):
    """as-written-s1 against ``sumo -c`` of the shipped files run here (SUMO's own step, Krauss, seed 1, the
    study's end time): the same trips, arrivals and travel times (from SUMO's tripinfo output, parsed here)."""
    import shutil
    from sumo_vring.core.sumo_home import sumo_binary
    net = tmp_path / "net"                       # a copy: its detector file writes next to itself
    shutil.copytree(ROOT / "networks" / "highway-onramp", net)
    trips = tmp_path / "trips.xml"
    proc = subprocess.run([sumo_binary(False), "-c", str(net / "highway-onramp.sumocfg"), "--seed", "1", "--end",
                           str(float(DURATION)), "--tripinfo-output", str(trips),
                           "--tripinfo-output.write-unfinished", "true", "--tripinfo-output.write-undeparted", "true",
                           "--statistic-output", str(tmp_path / "stats.xml"), "--no-step-log", "true"],
                          capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, proc.stderr[-2000:]
    every = list(ET.parse(trips).getroot().iter("tripinfo"))
    infos = [t for t in every if float(t.get("depart")) >= 0]
    done = [float(t.get("duration")) for t in infos if float(t.get("arrival")) >= 0]
    row = _rows(study / CSV_NAME)[0]
    assert row["setting"] == "as-written" and row["seed"] == "1"
    assert int(row["vehicles"]) == len(infos) and int(row["arrived"]) == len(done) > 0
    assert float(row["mean_travel_time_s"]) == pytest.approx(np.mean(done), rel=1e-12)
    assert int(row["stopped_vehicles"]) == sum(1 for t in infos if int(t.get("waitingCount")) > 0)
    assert row["energy_per_km"] == "" and row["cav_share"] == "0.0"
    # the entry queue: SUMO's own statistics (vehicles loaded, not yet inserted) and mean departDelay
    waiting = ET.parse(tmp_path / "stats.xml").getroot().find("vehicles").get("waiting")
    assert int(row["not_inserted"]) == int(waiting)
    assert float(row["depart_delay_s"]) == pytest.approx(np.mean([float(t.get("departDelay")) for t in every]),
                                                         rel=1e-12)


def test_the_configuration_as_written_keeps_every_output_in_its_run_folder(tmp_path):
    """[sumo] args naming an output file elsewhere write it into the run's folder, as in the driven runs."""
    from sumo_vring.scenario.open import load_open
    from sumo_vring.study.point import as_written_command
    elsewhere = tmp_path / "elsewhere" / "fcd.xml"
    sc = load_open("highway-onramp", [f'sumo.args=["--fcd-output", "{elsewhere}", "--time-to-teleport", "300"]'])
    (tmp_path / "run").mkdir()
    cmd = as_written_command(sc, tmp_path / "run", 1, False)
    assert cmd[cmd.index("--fcd-output") + 1] == str(tmp_path / "run" / "fcd.xml")
    assert str(elsewhere) not in cmd and cmd[-2:] == ["--time-to-teleport", "300"]


def test_trip_columns_by_route_class():
    from sumo_vring.study.point import trip_columns
    road = prepare("highway-onramp", [0.1], 1, ["duration=20"]).road
    text = ('<tripinfos>'
            '<tripinfo id="a" departLane="up_0" arrivalLane="down_1" arrival="100" duration="90" timeLoss="10" '
            'waitingCount="0" routeLength="3500"><emissions fuel_abs="200000" CO2_abs="600000"/></tripinfo>'
            '<tripinfo id="b" departLane="up_2" arrivalLane="down_2" arrival="130" duration="110" timeLoss="30" '
            'waitingCount="2" routeLength="3500"><emissions fuel_abs="300000" CO2_abs="900000"/></tripinfo>'
            '<tripinfo id="c" departLane="ramp_0" arrivalLane="down_0" arrival="120" duration="60" timeLoss="5" '
            'waitingCount="1" routeLength="1000"><emissions fuel_abs="100000" CO2_abs="300000"/></tripinfo>'
            '<tripinfo id="d" departLane="up_1" arrivalLane="" arrival="-1" duration="-1" timeLoss="4" '
            'waitingCount="0" routeLength="2000" departDelay="3"><emissions fuel_abs="100000" CO2_abs="200000"/>'
            '</tripinfo>'
            # not inserted by the end (write-undeparted): waited 45 s so far, no distance, no stop
            '<tripinfo id="e" depart="-1" departLane="" arrivalLane="" arrival="-1" duration="0" timeLoss="0" '
            'waitingCount="0" routeLength="5.1" departDelay="45"><emissions fuel_abs="0" CO2_abs="0"/></tripinfo>'
            '</tripinfos>')
    c = trip_columns(text, road)
    assert (c["trips_through"], c["travel_time_through_s"], c["time_loss_through_s"]) == (2, 100.0, 20.0)
    assert (c["trips_onramp"], c["travel_time_onramp_s"], c["time_loss_onramp_s"]) == (1, 60.0, 5.0)
    assert (c["trips_offramp"], c["travel_time_offramp_s"]) == (0, None)
    assert c["stopped_vehicles"] == 2
    assert c["not_inserted"] == 1 and c["depart_delay_s"] == pytest.approx((3 + 45) / 5)
    # 700 g of fuel and 2000 g of CO2 over 10 km (every inserted trip, the unfinished one with its distance so far)
    assert c["fuel_g_per_km"] == pytest.approx(70.0) and c["co2_g_per_km"] == pytest.approx(200.0)


def test_leaving_times_from_records():
    from sumo_vring.study.point import leaving_throughput, leaving_times
    rows = {"time": np.array([0, 0, 1, 1, 2, 2, 3], dtype=float),
            "id": np.array(["a", "b", "a", "b", "b", "c", "c"]),
            "edge": np.array(["down", "up", "down", "down", "x", "down", "down"])}
    # a: last on down at 1, gone afterwards (arrived); b: down at 1, then on x (moved on); c: still there at 3
    assert leaving_times(rows, "down", 3.0) == [1.0, 1.0]
    assert leaving_throughput([1.0, 1.0], 3.0) == pytest.approx(2 * 3600 / 3)
    assert leaving_throughput([1.0, 2.5], 3.0, warmup=2.0) == pytest.approx(1 * 3600 / 1)


def test_a_network_without_detectors_finds_its_road_and_counts_vehicles_leaving(tmp_path):
    """The shipped highway's net and routes without its detector file: the road is found (the longest path of
    the widest, fastest edges) and the throughput is the vehicles leaving its last edge; every vehicle of the
    shipped demand ends its route there, so that is the arrivals per hour."""
    net = ROOT / "networks" / "highway-onramp"
    (tmp_path / "bare.toml").write_text(
        f'duration = 150.0\nstep = 0.1\n[sumo]\nnet = "{net / "highway-onramp.net.xml"}"\n'
        f'routes = "{net / "highway-onramp.rou.xml"}"\n'
        '[[types]]\nvtype = "human"\nrole = "HV"\nlaw = "ovm"\nsafety = "sumo"\n'
        '[[types]]\nvtype = "cav"\nrole = "CAV"\nlaw = "acc"\nsafety = "sumo"\n[roles]\ncav = 0.0\n')
    plan = prepare(tmp_path / "bare.toml", [0.0], 1)
    assert plan.road.edges == ("up", "acc", "down") and plan.road.detectors == ()
    assert plan.road.merges == ("acc",)
    out = tmp_path / "out"
    run_study(plan, out, executor=InlineExecutor())
    for r in _rows(out / CSV_NAME):
        assert int(r["arrived"]) > 0
        assert float(r["throughput_veh_h"]) == pytest.approx(int(r["arrived"]) * 3600 / 150.0, rel=0.01)
    assert json.loads((out / "study.json").read_text())["throughput"].startswith("vehicles leaving edge down")


def test_a_grid_over_the_cav_type_crosses_penetrations_and_runs_the_baseline_once(tmp_path):
    plan = prepare("highway-onramp", [0, 0.5], 1, ["duration=20"], grid=["cav.h_go=40,55", "cav.beta_b=0.1"])
    assert [a.key for a in plan.axes] == ["cav.h_go", "cav.beta_b"]
    assert [p.name for p in plan.points] == ["as-written-s1", "g0-p0.0-s1", "g0-p0.5-s1", "g1-p0.5-s1"]
    for tag, h_go in (("g0", 40), ("g1", 55)):
        law = plan.scenario_of(Point(0.5, 1, tag)).cav_type().law
        assert (law.policy.h_go, law.beta_b) == (h_go, 0.1)
    out = tmp_path / "out"
    run_study(plan, out, executor=InlineExecutor())
    rows = _rows(out / CSV_NAME)
    assert [(r["setting"], r["cav.h_go"], r["penetration"]) for r in rows] == [
        ("as-written", "", ""), ("g0", "40", "0.0"), ("g0", "40", "0.5"), ("g1", "55", "0.5")]
    assert sorted(p.name for p in out.glob("timespace_*.png")) == ["timespace_g0-p0.0.png", "timespace_g0-p0.5.png",
                                                                    "timespace_g1-p0.5.png"]
    assert (out / "tradeoff.png").read_bytes()[:4] == b"\x89PNG"
    assert json.loads((out / "study.json").read_text())["grid"] == {"cav.h_go": ["40", "55"], "cav.beta_b": ["0.1"]}


def test_vehicles_sumo_cannot_insert_are_counted_with_their_wait(tmp_path):
    """A one-lane road fed above its capacity (a vehicle every 0.5 s for 30 s: 60 due, 7200 veh/h): the
    vehicles still waiting to enter at the end are ``not_inserted`` = 60 - ``vehicles`` (inserted), both with
    OVM drivers and as written (SUMO's Krauss; its own statistics' ``waiting`` checked in a run made here), and
    ``depart_delay_s`` is the mean wait of all 60, larger than the inserted vehicles' own (they entered)."""
    from sumo_vring.core.sumo_home import sumo_binary
    (tmp_path / "r.rou.xml").write_text(
        '<routes><vType id="human" length="5" minGap="2.5" maxSpeed="30" accel="2.6" decel="4.5" sigma="0"/>'
        '<vType id="cav" length="5" minGap="2.5" maxSpeed="30" accel="2.6" decel="4.5" sigma="0"/>'
        '<flow id="f" type="human" begin="0" end="30" period="0.5" from="E0" to="E0" departSpeed="0"/></routes>')
    (tmp_path / "c.sumocfg").write_text(
        f'<configuration><input><net-file value="{ROOT / "networks" / "straight.net.xml"}"/>'
        '<route-files value="r.rou.xml"/></input></configuration>')
    (tmp_path / "q.toml").write_text(
        'duration = 60.0\nstep = 0.1\n[sumo]\nconfig = "c.sumocfg"\n'
        '[[types]]\nvtype = "human"\nrole = "HV"\nlaw = "ovm"\nsafety = "sumo"\n'
        '[[types]]\nvtype = "cav"\nrole = "CAV"\nlaw = "acc"\nsafety = "sumo"\n[roles]\ncav = 0.0\n')
    plan = prepare(tmp_path / "q.toml", [0.0], 1)
    out = tmp_path / "out"
    run_study(plan, out, executor=InlineExecutor())
    rows = _rows(out / CSV_NAME)
    assert [r["setting"] for r in rows] == ["as-written", ""]   # as written, then the 0 % point
    for r in rows:
        assert 0 < int(r["not_inserted"]) == 60 - int(r["vehicles"])
        assert float(r["depart_delay_s"]) > 0
    stats = tmp_path / "stats.xml"
    proc = subprocess.run([sumo_binary(False), "-c", str(tmp_path / "c.sumocfg"), "--seed", "1", "--end", "60",
                           "--statistic-output", str(stats), "--no-step-log", "true"],
                          capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert int(rows[0]["not_inserted"]) == int(ET.parse(stats).getroot().find("vehicles").get("waiting"))
