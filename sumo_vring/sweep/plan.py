"""A validated sweep (:class:`Plan`): the base scenario read and checked once, every grid point's
scenario built (:class:`~sumo_vring.sweep.points.PointBuilder`), a refused point named by the axis value
that is refused on its own."""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from sumo_vring.core.errors import ScenarioError, SweepError
from sumo_vring.core.executors import progress_bar
from sumo_vring.sweep.points import PointBuilder
from sumo_vring.scenario import Scenario, read_raw, set_path
from sumo_vring.sweep.grid import Axis, MAX_POINTS, canonical, grid_points, parse_grid, point_key


FIXED_COLUMNS = ("status", "collision", "collision_time")


@dataclass(frozen=True)
class Plan:
    """A validated sweep: the base raw scenario, its axes, every point and its built scenario."""

    scenario: str
    raw: Mapping[str, Any]
    base_dir: Path | None
    overrides: tuple[str, ...]
    axes: tuple[Axis, ...]
    points: tuple[dict[str, Any], ...]
    scenarios: tuple[Scenario, ...]
    vehicle_ids: tuple[str, ...]

    @property
    def columns(self) -> tuple[str, ...]:
        per = [f"{q}_{i}" for q in ("energy", "min_speed", "min_headway") for i in self.vehicle_ids]
        return tuple(a.key for a in self.axes) + FIXED_COLUMNS + tuple(per)


def build_point(raw: Mapping[str, Any], base_dir: Path | None, point: Mapping[str, Any]) -> Scenario:
    """The scenario of one grid point (ScenarioError if invalid); many points: :class:`PointBuilder`."""
    r = copy.deepcopy(dict(raw))
    for key, value in point.items():
        set_path(r, key, value)
    return Scenario.from_dict(r, base_dir=base_dir)


def read_base(scenario: str | Path, overrides: Iterable[str] = ()) -> tuple[dict[str, Any], Path | None]:
    """The raw scenario with the fixed ``--set`` overrides applied, validated (SweepError, one line)."""
    from sumo_vring.scenario import apply_override
    try:
        raw, base_dir = read_raw(scenario)
        for item in overrides:
            apply_override(raw, item)
        Scenario.from_dict(raw, base_dir=base_dir)
    except ScenarioError as exc:
        raise SweepError(f"scenario {str(scenario)!r}: {exc}") from None
    return raw, base_dir


def _blame(builder: PointBuilder, point: Mapping[str, Any], exc: ScenarioError) -> SweepError:
    """The error of a refused point: the first axis value that is refused on its own, else the combination."""
    for key, value in point.items():
        try:
            builder.build({key: value})
        except ScenarioError as alone:
            return SweepError(f"--grid {key}={canonical(value)}: {alone}")
    return SweepError(f"grid point {point_key(point)}: {exc}")


def prepare(scenario: str | Path, axes: Sequence[Axis | str], overrides: Iterable[str] = (), *,
            max_points: int = MAX_POINTS, progress: bool | None = False) -> Plan:
    """Parse and validate a sweep: every point's scenario is built (SweepError, one line, naming the axis
    value that is refused on its own, or else the point).

    The points are counted first (:func:`parse_grid`); ``progress`` shows a bar while they are validated
    (it appears only if that takes more than a second)."""
    axes = parse_grid(axes, max_points=max_points)
    overrides = tuple(overrides)
    fixed = {item.split("=", 1)[0].strip() for item in overrides}
    both = next((a.key for a in axes if a.key in fixed), None)
    if both is not None:
        raise SweepError(f"--grid {both} and --set {both}: the key is both swept and fixed: give one of them")
    raw, base_dir = read_base(scenario, overrides)
    points = grid_points(axes)
    scenarios: list[Scenario] = []
    builder = PointBuilder(raw, base_dir)      # the base validated once, per point what the grid changes
    with progress_bar(progress, total=len(points), unit="point", desc="validating", delay=1.0, leave=False) as bar:
        for point in points:
            try:
                scenarios.append(builder.build(point))
            except ScenarioError as exc:
                raise _blame(builder, point, exc) from None
            bar.update()
    ids: list[str] = []
    for sc in sorted(scenarios, key=lambda s: -len(s.vehicles)):
        ids.extend(i for i in sc.ids if i not in ids)
    return Plan(str(scenario), raw, base_dir, overrides, axes, tuple(points), tuple(scenarios), tuple(ids))
