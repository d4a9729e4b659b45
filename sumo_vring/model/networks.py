"""SUMO networks for the experiments: a single-lane straight road and a single-lane ring road.

Both are built with SUMO's ``netconvert`` from plain-XML sources (``NAME.nod.xml``, ``NAME.edg.xml``)
that are kept beside the output ``NAME.net.xml``, so a network can be rebuilt and inspected by hand.

Ring
----
``n_edges`` arc edges ``E0 .. E{n-1}`` (counter-clockwise, centre at the origin) join at priority
junctions ``J0 .. J{n-1}``; edge ``Ek`` runs from ``Jk`` to ``J{k+1}``. Every junction gets one
internal lane (``:J{k+1}_0_0`` after ``Ek``), so the distance SUMO really drives per lap is

    L = sum(edge lane lengths) + sum(internal lane lengths)        [m]

SUMO uses the ``length`` attribute of each lane (not its shape), and the lane centre line lies half a
lane width outside the node circle (right-hand traffic), so L is not 2 pi R.  :func:`build_ring` runs
netconvert inside a secant iteration on the node radius R until L equals the requested circumference
within ``tol``; lengths are written with ``--precision 6`` (1e-6 m) so that this is attainable.

Positions on the ring become one continuous coordinate with :func:`lane_offset`: the distance along
the lap from the start of ``E0`` to ``lane_pos`` metres into any lane, internal lanes included.

Routes that keep looping (measured with libsumo 1.28)
------------------------------------------------------
* ``libsumo.route.add(id, edges)`` has no ``repeat`` argument; a route whose edge list is the lap
  repeated K times (:func:`ring_route_edges`) carries a vehicle exactly K laps (checked for 20 laps).
* ``<route id="r" edges="E0 E1 E2 E3" repeat="K"/>`` in a file given to sumo with ``-a``/``-r`` is
  honoured too: it is expanded to K + 1 laps when loaded (``route.getEdges`` returns 4 (K + 1)
  edges) and ``vehicle.add(..., routeID="r")`` then loops.
* ``departPos`` is measured on the route's first edge (a larger value is clamped to the edge end with
  a warning), so a vehicle placed at lap coordinate s needs a route starting on the edge that holds s:
  ``ring_route_edges(geometry, laps, start_edge_index)`` with the index from
  :func:`edge_index` of the lane :func:`lane_at` gives.
  Vehicles cannot depart on internal lanes.
Either way the vehicle leaves the network when its route ends; give it enough laps for the run.

Units: lengths and positions in m, speeds in m/s.
"""

from __future__ import annotations

import contextlib
import bisect
import math
import os
import subprocess
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from sumo_vring.core.atomic import hidden_prefix
from sumo_vring.core.errors import NetconvertError, NetworkError
from sumo_vring.core.sumo_home import netconvert_binary
from sumo_vring.model import netxml

LANE_WIDTH = 3.2  #: lane width [m], SUMO's default
PRECISION = 6  #: digits after the decimal point in the written network (1e-6 m)
MAX_SEGMENT_ANGLE = math.radians(1.0)  #: largest angle one straight piece of an arc edge spans [rad]
MAX_ITERATIONS = 30  #: secant steps before build_ring gives up

#: Circumference range accepted by build_ring [m]: below 50 m (node radius ~6 m) the junction lanes,
#: ~0.29 m each, become a sizeable part of the lap; above 1e6 m nobody means it.
CIRCUMFERENCE_RANGE = (50.0, 1.0e6)
LENGTH_RANGE = (1.0, 1.0e6)  #: straight road length range [m]
SPEED_RANGE = (0.1, 100.0)  #: lane speed limit range [m/s]
N_EDGES_RANGE = (3, 64)  #: number of arc edges of a ring
TOL_RANGE = (1.0e-5, 1.0)  #: lap length tolerance range [m]; 1e-5 m is ~10 rounding steps of PRECISION

NETCONVERT_OPTIONS: tuple[str, ...] = (
    "--no-turnarounds",  # a ring must not get U-turn connections
    "--default.lanewidth", str(LANE_WIDTH),
    "--precision", str(PRECISION),  # lane lengths to 1e-6 m instead of 1e-2 m
    "--offset.disable-normalization",  # keep the coordinates written in the .nod.xml
    "--junctions.limit-turn-speed", "-1",  # no curvature speed limit on internal lanes
    "--no-warnings",
)


# --------------------------------------------------------------------------------------------------
# geometry read from a .net.xml


@dataclass(frozen=True)
class _LaneChain:
    """Lanes in driving order with their lengths [m]; lane_offset works on any subclass."""

    edges: tuple[str, ...]  #: normal edge ids in driving order
    lanes: tuple[str, ...]  #: all lane ids in driving order, internal ones (":J1_0_0") included
    lane_lengths: tuple[float, ...]  #: lane lengths as SUMO uses them [m]
    _starts: dict[str, float] = field(init=False, repr=False, compare=False)
    _start_list: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if len(self.lanes) != len(self.lane_lengths):
            raise NetworkError(f"lanes ({len(self.lanes)}) and lane_lengths ({len(self.lane_lengths)}) differ in length")
        starts, s = [], 0.0
        for length in self.lane_lengths:
            starts.append(s)
            s += length
        object.__setattr__(self, "_starts", dict(zip(self.lanes, starts)))
        object.__setattr__(self, "_start_list", tuple(starts))


@dataclass(frozen=True)
class RingGeometry(_LaneChain):
    """A single-lane ring as SUMO drives it, starting at the start of ``edges[0]``."""

    lap_length: float  #: distance driven per lap = sum(lane_lengths) [m]


@dataclass(frozen=True)
class StraightGeometry(_LaneChain):
    """A single-lane straight road from the start of ``edges[0]`` to the end of ``edges[-1]``."""

    length: float  #: distance from the start to the end of the road = sum(lane_lengths) [m]


def lane_offset(geometry: RingGeometry | StraightGeometry, lane_id: str, lane_pos: float) -> float:
    """Distance [m] along the road from the start of ``geometry.edges[0]`` to ``lane_pos`` m into ``lane_id``.

    ``lane_id`` may be an internal lane (``":J1_0_0"``); ``lane_pos`` is what
    ``libsumo.vehicle.getLanePosition`` returns (m from the start of that lane). On a ring the result
    lies in [0, lap_length]; reduce it modulo ``lap_length`` if the end point must map to 0.
    """
    try:
        return geometry._starts[lane_id] + lane_pos
    except KeyError:
        raise NetworkError(f"lane {lane_id!r} is not part of this network's driving path") from None


def lane_at(geometry: RingGeometry | StraightGeometry, offset: float) -> tuple[str, float]:
    """Inverse of :func:`lane_offset`: the (lane id, position on it [m]) at ``offset`` m along the road.

    On a ring ``offset`` is taken modulo ``lap_length``. A point exactly at a lane boundary belongs to
    the lane that starts there. On a straight road ``offset`` must lie in [0, length].
    """
    total = math.fsum(geometry.lane_lengths)
    if isinstance(geometry, RingGeometry):
        offset = offset % total
    elif not 0.0 <= offset <= total:
        raise NetworkError(f"offset must be in [0, {total:g}] m, got {offset!r}")
    index = bisect.bisect_right(geometry._start_list, offset) - 1
    index = min(max(index, 0), len(geometry.lanes) - 1)
    return geometry.lanes[index], offset - geometry._start_list[index]


def edge_index(geometry: RingGeometry | StraightGeometry, lane_id: str) -> int:
    """Index into ``geometry.edges`` of the normal edge that owns ``lane_id`` (or, for an internal lane,
    of the edge driven just before it)."""
    try:
        i = geometry.lanes.index(lane_id)
    except ValueError:
        raise NetworkError(f"lane {lane_id!r} is not part of this network's driving path") from None
    return sum(1 for lane in geometry.lanes[: i + 1] if not lane.startswith(":")) - 1  # lanes[0] is normal


def _read_chain(net_file: Path | str):
    """Follow the single-lane path from the first normal edge; return (edges, lanes, lengths, closed)."""
    net = netxml.read_net(net_file, with_internal=True)
    normal = net.normal_edges()
    if not normal:
        raise NetworkError(f"{net_file}: no edges")
    for e in normal:
        if len(e.lanes) != 1:
            raise NetworkError(f"{net_file}: edge {e.id!r} has {len(e.lanes)} lanes, expected 1")
    if "E0" in net.edges and net.edges["E0"].is_normal:
        first = net.edges["E0"]
    else:  # no E0: a straight road starts at the edge nobody drives into; otherwise take the smallest id
        heads = [e for e in normal if not e.incoming]
        first = heads[0] if heads else min(normal, key=lambda e: e.id)

    edges: list[str] = []
    lanes: list[str] = []
    lengths: list[float] = []
    lane = first.lanes[0]
    closed = False
    for _ in range(10 * len(net.edges) + 10):
        edge = net.lane_edge[lane]
        if not lane.startswith(":"):
            if edge == first.id and edges:
                closed = True
                break
            edges.append(edge)
        lanes.append(lane)
        lengths.append(net.lane_length[lane])
        outgoing = net.lane_outgoing[lane]
        if not outgoing:
            break
        if len(outgoing) != 1:
            raise NetworkError(f"{net_file}: lane {lane!r} has {len(outgoing)} successors, expected 1")
        conn = outgoing[0]
        lane = conn.via if conn.via else conn.to_lane
        if lane not in net.lane_edge:
            raise NetworkError(f"{net_file}: lane {conn.from_lane!r} leads to lane {lane!r}, which the network "
                               f"does not have")
    else:
        raise NetworkError(f"{net_file}: the lane path from {first.id!r} neither ends nor closes")
    if len(edges) != len(normal):
        raise NetworkError(f"{net_file}: the path from {first.id!r} visits {len(edges)} of {len(normal)} edges")
    return tuple(edges), tuple(lanes), tuple(lengths), closed


def ring_geometry(net_file: Path | str) -> RingGeometry:
    """Read a single-lane ring network (all lanes, internal ones included)."""
    edges, lanes, lengths, closed = _read_chain(net_file)
    if not closed:
        raise NetworkError(f"{net_file}: not a ring, the path from {edges[0]!r} ends at {edges[-1]!r}")
    return RingGeometry(edges=edges, lanes=lanes, lane_lengths=lengths, lap_length=math.fsum(lengths))


def straight_geometry(net_file: Path | str) -> StraightGeometry:
    """Read a single-lane straight (open) road network."""
    edges, lanes, lengths, closed = _read_chain(net_file)
    if closed:
        raise NetworkError(f"{net_file}: a ring, not a straight road")
    return StraightGeometry(edges=edges, lanes=lanes, lane_lengths=lengths, length=math.fsum(lengths))


def route_edges(geometry: RingGeometry | StraightGeometry) -> list[str]:
    """Normal edge ids of one pass (one lap of a ring, the whole straight road), starting on ``edges[0]``.

    For a ring, use it as ``<route edges="..." repeat="K"/>`` in a route file, or repeat it with
    :func:`ring_route_edges` for ``libsumo.route.add`` (which has no ``repeat``).
    """
    return list(geometry.edges)


def ring_route_edges(geometry: RingGeometry, laps: int, start_edge_index: int = 0) -> list[str]:
    """Edge ids for ``laps`` laps starting on ``geometry.edges[start_edge_index]``, for ``libsumo.route.add``.

    A vehicle inserted anywhere on the start edge can drive ``laps`` full laps before its route ends.
    """
    n = len(geometry.edges)
    if not isinstance(laps, int) or laps < 1:
        raise NetworkError(f"laps must be an integer >= 1, got {laps!r}")
    if not isinstance(start_edge_index, int) or not 0 <= start_edge_index < n:
        raise NetworkError(f"start_edge_index must be an integer in [0, {n - 1}], got {start_edge_index!r}")
    lap = list(geometry.edges[start_edge_index:]) + list(geometry.edges[:start_edge_index])
    return lap * laps


# --------------------------------------------------------------------------------------------------
# building


def _check(name: str, value, lo, hi, unit: str = "") -> None:
    """Raise NetworkError naming ``name`` and the closed range [lo, hi] if value is not a finite number in it."""
    u = f" {unit}" if unit else ""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and lo <= value <= hi
    if not ok:
        raise NetworkError(f"{name} must be in [{lo:g}, {hi:g}]{u}, got {value!r}")


def net_stem(out: Path) -> str:
    """NAME of an output path ``out`` = .../NAME.net.xml; NetworkError for any other name."""
    if not out.name.endswith(".net.xml") or out.name == ".net.xml":
        raise NetworkError(f"out must be a file name ending in .net.xml, got {str(out)!r}")
    return out.name[: -len(".net.xml")]


def _xml_attr(value: str) -> str:
    return value.replace("&", "&amp;").replace('"', "&quot;").replace("<", "&lt;")


def _netconvert(workdir: Path, stem: str) -> None:
    """Run netconvert in ``workdir`` on STEM.nod.xml + STEM.edg.xml -> STEM.net.xml (relative names,
    so the configuration block in the net names the sources as they will sit beside it)."""
    cmd = [netconvert_binary(), "-n", f"{stem}.nod.xml", "-e", f"{stem}.edg.xml", "-o", f"{stem}.net.xml",
           *NETCONVERT_OPTIONS]
    proc = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True)
    if proc.returncode != 0:
        tail = " | ".join((proc.stderr or proc.stdout).strip().splitlines()[-3:])
        raise NetconvertError(f"netconvert failed (exit {proc.returncode}): {tail}")


@contextlib.contextmanager
def _workspace(out: Path):
    """(temporary folder beside ``out``, file stem): netconvert works there, nothing reaches ``out`` on error."""
    out = Path(out)
    stem = net_stem(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(dir=out.parent, prefix=hidden_prefix(out.parent, stem)) as tmp:
        yield Path(tmp), stem


def _publish(workdir: Path, stem: str, out: Path) -> None:
    """Move the sources first and the network last, each with an atomic os.replace."""
    for suffix in (".nod.xml", ".edg.xml", ".net.xml"):
        os.replace(workdir / f"{stem}{suffix}", out.parent / f"{stem}{suffix}")


def _write_straight_sources(workdir: Path, stem: str, length: float, speed: float) -> None:
    (workdir / f"{stem}.nod.xml").write_text(
        "<nodes>\n"
        '    <node id="J0" x="0.000000" y="0.000000"/>\n'
        f'    <node id="J1" x="{length:.6f}" y="0.000000"/>\n'
        "</nodes>\n"
    )
    (workdir / f"{stem}.edg.xml").write_text(
        "<edges>\n"
        f'    <edge id="E0" from="J0" to="J1" numLanes="1" speed="{speed:.6f}"/>\n'
        "</edges>\n"
    )


def build_straight(length: float, out: Path, *, speed: float = 50.0) -> Path:
    """Build a single-lane straight road of ``length`` m (one edge ``E0`` from J0 to J1, along +x).

    ``speed`` is the lane speed limit [m/s]. Writes ``out`` (``NAME.net.xml``) and its sources
    ``NAME.nod.xml``, ``NAME.edg.xml`` beside it; nothing is written if an argument is invalid or
    netconvert fails. Returns ``out``.
    """
    _check("length", length, *LENGTH_RANGE, "m")
    _check("speed", speed, *SPEED_RANGE, "m/s")
    out = Path(out)
    with _workspace(out) as (work, stem):
        _write_straight_sources(work, stem, float(length), float(speed))
        _netconvert(work, stem)
        got = straight_geometry(work / f"{stem}.net.xml").length
        if abs(got - length) > 10.0 ** -PRECISION * 10:
            raise NetconvertError(f"netconvert made a road of {got} m instead of {length} m")
        _publish(work, stem, out)
    return out


def _write_ring_sources(workdir: Path, stem: str, radius: float, n_edges: int, speed: float) -> None:
    """Nodes J0..J{n-1} on a circle of ``radius`` m; edge Ek from Jk to J{k+1} with an arc ``shape``."""
    per_edge = max(4, math.ceil(2.0 * math.pi / n_edges / MAX_SEGMENT_ANGLE))

    def point(angle: float) -> tuple[float, float]:
        # round first so that no coordinate is written as "-0.000000"
        return round(radius * math.cos(angle), 6) + 0.0, round(radius * math.sin(angle), 6) + 0.0

    nodes = ["<nodes>"]
    for k in range(n_edges):
        x, y = point(2.0 * math.pi * k / n_edges)
        nodes.append(f'    <node id="J{k}" x="{x:.6f}" y="{y:.6f}" type="priority"/>')
    nodes.append("</nodes>\n")
    edges = ["<edges>"]
    for k in range(n_edges):
        pts = (point(2.0 * math.pi * (k + s / per_edge) / n_edges) for s in range(per_edge + 1))
        shape = " ".join(f"{x:.6f},{y:.6f}" for x, y in pts)
        edges.append(f'    <edge id="E{k}" from="J{k}" to="J{(k + 1) % n_edges}" numLanes="1" '
                     f'speed="{speed:.6f}" shape="{_xml_attr(shape)}"/>')
    edges.append("</edges>\n")
    (workdir / f"{stem}.nod.xml").write_text("\n".join(nodes))
    (workdir / f"{stem}.edg.xml").write_text("\n".join(edges))


def build_ring(circumference: float, out: Path, *, n_edges: int = 4, speed: float = 50.0,
               tol: float = 1e-3) -> Path:
    """Build a single-lane ring whose driven lap length equals ``circumference`` m within ``tol`` m.

    The lap is ``n_edges`` arc edges plus one internal lane per junction (module docstring). The node
    radius R is found by secant iteration on  f(R) = L(R) - circumference, starting from
    R0 = circumference / (2 pi) - LANE_WIDTH / 2 (L is almost exactly 2 pi (R + LANE_WIDTH/2)).
    ``speed`` is the lane speed limit [m/s]. Writes ``out`` (``NAME.net.xml``) and ``NAME.nod.xml``,
    ``NAME.edg.xml`` beside it; nothing is written on invalid input, netconvert failure or
    non-convergence. Returns ``out``.
    """
    _check("circumference", circumference, *CIRCUMFERENCE_RANGE, "m")
    if not isinstance(n_edges, int) or isinstance(n_edges, bool):
        raise NetworkError(f"n_edges must be an integer in [{N_EDGES_RANGE[0]}, {N_EDGES_RANGE[1]}], got {n_edges!r}")
    _check("n_edges", n_edges, *N_EDGES_RANGE)
    _check("speed", speed, *SPEED_RANGE, "m/s")
    _check("tol", tol, *TOL_RANGE, "m")
    out = Path(out)
    with _workspace(out) as (work, stem):

        def residual(radius: float) -> float:
            _write_ring_sources(work, stem, radius, n_edges, float(speed))
            _netconvert(work, stem)
            return ring_geometry(work / f"{stem}.net.xml").lap_length - circumference

        r0 = circumference / (2.0 * math.pi) - LANE_WIDTH / 2.0
        f0 = residual(r0)
        r1 = r0 - f0 / (2.0 * math.pi)  # Newton step with dL/dR ~ 2 pi
        for _ in range(MAX_ITERATIONS):
            f1 = residual(r1)
            if abs(f1) <= tol:
                break
            slope = (f1 - f0) / (r1 - r0) if r1 != r0 else 2.0 * math.pi
            if not math.isfinite(slope) or slope <= 0.0:
                slope = 2.0 * math.pi
            r0, f0, r1 = r1, f1, r1 - f1 / slope
        else:
            raise NetconvertError(f"lap length did not converge to {circumference} m within tol = {tol} m "
                                  f"after {MAX_ITERATIONS} netconvert runs (last residual {f1:.3g} m)")
        _publish(work, stem, out)  # the files of the last (converged) run
    return out
