"""Traffic control with feedback from connected vehicles behind: TC, ATC, CTC (paper Sec. 2.3, Example 3).

* :class:`TC`  eq. (TC_multi):  u = beta (v_ref - v) + sum_n beta_n (W(v_n) - v)
* :class:`ATC` eq. (ATC):       u = alpha (V(h) - v) + beta (W(v_1) - v) + beta_B (W(v_-N) - v) + gamma a_1;
  with a list ``beta_b`` eq. (ATC_multi): ... + sum_n beta_n (W(v_n) - v); ``gamma`` [s] is the acceleration
  feedback on the vehicle ahead (0 in the paper, the default), as for ACC
* :class:`CTC` eq. (CTC_multi): u = alpha (V(h) - v) + sum_m beta_m (W(v_m) - v) + sum_n beta_n (W(v_n) - v)

Eq. (ATC) writes V(s_1 - s_0); as in eq. (ACC) the headway h_0 = s_1 - s_0 - l_0 is used.
Which vehicles behind are connected is the scenario's business; the law only sees their speeds, in the
order of its gain vector. Defaults are the Appendix table (beta_B = 0.2 1/s).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Sequence

import numpy as np

from controllers.validate import check_gains, check_limit
from controllers.base import AutomatedLaw, accel_feedback, need, speed_feedback
from controllers.cruise import CC, Reference, _check_av
from controllers.policies import AV_POLICY, RangePolicy
from controllers.registry import register


@register("tc", roles=("CAV",), fallback="cc", equation="TC_multi")
@dataclass(frozen=True)
class TC(AutomatedLaw):
    """Traffic control, eq. (TC_multi): CC plus speed feedback from connected vehicles behind."""

    beta: float = 0.5
    betas_behind: tuple[float, ...] = (0.2,)  #: beta_{-1..-N} in the order of the connected vehicles [1/s]
    sigma: float = 0.6
    reference: Reference = "ahead"
    v_ref: float = 20.0
    policy: RangePolicy = field(default=AV_POLICY)

    def __post_init__(self) -> None:
        object.__setattr__(self, "betas_behind", tuple(self.betas_behind))
        check_gains("TC", "betas_behind", self.betas_behind)
        self._cc  # validates beta, sigma, reference, v_ref

    @property
    def _cc(self) -> CC:
        return CC(beta=self.beta, sigma=self.sigma, reference=self.reference, v_ref=self.v_ref,
                  policy=self.policy)

    @property
    def n_ahead(self) -> int:
        return self._cc.n_ahead

    def mask_behind(self, live: tuple[bool, ...]) -> "TC":
        """TC with the gains of the connected vehicles that are not live at 0 (none live: exactly CC)."""
        return replace(self, betas_behind=tuple(g if ok else 0.0 for g, ok in zip(self.betas_behind, live)))

    @property
    def n_connected(self) -> int:
        return len(self.betas_behind)

    def accel(self, h, v, v_ahead: Sequence = (), v_behind: Sequence = ()):
        """u_0 = beta (v_ref - v_0) + sum_n beta_n (W(v_n) - v_0) [m/s^2], eq. (TC_multi)."""
        need("TC", "behind", v_behind, self.n_connected)
        return (self._cc.accel(h, v, v_ahead)
                + speed_feedback(v, v_behind, self.betas_behind, self.policy.v_max))



@register("atc", roles=("CAV",), fallback="acc", equation="ATC, ATC_multi")
@dataclass(frozen=True)
class ATC(AutomatedLaw):
    """Adaptive traffic control, eq. (ATC) with one connected vehicle behind, eq. (ATC_multi) with several.

    ``beta_b`` is beta_B = beta_{-N} (a number: one connected vehicle) or the gains beta_{-1..-N} of several
    connected vehicles in the order the scenario names them (a list); eq. (ATC_multi) is eq. (CTC_multi)
    with a single gain ahead.
    """

    alpha: float = 0.4
    beta: float = 0.5
    beta_b: float | tuple[float, ...] = 0.2  #: beta_B, or beta_{-1..-N} for several connected vehicles [1/s]
    sigma: float = 0.6
    gamma: float = 0.0                       #: acceleration feedback on the vehicle ahead [s]
    policy: RangePolicy = field(default=AV_POLICY)

    n_ahead = 1
    ACCEL_FEEDBACK = True

    def __post_init__(self) -> None:
        _check_av("ATC", self.alpha, self.sigma)
        check_limit("ATC", "beta", self.beta)
        check_limit("ATC", "gamma", self.gamma)
        if isinstance(self.beta_b, (list, tuple)):
            object.__setattr__(self, "beta_b", tuple(self.beta_b))
            check_gains("ATC", "beta_b", self.beta_b)
            if not self.beta_b:
                raise ValueError("ATC.beta_b = []: must name at least one connected vehicle behind")
        else:
            check_limit("ATC", "beta_b", self.beta_b)

    @property
    def gains_behind(self) -> tuple[float, ...]:
        """beta_{-1..-N} as a tuple (one entry for the single-gain eq. ATC) [1/s]."""
        return self.beta_b if isinstance(self.beta_b, tuple) else (self.beta_b,)

    def mask_behind(self, live: tuple[bool, ...]) -> "ATC":
        """ATC with the gains of the connected vehicles that are not live at 0 (none live: exactly ACC)."""
        if isinstance(self.beta_b, tuple):
            return replace(self, beta_b=tuple(g if ok else 0.0 for g, ok in zip(self.beta_b, live)))
        return replace(self, beta_b=self.beta_b if live[0] else 0.0)

    @property
    def n_connected(self) -> int:
        return len(self.gains_behind)

    def accel(self, h, v, v_ahead: Sequence = (), v_behind: Sequence = (), a_ahead: Sequence = ()):
        """u_0 = alpha (V(h_0) - v_0) + beta (W(v_1) - v_0) + sum_n beta_n (W(v_n) - v_0) + gamma a_1 [m/s^2],
        eq. (ATC_multi) (gamma = 0 there)."""
        need("ATC", "ahead", v_ahead, 1)
        need("ATC", "behind", v_behind, self.n_connected)
        v = np.asarray(v, dtype=float)
        u = (self.alpha * (self.policy(h) - v)
             + speed_feedback(v, (v_ahead[0],) + tuple(v_behind), (self.beta,) + self.gains_behind,
                              self.policy.v_max))
        return u if np.ndim(self.gamma) == 0 and self.gamma == 0.0 else u + accel_feedback("ATC", self.gamma, a_ahead)



@register("ctc", roles=("CAV",), fallback="ccc", equation="CTC_multi")
@dataclass(frozen=True)
class CTC(AutomatedLaw):
    """Connected traffic control, eq. (CTC_multi); also eq. (ATC_multi) with a single gain ahead."""

    alpha: float = 0.4
    betas: tuple[float, ...] = (0.5,)         #: beta_1..beta_M on vehicles ahead [1/s]
    betas_behind: tuple[float, ...] = (0.2,)  #: beta_{-1..-N} on connected vehicles behind [1/s]
    sigma: float = 0.6
    policy: RangePolicy = field(default=AV_POLICY)

    def __post_init__(self) -> None:
        _check_av("CTC", self.alpha, self.sigma)
        object.__setattr__(self, "betas", tuple(self.betas))
        object.__setattr__(self, "betas_behind", tuple(self.betas_behind))
        check_gains("CTC", "betas", self.betas)
        check_gains("CTC", "betas_behind", self.betas_behind)
        if not self.betas:
            raise ValueError("CTC.betas = []: must name at least one vehicle ahead")

    @property
    def n_ahead(self) -> int:
        return len(self.betas)

    def mask_behind(self, live: tuple[bool, ...]) -> "CTC":
        """CTC with the gains of the connected vehicles that are not live at 0 (none live: exactly CCC)."""
        return replace(self, betas_behind=tuple(g if ok else 0.0 for g, ok in zip(self.betas_behind, live)))

    @property
    def n_connected(self) -> int:
        return len(self.betas_behind)

    def accel(self, h, v, v_ahead: Sequence = (), v_behind: Sequence = ()):
        """eq. (CTC_multi) [m/s^2]."""
        need("CTC", "ahead", v_ahead, self.n_ahead)
        need("CTC", "behind", v_behind, self.n_connected)
        v = np.asarray(v, dtype=float)
        return (self.alpha * (self.policy(h) - v)
                + speed_feedback(v, tuple(v_ahead) + tuple(v_behind), self.betas + self.betas_behind,
                                 self.policy.v_max))

