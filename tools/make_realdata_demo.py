#!/usr/bin/env python3
"""Write the synthetic recording of the real-data worked example, sumo_vring/presets/realdata-demo.csv.

    python tools/make_realdata_demo.py            # rewrite the shipped file
    python tools/make_realdata_demo.py --out F    # write it elsewhere (tests/test_realdata.py compares)

It is not a measurement: three vehicles of this project's own model (a prescribed lead, an ACC vehicle
with alpha = 0.3 1/s, beta = 0.6 1/s, sigma = 0.45 s and a power limit of 10 W/kg, a human driver with the
Appendix OVM) drive 70 s on the array engine at 100 Hz from equilibrium at 20 m/s; their speeds and
positions are then degraded like field data by sumo_vring.synthetic (10 Hz, 12 drop-outs of 0.2-0.7 s,
speed noise 0.05 m/s, GPS-like position noise 0.2 m, an IMU-like acceleration with noise 0.02 m/s^2,
seed 7) and written on a clock that starts at
3600 s, with positions from an arbitrary origin, to 3 decimals. docs/real-data.md replays, compares and
identifies against it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from sumo_vring.engines.single import simulate# noqa: E402
from sumo_vring.scenario import Scenario  # noqa: E402
from sumo_vring.synthetic import Degradation, degrade  # noqa: E402

TARGET = ROOT / "sumo_vring" / "presets" / "realdata-demo.csv"
#: the model that made the recording (what identify should find)
TRUTH = {"alpha": 0.3, "beta": 0.6, "sigma": 0.45, "power_limit": 10.0}
LEAD = [[0.0, 0.0], [8.0, -1.0], [15.0, 0.0], [22.0, 0.8], [37.0, 0.0], [45.0, -0.6], [53.0, 0.0],
        [57.0, 0.7], [65.0, 0.0]]
CLOCK, ORIGIN = 3600.0, 1523.0
DEGRADATION = Degradation(rate=10.0, gaps=12, gap_range=(0.2, 0.7), speed_noise=0.05, position_noise=0.2, seed=7)
VEHICLES = ("lead", "cav", "hv")


def truth_scenario() -> Scenario:
    return Scenario.from_dict({
        "name": "realdata-truth", "duration": 70.0, "step": 0.01, "v_star": 20.0, "lead": {"accel": LEAD},
        "vehicles": [{"id": "lead", "role": "lead"}, {"id": "cav", "role": "AV", "law": "acc", **TRUTH},
                     {"id": "hv", "role": "HV"}]})


def table() -> str:
    r = simulate(truth_scenario(), engine="array")
    cols: dict[str, np.ndarray] = {}
    for i, vid in enumerate(VEHICLES):
        g = degrade(r.time, r.speed[:, i], r.position[:, i], DEGRADATION, stream=i, accel=r.accel[:, i])
        cols["time_s"] = g["time"] + CLOCK
        cols[f"{vid}_speed_mps"] = g["speed"]
        cols[f"{vid}_position_m"] = g["position"] + ORIGIN
        cols[f"{vid}_accel_mps2"] = g["accel"]
    lines = ["# synthetic recording made by sumo-vring's own model (tools/make_realdata_demo.py): not a measurement",
             ",".join(cols)]
    data = np.column_stack(list(cols.values()))
    lines += [",".join(f"{x:.3f}" for x in row) for row in data]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, default=TARGET)
    args = p.parse_args(argv)
    args.out.write_text(table(), encoding="utf-8")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
