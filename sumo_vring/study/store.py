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

from sumo_vring.core.atomic import atomic_write
from sumo_vring.core.outputs import OutputRoot, run_folder
from sumo_vring.core.records import corrupt, differing_record
from sumo_vring.sweep.grid import canonical
from sumo_vring.study.names import (AS_WRITTEN, CONFIDENCE, CSV_NAME, ENERGY_PNG, META_NAME, RUNS, StudyError,
                                    SUMMARY_METRICS, SUMMARY_NAME, TRADEOFF_PNG, TRAVEL_PNG)
from sumo_vring.study.plan import Plan, Point


@dataclass
class Finished:
    row: dict[str, Any]
    travel_times: np.ndarray
    grid: tuple[np.ndarray, np.ndarray] | None


def output_files(plan: Plan) -> tuple[str, ...]:
    """The files the study publishes in DIR (besides study.json and runs/)."""
    return (CSV_NAME, SUMMARY_NAME, TRAVEL_PNG, ENERGY_PNG, TRADEOFF_PNG) + tuple(
        timespace_name(p, tag) for tag, p in plan.groups() if p is not None)


def timespace_name(p: float, tag: str = "") -> str:
    return f"timespace_{tag + '-' if tag else ''}p{canonical(p)}.png"


def check_meta(out: Path, meta: Mapping[str, Any]) -> None:
    """Refuse (StudyError, one line) an ``out`` whose study record is corrupt or records another study."""
    old = differing_record(out / META_NAME, meta, error=StudyError, kind="study")
    if old is not None:
        raise StudyError(f"--out {str(out)!r}: holds a different study ({old.get('scenario')!r}, other --set / "
                         f"--road / --warmup or another kind of folder): use another folder")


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
            if (row["penetration"] != point.penetration or row["seed"] != point.seed
                    or row["setting"] != (AS_WRITTEN if point.as_written else point.setting)):
                raise ValueError("it records another point")
            if tuple(row) != plan.columns:
                raise ValueError("its columns are not this study's")
            with np.load(folder / "aggregates.npz") as z:
                times = z["travel_times"]
                grid = (z["speed_sum"], z["count"]) if "speed_sum" in z else None
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise corrupt(StudyError, folder, str(exc).splitlines()[0][:120] if str(exc) else type(exc).__name__) from None
        if point.seed == 1 and grid is None and not point.as_written:
            raise corrupt(StudyError, folder, "seed 1 without its space-time grid")
        done[point] = Finished(row, times, grid)
    return done


def store_point(root: OutputRoot, point: Point, result: Mapping[str, Any], plan: Plan) -> Finished:
    """Write ``runs/<point>/`` (atomically, :func:`run_folder`) and return the finished point."""
    tag = AS_WRITTEN if point.as_written else point.setting
    row = {"setting": tag, **plan.setting_values(tag), "penetration": point.penetration, "seed": point.seed,
           **result["row"]}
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


def t_quantile(n: int, level: float = CONFIDENCE) -> float:
    """The two-sided Student t quantile t_{(1 + level) / 2, n - 1} for n values (scipy.stats.t.ppf)."""
    from scipy.stats import t
    return float(t.ppf(0.5 + level / 2.0, n - 1))


def summary_rows(plan: Plan, done: Mapping[Point, Finished]) -> list[dict[str, Any]]:
    """Per setting and penetration (the configuration as written first): runs, ok_runs, collisions, teleports
    (totals over its runs) and, over its ok runs, <metric>_mean, <metric>_std (sample standard deviation,
    ddof = 1) and <metric>_ci95 (the half-width of the 95 % Student t interval of the mean over the seeds,
    t_{0.975, n-1} std / sqrt(n)); std and ci95 are None with fewer than 2 values."""
    out = []
    keys = [a.key for a in plan.axes]
    for tag, p in plan.groups():
        rows = [done[pt].row for pt in plan.points if plan.group_of(pt) == (tag, p) and pt in done]
        ok = [r for r in rows if r["status"] == "ok"]
        values = plan.setting_values(tag)
        s: dict[str, Any] = {"setting": tag, **{k: values.get(k) for k in keys}, "penetration": p,
                             "runs": len(rows), "ok_runs": len(ok),
                             "collisions": sum(r["collisions"] for r in rows),
                             "teleports": sum(r["teleports"] for r in rows)}
        for m in SUMMARY_METRICS:
            vals = [float(r[m]) for r in ok if r.get(m) is not None]
            s[f"{m}_mean"] = float(np.mean(vals)) if vals else None
            s[f"{m}_std"] = float(np.std(vals, ddof=1)) if len(vals) > 1 else None
            s[f"{m}_ci95"] = (t_quantile(len(vals)) * s[f"{m}_std"] / math.sqrt(len(vals))
                              if len(vals) > 1 else None)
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


def markdown(rows: Sequence[Mapping[str, Any]], plan: Plan | None = None) -> str:
    """The summary as a markdown table (mean ± the 95 % interval's half-width over the ok seeds)."""
    def pm(r, m, digits):
        mean, ci = r.get(f"{m}_mean"), r.get(f"{m}_ci95")
        if mean is None:
            return "-"
        return f"{mean:.{digits}f}" + ("" if ci is None else f" ± {ci:.{digits}f}")
    lines = ["| setting | CAV share | runs (ok) | collisions | throughput [veh/h] | travel time [s] | "
             "stopped vehicles | not inserted | energy [J/kg/km] | fuel [g/km] | ring closed [-] |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        tag = r["setting"] or "-"
        if plan is not None and plan.axes and r["setting"] != AS_WRITTEN:
            tag += " (" + ", ".join(f"{a.key}={canonical(r.get(a.key))}" for a in plan.axes) + ")"
        share = "-" if r["penetration"] is None else f"{r['penetration']:g}"
        lines.append(f"| {tag} | {share} | {r['runs']} ({r['ok_runs']}) | {r['collisions']} | "
                     f"{pm(r, 'throughput_veh_h', 0)} | {pm(r, 'mean_travel_time_s', 1)} | "
                     f"{pm(r, 'stopped_vehicles', 1)} | {pm(r, 'not_inserted', 1)} | {pm(r, 'energy_per_km', 1)} | {pm(r, 'fuel_g_per_km', 2)} | "
                     f"{pm(r, 'connected_live_share', 3)} |")
    return "\n".join(lines)
