"""The worker side of a sweep: grid points in, one summary row per run out (``status``, ``collision``,
``collision_time``, per vehicle ``energy_<id>``, ``min_speed_<id>``, ``min_headway_<id>``); a failed run
is an ``error: ...`` row."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from sumo_vring.core.errors import ScenarioError
from sumo_vring.sweep.points import PointBuilder
from sumo_vring.scenario import Scenario


def _summary_row(sc: Scenario, status: str, energy, min_speed, min_headway, collision_time) -> dict[str, Any]:
    row: dict[str, Any] = {"status": status, "collision": status == "collision",
                           "collision_time": collision_time}
    for j, vid in enumerate(sc.ids):
        row[f"energy_{vid}"] = float(energy[j])
        row[f"min_speed_{vid}"] = float(min_speed[j])
        row[f"min_headway_{vid}"] = float(min_headway[j])
    return row


def _error_row(exc: BaseException) -> dict[str, Any]:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return {"status": f"error: {text}", "collision": False, "collision_time": math.nan}


def run_points(raw: Mapping[str, Any], base_dir: Path | None, points: Sequence[tuple[int, dict[str, Any]]],
               engine: str, scenarios: Sequence[Scenario] | None = None) -> list[tuple[int, dict[str, Any]]]:
    """Worker task: simulate grid points (index, point) and return (index, row) pairs.

    Takes the raw scenario rather than Scenario objects so that a task is a few kB of plain data for any
    executor; in the sweep's own process (``scenarios``: the points' built scenarios, from :func:`prepare`)
    nothing is built again. A run that fails is an ``error: ...`` row; the others go on.
    """
    built: list[tuple[int, Any]] = []
    if scenarios is not None:
        built = [(index, sc) for (index, _), sc in zip(points, scenarios, strict=True)]
    else:
        try:
            builder = PointBuilder(raw, base_dir)
        except ScenarioError as exc:
            builder, failed = None, exc
        for index, point in points:
            try:
                if builder is None:
                    raise failed
                built.append((index, builder.build(point)))
            except ScenarioError as exc:
                built.append((index, exc))
    out: list[tuple[int, dict[str, Any]]] = []
    if engine == "sumo":
        from sumo_vring.engines.single import simulate
        for index, sc in built:
            if isinstance(sc, Exception):
                out.append((index, _error_row(sc)))
                continue
            try:
                res = simulate(sc, engine="sumo")
            except Exception as exc:  # noqa: BLE001 - one failed run must not end the sweep
                out.append((index, _error_row(exc)))
                continue
            t_col = res.collisions[0]["time"] if res.collisions else math.nan
            out.append((index, _summary_row(sc, res.status, res.energy[-1], np.nanmin(res.speed, axis=0),
                                            _nanmin(res.headway), t_col)))
        return out
    from sumo_vring.engines.batch import plan_batches, simulate_batch
    good = [(i, sc) for i, sc in built if not isinstance(sc, Exception)]
    out.extend((i, _error_row(sc)) for i, sc in built if isinstance(sc, Exception))
    for group in plan_batches([sc for _, sc in good]):
        members = [good[g] for g in group]
        try:
            results = [(members, simulate_batch([sc for _, sc in members]))]
        except Exception:  # noqa: BLE001 - isolate the failing run(s)
            results = []
            for m in members:
                try:
                    results.append(([m], simulate_batch([m[1]])))
                except Exception as exc:  # noqa: BLE001
                    out.append((m[0], _error_row(exc)))
        for mem, res in results:
            for r, (index, sc) in enumerate(mem):
                n = len(sc.vehicles)
                t_col = res.collisions[r][0]["time"] if res.collisions[r] else math.nan
                out.append((index, _summary_row(sc, res.status[r], res.energy[r, :n], res.min_speed[r, :n],
                                                res.min_headway[r, :n], t_col)))
    return out


def _nanmin(h: np.ndarray) -> np.ndarray:
    """Column minima ignoring NaN; all-NaN columns (the lead) stay NaN without a warning."""
    finite = ~np.all(np.isnan(h), axis=0)
    out = np.full(h.shape[1], np.nan)
    out[finite] = np.nanmin(h[:, finite], axis=0)
    return out
