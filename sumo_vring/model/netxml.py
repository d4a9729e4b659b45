"""A SUMO ``.net.xml``'s road graph, read with ElementTree: edges, their lanes and the connections between them.

What :mod:`sumo_vring.model.networks` and :func:`sumo_vring.scenario.sumo_files.check_demand` need of a network,
read as sumolib's ``sumolib.net.readNet(file, withInternal=...)`` reads it (the same edges, lanes, lane lengths,
connections in file order and via lanes; ``tests/test_netxml.py`` compares the two on SUMO's own networks),
without sumolib's import (~80 ms of CPU, paid by every command: urllib, http and email come with it) and
without what nobody here reads (shapes, junctions, traffic lights, foes).

* Edges: ``function = ""`` (normal), and with ``with_internal`` also ``internal``, ``crossing`` and
  ``walkingarea``; macro connectors (``function = "connector"``) never. A lane's index is its place in its edge.
* Connections: each ``<connection>`` between two edges read (one from or to an edge not read, such as a
  pedestrian crossing without ``with_internal``, is left out); ``via``, the internal lane it runs through
  (``""``: none).

Units: lengths in m.
"""

from __future__ import annotations

import gzip
import os
import xml.etree.ElementTree as ET
from collections import deque
from dataclasses import dataclass, field

#: the ``function`` of the junction-internal edges (internal lanes, pedestrian crossings and walking areas)
INTERNAL_FUNCTIONS = ("internal", "crossing", "walkingarea")


@dataclass(frozen=True)
class Connection:
    from_lane: str
    to_lane: str
    via: str           #: the internal lane the connection runs through, "" for none


@dataclass
class Edge:
    id: str
    function: str                                   #: "" for a normal edge
    lanes: list[str] = field(default_factory=list)  #: lane ids by index
    outgoing: dict[str, list[Connection]] = field(default_factory=dict)   #: next edge -> its connections
    incoming: dict[str, list[Connection]] = field(default_factory=dict)   #: previous edge -> its connections

    @property
    def is_normal(self) -> bool:
        return self.function == ""


@dataclass
class Net:
    """A network's edges (file order) and lanes; ``lane_length`` [m] and ``lane_outgoing`` by lane id."""

    edges: dict[str, Edge] = field(default_factory=dict)
    lane_edge: dict[str, str] = field(default_factory=dict)
    lane_length: dict[str, float] = field(default_factory=dict)
    lane_outgoing: dict[str, list[Connection]] = field(default_factory=dict)

    def normal_edges(self) -> list[Edge]:
        return [e for e in self.edges.values() if e.is_normal]

    def edge_length(self, edge: str) -> float:
        """An edge's length [m]: its first lane's (as sumolib's ``Edge.getLength``)."""
        return self.lane_length[self.edges[edge].lanes[0]]

    def reachable(self, start: str, goal: str) -> bool:
        """Whether some sequence of connected edges leads from edge ``start`` to edge ``goal`` (itself: yes);
        the question sumolib's ``getShortestPath`` answers with a path or None, any vClass."""
        seen, todo = {start}, deque([start])
        while todo:
            e = todo.popleft()
            if e == goal:
                return True
            for nxt in self.edges[e].outgoing:
                if nxt not in seen:
                    seen.add(nxt)
                    todo.append(nxt)
        return False


def parse(file: str | os.PathLike) -> ET.Element:
    """The root element of an XML file, gzip-compressed or not (SUMO reads ``.net.xml.gz`` too)."""
    with open(file, "rb") as fh:
        gzipped = fh.read(2) == b"\x1f\x8b"
    if gzipped:
        with gzip.open(file, "rb") as fh:
            return ET.parse(fh).getroot()
    return ET.parse(file).getroot()


def read_net(source: str | os.PathLike | ET.Element, *, with_internal: bool) -> Net:
    """The road graph (see the module docstring) of a network file, or of its root element already parsed
    (:func:`parse`). A connection naming an edge or lane the network does not have raises ValueError; an
    unreadable file ET.ParseError or OSError (a broken gzip stream: OSError or EOFError)."""
    root = source if isinstance(source, ET.Element) else parse(source)
    net = Net()
    skipped: set[str] = set()   # edges not read: their connections are not either
    for el in root.iter("edge"):
        function = el.get("function", "")
        if not (function == "" or (with_internal and function in INTERNAL_FUNCTIONS)):
            if function in ("crossing", "walkingarea", "connector"):
                skipped.add(el.get("id", ""))
            continue
        edge = net.edges[el.get("id", "")] = Edge(el.get("id", ""), function)
        for lane in el.iter("lane"):
            lid = lane.get("id", "")
            edge.lanes.append(lid)
            net.lane_edge[lid] = edge.id
            net.lane_length[lid] = _length(lane)
            net.lane_outgoing[lid] = []
    for el in root.iter("connection"):
        a, b = el.get("from", ""), el.get("to", "")
        if (a.startswith(":") and not with_internal) or a in skipped or b in skipped:
            continue
        if a not in net.edges or b not in net.edges:
            missing = b if a in net.edges else a
            raise ValueError(f"connection from {a!r} to {b!r}: the network has no edge {missing!r}")
        from_lane, to_lane = _lane(net.edges[a], el.get("fromLane")), _lane(net.edges[b], el.get("toLane"))
        conn = Connection(from_lane, to_lane, el.get("via", ""))
        net.edges[a].outgoing.setdefault(b, []).append(conn)
        net.lane_outgoing[from_lane].append(conn)
        net.edges[b].incoming.setdefault(a, []).append(conn)
        via_edge = net.lane_edge.get(conn.via)
        if via_edge is not None:
            net.edges[via_edge].incoming.setdefault(a, []).append(Connection(from_lane, conn.via, ""))
    return net


def _length(lane: ET.Element) -> float:
    try:
        return float(lane.get("length", ""))
    except ValueError:
        raise ValueError(f"lane {lane.get('id', '')!r}: length {lane.get('length')!r} is not a number") from None


def _lane(edge: Edge, index: str | None) -> str:
    try:
        return edge.lanes[int(index or "")]
    except (ValueError, IndexError):
        raise ValueError(f"edge {edge.id!r} has no lane {index!r}") from None
