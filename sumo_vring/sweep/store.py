"""A sweep's folder: ``sweep.json`` (which sweep it holds), ``sweep.csv`` (rows appended as runs
finish, rewritten in grid order at the end) and ``sweep.parquet``; read and checked before anything is
written, so a different sweep or a corrupt file is refused in one line."""

from __future__ import annotations

import csv
import io
import json
import math
import tempfile
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

from sumo_vring.core.atomic import atomic_write, replacing
from sumo_vring.core.errors import OutputError, SweepError
from sumo_vring.core.outputs import OutputRoot, check_out
from sumo_vring.core.records import corrupt, differing_record
from sumo_vring.sweep.grid import Axis, canonical, point_key
from sumo_vring.sweep.plan import Plan


CSV_NAME = "sweep.csv"
META_NAME = "sweep.json"
PARQUET_NAME = "sweep.parquet"
OUT_FILES = (META_NAME, CSV_NAME, PARQUET_NAME)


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


def check_meta(out: str | Path, meta: Mapping[str, Any]) -> None:
    """Refuse (SweepError, one line, nothing written) an ``out`` whose ``sweep.json`` is corrupt or records
    another sweep; an absent file is fine."""
    old = differing_record(Path(out) / META_NAME, meta, error=SweepError, kind="sweep", tables=("grid",))
    if old is not None:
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
        raise corrupt(SweepError, path, f"not UTF-8 text at byte {exc.start}") from None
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
                raise corrupt(SweepError, path, f"{where} has {len(cells)} cells, the header {len(plan.columns)}")
            row = dict(zip(plan.columns, cells))
            key = ";".join(f"{k}={row[k]}" for k in keys)
            if key not in wanted:
                raise corrupt(SweepError, path, f"{where}: {key[:80]} is not a point of this sweep")
            try:
                done[key] = {c: _parse_cell(c, t) for c, t in row.items() if c not in keys}
            except ValueError as exc:
                raise corrupt(SweepError, path, f"{where}: {exc}") from None
    except csv.Error as exc:
        raise corrupt(SweepError, path, f"line {reader.line_num}: {exc}") from None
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


def _write_parquet(csv_path: Path) -> None:
    """Also write sweep.parquet when pyarrow is installed (atomically)."""
    try:
        import pyarrow.csv as pacsv
        import pyarrow.parquet as pq
    except ImportError:
        return
    with replacing(csv_path.with_suffix(".parquet")) as tmp:
        pq.write_table(pacsv.read_csv(csv_path), tmp)
