"""The intelligent driver model (IDM) as a second human driver model f_H, eq. (HDM).

Treiber, Hennecke & Helbing (2000), "Congested traffic states in empirical observations and microscopic
simulations", Phys. Rev. E 62, 1805, eqs. (2)-(3):

    u = a [1 - (v / v0)^delta - (s*(v, dv) / h)^2],
    s*(v, dv) = s0 + max(0, v T + v dv / (2 sqrt(a b))),   dv = v - v_1 (approach rate),

with h the headway (bumper-to-bumper gap) [m]. The max(0, .) keeps a faster leader from producing a
negative desired gap whose square would brake (Treiber & Kesting, "Traffic Flow Dynamics", 2013, Sec. 11.3);
at any equilibrium v T >= 0, so the linearisation is unaffected. The reaction delay tau enters through
eq. (dyn) as for OVM.

Equilibrium (dv = 0, u = 0): h*(v) = s*(v, 0) / sqrt(1 - (v / v0)^delta) for 0 <= v < v0.

Defaults are the paper's Appendix speed limit v0 = v_max = 30 m/s and human delay tau = 0.8 s, and
Treiber et al.'s Table I for the rest (a = 0.73 m/s^2, b = 1.67 m/s^2, T = 1.6 s, s0 = 2 m, delta = 4).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from controllers.validate import check_limit
from controllers.base import need
from controllers.policies import HUMAN_POLICY, RangePolicy
from controllers.registry import register


@register("idm", roles=("HV", "CHV"), equation="IDM (Treiber et al. 2000)")
@dataclass(frozen=True)
class IDM:
    """Intelligent driver model with reaction delay; v0 is ``policy.v_max`` (so W and road checks see it)."""

    a: float = 0.73      #: maximum acceleration a [m/s^2]
    b: float = 1.67      #: comfortable deceleration b [m/s^2]
    T: float = 1.6       #: desired time headway T [s]
    s0: float = 2.0      #: jam distance s0 [m]
    delta: float = 4.0   #: acceleration exponent delta [-]
    tau: float = 0.8     #: driver reaction delay tau [s]
    policy: RangePolicy = field(default=HUMAN_POLICY)  #: only v_max = desired speed v0 [m/s] is used

    n_ahead = 1
    n_connected = 0
    #: range-policy keys a scenario may set for this law (h_st, h_go, shape would do nothing)
    POLICY_KEYS = ("v_max",)

    def __post_init__(self) -> None:
        check_limit("IDM", "a", self.a)
        check_limit("IDM", "b", self.b)
        check_limit("IDM", "T", self.T)
        check_limit("IDM", "s0", self.s0)
        check_limit("IDM", "delta", self.delta)
        check_limit("IDM", "tau", self.tau)

    @property
    def delay(self) -> float:
        return self.tau

    @property
    def v0(self) -> float:
        """Desired speed v0 = policy.v_max [m/s]."""
        return self.policy.v_max

    def desired_gap(self, v, dv):
        """s*(v, dv) = s0 + max(0, v T + v dv / (2 sqrt(a b))) [m]."""
        v = np.asarray(v, dtype=float)
        return self.s0 + np.maximum(0.0, v * self.T + v * np.asarray(dv, dtype=float) / (2.0 * np.sqrt(self.a * self.b)))

    def accel(self, h, v, v_ahead: Sequence = (), v_behind: Sequence = ()):
        """u = a [1 - (v/v0)^delta - (s*(v, v - v_1)/h)^2] [m/s^2], Treiber et al. (2000) eq. (2)."""
        need("IDM", "ahead", v_ahead, 1)
        v = np.asarray(v, dtype=float)
        h = np.asarray(h, dtype=float)
        s_star = self.desired_gap(v, v - np.asarray(v_ahead[0], dtype=float))
        with np.errstate(divide="ignore", invalid="ignore"):
            return self.a * (1.0 - (v / self.v0) ** self.delta - (s_star / h) ** 2)

    def equilibrium_headway(self, v):
        """h*(v) = s*(v, 0) / sqrt(1 - (v / v0)^delta) [m]; inf from v0 on."""
        v = np.clip(np.asarray(v, dtype=float), 0.0, None)
        free = 1.0 - (v / self.v0) ** self.delta
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(free > 0.0, self.desired_gap(v, 0.0) / np.sqrt(np.maximum(free, 0.0)), np.inf)
