"""Per-vehicle state of the open loop in slot-indexed arrays (its libsumo calls: :mod:`sumo_vring.engines.adapter`)."""

from __future__ import annotations

from typing import Any

import numpy as np

from sumo_vring.model.dynamics import DelayLine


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

    FLOATS = ("min_gap", "length", "w", "s0", "odo0", "odo_last", "t_dep", "v_prev", "v_cmd", "a_min", "a_max",
              "h_prev", "dv_prev", "h_off", "sent", "top_speed")
    INTS = ("type", "k_dep", "id_code", "vtype_code")   # the codes: into the recorder's tables (open/rows.py)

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


class EdgeOf(dict):
    """lane id -> edge id, asked of SUMO once per lane ("" -> "")."""

    def __init__(self, api: Any):
        super().__init__({"": ""})
        self.api = api

    def __missing__(self, lane: str) -> str:
        edge = self[lane] = self.api.lane.getEdgeID(lane)
        return edge


class Lengths(dict):
    """vehicle id -> its length [m]: the loop's for the vehicles in the network, SUMO's for any other (not kept)."""

    def __init__(self, api: Any):
        super().__init__()
        self.api = api

    def __missing__(self, vid: str) -> float:
        return self.api.vehicle.getLength(vid)
