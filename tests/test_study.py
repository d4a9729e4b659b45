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
FIGURES = ("timespace_p0.0.png", "timespace_p0.2.png", "travel_time.png", "energy_per_km.png")


def _study(out: Path, *extra: str) -> subprocess.CompletedProcess:
    proc = subprocess.run([sys.executable, "-m", "sumo_vring.study", *ARGS, "--out", str(out), *extra],
                          cwd=ROOT, capture_output=True, text=True, timeout=300)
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


def test_table_has_a_row_per_point_with_the_columns(study):
    rows = _rows(study / CSV_NAME)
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
        folder = study / RUNS / f"p{r['penetration']}-s{r['seed']}"
        assert float(r["throughput_veh_h"]) == pytest.approx(_count(folder / "detectors.xml"), rel=1e-12)


def test_a_point_is_the_scenario_with_that_share_and_seed(study, tmp_path):
    """The point (0.2, seed 2) run here by hand: roles.cav, roles.seed and SUMO's --seed."""
    from sumo_vring.open.command import sumo_command
    from sumo_vring.open.loop import OpenLoop
    from sumo_vring.open.scenario import load_open
    sc = load_open("highway-onramp", [f"duration={DURATION}", "roles.cav=0.2", "roles.seed=2"])
    res = OpenLoop(sc, record=False).run(sumo_command(sc, tmp_path, extra=("--seed", "2")))
    row = _rows(study / CSV_NAME)[3]
    kept = study / RUNS / "p0.2-s2" / "detectors.xml"
    intervals = [[el.attrib for el in ET.parse(f).getroot().iter("interval")] for f in (tmp_path / "detectors.xml", kept)]
    assert intervals[0] == intervals[1] and len(intervals[0]) == 9 * 3     # (the header comment has the date)
    assert float(row["throughput_veh_h"]) == pytest.approx(_count(tmp_path / "detectors.xml"), rel=1e-12)
    assert int(row["vehicles_cav"]) == res.types["cav"].vehicles
    assert float(row["energy_per_km_cav"]) == pytest.approx(res.types["cav"].as_dict()["energy_per_km"], rel=1e-12)
    total = sum(s.energy for s in res.types.values()) / (sum(s.distance for s in res.types.values()) / 1000)
    assert float(row["energy_per_km"]) == pytest.approx(total, rel=1e-12)


def test_summary_is_mean_and_std_over_the_seeds(study):
    rows = _rows(study / CSV_NAME)
    summary = _rows(study / SUMMARY_NAME)
    assert [s["penetration"] for s in summary] == ["0.0", "0.2"]
    for s in summary:
        mine = [r for r in rows if r["penetration"] == s["penetration"]]
        assert s["runs"] == s["ok_runs"] == "2"
        for m in ("energy_per_km", "throughput_veh_h", "speed_std", "mean_travel_time_s"):
            vals = [float(r[m]) for r in mine]
            assert float(s[f"{m}_mean"]) == pytest.approx(np.mean(vals), rel=1e-12)
            assert float(s[f"{m}_std"]) == pytest.approx(np.std(vals, ddof=1), rel=1e-9, abs=1e-12)


def test_figures_are_written_and_runs_keep_only_aggregates(study):
    for name in FIGURES:
        assert (study / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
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
    assert "(0 computed, 4 resumed, 0 not ok)" in again.stdout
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
        road_of(plan.scenarios[0.1], ["up", "down"])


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
    assert sorted(p.name for p in (out / RUNS).iterdir()) == ["p0.0-s1", "p0.0-s2", "p0.5-s1"]
    assert len(_rows(out / CSV_NAME)) == 3 and not (out / "travel_time.png").exists()
    assert not [p for p in out.rglob(".*")], "temporary files left"
    res = run_study(plan, out, executor=InlineExecutor())
    assert res.computed == 1 and len(_rows(out / CSV_NAME)) == 4 and (out / "travel_time.png").exists()
    fresh = run_study(plan, tmp_path / "fresh", executor=InlineExecutor())
    assert fresh.computed == 4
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
    assert Point(0.0, 1).name == "p0.0-s1" and (tmp_path / "o" / RUNS / "p0.0-s1").is_dir()
