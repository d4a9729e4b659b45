"""Range policy V(h) and speed policy W(v), eq. (rangepolicy) and the Appendix table.

V(h) = min(max(0, F(h)), v_max)   (rangepolicy)

with, from the Appendix table,

* linear (automated vehicles):   F(h)   = v_max (h - h_st) / (h_go - h_st)
* quadratic (human drivers):     F_H(h) = v_max (1 - ((h_go - h) / (h_go - h_st))^2)

and two more shapes of Orosz & Molnar, *Dynamics and Control of Connected Vehicles* (2025), Sec. 2.1:

* cubic:  F(h) = v_max x^2 (3 - 2 x), x = (h - h_st) / (h_go - h_st)  (smooth at h_st and h_go);
* cos:    F(h) = v_max (1 - cos(pi x)) / 2  (the book's 'cos' policy, smooth at h_st and h_go);
* idm:    the equilibrium of the intelligent driver model, V(h) solving (h_st + V / kappa) / sqrt(1 - (V / v_max)^4)
  = h for h > h_st (time gap 1 / kappa; h_go is not used), which reaches v_max only as h -> inf.

Below h_st the desired speed is 0 and from h_go on it is v_max; the literal quadratic would bend down
again past h_go, so it is held at v_max there. Units: h in m, v in m/s, slope in 1/s.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from controllers.validate import check_limit

Shape = Literal["linear", "quadratic", "cubic", "cos", "idm"]
SHAPES: tuple[str, ...] = ("linear", "quadratic", "cubic", "cos", "idm")
#: bisection steps of the idm shape's V(h): the bracket [0, v_max] shrinks below 1e-15 v_max
_IDM_BISECTIONS = 52


@dataclass(frozen=True)
class RangePolicy:
    """Headway-dependent desired speed V(h), eq. (rangepolicy)."""

    h_st: float = 5.0    #: standstill headway [m]
    h_go: float = 55.0   #: free-flow headway [m]
    v_max: float = 30.0  #: speed limit [m/s]
    shape: Shape = "linear"
    kappa: float = 0.6   #: idm shape only: 1 / time gap [1/s]

    def __post_init__(self) -> None:
        check_limit("RangePolicy", "h_st", self.h_st)
        check_limit("RangePolicy", "h_go", self.h_go, lo=self.h_st)
        check_limit("RangePolicy", "v_max", self.v_max)
        check_limit("RangePolicy", "kappa", self.kappa)
        if self.shape not in SHAPES:
            raise ValueError(f"RangePolicy.shape = {self.shape!r}: must be one of {', '.join(SHAPES)}")

    def _x(self, h):
        """Normalised headway (h - h_st) / (h_go - h_st), clipped to [0, 1]."""
        return np.clip((np.asarray(h, dtype=float) - self.h_st) / (self.h_go - self.h_st), 0.0, 1.0)

    def __call__(self, h):
        """V(h) [m/s] on scalars or arrays."""
        if self.shape == "idm":
            return self._idm_speed(np.asarray(h, dtype=float))
        x = self._x(h)
        if self.shape == "linear":
            f = x
        elif self.shape == "quadratic":
            f = 1.0 - (1.0 - x) ** 2
        elif self.shape == "cos":
            f = 0.5 * (1.0 - np.cos(np.pi * x))
        else:   # cubic
            f = x * x * (3.0 - 2.0 * x)
        return self.v_max * f

    def slope(self, h):
        """dV/dh [1/s]; 0 outside (h_st, h_go) (idm: h > h_st). kappa = V'(h*) of the linearisation."""
        h = np.asarray(h, dtype=float)
        if self.shape == "idm":
            v = self._idm_speed(h)
            root = np.sqrt(np.maximum(1.0 - (v / self.v_max) ** 4, 0.0))
            with np.errstate(divide="ignore", invalid="ignore"):
                d = root / (1.0 / self.kappa + 2.0 * h * v ** 3 / (self.v_max ** 4 * root))
            return np.where(h > self.h_st, d, 0.0)
        inside = (h > self.h_st) & (h < self.h_go)
        x = self._x(h)
        if self.shape == "linear":
            d = np.ones_like(x)
        elif self.shape == "quadratic":
            d = 2.0 * (1.0 - x)
        elif self.shape == "cos":
            d = 0.5 * np.pi * np.sin(np.pi * x)
        else:   # cubic
            d = 6.0 * x * (1.0 - x)
        return np.where(inside, self.v_max * d / (self.h_go - self.h_st), 0.0)

    def headway(self, v):
        """Equilibrium headway h*(v) with V(h*) = v, for 0 < v < v_max [m].

        The inverse is not unique at v = 0 (any h <= h_st) or v = v_max (any h >= h_go); the
        boundary values h_st and h_go are returned there (idm: inf at v_max).
        """
        y = np.clip(np.asarray(v, dtype=float) / self.v_max, 0.0, 1.0)
        if self.shape == "idm":
            with np.errstate(divide="ignore"):
                return (self.h_st + y * self.v_max / self.kappa) / np.sqrt(1.0 - y ** 4)
        if self.shape == "linear":
            x = y
        elif self.shape == "quadratic":
            x = 1.0 - np.sqrt(1.0 - y)
        elif self.shape == "cos":
            x = np.arccos(1.0 - 2.0 * y) / np.pi
        else:   # cubic: the root of 3 x^2 - 2 x^3 = y in [0, 1] (trigonometric form)
            x = 0.5 - np.sin(np.arcsin(1.0 - 2.0 * y) / 3.0)
        return self.h_st + x * (self.h_go - self.h_st)

    def _idm_speed(self, h: np.ndarray) -> np.ndarray:
        """V(h) of the idm shape by bisection on [0, v_max] (the residual is increasing in v)."""
        lo = np.zeros(np.shape(h))
        hi = np.full(np.shape(h), self.v_max)
        for _ in range(_IDM_BISECTIONS):
            mid = 0.5 * (lo + hi)
            too_fast = self.h_st + mid / self.kappa > h * np.sqrt(1.0 - (mid / self.v_max) ** 4)
            lo, hi = np.where(too_fast, lo, mid), np.where(too_fast, mid, hi)
        return np.where(h > self.h_st, 0.5 * (lo + hi), 0.0)


def speed_policy(v, v_max: float):
    """W(v) = min(v, v_max) [m/s], the speed policy of eq. (ACC)."""
    return np.minimum(v, v_max)


HUMAN_POLICY = RangePolicy(shape="quadratic")
AV_POLICY = RangePolicy(shape="linear")
