"""Vehicle dynamics of eq. (dyn), shared by every engine: delay lines, saturation, ballistic update.

s_n' = v_n,  v_n' = sat(u_n(t - tau_n)),  sat(u) = min(max(-a_min, u), a_max).

Time is discrete with step dt; the acceleration applied over [t_k, t_k + dt) is constant (SUMO's ballistic
update), so v_{k+1} = v_k + a_k dt and s_{k+1} = s_k + dt (v_k + v_{k+1}) / 2 exactly. A speed cannot turn
negative: a vehicle that would reverse within a step stops at v = 0 (the realised acceleration is then
-v_k / dt, and that is what the energy and the trajectory record).

Closer to real cars (both off by default, the paper's model): a power limit P_n [W/kg] caps the realised
acceleration at P_n / v (``[-a_min, min(a_max, P_n / v)]``), and road resistance makes
v' = sat(u(t - tau)) - a_r - c_r v^2 with the ``[energy]`` coefficients (:class:`VehicleDynamics`).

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
    ``delayed()`` returns u_n(t_k - tau_n) for the step just pushed. Since every delay is at least one step,
    u_n(t_k - tau_n) is known before u_k: :meth:`upcoming` returns it for the step about to be pushed. The
    history on [-tau, 0) (the slots before the first push) is 0 unless :meth:`hold` or :meth:`set_history`
    fills it.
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

    def hold(self, u, columns: np.ndarray) -> None:
        """History u(t) = u for t < 0 in the vehicles (last axis) where ``columns`` is True; before any push."""
        if self.k >= 0:
            raise RuntimeError("DelayLine.hold: the history is set before the first push")
        self.buffer[:] = np.where(columns, u, self.buffer)

    def set_history(self, column: int, values_at) -> None:
        """History u(t_j) = values_at(j) of one vehicle for the steps j = -1, -2, .. the line can reach."""
        if self.k >= 0:
            raise RuntimeError("DelayLine.set_history: the history is set before the first push")
        for j in range(-self.size, 0):
            self.buffer[j % self.size, ..., column] = values_at(j)

    def upcoming(self, columns: np.ndarray | None = None) -> np.ndarray:
        """u_n(t_k - tau_n) for the step k that will be pushed next (every d_n >= 1); of the vehicles (last axis)
        ``columns`` only, when given (a 1-D line)."""
        return self._at(self.k + 1, columns)

    def delayed(self) -> np.ndarray:
        return self._at(self.k)

    def _at(self, k: int, columns: np.ndarray | None = None) -> np.ndarray:
        if columns is not None and (self.d.ndim > 1 or self.buffer.ndim > 2):
            return self._at(k)[..., columns]
        if self.d.ndim > 1:   # a delay per run and vehicle [runs, n] (a fit's finite differences in tau)
            if not hasattr(self, "_flat"):
                self._flat = np.arange(self.d.size).reshape(self.d.shape)
            flat = self.buffer.reshape(-1)
            u0 = flat[((k - self.d) % self.size) * self.d.size + self._flat]
            u1 = flat[((k - self.d - 1) % self.size) * self.d.size + self._flat]
            return (1.0 - self.f) * u0 + self.f * u1
        if columns is not None:
            d, f = self.d[columns], self.f[columns]
            u0 = self.buffer[(k - d) % self.size, columns]
            u1 = self.buffer[(k - d - 1) % self.size, columns]
            return np.where(f == 0.0, u0, (1.0 - f) * u0 + f * u1)
        i0 = (k - self.d) % self.size
        i1 = (k - self.d - 1) % self.size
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


class VehicleDynamics:
    """What turns sat(u(t - tau)) into the realised acceleration of each vehicle, beyond eq. (dyn).

    ``power_limit`` [W/kg] (inf: none), ``drag_a`` [m/s^2] and ``drag_c`` [1/m] (a_r and c_r where the
    vehicle has ``resistance``, else 0) are arrays broadcasting against ``batch + (n,)``; None when no
    vehicle uses them. :meth:`apply` is then

        a = min(sat(u), P / v) - a_r - c_r v^2      (P / v = inf at v = 0)
    """

    def __init__(self, power_limit: np.ndarray | None, drag_a: np.ndarray | None, drag_c: np.ndarray | None):
        self.power_limit, self.drag_a, self.drag_c = power_limit, drag_a, drag_c

    @property
    def active(self) -> bool:
        return self.power_limit is not None or self.drag_a is not None

    @classmethod
    def of(cls, rows, energies) -> "VehicleDynamics":
        """From ``rows[r][j]``, the VehicleSpec of vehicle j in run r, and each run's EnergyModel: arrays
        [runs, n] (squeeze the run axis for one run)."""
        p = np.array([[np.inf if x.body.power_limit is None else x.body.power_limit for x in row] for row in rows])
        flag = np.array([[x.body.resistance for x in row] for row in rows], dtype=bool)
        a_r = np.array([e.a_r for e in energies])[:, None]
        c_r = np.array([e.c_r for e in energies])[:, None]
        has_p, has_r = bool(np.isfinite(p).any()), bool(flag.any())
        return cls(p if has_p else None, np.where(flag, a_r, 0.0) if has_r else None,
                   np.where(flag, c_r, 0.0) if has_r else None)

    def squeeze(self) -> "VehicleDynamics":
        """The arrays of a single run, [n]."""
        sq = lambda x: None if x is None else x[0]
        return VehicleDynamics(sq(self.power_limit), sq(self.drag_a), sq(self.drag_c))

    def apply(self, a_sat: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The acceleration over the step from the saturated command and the speed (see the class)."""
        a = a_sat
        if self.power_limit is not None:
            with np.errstate(divide="ignore"):
                cap = np.where(v > 0.0, self.power_limit / np.where(v > 0.0, v, 1.0), np.inf)
            a = np.minimum(a, cap)
        if self.drag_a is not None:
            a = a - (self.drag_a + self.drag_c * v * v)
        return a
