"""Tests of sumo_vring.model.networks with the real netconvert and the real libsumo.

Reference values are derived, not snapshots:
* a ring built for circumference C must be driven in C m per lap (within the build tolerance);
* with speed mode 0 and the ballistic update a vehicle held at speed v drives exactly v t, so after
  t = L / v its odometer reads one lap and its lane_offset is back where it started;
* the shipped ring is 22 (l + h*) with l = 5 m, h* = 55 - 50 sqrt(1/3) m (networks/README.md).
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import pytest
from numpy.testing import assert_allclose

from sumo_vring import networks as networks_command
from sumo_vring.model import networks as nw

REPO = Path(__file__).resolve().parents[1]
DT = 0.01  # SUMO step length [s]; 0.01 s so that L / v below is a whole number of steps


def sumo_binary() -> str:
    import sumo

    return os.path.join(sumo.SUMO_HOME, "bin", "sumo")


@pytest.fixture(scope="module")
def ring400(tmp_path_factory) -> Path:
    """A 400 m ring: at 20 m/s one lap takes 20 s = 2000 steps of 0.01 s."""
    return nw.build_ring(400.0, tmp_path_factory.mktemp("ring") / "ring400.net.xml", tol=1e-5)


@pytest.fixture
def sim():
    """Yield a starter for one libsumo simulation and always close it (one simulation per process)."""
    import libsumo

    started = []

    def start(net: Path, *extra: str):
        libsumo.start([sumo_binary(), "-n", str(net), "--no-step-log", "--no-warnings",
                       "--step-length", str(DT), "--step-method.ballistic", "--time-to-teleport", "-1", *extra])
        started.append(True)
        return libsumo

    try:
        yield start
    finally:
        if started:
            libsumo.close()


# ------------------------------------------------------------------------------------------------
# building and reading


@pytest.mark.parametrize("circumference, n_edges, tol", [(400.0, 4, 1e-3), (1234.5, 3, 1e-3), (60.0, 6, 1e-4)])
def test_ring_lap_length_equals_circumference(tmp_path, circumference, n_edges, tol):
    out = nw.build_ring(circumference, tmp_path / "r.net.xml", n_edges=n_edges, tol=tol)
    g = nw.ring_geometry(out)
    assert abs(g.lap_length - circumference) <= tol
    assert g.edges == tuple(f"E{k}" for k in range(n_edges))
    # driving order: each edge lane, then the internal lane of the junction it runs into
    expected_lanes = tuple(lane for k in range(n_edges) for lane in (f"E{k}_0", f":J{(k + 1) % n_edges}_0_0"))
    assert g.lanes == expected_lanes
    assert g.lap_length == math.fsum(g.lane_lengths)
    assert all(length > 0.0 for length in g.lane_lengths)
    # sources kept beside the network; no temporary directory left
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.edg.xml", "r.net.xml", "r.nod.xml"]


def test_shipped_ring_is_22_equilibrium_spacings():
    h_star = 55.0 - 50.0 * math.sqrt(1.0 / 3.0)  # V_H(h*) = 30 (1 - ((55 - h*)/50)^2) = 20 m/s
    g = nw.ring_geometry(REPO / "networks" / "ring.net.xml")
    assert_allclose(g.lap_length, 22 * (5.0 + h_star), rtol=0, atol=1e-5)  # the --tol it was built with
    for suffix in (".nod.xml", ".edg.xml"):
        assert (REPO / "networks" / f"ring{suffix}").is_file()


def test_shipped_straight_length():
    g = nw.straight_geometry(REPO / "networks" / "straight.net.xml")
    assert g.edges == ("E0",) and g.lanes == ("E0_0",)
    assert_allclose(g.length, 6000.0, rtol=0, atol=1e-6)  # written with 6 decimals


def test_build_straight(tmp_path):
    out = nw.build_straight(1234.5, tmp_path / "s.net.xml", speed=30.0)
    g = nw.straight_geometry(out)
    assert_allclose(g.length, 1234.5, rtol=0, atol=1e-6)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.edg.xml", "s.net.xml", "s.nod.xml"]
    with pytest.raises(nw.NetworkError, match="not a ring"):
        nw.ring_geometry(out)


def test_lane_offset_and_lane_at_are_inverse(ring400):
    g = nw.ring_geometry(ring400)
    start = 0.0
    for lane, length in zip(g.lanes, g.lane_lengths):
        assert nw.lane_offset(g, lane, 0.0) == start
        mid = start + length / 2
        assert nw.lane_at(g, mid) == (lane, pytest.approx(length / 2, abs=1e-9))
        start += length
    assert nw.lane_at(g, g.lap_length + 1.0)[0] == g.lanes[0]  # modulo the lap
    assert [nw.edge_index(g, lane) for lane in g.lanes] == [0, 0, 1, 1, 2, 2, 3, 3]
    with pytest.raises(nw.NetworkError, match="not part of"):
        nw.lane_offset(g, "nope_0", 1.0)


def test_route_edges(ring400):
    g = nw.ring_geometry(ring400)
    assert nw.route_edges(g) == ["E0", "E1", "E2", "E3"]
    assert nw.ring_route_edges(g, 2, start_edge_index=3) == ["E3", "E0", "E1", "E2"] * 2
    with pytest.raises(nw.NetworkError, match=r"laps must be an integer >= 1"):
        nw.ring_route_edges(g, 0)
    with pytest.raises(nw.NetworkError, match=r"start_edge_index must be an integer in \[0, 3\]"):
        nw.ring_route_edges(g, 1, start_edge_index=4)


@pytest.mark.parametrize("kwargs, match", [
    (dict(circumference=10.0), r"circumference must be in \[50, 1e\+06\] m"),
    (dict(circumference=float("nan")), r"circumference must be in"),
    (dict(circumference=400.0, n_edges=2), r"n_edges must be .*\[3, 64\]"),
    (dict(circumference=400.0, n_edges=4.0), r"n_edges must be an integer"),
    (dict(circumference=400.0, speed=0.0), r"speed must be in \[0.1, 100\] m/s"),
    (dict(circumference=400.0, tol=0.0), r"tol must be in \[1e-05, 1\] m"),
])
def test_build_ring_rejects_bad_input(tmp_path, kwargs, match):
    with pytest.raises(nw.NetworkError, match=match):
        nw.build_ring(out=tmp_path / "r.net.xml", **kwargs)
    assert list(tmp_path.iterdir()) == []


def test_build_rejects_bad_output_name_and_length(tmp_path):
    with pytest.raises(nw.NetworkError, match=r"out must be a file name ending in \.net\.xml"):
        nw.build_ring(400.0, tmp_path / "r.xml")
    with pytest.raises(nw.NetworkError, match=r"length must be in \[1, 1e\+06\] m"):
        nw.build_straight(-1.0, tmp_path / "s.net.xml")
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------------------------------------
# command line


def test_cli_builds_ring(tmp_path, capsys):
    assert networks_command.main(["ring", "--circumference", "300", "--n-edges", "5", "--out", str(tmp_path / "c.net.xml")]) == 0
    assert abs(nw.ring_geometry(tmp_path / "c.net.xml").lap_length - 300.0) <= 1e-3
    assert "lap length" in capsys.readouterr().out


@pytest.mark.parametrize("argv, name", [
    (["ring", "--circumference", "-5"], "circumference"),
    (["ring", "--circumference", "400", "--speed", "1000"], "speed"),
    (["ring", "--circumference", "400", "--n-edges", "1"], "n_edges"),
    (["straight", "--length", "0"], "length"),
    (["straight", "--length", "abc"], "--length"),
])
def test_cli_bad_input_exits_2_with_one_line_and_no_file(tmp_path, argv, name):
    out = tmp_path / "x.net.xml"
    proc = subprocess.run([sys.executable, "-m", "sumo_vring.networks", *argv, "--out", str(out)],
                          cwd=REPO, capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and name in lines[0], proc.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("out", ["", "x.txt", ".net.xml", "sub/.net.xml"])
def test_cli_out_not_a_net_file_name_names_out(tmp_path, out):
    """An --out that is no NAME.net.xml, the empty name among them (argparse's Path would make it '.'), is one
    line naming --out and the name as given; nothing is made."""
    proc = subprocess.run([sys.executable, "-m", "sumo_vring.networks", "ring", "--circumference", "300",
                           "--out", out], cwd=tmp_path, capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "--out" in lines[0] and repr(out) in lines[0], proc.stderr
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------------------------------------
# driving in libsumo


def test_one_lap_in_libsumo_matches_lap_length_and_lane_offset(ring400, sim):
    g = nw.ring_geometry(ring400)
    v = 20.0  # m/s
    steps_per_lap = round(400.0 / v / DT)  # 2000; the lap is 400 m within the 1e-5 m build tolerance
    ts = sim(ring400)
    ts.route.add("loop", nw.ring_route_edges(g, laps=3))
    ts.vehicle.add("car", "loop", depart="now", departPos="0", departSpeed=str(v))
    ts.vehicle.setSpeedMode("car", 0)  # no safe speed, accel, decel or right-of-way limits
    ts.vehicle.setSpeed("car", v)
    ts.simulationStep()  # the insertion step: the car is placed at departPos, odometer 0, and not moved
    assert ts.vehicle.getDistance("car") == 0.0
    s0 = nw.lane_offset(g, ts.vehicle.getLaneID("car"), ts.vehicle.getLanePosition("car"))
    assert s0 == 0.0

    internal_seen = set()
    for k in range(1, int(1.5 * steps_per_lap) + 1):
        ts.simulationStep()
        odometer = ts.vehicle.getDistance("car")
        lane = ts.vehicle.getLaneID("car")
        s = nw.lane_offset(g, lane, ts.vehicle.getLanePosition("car"))
        if lane.startswith(":"):
            internal_seen.add(lane)
        # the odometer is v t exactly up to float summation (ballistic, constant speed)
        assert_allclose(odometer, v * DT * k, rtol=1e-12)
        # lane_offset and the odometer agree modulo the lap; 1e-9 m covers float round-off only
        diff = (s - s0 - odometer + g.lap_length / 2) % g.lap_length - g.lap_length / 2
        assert abs(diff) < 1e-9, (k, lane, diff)
        if k == steps_per_lap:
            assert_allclose(odometer, g.lap_length, rtol=1e-6)  # t = L / v: one lap
    assert internal_seen == {lane for lane in g.lanes if lane.startswith(":")}


def test_route_repeat_attribute_loops_in_libsumo(ring400, sim, tmp_path):
    g = nw.ring_geometry(ring400)
    routes = tmp_path / "r.rou.xml"
    routes.write_text(f'<routes><route id="r" edges="{" ".join(nw.route_edges(g))}" repeat="2"/></routes>')
    ts = sim(ring400, "-a", str(routes))
    # repeat=K means the lap plus K repetitions
    assert list(ts.route.getEdges("r")) == nw.route_edges(g) * 3
