"""ACC with an integral term: the adaptive cruise control of Orosz & Molnar, *Dynamics and Control of Connected
Vehicles* (2025), Sec. 3.3 (their Matlab ``SimulationACC.m`` / ``StabilityChartChainACC.m``):

    u = alpha (V(h) - v) + beta (W(v_1) - v) + eta z,   z' = V(h) - v

z [m] integrates the range-policy error, so that a constant resistance (the road's a_r + c_r v^2, with
``resistance = true`` on the vehicle) leaves no steady headway error: at equilibrium eta z* = a_r + c_r v*^2
and h = h*(v*). u is delayed by sigma with the rest (eq. dyn); z is the law's state (a
:class:`controllers.base.StatefulLaw`, integrated by explicit Euler over each step, z = 0 at t = 0).

Linearised (:func:`sumo_vring.analysis.linearise.linearise`, ``LINEAR_STATE``): c_int = eta, z~' = kappa h~ - v~,
so with the drag derivative d = p'(v*) of the vehicle (2 c_r v*; the analysis' ``d``, not a field of the law)

    T(s) = (beta s^2 + alpha kappa s + eta kappa)
           / ((s^3 + d s^2) e^{s sigma} + (alpha + beta) s^2 + (alpha kappa + eta) s + eta kappa).

Defaults: the book's chart, eta = 0.1 1/s^2, with the Appendix table's alpha = 0.4, beta = 0.5 1/s, sigma = 0.6 s
and the linear range policy (kappa = 0.6 1/s).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from controllers.base import AutomatedLaw, need, speed_feedback
from controllers.policies import AV_POLICY, RangePolicy
from controllers.registry import register
from controllers.validate import GAIN_MAX, LIMITS, check_range


def _check(name: str, value, like: str) -> None:
    b = LIMITS[like]
    check_range("ACCIntegral", name, value, b.lo, b.hi, lo_open=b.lo_open, unit=b.unit)


@register("acc_integral", roles=("AV", "CAV"), equation="ACC with an integral term (Orosz & Molnar 2025, Sec. 3.3)")
@dataclass(frozen=True)
class ACCIntegral(AutomatedLaw):
    """ACC with an integral term (see the module docstring)."""

    alpha: float = 0.4   #: headway gain [1/s]
    beta: float = 0.5    #: speed gain [1/s]
    eta: float = 0.1     #: integral gain on the range-policy error [1/s^2]
    sigma: float = 0.6   #: delay [s]
    policy: RangePolicy = field(default=AV_POLICY)

    n_ahead = 1
    n_connected = 0
    LINEAR_STATE = True  #: one integral state z (the linearisation reads it, see the module docstring)

    def __post_init__(self) -> None:
        _check("alpha", self.alpha, "ACC.alpha")
        _check("beta", self.beta, "ACC.beta")
        _check("sigma", self.sigma, "ACC.sigma")
        check_range("ACCIntegral", "eta", self.eta, 0.0, GAIN_MAX, unit="1/s^2")

    def init_state(self, h, v, v_ahead: Sequence, dt: float) -> np.ndarray:
        """z = 0 at t = 0 (the range-policy error has not been integrated yet) [m]."""
        return np.zeros(np.shape(np.asarray(v, dtype=float)) + (1,))

    def accel(self, h, v, v_ahead: Sequence = (), v_behind: Sequence = (), state=None):
        """u_0 = alpha (V(h_0) - v_0) + beta (W(v_1) - v_0) + eta z [m/s^2]; ``state`` None: z = 0."""
        need("ACCIntegral", "ahead", v_ahead, 1)
        v = np.asarray(v, dtype=float)
        u = self.alpha * (self.policy(h) - v) + speed_feedback(v, v_ahead, (self.beta,), self.policy.v_max)
        return u if state is None else u + self.eta * np.asarray(state)[..., 0]

    def update(self, state: np.ndarray, h, v, v_ahead: Sequence, u, dt: float) -> np.ndarray:
        """z(t + dt) = z(t) + (V(h) - v) dt, in place."""
        state[..., 0] += (self.policy(h) - np.asarray(v, dtype=float)) * dt
        return state
