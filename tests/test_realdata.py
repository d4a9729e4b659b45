"""Real measured data as first-class input (issue 9), on synthetic recordings made by our own model.

References, and where each comes from:

* the virtual ring: three vehicles on a straight road, the first keeping its headway to the last as if it
  were ``offset`` ahead, are the same three vehicles on a physical ring of lap = offset (the chain's
  equations are identical), so SUMO must give the same relative positions to 1e-6 m over 120 s;
* power limit, road resistance and acceleration feedback: an independent numpy integration of
  v' = min(sat(u(t - sigma)), P / v) - a_r - c_r v^2 with u = ACC + gamma a_1, written out here; SUMO, the
  array and the batch engine must follow it to 1e-6 m (SUMO follows eq. (dyn) to ~1e-12 m);
* the delay-line histories and ``until``: the realised acceleration of the first steps is, by definition,
  sat of 0, of u(0), or of the recorded acceleration (np.gradient of the file, interpolated), exactly;
* identify: a recording of our model with known parameters, degraded like field data (10 Hz, drop-outs
  of 0.2-0.7 s, speed noise 0.05 m/s, position noise 0.2 m); the estimates must lie within 3 of their
  stated standard errors (measured over seeds 0-9: 38 of 40 within 2, the largest 2.8);
* compare: every number equals the same formula computed here with numpy from the CSV files.
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from sumo_vring import compare
from sumo_vring.engines import batch as be
from sumo_vring.io.export import write_trajectories
from sumo_vring.identify import identify
from sumo_vring.engines.single import simulate
from sumo_vring.engines.prepare import prepare_run
from sumo_vring.model.replay import load_recording, write_table
from sumo_vring.scenario import Scenario, ScenarioError, load_scenario
from sumo_vring.synthetic import Degradation, degrade

ROOT = Path(__file__).resolve().parents[1]
FIELDS = ("position", "speed", "accel_cmd", "accel", "headway", "energy")


# ----------------------------------------------------------------------------------------------------------
# 4. the virtual ring
def _three(virtual_offset: float | None) -> list[dict]:
    cav = {"id": "v1", "role": "CAV", "law": "ccc", "alpha": 0.5, "betas": [0.4, 0.2], "gamma": 0.2}
    if virtual_offset is not None:
        cav["headway_to"] = {"vehicle": "v3", "offset": virtual_offset}
        cav["speeds_from"] = ["v3", "v2"]
    return [cav, {"id": "v2", "role": "HV"}, {"id": "v3", "role": "HV", "tau": 0.7}]


def test_virtual_ring_on_a_straight_road_equals_the_physical_ring_in_sumo():
    common = {"duration": 120.0, "perturbation": {"vehicle": "v2", "speed": -2.0}}
    ring = Scenario.from_dict({"name": "ring", "network": {"kind": "ring", "length": 120.0}, **common,
                               "vehicles": _three(None)})
    prepared = prepare_run(ring)
    lap = prepared.road.length                 # the lap SUMO really drives (edges + junction lanes)
    virtual = Scenario.from_dict({"name": "virtual", "v_star": prepared.v_star, **common,
                                  "vehicles": _three(lap)})
    assert not virtual.vehicles[0].is_lead and not virtual.network.is_ring
    a = simulate(ring, "sumo", prepared=prepared)
    b = simulate(virtual, "sumo")
    assert a.status == b.status == "ok"
    assert np.ptp(a.speed[:, 1]) > 2.0                      # the perturbation travels round the ring
    rel = lambda r: r.position - r.position[:, :1]           # the two roads have different origins
    assert_allclose(rel(b), rel(a), rtol=0, atol=1e-6)
    assert_allclose(b.speed, a.speed, rtol=0, atol=1e-9)
    assert_allclose(b.headway, a.headway, rtol=0, atol=1e-6)
    # the same virtual ring on the numpy engines (the batch engine runs it one by one: same loop)
    c = simulate(virtual, "array")
    assert_allclose(c.position, b.position, rtol=0, atol=1e-6)
    d = be.simulate(virtual)
    for f in FIELDS:
        assert_array_equal(getattr(d, f), getattr(c, f), err_msg=f)


def test_a_straight_road_without_a_lead_needs_a_virtual_headway():
    with pytest.raises(ScenarioError, match=r"exactly one role = 'lead'.*headway_to"):
        Scenario.from_dict({"name": "x", "vehicles": _three(None)})
    with pytest.raises(ScenarioError, match=r"headway_to: the headway .* must be > 0"):
        Scenario.from_dict({"name": "x", "vehicles": _three(20.0)})


# ----------------------------------------------------------------------------------------------------------
# 1. initial states
def test_initial_states_are_placed_as_given_and_run_in_sumo():
    raw = {"name": "init", "duration": 20.0, "vehicles": [
        {"id": "lead", "role": "lead", "initial": {"speed": 18.0}},
        {"id": "cav", "role": "CAV", "law": "atc", "connected": ["chv"], "h_go": 58.0,
         "initial": {"speed": 24.0, "headway": 155.0}},          # far behind its equilibrium headway
        {"id": "hv", "role": "HV", "initial": {"speed": 12.3, "headway": 30.2}},
        {"id": "chv", "role": "CHV"}]}
    sc = Scenario.from_dict(raw)
    a, b = simulate(sc, "sumo"), simulate(sc, "array")
    assert a.status == "ok"
    assert_allclose(a.headway[0, 1:3], [155.0, 30.2], rtol=0, atol=1e-9)
    assert_allclose(a.speed[0], [18.0, 24.0, 12.3, 20.0], rtol=0, atol=1e-12)
    assert a.headway[0, 3] == pytest.approx(sc.vehicles[3].law.equilibrium_headway(20.0), abs=1e-9)
    assert a.position[0].min() == pytest.approx(10.0, abs=1e-9)   # the rearmost rear bumper at 10 m
    assert_allclose(a.position, b.position, rtol=0, atol=1e-6)
    # positions: the recordings' coordinates, shifted as a whole onto the road
    raw["vehicles"][1]["initial"] = {"speed": 24.0, "position": -41.0}
    raw["vehicles"][0]["initial"] = {"speed": 18.0, "position": 0.0}
    s0 = prepare_run(Scenario.from_dict(raw)).s0
    assert s0[0] - s0[1] == pytest.approx(41.0, abs=1e-12)


def test_history_zero_hold_and_recording(tmp_path):
    t = np.arange(0.0, 20.0, 0.1)
    v = 15.0 + 2.0 * np.sin(0.5 * t)
    write_table(tmp_path / "rec.csv", {"time": t, "speed": v, "position": 100.0 + np.cumsum(v) * 0.1})
    base = {"name": "hist", "duration": 5.0, "vehicles": [
        {"id": "lead", "role": "lead"}, {"id": "av", "role": "AV", "law": "acc", "sigma": 0.55}]}
    d = 55                                          # sigma / dt, a whole number of steps
    runs = {}
    for history in ("zero", "hold"):
        base["vehicles"][1].update(initial={"speed": 15.0, "headway": 25.0}, history=history)
        runs[history] = simulate(Scenario.from_dict(base), "array")
    assert_array_equal(runs["zero"].accel[:d, 1], 0.0)
    u0 = runs["hold"].accel_cmd[0, 1]       # 0.4 (V(25) - 15) + 0.5 (20 - 15) = 1.3 m/s^2
    assert u0 == pytest.approx(1.3, abs=1e-12)
    assert_array_equal(runs["hold"].accel[:d, 1], u0)
    assert_allclose(runs["hold"].accel[d:, 1], np.clip(runs["hold"].accel_cmd[:-d, 1], -7.0, 3.0), rtol=0, atol=0)
    # recorded history: the vehicle starts from its recording 2 s in, its law from t = 0 (until = 0)
    base["vehicles"][1] = {"id": "av", "role": "AV", "law": "acc", "sigma": 0.55, "initial": "recording",
                           "history": "recording", "replay": {"file": "rec.csv", "start": 2.0, "until": 0.0}}
    r = simulate(Scenario.from_dict(base, base_dir=tmp_path), "array")
    tr = t - 2.0                                        # the run's clock
    # u(t_j) = a_rec(t_j + sigma) on [-sigma, 0): over [0, sigma) the vehicle does what it recorded then
    a_rec = np.interp(np.arange(0, d) * 0.01, tr, np.gradient(v, tr, edge_order=2))
    assert_allclose(r.accel[:d, 1], a_rec, rtol=0, atol=1e-12)
    assert r.speed[0, 1] == pytest.approx(np.interp(2.0, t, v), abs=1e-12)


def test_a_recorded_history_must_cover_the_delay(tmp_path):
    write_table(tmp_path / "rec.csv", {"time": [0.0, 10.0], "speed": [15.0, 15.0], "position": [0.0, 150.0]})
    raw = {"name": "h", "duration": 5.0, "vehicles": [{"id": "lead", "role": "lead"}, {
        "id": "av", "role": "AV", "history": "recording", "replay": {"file": "rec.csv", "until": 0.0}}]}
    # "recording" with a whole-step delay (0.6 s = 60 steps) reads a_rec on [0, 0.59] s: no data before t = 0
    Scenario.from_dict(raw, base_dir=tmp_path)
    # a delay between steps (0.605 s) also reads the slot t = -0.61 s at weight 0.5: a_rec(-0.005 s)
    raw["vehicles"][1]["sigma"] = 0.605
    with pytest.raises(ScenarioError, match=r"vehicles\[av\]\.history = 'recording'.*from t = -0\.005 s "
                                            r"\(0\.005 s before replay\.start"):
        Scenario.from_dict(raw, base_dir=tmp_path)
    # "law" needs the states of the vehicle and of those it reads on [-0.61, -0.01] s (slots -61..-1)
    raw["vehicles"][1]["history"] = "law"
    with pytest.raises(ScenarioError, match=r"vehicles\[av\]\.history = 'law'.*'lead' has no replay"):
        Scenario.from_dict(raw, base_dir=tmp_path)
    raw["vehicles"][0]["replay"] = "rec.csv"
    with pytest.raises(ScenarioError, match=r"history = 'law': needs 0\.61 s of 'av''s recording before"):
        Scenario.from_dict(raw, base_dir=tmp_path)


# ----------------------------------------------------------------------------------------------------------
# 2. replay tables
def test_replay_table_maps_columns_cuts_a_window_and_hands_over_at_until(tmp_path):
    t = np.arange(0.0, 80.0, 0.1) + 3600.0
    lead = 20.0 + 3.0 * np.sin(0.2 * (t - 3600.0))
    own = 19.0 + 2.0 * np.cos(0.3 * (t - 3600.0))
    write_table(tmp_path / "field.csv", {"Clock_s": t, "LeadV": lead, "OwnV": own})
    start, until, d = 3645.0, 3.0, 60
    raw = {"name": "w", "duration": 20.0, "vehicles": [
        {"id": "lead", "role": "lead",
         "replay": {"file": "field.csv", "time": "clock_s", "speed": "LeadV", "start": start, "end": 3665.0}},
        {"id": "av", "role": "AV", "law": "acc", "sigma": 0.6, "history": "recording",
         "replay": {"file": "field.csv", "time": "Clock_s", "speed": "OwnV", "start": start, "until": until}}]}
    sc = Scenario.from_dict(raw, base_dir=tmp_path)
    a, b = simulate(sc, "array"), simulate(sc, "sumo")
    assert a.status == b.status == "ok"
    assert_allclose(b.position, a.position, rtol=0, atol=1e-6)
    k = np.arange(a.time.size)
    assert_allclose(a.speed[:, 0], np.interp(a.time + start, t, lead), rtol=0, atol=1e-9)   # the window's clock
    replayed = k <= 300                                 # v_k = v_rec(t_k) up to t = until
    assert_allclose(a.speed[replayed, 1], np.interp(a.time[replayed] + start, t, own), rtol=0, atol=1e-9)
    # from until on the law drives; over the next sigma its delay line holds what the replayed steps pushed,
    # u(t_k) = a_rec(t_k + sigma): it goes on as recorded for one delay, a(t) = a_rec(t) on [until, until + sigma)
    tr = t - start
    a_rec = np.interp(a.time, tr, np.gradient(own, tr, edge_order=2))
    assert_allclose(a.accel[300:300 + d, 1], np.clip(a_rec[300:300 + d], -7.0, 3.0), rtol=0, atol=1e-12)
    assert_allclose(a.accel[300 + d:, 1], np.clip(a.accel_cmd[300:-d, 1], -7.0, 3.0), rtol=0, atol=0)
    # the mode column: prescribed on the replayed rows (t < until), the law's name from then on
    path = write_trajectories(b, tmp_path / "trajectories.csv")
    with open(path, newline="") as f:
        modes = [r["mode"] for r in csv.DictReader(f) if r["id"] == "av"]
    assert modes == ["prescribed"] * 30 * 10 + ["acc"] * (a.time.size - 300)
    # end cuts the file: a run longer than end - start is refused, not extrapolated
    raw["duration"] = 25.0
    with pytest.raises(ScenarioError, match=r"vehicles\[lead\]\.replay = .*covers 20 s: must reach duration = 25 s"):
        Scenario.from_dict(raw, base_dir=tmp_path)


def test_nested_set_keys_reach_replay_initial_and_headway_to(tmp_path):
    sc = load_scenario("realdata-demo", ["cav.replay.until=5.0", "cav.power_limit=12", "lead.replay.start=3606"])
    assert sc.vehicles[1].replay.until == 5.0 and sc.vehicles[1].body.power_limit == 12.0
    assert sc.vehicles[0].replay.start == 3606.0
    with pytest.raises(ScenarioError, match=r"vehicles\[cav\]\.replay: unknown key 'stop'"):
        load_scenario("realdata-demo", ["cav.replay.stop=5.0"])


# ----------------------------------------------------------------------------------------------------------
# 3. dynamics closer to real cars
LEAD = ((0.0, -1.0), (10.0, 0.5), (30.0, 0.0))


def _independent(s0, v0, p, K, dt=0.01):
    """lead + ACC vehicle: v' = min(sat(u(t - sigma)), P / v) - a_r - c_r v^2, u = ACC + gamma a_lead."""
    d = int(round(p["sigma"] / dt))
    s, v = np.array(s0, float), np.array(v0, float)
    u = np.zeros(K + 1)
    out = np.zeros((K + 1, 2))
    for k in range(K + 1):
        out[k] = s
        t = k * dt
        a_lead = -1.0 if t < 10.0 - 1e-11 else (0.5 if t < 30.0 - 1e-11 else 0.0)
        uk = u[k - d] if k >= d else 0.0
        a = min(max(-7.0, uk), 3.0)
        a = min(a, p["power_limit"] / v[1]) - (0.0981 + 0.0003 * v[1] ** 2)
        acc = np.array([a_lead, a])
        v_next = np.maximum(v + acc * dt, 0.0)
        acc = np.where(v + acc * dt < 0.0, -v / dt, acc)
        h = s[0] - s[1] - 5.0
        V = 30.0 * min(max((h - 5.0) / 50.0, 0.0), 1.0)
        u[k] = p["alpha"] * (V - v[1]) + p["beta"] * (min(v[0], 30.0) - v[1]) + p["gamma"] * acc[0]
        s = s + 0.5 * dt * (v + v_next)
        v = v_next
    return out


def test_power_limit_resistance_and_acceleration_feedback_equal_an_independent_integration():
    p = {"alpha": 0.4, "beta": 0.5, "sigma": 0.3, "gamma": 0.25, "power_limit": 9.0}
    sc = Scenario.from_dict({"name": "dyn", "duration": 40.0, "lead": {"accel": [list(x) for x in LEAD]},
                             "vehicles": [{"id": "lead", "role": "lead"},
                                          {"id": "av", "role": "AV", "law": "acc", "resistance": True, **p}]})
    run = prepare_run(sc)
    ref = _independent(run.s0, run.v0, p, sc.n_steps)
    got = {e: simulate(sc, e) for e in ("sumo", "array")}
    got["batch"] = be.simulate(sc)
    for engine, r in got.items():
        assert r.status == "ok"
        assert_allclose(r.position, ref, rtol=0, atol=1e-6, err_msg=engine)
    r = got["array"]
    cap = 9.0 / r.speed[:, 1] - 0.0981 - 0.0003 * r.speed[:, 1] ** 2
    assert np.mean(np.isclose(r.accel[:, 1], cap, rtol=0, atol=1e-12)) > 0.2   # the power limit binds
    assert np.all(r.accel[:, 1] <= cap + 1e-12)


def test_the_batch_engine_vectorises_power_limits_gains_and_histories():
    def one(power, gamma, hold):
        av = {"id": "av", "role": "AV", "law": "acc", "power_limit": power, "gamma": gamma, "resistance": True}
        if hold:
            av.update(initial={"speed": 17.0}, history="hold")
        return Scenario.from_dict({"name": "b", "duration": 30.0, "vehicles": [
            {"id": "lead", "role": "lead"}, av, {"id": "hv", "role": "HV", "power_limit": 2 * power}]})
    scs = [one(6.0, 0.0, False), one(9.0, 0.3, True), one(15.0, 0.1, False)]
    assert len(be.plan_batches(scs)) == 1 and not any(be.unsupported(sc) for sc in scs)
    together = be.simulate_batch(scs, record=True)
    for i, sc in enumerate(scs):
        alone = simulate(sc, "array")
        for f in FIELDS:
            assert_array_equal(getattr(together.run(i), f), getattr(alone, f), err_msg=f"run {i}: {f}")


# ----------------------------------------------------------------------------------------------------------
# collisions
def test_collisions_report_goes_on_and_replayed_overlaps_never_stop(tmp_path):
    raw = {"name": "crash", "duration": 20.0, "lead": {"accel": [[0.0, -6.0], [3.0, 0.0]]}, "vehicles": [
        {"id": "lead", "role": "lead"}, {"id": "hv", "role": "HV", "tau": 1.5, "alpha": 0.05, "beta": 0.2}]}
    stop = simulate(Scenario.from_dict(raw), "array")
    assert stop.status == "collision" and stop.time.size < 2001
    raw["collisions"] = "report"
    report = simulate(Scenario.from_dict(raw), "sumo")
    assert report.status == "collision" and report.time.size == 2001
    first, again = stop.collisions[0], report.collisions[0]      # the first one is the same
    assert (first["time"], first["vehicle"], first["leader"]) == (again["time"], again["vehicle"], again["leader"])
    assert again["headway"] == pytest.approx(first["headway"], abs=1e-9)
    onsets = np.flatnonzero((report.headway[1:, 1] <= 0) & (report.headway[:-1, 1] > 0)) + 1
    assert [c["time"] for c in report.collisions] == [round(k * 0.01, 10) for k in onsets]
    # two replayed vehicles that overlap in their recordings: no collision
    t = np.arange(0.0, 12.0, 0.1)
    write_table(tmp_path / "a.csv", {"time": t, "speed": np.full(t.size, 15.0)})
    write_table(tmp_path / "b.csv", {"time": t, "speed": np.full(t.size, 25.0)})
    both = Scenario.from_dict({"name": "o", "duration": 10.0, "vehicles": [
        {"id": "lead", "role": "lead", "replay": "a.csv"}, {"id": "hv", "role": "HV", "replay": "b.csv"}]},
        base_dir=tmp_path)
    r = simulate(both, "array")
    assert r.status == "ok" and r.time.size == 1001 and r.headway[-1, 1] < 0


# ----------------------------------------------------------------------------------------------------------
# 5. identify and compare
def _synthetic(tmp_path: Path, seed: int) -> Path:
    truth = {"alpha": 0.3, "beta": 0.6, "sigma": 0.45, "power_limit": 10.0}
    lead = [[0.0, 0.0], [3.0, -1.0], [8.0, 0.0], [12.0, 0.8], [24.0, 0.0], [28.0, -0.6], [33.0, 0.0]]
    r = simulate(Scenario.from_dict({"name": "truth", "duration": 40.0, "step": 0.1, "lead": {"accel": lead},
                                     "vehicles": [{"id": "lead", "role": "lead"},
                                                  {"id": "cav", "role": "AV", "law": "acc", **truth}]}), "array")
    cols: dict[str, np.ndarray] = {}
    for i, vid in enumerate(("lead", "cav")):
        g = degrade(r.time, r.speed[:, i], r.position[:, i], Degradation(seed=seed), stream=i)
        cols["time"] = g["time"] + 1000.0
        cols[f"{vid}_speed"], cols[f"{vid}_position"] = g["speed"], g["position"]
    gaps = np.diff(cols["time"])
    assert gaps.max() == pytest.approx(0.7, abs=1e-9) and np.sum(gaps > 0.15) == 12
    return write_table(tmp_path / "rec.csv", cols)


def test_identify_recovers_the_parameters_of_a_degraded_synthetic_recording(tmp_path):
    _synthetic(tmp_path, seed=3)
    rep = lambda v, **kw: {"file": "rec.csv", "speed": f"{v}_speed", "position": f"{v}_position", **kw}
    study = {"name": "study", "duration": 40.0, "step": 0.1, "vehicles": [
        {"id": "lead", "role": "lead", "replay": rep("lead"), "initial": "recording"},
        {"id": "cav", "role": "AV", "law": "acc", "power_limit": 14.0, "replay": rep("cav", until=0.0),
         "initial": "recording", "history": "hold"}]}
    rec = load_recording(tmp_path / "rec.csv", speed="cav_speed")
    fit = identify(study, tmp_path, "cav", ["alpha", "beta", "sigma", "power_limit"], rec).as_json()
    truth = {"alpha": 0.3, "beta": 0.6, "sigma": 0.45, "power_limit": 10.0}
    for name, value in truth.items():
        z = (fit["estimates"][name] - value) / fit["standard_errors"][name]
        assert abs(z) < 3.0, (name, fit["estimates"][name], fit["standard_errors"][name])
    assert fit["rms_speed_after"] < 0.06 < 0.5 < fit["rms_speed_before"]   # down to the 0.05 m/s noise
    assert fit["start"] == {"alpha": 0.4, "beta": 0.5, "sigma": 0.6, "power_limit": 14.0}


def _read_run(path: Path, vehicle: str) -> dict[str, np.ndarray]:
    with (path / "trajectories.csv").open(newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if r["id"] == vehicle]
    return {c: np.array([float(r[c]) for r in rows]) for c in ("time", "position", "speed", "accel", "headway")}


def test_compare_equals_an_independent_numpy_computation(tmp_path, capsys):
    proc = subprocess.run([sys.executable, str(ROOT / "run_scenario.py"), "realdata-demo", "--engine", "array",
                           "--out", str(tmp_path / "runs"), "--no-plots", "--set", "energy.a_r=0.12",
                           "--set", "energy.c_r=0.0004"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    run_dir = tmp_path / "runs" / "realdata-demo"
    # compare reads the run's [energy] coefficients from summary.json
    assert json.loads((run_dir / "summary.json").read_text())["settings"]["energy"] == {"a_r": 0.12, "c_r": 0.0004}
    recording = ROOT / "sumo_vring" / "presets" / "realdata-demo.csv"
    code = compare.main([str(run_dir), str(recording), "--vehicle", "cav", "--time", "time_s", "--speed",
                         "cav_speed_mps", "--position", "cav_position_m", "--start", "3605", "--window", "2", "60",
                         "--out", str(tmp_path / "fig")])
    assert code == 0
    got = json.loads(capsys.readouterr().out)
    assert list(got) == list(compare.KEYS)
    assert (tmp_path / "fig" / "compare-cav.png").stat().st_size > 10_000
    # independently: the file's samples in [2, 60] s of run time, the run interpolated to them
    data = np.genfromtxt(recording, delimiter=",", names=True, skip_header=1)   # line 1: a comment
    t = data["time_s"] - 3605.0
    run = _read_run(run_dir, "cav")
    keep = (t >= 2.0) & (t <= 60.0)
    ti, v_rec = t[keep], data["cav_speed_mps"][keep]
    dv = np.interp(ti, run["time"], run["speed"]) - v_rec
    # the recorded headway: the lead's recorded rear bumper minus the CAV's recorded one minus its 5 m
    h_rec = data["lead_position_m"][keep] - data["cav_position_m"][keep] - 5.0
    dh = np.interp(ti, run["time"], run["headway"]) - h_rec
    def energy(v):
        a = np.gradient(v, ti, edge_order=2)   # central differences, second order at the ends
        p = v * np.maximum(0.0, a + 0.12 + 0.0004 * v * v)
        return np.sum(0.5 * np.diff(ti) * (p[1:] + p[:-1]))
    expect = {"rms_speed": np.sqrt(np.mean(dv ** 2)), "max_speed": np.max(np.abs(dv)), "bias_speed": np.mean(dv),
              "rms_headway": np.sqrt(np.mean(dh ** 2)), "max_headway": np.max(np.abs(dh)),
              "energy_error_pct": 100 * (energy(v_rec + dv) - energy(v_rec)) / energy(v_rec)}
    for key, value in expect.items():
        assert got[key] == pytest.approx(value, rel=1e-9, abs=1e-9), key   # same formula: rounding only
    assert got["samples"] == int(keep.sum()) > 500
    assert got["headway_from"].startswith("recorded positions: lead's 'lead_position_m'")
    assert got["energy_acceleration"] == {"simulated": "central differences of the speed at the samples",
                                          "recorded": "central differences of the speed at the samples"}
    assert got["energy_coefficients"] == {"a_r": 0.12, "c_r": 0.0004, "from": "summary.json settings.energy"}
    # the recording's IMU column and a Savitzky-Golay derivative of the simulated speed (window 9, order 2)
    code = compare.main([str(run_dir), str(recording), "--vehicle", "cav", "--time", "time_s", "--speed",
                         "cav_speed_mps", "--position", "cav_position_m", "--start", "3605", "--window", "2", "60",
                         "--acceleration", "cav_accel_mps2", "--derivative", "savgol", "--savgol-window", "9",
                         "--savgol-order", "2", "--out", str(tmp_path / "fig")])
    got = json.loads(capsys.readouterr().out)
    a_sim = compare.savgol_derivative(ti, v_rec + dv, 9, 2)
    def energy_a(v, a):
        p = v * np.maximum(0.0, a + 0.12 + 0.0004 * v * v)
        return np.sum(0.5 * np.diff(ti) * (p[1:] + p[:-1]))
    w_rec = energy_a(v_rec, data["cav_accel_mps2"][keep])
    assert got["energy_error_pct"] == pytest.approx(100 * (energy_a(v_rec + dv, a_sim) - w_rec) / w_rec, rel=1e-9)
    assert got["energy_acceleration"]["recorded"] == "the recording's column 'cav_accel_mps2'"
    assert "window 9 samples, order 2" in got["energy_acceleration"]["simulated"]
    # --headway: a recorded headway column instead of the positions
    hw = tmp_path / "with_headway.csv"
    write_table(hw, {"time": data["time_s"], "speed": data["cav_speed_mps"],
                     "gap": data["lead_position_m"] - data["cav_position_m"] - 5.0 + 1.5})
    assert compare.main([str(run_dir), str(hw), "--vehicle", "cav", "--headway", "gap", "--start", "3605",
                         "--window", "2", "60", "--out", str(tmp_path / "fig")]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["bias_speed"] == pytest.approx(np.mean(dv), rel=1e-9)
    assert got["rms_headway"] == pytest.approx(np.sqrt(np.mean((dh - 1.5) ** 2)), rel=1e-9)
    assert got["headway_from"] == "the recording's column 'gap'"


def test_savgol_derivative_is_scipys_on_even_samples_and_exact_for_polynomials():
    from scipy.signal import savgol_filter
    t = np.arange(0.0, 12.0, 0.1)
    v = 20.0 + np.sin(0.7 * t) + 0.05 * np.random.default_rng(1).normal(size=t.size)
    ours = compare.savgol_derivative(t, v, 11, 3)
    assert_allclose(ours, savgol_filter(v, 11, 3, deriv=1, delta=0.1, mode="interp"), rtol=0, atol=1e-9)
    # on uneven samples (drop-outs) a cubic is differentiated exactly by an order-3 window
    tu = np.sort(np.random.default_rng(2).uniform(0.0, 10.0, 80))
    cubic = 1.0 + 2.0 * tu - 0.3 * tu ** 2 + 0.01 * tu ** 3
    assert_allclose(compare.savgol_derivative(tu, cubic, 9, 3), 2.0 - 0.6 * tu + 0.03 * tu ** 2, rtol=0, atol=1e-9)


def test_the_shipped_demo_recording_is_what_the_tool_makes(tmp_path):
    out = tmp_path / "demo.csv"
    proc = subprocess.run([sys.executable, str(ROOT / "tools" / "make_realdata_demo.py"), "--out", str(out)],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert out.read_text() == (ROOT / "sumo_vring" / "presets" / "realdata-demo.csv").read_text(), \
        "sumo_vring/presets/realdata-demo.csv is stale: rerun tools/make_realdata_demo.py"


def test_every_real_data_key_is_documented():
    from sumo_vring.scenario.validate import REPLAY_KEYS
    text = (ROOT / "docs" / "scenarios.md").read_text(encoding="utf-8")
    keys = ("collisions", "initial", "history", "headway_to", "speeds_from", "power_limit", "resistance",
            *REPLAY_KEYS, "stop", "report", "zero", "hold", "recording", "vehicle", "offset")
    missing = [k for k in keys if f"`{k}`" not in text and f'"{k}"' not in text]
    assert not missing, f"docs/scenarios.md does not name {missing}"
    page = (ROOT / "docs" / "real-data.md").read_text(encoding="utf-8")
    for command in ("bash dev.sh run realdata-demo", "python -m sumo_vring.compare", "python -m sumo_vring.identify"):
        assert command in page
    assert "docs/real-data.md" in (ROOT / "README.md").read_text(encoding="utf-8")


def test_identify_on_sumo_gives_the_numpy_engines_fit(tmp_path):
    _synthetic(tmp_path, seed=5)
    rep = lambda v, **kw: {"file": "rec.csv", "speed": f"{v}_speed", "start": 1001.0, **kw}
    study = {"name": "study", "duration": 20.0, "step": 0.1, "vehicles": [
        {"id": "lead", "role": "lead", "replay": rep("lead")},
        {"id": "cav", "role": "AV", "law": "acc", "power_limit": 10.0, "replay": rep("cav", until=1.0),
         "history": "recording"}]}
    rec = load_recording(tmp_path / "rec.csv", speed="cav_speed", start=1001.0)
    fits = [identify(study, tmp_path, "cav", ["alpha", "beta"], rec, engine=e).as_json() for e in ("batch", "sumo")]
    assert fits[0]["samples"] == fits[1]["samples"] == int(np.sum((rec.time >= 1.0 - 1e-9) & (rec.time <= 20.0)))
    for name in ("alpha", "beta"):   # SUMO follows eq. (dyn) to ~1e-12 m: the same fit
        assert fits[1]["estimates"][name] == pytest.approx(fits[0]["estimates"][name], rel=1e-6)


# ----------------------------------------------------------------------------------------------------------
# issue 18: histories that mean what eq. (dyn) means, recorded accelerations, identify in batches
def _two_recorded(tmp_path: Path) -> dict[str, np.ndarray]:
    """A lead and an AV drive written out in closed form (10 Hz rows), with a lead acceleration column that
    is deliberately not the derivative of its speed (so the tests see which one was used)."""
    t = np.arange(0.0, 20.0, 0.1)
    cols = {"time": t, "lead_v": 20.0 + 1.5 * np.sin(0.4 * t), "lead_s": 130.0 + 20.0 * t - 3.75 * np.cos(0.4 * t),
            "av_v": 19.0 + np.cos(0.3 * t), "av_s": 100.0 + 19.0 * t + np.sin(0.3 * t) / 0.3,
            "lead_imu": 0.3 * np.sin(t), "av_imu": 0.2 * np.cos(0.7 * t)}
    write_table(tmp_path / "two.csv", cols)
    return cols


def _two_scenario(av: dict, duration: float = 3.0, lead_extra: dict | None = None) -> dict:
    rep = lambda v, **kw: {"file": "two.csv", "speed": f"{v}_v", "position": f"{v}_s", "start": 5.0, **kw}
    return {"name": "two", "duration": duration, "vehicles": [
        {"id": "lead", "role": "lead", "initial": "recording", "replay": rep("lead", **(lead_extra or {}))},
        {"id": "av", "role": "AV", "law": "acc", "sigma": 0.5, "initial": "recording",
         "replay": rep("av", until=0.0), **av}]}


def _acc(h, v, v1, alpha=0.4, beta=0.5):
    """eq. (ACC) with the Appendix's linear range policy (h_st = 5, h_go = 55, v_max = 30 m/s), W(v) = v."""
    V = np.clip(30.0 * (h - 5.0) / 50.0, 0.0, 30.0)
    return alpha * (V - v) + beta * (v1 - v)


def test_history_law_is_the_law_on_the_recorded_states(tmp_path):
    c = _two_recorded(tmp_path)
    r = simulate(Scenario.from_dict(_two_scenario({"history": "law"}), base_dir=tmp_path), "array")
    d = 50                                         # sigma = 0.5 s = 50 steps: slots t_j = -0.50 .. -0.01 s
    tj = np.arange(-d, 0) * 0.01 + 5.0             # file time
    at = lambda key: np.interp(tj, c["time"], c[key])
    u_hist = _acc(at("lead_s") - at("av_s") - 5.0, at("av_v"), at("lead_v"))   # h = s_lead - s - l
    assert_allclose(r.accel[:d, 1], np.clip(u_hist, -7.0, 3.0), rtol=0, atol=1e-12)
    # the same vehicle under "recording" does what it recorded instead: a_rec(t_k)
    r2 = simulate(Scenario.from_dict(_two_scenario({"history": "recording"}), base_dir=tmp_path), "array")
    tr = c["time"] - 5.0
    assert_allclose(r2.accel[:d, 1], np.interp(np.arange(d) * 0.01, tr, np.gradient(c["av_v"], tr, edge_order=2)),
                    rtol=0, atol=1e-12)
    # and with its acceleration column, that column one delay later
    r3 = simulate(Scenario.from_dict(_two_scenario({"history": "recording", "replay": {
        "file": "two.csv", "speed": "av_v", "position": "av_s", "acceleration": "av_imu", "start": 5.0,
        "until": 0.0}}), base_dir=tmp_path), "array")
    assert_allclose(r3.accel[:d, 1], 0.2 * np.cos(0.7 * (np.arange(d) * 0.01 + 5.0)), rtol=0, atol=2e-4)
    assert_allclose(r3.accel[:d, 1], np.interp(np.arange(d) * 0.01, tr, c["av_imu"]), rtol=0, atol=1e-12)


def test_a_recorded_history_is_net_of_road_resistance(tmp_path):
    c = _two_recorded(tmp_path)
    sc = Scenario.from_dict(_two_scenario({"history": "recording", "power_limit": 14.0, "resistance": True}),
                            base_dir=tmp_path)
    r = simulate(sc, "array")
    tr = c["time"] - 5.0
    a_rec = np.interp(r.time, tr, np.gradient(c["av_v"], tr, edge_order=2))
    d = 50
    # over [0, sigma) the vehicle does what it recorded: the measured acceleration, resistance included
    assert_allclose(r.accel[:d, 1], a_rec[:d], rtol=0, atol=1e-12)
    # from sigma on its own commands: min(sat(u), P / v) - a_r - c_r v^2 (eq. dyn with both, by hand)
    v = r.speed[d:, 1]
    own = np.minimum(np.clip(r.accel_cmd[:-d, 1], -7.0, 3.0), 14.0 / v) - 0.0981 - 0.0003 * v * v
    assert_allclose(r.accel[d:, 1], own, rtol=0, atol=1e-12)
    # a delay between steps blends: at k = d the slot u_0 (the law) and u_-1 (recorded) weigh 1/2 each
    sc = Scenario.from_dict(_two_scenario({"history": "recording", "power_limit": 14.0, "resistance": True,
                                           "sigma": 0.505}), base_dir=tmp_path)
    r = simulate(sc, "array")
    u_sat = 0.5 * np.clip(r.accel_cmd[0, 1], -7, 3) + 0.5 * np.interp(0.495 + 0.005, tr, np.gradient(
        c["av_v"], tr, edge_order=2)) * 0 + 0.5 * float(np.interp(-0.01 + 0.505, tr, np.gradient(
            c["av_v"], tr, edge_order=2)))
    v = r.speed[d, 1]
    dyn = min(u_sat, 14.0 / v) - 0.0981 - 0.0003 * v * v
    assert r.accel[d, 1] == pytest.approx(dyn + 0.5 * (u_sat - dyn), abs=1e-12)


def test_a_recorded_acceleration_column_is_what_gamma_reads(tmp_path):
    c = _two_recorded(tmp_path)
    av = {"history": "hold", "gamma": 0.25}
    with_col = Scenario.from_dict(_two_scenario(av, lead_extra={"acceleration": "lead_imu"}), base_dir=tmp_path)
    without = Scenario.from_dict(_two_scenario(av), base_dir=tmp_path)
    for sc, a_lead in ((with_col, lambda r: np.interp(r.time + 5.0, c["time"], c["lead_imu"])),
                       (without, lambda r: r.accel[:, 0])):
        r = simulate(sc, "array")
        # u = ACC + gamma a_1 on the run's own snapshot; a_1 the column at t_k, else the lead's step
        # (v_rec(t_k+1) - v_k) / dt
        expect = _acc(r.headway[:, 1], r.speed[:, 1], r.speed[:, 0]) + 0.25 * a_lead(r)
        assert_allclose(r.accel_cmd[:, 1], expect, rtol=0, atol=1e-11)
    r = simulate(without, "array")
    dq = (np.interp(r.time[1:] + 5.0, c["time"], c["lead_v"]) - r.speed[:-1, 0]) / 0.01
    assert_allclose(r.accel[:-1, 0], dq, rtol=0, atol=1e-9)


def _virtual_ring_recording(tmp_path: Path) -> Path:
    """A virtual ring (v1 keeps its headway to v3 as if 90 m ahead, CCC on the speeds of v3 and v2) of our
    model with betas = [0.4, 0.2], alpha = 0.5, degraded like field data; the study starts 1 s in."""
    truth = {"id": "v1", "role": "CAV", "law": "ccc", "alpha": 0.5, "betas": [0.4, 0.2], "sigma": 0.5,
             "headway_to": {"vehicle": "v3", "offset": 90.0}, "speeds_from": ["v3", "v2"]}
    r = simulate(Scenario.from_dict({"name": "vr", "duration": 40.0, "perturbation": {"vehicle": "v2", "speed": -3.0},
                                     "vehicles": [truth, {"id": "v2", "role": "HV"},
                                                  {"id": "v3", "role": "HV", "tau": 0.7}]}), "array")
    cols: dict[str, np.ndarray] = {}
    for i, vid in enumerate(("v1", "v2", "v3")):
        g = degrade(r.time, r.speed[:, i], r.position[:, i], Degradation(seed=4, gaps=6), stream=i)
        cols["time"] = g["time"]
        cols[f"{vid}_v"], cols[f"{vid}_s"] = g["speed"], g["position"]
    return write_table(tmp_path / "vr.csv", cols)


def _virtual_ring_study(history: str = "recording") -> dict:
    rep = lambda v, **kw: {"file": "vr.csv", "speed": f"{v}_v", "position": f"{v}_s", "start": 1.0, **kw}
    return {"name": "vr-study", "duration": 30.0, "vehicles": [
        {"id": "v1", "role": "CAV", "law": "ccc", "alpha": 0.4, "betas": [0.2, 0.3], "sigma": 0.5,
         "headway_to": {"vehicle": "v3", "offset": 90.0}, "speeds_from": ["v3", "v2"], "initial": "recording",
         "history": history, "replay": rep("v1", until=0.0)},
        {"id": "v2", "role": "HV", "initial": "recording", "replay": rep("v2")},
        {"id": "v3", "role": "HV", "initial": "recording", "replay": rep("v3")}]}


def test_identify_fits_list_gains_of_a_virtual_ring_and_reports_their_correlation(tmp_path):
    from sumo_vring import identify as idf
    _virtual_ring_recording(tmp_path)
    study = _virtual_ring_study()
    rec = load_recording(tmp_path / "vr.csv", speed="v1_v", start=1.0)
    names = ["alpha", "betas[0]", "betas[1]"]
    lines: list[str] = []
    fit = identify(study, tmp_path, "v1", names, rec, progress=lines.append)
    out = fit.as_json()
    for name, value in zip(names, (0.5, 0.4, 0.2)):
        z = (out["estimates"][name] - value) / out["standard_errors"][name]
        assert abs(z) < 3.0, (name, out["estimates"][name], out["standard_errors"][name])
    # the law reads the replayed cars' noisy speeds, so the noise (0.05 m/s) enters its commands too
    assert out["rms_speed_after"] < 0.07 < 0.1 < out["rms_speed_before"]
    assert len(lines) == out["batches"] and lines[0].startswith("identify: batch 1 (4 runs): rms_speed")
    assert out["evaluations"] == 4 * out["batches"]
    # independently: the Jacobian at the estimates from one run per point, each a scenario built from the
    # raw TOML dict and simulated alone on the array engine; cov = s^2 (J^T J)^-1, corr_ij = cov_ij / se_i se_j
    x = fit.estimates
    t = rec.time[(rec.time >= -1e-9) & (rec.time <= 30.0 + 1e-9)]
    v_rec = np.interp(t, rec.time, rec.speed)

    def speed(values):
        raw = json.loads(json.dumps(study))
        raw["collisions"] = "report"
        raw["vehicles"][0]["alpha"] = values[0]
        raw["vehicles"][0]["betas"] = [values[1], values[2]]
        r = simulate(Scenario.from_dict(raw, base_dir=tmp_path), "array")
        return np.interp(t, r.time, r.speed[:, 0])

    base = speed(x)
    h = 1e-6 * np.maximum(1.0, np.abs(x))
    J = np.column_stack([(speed(x + h[k] * np.eye(3)[k]) - base) / h[k] for k in range(3)])
    cov = np.sum((base - v_rec) ** 2) / (t.size - 3) * np.linalg.inv(J.T @ J)
    se = np.sqrt(np.diag(cov))
    assert_allclose([out["standard_errors"][n] for n in names], se, rtol=1e-6)
    corr = [[out["correlation"][a][b] for b in names] for a in names]
    assert_allclose(corr, cov / np.outer(se, se), rtol=0, atol=1e-6)
    assert_allclose(np.diag(corr), 1.0, rtol=0, atol=1e-12)


def test_the_batch_evaluator_equals_one_run_per_point(tmp_path):
    """Runs with different delays in one batch (a delay per run) give each run's own numbers."""
    from sumo_vring import identify as idf
    _virtual_ring_recording(tmp_path)
    raw = {**_virtual_ring_study("law"), "collisions": "report", "duration": 8.0}
    sc = Scenario.from_dict(raw, base_dir=tmp_path)
    params = idf.fit_parameters(sc, "v1", ["sigma", "betas[1]"])
    X = np.array([[0.5, 0.3], [0.537, 0.3], [0.61, 0.25]])
    V, times = idf.BatchEvaluator(sc, 0, params).speeds(X)
    for r, (sigma, b1) in enumerate(X):
        one = json.loads(json.dumps(raw))
        one["vehicles"][0].update(sigma=float(sigma), betas=[0.2, float(b1)])
        alone = simulate(Scenario.from_dict(one, base_dir=tmp_path), "array")
        assert_allclose(V[:, r], alone.speed[:, 0], rtol=0, atol=1e-12)


def test_identify_names_list_entries_offers_only_used_numbers_and_bounds_the_delay_by_the_history(tmp_path):
    from sumo_vring import identify as idf
    sc = load_scenario("realdata-demo")
    allowed = idf.fittable(sc.vehicles[1])
    assert "kappa" not in allowed and {"alpha", "beta", "sigma", "gamma", "h_st", "h_go", "v_max"} <= set(allowed)
    idm = load_scenario("realdata-demo", ['cav.shape="idm"'])
    assert "kappa" in idf.fittable(idm.vehicles[1]) and "h_go" not in idf.fittable(idm.vehicles[1])
    ring = Scenario.from_dict(_virtual_ring_study(), base_dir=(_virtual_ring_recording(tmp_path)).parent)
    assert {"betas[0]", "betas[1]"} <= set(idf.fittable(ring.vehicles[0])) and "betas" not in idf.fittable(ring.vehicles[0])
    from sumo_vring.core.errors import DataError
    with pytest.raises(DataError, match=r"--fit 'betas': .*name an entry, betas\[0\]"):
        idf.fit_parameters(ring, "v1", ["betas"])
    # history = "law" with the recordings 1.5 s before its law starts: sigma <= 1.5 - 0.01 s, said in notes
    sets = ["duration=6", "cav.replay.until=0", 'cav.history="law"'] + [
        f"{v}.replay.start=3601.5" for v in ("lead", "cav", "hv")]
    raw, base = __import__("sumo_vring.scenario", fromlist=["read_raw"]).read_raw("realdata-demo")
    from sumo_vring.scenario import apply_override
    for item in sets:
        apply_override(raw, item)
    rec = load_recording(ROOT / "sumo_vring" / "presets" / "realdata-demo.csv", time="time_s",
                         speed="cav_speed_mps", start=3601.5)
    fit = identify(raw, base, "cav", ["sigma"], rec).as_json()
    first = float(rec.first)                                     # the file starts 1.5 s before start
    assert first == pytest.approx(-1.5, abs=1e-9)
    assert fit["bounds"]["sigma"] == pytest.approx([0.01, 1.5 - 0.01], abs=1e-12)
    assert len(fit["notes"]) == 1 and fit["notes"][0].startswith("sigma bounded by the history: the delay <= 1.49 s")
    assert 0.01 <= fit["estimates"]["sigma"] <= 1.49
