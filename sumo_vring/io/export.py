"""Run output: ``trajectories.csv`` and ``summary.json``, written atomically.

``trajectories.csv`` has one row per vehicle per step, vehicles in chain order (lead first)::

    time, id, role, position, speed, accel_cmd, accel, headway, energy

time [s]; position = rear-bumper coordinate s [m] (odometer-like, continuous across ring laps);
speed [m/s]; accel_cmd = u(t) [m/s^2]; accel = realised sat(u(t - tau)) [m/s^2]; headway h [m] (empty for
the lead of a straight road); energy = w(t) [J/kg], eq. (energy_consumption); mode = the control mode in
force: for traffic control (tc/atc/ctc) "atc" etc. while every V2X term is live, the fallback "acc"/"cc"/"ccc"
or "partial" while feedback is missing; for every other vehicle its law ("ovm", "acc", ...) or "prescribed"
(the lead, a replayed vehicle; one with ``replay.until`` says "prescribed" on the rows before
t = until and its law's name from then on).

``trajectories.parquet`` (``--format parquet``, needs the optional pyarrow: ``pip install
'sumo-vring[parquet]'``) has the same rows and columns: ``time`` and the numbers as float64 (an empty CSV
field is null), ``id``, ``role`` and ``mode`` as dictionary-encoded strings, one row group per chunk.

Both are written by a :class:`TrajectoryWriter`, which a run streams its kept steps to in chunks
(:class:`sumo_vring.engines.recorder.Recorder`), so a long run never holds its trajectories in memory; for a run
held in memory :func:`write_trajectories` hands it the whole run as one chunk, which gives the same bytes.

Every file is written to a temporary name in the same folder and renamed into place, so an error or
Ctrl-C never leaves a half-written file; :func:`output_folder` does the same for a whole run folder.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import platform
import shutil
import tempfile
from pathlib import Path
from typing import Any, Iterator

import numpy as np

import sumo_vring
from controllers import registry
from sumo_vring.io import csvtext
from sumo_vring.core.atomic import atomic_write, current_umask, publish_mode
from sumo_vring.engines.result import RunResult

COLUMNS = ("time", "id", "role", "position", "speed", "accel_cmd", "accel", "headway", "energy", "mode")
#: the numeric columns after time, and the recorder quantity each one is
NUMERIC = (("position", "s"), ("speed", "v"), ("accel_cmd", "u"), ("accel", "a"), ("headway", "h"),
           ("energy", "w"))
#: significant digits written: 1e-6 m resolution on roads up to 1e7 m
DIGITS = 13
#: trajectory file formats (``--format``)
FORMATS = ("csv", "parquet")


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
        elif veh.law is None or _replayed_throughout(veh):
            out.append("prescribed")
        else:
            out.append(registry.name_of(veh.law))
    return out


def constant_modes(scenario) -> list[str]:
    """Per vehicle its mode with ideal links (see :func:`modes`): V2X link models change it per step."""
    out: list[str] = []
    for veh in scenario.vehicles:
        if veh.law is not None and veh.law.n_connected:
            out.append(registry.name_of(veh.law))
        elif veh.law is None or _replayed_throughout(veh):
            out.append("prescribed")
        else:
            out.append(registry.name_of(veh.law))
    return out


def _replayed_throughout(veh) -> bool:
    """A replayed vehicle without ``until`` (or with no law to hand over to) is prescribed on every row."""
    replay = getattr(veh, "replay", None)
    return replay is not None and (veh.law is None or not math.isfinite(replay.until))


def replay_handovers(scenario) -> dict[int, int]:
    """Vehicle index -> the first step its law drives, for replayed vehicles with ``replay.until``: their
    rows before it say ``prescribed``."""
    out = {}
    for i, veh in enumerate(scenario.vehicles):
        replay = getattr(veh, "replay", None)
        if replay is not None and veh.law is not None and math.isfinite(replay.until):
            out[i] = replay.replayed_steps(scenario.step, scenario.n_steps)
    return out


def has_parquet() -> bool:
    """Whether the optional pyarrow (``pip install 'sumo-vring[parquet]'``) can be imported."""
    try:
        import pyarrow.parquet  # noqa: F401
    except ImportError:
        return False
    return True


def mode_codes(modes: list[np.ndarray | str], m: int, dtype) -> tuple[list[str], np.ndarray]:
    """The sorted distinct mode names of one block of ``m`` steps and each [step, vehicle]'s index into them
    (``modes``: per vehicle a constant name or its names per step), for both trajectory writers."""
    per_step = {i: np.unique(np.asarray(md, dtype=object).astype(str), return_inverse=True)
                for i, md in enumerate(modes) if not isinstance(md, str)}
    names = sorted({md for md in modes if isinstance(md, str)} | {x for values, _ in per_step.values()
                                                                 for x in values.tolist()})
    lookup = {x: j for j, x in enumerate(names)}
    code = np.empty((m, len(modes)), dtype=dtype)
    for i, md in enumerate(modes):
        if isinstance(md, str):
            code[:, i] = lookup[md]
        else:
            values, inverse = per_step[i]
            code[:, i] = np.array([lookup[x] for x in values.tolist()], dtype=dtype)[inverse.reshape(-1)]
    return names, code


class TrajectoryWriter:
    """Streams a run's trajectories to ``path`` (see the module docstring): ``write(steps, data)`` per
    chunk (:class:`sumo_vring.engines.recorder.Sink`), then :meth:`close` renames the file into place, or
    :meth:`abort` removes it. Modes: :func:`constant_modes`, those of V2X-linked vehicles step by step from
    :meth:`bind_modes`; or ``modes`` given, per vehicle a string or an array with one entry per row
    written (:func:`modes` of a run held in memory)."""

    suffix = ""

    def __init__(self, path: Path, scenario, dt: float, modes: list[np.ndarray | str] | None = None):
        self.path = Path(path)
        self.ids, self.roles, self.dt = list(scenario.ids), [v.role for v in scenario.vehicles], dt
        self.modes: list = list(constant_modes(scenario) if modes is None else modes)
        self.handovers = replay_handovers(scenario)
        self._v2x = None
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".tmp", dir=self.path.parent)
        os.close(fd)
        self.tmp = Path(tmp)
        self.rows = 0          # rows written (steps x vehicles)
        self._written = 0      # steps written
        try:
            self._open()
        except BaseException:
            os.unlink(self.tmp)
            raise

    def bind_modes(self, v2x) -> None:
        """Take the modes of the V2X-linked vehicles from ``v2x`` (:class:`sumo_vring.model.connectivity.V2X`)."""
        self._v2x = v2x
        if v2x is not None:
            self._dynamic = {fb.index: (np.array(fb.names, dtype=object), codes)
                             for fb, codes in zip(v2x.feedback, v2x.codes)}
            for i in self._dynamic:
                self.modes[i] = None

    def _modes_of(self, steps: np.ndarray) -> list[np.ndarray | str]:
        """Per vehicle a constant mode or the mode of each of ``steps`` (ascending step indices)."""
        out = []
        for i, m in enumerate(self.modes):
            if isinstance(m, str):
                out.append(m)
            elif m is not None:
                out.append(np.asarray(m)[self._written:self._written + len(steps)])
            else:
                names, codes = self._dynamic[i]
                lo = int(steps[0])
                window = np.fromiter(codes[lo:int(steps[-1]) + 1], dtype=int)
                out.append(names[window[steps - lo]].astype(str))
        for i, first in self.handovers.items():   # replayed up to ``until``, then the law
            if steps[0] < first:
                row = np.broadcast_to(np.asarray(out[i], dtype=object), steps.shape).copy()
                row[steps < first] = "prescribed"
                out[i] = row
        return out

    def write(self, steps: np.ndarray, data: dict[str, np.ndarray]) -> None:
        if len(steps):
            self._write(np.asarray(steps), data, self._modes_of(np.asarray(steps)))
            self._written += len(steps)
            self.rows += len(steps) * len(self.ids)

    def close(self) -> Path:
        """Finish the file and rename it into place; returns its path."""
        self._close()
        publish_mode(self.tmp)
        os.replace(self.tmp, self.path)
        return self.path

    def abort(self) -> None:
        """Drop the partial file."""
        with contextlib.suppress(Exception):
            self._close()
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.tmp)

    # the format
    def _open(self) -> None: ...
    def _write(self, steps, data, modes) -> None: ...
    def _close(self) -> None: ...


class CsvWriter(TrajectoryWriter):
    """trajectories.csv (see the module docstring)."""

    suffix = ".csv"

    #: rows formatted at a time (bounds the memory of the byte matrices, ~250 bytes a row)
    BLOCK_ROWS = 20_000

    def _open(self) -> None:
        self.handle = open(self.tmp, "wb")
        self.handle.write((",".join(COLUMNS) + "\n").encode())
        self._id_text = csvtext.strings(self.ids)
        self._role_text = csvtext.strings(self.roles)

    def _write(self, steps, data, modes) -> None:
        # the text of _fmt per value (C's %.13g, "" for NaN; csvtext.g13), built as byte matrices a block of
        # steps at a time: ~1 us a row instead of ~25 us for a Python call per value
        m, n = len(steps), len(self.ids)
        if n == 0:
            return
        names, code = mode_codes(modes, m, np.intp)
        time = np.asarray(steps) * self.dt
        if csvtext.use_compiled(m * n):
            self._write_compiled(time, data, names, code)
            return
        mode_text, mode_len = csvtext.strings(names)
        time_text, time_len = csvtext.g13(time)
        per = max(1, self.BLOCK_ROWS // n)
        for k0 in range(0, m, per):
            k1 = min(m, k0 + per)
            step = np.repeat(np.arange(k0, k1), n)
            veh = np.tile(np.arange(n), k1 - k0)
            mode = code[k0:k1].reshape(-1)
            fields = [(time_text[step], time_len[step]), (self._id_text[0][veh], self._id_text[1][veh]),
                      (self._role_text[0][veh], self._role_text[1][veh])]
            fields += [csvtext.g13(data[q][k0:k1]) for _, q in NUMERIC]
            fields.append((mode_text[mode], mode_len[mode]))
            self.handle.write(csvtext.rows(fields))

    def _write_compiled(self, time, data, names, code) -> None:
        """The same bytes from the compiled writer (csvtext.rows_compiled), a block of steps at a time."""
        m, n = code.shape
        kinds = sorted(set(self.roles))
        role = len(self.ids) + np.array([kinds.index(r) for r in self.roles])
        first_mode = len(self.ids) + len(kinds)
        per = max(1, 10 * self.BLOCK_ROWS // n)
        spec = [-4, -1, -2] + list(range(len(NUMERIC))) + [-3]
        for k0 in range(0, m, per):
            k1 = min(m, k0 + per)
            stamps = [_fmt(t) for t in time[k0:k1].tolist()]     # one time field per step
            table = list(self.ids) + kinds + names + stamps
            numbers = np.stack([data[q][k0:k1] for _, q in NUMERIC], axis=-1)
            texts = np.empty((k1 - k0, n, 4), dtype=np.int64)
            texts[:, :, 0] = np.arange(n)
            texts[:, :, 1] = role
            texts[:, :, 2] = first_mode + code[k0:k1]
            texts[:, :, 3] = (first_mode + len(names) + np.arange(k1 - k0))[:, None]
            self.handle.write(csvtext.rows_compiled(numbers.reshape(-1, len(NUMERIC)), texts.reshape(-1, 4),
                                                    table, spec))

    def _close(self) -> None:
        if not self.handle.closed:
            self.handle.close()


class ParquetWriter(TrajectoryWriter):
    """trajectories.parquet (see the module docstring); one row group per chunk."""

    suffix = ".parquet"

    def _open(self) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq
        self.pa = pa
        text = pa.dictionary(pa.int32(), pa.string())
        fields = [pa.field("time", pa.float64()), pa.field("id", text), pa.field("role", text)]
        fields += [pa.field(c, pa.float64()) for c, _ in NUMERIC] + [pa.field("mode", text)]
        self.schema = pa.schema(fields)
        self.writer = pq.ParquetWriter(str(self.tmp), self.schema)
        n = len(self.ids)
        self._ids = pa.array(self.ids, pa.string())
        roles = sorted(set(self.roles))
        self._roles = pa.array(roles, pa.string())
        self._role_index = np.array([roles.index(r) for r in self.roles], dtype=np.int32)
        self._vehicle = np.arange(n, dtype=np.int32)

    def _write(self, steps, data, modes) -> None:
        pa, m, n = self.pa, len(steps), len(self.ids)
        names, code = mode_codes(modes, m, np.int32)
        cols = [pa.array(np.repeat(steps * self.dt, n)),
                pa.DictionaryArray.from_arrays(pa.array(np.tile(self._vehicle, m)), self._ids),
                pa.DictionaryArray.from_arrays(pa.array(np.tile(self._role_index, m)), self._roles)]
        for _, q in NUMERIC:
            x = np.ascontiguousarray(data[q], dtype=float).reshape(-1)
            nan = np.isnan(x)
            cols.append(pa.array(x, mask=nan) if nan.any() else pa.array(x))
        cols.append(pa.DictionaryArray.from_arrays(pa.array(code.reshape(-1)), pa.array(names, pa.string())))
        self.writer.write_table(pa.Table.from_arrays(cols, schema=self.schema))

    def _close(self) -> None:
        if self.writer is not None:
            self.writer.close()
            self.writer = None


def trajectory_writer(folder: Path, scenario, fmt: str = "csv", **kw) -> TrajectoryWriter:
    """The writer of ``folder/trajectories.<fmt>`` (``fmt`` one of :data:`FORMATS`)."""
    cls = {"csv": CsvWriter, "parquet": ParquetWriter}.get(fmt)
    if cls is None:
        raise ValueError(f"format = {fmt!r}: must be one of {', '.join(FORMATS)}")
    return cls(Path(folder) / f"trajectories{cls.suffix}", scenario, scenario.step, **kw)


def write_trajectories(result: RunResult, path: Path, fmt: str = "csv") -> Path:
    """trajectories.csv (or .parquet) of a run held in memory (see the module docstring)."""
    cls = {"csv": CsvWriter, "parquet": ParquetWriter}[fmt]
    path = Path(path)
    writer = cls(path, result.scenario, result.scenario.step, modes=modes(result))
    try:
        steps = result.steps if result.steps is not None else np.arange(result.time.size)
        cols = trajectory_columns(result)
        writer.write(steps, {q: cols[c] for c, q in NUMERIC})
        return writer.close()
    except BaseException:
        writer.abort()
        raise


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
    whole = result.summary          # over every step, when the arrays do not hold every step
    for i, veh in enumerate(sc.vehicles):
        if whole is None:
            low_v, low_h, w = _min(result.speed[:, i]), _min(result.headway[:, i]), float(result.energy[-1, i])
        else:
            low_v, low_h, w = _min(whole.min_speed[i:i + 1]), _min(whole.min_headway[i:i + 1]), float(whole.energy[i])
        vehicles.append({"id": veh.id, "role": veh.role,
                         "law": None if veh.law is None else registry.name_of(veh.law),
                         "min_speed": low_v, "min_headway": low_h, "energy": w})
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
                     "steps_run": int(result.time.size - 1) if whole is None else whole.steps_run,
                     "v_star": result.v_star,
                     "network": {"kind": sc.network.kind, "file": result.net_file,
                                 "length": result.road_length},
                     "lead": {"accel": [list(p) for p in sc.lead.accel], "sine_amplitude": sc.lead.sine_amplitude,
                              "sine_omega": sc.lead.sine_omega} if not sc.network.is_ring else None,
                     "delays": {v.id: v.delay for v in sc.vehicles if v.law is not None},
                     "parameters": {v.id: _law_dict(v) for v in sc.vehicles if v.law is not None},
                     "energy": {"a_r": sc.energy.a_r, "c_r": sc.energy.c_r},
                     "wall_time_s": round(result.wall_time, 3)},
        "versions": versions(),
    }
    if any(getattr(v, "replay", None) is not None for v in sc.vehicles):   # what compare needs of the run
        from sumo_vring.model.replay import setup as replay_setup
        data["settings"]["recordings"] = replay_setup(sc)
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
    """Read trajectories.csv (or .parquet) back into arrays [steps, vehicles] (for tests and analysis
    scripts); ``ids`` and, from .parquet, ``role`` and ``mode`` [steps, vehicles] too."""
    if Path(path).suffix == ".parquet":
        import pyarrow.parquet as pq
        table = pq.read_table(path)
        ids = list(dict.fromkeys(table.column("id").to_pylist()))
        n = len(ids)
        out: dict[str, Any] = {"ids": ids}
        for col in ("time", "position", "speed", "accel_cmd", "accel", "headway", "energy"):
            out[col] = table.column(col).to_numpy(zero_copy_only=False).astype(float).reshape(-1, n)
        for col in ("role", "mode"):
            out[col] = np.array(table.column(col).to_pylist(), dtype=object).reshape(-1, n)
        return out
    import csv
    with open(path, newline="") as handle:
        rows = list(csv.DictReader(handle))
    ids = list(dict.fromkeys(r["id"] for r in rows))
    n = len(ids)
    out: dict[str, Any] = {"ids": ids}
    for col in ("time", "position", "speed", "accel_cmd", "accel", "headway", "energy"):
        out[col] = np.array([float(r[col]) if r[col] != "" else np.nan for r in rows]).reshape(-1, n)
    return out


__all__ = ["COLUMNS", "FORMATS", "atomic_write", "output_folder", "write_trajectories", "write_summary", "summary",
           "read_trajectories", "versions", "TrajectoryWriter", "CsvWriter", "ParquetWriter", "trajectory_writer",
           "has_parquet"]
