"""The array engine: integrates eq. (dyn) itself, what SUMO does with the ballistic update, without SUMO."""

from __future__ import annotations

import numpy as np


class ArrayEngine:
    """Holds the state (s, v) of one run; :func:`sumo_vring.engines.single.run_steps` moves it step by step."""

    def start(self, s0: np.ndarray, v0: np.ndarray) -> None:
        self.s, self.v = np.array(s0, dtype=float), np.array(v0, dtype=float)

    def read(self) -> tuple[np.ndarray, np.ndarray]:
        return self.s.copy(), self.v.copy()

    def advance(self, s_next: np.ndarray, v_next: np.ndarray) -> None:
        self.s, self.v = s_next, v_next

    def close(self) -> None:
        pass
