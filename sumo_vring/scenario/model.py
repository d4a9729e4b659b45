"""The validated scenario: one frozen dataclass built from a TOML-shaped dict by :meth:`Scenario.from_dict`."""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from sumo_vring.model.energy import EnergyModel
from sumo_vring.core.errors import ScenarioError
import sumo_vring.scenario.validate as validate
from sumo_vring.scenario.parts import LeadProfile, Network, Perturbation, VehicleSpec


@dataclass(frozen=True)
class Scenario:
    """A validated scenario; build it with :func:`load_scenario` or :meth:`from_dict`."""

    name: str
    vehicles: tuple[VehicleSpec, ...]
    network: Network = field(default_factory=Network)
    lead: LeadProfile = field(default_factory=LeadProfile)
    perturbation: Perturbation = field(default_factory=Perturbation)
    energy: EnergyModel = field(default_factory=EnergyModel)
    duration: float = 60.0   #: t_f [s]
    step: float = 0.01       #: dt [s]
    v_star: float = 20.0     #: equilibrium speed [m/s]
    collisions: str = "stop"  #: "stop": a collision ends the run; "report": the run goes on and lists them
    description: str = ""
    source: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)
    #: a drawn ``[composition]``: {"input": table, "seed", "roles", "vehicles": expanded entries}; {} otherwise
    composition: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)

    @property
    def n_steps(self) -> int:
        return int(round(self.duration / self.step))

    @property
    def ids(self) -> tuple[str, ...]:
        return tuple(v.id for v in self.vehicles)

    def index(self, vehicle_id: str) -> int:
        return self.ids.index(vehicle_id)

    @classmethod
    def from_dict(cls, raw: Mapping[str, Any], *, base_dir: Path | None = None) -> "Scenario":
        """Validate a raw (TOML-shaped) dict (:mod:`sumo_vring.scenario.validate`); every error is one
        ScenarioError line."""
        try:
            scenario = cls(**validate.fields(copy.deepcopy(dict(raw)), base_dir))
            validate.check(scenario)
            return scenario
        except ScenarioError:
            raise
        except ValueError as exc:  # a dataclass range check
            raise ScenarioError(str(exc)) from None
