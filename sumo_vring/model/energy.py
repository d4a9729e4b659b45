"""Energy consumption per unit mass, eqs. (energy_consumption), (resistance), (energy_ReLU).

w_n(t) = int_{t0}^{t} v_n g(v_n' + p(v_n)) dtheta,  p(v) = a_r + c_r v^2,  g(x) = max(0, x).

Over one step the realised acceleration a_k = sat(u_n(t_k - tau_n)) is constant and v is linear, so the
integral is taken by the trapezoid rule on the step's two ends with the same a_k.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from controllers.validate import check_limit


@dataclass(frozen=True)
class EnergyModel:
    """Resistance coefficients of eq. (resistance); defaults from the Appendix table."""

    a_r: float = 0.0981   #: constant (rolling) resistance [m/s^2]
    c_r: float = 0.0003   #: quadratic (air drag) resistance [1/m]

    def __post_init__(self) -> None:
        check_limit("energy", "a_r", self.a_r)
        check_limit("energy", "c_r", self.c_r)

    def power(self, v, a):
        """Power per unit mass v g(a + p(v)) [W/kg = m^2/s^3]."""
        v = np.asarray(v, dtype=float)
        return v * np.maximum(0.0, a + self.a_r + self.c_r * v * v)

    def step_energy(self, v0, v1, a, dt: float):
        """Trapezoid-rule energy over one step [J/kg] with constant acceleration ``a`` from v0 to v1."""
        return 0.5 * dt * (self.power(v0, a) + self.power(v1, a))
