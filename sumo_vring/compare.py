"""``python -m sumo_vring.compare``: one vehicle of a run against its recording (speed, headway, energy).

    python -m sumo_vring.compare RUN_DIR RECORDING --vehicle ID [--time COL] [--speed COL] [--position COL]
                                 [--start T] [--window T0 T1] [--out DIR]

RUN_DIR is a run folder (``trajectories.csv`` or ``.parquet``, as ``run_scenario.py`` writes it); RECORDING a
CSV as in a scenario's replay table (:mod:`sumo_vring.replay`), its columns named by ``--time``, ``--speed``,
``--position`` (defaults ``time``, ``speed``, ``position``; without a position column the headway is not
compared). ``--start`` is the recording's time at the run's t = 0 (default: its first row), ``--window`` a
part of the run in run time (default: all of it).

Everything is computed on the recording's own samples inside the window (t_i, the run interpolated
linearly to them):

* ``rms_speed``, ``max_speed``, ``bias_speed``: RMS, largest |.| and mean of v_sim(t_i) - v_rec(t_i) [m/s];
* ``rms_headway``, ``max_headway``: of h_sim(t_i) - h_rec(t_i) [m], where h_rec is the headway the recorded
  position gives behind the run's own vehicle ahead: h_rec = h_sim + s_sim - s_rec, with s_rec aligned to
  s_sim at t = 0 (the recording's origin is not the road's). It is therefore the error of the distance
  driven since t = 0; when the vehicle ahead replays its recording it is the recorded headway. None without
  a position column or a vehicle ahead;
* ``energy_error_pct``: 100 (W_sim - W_rec) / W_rec, W = sum of the trapezoids of v g(a + a_r + c_r v^2)
  over the samples, a the central differences of each speed series on the samples (second-order one-sided
  at the ends; eq. energy_consumption with the ``[energy]`` coefficients of the run's summary.json, else
  the Appendix values); None if W_rec = 0;
* ``samples``: how many samples entered.

It prints these as one JSON object and writes ``compare-<ID>.png`` (measured vs simulated speed, headway and
acceleration) into ``--out`` (default: RUN_DIR), atomically. Bad input is one line and exit 2 with nothing
written (see :mod:`sumo_vring.cli_common`).
"""

from __future__ import annotations

import csv
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from sumo_vring.cli_common import EXIT_OK, OneLineParser, run_command
from sumo_vring.energy import EnergyModel
from sumo_vring.errors import DataError
from sumo_vring.outputs import OutputRoot, check_identifier, check_out
from sumo_vring.replay import Recording, load_recording

PROG = "python -m sumo_vring.compare"
KEYS = ("rms_speed", "max_speed", "bias_speed", "rms_headway", "max_headway", "energy_error_pct", "samples")


@dataclass(frozen=True)
class Trace:
    """One vehicle of a run, arrays over the recorded steps: time [s], position [m], speed [m/s], realised
    acceleration [m/s^2], headway [m] (NaN: no vehicle ahead)."""

    vehicle: str
    time: np.ndarray
    position: np.ndarray
    speed: np.ndarray
    accel: np.ndarray
    headway: np.ndarray


@dataclass(frozen=True)
class Comparison:
    """A trace against a recording on the recording's samples inside the window (see the module docstring)."""

    vehicle: str
    time: np.ndarray              #: sample times, run time [s]
    speed_rec: np.ndarray
    speed_sim: np.ndarray
    headway_rec: np.ndarray | None
    headway_sim: np.ndarray | None
    accel_rec: np.ndarray         #: central differences of the recorded speed [m/s^2]
    accel_sim: np.ndarray         #: the run's realised acceleration [m/s^2]
    energy_rec: float             #: [J/kg]
    energy_sim: float

    def metrics(self) -> dict[str, float | int | None]:
        """The JSON of the command (keys :data:`KEYS`)."""
        dv = self.speed_sim - self.speed_rec
        out: dict[str, float | int | None] = {"rms_speed": _rms(dv), "max_speed": float(np.max(np.abs(dv))),
                                              "bias_speed": float(np.mean(dv))}
        if self.headway_rec is None:
            out["rms_headway"] = out["max_headway"] = None
        else:
            dh = self.headway_sim - self.headway_rec
            out["rms_headway"], out["max_headway"] = _rms(dh), float(np.max(np.abs(dh)))
        out["energy_error_pct"] = (None if self.energy_rec == 0.0
                                   else 100.0 * (self.energy_sim - self.energy_rec) / self.energy_rec)
        out["samples"] = int(self.time.size)
        return out


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def energy_of(t: np.ndarray, v: np.ndarray, model: EnergyModel) -> float:
    """W = trapezoid sum of v g(a + p(v)) over samples t [s], a = central differences of v [J/kg]."""
    a = np.gradient(v, t, edge_order=2 if t.size > 2 else 1)
    p = model.power(v, a)
    return float(np.sum(0.5 * np.diff(t) * (p[1:] + p[:-1])))


def compare(trace: Trace, rec: Recording, window: tuple[float, float] | None = None,
            energy: EnergyModel = EnergyModel()) -> Comparison:
    """The comparison of one vehicle's trace with its recording (see the module docstring)."""
    t_end = float(trace.time[-1])
    lo, hi = (0.0, t_end) if window is None else window
    keep = (rec.time >= max(lo, 0.0) - 1e-9) & (rec.time <= min(hi, t_end) + 1e-9)
    t = rec.time[keep]
    if t.size < 2:
        raise DataError(f"--window {lo:g} {hi:g}: holds {t.size} sample(s) of the recording inside the run "
                        f"(0 to {t_end:g} s): needs at least 2")
    at = lambda x: np.interp(t, trace.time, x)
    v_rec, v_sim = rec.speed[keep], at(trace.speed)
    h_rec = h_sim = None
    if rec.position is not None and np.isfinite(trace.headway).all():
        s_sim = at(trace.position)
        s_rec = rec.position[keep] - float(rec.positions_at(0.0)) + float(trace.position[0])
        h_sim = at(trace.headway)
        h_rec = h_sim + s_sim - s_rec
    return Comparison(trace.vehicle, t, v_rec, v_sim, h_rec, h_sim, rec.accel[keep], at(trace.accel),
                      energy_of(t, v_rec, energy), energy_of(t, v_sim, energy))


# ----------------------------------------------------------------------------------------------------------
# reading a run folder
def read_trace(run_dir: Path, vehicle: str) -> Trace:
    """The trace of ``vehicle`` from RUN_DIR/trajectories.csv (or .parquet); DataError naming what is wrong."""
    csv_path, pq_path = run_dir / "trajectories.csv", run_dir / "trajectories.parquet"
    if not run_dir.is_dir():
        raise DataError(f"RUN_DIR {str(run_dir)!r}: is not a folder (a run folder of run_scenario.py)")
    cols = ("time", "position", "speed", "accel", "headway")
    if csv_path.is_file():
        rows, ids = _read_csv(csv_path, vehicle, cols)
        where = csv_path
    elif pq_path.is_file():
        rows, ids = _read_parquet(pq_path, vehicle, cols)
        where = pq_path
    else:
        raise DataError(f"RUN_DIR {str(run_dir)!r}: has no trajectories.csv or trajectories.parquet")
    if not rows:
        shown = ", ".join(sorted(ids)[:20]) or "none"
        raise DataError(f"--vehicle {vehicle!r}: not in {str(where)!r} (vehicles: {shown})")
    data = np.array(rows, dtype=float)
    if data.shape[0] < 2 or np.any(np.diff(data[:, 0]) <= 0.0) or not np.isfinite(data[:, :4]).all():
        raise DataError(f"{str(where)!r}: vehicle {vehicle!r} needs at least 2 rows with increasing time and "
                        f"finite position, speed and accel")
    return Trace(vehicle, *(data[:, j] for j in range(5)))


def _number(text: str) -> float:
    return float("nan") if text == "" else float(text)


def _read_csv(path: Path, vehicle: str, cols) -> tuple[list, set]:
    rows, ids = [], set()
    try:
        with path.open(newline="") as fh:
            reader = csv.DictReader(fh)
            missing = [c for c in ("id",) + cols if c not in (reader.fieldnames or [])]
            if missing:
                raise DataError(f"{str(path)!r}: missing columns {', '.join(missing)}: not a trajectories.csv")
            for line, r in enumerate(reader, start=2):
                ids.add(r["id"])
                if r["id"] == vehicle:
                    rows.append([_number(r[c]) for c in cols])
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise DataError(f"{str(path)!r}: cannot read: {exc}") from None
    except ValueError:
        raise DataError(f"{str(path)!r}: line {line}: a number column is not a number") from None
    return rows, ids


def _read_parquet(path: Path, vehicle: str, cols) -> tuple[list, set]:
    try:
        import pyarrow.parquet as pq
    except ImportError:
        raise DataError(f"{str(path)!r}: reading parquet needs pyarrow (pip install 'sumo-vring[parquet]')") from None
    try:
        table = pq.read_table(path, columns=["id", *cols]).to_pydict()
    except Exception as exc:   # pyarrow's errors: not a parquet file, missing columns
        raise DataError(f"{str(path)!r}: cannot read: {str(exc).splitlines()[0]}") from None
    ids = table["id"]
    rows = [[float("nan") if table[c][k] is None else table[c][k] for c in cols]
            for k in range(len(ids)) if ids[k] == vehicle]
    return rows, set(ids)


def run_energy_model(run_dir: Path) -> EnergyModel:
    """The run's [energy] coefficients from its summary.json (``settings.energy``), else the defaults."""
    try:
        data = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
        table = data["settings"]["energy"]
        return EnergyModel(a_r=float(table["a_r"]), c_r=float(table["c_r"]))
    except (OSError, ValueError, KeyError, TypeError):
        return EnergyModel()


# ----------------------------------------------------------------------------------------------------------
# figure
def plot(c: Comparison, trace: Trace, axes=None):
    """Measured vs simulated speed, headway and acceleration on three axes; returns the artists."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(3, 1, figsize=(8, 7.5), sharex=True)
    art = []
    art += axes[0].plot(c.time, c.speed_rec, ".", ms=2.5, color="0.4", label="recorded")
    art += axes[0].plot(trace.time, trace.speed, color="tab:blue", lw=1.2, label="simulated")
    axes[0].set_ylabel("speed [m/s]")
    axes[0].legend(loc="best", fontsize=8)
    if c.headway_rec is not None:
        art += axes[1].plot(c.time, c.headway_rec, ".", ms=2.5, color="0.4")
        art += axes[1].plot(trace.time, trace.headway, color="tab:blue", lw=1.2)
    else:
        axes[1].text(0.5, 0.5, "no recorded position", ha="center", va="center", transform=axes[1].transAxes)
    axes[1].set_ylabel("headway [m]")
    art += axes[2].plot(c.time, c.accel_rec, ".", ms=2.5, color="0.4")
    art += axes[2].plot(trace.time, trace.accel, color="tab:blue", lw=1.0)
    axes[2].set_ylabel("acceleration [m/s$^2$]")
    axes[2].set_xlabel("time [s]")
    axes[0].set_title(f"{c.vehicle}: recorded vs simulated")
    return art


def write_figure(c: Comparison, trace: Trace, path: Path) -> Path:
    from sumo_vring.atomic import replacing
    import matplotlib.pyplot as plt

    art = plot(c, trace)
    fig = art[0].figure
    fig.tight_layout()
    with replacing(path) as tmp:
        fig.savefig(tmp, dpi=110)
    plt.close(fig)
    return path


# ----------------------------------------------------------------------------------------------------------
def parser() -> OneLineParser:
    p = OneLineParser(prog=PROG, description="Compare one vehicle of a run with its recording.")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="a run folder (trajectories.csv)")
    p.add_argument("recording", type=Path, metavar="RECORDING", help="CSV recording of the vehicle")
    p.add_argument("--vehicle", required=True, metavar="ID", help="the vehicle's id in the run")
    p.add_argument("--time", default="time", metavar="COL", help="time column [s] (default: time)")
    p.add_argument("--speed", default=None, metavar="COL", help="speed column [m/s] (default: speed)")
    p.add_argument("--position", default=None, metavar="COL", help="position column [m] (default: position)")
    p.add_argument("--start", type=float, default=None, metavar="T",
                   help="the recording's time at the run's t = 0 [s] (default: its first row)")
    p.add_argument("--window", type=float, nargs=2, default=None, metavar=("T0", "T1"),
                   help="compare only T0 <= t <= T1, in run time [s] (default: the whole run)")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="folder for compare-<ID>.png (default: RUN_DIR)")
    return p


def check_window(window: Sequence[float] | None, flag: str = "--window") -> tuple[float, float] | None:
    """T0 < T1, both finite and >= 0 (run time)."""
    if window is None:
        return None
    lo, hi = window
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 <= lo < hi):
        raise DataError(f"{flag} {lo:g} {hi:g}: must be two finite run times 0 <= T0 < T1 [s]")
    return float(lo), float(hi)


def check_start(start: float | None) -> None:
    if start is not None and not math.isfinite(start):
        raise DataError(f"--start {start!r}: must be a finite time of the recording's clock [s]")


def _body(args) -> int:
    check_identifier("--vehicle", args.vehicle, DataError)
    window = check_window(args.window)
    check_start(args.start)
    out = args.out if args.out is not None else args.run_dir
    figure = f"compare-{args.vehicle}.png"
    trace = read_trace(args.run_dir, args.vehicle)
    rec = load_recording(args.recording, "RECORDING", time=args.time, speed=args.speed, position=args.position,
                         start=args.start, label=lambda key: f"--{key}")
    if window is not None and window[0] >= float(trace.time[-1]):
        raise DataError(f"--window {window[0]:g} {window[1]:g}: starts after the run's end "
                        f"({float(trace.time[-1]):g} s)")
    result = compare(trace, rec, window, run_energy_model(args.run_dir))
    text = json.dumps(result.metrics(), allow_nan=False)
    check_out(out, files=[figure])
    with OutputRoot(out) as root:
        write_figure(result, trace, root.ensure() / figure)
    print(text)
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    args = parser().parse_args(argv)
    return run_command(PROG, lambda: _body(args))


if __name__ == "__main__":
    sys.exit(main())
