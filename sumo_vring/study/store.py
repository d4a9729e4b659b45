"""The study's folder: ``study.json``, ``runs/<point>/`` (finished points, resumable), ``study.csv`` and
``study_summary.csv``."""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from sumo_vring.atomic import atomic_write
from sumo_vring.outputs import OutputRoot, run_folder
from sumo_vring.sweep import canonical
from sumo_vring.study.names import (CSV_NAME, ENERGY_PNG, META_NAME, RUNS, StudyError, SUMMARY_METRICS, SUMMARY_NAME,
                                    TRAVEL_PNG)
from sumo_vring.study.plan import Plan, Point


@dataclass
class Finished:
    row: dict[str, Any]
    travel_times: np.ndarray
    grid: tuple[np.ndarray, np.ndarray] | None


def _corrupt(path: Path, why: str) -> StudyError:
    return StudyError(f"{str(path)!r} is corrupt ({why}): it was left as it is; move it away or use another "
                      f"--out folder")


def output_files(plan: Plan) -> tuple[str, ...]:
    """The files the study publishes in DIR (besides study.json and runs/)."""
    return (CSV_NAME, SUMMARY_NAME, TRAVEL_PNG, ENERGY_PNG) + tuple(timespace_name(p) for p in plan.penetrations)


def timespace_name(p: float) -> str:
    return f"timespace_p{canonical(p)}.png"


def check_meta(out: Path, meta: Mapping[str, Any]) -> None:
    path = out / META_NAME
    if not path.exists():
        return
    try:
        old = json.loads(path.read_bytes().decode("utf-8"))
    except OSError as exc:
        raise StudyError(f"{str(path)!r}: cannot be read: {exc.strerror}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise _corrupt(path, f"not a JSON study record: {exc}") from None
    if old != dict(meta):
        what = old.get("scenario") if isinstance(old, dict) else None
        raise StudyError(f"--out {str(out)!r}: holds a different study ({what!r}, other --set / --road / "
                         f"--warmup or another kind of folder): use another folder")


def read_finished(out: Path, plan: Plan) -> dict[Point, Finished]:
    """The points of this plan already in ``out/runs`` (StudyError if a run folder is unreadable)."""
    done: dict[Point, Finished] = {}
    for point in plan.points:
        folder = out / RUNS / point.name
        if not folder.is_dir():
            continue
        path = folder / "result.json"
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
            row = data["row"]
            if row["penetration"] != point.penetration or row["seed"] != point.seed:
                raise ValueError("it records another point")
            if tuple(row) != plan.columns:
                raise ValueError("its columns are not this study's")
            with np.load(folder / "aggregates.npz") as z:
                times = z["travel_times"]
                grid = (z["speed_sum"], z["count"]) if "speed_sum" in z else None
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise _corrupt(folder, str(exc).splitlines()[0][:120] if str(exc) else type(exc).__name__) from None
        if point.seed == 1 and grid is None:
            raise _corrupt(folder, "seed 1 without its space-time grid")
        done[point] = Finished(row, times, grid)
    return done


def store_point(root: OutputRoot, point: Point, result: Mapping[str, Any], plan: Plan) -> Finished:
    """Write ``runs/<point>/`` (atomically, :func:`run_folder`) and return the finished point."""
    row = {"penetration": point.penetration, "seed": point.seed, **result["row"]}
    row = {c: row.get(c) for c in plan.columns}
    with run_folder(root, point.name) as folder:
        (folder / "result.json").write_text(json.dumps({"row": row}, indent=1, allow_nan=False) + "\n",
                                            encoding="utf-8")
        arrays = {"travel_times": np.asarray(result["travel_times"], dtype=float)}
        if result["grid"] is not None:
            arrays["speed_sum"], arrays["count"] = result["grid"]
        np.savez(folder / "aggregates.npz", **arrays)
        for name, text in result["detectors"].items():
            (folder / name).write_text(text, encoding="utf-8")
    return Finished(row, arrays["travel_times"], result["grid"])


def _cell(value: Any) -> str:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return canonical(value)


def write_table(path: Path, plan: Plan, done: Mapping[Point, Finished]) -> None:
    """study.csv: the finished points in plan order (penetration slowest, then seed)."""
    def write(fh) -> None:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(plan.columns)
        for point in plan.points:
            if point in done:
                w.writerow([_cell(done[point].row.get(c)) for c in plan.columns])
    atomic_write(path, write)


def summary_rows(plan: Plan, done: Mapping[Point, Finished]) -> list[dict[str, Any]]:
    """Per penetration: runs, ok_runs, collisions, teleports (totals over its runs) and, over its ok runs,
    <metric>_mean and <metric>_std (sample standard deviation, ddof = 1; None with fewer than 2 values)."""
    out = []
    for p in plan.penetrations:
        rows = [done[pt].row for pt in plan.points if pt.penetration == p and pt in done]
        ok = [r for r in rows if r["status"] == "ok"]
        s: dict[str, Any] = {"penetration": p, "runs": len(rows), "ok_runs": len(ok),
                             "collisions": sum(r["collisions"] for r in rows),
                             "teleports": sum(r["teleports"] for r in rows)}
        for m in SUMMARY_METRICS:
            vals = [float(r[m]) for r in ok if r.get(m) is not None]
            s[f"{m}_mean"] = float(np.mean(vals)) if vals else None
            s[f"{m}_std"] = float(np.std(vals, ddof=1)) if len(vals) > 1 else None
        out.append(s)
    return out


def write_summary(path: Path, rows: Sequence[Mapping[str, Any]]) -> None:
    def write(fh) -> None:
        w = csv.writer(fh, lineterminator="\n")
        cols = list(rows[0]) if rows else ["penetration"]
        w.writerow(cols)
        for r in rows:
            w.writerow([_cell(r[c]) for c in cols])
    atomic_write(path, write)


def markdown(rows: Sequence[Mapping[str, Any]]) -> str:
    """The summary as a markdown table (mean ± std over the ok seeds)."""
    def pm(r, m, digits):
        mean, std = r[f"{m}_mean"], r[f"{m}_std"]
        if mean is None:
            return "-"
        return f"{mean:.{digits}f}" + ("" if std is None else f" ± {std:.{digits}f}")
    lines = ["| CAV share | runs (ok) | collisions | throughput [veh/h] | travel time [s] | speed std [m/s] | "
             "energy [J/kg/km] |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['penetration']:g} | {r['runs']} ({r['ok_runs']}) | {r['collisions']} | "
                     f"{pm(r, 'throughput_veh_h', 0)} | {pm(r, 'mean_travel_time_s', 1)} | "
                     f"{pm(r, 'speed_std', 2)} | {pm(r, 'energy_per_km', 1)} |")
    return "\n".join(lines)
