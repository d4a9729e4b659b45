"""The floor under an open run with nothing driven (bench_e2e.py's ``open`` section runs it as a child process).

    python benchmarks/open_floor.py STEPS [--read] -- SUMO COMMAND LINE ...

The interpreter, numpy and libsumo imported, SUMO started in-process with the given command line and stepped
STEPS times, nothing else; ``--read`` also reads every vehicle's speed and odometer once a step (libsumo's raw
getters, as the open loop does), which the summary's totals need (energy, stops, distance) whatever is recorded.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from sumo_vring.core.threads import one_blas_thread  # noqa: E402

one_blas_thread()   # as run_scenario.py does before numpy's import: the floor pays no more than the run

import numpy as np  # noqa: E402


def main(argv: list[str]) -> None:
    split = argv.index("--")
    steps, read, cmd = int(argv[0]), "--read" in argv[1:split], argv[split + 1:]
    import libsumo
    raw = libsumo._libsumo
    speed, odometer, ids = raw.vehicle_getSpeed, raw.vehicle_getDistance, raw.vehicle_getIDList
    libsumo.start(cmd)
    libsumo.simulationStep()
    for _ in range(steps - 1):
        if read:
            now = ids()
            np.fromiter(map(speed, now), float, len(now))
            np.fromiter(map(odometer, now), float, len(now))
        libsumo.simulationStep()
    libsumo.close()


if __name__ == "__main__":
    main(sys.argv[1:])
    os._exit(0)   # without the interpreter's tear-down, as run_scenario.py ends (sumo_vring.core.interrupts.exit_now)
