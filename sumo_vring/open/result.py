"""What an open run produces: totals per SUMO vType and the run's result (rows, collisions, timings)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from sumo_vring.scenario.open import OpenScenario


@dataclass
class TypeStats:
    """Totals per SUMO vType (every vehicle of that vType, driven or not)."""

    vehicles: int = 0
    arrived: int = 0
    travel_time: float = 0.0      #: sum over arrived vehicles [s]
    distance: float = 0.0         #: [m]
    time_in_net: float = 0.0      #: [s]
    stops: int = 0
    energy: float = 0.0           #: sum of w [J/kg]
    clamped_steps: int = 0
    mass: float = 1500.0          #: the vType's mass [kg] (SUMO's default 1500)
    travel_times: list[float] = field(default_factory=list)

    def as_dict(self) -> dict[str, Any]:
        km = self.distance / 1000.0
        return {"vehicles": self.vehicles, "arrived": self.arrived,
                "mean_travel_time_s": self.travel_time / self.arrived if self.arrived else None,
                "mean_speed": self.distance / self.time_in_net if self.time_in_net else None,
                "stops": self.stops, "energy_per_km": self.energy / km if km > 0 else None,
                "clamped_steps": self.clamped_steps}


@dataclass
class OpenResult:
    """What an open run produced. ``rows`` (with ``record=True``) are the trajectories.csv columns."""

    scenario: OpenScenario
    status: str = "ok"
    steps_run: int = 0
    wall_time: float = 0.0
    collisions: list[dict[str, Any]] = field(default_factory=list)
    teleports: int = 0
    types: dict[str, TypeStats] = field(default_factory=dict)
    feedback_missing_s: dict[str, float] = field(default_factory=dict)
    connected_time_s: dict[str, float] = field(default_factory=dict)   #: per vehicle with connected terms [s]
    rows: Mapping[str, np.ndarray] = field(default_factory=dict)   #: open/rows.py's Rows (texts decoded when read)
    sumo_args: list[str] = field(default_factory=list)
    max_vehicles: int = 0
    step_times: np.ndarray = field(default_factory=lambda: np.zeros(0))   #: [s] per step (time_steps=True)
    sumo_step_times: np.ndarray = field(default_factory=lambda: np.zeros(0))   #: [s] of simulationStep (time_steps=True)
    vehicle_counts: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))  #: in the network, per step (time_steps=True)
    vehicle_types: dict[str, str] = field(default_factory=dict)   #: every vehicle that was in the network -> its vType
    #: SUMO's own safety records (sumo_vring.open.records.safety_records; None without a run folder)
    safety: dict[str, Any] | None = None

    def connected_live(self) -> dict[str, float]:
        """Per vehicle with connected terms: the share of its time in the network with every connected vehicle
        live, 1 - feedback_missing_s / connected_time_s."""
        return {vid: 1.0 - self.feedback_missing_s.get(vid, 0.0) / t for vid, t in self.connected_time_s.items() if t > 0}

    def connected_live_share(self) -> float | None:
        """The run's share: 1 - (sum of feedback_missing_s) / (sum of connected_time_s), over every vehicle with
        connected terms (None without any)."""
        total = sum(self.connected_time_s.values())
        return 1.0 - sum(self.feedback_missing_s.get(v, 0.0) for v in self.connected_time_s) / total if total else None
