"""Replay (issue 5, part 4) in SUMO on recordings the tests synthesise.

* A replayed lead follows the recording linearly interpolated to the steps: SUMO's speeds equal
  np.interp of the CSV to 1e-9 m/s (setSpeed/getSpeed round trip); from a position recording the speeds are
  the central differences of the interpolated positions, and the distance driven matches the recording
  within 0.05 m over 40 s.
* Open loop against what really happened: the CHV of a closed-loop ATC run, recorded at every step and
  replayed, reproduces that run (1e-9 m); replaying a different CHV trace, the CAV's commands equal ATC
  evaluated on the replayed speeds (1e-12 m/s^2).
"""
import numpy as np
import pytest

from sumo_vring.engines.single import simulate
from sumo_vring.model.replay import load_recording, write_recording
from sumo_vring.scenario import Scenario, ScenarioError, load_scenario, read_raw


def _with_replay(preset: str, vehicle: str, path, duration: float, base_dir=None) -> Scenario:
    raw, _ = read_raw(preset)
    raw["duration"] = duration
    next(e for e in raw["vehicles"] if e["id"] == vehicle)["replay"] = str(path)
    return Scenario.from_dict(raw, base_dir=base_dir)


def test_lead_replays_a_speed_recording(tmp_path):
    t = np.arange(0.0, 40.2, 0.1)                       # 10 Hz, coarser than the 100 Hz controller
    v = 20.0 + 3.0 * np.sin(0.2 * t) - 0.05 * t
    write_recording(tmp_path / "lead.csv", t + 100.0, v)   # any time origin: shifted to 0
    sc = _with_replay("fig1c", "lead", "lead.csv", 40.0, base_dir=tmp_path)   # relative to the scenario
    r = simulate(sc)
    assert r.status == "ok"
    np.testing.assert_allclose(r.speed[:, 0], np.interp(r.time, t - t[0], v), rtol=0, atol=1e-9)
    assert r.speed[0, 0] == pytest.approx(20.0, abs=1e-12)


def test_lead_replays_a_position_recording(tmp_path):
    t = np.arange(0.0, 40.2, 0.1)
    x = 1000.0 + 20.0 * t - 15.0 * (1.0 - np.cos(0.3 * t))   # speed 20 - 4.5 sin(0.3 t) m/s
    write_recording(tmp_path / "lead.csv", t, x, column="position")
    r = simulate(_with_replay("fig1c", "lead", tmp_path / "lead.csv", 40.0))
    assert r.status == "ok"
    driven = r.position[:, 0] - r.position[0, 0]
    np.testing.assert_allclose(driven, np.interp(r.time, t, x) - x[0], rtol=0, atol=0.05)
    np.testing.assert_allclose(r.speed[:, 0], 20.0 - 4.5 * np.sin(0.3 * r.time), rtol=0, atol=0.02)


def test_open_loop_replay_of_the_vehicle_behind_a_cav(tmp_path):
    closed = simulate(load_scenario("fig1c", ["duration=30"]))
    t = closed.time
    write_recording(tmp_path / "chv.csv", np.append(t, t[-1] + 0.01), np.append(closed.speed[:, -1], closed.speed[-1, -1]))
    replayed = simulate(_with_replay("fig1c", "chv", tmp_path / "chv.csv", 30.0))
    assert replayed.status == "ok"
    np.testing.assert_allclose(replayed.position, closed.position, rtol=0, atol=1e-9)

    # against another trace of the CHV (the ACC run's), the CAV runs ATC on the replayed speeds
    acc_run = simulate(load_scenario("fig1c", ["duration=30", "cav.beta_b=0.0"]))
    write_recording(tmp_path / "chv_acc.csv", np.append(t, t[-1] + 0.01),
                    np.append(acc_run.speed[:, -1], acc_run.speed[-1, -1]))
    sc = _with_replay("fig1c", "chv", tmp_path / "chv_acc.csv", 30.0)
    r = simulate(sc)
    assert r.status == "ok"
    np.testing.assert_allclose(r.speed[:, -1], acc_run.speed[:, -1], rtol=0, atol=1e-9)
    law = sc.vehicles[1].law
    np.testing.assert_allclose(r.accel_cmd[:, 1],
                               law.accel(r.headway[:, 1], r.speed[:, 1], (r.speed[:, 0],), (r.speed[:, -1],)),
                               rtol=0, atol=1e-12)
    assert np.max(np.abs(r.speed[:, 1] - closed.speed[:, 1])) > 1e-3   # the CAV did respond to the replay


def test_replay_demo_preset_ships_its_recording():
    sc = load_scenario("replay-demo", ["duration=20"])
    rec = sc.vehicles[0].replay
    assert rec is not None and rec.file.endswith("replay-demo-lead.csv") and rec.duration >= 120.0
    r = simulate(sc)
    assert r.status == "ok"
    np.testing.assert_allclose(r.speed[:, 0], rec.speeds_at(r.time), rtol=0, atol=1e-9)


@pytest.mark.parametrize("text, message", [
    ("time,velocity\n0,20\n1,20\n", r"bad.csv': missing columns: the header time,velocity must name 'time' and"),
    ("time,speed\n0,20\n1,20\n1,21\n", r"bad.csv': line 4: time 1 s after 1 s: time must be strictly increasing"),
    ("time,speed\n0,20\n1,nan\n2,20\n", r"bad.csv': line 3: speed = nan: must be finite"),
    ("time,speed\n0,20\n1,-1\n", r"bad.csv': line 3: speed = -1: must be >= 0 m/s"),
    ("time,speed\n0,20\n1,abc\n", r"bad.csv': line 3: 'time' and 'speed' must be numbers"),
    ("time,speed\n0,20\n", r"bad.csv': needs at least 2 data rows"),
    ("time,speed\n0,20\n10,20\n", r"vehicles\[lead\].replay = '.*bad.csv': covers 10 s: must reach duration"),
])
def test_bad_recording_is_one_clear_line(tmp_path, text, message):
    (tmp_path / "bad.csv").write_text(text)
    with pytest.raises(ScenarioError, match=message):
        _with_replay("fig1c", "lead", tmp_path / "bad.csv", 30.0)


def test_missing_recording_file(tmp_path):
    with pytest.raises(ScenarioError, match=r"vehicles\[chv\].replay = '.*nowhere.csv': file does not exist"):
        _with_replay("fig1c", "chv", tmp_path / "nowhere.csv", 30.0)
    with pytest.raises(ScenarioError, match=r"must be the path of a CSV recording"):
        load_scenario("fig1c", ["chv.replay=3"])


def test_load_recording_reads_comments_and_extra_columns(tmp_path):
    (tmp_path / "r.csv").write_text("# a comment\nTime,Accel,Speed\n0,0,10\n0.5,0,11\n1,0,12\n")
    rec = load_recording(tmp_path / "r.csv")
    assert rec.column == "speed"
    np.testing.assert_allclose(rec.speeds_at([0.25, 1.0]), [10.5, 12.0], rtol=0, atol=1e-15)
