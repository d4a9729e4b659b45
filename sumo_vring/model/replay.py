"""Replay: drive a vehicle by a recorded trajectory instead of a law, and read recordings as they come.

A recording is a CSV file with a header row, a time column [s] and a speed column [m/s] and/or a position
column [m]; other columns are ignored and ``#`` lines are comments, so one file may hold several vehicles
(``lead_speed, cav_speed, ...``) sharing one clock. The column names are given by the scenario's replay
table (defaults ``time``, ``speed``, ``position``; header names match case-insensitively)::

    time,speed,position
    0.0,20.00,103.2
    0.1,19.98,105.2
    ...

* ``time`` must be finite and strictly increasing, at any rate and with any gaps (a field recording at
  10 Hz with drop-outs is read as it is); the run's t = 0 is the file time ``start`` (default: the first
  row) and rows after ``end`` (default: the last row) are not used. Rows before ``start`` are kept for the
  delay-line history (``history = "recording"`` or ``"law"``);
* ``speed`` must be finite and >= 0; it is interpolated linearly to the simulation steps;
* ``position`` (the rear-bumper coordinate along the road, any origin shared by the recordings of one
  scenario) must be finite. With a speed column it only places the vehicle at t = 0
  (``initial = "recording"``) and serves the comparisons and ``history = "law"``; without one, the
  speeds are its central differences at its own rows (second-order one-sided at the ends), then
  interpolated, and the positions must not decrease (a vehicle cannot reverse);
* ``acceleration`` (optional, a replay table's key naming a column [m/s^2], e.g. a filtered IMU signal)
  must be finite; it is the recorded acceleration, else the central difference of the recorded speed at
  its rows; interpolated either way;
* a UTF-8 byte-order mark (Excel's "CSV UTF-8") is skipped, and only the named columns are read, by
  numpy's reader into float arrays (a streaming pass names the first bad line when it refuses one).

A replayed vehicle follows v(t_k) of the recording exactly up to ``until`` (default: the whole run):
a_k = (v_rec(t_{k+1}) - v_k) / dt with neither delay nor saturation (as the prescribed lead), ignoring the
vehicles around it, so a replay is open loop; a law with acceleration feedback reads its ``acceleration``
column, else that a_k. From ``until`` on its own law drives it, from the delay-line history the replayed
steps pushed (:mod:`sumo_vring.model.history`: u(t_k) = a_rec(t_k + tau)). A recording is never extrapolated: it
must cover the replayed part of the run (see :func:`check_covers`).
"""

from __future__ import annotations

import csv
import math
import warnings
from array import array
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sumo_vring.core.errors import ScenarioError

TIME, SPEED, POSITION = "time", "speed", "position"
#: tolerance on the covered time span [s] (clock times of 1e7 s carry ~1e-9 s of rounding)
COVER_TOL = 1e-6


@dataclass(frozen=True, eq=False)
class Recording:
    """A validated recording in run time: row times t - start [s], speeds [m/s], positions [m] (or None)."""

    file: str
    time: np.ndarray = field(repr=False)
    speed: np.ndarray = field(repr=False)
    column: str = SPEED        #: the column the speeds came from ("speed" or "position")
    position: np.ndarray | None = field(default=None, repr=False)
    start: float = 0.0         #: the file time at the run's t = 0 [s]
    until: float = math.inf    #: the vehicle follows the recording for t < until, its own law from then on [s]
    accel: np.ndarray = field(default=None, repr=False)   #: recorded acceleration at the rows [m/s^2]
    accel_column: str | None = None   #: the column ``accel`` came from (None: central differences of ``speed``)
    #: the file's column names: time, speed (or None), position (or None), as the header spells them
    names: tuple = (TIME, SPEED, None)
    extra: dict = field(default_factory=dict, repr=False)   #: further columns read on request, by name

    def __post_init__(self) -> None:
        if self.accel is None:
            object.__setattr__(self, "accel", _derivative(self.speed, self.time))

    @property
    def duration(self) -> float:
        """The run time the recording covers from t = 0 [s]."""
        return float(self.time[-1])

    @property
    def first(self) -> float:
        """Run time of the first row (<= 0: rows before ``start`` are history) [s]."""
        return float(self.time[0])

    def speeds_at(self, t) -> np.ndarray:
        """v_rec(t) by linear interpolation [m/s] (held at the ends)."""
        return np.interp(np.asarray(t, dtype=float), self.time, self.speed)

    def accels_at(self, t) -> np.ndarray:
        """The recorded acceleration at t [m/s^2] (its column, else the central differences of the speed),
        interpolated linearly (held at the ends)."""
        return np.interp(np.asarray(t, dtype=float), self.time, self.accel)

    def positions_at(self, t) -> np.ndarray:
        """s_rec(t) by linear interpolation [m]; ValueError without a position column."""
        if self.position is None:
            raise ValueError(f"{self.file}: has no position column")
        return np.interp(np.asarray(t, dtype=float), self.time, self.position)

    def speed_series(self, n_rows: int, dt: float) -> np.ndarray:
        """v_rec(t_k) for k = 0..n_rows-1, t_k = k dt [m/s]."""
        return self.speeds_at(np.arange(n_rows) * dt)

    def replayed_steps(self, dt: float, n_steps: int) -> int:
        """How many steps k = 0, 1, .. (t_k < until) the recording drives, at most n_steps + 1."""
        if not math.isfinite(self.until):
            return n_steps + 1
        return min(n_steps + 1, int(math.ceil(self.until / dt - 1e-9)))


def _derivative(x: np.ndarray, t: np.ndarray, block: int = 1 << 16) -> np.ndarray:
    """np.gradient(x, t) (central differences, second-order one-sided at the ends), in blocks of ``block``
    rows so that a long recording needs no full-size temporaries; each value is the same formula on the same
    three rows, so the result equals np.gradient's exactly."""
    edge = 2 if t.size > 2 else 1
    if t.size <= block:
        return np.gradient(x, t, edge_order=edge)
    out = np.empty_like(x, dtype=float)
    for i0 in range(0, t.size, block):
        i1 = min(i0 + block, t.size)
        lo, hi = max(i0 - 1, 0), min(i1 + 1, t.size)
        out[i0:i1] = np.gradient(x[lo:hi], t[lo:hi], edge_order=edge)[i0 - lo: i0 - lo + (i1 - i0)]
    return out


def _column(header: list[str], name: str, label: str, file: str) -> int:
    wanted = name.strip().lower()
    if wanted not in header:
        raise ScenarioError(f"{label} = {name!r}: {file!r} has no such column (its header: {','.join(header)})")
    return header.index(wanted)


def _header(path: Path, where: str, name: str) -> tuple[list[str], int]:
    """The header row (the first row that is neither blank nor a ``#`` comment) and its physical line."""
    try:
        with path.open(newline="", encoding="utf-8-sig") as fh:   # utf-8-sig: Excel's byte-order mark
            reader = csv.reader(fh)
            for row in reader:
                if any(cell.strip() for cell in row) and not row[0].lstrip().startswith("#"):
                    return row, reader.line_num
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ScenarioError(f"{where} = {name!r}: cannot read: {exc}") from None
    raise ScenarioError(f"{where} = {name!r}: empty file: needs a header row with time and speed or position")


def _data_rows(path: Path, header_line: int):
    """(physical line, row) of every data row after the header: blank rows and ``#`` comments skipped."""
    with path.open(newline="", encoding="utf-8-sig") as fh:
        reader = csv.reader(fh)
        for row in reader:
            if reader.line_num <= header_line:
                continue
            if any(cell.strip() for cell in row) and not row[0].lstrip().startswith("#"):
                yield reader.line_num, row


def _read_columns(path: Path, header_line: int, cols: list[tuple[str, int]], where: str,
                  name: str) -> np.ndarray:
    """The columns ``cols`` (name, index) of the data rows as a float array [rows, len(cols)].

    numpy's C reader first (only these columns, no Python row objects: a 3e6-row file takes about its
    float array in memory); where it refuses a line, a streaming pass names the first bad one."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")       # "input contained no data" is checked below
            arr = np.loadtxt(path, delimiter=",", comments="#", skiprows=header_line, encoding="utf-8-sig",
                             usecols=[c for _, c in cols], ndmin=2, dtype=float, quotechar='"')
        return arr
    except (ValueError, IndexError):
        pass
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{where} = {name!r}: cannot read: {exc}") from None
    out = [array("d") for _ in cols]
    try:
        for line, row in _data_rows(path, header_line):
            try:
                values = [float(row[c]) for _, c in cols]
            except (IndexError, ValueError):
                raise ScenarioError(f"{where} = {name!r}: line {line}: {' and '.join(repr(n) for n, _ in cols)} "
                                    f"must be numbers, got {','.join(row)[:200]}") from None
            for buf, x in zip(out, values):
                buf.append(x)
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ScenarioError(f"{where} = {name!r}: cannot read: {exc}") from None
    return np.column_stack([np.frombuffer(b, dtype=float) for b in out]) if out[0] else np.zeros((0, len(cols)))


def _line_of(path: Path, header_line: int, index: int) -> int:
    """The physical line of data row ``index`` (for messages; streams the file once)."""
    for k, (line, _) in enumerate(_data_rows(path, header_line)):
        if k == index:
            return line
    return header_line + 1 + index


def load_recording(path: str | Path, where: str = "replay", *, time: str = TIME, speed: str | None = None,
                   position: str | None = None, acceleration: str | None = None, start: float | None = None,
                   end: float | None = None, until: float = math.inf, label=None,
                   extra: tuple[tuple[str, str], ...] = ()) -> Recording:
    """Read and validate a recording CSV; every problem is one ScenarioError line naming the file.

    ``speed`` / ``position`` name their columns; None uses ``speed`` / ``position`` if the header has them
    (a name given explicitly must be there); ``acceleration`` names a recorded acceleration column [m/s^2]
    (None: the central differences of the speed). ``start`` / ``end`` are file times (default: the first
    and the last row); ``until`` is in run time (see the module docstring). ``label(key)`` names the setting
    of ``key`` ("time", "start", ...) in messages (default: ``<where>.<key>``). A UTF-8 byte-order mark is
    skipped; only the named columns are read, into float arrays. ``extra`` are (label key, column) pairs
    of further finite columns, kept in ``Recording.extra`` by column name (e.g. compare's ``--headway``)."""
    label = label or (lambda key: f"{where}.{key}")
    path = Path(path)
    name = str(path)
    if not path.is_file():
        raise ScenarioError(f"{where} = {name!r}: file does not exist")
    raw_header, header_line = _header(path, where, name)
    header = [c.strip().lower() for c in raw_header]
    explicit = time != TIME or speed is not None or position is not None
    if not explicit and (TIME not in header or (SPEED not in header and POSITION not in header)):
        raise ScenarioError(f"{where} = {name!r}: missing columns: the header {','.join(header)} must name "
                            f"'{TIME}' and '{SPEED}' [m/s] or '{POSITION}' [m]")
    i_time = _column(header, time, label("time"), name)
    i_speed = (_column(header, speed, label("speed"), name) if speed is not None
               else header.index(SPEED) if SPEED in header else None)
    i_pos = (_column(header, position, label("position"), name) if position is not None
             else header.index(POSITION) if POSITION in header else None)
    i_acc = None if acceleration is None else _column(header, acceleration, label("acceleration"), name)
    if i_speed is None and i_pos is None:
        raise ScenarioError(f"{where} = {name!r}: missing columns: the header {','.join(header)} names no "
                            f"speed [m/s] or position [m] column: name one ({label('speed')}, {label('position')})")
    cols = [(raw_header[i].strip(), i) for i in (i_time, i_speed, i_pos, i_acc) if i is not None]
    i_extra = [_column(header, column, label(key), name) for key, column in extra]
    arr = _read_columns(path, header_line, cols + [(raw_header[i].strip(), i) for i in i_extra], where, name)
    if arr.shape[0] < 2:
        raise ScenarioError(f"{where} = {name!r}: needs at least 2 data rows, got {arr.shape[0]}")
    for j, column in enumerate([c for c, _ in cols] + [raw_header[i].strip() for i in i_extra]):
        bad = np.flatnonzero(~np.isfinite(arr[:, j]))
        if bad.size:
            raise ScenarioError(f"{where} = {name!r}: line {_line_of(path, header_line, int(bad[0]))}: "
                                f"{column} = {float(arr[bad[0], j])!r}: must be finite (no NaN/inf)")
    t = arr[:, 0]
    step = np.diff(t)
    if np.any(step <= 0.0):
        i = int(np.flatnonzero(step <= 0.0)[0])
        raise ScenarioError(f"{where} = {name!r}: line {_line_of(path, header_line, i + 1)}: time {t[i + 1]:g} s "
                            f"after {t[i]:g} s: time must be strictly increasing")
    j = 1
    v = x = a = None
    if i_speed is not None:
        v, j = arr[:, j], j + 1
    if i_pos is not None:
        x, j = arr[:, j], j + 1
    if i_acc is not None:
        a, j = arr[:, j], j + 1
    more = {column: arr[:, j + k] for k, (_, column) in enumerate(extra)}
    t0 = float(t[0]) if start is None else float(start)
    t1 = float(t[-1]) if end is None else float(end)
    if not t[0] - COVER_TOL <= t0 <= t[-1]:
        raise ScenarioError(f"{label('start')} = {t0:g}: must be within the file's time column "
                            f"[{t[0]:g}, {t[-1]:g}] s")
    if not t0 < t1 <= t[-1] + COVER_TOL:
        raise ScenarioError(f"{label('end')} = {t1:g}: must be in (start, last row] = ({t0:g}, {t[-1]:g}] s")
    if v is not None and np.any(v < 0.0):
        i = int(np.flatnonzero(v < 0.0)[0])
        raise ScenarioError(f"{where} = {name!r}: line {_line_of(path, header_line, i)}: speed = {v[i]:g}: "
                            f"must be >= 0 m/s")
    if v is None:
        if np.any(np.diff(x) < 0.0):
            i = int(np.flatnonzero(np.diff(x) < 0.0)[0])
            raise ScenarioError(f"{where} = {name!r}: line {_line_of(path, header_line, i + 1)}: position "
                                f"decreases ({x[i + 1]:g} m after {x[i]:g} m): a vehicle cannot reverse")
        v = np.maximum(_derivative(x, t), 0.0)
    n_keep = int(np.searchsorted(t, t1 + COVER_TOL, side="right"))   # t increases: the rows up to end
    if n_keep < 2:
        raise ScenarioError(f"{label('end')} = {t1:g}: keeps fewer than 2 rows of {name!r}")
    cut = lambda y: None if y is None else np.ascontiguousarray(y[:n_keep])   # own arrays: arr can go
    t, v, x, a = t[:n_keep] - t0, cut(v), cut(x), cut(a)
    more = {c: cut(y) for c, y in more.items()}
    del arr
    return Recording(file=name, time=t, speed=v, column=SPEED if i_speed is not None else POSITION,
                     position=x, start=t0, until=float(until),
                     accel=a, accel_column=None if a is None else cols[-1][0],
                     names=(raw_header[i_time].strip(), None if i_speed is None else raw_header[i_speed].strip(),
                            None if i_pos is None else raw_header[i_pos].strip()),
                     extra=more)


def setup(sc) -> dict:
    """What ``python -m sumo_vring.compare`` needs of a run with recordings, for its summary.json
    (``settings.recordings``): per vehicle its leader (the vehicle its headway is to), length [m], the
    virtual-ring offset [m] (``headway_to``, else 0) and its replay table (file, columns, start) or None."""
    ids = sc.ids
    out = {}
    for i, x in enumerate(sc.vehicles):
        if x.headway_to is not None:
            leader, offset = x.headway_to.vehicle, float(x.headway_to.offset)
        else:
            leader, offset = (ids[i - 1] if i > 0 else None), 0.0
        rec = x.replay
        table = None if rec is None else {
            "file": str(Path(rec.file).resolve()), "time": rec.names[0], "speed": rec.names[1],
            "position": rec.names[2], "acceleration": rec.accel_column, "start": rec.start}
        out[x.id] = {"leader": None if sc.network.is_ring else leader, "length": float(x.body.length),
                     "offset": offset, "replay": table}
    return out


def check_covers(rec: Recording, duration: float, step: float, where: str = "replay") -> None:
    """The recording must cover the replayed part of the run, [0, min(until, duration)] in run time (a
    recording is never extrapolated)."""
    need, what = (duration, "duration") if rec.until >= duration else (rec.until, "until")
    if rec.duration < need - COVER_TOL:
        raise ScenarioError(f"{where} = {rec.file!r}: covers {rec.duration:g} s: must reach "
                            f"{what} = {need:g} s from replay.start (recordings are not extrapolated)")


def write_recording(path: str | Path, time, values, column: str = SPEED) -> Path:
    """Write a recording CSV (``time`` and ``speed`` or ``position``) as :func:`load_recording` reads it."""
    if column not in (SPEED, POSITION):
        raise ValueError(f"column = {column!r}: must be '{SPEED}' or '{POSITION}'")
    return write_table(path, {TIME: time, column: values})


def write_table(path: str | Path, columns: dict[str, np.ndarray]) -> Path:
    """Write a CSV with one column per entry (all of one length), full float precision."""
    path = Path(path)
    names = list(columns)
    data = np.column_stack([np.asarray(columns[c], dtype=float) for c in names])
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        for row in data:
            w.writerow([repr(float(x)) for x in row])
    return path
