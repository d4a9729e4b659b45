"""``python -m sumo_vring.compare``: one vehicle of a run against its recording (speed, headway, energy).

    python -m sumo_vring.compare RUN_DIR RECORDING --vehicle ID [--time COL] [--speed COL] [--position COL]
                                 [--headway COL] [--acceleration COL] [--start T] [--window T0 T1]
                                 [--derivative difference|savgol] [--savgol-window N] [--savgol-order P]
                                 [--out DIR]

RUN_DIR is a run folder (``trajectories.csv`` or ``.parquet`` and ``summary.json``, as ``run_scenario.py``
writes them); RECORDING a CSV as in a scenario's replay table (:mod:`sumo_vring.model.replay`), its columns named
by ``--time``, ``--speed``, ``--position`` (defaults ``time``, ``speed``, ``position``). ``--start`` is the
recording's time at the run's t = 0 (default: its first row), ``--window`` a part of the run in run time
(default: all of it).

Everything is computed on the recording's own samples inside the window (t_i, the run interpolated
linearly to them):

* ``rms_speed``, ``max_speed``, ``bias_speed``: RMS, largest |.| and mean of v_sim(t_i) - v_rec(t_i) [m/s];
* ``rms_headway``, ``max_headway``: of h_sim(t_i) - h_rec(t_i) [m], h_rec the recorded headway: the
  ``--headway`` column of the recording, else from the recorded positions of both vehicles,
  h_rec = s_ahead,rec(t_i) + offset - s_rec(t_i) - l, where the vehicle ahead is the one the run's headway
  is to (``headway_to``'s vehicle and offset on a virtual ring) and s_ahead,rec its replay table's position
  column (``settings.recordings`` of summary.json); ``headway_from`` says which (None, and the two keys
  None, without either);
* ``energy_error_pct``: 100 (W_sim - W_rec) / W_rec, W = sum of the trapezoids of v g(a + a_r + c_r v^2)
  over the samples (eq. energy_consumption with the ``[energy]`` coefficients of the run's summary.json,
  ``energy_coefficients``); the accelerations are the derivative of each speed series on the samples
  (``--derivative difference``: central differences, second-order one-sided at the ends; ``savgol``: a
  Savitzky-Golay derivative, the local least-squares polynomial of order ``--savgol-order`` through
  ``--savgol-window`` samples, on the samples' own times), or for the recording its ``--acceleration``
  column; ``energy_acceleration`` says which was used for each; None if W_rec = 0;
* ``samples``: how many samples entered.

It prints these as one JSON object and writes ``compare-<ID>.png`` (measured vs simulated speed, headway and
acceleration) into ``--out`` (default: RUN_DIR), atomically. Bad input is one line and exit 2 with nothing
written (see :mod:`sumo_vring.core.cli_common`): a corrupt trajectories.csv names the file and the line, a
corrupt summary.json the file (a run folder without one uses the Appendix coefficients and says so).
"""

from __future__ import annotations

import csv
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from sumo_vring.core.cli_common import EXIT_OK, OneLineParser, run_command
from sumo_vring.model.energy import EnergyModel
from sumo_vring.core.errors import DataError, ScenarioError
from sumo_vring.core.outputs import OutputRoot, check_identifier, check_out, folder_arg
from sumo_vring.model.replay import Recording, load_recording

PROG = "python -m sumo_vring.compare"
KEYS = ("rms_speed", "max_speed", "bias_speed", "rms_headway", "max_headway", "headway_from", "energy_error_pct",
        "energy_acceleration", "energy_coefficients", "samples")
DERIVATIVES = ("difference", "savgol")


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
class Derivative:
    """How an acceleration is taken from a sampled speed: ``difference`` or ``savgol`` (window, order)."""

    method: str = "difference"
    window: int = 11      #: samples in a Savitzky-Golay window (odd)
    order: int = 3        #: its polynomial order (< window)

    def __post_init__(self) -> None:
        if self.method not in DERIVATIVES:
            raise DataError(f"--derivative {self.method!r}: must be one of {', '.join(DERIVATIVES)}")
        if isinstance(self.window, bool) or not isinstance(self.window, int) or self.window < 3 \
                or self.window % 2 == 0 or self.window > 1001:
            raise DataError(f"--savgol-window {self.window!r}: must be an odd number of samples in [3, 1001]")
        if isinstance(self.order, bool) or not isinstance(self.order, int) or not 1 <= self.order < self.window:
            raise DataError(f"--savgol-order {self.order!r}: must be an integer in [1, savgol-window - 1 = "
                            f"{self.window - 1}]")

    def of(self, t: np.ndarray, v: np.ndarray) -> np.ndarray:
        """dv/dt at the samples t [m/s^2]."""
        if self.method == "difference" or t.size < self.window:
            return np.gradient(v, t, edge_order=2 if t.size > 2 else 1)
        return savgol_derivative(t, v, self.window, self.order)

    def describe(self) -> str:
        if self.method == "difference":
            return "central differences of the speed at the samples"
        return f"Savitzky-Golay derivative of the speed at the samples (window {self.window} samples, order {self.order})"


def savgol_derivative(t: np.ndarray, v: np.ndarray, window: int, order: int) -> np.ndarray:
    """dv/dt at each sample from the least-squares polynomial of ``order`` through the ``window`` samples
    around it (the first / last ``window`` at the ends), in the samples' own times: on evenly spaced
    samples it is scipy.signal.savgol_filter(v, window, order, deriv=1, delta=dt, mode="interp")."""
    n, half = t.size, window // 2
    first = np.clip(np.arange(n) - half, 0, n - window)
    idx = first[:, None] + np.arange(window)[None, :]                 # [n, window]
    dt = t[idx] - t[:, None]                                          # time from the sample itself
    scale = np.maximum(np.max(np.abs(dt), axis=1, keepdims=True), 1e-12)
    A = (dt / scale)[..., None] ** np.arange(order + 1)               # [n, window, order + 1]
    coef = np.einsum("nkw,nw->nk", np.linalg.pinv(A), v[idx])
    return coef[:, 1] / scale[:, 0]


@dataclass(frozen=True)
class RecordedHeadway:
    """The recorded headway at the recording's samples and where it comes from."""

    at: Any            #: sample times (run time) -> h_rec [m]
    source: str


@dataclass(frozen=True)
class Comparison:
    """A trace against a recording on the recording's samples inside the window (see the module docstring)."""

    vehicle: str
    time: np.ndarray              #: sample times, run time [s]
    speed_rec: np.ndarray
    speed_sim: np.ndarray
    headway_rec: np.ndarray | None
    headway_sim: np.ndarray | None
    accel_rec: np.ndarray         #: the recorded acceleration the energy used [m/s^2]
    accel_sim: np.ndarray         #: the simulated acceleration the energy used [m/s^2]
    energy_rec: float             #: [J/kg]
    energy_sim: float
    headway_from: str | None = None
    energy_acceleration: dict = field(default_factory=dict)
    energy_coefficients: dict = field(default_factory=dict)

    def metrics(self) -> dict[str, Any]:
        """The JSON of the command (keys :data:`KEYS`)."""
        dv = self.speed_sim - self.speed_rec
        out: dict[str, Any] = {"rms_speed": _rms(dv), "max_speed": float(np.max(np.abs(dv))),
                               "bias_speed": float(np.mean(dv))}
        if self.headway_rec is None:
            out["rms_headway"] = out["max_headway"] = None
        else:
            dh = self.headway_sim - self.headway_rec
            out["rms_headway"], out["max_headway"] = _rms(dh), float(np.max(np.abs(dh)))
        out["headway_from"] = self.headway_from
        out["energy_error_pct"] = (None if self.energy_rec == 0.0
                                   else 100.0 * (self.energy_sim - self.energy_rec) / self.energy_rec)
        out["energy_acceleration"] = dict(self.energy_acceleration)
        out["energy_coefficients"] = dict(self.energy_coefficients)
        out["samples"] = int(self.time.size)
        return out


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def energy_of(t: np.ndarray, v: np.ndarray, model: EnergyModel, a: np.ndarray | None = None) -> float:
    """W = trapezoid sum of v g(a + p(v)) over samples t [s], a = central differences of v unless given [J/kg]."""
    if a is None:
        a = np.gradient(v, t, edge_order=2 if t.size > 2 else 1)
    p = model.power(v, a)
    return float(np.sum(0.5 * np.diff(t) * (p[1:] + p[:-1])))


def compare(trace: Trace, rec: Recording, window: tuple[float, float] | None = None,
            energy: EnergyModel = EnergyModel(), headway: RecordedHeadway | None = None,
            derivative: Derivative = Derivative(), energy_source: str = "") -> Comparison:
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
    if headway is not None and np.isfinite(trace.headway).all():
        h_rec, h_sim = headway.at(t, keep), at(trace.headway)
    a_sim = derivative.of(t, v_sim)
    if rec.accel_column is not None:
        a_rec, how = rec.accel[keep], f"the recording's column {rec.accel_column!r}"
    else:
        a_rec, how = derivative.of(t, v_rec), derivative.describe()
    return Comparison(trace.vehicle, t, v_rec, v_sim, h_rec, h_sim, a_rec, a_sim,
                      energy_of(t, v_rec, energy, a_rec), energy_of(t, v_sim, energy, a_sim),
                      headway_from=None if h_rec is None else headway.source,
                      energy_acceleration={"simulated": derivative.describe(), "recorded": how},
                      energy_coefficients={"a_r": energy.a_r, "c_r": energy.c_r,
                                           "from": energy_source or "given"})


def recorded_headway(rec: Recording, setup: dict | None, vehicle: str, column: str | None,
                     summary: Path) -> RecordedHeadway | None:
    """The recorded headway of ``vehicle``: the recording's ``column`` (``--headway``), else the recorded
    positions of it and of the vehicle its headway is to (``setup``: summary.json's settings.recordings)."""
    if column is not None:
        h = rec.extra[column]
        return RecordedHeadway(lambda t, keep: h[keep], f"the recording's column {column!r}")
    if rec.position is None or setup is None or vehicle not in setup:
        return None
    me = setup[vehicle]
    ahead = setup.get(me.get("leader")) if me.get("leader") is not None else None
    table = None if ahead is None else ahead.get("replay")
    if table is None or table.get("position") is None:
        return None
    where = f"{str(summary)!r}: settings.recordings[{me['leader']}].replay"
    try:
        other = load_recording(table["file"], where, time=table["time"], speed=table.get("speed"),
                               position=table["position"], start=float(table["start"]))
    except ScenarioError as exc:
        raise DataError(str(exc)) from None
    except (KeyError, TypeError, ValueError):
        raise DataError(f"{where}: not a replay table (file, time, position, start)") from None
    length, offset = float(me["length"]), float(me.get("offset", 0.0))
    own = rec.position

    def at(t: np.ndarray, keep: np.ndarray) -> np.ndarray:
        return other.positions_at(t) + offset - own[keep] - length

    ring = f" + offset {offset:g} m" if offset else ""
    return RecordedHeadway(at, f"recorded positions: {me['leader']}'s {table['position']!r} in "
                               f"{Path(table['file']).name}{ring} minus this recording's {rec.names[2]!r}")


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
    if not len(rows):
        shown = ", ".join(sorted(ids)[:20]) or "none"
        raise DataError(f"--vehicle {vehicle!r}: not in {str(where)!r} (vehicles: {shown})")
    data = np.asarray(rows, dtype=float).reshape(-1, len(cols))
    if data.shape[0] < 2 or np.any(np.diff(data[:, 0]) <= 0.0) or not np.isfinite(data[:, :4]).all():
        raise DataError(f"{str(where)!r}: vehicle {vehicle!r} needs at least 2 rows with increasing time and "
                        f"finite position, speed and accel")
    return Trace(vehicle, *(data[:, j] for j in range(5)))


def _number(text: str) -> float:
    return float("nan") if text == "" else float(text)


def _read_csv(path: Path, vehicle: str, cols) -> tuple[np.ndarray, set]:
    """The ``cols`` of ``vehicle``'s rows, streamed (one row in memory at a time; the values in a float
    array); DataError naming the file and the first bad line."""
    from array import array

    values, ids = array("d"), set()
    line = 1
    try:
        with path.open(newline="", encoding="utf-8-sig") as fh:
            reader = csv.reader(fh)
            header = next(reader, None)
            if header is None:
                raise DataError(f"{str(path)!r}: empty file: not a trajectories.csv")
            header = [c.strip() for c in header]
            missing = [c for c in ("id",) + tuple(cols) if c not in header]
            if missing:
                raise DataError(f"{str(path)!r}: line 1: missing columns {', '.join(missing)}: not a "
                                f"trajectories.csv")
            i_id = header.index("id")
            idx = [header.index(c) for c in cols]
            width = len(header)
            for row in reader:
                line = reader.line_num
                if len(row) != width:
                    raise DataError(f"{str(path)!r}: line {line}: {len(row)} fields, the header has {width}")
                if len(ids) < 100_000:
                    ids.add(row[i_id])
                if row[i_id] == vehicle:
                    try:
                        values.extend(_number(row[c]) for c in idx)
                    except ValueError:
                        bad = next(cols[k] for k, c in enumerate(idx) if not _is_number(row[c]))
                        raise DataError(f"{str(path)!r}: line {line}: {bad} = {row[header.index(bad)][:40]!r}: "
                                        f"not a number") from None
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise DataError(f"{str(path)!r}: line {line}: cannot read: {exc}") from None
    return np.frombuffer(values, dtype=float) if len(values) else np.zeros(0), ids


def _is_number(text: str) -> bool:
    try:
        _number(text)
        return True
    except ValueError:
        return False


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


def read_summary(run_dir: Path) -> dict | None:
    """RUN_DIR/summary.json (None if the folder has none); DataError naming the file if it is corrupt."""
    path = run_dir / "summary.json"
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text(encoding="utf-8-sig"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise DataError(f"{str(path)!r}: cannot read: {str(exc).splitlines()[0][:200]} (a corrupt summary.json: "
                        f"rerun the scenario, or move the file away to use the Appendix energy coefficients)") from None
    if not isinstance(data, dict) or not isinstance(data.get("settings"), dict):
        raise DataError(f"{str(path)!r}: has no settings table: not a summary.json of run_scenario.py")
    return data


def run_energy_model(run_dir: Path, summary: dict | None = None) -> tuple[EnergyModel, str]:
    """The run's [energy] coefficients from its summary.json (``settings.energy``) and where they came
    from; the Appendix values for a folder without summary.json; DataError for a corrupt one."""
    path = run_dir / "summary.json"
    data = read_summary(run_dir) if summary is None else summary
    if data is None:
        return EnergyModel(), "the Appendix values (RUN_DIR has no summary.json)"
    table = data["settings"].get("energy")
    try:
        if not isinstance(table, dict) or any(isinstance(table.get(k), bool) for k in ("a_r", "c_r")):
            raise TypeError
        return EnergyModel(a_r=float(table["a_r"]), c_r=float(table["c_r"])), f"{path.name} settings.energy"
    except (KeyError, TypeError, ValueError) as exc:
        raise DataError(f"{str(path)!r}: settings.energy = {json.dumps(table)[:80]}: must be a table of the "
                        f"[energy] coefficients a_r and c_r ({str(exc)[:80] or 'not numbers'})") from None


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
    from sumo_vring.core.atomic import replacing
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
    p.add_argument("--headway", default=None, metavar="COL",
                   help="a recorded headway column [m] (default: from the recorded positions of both vehicles)")
    p.add_argument("--acceleration", default=None, metavar="COL",
                   help="a recorded acceleration column [m/s^2] for the energy (default: the derivative of the speed)")
    p.add_argument("--derivative", default="difference", metavar="HOW",
                   help="acceleration from a sampled speed: difference (default) or savgol")
    p.add_argument("--savgol-window", type=int, default=11, metavar="N",
                   help="samples in a Savitzky-Golay window, odd (default: 11)")
    p.add_argument("--savgol-order", type=int, default=3, metavar="P",
                   help="order of the Savitzky-Golay polynomial (default: 3)")
    p.add_argument("--start", type=float, default=None, metavar="T",
                   help="the recording's time at the run's t = 0 [s] (default: its first row)")
    p.add_argument("--window", type=float, nargs=2, default=None, metavar=("T0", "T1"),
                   help="compare only T0 <= t <= T1, in run time [s] (default: the whole run)")
    p.add_argument("--out", type=folder_arg, default=None, metavar="DIR",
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
    derivative = Derivative(args.derivative, args.savgol_window, args.savgol_order)
    out = args.out if args.out is not None else args.run_dir
    figure = f"compare-{args.vehicle}.png"
    trace = read_trace(args.run_dir, args.vehicle)
    summary = read_summary(args.run_dir)
    energy, source = run_energy_model(args.run_dir, summary)
    rec = load_recording(args.recording, "RECORDING", time=args.time, speed=args.speed, position=args.position,
                         acceleration=args.acceleration, start=args.start, label=lambda key: f"--{key}",
                         extra=(("headway", args.headway),) if args.headway is not None else ())
    if window is not None and window[0] >= float(trace.time[-1]):
        raise DataError(f"--window {window[0]:g} {window[1]:g}: starts after the run's end "
                        f"({float(trace.time[-1]):g} s)")
    setup = None if summary is None else summary["settings"].get("recordings")
    if setup is not None and not isinstance(setup, dict):
        raise DataError(f"{str(args.run_dir / 'summary.json')!r}: settings.recordings: must be a table")
    headway = recorded_headway(rec, setup, args.vehicle, args.headway, args.run_dir / "summary.json")
    result = compare(trace, rec, window, energy, headway, derivative, source)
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
