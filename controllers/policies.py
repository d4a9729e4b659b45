"""Range policy V(h) and speed policy W(v), eq. (rangepolicy) and the Appendix table.

V(h) = min(max(0, F(h)), v_max)   (rangepolicy)

with, from the Appendix table,

* linear (automated vehicles):   F(h)   = v_max (h - h_st) / (h_go - h_st)
* quadratic (human drivers):     F_H(h) = v_max (1 - ((h_go - h) / (h_go - h_st))^2)

Below h_st the desired speed is 0 and from h_go on it is v_max; the literal quadratic would bend down
again past h_go, so it is held at v_max there. Units: h in m, v in m/s, slope in 1/s.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from controllers.validate import check_limit

Shape = Literal["linear", "quadratic"]
SHAPES: tuple[str, ...] = ("linear", "quadratic")


@dataclass(frozen=True)
class RangePolicy:
    """Headway-dependent desired speed V(h), eq. (rangepolicy)."""

    h_st: float = 5.0    #: standstill headway [m]
    h_go: float = 55.0   #: free-flow headway [m]
    v_max: float = 30.0  #: speed limit [m/s]
    shape: Shape = "linear"

    def __post_init__(self) -> None:
        check_limit("RangePolicy", "h_st", self.h_st)
        check_limit("RangePolicy", "h_go", self.h_go, lo=self.h_st)
        check_limit("RangePolicy", "v_max", self.v_max)
        if self.shape not in SHAPES:
            raise ValueError(f"RangePolicy.shape = {self.shape!r}: must be one of {', '.join(SHAPES)}")

    def _x(self, h):
        """Normalised headway (h - h_st) / (h_go - h_st), clipped to [0, 1]."""
        return np.clip((np.asarray(h, dtype=float) - self.h_st) / (self.h_go - self.h_st), 0.0, 1.0)

    def __call__(self, h):
        """V(h) [m/s] on scalars or arrays."""
        x = self._x(h)
        f = x if self.shape == "linear" else 1.0 - (1.0 - x) ** 2
        return self.v_max * f

    def slope(self, h):
        """dV/dh [1/s]; 0 outside (h_st, h_go). kappa = V'(h*) of the linearisation."""
        h = np.asarray(h, dtype=float)
        inside = (h > self.h_st) & (h < self.h_go)
        x = self._x(h)
        d = np.ones_like(x) if self.shape == "linear" else 2.0 * (1.0 - x)
        return np.where(inside, self.v_max * d / (self.h_go - self.h_st), 0.0)

    def headway(self, v):
        """Equilibrium headway h*(v) with V(h*) = v, for 0 < v < v_max [m].

        The inverse is not unique at v = 0 (any h <= h_st) or v = v_max (any h >= h_go); the
        boundary values h_st and h_go are returned there.
        """
        y = np.clip(np.asarray(v, dtype=float) / self.v_max, 0.0, 1.0)
        x = y if self.shape == "linear" else 1.0 - np.sqrt(1.0 - y)
        return self.h_st + x * (self.h_go - self.h_st)


def speed_policy(v, v_max: float):
    """W(v) = min(v, v_max) [m/s], the speed policy of eq. (ACC)."""
    return np.minimum(v, v_max)


HUMAN_POLICY = RangePolicy(shape="quadratic")
AV_POLICY = RangePolicy(shape="linear")
