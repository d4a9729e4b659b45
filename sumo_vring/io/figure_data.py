"""What a run's figures show, without its scenario: small to pickle, and importable without matplotlib."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class FigureData:
    """What a run's figures show: a :class:`~sumo_vring.engines.result.RunResult`'s names, roles and
    trajectories [steps, vehicles], without its scenario (the panel functions read the same attributes)."""

    name: str
    engine: str
    status: str
    is_ring: bool
    ids: tuple[str, ...]
    roles: tuple[str, ...]
    time: np.ndarray
    position: np.ndarray
    speed: np.ndarray
    headway: np.ndarray
    energy: np.ndarray
    road_length: float

    @classmethod
    def of(cls, result) -> FigureData:
        return cls(result.scenario.name, result.engine, result.status, result.scenario.network.is_ring,
                   tuple(result.ids), tuple(result.roles), result.time, result.position, result.speed,
                   result.headway, result.energy, float(result.road_length))
