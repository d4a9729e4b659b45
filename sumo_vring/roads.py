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

from sumo_vring import networks
from sumo_vring.chain import Chain
from sumo_vring.scenario import Scenario, ScenarioError

NETWORK_DIR = Path(__file__).resolve().parent.parent / "networks"
SHIPPED = {"straight": NETWORK_DIR / "straight.net.xml", "ring": NETWORK_DIR / "ring.net.xml"}
#: rings built for an equilibrium lap must match it to this many metres (netconvert rounds to 0.01 m)
RING_TOLERANCE = 1e-3
#: margin kept between the lead's front and the end of a straight road after the run [m]
ROAD_END_MARGIN = 50.0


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


def cache_dir() -> Path:
    """Folder for generated networks (``SUMO_VRING_CACHE`` or the system temp folder)."""
    path = Path(os.environ.get("SUMO_VRING_CACHE", Path(tempfile.gettempdir()) / "sumo-vring-networks"))
    path.mkdir(parents=True, exist_ok=True)
    return path


def _cached(kind: str, size: float, speed: float, build) -> Path:
    key = hashlib.sha1(f"{kind}:{size:.6f}:{speed:.3f}".encode()).hexdigest()[:12]
    out = cache_dir() / f"{kind}_{size:.3f}_{key}.net.xml"
    if not out.exists():
        build(out)
    return out


def required_length(scenario: Scenario) -> float:
    """Road length a straight-road scenario needs: the chain at equilibrium plus t_f at up to v_max [m]."""
    chain = Chain(scenario)
    s0, _ = chain.initial_state(scenario.v_star)
    v_max = max([v.law.policy.v_max for v in scenario.vehicles if v.law is not None] + [scenario.v_star])
    return float(s0[0] + chain.lengths[0]) + scenario.duration * v_max + ROAD_END_MARGIN


def resolve_road(scenario: Scenario) -> Road:
    """The road of a scenario, generating the network if needed."""
    net = scenario.network
    if net.file:
        path = Path(net.file)
        geometry = networks.ring_geometry(path) if net.is_ring else networks.straight_geometry(path)
        return Road(path, geometry, net.is_ring)
    if net.is_ring:
        lap = (Chain(scenario, lap_length=1.0).ring_lap_for(scenario.v_star) if net.size == "auto"
               else float(net.size))
        shipped = networks.ring_geometry(SHIPPED["ring"])
        if abs(shipped.lap_length - lap) <= RING_TOLERANCE and net.speed == 50.0:
            return Road(SHIPPED["ring"], shipped, True)
        path = _cached("ring", lap, net.speed,
                       lambda out: networks.build_ring(lap, out, speed=net.speed, tol=RING_TOLERANCE))
        return Road(path, networks.ring_geometry(path), True)
    shipped = networks.straight_geometry(SHIPPED["straight"])
    size = float(net.size) if net.size != "auto" else max(shipped.length, math.ceil(required_length(scenario) / 1000) * 1000)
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
