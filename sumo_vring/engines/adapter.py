"""The one SUMO adapter of both modes: every per-vehicle libsumo/TraCI call and every SUMO quirk in one place.

The closed mode (:mod:`sumo_vring.engines.sumo`) and the open mode (:mod:`sumo_vring.open.loop`) both take their
getters, setters, headways, collision records and teleport counts from here.

SUMO's quirks, absorbed here (and nowhere else):

* **raw getters**: libsumo's raw ``_libsumo.vehicle_*`` functions cost half the ``libsumo.vehicle`` wrappers
  (~0.2 us a call); subscriptions measured slower to read and slow ``simulationStep`` down. Through TraCI
  (a socket round trip per call, ``--gui``) the wrappers are all there is (:class:`SumoCalls`);
* **getLeader's gap omits the follower's minGap**: our headway (the leader's rear to the follower's front)
  is ``gap + minGap`` (:func:`headway`); with no leader within the distance asked
  the raw libsumo getter answers ``("", -1)``, TraCI's ``None`` (both become ``("", -1.0)``);
  ``getLeader`` looks across junctions and lane ends along the route's next lanes only; for a vehicle with a
  vehicle ahead in its lane's list (``lane.getLastStepVehicleIDs``, rear to front) it answers that vehicle
  and (p_x - l_x) - p_f - minGap_f whatever the distance asked, so the same arithmetic answers it bit for bit
  (:meth:`Walks.leaders`; checked on 90 000 pairs of the shipped highway, SUMO 1.28); not with the sublane
  model (``--lateral-resolution``), where the lane's list does not say who is ahead;
* **a vehicle's lane** (``getLaneID``) is the lane whose ``getLastStepVehicleIDs`` lists it (checked on 126 000
  vehicles x steps): on a network with fewer lanes than vehicles the lanes' lists answer every vehicle's lane
  (:meth:`Walks.lanes`);
* **getFollower's gap** is (p_x - p_f) - l_x - minGap_f in lane positions p (front bumpers) and lengths l:
  the same arithmetic answers it from a lane's vehicle list bit for bit (:func:`follower_gap`);
* **positions**: SUMO's lane position is the front bumper; ``getDistance`` is an odometer since insertion, so
  a rear-bumper coordinate s = s(0) + odometer is continuous across ring laps, lane changes and internal lanes;
  ``departPos`` is therefore s(0) + length;
* **setSpeed persists** until the next ``setSpeed`` (or -1): a vehicle whose command did not change needs none;
  with speed mode 0 SUMO applies the speed exactly, with the ballistic update moving the vehicle by
  dt (v_k + v_{k+1}) / 2;
* **time 0**: vehicles added at time 0 appear after the first ``simulationStep``; our t = 0 is then;
* **collisions and teleports** are counted per step by SUMO (``getCollidingVehiclesIDList``,
  ``getStartingTeleportNumber``); runs set ``--collision.action warn`` so a collision is reported, not resolved.
"""

from __future__ import annotations

from itertools import repeat
from typing import Any, NamedTuple, Sequence

import numpy as np


def collision_record(k: int, dt: float, vehicle: str, leader: str, headway: float | None,
                     t0: float = 0.0) -> dict[str, Any]:
    """The collision record of every engine and mode: ``{time, vehicle, leader, headway}`` at step ``k``, the time
    rounded to 10 decimals (k dt is not exact in binary), the headway [m] (None when SUMO reports the collision
    and we measured none; leader "" when unknown); ``t0`` [s]: the time of step 0 (an open run's begin)."""
    return {"time": round(t0 + k * dt, 10), "vehicle": vehicle, "leader": leader,
            "headway": None if headway is None else float(headway)}


def headway(gap: Any, min_gap: Any) -> Any:
    """Our headway from getLeader's gap: SUMO's gap omits the follower's minGap (arrays or floats) [m]."""
    return gap + min_gap


def follower_gap(pos_ahead: float, pos_follower: float, length_ahead: float, min_gap_follower: float) -> float:
    """getFollower's gap from lane positions (front bumpers), bit for bit SUMO's own arithmetic [m]."""
    return pos_ahead - pos_follower - length_ahead - min_gap_follower


def lateral_resolution(api: Any) -> bool:
    """Whether the running SUMO uses the sublane model (``--lateral-resolution`` > 0)."""
    try:
        return float(api.simulation.getOption("lateral-resolution")) > 0.0
    except Exception:   # an API without getOption: assume it does, the lane lists are then not used
        return True


class SumoCalls:
    """The per-vehicle getters and setters both modes call: libsumo's raw functions where it has them, else
    the API's (TraCI) wrappers (see the module docstring)."""

    def __init__(self, api: Any):
        raw = getattr(api, "_libsumo", None)
        veh = api.vehicle
        self.raw = raw is not None

        def pick(name: str):
            return getattr(raw, f"vehicle_{name}", None) or getattr(veh, name)
        self.get_speed, self.get_distance, self.get_lane = pick("getSpeed"), pick("getDistance"), pick("getLaneID")
        self.get_road = pick("getRoadID")
        self.get_leader, self.get_follower = pick("getLeader"), pick("getFollower")
        if raw is None:   # TraCI's getLeader says None for no leader; the raw libsumo one ("", -1)
            self.get_leader = lambda vid, dist, get=veh.getLeader: get(vid, dist) or ("", -1.0)
        self.set_speed = pick("setSpeed")
        self.get_accel = pick("getAcceleration")
        self.lane_position = pick("getLanePosition")
        self.lane_vehicles = getattr(raw, "lane_getLastStepVehicleIDs", None) or api.lane.getLastStepVehicleIDs
        self.edge_vehicles = getattr(raw, "edge_getLastStepVehicleIDs", None) or api.edge.getLastStepVehicleIDs
        self.min_gap, self.length = pick("getMinGap"), pick("getLength")
        self._sim = api.simulation
        step = getattr(raw, "simulation_step", None)
        self.step = (lambda: step(0.0)) if step is not None else api.simulationStep

    def colliding(self) -> list[str]:
        """The vehicles SUMO reports colliding in the last step."""
        return list(self._sim.getCollidingVehiclesIDList())

    def teleports(self) -> int:
        """Teleports that started in the last step."""
        return int(self._sim.getStartingTeleportNumber())

    def departed(self) -> tuple[str, ...]:
        return tuple(self._sim.getDepartedIDList())

    def arrived(self) -> tuple[str, ...]:
        return tuple(self._sim.getArrivedIDList())


class Leaders(NamedTuple):
    """:meth:`Walks.leaders`' answer for n vehicles: each one's leader ("" none), SUMO's gap to it [m] (-1 none;
    the follower's minGap omitted) and the leader's index among the n vehicles (-1: not among them)."""

    ids: tuple[str, ...]
    gaps: np.ndarray
    rows: np.ndarray

    def pairs(self) -> list[tuple[str, float]]:
        """(leader, gap) per vehicle, as ``getLeader`` answers."""
        return list(zip(self.ids, self.gaps.tolist()))


#: a follower found in its lane's vehicle list farther than this asks SUMO's getFollower instead [m]
SAME_LANE_GAP = 500.0


class Walks:
    """SUMO's leader and follower walks of one step (both modes' vehicles ahead and behind), each SUMO answer
    asked once per vehicle and step. ``len_gap`` maps a vehicle in the network to (minGap, length) [m] (the
    caller keeps it); :meth:`new_step` starts a step with the leaders and lanes the caller already read."""

    def __init__(self, fn: SumoCalls, len_gap: dict[str, tuple[float, float]]):
        self.fn, self.len_gap = fn, len_gap
        self.all_lanes: tuple[str, ...] = ()   # every lane of the network (the caller sets it once SUMO runs)
        self.new_step({}, {})

    def new_step(self, leaders: dict[str, tuple[str, float]], lanes: dict[str, str]) -> None:
        self.lead_cache = leaders
        self.lane_of = lanes
        self.lane_list: dict[str, tuple[str, ...]] = {}
        self.lane_order: dict[str, tuple[tuple[str, ...], dict[str, int]]] = {}
        self.follow_cache: dict[float, dict[str, tuple[str, float]]] = {}   # per lookahead
        self.pos: dict[str, float] = {}   # lane positions read this step [m]
        self._lane_map: dict[str, str] | None = None

    def lanes(self, ids: list[str]) -> list[str]:
        """SUMO's ``getLaneID`` of every vehicle ``ids``: from the lanes' vehicle lists when the network has no
        more lanes than ``ids`` has vehicles or the lists were read this step (one call per lane instead of one
        per vehicle; a vehicle is in its lane's list), else, and for a vehicle in no list, getLaneID itself."""
        if self._lane_map is None and (not self.all_lanes or len(self.all_lanes) > len(ids)):
            return list(map(self.fn.get_lane, ids))
        if self._lane_map is None:
            lane_map: dict[str, str] = {}
            for lane in self.all_lanes:
                on = self._on(lane)
                if on:
                    lane_map.update(zip(on, repeat(lane)))
            self._lane_map = lane_map
        out = list(map(self._lane_map.get, ids))
        if None in out:
            for i in [i for i, x in enumerate(out) if x is None]:
                out[i] = self.fn.get_lane(ids[i])
        return out

    def _on(self, lane: str) -> tuple[str, ...]:
        """The lane's vehicles, rear to front (once per lane and step)."""
        on = self.lane_list.get(lane)
        if on is None:
            on = self.lane_list[lane] = tuple(self.fn.lane_vehicles(lane)) if lane else ()
        return on

    def _order(self, lane: str) -> tuple[tuple[str, ...], dict[str, int]]:
        """The lane's vehicles, rear to front, and each one's index (once per lane and step)."""
        order = self.lane_order.get(lane)
        if order is None:
            on = self._on(lane)
            order = self.lane_order[lane] = (on, {x: i for i, x in enumerate(on)})
        return order

    def position(self, vid: str) -> float:
        """SUMO's lane position (front bumper) of ``vid`` [m], once per vehicle and step."""
        p = self.pos.get(vid)
        if p is None:
            p = self.pos[vid] = self.fn.lane_position(vid)
        return p

    def positions(self, ids: Sequence[str]) -> list[float]:
        """:meth:`position` of every vehicle ``ids`` [m] (those not read this step read now, in one pass)."""
        pos = self.pos
        unread = [x for x in ids if x not in pos]
        if unread:
            pos.update(zip(unread, map(self.fn.lane_position, unread)))
        return list(map(pos.__getitem__, ids))

    def leaders(self, ids: list[str], lanes: list[str], min_gap: np.ndarray, length: np.ndarray,
                look: float, row: dict[str, int] | None = None) -> Leaders:
        """SUMO's ``getLeader(x, look)`` of every vehicle ``ids`` (on ``lanes``, with these minGaps and lengths
        [m]): the next vehicle ahead in its lane's list with SUMO's gap arithmetic, getLeader itself for the
        front vehicle of a lane (its leader may be on the next lanes) or a gap beyond SAME_LANE_GAP or ``look``
        (module docstring). Reads every vehicle's lane position (kept for the step: :meth:`position`). ``row``:
        each vehicle's index in ``ids``, when the caller has it."""
        fn, n = self.fn, len(ids)
        pos = np.fromiter(map(fn.lane_position, ids), float, n)
        self.pos.update(zip(ids, pos.tolist()))
        ahead_of: dict[str, str] = {}
        for lane in set(lanes):
            on = self._on(lane)
            ahead_of.update(zip(on, on[1:]))
        ahead = list(map(ahead_of.get, ids))           # None: the front of its lane
        if row is None:
            row = dict(zip(ids, range(n)))
        r = np.fromiter(map(row.get, ahead, repeat(-1, n)), int, n)
        listed = r >= 0                                 # the vehicle ahead is one of ``ids``
        gap = np.full(n, np.inf)
        gap[listed] = (pos[r[listed]] - length[r[listed]]) - pos[listed] - min_gap[listed]
        for i in np.flatnonzero(~listed):               # ahead but not among ``ids``: its own reads
            x = ahead[i]
            lg = self.len_gap.get(x) if x is not None else None
            if lg is not None:
                gap[i] = (self.position(x) - lg[1]) - pos[i] - min_gap[i]
        for i in np.flatnonzero(~((gap <= SAME_LANE_GAP) & (gap <= look))):
            got = fn.get_leader(ids[i], look)
            ahead[i], gap[i] = (got[0], got[1]) if got and got[0] else ("", -1.0)
            r[i] = -1
        return Leaders(tuple("" if x is None else x for x in ahead), gap, r)

    def min_gap_length(self, vid: str) -> tuple[float, float]:
        lg = self.len_gap.get(vid)
        return lg if lg is not None else (self.fn.min_gap(vid), self.fn.length(vid))

    # ---- ahead ---------------------------------------------------------------------------------------------
    def leader(self, vid: str, look: float) -> tuple[str, float]:
        """SUMO's leader of ``vid`` within ``look`` m and its gap (the follower's minGap omitted), ("", -1)
        when none; once per vehicle and step."""
        got = self.lead_cache.get(vid)
        if got is None:
            got = self.fn.get_leader(vid, look)
            got = (got[0], got[1]) if got and got[0] else ("", -1.0)
            self.lead_cache[vid] = got
        return got

    def further_ahead(self, vid: str, h: float, count: int, look: float) -> list[str]:
        """The 2nd..(count + 1)-th vehicles ahead of ``vid`` (headway ``h`` to the nearest): the leader chain
        (leader of the leader ...) while the rear of each is within ``look`` m of the own front; fewer when
        the chain ends there."""
        cur, dist = self.leader(vid, look)[0], h
        out: list[str] = []
        for _ in range(count):
            nxt, gap = self.leader(cur, look)
            if not nxt:
                break
            mg, ln = self.min_gap_length(cur)
            dist += ln + gap + mg
            if dist > look:
                break
            out.append(nxt)
            cur = nxt
        return out

    # ---- behind --------------------------------------------------------------------------------------------
    def followers(self, vid: str, positions: tuple[int, ...], last: int, rng: float, look: float,
                  cache: dict[str, tuple[str, float]] | None = None) -> list[str]:
        """The vehicles at ``positions`` behind ``vid`` on its lane (1 = its follower; ``last`` the farthest)
        within ``rng`` m rear to rear, "" for each that does not exist: SUMO's ``getFollower(x, look)`` walked
        ``last`` times, answered from the lane's vehicle list while the follower is on the same lane (the gap
        by :func:`follower_gap`, SUMO's own arithmetic, equal bit for bit), by getFollower itself (once per
        vehicle and step: ``cache``) for the rearmost vehicle of a lane (its follower may be upstream) or a
        gap beyond SAME_LANE_GAP or ``look``."""
        fn, len_gap, lane_of, lane_order = self.fn, self.len_gap, self.lane_of, self.lane_order
        if cache is None:
            cache = self.follow_cache.setdefault(look, {})
        cur, dist = vid, 0.0
        chain: list[str] = []
        while len(chain) < last:
            lane = lane_of.get(cur)
            if lane is None:
                lane = lane_of[cur] = fn.get_lane(cur)
            on, where = self._order(lane)
            i = where.get(cur, 0)
            p_cur = None
            while i > 0 and len(chain) < last:   # along the lane: the next vehicle back in its list
                f = on[i - 1]
                own, other = len_gap.get(cur), len_gap.get(f)
                if own is None or other is None:
                    break
                if p_cur is None:
                    p_cur = self.position(cur)
                p_f = self.position(f)
                gap = follower_gap(p_cur, p_f, own[1], other[0])
                if gap > SAME_LANE_GAP or gap > look:
                    break
                dist += gap + other[0] + other[1]
                if dist > rng:
                    return [chain[n - 1] if n <= len(chain) else "" for n in positions]
                chain.append(f)
                cur, p_cur, i = f, p_f, i - 1
            if len(chain) >= last:
                break
            got = cache.get(cur)
            if got is None:
                got = cache[cur] = fn.get_follower(cur, look)
            nxt = got[0] if got else ""
            if not nxt:
                break
            mg, ln = self.min_gap_length(nxt)
            dist += got[1] + mg + ln
            if dist > rng:
                break
            chain.append(nxt)
            cur = nxt
        return [chain[n - 1] if n <= len(chain) else "" for n in positions]
