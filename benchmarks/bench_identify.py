"""Benchmark of ``python -m sumo_vring.identify`` (prints figures; not a test).

    python benchmarks/bench_identify.py [--repeat 1] [--window 150] [--demo]

* the goal of issue 18: a 4-parameter fit (alpha, beta, sigma, power_limit) on a 150 s window at 0.01 s
  (15000 steps per run) in under 60 s on 2 cores. The recording is made here, as tests/test_realdata.py
  makes its own: this project's model (a prescribed lead braking and accelerating; an ACC vehicle with
  alpha = 0.3, beta = 0.6, sigma = 0.45 s and a power limit of 10 W/kg) for the window plus 5 s of history,
  degraded like field data (10 Hz, drop-outs, speed noise 0.05 m/s, position noise 0.2 m); the fit starts
  from the Appendix gains and 14 W/kg, the CAV's law from t = 0 (``until = 0``, ``history = "recording"``);
* ``--demo``: the shipped worked example's fit, the command of docs/real-data.md.

It prints the wall time (median of ``--repeat``), the process CPU time, the batches and runs, and the
estimates beside the truth. Other load on the machine shows up in the wall time: read the CPU time too.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from sumo_vring.identify import identify  # noqa: E402
from sumo_vring.engines.single import simulate# noqa: E402
from sumo_vring.model.replay import load_recording, write_table  # noqa: E402
from sumo_vring.scenario import Scenario, read_raw  # noqa: E402
from sumo_vring.synthetic import Degradation, degrade  # noqa: E402

TRUTH = {"alpha": 0.3, "beta": 0.6, "sigma": 0.45, "power_limit": 10.0}
NAMES = ["alpha", "beta", "sigma", "power_limit"]
HISTORY = 5.0     #: seconds of recording before the window (the history)
GOAL = 60.0


def lead_profile(duration: float) -> list[list[float]]:
    """Braking and accelerating pieces every 15 s over ``duration`` [s] (lead acceleration [m/s^2])."""
    out, t, k = [[0.0, 0.0]], HISTORY + 3.0, 0
    pattern = (-1.0, 0.0, 0.8, 0.0, -0.6, 0.0, 0.7, 0.0)
    while t < duration:
        out.append([t, pattern[k % len(pattern)]])
        t += 4.0 if pattern[k % len(pattern)] != 0.0 else 3.5
        k += 1
    return out


def make_recording(folder: Path, window: float) -> Path:
    duration = window + HISTORY
    r = simulate(Scenario.from_dict({"name": "truth", "duration": duration, "step": 0.01,
                                     "lead": {"accel": lead_profile(duration)},
                                     "vehicles": [{"id": "lead", "role": "lead"},
                                                  {"id": "cav", "role": "AV", "law": "acc", **TRUTH}]}), "array")
    cols: dict[str, np.ndarray] = {}
    d = Degradation(gaps=int(window / 6), seed=11)
    for i, vid in enumerate(("lead", "cav")):
        g = degrade(r.time, r.speed[:, i], r.position[:, i], d, stream=i)
        cols["time"] = g["time"] + 1000.0
        cols[f"{vid}_speed"], cols[f"{vid}_position"] = g["speed"], g["position"]
    return write_table(folder / "rec.csv", cols)


def study(window: float) -> dict:
    rep = lambda v, **kw: {"file": "rec.csv", "speed": f"{v}_speed", "position": f"{v}_position",
                           "start": 1000.0 + HISTORY, **kw}
    return {"name": "bench-identify", "duration": window, "step": 0.01, "vehicles": [
        {"id": "lead", "role": "lead", "replay": rep("lead"), "initial": "recording"},
        {"id": "cav", "role": "AV", "law": "acc", "power_limit": 14.0, "replay": rep("cav", until=0.0),
         "initial": "recording", "history": "recording"}]}


def run_once(raw: dict, base: Path, rec_args: dict, names) -> tuple[float, float, dict]:
    rec = load_recording(**rec_args)
    wall, cpu = time.perf_counter(), time.process_time()
    fit = identify(raw, base, "cav", names, rec).as_json()
    return time.perf_counter() - wall, time.process_time() - cpu, fit


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=1)
    p.add_argument("--window", type=float, default=150.0)
    p.add_argument("--demo", action="store_true", help="the worked example of docs/real-data.md instead")
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        if args.demo:
            raw, base = read_raw("realdata-demo")
            rec_args = {"path": ROOT / "sumo_vring" / "presets" / "realdata-demo.csv", "time": "time_s",
                        "speed": "cav_speed_mps", "start": 3605.0}
            label, truth = "realdata-demo (60 s window at 0.01 s)", TRUTH
        else:
            folder = Path(tmp)
            make_recording(folder, args.window)
            raw, base = study(args.window), folder
            rec_args = {"path": folder / "rec.csv", "speed": "cav_speed", "start": 1000.0 + HISTORY}
            label, truth = f"{len(NAMES)}-parameter fit, {args.window:g} s window at 0.01 s", TRUTH
        walls, cpus, fit = [], [], {}
        for _ in range(args.repeat):
            w, c, fit = run_once(raw, base, rec_args, NAMES)
            walls.append(w)
            cpus.append(c)
    med = statistics.median(walls)
    print(f"identify, {label}: wall {med:.1f} s (median of {args.repeat}; min {min(walls):.1f} s), "
          f"CPU {statistics.median(cpus):.1f} s; {fit['batches']} batches, {fit['evaluations']} runs"
          + ("" if args.demo else f"  (goal < {GOAL:g} s: {'met' if med < GOAL else 'MISSED'})"))
    for name in NAMES:
        print(f"  {name:12s} {fit['estimates'][name]:9.4f} +- {fit['standard_errors'][name]:.4f}"
              f"   (truth {truth[name]:g})")
    print(f"  rms_speed {fit['rms_speed_before']:.3f} -> {fit['rms_speed_after']:.4f} m/s, "
          f"samples {fit['samples']}, converged {fit['converged']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
