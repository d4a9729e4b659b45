"""Vehicle control influencing traffic: CC, ACC, CCC (paper Sec. 2.2, Example 2).

* :class:`CC`  eq. (CC):  u = beta (v_ref - v); v_ref is either W(v_1) of the vehicle ahead (the alpha = 0
  special case of ACC used by the stability analysis) or a constant set speed (a CAV with nothing ahead).
* :class:`ACC` eq. (ACC): u = alpha (V(h) - v) + beta (W(v_1) - v) + gamma a_1.
* :class:`CCC` eq. (CCC): u = alpha (V(h) - v) + sum_m beta_m (W(v_m) - v) + gamma a_1, m = 1..M; beta_m = 0
  where a vehicle ahead is not connected.

``gamma`` [s] is the acceleration feedback of CCC with acceleration feedback (a_1: the acceleration of the
vehicle ahead, delayed by sigma like the rest of the law); the paper's laws have gamma = 0, the default.

Defaults are the Appendix table (alpha = 0.4, beta = 0.5 1/s, sigma = 0.6 s, linear range policy F).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, Sequence

import numpy as np

from controllers.validate import check_gains, check_limit
from controllers.base import AutomatedLaw, accel_feedback, need, speed_feedback
from controllers.policies import AV_POLICY, RangePolicy, speed_policy
from controllers.registry import register

Reference = Literal["ahead", "constant"]


def _check_av(owner: str, alpha: float | None, sigma: float) -> None:
    if alpha is not None:
        check_limit(owner, "alpha", alpha)
    check_limit(owner, "sigma", sigma)


@register("cc", roles=("AV", "CAV"), equation="CC")
@dataclass(frozen=True)
class CC(AutomatedLaw):
    """Cruise control, eq. (CC): u = beta (v_ref - v)."""

    beta: float = 0.5        #: speed-tracking gain [1/s]
    sigma: float = 0.6       #: controller/actuator delay [s]
    reference: Reference = "ahead"  #: "ahead": v_ref = W(v_1); "constant": v_ref = ``v_ref``
    v_ref: float = 20.0      #: constant set speed for reference = "constant" [m/s]
    policy: RangePolicy = field(default=AV_POLICY)  #: only its v_max (for W) is used

    n_connected = 0

    def __post_init__(self) -> None:
        _check_av("CC", None, self.sigma)
        check_limit("CC", "beta", self.beta)
        check_limit("CC", "v_ref", self.v_ref, hi=self.policy.v_max)
        if self.reference not in ("ahead", "constant"):
            raise ValueError(f"CC.reference = {self.reference!r}: must be 'ahead' or 'constant'")

    @property
    def n_ahead(self) -> int:
        return 1 if self.reference == "ahead" else 0

    def reference_speed(self, v_ahead: Sequence):
        """v_ref(t): W(v_1) or the constant set speed [m/s]."""
        if self.reference == "ahead":
            return speed_policy(np.asarray(v_ahead[0], dtype=float), self.policy.v_max)
        return self.v_ref

    def accel(self, h, v, v_ahead: Sequence = (), v_behind: Sequence = ()):
        """u_0 = beta (v_ref - v_0) [m/s^2], eq. (CC)."""
        need("CC", "ahead", v_ahead, self.n_ahead)
        v = np.asarray(v, dtype=float)
        return self.beta * (self.reference_speed(v_ahead) - v) + 0.0 * np.asarray(h, dtype=float)



@register("acc", roles=("AV", "CAV"), default_for=("AV", "CAV"), equation="ACC")
@dataclass(frozen=True)
class ACC(AutomatedLaw):
    """Adaptive cruise control, eq. (ACC): u = alpha (V(h) - v) + beta (W(v_1) - v)."""

    alpha: float = 0.4   #: headway gain [1/s]
    beta: float = 0.5    #: speed gain [1/s]
    sigma: float = 0.6   #: delay [s]
    gamma: float = 0.0   #: acceleration feedback on the vehicle ahead [s]
    policy: RangePolicy = field(default=AV_POLICY)  #: V with the linear F by default

    n_ahead = 1
    n_connected = 0
    ACCEL_FEEDBACK = True

    def __post_init__(self) -> None:
        _check_av("ACC", self.alpha, self.sigma)
        check_limit("ACC", "beta", self.beta)
        check_limit("ACC", "gamma", self.gamma)

    def accel(self, h, v, v_ahead: Sequence = (), v_behind: Sequence = (), a_ahead: Sequence = ()):
        """u_0 = alpha (V(h_0) - v_0) + beta (W(v_1) - v_0) + gamma a_1 [m/s^2], eq. (ACC) (gamma = 0 there)."""
        need("ACC", "ahead", v_ahead, 1)
        v = np.asarray(v, dtype=float)
        u = self.alpha * (self.policy(h) - v) + speed_feedback(v, v_ahead, (self.beta,), self.policy.v_max)
        return u if np.ndim(self.gamma) == 0 and self.gamma == 0.0 else u + accel_feedback("ACC", self.gamma, a_ahead)



@register("ccc", roles=("AV", "CAV"), equation="CCC")
@dataclass(frozen=True)
class CCC(AutomatedLaw):
    """Connected cruise control, eq. (CCC): gains beta_1..beta_M on the speeds of M vehicles ahead."""

    alpha: float = 0.4
    betas: tuple[float, ...] = (0.5,)  #: beta_1..beta_M, nearest vehicle first [1/s]
    sigma: float = 0.6
    gamma: float = 0.0                 #: acceleration feedback on the nearest vehicle ahead [s]
    policy: RangePolicy = field(default=AV_POLICY)

    n_connected = 0
    ACCEL_FEEDBACK = True

    def __post_init__(self) -> None:
        _check_av("CCC", self.alpha, self.sigma)
        check_limit("CCC", "gamma", self.gamma)
        object.__setattr__(self, "betas", tuple(self.betas))
        check_gains("CCC", "betas", self.betas)
        if not self.betas:
            raise ValueError("CCC.betas = []: must name at least one vehicle ahead")

    @property
    def n_ahead(self) -> int:
        return len(self.betas)

    def accel(self, h, v, v_ahead: Sequence = (), v_behind: Sequence = (), a_ahead: Sequence = ()):
        """u_0 = alpha (V(h_0) - v_0) + sum_m beta_m (W(v_m) - v_0) + gamma a_1 [m/s^2], eq. (CCC) (gamma = 0
        there)."""
        need("CCC", "ahead", v_ahead, self.n_ahead)
        v = np.asarray(v, dtype=float)
        u = self.alpha * (self.policy(h) - v) + speed_feedback(v, v_ahead, self.betas, self.policy.v_max)
        return u if np.ndim(self.gamma) == 0 and self.gamma == 0.0 else u + accel_feedback("CCC", self.gamma, a_ahead)

