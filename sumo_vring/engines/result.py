"""The result of one run: trajectories [steps, vehicles] in chain order, the status and collisions, the V2X
modes (what every engine and export share)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sumo_vring.engines.recorder import RunSummary
from sumo_vring.scenario import Scenario


@dataclass
class RunResult:
    """Trajectories of one run, arrays [steps, vehicles] in chain order (lead first)."""

    scenario: Scenario
    time: np.ndarray
    position: np.ndarray     #: rear-bumper coordinate s [m]
    speed: np.ndarray        #: v [m/s]
    accel_cmd: np.ndarray    #: u(t_k) [m/s^2] (the lead: its prescribed acceleration)
    accel: np.ndarray        #: realised sat(u(t_k - tau)) over [t_k, t_k+1) [m/s^2]
    headway: np.ndarray      #: h [m] (NaN for the lead of a straight road)
    energy: np.ndarray       #: w(t_k) [J/kg], eq. (energy_consumption)
    status: str = "ok"       #: "ok", "collision" or "unstable"
    collisions: list[dict[str, Any]] = field(default_factory=list)
    v_star: float = 0.0
    road_length: float = 0.0
    net_file: str = ""
    engine: str = "sumo"
    wall_time: float = 0.0
    #: per vehicle whose law reads vehicles behind: its mode at each step, e.g. "atc" (every V2X term live),
    #: "acc" (fallback: none live), "partial" (some) -- see sumo_vring.model.connectivity
    mode: dict[str, np.ndarray] = field(default_factory=dict)
    #: per such vehicle: the time during which at least one of its V2X terms was missing [s]
    feedback_missing_s: dict[str, float] = field(default_factory=dict)
    #: the steps the arrays hold (None: every step 0..len(time)-1); fewer with record_every or a sink
    steps: np.ndarray | None = None
    #: minima, final energy and steps run over every step, when the arrays do not hold every step
    summary: RunSummary | None = None

    @property
    def ids(self) -> tuple[str, ...]:
        return self.scenario.ids

    @property
    def roles(self) -> tuple[str, ...]:
        return tuple(v.role for v in self.scenario.vehicles)
