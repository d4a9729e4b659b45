"""A run's figures drawn by a second process, so that matplotlib's import and font loading (~0.5 s) overlap the
run on the other core instead of following it.

:class:`FigureWorker` starts the process before the run (it imports :mod:`sumo_vring.io.plots` and renders a
first text while the run goes on), then hands it what the figures show
(:class:`~sumo_vring.io.figure_data.FigureData`, pickled through its stdin) and waits for the files: the same
figures :func:`sumo_vring.io.plots.save_run_figures` draws in-process, from the same numbers. This module does
not import matplotlib. Where no core is spare (:func:`spare_core`) the run draws its figures itself, as before.
"""

from __future__ import annotations

import gc
import os
import pickle
import signal
import subprocess
import sys
from pathlib import Path

from sumo_vring.io.figure_data import FigureData

#: the folder holding the sumo_vring package (the worker's import path)
_ROOT = str(Path(__file__).resolve().parents[2])
_CHILD = "import sys; sys.path.insert(0, sys.argv[1]); from sumo_vring.io.figure_worker import serve; serve()"


def spare_core() -> bool:
    """Whether a core is free for the worker: two or more for this process and a 1-minute load average below
    cores - 1/2 (on 2 cores, fig5-atc measured 1.23 s with the worker against 1.48 s without at load 1.2-1.5,
    1.85 s against 1.56 s at load 1.7-2.1: on a busy machine it only takes turns with the run).
    ``SUMO_VRING_FIGURES=process`` or ``inline`` decides instead (benchmarks measure both)."""
    choice = os.environ.get("SUMO_VRING_FIGURES", "")
    if choice in ("process", "inline"):
        return choice == "process"
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return cores >= 2 and hasattr(os, "getloadavg") and os.getloadavg()[0] < cores - 0.5


class FigureWorker:
    """The second process of one run's figures (see the module docstring); :meth:`close` ends it unused."""

    def __init__(self) -> None:
        self.proc = subprocess.Popen([sys.executable, "-c", _CHILD, _ROOT], stdin=subprocess.PIPE,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        self.error = ""

    @classmethod
    def start(cls) -> FigureWorker | None:
        """A started worker, or None where no process can be started (the run then draws its figures)."""
        try:
            return cls()
        except OSError:
            return None

    def draw(self, result, folder: Path) -> bool:
        """Hand the run's figure data to the process and wait until it has written the figures into
        ``folder``; False if it failed (its last line in ``error``): the caller draws them itself, so that
        the worker never changes what a run writes or which error it reports."""
        _, err = self.proc.communicate(pickle.dumps((FigureData.of(result), str(folder)), pickle.HIGHEST_PROTOCOL))
        if self.proc.returncode != 0:
            lines = err.decode(errors="replace").strip().splitlines()
            self.error = lines[-1] if lines else f"exit {self.proc.returncode}"
        return self.proc.returncode == 0

    def close(self) -> None:
        """End the process if it is still waiting (the run failed or was interrupted)."""
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()
        for pipe in (self.proc.stdin, self.proc.stderr):
            if pipe is not None and not pipe.closed:
                pipe.close()


def serve() -> None:
    """The worker process: import the figures' code, warm it up, then draw what stdin brings (nothing: exit)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # the run's process ends this one on an interruption
    from sumo_vring.io import plots
    plots.warm_up()
    gc.freeze()   # matplotlib's ~10^5 objects out of the collector's passes: the first figure draws ~0.1 s sooner
    try:
        data, folder = pickle.load(sys.stdin.buffer)
    except EOFError:   # the run ended without figures
        return
    plots.save_figures(data, Path(folder))
