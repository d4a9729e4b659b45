"""PI with saturation: the second wave-dampening controller of the ring-road field experiment (Stern et
al., "Dissipation of stop-and-go waves via control of autonomous vehicles: Field experiments", Transportation
Research Part C 89 (2018), Sec. 3.2). A law with memory (:class:`controllers.base.StatefulLaw`).

At step t_j, with gap h (our headway), own speed v and the speed of the vehicle ahead v_1:

    U_j        = mean of the own speed over the last ``window`` seconds        (the integral part)
    v_target_j = U_j + v_catch min(max((h - g_l) / (g_u - g_l), 0), 1)
    Δx_s       = max(2 (v_1 - v), dx_min)
    alpha_j    = min(max((h - Δx_s) / gamma, 0), 1),   beta_j = 1 - alpha_j / 2
    v_cmd_j    = beta_j (alpha_j v_target_j + (1 - alpha_j) v_1) + (1 - beta_j) v_cmd_{j-1}

and the cruise control tracks the command, u = k_v (v_cmd_j - v), behind the actuator delay sigma (eq. dyn).
The state is (v_cmd_{j-1}, the speed history); it starts in equilibrium (history = v*, v_cmd = v*). U_j
averages the ``window`` seconds of samples before t_j. Equilibrium: U = v_1 = v, so v_cmd = v needs
alpha (v_target - v) = 0, i.e. h <= g_l; the scenario places the vehicle at h* = g_l. The linearisation
holds the state at that equilibrium (U = v_cmd = v*).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from controllers.base import AutomatedLaw, need
from controllers.policies import AV_POLICY, RangePolicy
from controllers.registry import register
from controllers.validate import check_range

#: layout of the state's last axis: [v_cmd_{j-1}, running sum of the history, write index, history...]
_CMD, _SUM, _POS, _HIST = 0, 1, 2, 3


@register("pi_saturation", roles=("AV", "CAV"), equation="PI with saturation (Stern et al. 2018)")
@dataclass(frozen=True)
class PISaturation(AutomatedLaw):
    """PI with saturation (see the module docstring)."""

    window: float = 38.0    #: averaging window of the own speed, U [s]
    v_catch: float = 1.0    #: catch-up speed added at large gaps [m/s]
    g_l: float = 7.0        #: gap below which no catch-up speed is added [m]
    g_u: float = 30.0       #: gap from which the full catch-up speed is added [m]
    gamma: float = 2.0      #: width of the blend from following v_1 to tracking v_target [m]
    dx_min: float = 4.0     #: safety gap at zero relative speed [m]
    k_v: float = 2.0        #: velocity-tracking gain of the cruise control [1/s]
    sigma: float = 0.6      #: actuator delay [s]
    policy: RangePolicy = field(default=AV_POLICY)  #: only v_max (for the road and speed checks) is used

    n_ahead = 1
    n_connected = 0
    POLICY_KEYS = ("v_max",)

    def __post_init__(self) -> None:
        check_range("PISaturation", "window", self.window, 0.0, 600.0, lo_open=True, unit="s")
        check_range("PISaturation", "v_catch", self.v_catch, 0.0, 10.0, unit="m/s")
        check_range("PISaturation", "g_l", self.g_l, 0.0, 500.0, unit="m")
        check_range("PISaturation", "g_u", self.g_u, self.g_l, 500.0, lo_open=True, unit="m")
        check_range("PISaturation", "gamma", self.gamma, 0.0, 100.0, lo_open=True, unit="m")
        check_range("PISaturation", "dx_min", self.dx_min, 0.0, 100.0, unit="m")
        check_range("PISaturation", "k_v", self.k_v, 0.0, 10.0, lo_open=True, unit="1/s")
        check_range("PISaturation", "sigma", self.sigma, 0.0, 5.0, lo_open=True, unit="s")

    # ------------------------------------------------------------------------------------------------------
    def init_state(self, h, v, v_ahead: Sequence, dt: float) -> np.ndarray:
        """Equilibrium history: every sample of the window and the last command equal the speed v."""
        v = np.asarray(v, dtype=float)
        m = max(1, int(round(self.window / dt)))
        state = np.empty(v.shape + (_HIST + m,))
        state[..., _CMD] = v
        state[..., _HIST:] = v[..., None]
        state[..., _SUM] = m * v
        state[..., _POS] = 0.0
        return state

    def command(self, h, v, v1, state=None):
        """v_cmd_j [m/s] (the state holds v_cmd_{j-1} and the history; None: the equilibrium, U = v_cmd = v)."""
        h, v, v1 = (np.asarray(x, dtype=float) for x in (h, v, v1))
        if state is None:
            U = previous = v
        else:
            U = state[..., _SUM] / (state.shape[-1] - _HIST)
            previous = state[..., _CMD]
        target = U + self.v_catch * np.clip((h - self.g_l) / (self.g_u - self.g_l), 0.0, 1.0)
        alpha = np.clip((h - np.maximum(2.0 * (v1 - v), self.dx_min)) / self.gamma, 0.0, 1.0)
        beta = 1.0 - 0.5 * alpha
        return beta * (alpha * target + (1.0 - alpha) * v1) + (1.0 - beta) * previous

    def accel(self, h, v, v_ahead: Sequence = (), v_behind: Sequence = (), state=None):
        """u = k_v (v_cmd_j - v) [m/s^2]."""
        need("PISaturation", "ahead", v_ahead, 1)
        return self.k_v * (self.command(h, v, v_ahead[0], state) - np.asarray(v, dtype=float))

    def update(self, state: np.ndarray, h, v, v_ahead: Sequence, u, dt: float) -> np.ndarray:
        """The state after step j, updated in place: v_cmd_j, and v(t_j) in place of the oldest sample."""
        v = np.asarray(v, dtype=float)
        state[..., _CMD] = self.command(h, v, v_ahead[0], state)
        m = state.shape[-1] - _HIST
        pos = int(state.reshape(-1, state.shape[-1])[0, _POS])
        state[..., _SUM] += v - state[..., _HIST + pos]
        state[..., _HIST + pos] = v
        pos = (pos + 1) % m
        state[..., _POS] = pos
        if pos == 0:   # once per window: the exact sum, so rounding never accumulates
            state[..., _SUM] = state[..., _HIST:].sum(axis=-1)
        return state

    def equilibrium_headway(self, v):
        """h* = g_l: with U = v_1 = v the command equals v for every h <= g_l [m]."""
        v = np.asarray(v, dtype=float)
        return np.where(v <= self.policy.v_max, self.g_l, np.inf)
