"""Replay: drive a vehicle by a recorded trajectory instead of a law.

A recording is a CSV file with a header row and a ``time`` column [s] plus either a ``speed`` column [m/s]
or a ``position`` column [m] (a ``speed`` column wins if both are present; other columns are ignored)::

    time,speed
    0.0,20.00
    0.1,19.98
    ...

* ``time`` must be finite and strictly increasing; it is shifted so that the first row is t = 0 of the run,
  and the last row must reach the scenario's duration plus one step (a recording is never extrapolated);
* ``speed`` must be finite and >= 0; it is interpolated linearly to the simulation steps;
* ``position`` (any origin: only differences are used) must be finite and non-decreasing; it is
  turned into speeds at its own rows by central differences (second-order one-sided at the ends), which are
  then interpolated linearly to the steps.

The replayed vehicle starts at its equilibrium place in the chain with the recording's first speed and
then follows v(t_k) of the recording exactly: a_k = (v_rec(t_{k+1}) - v_k) / dt, with neither delay nor
saturation (as the prescribed lead). It ignores the vehicles around it, so a replay is open loop: a
controller can be run against what really happened, and a collision ends the run as usual.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sumo_vring.errors import ScenarioError

TIME, SPEED, POSITION = "time", "speed", "position"


@dataclass(frozen=True, eq=False)
class Recording:
    """A validated recording: times from 0 [s] and speeds [m/s] at those times."""

    file: str
    time: np.ndarray = field(repr=False)
    speed: np.ndarray = field(repr=False)
    column: str = SPEED   #: the column the speeds came from ("speed" or "position")

    @property
    def duration(self) -> float:
        return float(self.time[-1])

    def speeds_at(self, t) -> np.ndarray:
        """v_rec(t) by linear interpolation [m/s]; t within [0, duration]."""
        return np.interp(np.asarray(t, dtype=float), self.time, self.speed)

    def speed_series(self, n_rows: int, dt: float) -> np.ndarray:
        """v_rec(t_k) for k = 0..n_rows-1, t_k = k dt [m/s]."""
        return self.speeds_at(np.arange(n_rows) * dt)


def load_recording(path: str | Path, where: str = "replay") -> Recording:
    """Read and validate a recording CSV; every problem is one ScenarioError line naming the file."""
    path = Path(path)
    name = str(path)
    if not path.is_file():
        raise ScenarioError(f"{where} = {name!r}: file does not exist")
    try:
        with path.open(newline="") as fh:
            rows = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{where} = {name!r}: cannot read: {exc}") from None
    rows = [r for r in rows if any(cell.strip() for cell in r) and not r[0].lstrip().startswith("#")]
    if not rows:
        raise ScenarioError(f"{where} = {name!r}: empty file: needs a header row with time and speed or position")
    header = [c.strip().lower() for c in rows[0]]
    if TIME not in header or (SPEED not in header and POSITION not in header):
        raise ScenarioError(f"{where} = {name!r}: missing columns: the header {','.join(header)} must name "
                            f"'{TIME}' and '{SPEED}' [m/s] or '{POSITION}' [m]")
    column = SPEED if SPEED in header else POSITION
    cols = (header.index(TIME), header.index(column))
    data = []
    for line, row in enumerate(rows[1:], start=2):
        try:
            data.append([float(row[c]) for c in cols])
        except (IndexError, ValueError):
            raise ScenarioError(f"{where} = {name!r}: line {line}: '{TIME}' and '{column}' must be numbers, "
                                f"got {','.join(row)}") from None
    if len(data) < 2:
        raise ScenarioError(f"{where} = {name!r}: needs at least 2 data rows, got {len(data)}")
    arr = np.array(data)
    t, x = arr[:, 0], arr[:, 1]
    for label, values in ((TIME, t), (column, x)):
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise ScenarioError(f"{where} = {name!r}: line {bad[0] + 2}: {label} = {float(values[bad[0]])!r}: "
                                f"must be finite (no NaN/inf)")
    step = np.diff(t)
    if np.any(step <= 0.0):
        i = int(np.flatnonzero(step <= 0.0)[0])
        raise ScenarioError(f"{where} = {name!r}: line {i + 3}: time {t[i + 1]:g} s after {t[i]:g} s: "
                            f"time must be strictly increasing")
    t = t - t[0]
    if column == SPEED:
        if np.any(x < 0.0):
            i = int(np.flatnonzero(x < 0.0)[0])
            raise ScenarioError(f"{where} = {name!r}: line {i + 2}: speed = {x[i]:g}: must be >= 0 m/s")
        v = x
    else:
        if np.any(np.diff(x) < 0.0):
            i = int(np.flatnonzero(np.diff(x) < 0.0)[0])
            raise ScenarioError(f"{where} = {name!r}: line {i + 3}: position decreases ({x[i + 1]:g} m after "
                                f"{x[i]:g} m): a vehicle cannot reverse")
        v = np.gradient(x, t, edge_order=2 if t.size > 2 else 1)
    return Recording(file=name, time=t, speed=np.maximum(v, 0.0), column=column)


def check_covers(rec: Recording, duration: float, step: float, where: str = "replay") -> None:
    """The recording must reach the end of the run (the last step needs v_rec(t_K + dt))."""
    need = duration + step
    if rec.duration < need - 1e-9 * max(1.0, need):
        raise ScenarioError(f"{where} = {rec.file!r}: covers {rec.duration:g} s: must reach duration + step "
                            f"= {need:g} s (recordings are not extrapolated)")


def speed_series_for(rec: Recording, n_rows: int, dt: float) -> np.ndarray:
    """The replayed speeds at t_0..t_{n_rows} (one more than the rows: the last step's target) [m/s]."""
    return rec.speed_series(n_rows + 1, dt)


def write_recording(path: str | Path, time, values, column: str = SPEED) -> Path:
    """Write a recording CSV (``time`` and ``speed`` or ``position``) as :func:`load_recording` reads it."""
    path = Path(path)
    if column not in (SPEED, POSITION):
        raise ValueError(f"column = {column!r}: must be '{SPEED}' or '{POSITION}'")
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([TIME, column])
        for t, x in zip(np.asarray(time, float), np.asarray(values, float)):
            w.writerow([repr(float(t)), repr(float(x))])
    return path
