"""The energy study of Fig. 6: the ego CAV's energy over (beta, beta_B), and ATC-vs-ACC savings over N.

* :func:`energy_map`: w_0(t_f) [J/kg] of the ego CAV for beta in [0, 1] step 0.05 1/s x beta_B in
  [0, 0.3] step 0.01 1/s (the Appendix table's contour resolution) on the Fig. 5 chain (N = 10), and the
  CAV's minimum headway min_t h_0(t) [m] over the same grid (safety).
* :func:`savings`: w_0(t_f) and w_-N(t_f) for ACC (point A, preset ``fig5-acc``: beta_B = 0) and ATC
  (point B, preset ``fig5-atc``: the table's gains) for N = 1..20, and the relative saving
  100 (w_ACC - w_ATC) / w_ACC [%].

Both are sweeps (:mod:`sumo_vring.sweep`) on either engine. Computation returns data objects
(:mod:`sumo_vring.energy_figures`, re-exported here with its plot functions, which take them plus an optional
matplotlib ``ax`` and return the artists).
``python -m sumo_vring.energy_study --out DIR [--engine batch|sumo]`` (or ``python -m sumo_vring.energy``)
regenerates everything (:func:`main`). Its four files are written all or nothing: ``--out`` is checked before
anything is computed, every file is written under a temporary name and the four are renamed into place
together at the end, so an error or Ctrl-C never leaves a partial (or mixed old and new) file set.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import math
import os
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Mapping, Sequence

from sumo_vring.core.atomic import atomic_write, publish_mode, temporary_beside
from sumo_vring.core.cli_common import OneLineParser, run_command, signals_deferred
from sumo_vring.core.errors import OutputError
from sumo_vring.core.outputs import OutputRoot, check_out, folder_lock
from sumo_vring.energy_figures import MAP_FIGURE_JOB, SAVINGS_FIGURE_JOB, EnergyMap, Savings, draw_figures
from sumo_vring.energy_figures import plot_energy_map, plot_savings  # noqa: F401  (this module's API too)
from sumo_vring.io.figure_worker import FigureWorker, spare_core

if TYPE_CHECKING:
    from concurrent.futures import Executor

    import numpy as np

# numpy, the scenarios and the sweep machinery are imported by the functions that use them: the command line
# starts its figure worker first, whose matplotlib import then overlaps theirs (~0.1-0.2 s of the command)

ACC_PRESET, ATC_PRESET = "fig5-acc", "fig5-atc"
EGO, CHV = "cav", "chv"
#: Appendix table: contour resolution 0.05 x 0.01 1/s over beta in [0, 1], beta_B in [0, 0.3]
BETA_GRID = "cav.beta=0:1:0.05"
BETA_B_GRID = "cav.beta_b=0:0.3:0.01"
N_GRID = "n_behind=1:20"
#: what the command line writes into --out, all or nothing
OUTPUT_FILES = ("energy_map.csv", "savings.csv", "energy_map.png", "savings.png")
PROG = "sumo_vring.energy_study"


def point_gains(preset: str) -> tuple[float, float]:
    """(beta, beta_B) [1/s] of the ego CAV in a preset: point A (fig5-acc) or B (fig5-atc)."""
    from sumo_vring.scenario import load_scenario
    law = load_scenario(preset).vehicles[load_scenario(preset).index(EGO)].law
    return float(law.beta), float(law.beta_b)


def _finished(result, name: str) -> np.ndarray:
    """A column with NaN where the run did not end normally (its energy would cover a shorter time)."""
    import numpy as np
    col = result.column(name)
    ok = np.array([row["status"] == "ok" for row in result.rows])
    return np.where(ok, col, np.nan)


def energy_map(engine: str = "batch", *, beta: str = BETA_GRID, beta_b: str = BETA_B_GRID,
               executor: Executor | None = None, workers: int | None = None,
               progress: bool = False) -> EnergyMap:
    """Sweep the ego CAV's gains on the Fig. 5 ATC chain (N = 10) and collect w_0(t_f) and min h_0."""
    import numpy as np
    from sumo_vring.sweep import run_sweep
    res = run_sweep(ATC_PRESET, [beta, beta_b], engine=engine, executor=executor, workers=workers,
                    progress=progress)
    b_axis, bb_axis = res.plan.axes
    shape = (len(b_axis), len(bb_axis))
    return EnergyMap(beta=np.array(b_axis.values, dtype=float), beta_b=np.array(bb_axis.values, dtype=float),
                     ego_energy=_finished(res, f"energy_{EGO}").reshape(shape),
                     ego_min_headway=res.column(f"min_headway_{EGO}").reshape(shape),
                     status=np.array([row["status"] for row in res.rows], dtype=object).reshape(shape),
                     point_a=point_gains(ACC_PRESET), point_b=point_gains(ATC_PRESET), engine=engine)


def savings(engine: str = "batch", *, n_grid: str = N_GRID, executor: Executor | None = None,
            workers: int | None = None, progress: bool = False) -> Savings:
    """ACC (point A) vs ATC (point B) for each N: one sweep over N x beta_B in {beta_B(A), beta_B(B)}.

    fig5-acc and fig5-atc differ only in beta_B (tests/test_energy_study.py checks it), so both points
    are the ATC preset with beta_B of A or of B.
    """
    import numpy as np
    from sumo_vring.sweep import Axis, run_sweep
    (beta_a, bb_a), (beta_b_pt, bb_b) = point_gains(ACC_PRESET), point_gains(ATC_PRESET)
    if beta_a != beta_b_pt:
        raise ValueError(f"points A and B differ in beta ({beta_a:g} vs {beta_b_pt:g}): not one sweep")
    res = run_sweep(ATC_PRESET, [n_grid, Axis("cav.beta_b", (bb_a, bb_b))], engine=engine, executor=executor,
                    workers=workers, progress=progress)
    n_axis = res.plan.axes[0]
    shape = (len(n_axis), 2)
    ego = _finished(res, f"energy_{EGO}").reshape(shape)
    chv = _finished(res, f"energy_{CHV}").reshape(shape)
    return Savings(n=np.array(n_axis.values, dtype=int), ego_energy_acc=ego[:, 0], ego_energy_atc=ego[:, 1],
                   chv_energy_acc=chv[:, 0], chv_energy_atc=chv[:, 1], engine=engine)


# ----------------------------------------------------------------------------------------------------------
# files
def _num(x: float) -> str:
    return "" if math.isnan(x) else repr(float(x))


def write_map_csv(m: EnergyMap, path: Path) -> None:
    """Columns beta, beta_b [1/s], ego_energy [J/kg], ego_min_headway [m]; one row per grid point."""
    def write(fh) -> None:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["beta", "beta_b", "ego_energy", "ego_min_headway"])
        for i, b in enumerate(m.beta):
            for j, bb in enumerate(m.beta_b):
                w.writerow([_num(b), _num(bb), _num(m.ego_energy[i, j]), _num(m.ego_min_headway[i, j])])
    atomic_write(path, write)


def write_savings_csv(s: Savings, path: Path) -> None:
    """Columns N, ego/chv energies [J/kg] for ACC and ATC, and the savings [%]."""
    cols = (s.ego_energy_acc, s.ego_energy_atc, s.chv_energy_acc, s.chv_energy_atc, s.ego_saving_pct,
            s.chv_saving_pct)
    def write(fh) -> None:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["N", "ego_energy_acc", "ego_energy_atc", "chv_energy_acc", "chv_energy_atc",
                    "ego_saving_pct", "chv_saving_pct"])
        for i, n in enumerate(s.n):
            w.writerow([str(int(n))] + [_num(c[i]) for c in cols])
    atomic_write(path, write)


class Staged:
    """The files ``names`` of ``out``, all or nothing: each is a hidden temporary file in ``out`` (``staged[name]``,
    made when the ``with`` block begins) until :meth:`commit` renames them all into place, one after another
    with Ctrl-C / SIGTERM deferred, and calls ``on_written``. Whatever is not committed when the block ends
    (an error, an interruption) is removed and leaves ``out`` as it was."""

    def __init__(self, out: Path, names: Sequence[str]):
        self.out, self.names = out, tuple(names)
        self.temps: dict[str, Path] = {}

    def __enter__(self) -> Staged:
        try:
            for name in self.names:
                self.temps[name] = temporary_beside(self.out / name)
        except BaseException:
            self.__exit__()
            raise
        return self

    def __getitem__(self, name: str) -> Path:
        return self.temps[name]

    def commit(self, on_written: Callable[[], None] = lambda: None) -> None:
        with signals_deferred(), folder_lock(self.out):   # concurrent studies: last complete set wins
            for tmp in self.temps.values():
                publish_mode(tmp)
            for name in list(self.temps):
                os.replace(self.temps[name], self.out / name)
                del self.temps[name]
            on_written()

    def __exit__(self, *exc) -> None:
        for tmp in self.temps.values():
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        self.temps.clear()


def write_all(out: Path, writers: Mapping[str, Callable[[Path], None] | None], *,
              together: Callable[[list[Path]], None] | None = None,
              on_written: Callable[[], None] = lambda: None) -> None:
    """Write ``out/<name>`` through ``writers[name](tmp_path)`` for every name, all or nothing (:class:`Staged`);
    the names whose writer is None are written by one call ``together([their tmp_paths])`` after the others."""
    with Staged(out, list(writers)) as staged:
        for name, write in writers.items():
            if write is not None:
                write(staged[name])
        rest = [staged[name] for name, write in writers.items() if write is None]
        if rest and together is not None:
            together(rest)
        staged.commit(on_written)


class StudyFiles:
    """The study's four files in ``out`` (:data:`OUTPUT_FILES`), all or nothing (:class:`Staged` from the start):
    with a started :class:`~sumo_vring.io.figure_worker.FigureWorker` each figure is drawn there as soon as its
    data exist (the map's while the savings run, :meth:`map_done`), else here at the end; a worker that fails
    leaves both to this process (the same files). The worker is ended before any temporary file is removed."""

    def __init__(self, out: Path, figures=None):
        self.staged, self.figures = Staged(out, OUTPUT_FILES), figures
        self.map_sent = False

    def __enter__(self) -> StudyFiles:
        try:
            self.staged.__enter__()
        except BaseException:
            if self.figures is not None:
                self.figures.close()
            raise
        return self

    def map_done(self, m: EnergyMap) -> None:
        if self.figures is not None:
            self.map_sent = self.figures.send(MAP_FIGURE_JOB, m, str(self.staged["energy_map.png"]))

    def finish(self, m: EnergyMap, s: Savings, on_written: Callable[[], None] = lambda: None) -> None:
        """The CSVs, the figures not drawn yet, and every file renamed into place."""
        write_map_csv(m, self.staged["energy_map.csv"])
        write_savings_csv(s, self.staged["savings.csv"])
        drawn = self.map_sent and self.figures.run(SAVINGS_FIGURE_JOB, s, str(self.staged["savings.png"]))
        if not drawn:
            draw_figures(m, s, self.staged["energy_map.png"], self.staged["savings.png"])
        self.staged.commit(on_written)

    def __exit__(self, *exc) -> None:
        try:
            if self.figures is not None:
                self.figures.close()
        finally:
            self.staged.__exit__(*exc)


def write_study(out: Path, m: EnergyMap, s: Savings, *, figures=None,
                on_written: Callable[[], None] = lambda: None) -> None:
    """The four files of the study in ``out`` (:class:`StudyFiles`): the figures by ``figures`` (a started
    :class:`~sumo_vring.io.figure_worker.FigureWorker`) where given and it succeeds, else here."""
    with StudyFiles(out, figures) as files:
        files.map_done(m)
        files.finish(m, s, on_written)


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog="python -m sumo_vring.energy_study",
                      description="Regenerate the Fig. 6 energy study (energy map and savings).")
    p.add_argument("--out", required=True, help=f"output folder ({', '.join(OUTPUT_FILES)})")
    p.add_argument("--engine", choices=("batch", "sumo"), default="batch")
    p.add_argument("--workers", type=int, default=None, help="local worker processes (default: all cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="dask.distributed scheduler address")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bars (by default they show when stderr is a terminal)")
    return p


def _body(args: argparse.Namespace, state: dict[str, str]) -> int:
    # one worker process on the study's own machine (--workers 1, a valid count): the figures' process imports
    # matplotlib on the spare core while this one checks its input, imports numpy and the sweeps and runs the
    # study (io/figure_worker.py); ended unused if the input is refused
    figures = FigureWorker.start(preload=(MAP_FIGURE_JOB.partition(":")[0],)) \
        if args.workers == 1 and args.scheduler is None and spare_core() else None
    try:
        return _study(args, state, figures)
    finally:
        if figures is not None:
            figures.close()


def _study(args: argparse.Namespace, state: dict[str, str], figures: FigureWorker | None) -> int:
    from sumo_vring.core.executors import check_workers, scheduler_executor
    check_workers("--workers", args.workers, local=args.scheduler is None)
    if not args.out.strip():
        raise OutputError(f"--out {args.out!r}: must name a folder")
    out = check_out(args.out, files=OUTPUT_FILES)
    import numpy as np
    with OutputRoot(out) as root:
        try:                    # make --out now, so an unusable location fails before the study runs
            root.ensure()
            tempfile.TemporaryFile(dir=out).close()
        except OSError as exc:
            raise OutputError(f"--out {str(out)!r}: cannot write there: {exc.strerror or exc}") from None
        with StudyFiles(out, figures) as files:
            with scheduler_executor(args.scheduler) as executor:
                kw = dict(executor=executor, workers=args.workers, progress=False if args.no_progress else None)
                m = energy_map(args.engine, **kw)
                files.map_done(m)                   # its figure drawn by the worker while the savings run
                s = savings(args.engine, **kw)
            check_out(out, files=OUTPUT_FILES)      # still usable after the long computation?
            try:
                files.finish(m, s, on_written=lambda: state.update(
                    kept=f"the complete study was already written to {out}"))
            except OSError as exc:                  # e.g. --out removed while the study ran
                raise OutputError(f"--out {str(out)!r}: cannot write the study: {exc.strerror or exc}") from None
    bad = int(np.sum(m.status != "ok"))
    ego5, chv14 = s.ego_saving_pct[s.n >= 5], s.chv_saving_pct[s.n >= 14]
    print(f"energy map: {m.status.size} runs ({bad} not ok); ego w_0(t_f) in "
          f"[{np.nanmin(m.ego_energy):.2f}, {np.nanmax(m.ego_energy):.2f}] J/kg; "
          f"min headway >= {np.nanmin(m.ego_min_headway):.2f} m")
    if ego5.size:
        print(f"ego saving for N >= 5: {np.nanmin(ego5):.2f} .. {np.nanmax(ego5):.2f} % (paper: about 2-3 %)")
    if chv14.size:
        print(f"CHV saving for N >= 14: {np.nanmin(chv14):.2f} .. {np.nanmax(chv14):.2f} % (paper: about 6-8 %)")
    missing = [int(n) for n, a, b in zip(s.n, s.ego_energy_acc, s.ego_energy_atc) if math.isnan(a) or math.isnan(b)]
    if missing:
        print(f"savings: no value for N = {', '.join(map(str, missing))}: a run collided or went unstable "
              f"(empty cells in savings.csv)")
    print(f"-> {out}/{', '.join(OUTPUT_FILES)}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """The command line: exit 0 done, 2 bad input (one line, nothing written), 130 / 143 interrupted
    (nothing written: the files appear only all together at the end)."""
    args = build_parser().parse_args(argv)
    state = {"kept": "nothing written"}
    return run_command(PROG, lambda: _body(args, state), kept=lambda: state["kept"])


if __name__ == "__main__":
    from sumo_vring.energy_study import main as _main  # run under the importable name (pickling, dask)
    raise SystemExit(_main())
