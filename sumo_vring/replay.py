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
  delay-line history (``history = "recording"``);
* ``speed`` must be finite and >= 0; it is interpolated linearly to the simulation steps;
* ``position`` (the rear-bumper coordinate along the road, any origin shared by the recordings of one
  scenario) must be finite. With a speed column it only places the vehicle at t = 0
  (``initial = "recording"``) and serves the comparisons; without one, the speeds are its central
  differences at its own rows (second-order one-sided at the ends), then interpolated, and the positions
  must not decrease (a vehicle cannot reverse);
* the recorded acceleration is the central difference of the recorded speed at its rows, interpolated.

A replayed vehicle follows v(t_k) of the recording exactly up to ``until`` (default: the whole run):
a_k = (v_rec(t_{k+1}) - v_k) / dt with neither delay nor saturation (as the prescribed lead), ignoring the
vehicles around it, so a replay is open loop. From ``until`` on its own law drives it, with the recorded
acceleration of the replayed steps as its delay-line history. A recording is never extrapolated: it must
cover the replayed part of the run (see :func:`check_covers`).
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sumo_vring.errors import ScenarioError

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
    accel: np.ndarray = field(default=None, repr=False)   #: central differences of ``speed`` at the rows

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
        """The recorded acceleration at t [m/s^2]: central differences of the speed, interpolated."""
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


def _derivative(x: np.ndarray, t: np.ndarray) -> np.ndarray:
    return np.gradient(x, t, edge_order=2 if t.size > 2 else 1)


def _column(header: list[str], name: str, label: str, file: str) -> int:
    wanted = name.strip().lower()
    if wanted not in header:
        raise ScenarioError(f"{label} = {name!r}: {file!r} has no such column (its header: {','.join(header)})")
    return header.index(wanted)


def load_recording(path: str | Path, where: str = "replay", *, time: str = TIME, speed: str | None = None,
                   position: str | None = None, start: float | None = None, end: float | None = None,
                   until: float = math.inf, label=None) -> Recording:
    """Read and validate a recording CSV; every problem is one ScenarioError line naming the file.

    ``speed`` / ``position`` name their columns; None uses ``speed`` / ``position`` if the header has them
    (a name given explicitly must be there). ``start`` / ``end`` are file times (default: the first and the
    last row); ``until`` is in run time (see the module docstring). ``label(key)`` names the setting of
    ``key`` ("time", "start", ...) in messages (default: ``<where>.<key>``)."""
    label = label or (lambda key: f"{where}.{key}")
    path = Path(path)
    name = str(path)
    if not path.is_file():
        raise ScenarioError(f"{where} = {name!r}: file does not exist")
    try:
        with path.open(newline="") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ScenarioError(f"{where} = {name!r}: cannot read: {exc}") from None
    rows = [r for r in rows if any(cell.strip() for cell in r) and not r[0].lstrip().startswith("#")]
    if not rows:
        raise ScenarioError(f"{where} = {name!r}: empty file: needs a header row with time and speed or position")
    header = [c.strip().lower() for c in rows[0]]
    explicit = time != TIME or speed is not None or position is not None
    if not explicit and (TIME not in header or (SPEED not in header and POSITION not in header)):
        raise ScenarioError(f"{where} = {name!r}: missing columns: the header {','.join(header)} must name "
                            f"'{TIME}' and '{SPEED}' [m/s] or '{POSITION}' [m]")
    i_time = _column(header, time, label("time"), name)
    i_speed = (_column(header, speed, label("speed"), name) if speed is not None
               else header.index(SPEED) if SPEED in header else None)
    i_pos = (_column(header, position, label("position"), name) if position is not None
             else header.index(POSITION) if POSITION in header else None)
    if i_speed is None and i_pos is None:
        raise ScenarioError(f"{where} = {name!r}: missing columns: the header {','.join(header)} names no "
                            f"speed [m/s] or position [m] column: name one ({label('speed')}, {label('position')})")
    cols = [(rows[0][i_time].strip(), i_time)] + [(rows[0][i].strip(), i) for i in (i_speed, i_pos) if i is not None]
    data = []
    for line, row in enumerate(rows[1:], start=2):
        try:
            data.append([float(row[c]) for _, c in cols])
        except (IndexError, ValueError):
            raise ScenarioError(f"{where} = {name!r}: line {line}: {' and '.join(repr(n) for n, _ in cols)} "
                                f"must be numbers, got {','.join(row)}") from None
    if len(data) < 2:
        raise ScenarioError(f"{where} = {name!r}: needs at least 2 data rows, got {len(data)}")
    arr = np.array(data)
    for j, (column, _) in enumerate(cols):
        bad = np.flatnonzero(~np.isfinite(arr[:, j]))
        if bad.size:
            raise ScenarioError(f"{where} = {name!r}: line {bad[0] + 2}: {column} = {float(arr[bad[0], j])!r}: "
                                f"must be finite (no NaN/inf)")
    t = arr[:, 0]
    step = np.diff(t)
    if np.any(step <= 0.0):
        i = int(np.flatnonzero(step <= 0.0)[0])
        raise ScenarioError(f"{where} = {name!r}: line {i + 3}: time {t[i + 1]:g} s after {t[i]:g} s: "
                            f"time must be strictly increasing")
    v = arr[:, 1] if i_speed is not None else None
    x = arr[:, -1] if i_pos is not None else None
    t0 = float(t[0]) if start is None else float(start)
    t1 = float(t[-1]) if end is None else float(end)
    if not t[0] - COVER_TOL <= t0 <= t[-1]:
        raise ScenarioError(f"{label('start')} = {t0:g}: must be within the file's time column "
                            f"[{t[0]:g}, {t[-1]:g}] s")
    if not t0 < t1 <= t[-1] + COVER_TOL:
        raise ScenarioError(f"{label('end')} = {t1:g}: must be in (start, last row] = ({t0:g}, {t[-1]:g}] s")
    if v is not None and np.any(v < 0.0):
        i = int(np.flatnonzero(v < 0.0)[0])
        raise ScenarioError(f"{where} = {name!r}: line {i + 2}: speed = {v[i]:g}: must be >= 0 m/s")
    if v is None:
        if np.any(np.diff(x) < 0.0):
            i = int(np.flatnonzero(np.diff(x) < 0.0)[0])
            raise ScenarioError(f"{where} = {name!r}: line {i + 3}: position decreases ({x[i + 1]:g} m after "
                                f"{x[i]:g} m): a vehicle cannot reverse")
        v = np.maximum(_derivative(x, t), 0.0)
    keep = t <= t1 + COVER_TOL
    if keep.sum() < 2:
        raise ScenarioError(f"{label('end')} = {t1:g}: keeps fewer than 2 rows of {name!r}")
    return Recording(file=name, time=t[keep] - t0, speed=v[keep], column=SPEED if i_speed is not None else POSITION,
                     position=None if x is None else x[keep], start=t0, until=float(until))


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
