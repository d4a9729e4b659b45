"""Run output: ``trajectories.csv`` and ``summary.json``, written atomically.

``trajectories.csv`` has one row per vehicle per step, vehicles in chain order (lead first)::

    time, id, role, position, speed, accel_cmd, accel, headway, energy

time [s]; position = rear-bumper coordinate s [m] (odometer-like, continuous across ring laps);
speed [m/s]; accel_cmd = u(t) [m/s^2]; accel = realised sat(u(t - tau)) [m/s^2]; headway h [m] (empty for
the lead of a straight road); energy = w(t) [J/kg], eq. (energy_consumption); mode = the control mode in
force: for traffic control (tc/atc/ctc) "atc" etc. while every V2X term is live, the fallback "acc"/"cc"/"ccc"
or "partial" while feedback is missing; for every other vehicle its law ("ovm", "acc", ...) or "prescribed"
(the lead, a replayed vehicle).

Every file is written to a temporary name in the same folder and renamed into place, so an error or
Ctrl-C never leaves a half-written file; :func:`output_folder` does the same for a whole run folder.
"""

from __future__ import annotations

import contextlib
import json
import os
import platform
import shutil
import tempfile
from pathlib import Path
from typing import Any, Iterator

import numpy as np

import sumo_vring
from controllers import registry
from sumo_vring.atomic import atomic_write, current_umask
from sumo_vring.loop import RunResult

COLUMNS = ("time", "id", "role", "position", "speed", "accel_cmd", "accel", "headway", "energy", "mode")
#: significant digits written: 1e-6 m resolution on roads up to 1e7 m
DIGITS = 13


@contextlib.contextmanager
def output_folder(final: Path) -> Iterator[Path]:
    """Yield a temporary sibling folder; on success it replaces ``final``, on any error it is removed."""
    final = Path(final)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{final.name}.", dir=final.parent))
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~current_umask())
        if final.exists():
            shutil.rmtree(final)
        os.replace(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _fmt(x: float) -> str:
    return "" if x != x else f"{x:.{DIGITS}g}"


def trajectory_columns(result: RunResult) -> dict[str, np.ndarray]:
    """The numeric columns of trajectories.csv as arrays [steps, vehicles]."""
    steps, n = result.speed.shape
    cols = {"time": np.repeat(result.time[:, None], n, axis=1), "position": result.position,
            "speed": result.speed, "accel_cmd": result.accel_cmd, "accel": result.accel,
            "headway": result.headway, "energy": result.energy}
    return cols


def modes(result: RunResult) -> list[np.ndarray | str]:
    """Per vehicle: its per-step mode array (traffic control) or one constant mode string."""
    out: list[np.ndarray | str] = []
    for veh in result.scenario.vehicles:
        if veh.id in result.mode:
            out.append(result.mode[veh.id])
        elif veh.law is None or getattr(veh, "replay", None):
            out.append("prescribed")
        else:
            out.append(registry.name_of(veh.law))
    return out


def write_trajectories(result: RunResult, path: Path) -> Path:
    """trajectories.csv (see the module docstring)."""
    cols = trajectory_columns(result)
    ids, roles, mode = result.ids, result.roles, modes(result)
    numeric = [c for c in COLUMNS if c not in ("id", "role", "mode")]
    stacked = np.stack([cols[c] for c in numeric], axis=-1)   # [steps, n, 7]

    def write(handle) -> None:
        handle.write(",".join(COLUMNS) + "\n")
        lines = []
        for k in range(stacked.shape[0]):
            for i in range(stacked.shape[1]):
                row = stacked[k, i]
                m = mode[i] if isinstance(mode[i], str) else str(mode[i][k])
                lines.append(",".join([_fmt(row[0]), ids[i], roles[i]] + [_fmt(x) for x in row[1:]] + [m]))
            if len(lines) > 20000:
                handle.write("\n".join(lines) + "\n")
                lines.clear()
        if lines:
            handle.write("\n".join(lines) + "\n")
    return atomic_write(path, write)


def _min(x: np.ndarray) -> float | None:
    x = x[np.isfinite(x)]
    return float(x.min()) if x.size else None


def versions() -> dict[str, str]:
    out = {"sumo_vring": sumo_vring.__version__, "python": platform.python_version(), "numpy": np.__version__}
    try:
        import libsumo
        out["sumo"] = str(libsumo.getVersion()[1])
    except Exception:  # libsumo missing or no SUMO: the array engine still works
        out["sumo"] = "unavailable"
    return out


def summary(result: RunResult) -> dict[str, Any]:
    """The content of summary.json."""
    sc = result.scenario
    vehicles = []
    for i, veh in enumerate(sc.vehicles):
        vehicles.append({"id": veh.id, "role": veh.role,
                         "law": None if veh.law is None else registry.name_of(veh.law),
                         "min_speed": _min(result.speed[:, i]), "min_headway": _min(result.headway[:, i]),
                         "energy": float(result.energy[-1, i])})
    for veh in vehicles:
        if veh["id"] in result.feedback_missing_s:
            veh["feedback_missing_s"] = float(result.feedback_missing_s[veh["id"]])
    data = {
        "scenario": sc.name,
        "description": sc.description,
        "status": result.status,
        "vehicles": vehicles,
        "collisions": result.collisions,
        "settings": {"engine": result.engine, "duration": sc.duration, "step": sc.step,
                     "steps_run": int(result.time.size - 1), "v_star": result.v_star,
                     "network": {"kind": sc.network.kind, "file": result.net_file,
                                 "length": result.road_length},
                     "lead": {"accel": [list(p) for p in sc.lead.accel], "sine_amplitude": sc.lead.sine_amplitude,
                              "sine_omega": sc.lead.sine_omega} if not sc.network.is_ring else None,
                     "delays": {v.id: v.delay for v in sc.vehicles if v.law is not None},
                     "parameters": {v.id: _law_dict(v) for v in sc.vehicles if v.law is not None},
                     "wall_time_s": round(result.wall_time, 3)},
        "versions": versions(),
    }
    if getattr(sc, "composition", None):
        data["composition"] = sc.composition   # the drawn traffic: Scenario.from_dict(source) reruns it
        data["source"] = sc.source
    return data


def _law_dict(veh) -> dict[str, Any]:
    import dataclasses
    law = dataclasses.asdict(veh.law)
    law["law"] = registry.name_of(veh.law)
    law.update(dataclasses.asdict(veh.body))
    law["connected"] = list(veh.connected)
    return law


def write_summary(result: RunResult, path: Path) -> Path:
    data = summary(result)
    return atomic_write(path, lambda h: json.dump(data, h, indent=2, default=_json_default))


def _json_default(obj):
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, tuple):
        return list(obj)
    raise TypeError(f"not JSON serialisable: {type(obj).__name__}")


def read_trajectories(path: Path) -> dict[str, np.ndarray]:
    """Read trajectories.csv back into arrays [steps, vehicles] (for tests and analysis scripts)."""
    import csv
    with open(path, newline="") as handle:
        rows = list(csv.DictReader(handle))
    ids = list(dict.fromkeys(r["id"] for r in rows))
    n = len(ids)
    out: dict[str, Any] = {"ids": ids}
    for col in ("time", "position", "speed", "accel_cmd", "accel", "headway", "energy"):
        out[col] = np.array([float(r[col]) if r[col] != "" else np.nan for r in rows]).reshape(-1, n)
    return out


__all__ = ["COLUMNS", "atomic_write", "output_folder", "write_trajectories", "write_summary", "summary",
           "read_trajectories", "versions"]
