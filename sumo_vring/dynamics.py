"""Vehicle dynamics of eq. (dyn), shared by every engine: delay lines, saturation, ballistic update.

s_n' = v_n,  v_n' = sat(u_n(t - tau_n)),  sat(u) = min(max(-a_min, u), a_max).

Time is discrete with step dt; the acceleration applied over [t_k, t_k + dt) is constant (SUMO's ballistic
update), so v_{k+1} = v_k + a_k dt and s_{k+1} = s_k + dt (v_k + v_{k+1}) / 2 exactly. A speed cannot turn
negative: a vehicle that would reverse within a step stops at v = 0 (the realised acceleration is then
-v_k / dt, and that is what the energy and the trajectory record).

Delays: tau_n = (d_n + f_n) dt with integer d_n >= 1 and fraction 0 <= f_n < 1. A whole number of steps
(f_n = 0) is exact; otherwise the delayed command is interpolated linearly between the two neighbouring
samples, u(t_k - tau) = (1 - f) u_{k-d} + f u_{k-d-1}. A delay shorter than one step is rejected.
"""

from __future__ import annotations

import numpy as np

#: relative tolerance under which tau / dt counts as a whole number of steps
_WHOLE_STEP_RTOL = 1e-9


def saturate(u, a_min, a_max):
    """sat(u) = min(max(-a_min, u), a_max) [m/s^2]."""
    return np.minimum(np.maximum(-np.asarray(a_min), u), a_max)


def split_delay(tau, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Whole steps d >= 1 and fraction f in [0, 1) with tau = (d + f) dt; ValueError below one step."""
    ratio = np.asarray(tau, dtype=float) / dt
    nearest = np.rint(ratio)
    whole = np.abs(ratio - nearest) <= _WHOLE_STEP_RTOL * np.maximum(1.0, ratio)
    ratio = np.where(whole, nearest, ratio)
    if np.any(ratio < 1.0):
        raise ValueError(f"delay {np.min(tau):g} s is shorter than one step ({dt:g} s): must be >= step")
    d = np.floor(ratio).astype(int)
    return d, ratio - d


class DelayLine:
    """Per-vehicle delay line of commanded accelerations (history = 0: equilibrium on [-tau_n, 0]).

    Works on arrays of shape ``batch + (n_vehicles,)``; ``push(u_k)`` stores the command of step k and
    ``delayed()`` returns u_n(t_k - tau_n) for the step just pushed.
    """

    def __init__(self, tau, dt: float, shape: tuple[int, ...]):
        self.d, self.f = split_delay(tau, dt)
        self.size = int(self.d.max()) + 2
        self.buffer = np.zeros((self.size,) + tuple(shape))
        self.k = -1
        self.columns = np.arange(self.d.size)

    def push(self, u) -> None:
        self.k += 1
        self.buffer[self.k % self.size] = u

    def delayed(self) -> np.ndarray:
        i0 = (self.k - self.d) % self.size
        i1 = (self.k - self.d - 1) % self.size
        u0 = self.buffer[i0, ..., self.columns] if self.buffer.ndim > 2 else self.buffer[i0, self.columns]
        u1 = self.buffer[i1, ..., self.columns] if self.buffer.ndim > 2 else self.buffer[i1, self.columns]
        if self.buffer.ndim > 2:  # fancy indexing moved the vehicle axis first
            u0, u1 = np.moveaxis(u0, 0, -1), np.moveaxis(u1, 0, -1)
        return np.where(self.f == 0.0, u0, (1.0 - self.f) * u0 + self.f * u1)


def ballistic_step(s, v, a, dt: float):
    """One step of eq. (dyn) with constant acceleration; returns (s_next, v_next, a_realised)."""
    v_free = v + a * dt
    stops = v_free < 0.0
    v_next = np.where(stops, 0.0, v_free)
    a_real = np.where(stops, -v / dt, a)
    return s + 0.5 * dt * (v + v_next), v_next, a_real
