"""A command's figures drawn by a second process, so that matplotlib's import and font loading (~0.5 s) overlap
the computation on the other core instead of following it.

:class:`FigureWorker` starts the process before the run (it imports :mod:`sumo_vring.io.plots`, renders a first
text and imports the ``preload`` modules while the run goes on), then hands it jobs, each a drawing function
named ``"module:function"`` and its arguments (pickled through its stdin, each as soon as its data exist), and
waits for the files: the same figures the functions draw in-process, from the same numbers. A run's figures
are :meth:`FigureWorker.draw` (:class:`~sumo_vring.io.figure_data.FigureData` to
:func:`sumo_vring.io.plots.save_figures`); the energy study's, :func:`sumo_vring.energy_figures.draw_map_figure`
once the map is done (drawn while the savings run), then :func:`~sumo_vring.energy_figures.draw_savings_figure`.
This module does not import matplotlib. Where no core is spare (:func:`spare_core`) the command draws its
figures itself, as before.
"""

from __future__ import annotations

import gc
import importlib
import os
import pickle
import signal
import subprocess
import sys
from pathlib import Path

#: the folder holding the sumo_vring package (the worker's import path)
_ROOT = str(Path(__file__).resolve().parents[2])
_CHILD = "import sys; sys.path.insert(0, sys.argv[1]); from sumo_vring.io.figure_worker import serve; serve()"
#: the job of a run's figures
RUN_FIGURES = "sumo_vring.io.plots:save_figures"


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

    def __init__(self, preload: tuple[str, ...] = ()) -> None:
        self.proc = subprocess.Popen([sys.executable, "-c", _CHILD, _ROOT, *preload], stdin=subprocess.PIPE,
                                     stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        self.error = ""

    @classmethod
    def start(cls, preload: tuple[str, ...] = ()) -> FigureWorker | None:
        """A started worker (importing the modules ``preload`` too while it waits), or None where no process can
        be started (the command then draws its figures)."""
        try:
            return cls(preload)
        except OSError:
            return None

    def draw(self, result, folder: Path) -> bool:
        """The run's figures into ``folder`` (:meth:`run` of :data:`RUN_FIGURES`)."""
        from sumo_vring.io.figure_data import FigureData   # (numpy: not imported with this module)
        return self.run(RUN_FIGURES, FigureData.of(result), str(folder))

    def run(self, job: str, *args) -> bool:
        """:meth:`send` the job, then :meth:`finish`: hand the process its last job and wait until it has drawn."""
        return self.send(job, *args) and self.finish()

    def send(self, job: str, *args) -> bool:
        """Hand the process a job (``"module:function"`` and picklable arguments) without waiting for it (a job
        larger than the pipe's buffer, ~64 kB, waits until the process reads it); False if the process is gone
        (it failed: :meth:`finish` says why)."""
        try:
            self.proc.stdin.write(pickle.dumps((job, args), pickle.HIGHEST_PROTOCOL))
            self.proc.stdin.flush()
        except (BrokenPipeError, OSError, ValueError):
            return False
        except BaseException:
            self.close()
            raise
        return True

    def finish(self) -> bool:
        """Wait until the process has drawn every job sent; False if it failed (its last line in ``error``):
        the caller draws the figures itself, so that the worker never changes what a command writes or which
        error it reports. Interrupted (Ctrl-C, SIGTERM) while it draws, the process is ended before the
        interruption goes on, so that the caller's clean-up finds no file still being written."""
        try:
            _, err = self.proc.communicate()
        except BaseException:
            self.close()
            raise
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
    """The worker process: import the figures' code (and the modules named after the path in argv), warm it
    up, then run the jobs stdin brings, in turn, until it closes."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)   # the run's process ends this one on an interruption
    from sumo_vring.io import plots
    plots.warm_up()
    for name in sys.argv[2:]:
        importlib.import_module(name)
    gc.freeze()   # matplotlib's ~10^5 objects out of the collector's passes: the first figure draws ~0.1 s sooner
    while True:
        try:
            job, args = pickle.load(sys.stdin.buffer)
        except EOFError:   # no more jobs (or the run ended without figures)
            return
        module, function = job.split(":")
        getattr(importlib.import_module(module), function)(*args)
