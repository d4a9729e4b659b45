"""What every loop keeps of a run: trajectories, minima and the outcome, with a run axis in front.

One :class:`Recorder` serves the single-run loop (runs = 1) and the batch engine (runs = R): each step it
stores the snapshot and decides, per run still going, whether the step ended it:

* ``collision``: some vehicle's headway h <= 0 (ghost vehicles of a padded batch excepted);
* ``unstable``: a state or a command stopped being finite (an overflow of a law).

A run that ended keeps its last step; its later steps are neither recorded nor counted in the minima.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

QUANTITIES = ("s", "v", "u", "a", "h", "w")


class Recorder:
    """Per-step bookkeeping of ``runs`` runs of ``n`` vehicles over ``rows`` steps (see the module docstring).

    ``ids[r]`` are run r's vehicle ids, ``leader`` the index of each vehicle's leader, ``real`` [runs, n]
    masks ghost vehicles out (None: all real); with ``record=False`` only the minima are kept, with
    ``minima=False`` only the trajectories."""

    def __init__(self, rows: int, runs: int, n: int, ids: Sequence[Sequence[str]], leader: np.ndarray, dt: float,
                 *, real: np.ndarray | None = None, record: bool = True, minima: bool = True):
        self.rows, self.runs, self.n, self.dt = rows, runs, n, dt
        self.ids, self.leader, self.real = ids, leader, real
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
            for key, val in zip(QUANTITIES, (s, v, u, a, h, w)):
                self.out[key][k] = val

    def check(self, k: int, h: np.ndarray, *states: np.ndarray) -> None:
        """End the runs that collided (h <= 0) or went unstable (a non-finite value in ``states``) at step k."""
        bad = h <= 0.0                                   # NaN (the lead) compares False
        if self.real is not None:
            bad &= self.real
        hit = bad.any(axis=1)
        if hit.any():
            for r in np.flatnonzero(hit & self.alive):
                self.status[r], self.last_step[r], self.alive[r] = "collision", k, False
                self.collisions[r] = [{"time": round(k * self.dt, 10), "vehicle": self.ids[r][i],
                                       "leader": self.ids[r][self.leader[i]], "headway": float(h[r, i])}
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
        """Run r's recorded arrays [steps, vehicles] up to its last step (needs ``record=True``)."""
        if self.out is None:
            raise ValueError("Recorder.trajectories: recorded with record=False")
        n = self.n if n is None else n
        last = int(self.last_step[r])
        return {k: a[: last + 1, r, :n].copy() for k, a in self.out.items()}
