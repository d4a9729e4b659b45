"""FollowerStopper: the wave-dampening velocity controller of the ring-road field experiment (Stern et al.,
"Dissipation of stop-and-go waves via control of autonomous vehicles: Field experiments", Transportation
Research Part C 89 (2018), Sec. 3.1).

The commanded velocity is a piecewise-linear function of the gap (bumper to bumper, our headway h) between
three envelopes that widen with the closing speed Δv_- = min(v_1 - v, 0):

    Δx_k = Δx°_k + Δv_-^2 / (2 d_k),  k = 1, 2, 3,        r = min(max(v_1, 0), U)

    v_cmd = 0                                     h <= Δx_1
          = r (h - Δx_1) / (Δx_2 - Δx_1)          Δx_1 < h <= Δx_2
          = r + (U - r) (h - Δx_2) / (Δx_3 - Δx_2)  Δx_2 < h <= Δx_3
          = U                                     h > Δx_3

U is the desired speed, here the range policy's ``v_max``. The vehicle's cruise control tracks the command
as a first-order lag, u = k_v (v_cmd - v), behind the actuator delay sigma like every automated law (eq. dyn).
Equilibrium: at v < U only h* = Δx°_2 holds v_cmd = v; at v = U every h >= Δx°_2 does, and the scenario
places it at Δx°_3.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from controllers.base import AutomatedLaw, need
from controllers.policies import AV_POLICY, RangePolicy
from controllers.registry import register
from controllers.validate import check_range


@register("followerstopper", roles=("AV", "CAV"), equation="FollowerStopper (Stern et al. 2018)")
@dataclass(frozen=True)
class FollowerStopper(AutomatedLaw):
    """FollowerStopper velocity command tracked by u = k_v (v_cmd - v) (see the module docstring)."""

    dx1: float = 4.5     #: Δx°_1, the stopping envelope at Δv = 0 [m]
    dx2: float = 5.25    #: Δx°_2 [m]
    dx3: float = 6.0     #: Δx°_3 [m]
    d1: float = 1.5      #: deceleration of envelope 1 [m/s^2]
    d2: float = 1.0      #: deceleration of envelope 2 [m/s^2]
    d3: float = 0.5      #: deceleration of envelope 3 [m/s^2]
    k_v: float = 2.0     #: velocity-tracking gain of the cruise control [1/s]
    sigma: float = 0.6   #: actuator delay [s]
    policy: RangePolicy = field(default=AV_POLICY)  #: only v_max (= U, the desired speed) is used

    n_ahead = 1
    n_connected = 0
    POLICY_KEYS = ("v_max",)

    def __post_init__(self) -> None:
        check_range("FollowerStopper", "dx1", self.dx1, 0.0, 100.0, lo_open=True, unit="m")
        check_range("FollowerStopper", "dx2", self.dx2, self.dx1, 100.0, lo_open=True, unit="m")
        check_range("FollowerStopper", "dx3", self.dx3, self.dx2, 100.0, lo_open=True, unit="m")
        for name in ("d1", "d2", "d3"):
            check_range("FollowerStopper", name, getattr(self, name), 0.0, 20.0, lo_open=True, unit="m/s^2")
        check_range("FollowerStopper", "k_v", self.k_v, 0.0, 10.0, lo_open=True, unit="1/s")
        check_range("FollowerStopper", "sigma", self.sigma, 0.0, 5.0, lo_open=True, unit="s")

    def command(self, h, v, v_ahead):
        """v_cmd [m/s] from the gap h [m], the own speed v and the speed of the vehicle ahead v_1 [m/s]."""
        h, v, v1 = (np.asarray(x, dtype=float) for x in (h, v, v_ahead))
        U = self.policy.v_max
        closing = np.minimum(v1 - v, 0.0) ** 2
        x1, x2, x3 = (x0 + closing / (2.0 * d) for x0, d in ((self.dx1, self.d1), (self.dx2, self.d2),
                                                               (self.dx3, self.d3)))
        r = np.clip(v1, 0.0, U)
        ramp_up = r * np.clip((h - x1) / (x2 - x1), 0.0, 1.0)
        ramp_to_u = r + (U - r) * np.clip((h - x2) / (x3 - x2), 0.0, 1.0)
        return np.where(h <= x2, ramp_up, ramp_to_u)

    def accel(self, h, v, v_ahead: Sequence = (), v_behind: Sequence = ()):
        """u = k_v (v_cmd(h, v, v_1) - v) [m/s^2]."""
        need("FollowerStopper", "ahead", v_ahead, 1)
        return self.k_v * (self.command(h, v, v_ahead[0]) - np.asarray(v, dtype=float))

    def equilibrium_headway(self, v):
        """h* = Δx°_2 for v < U (the only gap with v_cmd = v); at v = U every h >= Δx°_2 holds U and the
        vehicle is placed at Δx°_3, inside that plateau (off the kink at Δx°_2); none above U (inf) [m]."""
        v = np.asarray(v, dtype=float)
        U = self.policy.v_max
        return np.where(v < U, self.dx2, np.where(v == U, self.dx3, np.inf))
