"""Grid points built from one validated base scenario: a sweep pays for its runs, not for rebuilding them.

:class:`PointBuilder` validates the base scenario once. A grid key that sets a law parameter of one
``[[vehicles]]`` entry (``cav.beta_b``, ``hv.alpha``: what :func:`sumo_vring.scenario.set_path` does to the
raw dict decides it, not the key's spelling) then rebuilds, per point, only that entry's laws, through the
validation's own functions (:func:`~sumo_vring.scenario.validate.vehicle_law`,
:func:`~sumo_vring.scenario.validate.check_vehicle_law`), and runs the scenario's cross-field checks
(:func:`~sumo_vring.scenario.validate.check`) once per distinct view of the laws (:mod:`sumo_vring.scenario.views`:
what those checks read of a law), the rest of the scenario being the base's. Points that
differ only in gains the checks never read share one check, and a refused point raises the same
ScenarioError, with the same message, as :meth:`Scenario.from_dict` of its raw dict would. Any other key
(a body key, ``duration``, a table, a vehicle's ``link``) builds the whole point with
:meth:`Scenario.from_dict`, as before.
"""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path
from typing import Any, Mapping

from controllers import registry
from sumo_vring.core.errors import ScenarioError
from sumo_vring.scenario import Scenario, set_path
from sumo_vring.scenario import validate
from sumo_vring.scenario.parts import BODY_KEYS, HUMAN_ROLES
from sumo_vring.scenario.views import law_view

#: entry keys that validate.fields takes out before the law is built (not law parameters)
_NOT_LAW = BODY_KEYS + ("id", "role", "count", "connected", "history") + validate.PER_VEHICLE
class PointBuilder:
    """Builds the scenario of each grid point from the raw base ``raw`` (see the module docstring)."""

    def __init__(self, raw: Mapping[str, Any], base_dir: Path | None):
        self.raw, self.base_dir = raw, base_dir
        self.base = Scenario.from_dict(raw, base_dir=base_dir)
        # the raw dict as validate.fields leaves it (n_behind applied): the points' source
        self._norm = copy.deepcopy(dict(raw))
        if "n_behind" in self._norm:
            validate._apply_n_behind(self._norm)
        self._targets: dict[str, tuple[int, str] | None] = {}
        self._checks: dict[Any, ScenarioError | None] = {}
        entries = self._norm.get("vehicles", [])
        self._first: list[int] = []           # index of each entry's first vehicle
        k = 0
        for e in entries:
            self._first.append(k)
            k += int(e.get("count", 1)) if isinstance(e, dict) else 1
        self._simple = k == len(self.base.vehicles) and "composition" not in raw

    def _target(self, key: str, value: Any) -> tuple[int, str] | None:
        """(entry index, law key) that ``key`` sets, or None where the point needs a whole build."""
        if key not in self._targets:
            self._targets[key] = self._find(key, value)
        return self._targets[key]

    def _find(self, key: str, value: Any) -> tuple[int, str] | None:
        if not self._simple:
            return None
        probe = copy.deepcopy(self._norm)
        try:
            set_path(probe, key, value)
        except ScenarioError:
            return None
        changed = [name for name in set(probe) | set(self._norm) if probe.get(name) != self._norm.get(name)]
        if changed != ["vehicles"]:
            return None
        before, after = self._norm["vehicles"], probe["vehicles"]
        diff = [j for j, (a, b) in enumerate(zip(before, after)) if a != b]
        if len(diff) != 1:
            return None
        j = diff[0]
        keys = [k for k in set(before[j]) | set(after[j]) if before[j].get(k) != after[j].get(k)]
        role = after[j].get("role")
        if len(keys) != 1 or keys[0] in _NOT_LAW or role == "lead" or role not in validate.ROLES:
            return None
        members = self.base.vehicles[self._first[j]:self._first[j] + int(after[j].get("count", 1))]
        if any(v.candidates for v in members):        # connected = "auto" resolves by the law
            return None
        return j, keys[0]

    @staticmethod
    def _law(where: str, role: str, veh, rest: dict[str, Any], group: Mapping[str, Any], new: dict[str, Any]):
        """The vehicle's law with the ``new`` entry values: the base law with those fields replaced where
        they are all its own parameters of the same law (what registry.build would pass its class), else
        built afresh by validate.vehicle_law."""
        base = veh.law
        own = registry.info(base).parameters
        if "law" not in new and all(k in own for k in new):
            try:
                return dataclasses.replace(base, **{k: tuple(v) if isinstance(v, list) else v for k, v in new.items()})
            except (TypeError, ValueError) as exc:    # as validate.build_law reports it
                raise ScenarioError(f"{where}: {exc}") from None
        return validate.vehicle_law(where, role, {**rest, "id": veh.id}, group)

    def build(self, point: Mapping[str, Any]) -> Scenario:
        """The scenario of one grid point (ScenarioError, as Scenario.from_dict of its raw dict would raise)."""
        try:
            return self._build(point)
        except ScenarioError:
            raise
        except ValueError as exc:   # a dataclass range check, as Scenario.from_dict reports it
            raise ScenarioError(str(exc)) from None

    def _build(self, point: Mapping[str, Any]) -> Scenario:
        targets = [self._target(key, value) for key, value in point.items()]
        if not point or any(t is None for t in targets) or len({t for t in targets}) != len(targets):
            r = copy.deepcopy(dict(self.raw))
            for key, value in point.items():
                set_path(r, key, value)
            return Scenario.from_dict(r, base_dir=self.base_dir)
        source = dict(self._norm)
        source["vehicles"] = entries = list(self._norm["vehicles"])
        for (j, name), value in zip(targets, point.values()):
            entries[j] = {**entries[j], name: copy.deepcopy(value)}
        vehicles = list(self.base.vehicles)
        changed: dict[int, Any] = {}
        step = self.base.step
        for j in sorted({j for j, _ in targets}):
            entry = entries[j]
            role = entry["role"]
            group = validate.sub_table(self._norm, "human" if role in HUMAN_ROLES else "automated")
            rest = {k: v for k, v in entry.items() if k not in _NOT_LAW or k in ("id", "role")}
            rest.pop("count", None)
            new = {name: entry[name] for (jj, name) in targets if jj == j}
            laws: dict[int, Any] = {}       # per base law object (a counted group shares one)
            for i in range(self._first[j], self._first[j] + int(entry.get("count", 1))):
                veh = vehicles[i]
                where = f"vehicles[{veh.id}]"
                law = laws.get(id(veh.law))
                if law is None:
                    law = self._law(where, role, veh, rest, group, new)
                    laws[id(veh.law)] = law
                validate.check_vehicle_law(where, law, veh.link, veh.history, veh.replay, veh.speeds_from, step)
                vehicles[i] = dataclasses.replace(veh, law=law)
                changed[i] = law_view(law)
        scenario = dataclasses.replace(self.base, vehicles=tuple(vehicles), source=source)
        key = tuple(sorted(changed.items(), key=lambda item: item[0]))   # the rest is the base's
        if key not in self._checks:
            try:
                validate.check(scenario)
                self._checks[key] = None
            except ScenarioError as exc:
                self._checks[key] = exc
            except ValueError as exc:   # a dataclass range check, as Scenario.from_dict reports it
                self._checks[key] = ScenarioError(str(exc))
        if self._checks[key] is not None:
            raise ScenarioError(str(self._checks[key]))
        return scenario
