"""Parameter sweeps: any scenario parameter over a grid, on the batch or the SUMO engine, resumable.

A grid axis is ``KEY=START:STOP[:STEP]`` (inclusive; STEP defaults to 1; integer bounds and step give
integers) or ``KEY=V1,V2,...``; KEY is any ``--set`` key of :func:`sumo_vring.scenario.set_path`
(``cav.beta``, ``n_behind``, ``lead.sine_omega``, ``energy.c_r``, ...). Several axes form their Cartesian
product, the first axis varying slowest. Values are taken as decimals (``0:1:0.05`` gives exactly the
floats 0.05, 0.1, 0.15, ... that ``--set cav.beta=0.15`` would).

Every grid point is validated before anything runs (:class:`SweepError`, one line). The number of points is
counted from the axis specs before any value is made (a range's count from its decimal bounds), and a sweep
of more than :data:`MAX_POINTS` points is refused unless ``max_points`` (``--max-points``) allows it: every
point's scenario is built and held in memory (about 1-2 ms and 9 kB per point on 2 cores, so the default
limit is 2-3 minutes of validation and about 1 GB). The result is a tidy
table, one row per run: the swept values, ``status`` ("ok", "collision", "unstable" or "error: ..."),
``collision``, ``collision_time`` [s], and per vehicle ``energy_<id>`` (w(t_f) [J/kg]), ``min_speed_<id>``
[m/s] and ``min_headway_<id>`` [m]. With ``out`` the rows are appended to ``out/sweep.csv`` as runs
finish; re-running the same sweep skips the points already there, and a finished sweep rewrites the file
in grid order, so identical inputs give a byte-identical file. ``sweep.json`` and ``sweep.csv`` are read and
checked (a different sweep, a corrupt file) before anything is written, and are created only when the first
run finishes: an interrupted or refused sweep leaves no new files.

Work is handed to any :class:`concurrent.futures.Executor` (default: a local process pool over all cores;
one SUMO per worker process, as libsumo allows one instance per process). The batch engine sends chunks of
runs of one structure (:func:`sumo_vring.engines.batch.plan_batches`); the SUMO engine one run per task.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import csv
import decimal
import io
import itertools
import json
import math
import os
import signal
import sys
import tempfile
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from pathlib import Path
from typing import Any, Iterable, Iterator, Mapping, Sequence

import numpy as np

from sumo_vring.atomic import atomic_write, replacing
from sumo_vring.cli_common import OneLineParser, pending_signals, run_command, signals_deferred
from sumo_vring.errors import OutputError, ScenarioError, SweepError
from sumo_vring.engines import SWEEP_ENGINES as ENGINES
from sumo_vring.outputs import OutputRoot, check_out
from sumo_vring.points import PointBuilder
from sumo_vring.scenario import Scenario, parse_value, read_raw, set_path

__all__ = ["Axis", "Plan", "SweepResult", "SweepError", "InlineExecutor", "MAX_POINTS", "parse_axis",
           "grid_points", "prepare", "run_sweep", "dask_client", "dask_executor", "progress_bar", "completed",
           "stop_pool", "worker_init", "main"]

CSV_NAME = "sweep.csv"
META_NAME = "sweep.json"
PARQUET_NAME = "sweep.parquet"
FIXED_COLUMNS = ("status", "collision", "collision_time")
#: the most grid points a sweep may have unless ``max_points`` / ``--max-points`` says otherwise
MAX_POINTS = 100_000
#: how long ``--scheduler`` may take to connect [s]
SCHEDULER_TIMEOUT = 5.0
#: local worker processes allowed per core (``--workers``)
WORKERS_PER_CORE = 4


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


def _too_many(what: str, count: int | Decimal, max_points: int) -> SweepError:
    text = str(count) if count < 10 ** 15 else f"about {Decimal(count):.3E}"
    return SweepError(f"{what}: {text} points, more than the limit of {max_points} (--max-points N allows "
                      f"more; every point is built and held in memory)")


def range_count(spec: str, start: Decimal, stop: Decimal, step: Decimal) -> Decimal:
    """How many values START:STOP:STEP has, from the decimal bounds, without making any of them."""
    with decimal.localcontext() as ctx:
        ctx.prec = 60
        ctx.traps[decimal.Inexact] = False
        try:
            return ((stop - start) / step).to_integral_value(rounding=decimal.ROUND_FLOOR) + 1
        except decimal.DecimalException:
            raise SweepError(f"--grid {spec}: the range has too many points to count") from None


def parse_axis(spec: str, *, max_points: int = MAX_POINTS) -> Axis:
    """``KEY=START:STOP[:STEP]`` or ``KEY=V1,V2,...`` -> :class:`Axis` (SweepError on bad input).

    A range longer than ``max_points`` is refused before any of its values is made."""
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
        count = range_count(spec, start, stop, step)
        if count > max_points:
            raise _too_many(f"--grid {spec}", count, max_points)
        as_int = all(_is_int(p) for p in parts)
        values = tuple(int(start + i * step) if as_int else float(start + i * step) for i in range(int(count)))
    else:
        items = [t.strip() for t in text.split(",")]
        if any(not t for t in items):
            raise SweepError(f"--grid {spec}: empty value in the list")
        if len(items) > max_points:
            raise _too_many(f"--grid {spec[:60]}...", len(items), max_points)
        values = tuple(parse_value(t, f"--grid {key}") for t in items)
    seen: dict[Any, Any] = {}
    for value in values:   # one point per value: 1 and 1.0 are the same point
        same = float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else canonical(value)
        if same in seen:
            raise SweepError(f"--grid {key}: the value {canonical(seen[same])} is listed twice (the same point "
                             f"would run twice)")
        seen[same] = value
    return Axis(key, values)


def count_points(axes: Sequence[Axis]) -> int:
    """The number of grid points: the product of the axis lengths."""
    return math.prod(len(a) for a in axes)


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
    """The scenario of one grid point (ScenarioError if invalid); many points: :class:`PointBuilder`."""
    r = copy.deepcopy(dict(raw))
    for key, value in point.items():
        set_path(r, key, value)
    return Scenario.from_dict(r, base_dir=base_dir)


def progress_bar(progress: bool | None, **kw):
    """A tqdm bar on stderr; ``progress`` True: always, None: only when stderr is a terminal, False: never."""
    from tqdm import tqdm
    return tqdm(file=sys.stderr, disable=None if progress is None else not progress, dynamic_ncols=True, **kw)


def parse_grid(specs: Sequence[Axis | str], *, max_points: int = MAX_POINTS) -> tuple[Axis, ...]:
    """Parse the axes and check their number, duplicates and point count (SweepError, one line)."""
    axes = tuple(parse_axis(a, max_points=max_points) if isinstance(a, str) else a for a in specs)
    if not axes:
        raise SweepError("sweep: give at least one --grid KEY=START:STOP[:STEP]")
    keys = [a.key for a in axes]
    dup = next((k for k in keys if keys.count(k) > 1), None)
    if dup:
        raise SweepError(f"--grid {dup}: swept twice")
    n = count_points(axes)
    if n > max_points:
        raise _too_many(f"--grid {' x '.join(str(len(a)) for a in axes)}", n, max_points)
    return axes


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


def worker_init() -> None:
    """Pool workers leave Ctrl-C to the main process (which stops them) and die quietly on SIGTERM.

    A worker is forked inside :func:`signals_deferred`: a SIGTERM it got before this ran is acted on now."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if signal.SIGTERM in pending_signals:
        os.kill(os.getpid(), signal.SIGTERM)
    pending_signals.clear()


def stop_pool(pool: ProcessPoolExecutor) -> None:
    """Interrupted: drop the queued tasks and end the running ones now instead of waiting for them.

    The futures are not cancelled from here: Python 3.11's pool manager thread would then mark them
    broken after they were cancelled and print an InvalidStateError traceback."""
    processes = list((getattr(pool, "_processes", None) or {}).values())   # shutdown() forgets them
    manager = getattr(pool, "_executor_manager_thread", None)
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        with contextlib.suppress(Exception):
            proc.terminate()
    if manager is not None:          # it winds the pool up; left running, it races the exit handlers
        manager.join(timeout=30)


def _cell(value: Any) -> str:
    if isinstance(value, float) and math.isnan(value):
        return ""
    return canonical(value)


def _parse_cell(column: str, text: str) -> Any:
    if column == "status":
        return text
    if column == "collision":
        if text not in ("true", "false"):
            raise ValueError(f"collision = {text!r} is not true or false")
        return text == "true"
    try:
        return float(text) if text else math.nan
    except ValueError:
        raise ValueError(f"{column} = {text[:40]!r} is not a number") from None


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


OUT_FILES = (META_NAME, CSV_NAME, PARQUET_NAME)


def check_sweep_out(out: str | Path) -> Path:
    """``out`` can hold a sweep's files (OutputError, one line, nothing created; see outputs.check_out)."""
    if isinstance(out, str) and not out.strip():
        raise OutputError(f"--out {out!r}: must name a folder")   # Path("") would be the current folder
    return check_out(out, files=OUT_FILES)


def sweep_meta(scenario: str | Path, overrides: Iterable[str], axes: Sequence[Axis],
               engine: str) -> dict[str, Any]:
    """What ``sweep.json`` records: a folder holds one sweep, and only the same one resumes there."""
    return {"scenario": str(scenario), "overrides": list(overrides), "engine": engine,
            "grid": {a.key: [canonical(v) for v in a.values] for a in axes}}


def _meta(plan: Plan, engine: str) -> dict[str, Any]:
    return sweep_meta(plan.scenario, plan.overrides, plan.axes, engine)


def _corrupt(path: Path, why: str) -> SweepError:
    return SweepError(f"{str(path)!r} is corrupt ({why}): it was left as it is; move it away or use another "
                      f"--out folder")


def check_meta(out: str | Path, meta: Mapping[str, Any]) -> None:
    """Refuse (SweepError, one line, nothing written) an ``out`` whose ``sweep.json`` is corrupt or records
    another sweep; an absent file is fine."""
    path = Path(out) / META_NAME
    if not path.exists():
        return
    try:
        old = json.loads(path.read_bytes().decode("utf-8"))
    except OSError as exc:
        raise SweepError(f"{str(path)!r}: cannot be read: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise _corrupt(path, f"not UTF-8 text at byte {exc.start}") from None
    except json.JSONDecodeError as exc:
        raise _corrupt(path, f"invalid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}") from None
    if not isinstance(old, dict) or not isinstance(old.get("grid"), dict):
        raise _corrupt(path, "not a sweep record: no 'grid' table")
    if old != dict(meta):
        raise SweepError(f"--out {str(out)!r}: holds a different sweep ({old.get('scenario')!r}, engine "
                         f"{old.get('engine')!r}, grid {', '.join(map(str, old['grid']))}): use another folder")


def read_rows(path: Path, plan: Plan) -> tuple[dict[str, dict[str, Any]], bool]:
    """The finished rows of ``sweep.csv`` by point key, and whether the file must be rewritten before rows
    are appended (its last line was cut by an interruption). Reads only; SweepError if it is corrupt."""
    if not path.exists():
        return {}, False
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise SweepError(f"{str(path)!r}: cannot be read: {exc.strerror}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise _corrupt(path, f"not UTF-8 text at byte {exc.start}") from None
    repair = not text.endswith("\n")
    text = text[: text.rfind("\n") + 1]        # drop a last line cut short by an interruption
    keys = [a.key for a in plan.axes]
    wanted = {point_key(p) for p in plan.points}
    done: dict[str, dict[str, Any]] = {}
    reader = csv.reader(io.StringIO(text, newline=""))
    try:
        header = next(reader, None)
        if header is None:
            return done, True
        if tuple(header) != plan.columns:
            raise SweepError(f"{str(path)!r}: its header has other columns than this sweep "
                             f"({', '.join(header)[:80]}...): it was left as it is; use another --out folder")
        for cells in reader:
            where = f"line {reader.line_num}"
            if len(cells) != len(plan.columns):
                raise _corrupt(path, f"{where} has {len(cells)} cells, the header {len(plan.columns)}")
            row = dict(zip(plan.columns, cells))
            key = ";".join(f"{k}={row[k]}" for k in keys)
            if key not in wanted:
                raise _corrupt(path, f"{where}: {key[:80]} is not a point of this sweep")
            try:
                done[key] = {c: _parse_cell(c, t) for c, t in row.items() if c not in keys}
            except ValueError as exc:
                raise _corrupt(path, f"{where}: {exc}") from None
    except csv.Error as exc:
        raise _corrupt(path, f"line {reader.line_num}: {exc}") from None
    return done, repair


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


class _Store:
    """``out/sweep.json`` and ``out/sweep.csv`` of one sweep.

    Constructing it only reads and checks (SweepError for another sweep or a corrupt file). The folder is
    made by :meth:`open` (before the first run, so an unusable location fails before any computing); the
    files are written from the first finished task on, so nothing new is left if no run finishes."""

    def __init__(self, out: Path, plan: Plan, engine: str):
        self.out, self.plan = out, plan
        self.meta = _meta(plan, engine)
        self.meta_path, self.csv_path = out / META_NAME, out / CSV_NAME
        check_sweep_out(out)
        check_meta(out, self.meta)
        self.done, self._repair = read_rows(self.csv_path, plan)
        self._fh = None
        self._writer = None

    def open(self, root: OutputRoot) -> None:
        """Create ``out`` if needed and check that files can be made in it (nothing is left in it)."""
        try:
            root.ensure()
            tempfile.TemporaryFile(dir=self.out).close()
        except OSError as exc:
            raise OutputError(f"--out {str(self.out)!r}: cannot write there: {exc.strerror or exc}") from None

    def append(self, plan: Plan, items: Sequence[tuple[int, Mapping[str, Any]]]) -> None:
        if self._fh is None:
            if not self.meta_path.exists():
                atomic_write(self.meta_path, lambda fh: fh.write(json.dumps(self.meta, indent=1) + "\n"))
            if self._repair or not self.csv_path.exists():
                _rewrite(self.csv_path, plan, self.done)
            self._fh = self.csv_path.open("a", newline="")
            self._writer = csv.writer(self._fh, lineterminator="\n")
        for index, row in items:
            self._writer.writerow(_line(plan, plan.points[index], row))
        self._fh.flush()

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def finish(self, done: Mapping[str, Mapping[str, Any]]) -> None:
        """All runs done: the CSV in grid order (and sweep.parquet with pyarrow)."""
        self.close()
        if not self.meta_path.exists():
            atomic_write(self.meta_path, lambda fh: fh.write(json.dumps(self.meta, indent=1) + "\n"))
        _rewrite(self.csv_path, self.plan, done)
        _write_parquet(self.csv_path)


def kept_rows(out: str | Path) -> int | None:
    """How many finished runs ``out/sweep.csv`` holds (None: there is no such file)."""
    path = Path(out) / CSV_NAME
    try:
        with path.open("rb") as fh:
            complete = sum(1 for line in fh if line.endswith(b"\n"))
    except OSError:
        return None
    return max(0, complete - 1)


def _tasks(plan: Plan, todo: Sequence[int], engine: str, workers: int, chunk_size: int | None):
    """Work units: one point (SUMO), or chunks of points of one structure (batch)."""
    if engine == "sumo":
        return [[i] for i in todo]
    from sumo_vring.engines.batch import plan_batches
    tasks = []
    for group in plan_batches([plan.scenarios[i] for i in todo]):
        idx = [todo[g] for g in group]
        size = chunk_size or max(1, math.ceil(len(idx) / max(1, workers)))
        tasks.extend(idx[a:a + size] for a in range(0, len(idx), size))
    return tasks


def completed(executor: Executor, tasks: Sequence, futures: list[Future], submit) -> Iterator[Future]:
    """The futures of ``tasks`` as they complete (appended to ``futures`` as they are submitted).

    An :class:`InlineExecutor` computes at submit time, so each of its results is handed back before the
    next task starts (and so written, and kept if interrupted). A process pool forks its workers while the
    tasks are submitted: no interruption meanwhile (:func:`signals_deferred`)."""
    if isinstance(executor, InlineExecutor):
        for task in tasks:
            futures.append(submit(task))
            yield futures[-1]
        return
    with signals_deferred() if isinstance(executor, ProcessPoolExecutor) else contextlib.nullcontext():
        futures.extend(submit(task) for task in tasks)
    yield from as_completed(futures)


def run_sweep(scenario: str | Path | Plan, grid: Sequence[Axis | str] = (), *, overrides: Iterable[str] = (),
              engine: str = "batch", executor: Executor | None = None, workers: int | None = None,
              out: str | Path | None = None, chunk_size: int | None = None, progress: bool | None = True,
              max_points: int = MAX_POINTS) -> SweepResult:
    """Run a sweep (see the module docstring); ``scenario`` may be a :class:`Plan` from :func:`prepare`.

    ``progress``: True shows a bar on stderr, None only when stderr is a terminal, False never. With
    ``out``, the folder is checked before anything runs (see :class:`_Store`); an interruption keeps the
    finished rows (re-run to resume) and stops the default process pool at once."""
    if engine not in ENGINES:
        raise SweepError(f"engine = {engine!r}: must be one of {', '.join(ENGINES)}")
    if out is not None:
        check_sweep_out(out)
    if isinstance(scenario, Plan):
        plan = scenario
    else:
        axes = parse_grid(grid, max_points=max_points)
        if out is not None:
            check_meta(out, sweep_meta(scenario, overrides, axes, engine))
        plan = prepare(scenario, axes, overrides, max_points=max_points, progress=progress)
    keys = [point_key(p) for p in plan.points]
    store = _Store(Path(out), plan, engine) if out is not None else None
    done = dict(store.done) if store is not None else {}
    todo = [i for i, k in enumerate(keys) if k not in done]
    workers = workers or os.cpu_count() or 1
    tasks = _tasks(plan, todo, engine, workers, chunk_size)
    with OutputRoot(out if out is not None else ".") as root:
        if store is not None:
            store.open(root)
        own = executor is None and bool(tasks)
        if own:
            executor = (InlineExecutor() if workers == 1 else
                        ProcessPoolExecutor(max_workers=min(workers, len(tasks)), initializer=worker_init))
        futures: list[Future] = []
        try:
            with progress_bar(progress, total=len(keys), initial=len(keys) - len(todo), unit="run",
                      desc=Path(str(plan.scenario)).stem) as bar:
                inline = isinstance(executor, InlineExecutor)   # in this process: the plan's own scenarios
                for fut in completed(executor, tasks, futures,
                                      lambda task: executor.submit(run_points, plan.raw, plan.base_dir,
                                                                   [(i, plan.points[i]) for i in task], engine,
                                                                   [plan.scenarios[i] for i in task] if inline
                                                                   else None)):
                    rows = fut.result()
                    for index, row in rows:
                        done[keys[index]] = row
                    if store is not None:
                        store.append(plan, rows)
                    bar.update(len(rows))
        except BaseException:
            if own and isinstance(executor, ProcessPoolExecutor):
                with signals_deferred(deliver=False):   # a second Ctrl-C must not stop the stopping
                    stop_pool(executor)                # (its manager thread cancels the queued tasks)
            else:
                for fut in futures:
                    fut.cancel()
            raise
        finally:
            if store is not None:
                store.close()
            if own:
                executor.shutdown(wait=True, cancel_futures=True)
        if store is not None:
            store.finish(done)
    rows = tuple({**plan.points[i], **done[k]} for i, k in enumerate(keys))
    return SweepResult(plan, rows, computed=len(todo), csv_path=store.csv_path if store is not None else None)


def _write_parquet(csv_path: Path) -> None:
    """Also write sweep.parquet when pyarrow is installed (atomically)."""
    try:
        import pyarrow.csv as pacsv
        import pyarrow.parquet as pq
    except ImportError:
        return
    with replacing(csv_path.with_suffix(".parquet")) as tmp:
        pq.write_table(pacsv.read_csv(csv_path), tmp)


def dask_client(address: str, *, timeout: float = SCHEDULER_TIMEOUT):
    """A dask.distributed Client of the scheduler at ``address`` (SweepError, one line, if it cannot be
    reached within ``timeout`` seconds)."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise SweepError("--scheduler: needs dask.distributed (pip install 'sumo-vring[dask]')") from None
    import logging
    quiet = [logging.getLogger(name) for name in ("distributed", "distributed.client", "distributed.comm.core")]
    levels = [log.level for log in quiet]
    for log in quiet:
        log.setLevel(logging.CRITICAL)
    try:
        return Client(address, timeout=timeout)
    except Exception as exc:  # noqa: BLE001 - OSError (timeout), ValueError (address), AssertionError (port)
        why = " ".join(str(exc).split()) or type(exc).__name__
        raise SweepError(f"--scheduler {address!r}: cannot connect within {timeout:g} s: {why}") from None
    finally:
        for log, level in zip(quiet, levels):
            log.setLevel(level)


def dask_executor(address: str) -> Executor:
    """A concurrent.futures executor on the dask.distributed scheduler at ``address``."""
    return dask_client(address).get_executor()


def check_workers(flag: str, value: int | None, *, local: bool = True) -> None:
    """``--workers`` / ``--chunk-size``: >= 1; local worker processes at most WORKERS_PER_CORE per core."""
    if value is None:
        return
    if value < 1:
        raise SweepError(f"{flag} {value}: must be >= 1")
    if local and flag == "--workers":
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
        if value > WORKERS_PER_CORE * cores:
            raise SweepError(f"{flag} {value}: at most {WORKERS_PER_CORE} local processes per core "
                             f"({WORKERS_PER_CORE * cores} on this machine's {cores} cores)")


@contextlib.contextmanager
def scheduler_executor(address: str | None):
    """The dask executor of ``--scheduler`` (None: yield None, the local pool), closed on leaving."""
    if address is None:
        yield None
        return
    client = dask_client(address)
    try:
        yield client.get_executor()
    finally:
        with contextlib.suppress(Exception):
            client.close(timeout=SCHEDULER_TIMEOUT)


# ----------------------------------------------------------------------------------------------------------
PROG = "sumo_vring.sweep"


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="python -m sumo_vring.sweep",
                      description="Sweep scenario parameters over a grid; one CSV row per run.")
    p.add_argument("scenario", help="preset name or scenario TOML file")
    p.add_argument("--grid", action="append", default=[], metavar="KEY=START:STOP[:STEP]|KEY=V1,V2",
                   help="a swept parameter (repeatable; Cartesian product, first slowest)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="overrides",
                   help="a fixed override applied before the grid (repeatable)")
    p.add_argument("--engine", choices=ENGINES, default="batch")
    p.add_argument("--out", required=True, help="output folder (sweep.csv, sweep.json); re-run to resume")
    p.add_argument("--workers", type=int, default=None,
                   help=f"local worker processes (default: all cores; at most {WORKERS_PER_CORE} per core)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help=f"run on a dask.distributed scheduler, e.g. tcp://10.0.0.5:8786 (connects within "
                        f"{SCHEDULER_TIMEOUT:g} s or fails)")
    p.add_argument("--chunk-size", type=int, default=None, help="batch engine: runs per task")
    p.add_argument("--max-points", type=int, default=MAX_POINTS, metavar="N",
                   help=f"refuse grids of more than N points (default {MAX_POINTS})")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bars (by default they show when stderr is a terminal)")
    return p


def _body(args: argparse.Namespace) -> int:
    check_workers("--workers", args.workers, local=args.scheduler is None)
    check_workers("--chunk-size", args.chunk_size)
    if args.max_points < 1:
        raise SweepError(f"--max-points {args.max_points}: must be >= 1")
    progress = False if args.no_progress else None
    axes = parse_grid(args.grid, max_points=args.max_points)
    check_sweep_out(args.out)
    check_meta(args.out, sweep_meta(args.scenario, args.overrides, axes, args.engine))
    plan = prepare(args.scenario, axes, args.overrides, max_points=args.max_points, progress=progress)
    with scheduler_executor(args.scheduler) as executor:
        result = run_sweep(plan, engine=args.engine, executor=executor, workers=args.workers, out=args.out,
                           chunk_size=args.chunk_size, progress=progress)
    n = len(result.rows)
    bad = sum(1 for r in result.rows if r["status"] != "ok")
    print(f"{n} runs ({result.computed} computed, {n - result.computed} resumed, {bad} not ok) -> "
          f"{result.csv_path}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """The command line (see the module docstring): exit 0 done, 2 bad input (one line, nothing written),
    130 / 143 interrupted (the finished runs are kept; re-run the same command to resume)."""
    args = build_parser().parse_args(argv)

    def kept() -> str:
        n = kept_rows(args.out)
        if n is None:
            return "nothing written"
        return f"{n} finished run{'' if n == 1 else 's'} kept in {args.out}: re-run the same command to resume"

    return run_command(PROG, lambda: _body(args), kept=kept)


if __name__ == "__main__":
    from sumo_vring.sweep import main as _main  # run under the importable name (pickling, dask)
    raise SystemExit(_main())
