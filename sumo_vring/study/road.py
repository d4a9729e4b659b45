"""The study's road: the main road's lanes followed through the network's connections, from the SUMO files."""

from __future__ import annotations

import statistics
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence


from sumo_vring.study.names import StudyError


@dataclass(frozen=True)
class Road:
    """The main road of the study, read from the SUMO network and additional files.

    ``starts[i]`` is the road coordinate [m] of edge ``edges[i]``'s start: the lengths of the edges before it
    plus the junction lanes between them (so that a vehicle departing at the start of the first edge has its
    route position as road coordinate). ``tracks`` are the road's lanes followed through the connections
    between consecutive edges (``up_0 -> acc_1 -> down_0``; the acceleration lane ``acc_0`` is a track of its
    own); a heatmap panel each. ``upstream``: the edges before the first one another edge joins (the merge),
    where ``speed_std`` is measured. ``detectors``: the induction loops on the last edge, whose counts give the
    throughput; SUMO writes them to ``detector_files`` (base names, in the run folder). Without any, the
    throughput is the vehicles leaving the last edge, from the run's own records. ``merges``: the road edges
    another edge joins (marked in the figures)."""

    edges: tuple[str, ...]
    starts: tuple[float, ...]
    length: float
    tracks: tuple[tuple[str, ...], ...]
    upstream: tuple[str, ...]
    detectors: tuple[str, ...]
    detector_files: tuple[str, ...]
    merges: tuple[str, ...] = ()

    @property
    def throughput_source(self) -> str:
        """How the throughput is measured (study.json's ``throughput``)."""
        if self.detectors:
            return f"induction loops {','.join(self.detectors)} on {self.edges[-1]}"
        return f"vehicles leaving edge {self.edges[-1]} (the run's records)"

    def lane_track(self) -> dict[str, int]:
        return {lane: k for k, lanes in enumerate(self.tracks) for lane in lanes}

    def track_label(self, k: int) -> str:
        return " / ".join(self.tracks[k])


def _xml(path: str, what: str) -> ET.Element:
    try:
        return ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise StudyError(f"{what} {path!r}: cannot be read: {exc}") from None


def road_of(sc, edges: Sequence[str]) -> Road:
    """The :class:`Road` along ``edges`` of an open scenario's network (StudyError naming --road)."""
    edges = tuple(edges)
    flag = f"--road {','.join(edges)}"
    if not edges or any(not e for e in edges):
        raise StudyError(f"{flag}: must list the main road's edges in driving order, e.g. up,acc,down")
    if len(set(edges)) != len(edges):
        raise StudyError(f"{flag}: an edge is listed twice")
    net = _xml(sc.sumo.net, "sumo net")
    lanes: dict[str, list[tuple[int, str, float]]] = {}
    lane_len: dict[str, float] = {}
    for e in net.iter("edge"):
        for ln in e.iter("lane"):
            lane_len[ln.get("id", "")] = float(ln.get("length", 0.0))
        if e.get("function") != "internal":
            lanes[e.get("id", "")] = [(int(ln.get("index", 0)), ln.get("id", ""), float(ln.get("length", 0.0)))
                                      for ln in e.iter("lane")]
    missing = [e for e in edges if e not in lanes]
    if missing:
        raise StudyError(f"{flag}: the network {Path(sc.sumo.net).name} has no edge {missing[0]!r}")
    conns = [c.attrib for c in net.iter("connection") if not c.get("from", "").startswith(":")]
    starts = [0.0]
    links: list[tuple[str, str]] = []
    for a, b in zip(edges, edges[1:]):
        between = [c for c in conns if c.get("from") == a and c.get("to") == b]
        if not between:
            raise StudyError(f"{flag}: no connection from edge {a!r} to {b!r} in {Path(sc.sumo.net).name}")
        via = [lane_len.get(c.get("via", ""), 0.0) for c in between]
        starts.append(starts[-1] + max(x[2] for x in lanes[a]) + statistics.median(via))
        links += [(f"{a}_{c.get('fromLane')}", f"{b}_{c.get('toLane')}") for c in between]
    length = starts[-1] + max(x[2] for x in lanes[edges[-1]])
    # tracks: lanes joined by connections (union-find), ordered by their lane index on the widest edge
    parent = {ln: ln for e in edges for _, ln, _ in lanes[e]}

    def find(x: str) -> str:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for a, b in links:
        if a in parent and b in parent:
            parent[find(a)] = find(b)
    order = {ln: (i, idx) for i, e in enumerate(edges) for idx, ln, _ in lanes[e]}
    widest = max(range(len(edges)), key=lambda i: (len(lanes[edges[i]]), -i))
    groups: dict[str, list[str]] = {}
    for ln in sorted(parent, key=lambda x: order[x]):
        groups.setdefault(find(ln), []).append(ln)

    def rank(members: list[str]) -> tuple:
        on_widest = [order[m][1] for m in members if order[m][0] == widest]
        return (0, -on_widest[0]) if on_widest else (1, order[members[0]])

    tracks = tuple(tuple(m) for m in sorted(groups.values(), key=rank))   # leftmost lane first
    # upstream: the edges before the first road edge that a non-road edge joins
    joined = next((i for i, e in enumerate(edges) if i > 0 and
                   any(c.get("to") == e and c.get("from") not in edges for c in conns)), len(edges))
    # throughput detectors: induction loops on the last edge
    dets, files = [], []
    for file in sc.sumo.additional:
        for el in _xml(file, "sumo additional file").iter():
            if el.tag in ("inductionLoop", "e1Detector") and el.get("lane", "").rpartition("_")[0] == edges[-1]:
                dets.append(el.get("id", ""))
                if el.get("file"):
                    files.append(Path(el.get("file")).name)
    if dets and not files:
        raise StudyError(f"{flag}: the induction loops on {edges[-1]!r} write no file (file attribute)")
    merges = tuple(e for i, e in enumerate(edges) if i > 0 and
                   any(c.get("to") == e and c.get("from") not in edges for c in conns))
    return Road(edges=edges, starts=tuple(starts), length=length, tracks=tracks, upstream=edges[:joined],
                detectors=tuple(dets), detector_files=tuple(sorted(set(files))), merges=merges)


def main_road(sc) -> Road:
    """The main road found in the network: the longest path (by length, along the connections, no U-turns) of
    the network's highest-capacity edges. An edge's capacity is lanes x speed limit (the flow at a fixed time
    gap); for each capacity c that an edge has, the longest path of edges of capacity >= c is found, and the
    road is the one with the largest c x length (a long path of wide, fast edges; not the one widest edge).
    Cycles are cut where a depth-first search meets them."""
    import sys
    net = _xml(sc.sumo.net, "sumo net")
    info: dict[str, tuple[float, float, str, str]] = {}
    for e in net.iter("edge"):
        if e.get("function") == "internal":
            continue
        lanes = list(e.iter("lane"))
        if not lanes:
            continue
        length = max(float(ln.get("length", 0.0)) for ln in lanes)
        cap = sum(float(ln.get("speed", 13.89)) for ln in lanes)
        info[e.get("id", "")] = (cap, length, e.get("from", ""), e.get("to", ""))
    nxt: dict[str, set[str]] = {e: set() for e in info}
    for c in net.iter("connection"):
        a, b = c.get("from", ""), c.get("to", "")
        if a in info and b in info and info[a][2] != info[b][3]:      # not a U-turn back to where a began
            nxt[a].add(b)
    if not info:
        raise StudyError(f"sumo net {sc.sumo.net!r}: has no edges for a road")
    best: tuple[float, float, list[str]] | None = None
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 4 * len(info) + 100))
    try:
        for cap in sorted({v[0] for v in info.values()}, reverse=True):
            keep = {e for e, v in info.items() if v[0] >= cap - 1e-9}
            memo: dict[str, tuple[float, list[str]]] = {}
            active: set[str] = set()

            def longest(e: str) -> tuple[float, list[str]]:
                if e in memo:
                    return memo[e]
                active.add(e)
                tail: tuple[float, list[str]] = (0.0, [])
                for b in sorted(nxt[e]):
                    if b in keep and b not in active:
                        cand = longest(b)
                        if cand[0] > tail[0]:
                            tail = cand
                active.discard(e)
                memo[e] = (info[e][1] + tail[0], [e] + tail[1])
                return memo[e]

            for e in sorted(keep):
                length, path = longest(e)
                score = cap * length
                if best is None or score > best[0] + 1e-9:
                    best = (score, length, path)
    finally:
        sys.setrecursionlimit(limit)
    return road_of(sc, best[2])
