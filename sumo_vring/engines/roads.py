"""Which SUMO network a scenario drives on, and its geometry (shared by both engines).

* straight, length "auto": the shipped ``networks/straight.net.xml`` (6000 m) when the run fits on it, else
  a road just long enough, built with netconvert into a cache folder; an explicit length: that length;
* ring, length "auto": a ring whose driven lap (edges plus junction-internal lanes) puts the scenario's
  vehicles in equilibrium at v*; the shipped ``networks/ring.net.xml`` serves 22 human drivers at 20 m/s;
* ``network.file``: that file, as it is.
"""

from __future__ import annotations

import hashlib
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sumo_vring.model import networks
from sumo_vring.model.chain import RING_LAP_TOLERANCE, Chain
from sumo_vring.core.errors import ScenarioError
from sumo_vring.scenario import Scenario
from sumo_vring.scenario.validate import required_length

NETWORK_DIR = Path(__file__).resolve().parents[2] / "networks"
SHIPPED = {"straight": NETWORK_DIR / "straight.net.xml", "ring": NETWORK_DIR / "ring.net.xml"}
#: rings built for an equilibrium lap must match it to this many metres (netconvert rounds to 0.01 m)
RING_TOLERANCE = RING_LAP_TOLERANCE


@dataclass(frozen=True)
class Road:
    """A resolved network: its file and geometry. ``length`` is the road length or the lap length [m]."""

    net_file: Path
    geometry: networks.RingGeometry | networks.StraightGeometry
    ring: bool

    @property
    def length(self) -> float:
        g = self.geometry
        return g.lap_length if self.ring else g.length


_PROCESS_CACHE: tempfile.TemporaryDirectory | None = None


def cache_dir() -> Path:
    """Folder for generated networks: ``SUMO_VRING_CACHE`` if set (kept across runs), else a private
    temporary folder of this process, removed when it exits (nothing is left outside ``--out``)."""
    global _PROCESS_CACHE
    if os.environ.get("SUMO_VRING_CACHE"):
        path = Path(os.environ["SUMO_VRING_CACHE"])
        path.mkdir(parents=True, exist_ok=True)
        return path
    if _PROCESS_CACHE is None:
        _PROCESS_CACHE = tempfile.TemporaryDirectory(prefix="sumo-vring-networks-")
    return Path(_PROCESS_CACHE.name)


def _cached(kind: str, size: float, speed: float, build) -> Path:
    key = hashlib.sha1(f"{kind}:{size:.6f}:{speed:.3f}".encode()).hexdigest()[:12]
    out = cache_dir() / f"{kind}_{size:.3f}_{key}.net.xml"
    if not out.exists():
        tmp = out.with_name(f".{out.name[:-len('.net.xml')]}.{os.getpid()}.net.xml")
        try:   # built under a private name: concurrent builders of one network never see half a file
            build(tmp)
            os.replace(tmp, out)
        finally:
            tmp.unlink(missing_ok=True)
    return out


def resolve_road(scenario: Scenario) -> Road:
    """The road of a scenario, generating the network if needed."""
    net = scenario.network
    if net.file:
        path = Path(net.file)
        geometry = networks.ring_geometry(path) if net.is_ring else networks.straight_geometry(path)
        return Road(path, geometry, net.is_ring)
    if net.is_ring:
        lap = (Chain(scenario, lap_length=1.0).ring_lap_for(scenario.v_star) if net.length == "auto"
               else float(net.length))
        shipped = networks.ring_geometry(SHIPPED["ring"])
        if abs(shipped.lap_length - lap) <= RING_TOLERANCE and net.speed == 50.0:
            return Road(SHIPPED["ring"], shipped, True)
        path = _cached("ring", lap, net.speed,
                       lambda out: networks.build_ring(lap, out, speed=net.speed, tol=RING_TOLERANCE))
        return Road(path, networks.ring_geometry(path), True)
    shipped = networks.straight_geometry(SHIPPED["straight"])
    size = float(net.length) if net.length != "auto" else max(shipped.length, math.ceil(required_length(scenario) / 1000) * 1000)
    if abs(size - shipped.length) < 1e-6 and net.speed == 50.0:
        road = Road(SHIPPED["straight"], shipped, False)
    else:
        length = size
        path = _cached("straight", length, net.speed,
                       lambda out: networks.build_straight(length, out, speed=net.speed))
        road = Road(path, networks.straight_geometry(path), False)
    return road


def check_fits(scenario: Scenario, road: Road) -> None:
    """A straight road must hold the chain for the whole run at up to v_max."""
    if road.ring:
        return
    needed = required_length(scenario)
    if needed > road.length:
        raise ScenarioError(f"network.length = {road.length:.1f} m: too short for {len(scenario.vehicles)} vehicles "
                            f"over {scenario.duration:g} s at up to v_max: must be >= {needed:.0f} m")


#: how far a ring vehicle's front must stay from an internal lane when inserted [m]
INSERT_CLEARANCE = 0.05


def insertion_shift(road: Road, s0: np.ndarray, lengths: np.ndarray) -> float:
    """A rotation of a whole ring that keeps every vehicle's front off the junction-internal lanes at
    insertion (SUMO inserts on normal edges only) [m]; 0 on a straight road."""
    if not road.ring:
        return 0.0
    g = road.geometry
    internal, start = [], 0.0
    for lane, length in zip(g.lanes, g.lane_lengths):
        if lane.startswith(":"):
            internal.append((start - INSERT_CLEARANCE, start + length + INSERT_CLEARANCE))
        start += length
    for shift in np.linspace(0.0, g.lap_length, 20001)[:-1]:
        fronts = (s0 + lengths + shift) % g.lap_length
        if not any(np.any((fronts > a) & (fronts < b)) for a, b in internal):
            return float(shift)
    raise ScenarioError("network: cannot place the vehicles on the ring without one starting on a junction")


def locate(road: Road, coordinate: float, vehicle: str = "") -> tuple[int, float]:
    """(index into geometry.edges, position on that edge [m]) of a front-bumper coordinate along the road."""
    g = road.geometry
    start = 0.0
    for lane, length in zip(g.lanes, g.lane_lengths):
        if start <= coordinate <= start + length and not lane.startswith(":"):
            edge = lane.rsplit("_", 1)[0]
            return g.edges.index(edge), coordinate - start
        start += length
    who = f"vehicles[{vehicle}]: " if vehicle else ""
    raise ScenarioError(f"{who}its front at {coordinate:.2f} m is not on a normal edge of the road "
                        f"(0 to {road.length:.1f} m, junctions excluded)")
