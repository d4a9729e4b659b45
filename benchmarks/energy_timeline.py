"""Where the energy study's time goes: its command's own sequence, timed step by step, and the figure worker's start.

    python benchmarks/energy_timeline.py [--repeats 3]

Each repeat, in a child process of its own (one process start to its end, as the command):

* **timeline**: what ``python -m sumo_vring.energy_study --workers 1`` does (:class:`sumo_vring.energy_study.StudyFiles`
  with a :class:`~sumo_vring.io.figure_worker.FigureWorker`), with the seconds since the process started at
  each point: the imports done, the map done, the savings done, each figure written (its file's mtime), the
  end;
* **worker ready**: a FigureWorker started (it imports matplotlib and renders a first text) and handed a
  first job that only touches a file: the seconds from its start to that job.

Writes into a temporary folder only; prints the medians and each repeat's values.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

TIMELINE = r'''
import os, sys, time
T0 = time.perf_counter(); W0 = time.time() - time.perf_counter() + T0
sys.path.insert(0, sys.argv[1])
from pathlib import Path
from sumo_vring import energy_study as es
from sumo_vring.io.figure_worker import FigureWorker
out = Path(sys.argv[2])
marks = {"imports": time.perf_counter() - T0}
w = FigureWorker.start(preload=(es.MAP_FIGURE_JOB.partition(":")[0],))
with es.StudyFiles(out, w) as files:
    m = es.energy_map(workers=1); marks["map"] = time.perf_counter() - T0
    files.map_done(m)
    s = es.savings(workers=1); marks["savings"] = time.perf_counter() - T0
    files.finish(m, s); marks["end"] = time.perf_counter() - T0
marks["energy_map.png"] = os.path.getmtime(out / "energy_map.png") - W0
marks["savings.png"] = os.path.getmtime(out / "savings.png") - W0
print(" ".join(f"{k}={v:.3f}" for k, v in marks.items()))
'''

READY = r'''
import os, sys, time
W0 = time.time()
sys.path.insert(0, sys.argv[1])
from sumo_vring.energy_figures import MAP_FIGURE_JOB
from sumo_vring.io.figure_worker import FigureWorker
MAP_MODULE = MAP_FIGURE_JOB.partition(":")[0]
stamp = sys.argv[2]
open(stamp, "w").close()
w = FigureWorker.start(preload=(MAP_MODULE,))
w.send("os:utime", stamp, None)
w.finish()
print(f"ready={os.path.getmtime(stamp) - W0:.3f}")
'''


def child(code: str, *args: str) -> dict[str, float]:
    out = subprocess.run([sys.executable, "-c", code, str(ROOT), *args], capture_output=True, text=True, check=True)
    return {k: float(v) for k, v in (item.split("=") for item in out.stdout.split())}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args()
    rows: dict[str, list[float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.repeats):
            folder = Path(tmp) / f"run{r}"
            folder.mkdir()
            for k, v in {**child(TIMELINE, str(folder)), **child(READY, str(Path(tmp) / "stamp"))}.items():
                rows.setdefault(k, []).append(v)
    print("seconds since the child's first line (worker ready: since the worker was started); median, then each repeat")
    for k, v in rows.items():
        print(f"  {k:16s} {statistics.median(v):6.3f}   {' '.join(f'{x:.3f}' for x in v)}")


if __name__ == "__main__":
    main()
