"""Human driver models f_H, eq. (HDM).

* :class:`OVM`: the optimal velocity model, eq. (OVM), with the quadratic range policy F_H of the
  Appendix table. Parameter defaults are the Appendix table (alpha_H, beta_H, tau).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from controllers.validate import check_limit
from controllers.base import need
from controllers.policies import HUMAN_POLICY, RangePolicy
from controllers.registry import register


@register("ovm", roles=("HV", "CHV"), default_for=("HV", "CHV"), equation="OVM")
@dataclass(frozen=True)
class OVM:
    """Optimal velocity model, eq. (OVM): u = alpha_H (V_H(h) - v) + beta_H (v_1 - v)."""

    alpha: float = 0.1   #: alpha_H, gain on the headway response [1/s]
    beta: float = 0.6    #: beta_H, gain on the speed-difference response [1/s]
    tau: float = 0.8     #: driver reaction delay tau [s]
    policy: RangePolicy = field(default=HUMAN_POLICY)  #: V_H, quadratic F_H by default

    n_ahead = 1
    n_connected = 0

    def __post_init__(self) -> None:
        check_limit("OVM", "alpha", self.alpha)
        check_limit("OVM", "beta", self.beta)
        check_limit("OVM", "tau", self.tau)

    @property
    def delay(self) -> float:
        return self.tau

    def accel(self, h, v, v_ahead: Sequence = (), v_behind: Sequence = ()):
        """u_n = alpha_H (V_H(h_n) - v_n) + beta_H (v_{n+1} - v_n)   [m/s^2], eq. (OVM)."""
        need("OVM", "ahead", v_ahead, 1)
        v = np.asarray(v, dtype=float)
        return self.alpha * (self.policy(h) - v) + self.beta * (np.asarray(v_ahead[0], dtype=float) - v)

    def equilibrium_headway(self, v):
        """h* with V_H(h*) = v* [m]."""
        return self.policy.headway(v)
