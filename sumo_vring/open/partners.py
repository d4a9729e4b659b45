"""Connected vehicles behind a CAV in the open world: chosen by a rule, then followed by vehicle id.

A connected vehicle is a vehicle, not a position. With ``follow = true`` (the default) a CAV keeps each of its
connected vehicles, by id, while that vehicle is *behind* it within ``range``: its road distance behind
(below) is in [0, range], on any lane, however many vehicles pass it or it passes. A connected vehicle that
leaves (arrives, overtakes the CAV, falls more than ``range`` behind, or takes a road that does not lead to the
CAV's) is re-acquired in the same step by the type's ``pick`` rule (``behind = N``: the N-th candidate, nearest
first; a list ``[5, 10]``: one per gain; a candidate already held by another term of the same rule is skipped;
a list of picks, ``pick = ["cav", "cav-ahead"]`` with ``behind = [1, 1]``, gives each term its own rule):

* ``pick = "lane"``: the N-th vehicle behind on the CAV's own lane (SUMO's ``getFollower`` walked N times, as
  :meth:`sumo_vring.open.loop.OpenLoop._behind` does; ``follow = false``: found anew every step, the
  behaviour before this option existed);
* ``pick = "edge"``: the N-th vehicle behind on any lane, nearest first by road distance;
* ``pick = "distance"``: the N-th nearest vehicle at least ``at_least`` = D m behind (rear to rear), any lane;
* ``pick = "cav"``: the N-th CAV behind (any lane), so that several CAVs and the humans between them close
  one virtual ring (:mod:`sumo_vring.analysis.platoon_ring` gives its stability);
* ``pick = "cav-ahead"``: the N-th CAV *ahead* (any lane, nearest first), the roles swapped: the CAV is behind
  its partner by the same road distance, in [0, range]; followed by id while it stays ahead within range
  (``platoon_ring``'s ``ahead``: a feedforward term).

Road distance behind (rear to rear) of a vehicle x behind the CAV c: on c's edge (any lane) it is
(p_c - l_c) - (p_x - l_x) with SUMO's lane positions p (front bumpers) and lengths l; on an edge E leading
into c's edge (through junction-internal edges, every branch of a merge) it is
p_c - l_c + d(E) + (L_E - p_x) + l_x, where d(E) is the shortest road length from E's end to the start of c's
edge and L_E the length of E's first lane. Candidates are searched over c's edge and the edges upstream of it
while d(E) <= range.
"""

from __future__ import annotations

from operator import sub
from typing import Any, Callable, Sequence


class RoadBehind:
    """Road distances behind a vehicle, over the network's edges (see the module docstring).

    ``api`` is the running libsumo (or traci); per step the caller calls :meth:`new_step`; edges and edge
    vehicle lists are then asked of SUMO at most once per vehicle (edge) and step; ``position(vid)`` is the
    caller's lane position of the step, read once per vehicle and step (the adapter's ``Walks.position``,
    shared with the leader and follower walks; ``positions(ids)`` the same of many, ``Walks.positions``);
    ``lanes()`` the step's lanes it read, whose edges
    (``edge_of[lane]``, as getRoadID answers) replace getRoadID."""

    def __init__(self, api: Any, fn: Any, position: Callable[[str], float],
                 lanes: Callable[[], dict[str, str]] | None = None, edge_of: Any = None,
                 positions: Callable[[Sequence[str]], list[float]] | None = None):
        self.api, self.fn, self.position, self.lanes, self.edge_of = api, fn, position, lanes, edge_of
        self.positions = positions or (lambda ids: list(map(position, ids)))
        self._pred: dict[str, set[str]] | None = None
        self._length: dict[str, float] = {}
        self._upstream: dict[tuple[str, float], dict[str, float]] = {}
        self.new_step()

    def new_step(self) -> None:
        self._lane: dict[str, str] = self.lanes() if self.lanes is not None else {}
        self._road: dict[str, str] = {}
        self._on_edge: dict[str, tuple[str, ...]] = {}
        self._rears: dict[str, tuple[tuple[str, ...], list[float]]] = {}

    # ------------------------------------------------------------------------------------------------------
    def _network(self) -> dict[str, set[str]]:
        """edge -> the edges that lead straight into it (junction-internal edges included), built once."""
        if self._pred is None:
            pred: dict[str, set[str]] = {}
            lane_api = self.api.lane
            for lane in lane_api.getIDList():
                edge = lane_api.getEdgeID(lane)
                self._length.setdefault(edge, lane_api.getLength(lane))
                for link in lane_api.getLinks(lane):
                    succ, via = link[0], link[4] if len(link) > 4 else ""
                    succ_edge = lane_api.getEdgeID(succ)
                    if via:
                        via_edge = lane_api.getEdgeID(via)
                        pred.setdefault(via_edge, set()).add(edge)
                        pred.setdefault(succ_edge, set()).add(via_edge)
                    else:
                        pred.setdefault(succ_edge, set()).add(edge)
            self._pred = pred
        return self._pred

    def upstream(self, edge: str, limit: float) -> dict[str, float]:
        """edge -> d(E), the shortest road length from E's end to the start of ``edge``, for every edge upstream
        with d(E) <= limit (``edge`` itself: 0; cached per edge and limit)."""
        key = (edge, limit)
        got = self._upstream.get(key)
        if got is not None:
            return got
        pred = self._network()
        out = {edge: 0.0}
        frontier = [(0.0, edge)]
        while frontier:
            frontier.sort()
            d, e = frontier.pop(0)
            if d > out.get(e, float("inf")):
                continue
            for p in pred.get(e, ()):
                dp = d if e == edge else d + self._length.get(e, 0.0)
                if p == edge or dp > limit or dp >= out.get(p, float("inf")):
                    continue
                out[p] = dp
                frontier.append((dp, p))
        self._upstream[key] = out
        return out

    def road(self, vid: str) -> str:
        r = self._road.get(vid)
        if r is None:
            lane = self._lane.get(vid)
            r = self._road[vid] = self.edge_of[lane] if lane is not None else self.fn.get_road(vid)
        return r

    def vehicles_on(self, edge: str) -> tuple[str, ...]:
        on = self._on_edge.get(edge)
        if on is None:
            on = self._on_edge[edge] = tuple(self.fn.edge_vehicles(edge))
        return on

    def distance(self, cav: str, x: str, up: dict[str, float], length: Callable[[str], float]) -> float | None:
        """Road distance of ``x`` behind ``cav`` (rear to rear, m; negative: ahead on the same edge), None when
        ``x``'s edge is not in ``up`` (the edges upstream of the CAV's within the limit)."""
        e_x = self.road(x)
        d_e = up.get(e_x)
        if d_e is None:
            return None
        rear_c = self.position(cav) - length(cav)
        e_c = self.road(cav)
        if e_x == e_c:
            return rear_c - (self.position(x) - length(x))
        return rear_c + d_e + self._length.get(e_x, 0.0) - (self.position(x) - length(x))

    def ahead(self, cav: str, limit: float, length: Callable[[str], float],
              candidates: Any) -> list[tuple[float, str]]:
        """Every vehicle of ``candidates`` that ``cav`` is behind within ``limit`` m (road distance rear to rear,
        any lane; :meth:`distance` with the roles swapped), nearest first."""
        out: list[tuple[float, str]] = []
        for x in candidates:
            if x == cav:
                continue
            d = self.distance(x, cav, self.upstream(self.road(x), limit), length)
            if d is not None and 0.0 <= d <= limit:
                out.append((float(d), x))
        out.sort()
        return out

    def _edge_rears(self, edge: str, length: Callable[[str], float]) -> tuple[tuple[str, ...], list[float]]:
        """The vehicles on ``edge`` and their rear positions p - l this step [m] (once per edge and step; plain
        lists: an edge holds a few vehicles, where numpy's per-call cost would exceed the arithmetic)."""
        on = self.vehicles_on(edge)
        got = self._rears[edge] = (on, list(map(sub, self.positions(on), map(length, on))) if on else [])
        return got

    def behind(self, cav: str, limit: float, length: Callable[[str], float],
               keep: Callable[[str], bool] | None = None) -> list[tuple[float, str]]:
        """Every vehicle behind ``cav`` within ``limit`` m (road distance, any lane), nearest first; with
        ``keep`` only those it accepts."""
        e_c = self.road(cav)
        up = self.upstream(e_c, limit)
        rear_c = self.position(cav) - length(cav)
        rears_of, edge_length = self._rears.get, self._length.get
        out: list[tuple[float, str]] = []
        for e, d_e in up.items():
            on, rears = rears_of(e) or self._edge_rears(e, length)
            if not on:
                continue
            base = rear_c if e == e_c else rear_c + d_e + edge_length(e, 0.0)   # d = base - rear, as rear_c - ...
            for x, r in zip(on, rears):
                d = base - r
                if 0.0 <= d <= limit and x != cav and (keep is None or keep(x)):
                    out.append((d, x))
        out.sort()
        return out


class Partners:
    """The connected vehicles of every CAV, chosen and followed as the module docstring says.

    ``lane_walk(vid, positions, last, range)`` is the lane rule's walk (the loop's); ``is_cav(vid)`` says whether a
    present vehicle is a CAV; ``present`` is the loop's id -> index map; ``length(vid)`` a vehicle's length."""

    def __init__(self, road: RoadBehind, lane_walk: Callable[..., list[str]], is_cav: Callable[[str], bool],
                 present: Callable[[], dict[str, int]], length: Callable[[str], float]):
        self.road, self.lane_walk, self.is_cav, self.present, self.length = road, lane_walk, is_cav, present, length
        self.held: dict[str, list[str]] = {}
        self.k = -1
        self.done: dict[str, list[str]] = {}

    def of(self, k: int, vid: str, c: Any, look: float) -> list[str]:
        """The connected vehicles of ``vid`` at step ``k`` ("" for a term with none), once per vehicle and step."""
        if k != self.k:
            self.k, self.done = k, {}
            self.road.new_step()
        got = self.done.get(vid)
        if got is not None:
            return got
        positions = c.positions
        if not c.follow:
            got = self._candidates(vid, c, look, positions)
        else:
            got = self._followed(vid, c, look, positions)
        self.done[vid] = got
        return got

    def _followed(self, vid: str, c: Any, look: float, positions: tuple[int, ...]) -> list[str]:
        held = self.held.get(vid) or [""] * len(positions)
        present = self.present()
        rng = c.range
        up = None
        picks = c.picks
        for j, p in enumerate(held):
            if not p:
                continue
            if p not in present:
                held[j] = ""
                continue
            if picks[j] == "cav-ahead":   # the CAV is behind its partner
                d = self.road.distance(p, vid, self.road.upstream(self.road.road(p), look), self.length)
            else:
                if up is None:
                    up = self.road.upstream(self.road.road(vid), look)
                d = self.road.distance(vid, p, up, self.length)
            if d is None or not 0.0 <= d <= rng:
                held[j] = ""
        if not all(held):
            fresh = self._candidates(vid, c, look, positions, held)
            held = [p or q for p, q in zip(held, fresh)]
        self.held[vid] = held
        return list(held)

    def _candidates(self, vid: str, c: Any, look: float, positions: tuple[int, ...],
                    held: list[str] | None = None) -> list[str]:
        """The ``positions``-th candidates, each by its term's pick rule, skipping those ``held`` by a term of the
        same rule ("" where there are too few)."""
        picks = c.picks
        out = [""] * len(positions)
        for rule in dict.fromkeys(picks):
            terms = [j for j, r in enumerate(picks) if r == rule]
            taken = {held[j] for j in terms if held[j]} if held else set()
            got = self._by_rule(vid, rule, c, look, tuple(positions[j] for j in terms), taken)
            for j, x in zip(terms, got):
                out[j] = x
        return out

    def _by_rule(self, vid: str, rule: str, c: Any, look: float, positions: tuple[int, ...],
                 taken: set[str]) -> list[str]:
        """The ``positions``-th candidates by one pick rule, skipping ``taken``."""
        if rule == "lane":
            found = self.lane_walk(vid, positions, max(positions), c.range, look)
            return ["" if x in taken else x for x in found]
        if rule == "cav-ahead":
            near = self.road.ahead(vid, min(c.range, look), self.length, filter(self.is_cav, self.present()))
        else:
            near = self.road.behind(vid, min(c.range, look), self.length, self.is_cav if rule == "cav" else None)
        if rule == "distance":
            near = [(d, x) for d, x in near if d >= c.at_least]
        order = [x for _, x in near if x not in taken]
        return [order[n - 1] if n <= len(order) else "" for n in positions]

    def forget(self, vid: str) -> None:
        self.held.pop(vid, None)
