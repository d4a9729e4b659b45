"""Parameter sweeps: any scenario parameter over a grid, on the batch or the SUMO engine, resumable.

A grid axis is ``KEY=START:STOP[:STEP]`` (inclusive; STEP defaults to 1; integer bounds and step give
integers) or ``KEY=V1,V2,...``; KEY is any ``--set`` key of :func:`sumo_vring.scenario.set_path`
(``cav.beta``, ``n_behind``, ``lead.sine_omega``, ``energy.c_r``, ...). Several axes form their Cartesian
product, the first axis varying slowest. Values are taken as decimals (``0:1:0.05`` gives exactly the
floats 0.05, 0.1, 0.15, ... that ``--set cav.beta=0.15`` would).

Every grid point is validated before anything runs (:class:`SweepError`, one line). The result is a tidy
table, one row per run: the swept values, ``status`` ("ok", "collision", "unstable" or "error: ..."),
``collision``, ``collision_time`` [s], and per vehicle ``energy_<id>`` (w(t_f) [J/kg]), ``min_speed_<id>``
[m/s] and ``min_headway_<id>`` [m]. With ``out`` the rows are appended to ``out/sweep.csv`` as runs
finish; re-running the same sweep skips the points already there, and a finished sweep rewrites the file
in grid order, so identical inputs give a byte-identical file.

Work is handed to any :class:`concurrent.futures.Executor` (default: a local process pool over all cores;
one SUMO per worker process, as libsumo allows one instance per process). The batch engine sends chunks of
runs of one structure (:func:`sumo_vring.batch_engine.plan_batches`); the SUMO engine one run per task.
"""

from __future__ import annotations

import argparse
import copy
import csv
import itertools
import json
import math
import os
import sys
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from sumo_vring.atomic import atomic_write
from sumo_vring.loop import ENGINES
from sumo_vring.scenario import Scenario, ScenarioError, parse_value, read_raw, set_path

CSV_NAME = "sweep.csv"
META_NAME = "sweep.json"
FIXED_COLUMNS = ("status", "collision", "collision_time")


class SweepError(ValueError):
    """Invalid sweep: the message says which grid axis or point and why, in one line."""


# ----------------------------------------------------------------------------------------------------------
# grids
@dataclass(frozen=True)
class Axis:
    """One swept parameter: its dotted key and its values."""

    key: str
    values: tuple

    def __len__(self) -> int:
        return len(self.values)


def _decimal(spec: str, text: str) -> Decimal:
    try:
        d = Decimal(text.strip())
    except InvalidOperation:
        raise SweepError(f"--grid {spec}: {text.strip()!r} is not a number") from None
    if not d.is_finite():
        raise SweepError(f"--grid {spec}: {text.strip()!r} is not a finite number")
    return d


def _is_int(text: str) -> bool:
    t = text.strip().lstrip("+-")
    return t.isdigit()


def parse_axis(spec: str) -> Axis:
    """``KEY=START:STOP[:STEP]`` or ``KEY=V1,V2,...`` -> :class:`Axis` (SweepError on bad input)."""
    if "=" not in spec:
        raise SweepError(f"--grid {spec!r}: must be KEY=START:STOP[:STEP] or KEY=V1,V2,...")
    key, text = (p.strip() for p in spec.split("=", 1))
    if not key:
        raise SweepError(f"--grid {spec!r}: the parameter name is empty")
    if not text:
        raise SweepError(f"--grid {spec}: no values")
    if ":" in text:
        parts = text.split(":")
        if len(parts) not in (2, 3):
            raise SweepError(f"--grid {spec}: a range is START:STOP or START:STOP:STEP")
        start, stop = _decimal(spec, parts[0]), _decimal(spec, parts[1])
        step = _decimal(spec, parts[2]) if len(parts) == 3 else Decimal(1)
        if step <= 0:
            raise SweepError(f"--grid {spec}: step {step} must be > 0")
        if stop < start:
            raise SweepError(f"--grid {spec}: empty range (stop {stop} < start {start})")
        count = int((stop - start) / step) + 1
        as_int = all(_is_int(p) for p in parts)
        values = tuple(int(start + i * step) if as_int else float(start + i * step) for i in range(count))
    else:
        items = [t.strip() for t in text.split(",")]
        if any(not t for t in items):
            raise SweepError(f"--grid {spec}: empty value in the list")
        values = tuple(parse_value(t) for t in items)
    return Axis(key, values)


def grid_points(axes: Sequence[Axis]) -> list[dict[str, Any]]:
    """Cartesian product of the axes, first axis slowest, as ``{key: value}`` dicts."""
    keys = [a.key for a in axes]
    return [dict(zip(keys, combo)) for combo in itertools.product(*(a.values for a in axes))]


def canonical(value: Any) -> str:
    """The text a value is written as (and a point keyed by): shortest round-trip repr for floats."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (int, str)):
        return str(value)
    return json.dumps(value, sort_keys=True)


def point_key(point: Mapping[str, Any]) -> str:
    return ";".join(f"{k}={canonical(v)}" for k, v in point.items())


# ----------------------------------------------------------------------------------------------------------
# validation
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
    """The scenario of one grid point (ScenarioError if invalid)."""
    r = copy.deepcopy(dict(raw))
    for key, value in point.items():
        set_path(r, key, value)
    return Scenario.from_dict(r, base_dir=base_dir)


def prepare(scenario: str | Path, axes: Sequence[Axis | str], overrides: Iterable[str] = ()) -> Plan:
    """Parse and validate a sweep: every axis value alone, then every point (SweepError, one line)."""
    from sumo_vring.scenario import apply_override
    axes = tuple(parse_axis(a) if isinstance(a, str) else a for a in axes)
    if not axes:
        raise SweepError("sweep: give at least one --grid KEY=START:STOP[:STEP]")
    keys = [a.key for a in axes]
    dup = next((k for k in keys if keys.count(k) > 1), None)
    if dup:
        raise SweepError(f"--grid {dup}: swept twice")
    overrides = tuple(overrides)
    try:
        raw, base_dir = read_raw(scenario)
        for item in overrides:
            apply_override(raw, item)
        Scenario.from_dict(raw, base_dir=base_dir)
    except ScenarioError as exc:
        raise SweepError(f"scenario {str(scenario)!r}: {exc}") from None
    for axis in axes:                       # blame the axis: each value on its own
        for value in axis.values:
            try:
                build_point(raw, base_dir, {axis.key: value})
            except ScenarioError as exc:
                raise SweepError(f"--grid {axis.key}={canonical(value)}: {exc}") from None
    points = grid_points(axes)
    scenarios = []
    for point in points:
        try:
            scenarios.append(build_point(raw, base_dir, point))
        except ScenarioError as exc:
            raise SweepError(f"grid point {point_key(point)}: {exc}") from None
    ids: list[str] = []
    for sc in sorted(scenarios, key=lambda s: -len(s.vehicles)):
        ids.extend(i for i in sc.ids if i not in ids)
    return Plan(str(scenario), raw, base_dir, overrides, axes, tuple(points), tuple(scenarios), tuple(ids))


# ----------------------------------------------------------------------------------------------------------
# running (worker side)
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
               engine: str) -> list[tuple[int, dict[str, Any]]]:
    """Worker task: simulate grid points (index, point) and return (index, row) pairs.

    Takes the raw scenario rather than Scenario objects so that a task is a few kB of plain data for any
    executor. A run that fails is an ``error: ...`` row; the others go on.
    """
    built = []
    for index, point in points:
        try:
            built.append((index, build_point(raw, base_dir, point)))
        except ScenarioError as exc:
            built.append((index, exc))
    out: list[tuple[int, dict[str, Any]]] = []
    if engine == "sumo":
        from sumo_vring.loop import simulate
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
    from sumo_vring.batch_engine import plan_batches, simulate_batch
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


# ----------------------------------------------------------------------------------------------------------
# executors and files
class InlineExecutor(Executor):
    """Runs every task at submit time in this process (serial sweeps, debugging, tests)."""

    def submit(self, fn, /, *args, **kwargs) -> Future:
        fut: Future = Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # noqa: BLE001 - handed to the caller through the future
            fut.set_exception(exc)
        return fut


def _cell(value: Any) -> str:
    if isinstance(value, float) and math.isnan(value):
        return ""
    return canonical(value)


def _parse_cell(column: str, text: str) -> Any:
    if column == "status":
        return text
    if column == "collision":
        return text == "true"
    return float(text) if text else math.nan


@dataclass(frozen=True)
class SweepResult:
    """The tidy table of a sweep: ``rows[i]`` belongs to ``plan.points[i]`` (grid order)."""

    plan: Plan
    rows: tuple[dict[str, Any], ...]
    computed: int          #: runs simulated by this call (the rest were resumed from the CSV)
    csv_path: Path | None = None

    @property
    def columns(self) -> tuple[str, ...]:
        return self.plan.columns

    def column(self, name: str) -> np.ndarray:
        """One column over all rows (NaN where a run lacks that vehicle)."""
        vals = [row.get(name, math.nan) for row in self.rows]
        try:
            return np.array(vals, dtype=float)
        except (TypeError, ValueError):
            return np.array(vals, dtype=object)


def _meta(plan: Plan, engine: str) -> dict[str, Any]:
    return {"scenario": plan.scenario, "overrides": list(plan.overrides), "engine": engine,
            "grid": {a.key: [canonical(v) for v in a.values] for a in plan.axes}}


def _open_store(plan: Plan, engine: str, out: Path) -> dict[str, dict[str, Any]]:
    """Create out/ or check that it holds this same sweep; return the finished rows by point key."""
    out.mkdir(parents=True, exist_ok=True)
    meta_path, csv_path = out / META_NAME, out / CSV_NAME
    meta = _meta(plan, engine)
    if meta_path.exists():
        old = json.loads(meta_path.read_text())
        if old != meta:
            raise SweepError(f"--out {out}: holds a different sweep ({old.get('scenario')!r}, engine "
                             f"{old.get('engine')!r}, grid {', '.join(old.get('grid', {}))}): use another folder")
    else:
        atomic_write(meta_path, lambda fh: fh.write(json.dumps(meta, indent=1) + "\n"))
    done: dict[str, dict[str, Any]] = {}
    if not csv_path.exists():
        with csv_path.open("w", newline="") as fh:
            csv.writer(fh, lineterminator="\n").writerow(plan.columns)
        return done
    with csv_path.open(newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader, None)
        if header is not None and tuple(header) != plan.columns:
            raise SweepError(f"--out {out}: {CSV_NAME} has other columns than this sweep: use another folder")
        keys = [a.key for a in plan.axes]
        for cells in reader:
            if len(cells) != len(plan.columns):
                continue                      # a line cut short by an interruption: recompute it
            row = dict(zip(plan.columns, cells))
            key = ";".join(f"{k}={row[k]}" for k in keys)
            done[key] = {c: _parse_cell(c, t) for c, t in row.items() if c not in keys}
    if header is None or _truncated(csv_path):
        _rewrite(csv_path, plan, done)
    return done


def _truncated(path: Path) -> bool:
    data = path.read_bytes()
    return bool(data) and not data.endswith(b"\n")


def _line(plan: Plan, point: Mapping[str, Any], row: Mapping[str, Any]) -> list[str]:
    full = {**point, **row}
    return [_cell(full.get(c, math.nan)) for c in plan.columns]


def _rewrite(path: Path, plan: Plan, done: Mapping[str, Mapping[str, Any]]) -> None:
    """Write the finished rows in grid order (atomic replace)."""
    def write(fh) -> None:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(plan.columns)
        for point in plan.points:
            row = done.get(point_key(point))
            if row is not None:
                w.writerow(_line(plan, point, row))
    atomic_write(path, write)


def _tasks(plan: Plan, todo: Sequence[int], engine: str, workers: int, chunk_size: int | None):
    """Work units: one point (SUMO), or chunks of points of one structure (batch)."""
    if engine == "sumo":
        return [[i] for i in todo]
    from sumo_vring.batch_engine import plan_batches
    tasks = []
    for group in plan_batches([plan.scenarios[i] for i in todo]):
        idx = [todo[g] for g in group]
        size = chunk_size or max(1, math.ceil(len(idx) / max(1, workers)))
        tasks.extend(idx[a:a + size] for a in range(0, len(idx), size))
    return tasks


def run_sweep(scenario: str | Path | Plan, grid: Sequence[Axis | str] = (), *, overrides: Iterable[str] = (),
              engine: str = "batch", executor: Executor | None = None, workers: int | None = None,
              out: str | Path | None = None, chunk_size: int | None = None, progress: bool = True) -> SweepResult:
    """Run a sweep (see the module docstring); ``scenario`` may be a :class:`Plan` from :func:`prepare`."""
    if engine not in ENGINES:
        raise SweepError(f"engine = {engine!r}: must be one of {', '.join(ENGINES)}")
    plan = scenario if isinstance(scenario, Plan) else prepare(scenario, grid, overrides)
    keys = [point_key(p) for p in plan.points]
    done = _open_store(plan, engine, Path(out)) if out is not None else {}
    csv_path = Path(out) / CSV_NAME if out is not None else None
    todo = [i for i, k in enumerate(keys) if k not in done]
    workers = workers or os.cpu_count() or 1
    own = executor is None and bool(todo)
    if own:
        executor = InlineExecutor() if workers == 1 else ProcessPoolExecutor(max_workers=workers)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=len(keys), initial=len(keys) - len(todo), unit="run", desc=Path(str(plan.scenario)).stem,
                   dynamic_ncols=True)
    fh = csv_path.open("a", newline="") if csv_path is not None else None
    futures: list[Future] = []
    try:
        writer = csv.writer(fh, lineterminator="\n") if fh is not None else None
        futures = [executor.submit(run_points, plan.raw, plan.base_dir,
                                   [(i, plan.points[i]) for i in task], engine)
                   for task in _tasks(plan, todo, engine, workers, chunk_size)]
        for fut in as_completed(futures):
            for index, row in fut.result():
                done[keys[index]] = row
                if writer is not None:
                    writer.writerow(_line(plan, plan.points[index], row))
            if fh is not None:
                fh.flush()
            if bar is not None:
                bar.update(len(fut.result()))
    except BaseException:
        for fut in futures:
            fut.cancel()
        raise
    finally:
        if fh is not None:
            fh.close()
        if bar is not None:
            bar.close()
        if own:
            executor.shutdown(wait=True, cancel_futures=True)
    if csv_path is not None:
        _rewrite(csv_path, plan, done)
        _write_parquet(csv_path)
    rows = tuple({**plan.points[i], **done[k]} for i, k in enumerate(keys))
    return SweepResult(plan, rows, computed=len(todo), csv_path=csv_path)


def _write_parquet(csv_path: Path) -> None:
    """Also write sweep.parquet when pyarrow is installed."""
    try:
        import pyarrow.csv as pacsv
        import pyarrow.parquet as pq
    except ImportError:
        return
    pq.write_table(pacsv.read_csv(csv_path), csv_path.with_suffix(".parquet"))


def dask_executor(address: str) -> Executor:
    """A concurrent.futures executor on the dask.distributed scheduler at ``address``."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise SweepError("--scheduler: needs dask.distributed (pip install 'sumo-vring[dask]')") from None
    return Client(address).get_executor()


# ----------------------------------------------------------------------------------------------------------
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m sumo_vring.sweep",
                                description="Sweep scenario parameters over a grid; one CSV row per run.")
    p.add_argument("scenario", help="preset name or scenario TOML file")
    p.add_argument("--grid", action="append", default=[], metavar="KEY=START:STOP[:STEP]|KEY=V1,V2",
                   help="a swept parameter (repeatable; Cartesian product, first slowest)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="overrides",
                   help="a fixed override applied before the grid (repeatable)")
    p.add_argument("--engine", choices=ENGINES, default="batch")
    p.add_argument("--out", required=True, help="output folder (sweep.csv, sweep.json); re-run to resume")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: all cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on a dask.distributed scheduler, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--chunk-size", type=int, default=None, help="batch engine: runs per task")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    prog = "sumo_vring.sweep"
    try:
        if args.workers is not None and args.workers < 1:
            raise SweepError(f"--workers {args.workers}: must be >= 1")
        if args.chunk_size is not None and args.chunk_size < 1:
            raise SweepError(f"--chunk-size {args.chunk_size}: must be >= 1")
        plan = prepare(args.scenario, args.grid, args.overrides)
        executor = dask_executor(args.scheduler) if args.scheduler else None
        result = run_sweep(plan, engine=args.engine, executor=executor, workers=args.workers, out=args.out,
                           chunk_size=args.chunk_size, progress=not args.no_progress)
    except (SweepError, ScenarioError) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{prog}: interrupted; finished runs are in {args.out}: re-run the same command to resume",
              file=sys.stderr)
        return 130
    n = len(result.rows)
    bad = sum(1 for r in result.rows if r["status"] != "ok")
    print(f"{n} runs ({result.computed} computed, {n - result.computed} resumed, {bad} not ok) -> "
          f"{result.csv_path}")
    return 0


if __name__ == "__main__":
    from sumo_vring.sweep import main as _main  # run under the importable name (pickling, dask)
    raise SystemExit(_main())
