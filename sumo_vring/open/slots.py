"""Per-vehicle state of the open loop in slot-indexed arrays, and the libsumo calls it makes per vehicle."""

from __future__ import annotations

from typing import Any

import numpy as np

from sumo_vring.dynamics import DelayLine


class Slots:
    """Per-vehicle state in slot-indexed arrays that grow as vehicles arrive (one column of the delay line
    each)."""

    def __init__(self, capacity: int, max_delay: float, dt: float):
        self.dt, self.max_delay = dt, max_delay
        self.free: list[int] = []
        self.cap = 0
        self.delay: DelayLine | None = None
        self.arrays: dict[str, np.ndarray] = {}
        self._grow(capacity)

    FLOATS = ("min_gap", "length", "w", "s0", "odo0", "odo_last", "t_dep", "v_prev", "v_cmd", "a_min", "a_max")
    INTS = ("type", "k_dep")

    def _grow(self, cap: int) -> None:
        old = self.cap
        new = {k: np.zeros(cap) for k in self.FLOATS} | {k: np.full(cap, -1, dtype=int) for k in self.INTS}
        new["driven"] = np.zeros(cap, dtype=bool)
        for k, a in self.arrays.items():
            new[k][:old] = a
        self.arrays = new
        line = DelayLine(np.full(cap, self.max_delay), self.dt, (cap,))
        if self.delay is not None:
            line.buffer[:, :old] = self.delay.buffer
            line.d[:old], line.f[:old], line.k = self.delay.d, self.delay.f, self.delay.k
        self.delay = line
        self.free.extend(range(cap - 1, old - 1, -1))
        self.cap = cap

    def take(self) -> int:
        if not self.free:
            self._grow(2 * self.cap)
        return self.free.pop()

    def __getattr__(self, name: str) -> np.ndarray:
        try:
            return self.__dict__["arrays"][name]
        except KeyError:
            raise AttributeError(name) from None


class SumoCalls:
    """The per-vehicle getters the loop calls: libsumo's raw functions where it has them (half the cost of
    the ``libsumo.vehicle`` wrappers, see :mod:`sumo_vring.engines.sumo`), else the API's (TraCI)."""

    def __init__(self, api: Any):
        raw = getattr(api, "_libsumo", None)
        veh = api.vehicle

        def pick(name: str):
            return getattr(raw, f"vehicle_{name}", None) or getattr(veh, name)
        self.get_speed, self.get_distance, self.get_lane = pick("getSpeed"), pick("getDistance"), pick("getLaneID")
        self.get_leader, self.get_follower = pick("getLeader"), pick("getFollower")
        if raw is None:   # TraCI's getLeader says None for no leader; the raw libsumo one ("", -1)
            self.get_leader = lambda vid, dist, get=veh.getLeader: get(vid, dist) or ("", -1.0)
        self.set_speed = pick("setSpeed")
        self.get_accel = pick("getAcceleration")
        self.lane_position = pick("getLanePosition")
        self.lane_vehicles = getattr(raw, "lane_getLastStepVehicleIDs", None) or api.lane.getLastStepVehicleIDs
        self.min_gap, self.length = pick("getMinGap"), pick("getLength")


class EdgeOf(dict):
    """lane id -> edge id, asked of SUMO once per lane ("" -> "")."""

    def __init__(self, api: Any):
        super().__init__({"": ""})
        self.api = api

    def __missing__(self, lane: str) -> str:
        edge = self[lane] = self.api.lane.getEdgeID(lane)
        return edge
