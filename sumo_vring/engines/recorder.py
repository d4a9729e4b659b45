"""What every loop keeps of a run: trajectories, minima and the outcome, with a run axis in front.

One :class:`Recorder` serves the single-run loop (runs = 1) and the batch engine (runs = R): each step it
stores the snapshot and decides, per run still going, whether the step ended it:

* ``collision``: some vehicle's headway h <= 0 (ghost vehicles of a padded batch excepted);
* ``unstable``: a state or a command stopped being finite (an overflow of a law).

A run that ended keeps its last step; its later steps are neither recorded nor counted in the minima.

A single run (runs = 1) can keep fewer steps and stream them: with ``every = K`` the trajectories keep
steps 0, K, 2K, ... and the run's last step, and with a ``sink`` (:class:`Sink`, e.g. the trajectory
writers of :mod:`sumo_vring.io.export`) the kept steps go to it in chunks of about :data:`CHUNK_CELLS`
values while the run goes on; in memory there is then only the chunk being filled and a preview of at most
about :data:`PREVIEW_CELLS` values (every M-th kept step, M as small as fits, and the last step), which
becomes the run's :class:`~sumo_vring.engines.result.RunResult` arrays (for the figures). Whatever is kept, the
:class:`RunSummary` (minima, final energy, steps run) counts every step.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, Sequence

import numpy as np

from sumo_vring.engines.adapter import collision_record

QUANTITIES = ("s", "v", "u", "a", "h", "w")
#: values (steps x vehicles) per streamed chunk: about 8 MB per quantity
CHUNK_CELLS = 1_000_000
#: values (steps x vehicles) per quantity the preview of a streamed run keeps in memory at most
PREVIEW_CELLS = 1_000_000


class Sink(Protocol):
    """Receives a run's kept steps in order: ``write(steps, data)`` with the step indices [m] and each
    quantity of :data:`QUANTITIES` as an array [m, vehicles]."""

    def write(self, steps: np.ndarray, data: dict[str, np.ndarray]) -> None: ...


@dataclass(frozen=True)
class RunSummary:
    """What summary.json says of a run's vehicles, over every step whatever was kept (arrays [vehicles])."""

    steps_run: int            #: index of the last step
    min_speed: np.ndarray     #: smallest finite speed [m/s] (inf: none)
    min_headway: np.ndarray   #: smallest finite headway [m] (inf: none, e.g. the lead of a straight road)
    energy: np.ndarray        #: w at the last step [J/kg]


def held_rows(rows: int, n: int, every: int = 1, streamed: bool = False) -> int:
    """Steps a single run's recorder holds in memory at most (for the memory check before a run)."""
    if not streamed:
        return (rows - 1) // every + 2 if every > 1 else rows
    return min(rows, _chunk_rows(n)) + min(rows, max(1, PREVIEW_CELLS // max(n, 1)) + 1)


def _chunk_rows(n: int) -> int:
    return max(1, CHUNK_CELLS // max(n, 1))


class Recorder:
    """Per-step bookkeeping of ``runs`` runs of ``n`` vehicles over ``rows`` steps (see the module docstring).

    ``ids[r]`` are run r's vehicle ids, ``leader`` the index of each vehicle's leader, ``real`` [runs, n]
    masks ghost vehicles out (None: all real); with ``record=False`` only the minima are kept, with
    ``minima=False`` only the trajectories."""

    def __init__(self, rows: int, runs: int, n: int, ids: Sequence[Sequence[str]], leader: np.ndarray, dt: float,
                 *, real: np.ndarray | None = None, record: bool = True, minima: bool = True,
                 every: int = 1, sink: Sink | None = None):
        self.rows, self.runs, self.n, self.dt = rows, runs, n, dt
        self.ids, self.leader, self.real = ids, leader, real
        if isinstance(every, bool) or not isinstance(every, (int, np.integer)) or every < 1:
            raise ValueError(f"every = {every!r}: must be an integer >= 1 (steps)")
        self.every, self.sink = int(every), sink
        self.chunked = runs == 1 and record and (every > 1 or sink is not None)
        if (every > 1 or sink is not None) and not self.chunked:
            raise ValueError("Recorder: every > 1 and a sink need a single recorded run")
        self.steps = np.arange(rows)     #: the steps held in ``out`` (chunked: set by finish())
        if self.chunked:
            self._start_chunks(rows, n)
            self.out = {k: self._buf[k] for k in QUANTITIES}   # record() writes the chunk being filled
        else:
            self.out = {k: np.full((rows, runs, n), np.nan) for k in QUANTITIES} if record else None
        self.minima = minima
        self.min_v = np.full((runs, n), np.inf)
        self.min_h = np.full((runs, n), np.inf)
        self.alive = np.ones(runs, dtype=bool)
        self.all_alive = True
        self.status = ["ok"] * runs
        self.last_step = np.full(runs, rows - 1)
        self.collisions: list[list[dict[str, Any]]] = [[] for _ in range(runs)]

    def record(self, k: int, s, v, u, a, h, w) -> None:
        """Store step k (arrays [runs, n]) and update the minima of the runs still going."""
        if not self.minima:
            pass
        elif self.all_alive:
            np.minimum(self.min_v, v, out=self.min_v)
            np.minimum(self.min_h, h, out=self.min_h)
        else:
            live = self.alive[:, None]
            np.minimum(self.min_v, v, out=self.min_v, where=live)
            np.minimum(self.min_h, h, out=self.min_h, where=live)
        if self.out is not None:
            row = k
            if self.chunked:
                if k - self._k0 == self._size:   # the chunk is full: hand it on, then fill it again
                    self._flush(k, final=False)
                row = k - self._k0
            for key, val in zip(QUANTITIES, (s, v, u, a, h, w)):
                self.out[key][row] = val

    def check(self, k: int, h: np.ndarray, *states: np.ndarray) -> None:
        """End the runs that collided (h <= 0) or went unstable (a non-finite value in ``states``) at step k."""
        bad = h <= 0.0                                   # NaN (the lead) compares False
        if self.real is not None:
            bad &= self.real
        hit = bad.any(axis=1)
        if hit.any():
            for r in np.flatnonzero(hit & self.alive):
                self.status[r], self.last_step[r], self.alive[r] = "collision", k, False
                self.collisions[r] = [collision_record(k, self.dt, self.ids[r][i], self.ids[r][self.leader[i]], h[r, i])
                                      for i in np.flatnonzero(bad[r])]
        finite = np.ones(h.shape, dtype=bool)
        for x in states:
            finite &= np.isfinite(x)
        if not finite.all():
            if self.real is not None:
                finite |= ~self.real
            for r in np.flatnonzero(~finite.all(axis=1) & self.alive):
                self.status[r], self.last_step[r], self.alive[r] = "unstable", k, False
        self.all_alive = bool(self.alive.all())

    @property
    def any_alive(self) -> bool:
        return bool(self.alive.any())

    def trajectories(self, r: int, n: int | None = None) -> dict[str, np.ndarray]:
        """Run r's recorded arrays [steps, vehicles] up to its last step (needs ``record=True``); the steps
        they hold are ``steps`` (every step unless ``every`` or a sink thinned them)."""
        if self.out is None:
            raise ValueError("Recorder.trajectories: recorded with record=False")
        n = self.n if n is None else n
        if self.chunked:
            return {k: a[:, r, :n].copy() for k, a in self._kept.items()}
        last = int(self.last_step[r])
        return {k: a[: last + 1, r, :n].copy() for k, a in self.out.items()}

    # ------------------------------------------------------------------------------------------------------
    # a single run kept every K-th step and/or streamed (see the module docstring)
    def _start_chunks(self, rows: int, n: int) -> None:
        self._size = min(rows, _chunk_rows(n))
        self._buf = {k: np.full((self._size, 1, n), np.nan) for k in QUANTITIES}
        self._k0 = 0                          # step of the chunk's first row
        kept = (rows - 1) // self.every + 2
        # in memory: every kept step without a sink; with one a preview, every M-th kept step
        self._stride = self.every if self.sink is None else self.every * max(1, -(-kept * n // PREVIEW_CELLS))
        cap = (rows - 1) // self._stride + 2
        self._mem = {k: np.full((cap, 1, n), np.nan) for k in QUANTITIES}
        self._mem_steps = np.zeros(cap, dtype=int)
        self._held = 0
        self._min_v = np.full(n, np.inf)
        self._min_h = np.full(n, np.inf)

    def _flush(self, end: int, final: bool) -> None:
        """Hand steps [k0, end) of the chunk on (summary minima, sink, in-memory copy); the last one is the
        run's final step if ``final``."""
        m = end - self._k0
        if m <= 0:
            return
        steps = np.arange(self._k0, end)
        for key, target in (("v", self._min_v), ("h", self._min_h)):
            x = self._buf[key][:m, 0]
            np.minimum(target, x.min(axis=0, initial=np.inf, where=np.isfinite(x)), out=target)
        keep = steps % self.every == 0
        hold = steps % self._stride == 0
        if final:
            keep[-1] = hold[-1] = True
        if self.sink is not None and keep.any():
            self.sink.write(steps[keep], {k: b[:m, 0][keep] for k, b in self._buf.items()})
        j = int(np.count_nonzero(hold))
        if j:
            for k, b in self._buf.items():
                self._mem[k][self._held:self._held + j] = b[:m][hold]
            self._mem_steps[self._held:self._held + j] = steps[hold]
            self._held += j
        self._k0 = end

    def finish(self) -> RunSummary | None:
        """After the run's last step: hand on the rest and return the run's :class:`RunSummary` (runs = 1;
        None for a recorder that keeps every step in memory, whose arrays already say everything)."""
        if not self.chunked:
            return None
        last = int(self.last_step[0])
        final_w = self._buf["w"][last - self._k0, 0].copy()
        self._flush(last + 1, final=True)
        self._kept = {k: a[: self._held] for k, a in self._mem.items()}
        self.steps = self._mem_steps[: self._held].copy()
        self.out = self._kept
        return RunSummary(last, self._min_v.copy(), self._min_h.copy(), final_w)
