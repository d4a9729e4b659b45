"""The common shape of every longitudinal law.

Every law is a frozen dataclass with

* ``delay``: its response delay tau_n [s] (eq. dyn: v_n' = sat(u_n(t - tau_n))),
* ``n_ahead``: how many vehicles ahead it reads (1 for OVM/ACC/ATC, M for CCC/CTC, 0 for a lone CC),
* ``n_connected``: how many connected vehicles behind it reads (0 for vehicle control, N-terms for TC/ATC/CTC),
* ``accel(h, v, v_ahead, v_behind)``: the commanded acceleration u_n [m/s^2] from the headway h [m] to the
  vehicle immediately ahead, the own speed v [m/s], the speeds of the vehicles ahead (nearest first) and the
  speeds of the connected vehicles behind, all scalars or numpy arrays of one shape;
* ``equilibrium_headway(v)``: the headway h* at which the law holds speed v with every neighbour at v.

Laws with acceleration feedback (ACC, CCC, ATC: ``gamma`` [s]) also take ``a_ahead``, the accelerations of
the vehicles ahead (nearest first) [m/s^2]; a law whose ``gamma`` is 0 reads none (``ACCEL_FEEDBACK``).

The same call serves the SUMO loop (one array over all vehicles of one law), the batch engine
(arrays [runs]) and the linearisation (finite differences at the equilibrium).
"""

from __future__ import annotations

from typing import Protocol, Sequence, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from controllers.policies import speed_policy


@runtime_checkable
class Law(Protocol):
    """Structural type of a longitudinal law (see the module docstring)."""

    @property
    def delay(self) -> float: ...

    @property
    def n_ahead(self) -> int: ...

    @property
    def n_connected(self) -> int: ...

    def accel(self, h: ArrayLike, v: ArrayLike, v_ahead: Sequence[ArrayLike] = (),
              v_behind: Sequence[ArrayLike] = ()) -> np.ndarray: ...

    def equilibrium_headway(self, v: ArrayLike) -> np.ndarray: ...


@runtime_checkable
class StatefulLaw(Law, Protocol):
    """A law with memory (e.g. a PI controller's speed history). The engines carry its state, one array
    ``batch + (k,) + state_shape`` per group of k vehicles sharing the law object:

    * ``init_state(h, v, v_ahead, dt)``: the state at t = 0 from the initial snapshot (equilibrium), for
      steps of dt [s];
    * ``accel(h, v, v_ahead, v_behind, state=state)``: u from the snapshot and the state at t_k;
    * ``update(state, h, v, v_ahead, u, dt)``: the state at t_{k+1}, after the command u(t_k) (it may
      update ``state`` in place and return it).

    The linearisation (:mod:`sumo_vring.analysis.linearise`) holds the state at its equilibrium value.
    """

    def init_state(self, h: ArrayLike, v: ArrayLike, v_ahead: Sequence[ArrayLike], dt: float) -> np.ndarray: ...

    def update(self, state: np.ndarray, h: ArrayLike, v: ArrayLike, v_ahead: Sequence[ArrayLike],
               u: ArrayLike, dt: float) -> np.ndarray: ...


class AutomatedLaw:
    """Mixin of the automated laws (CC, ACC, CCC, TC, ATC, CTC): their delay is ``sigma`` and their
    equilibrium headway is h*(v) of their range policy V (CC and TC hold any headway; the scenario spaces
    them at that h*(v) too)."""

    @property
    def delay(self) -> float:
        return self.sigma

    def equilibrium_headway(self, v):
        return self.policy.headway(v)


def speed_feedback(v, speeds: Sequence[ArrayLike], gains: Sequence[float], v_max: float):
    """sum_m gains[m] (W(speeds[m]) - v): the speed-feedback sums of eqs. (CCC), (TC_multi), (CTC_multi)."""
    v = np.asarray(v, dtype=float)
    total = np.zeros(np.broadcast(v, *speeds).shape) if speeds else np.zeros_like(v)
    for g, vm in zip(gains, speeds, strict=True):
        if not (np.ndim(g) == 0 and g == 0.0):  # a zero gain reads nothing (arrays: one gain per run)
            total = total + g * (speed_policy(np.asarray(vm, dtype=float), v_max) - v)
    return total


def reads_accel_ahead(law) -> bool:
    """Whether ``law`` feeds back the acceleration ahead: a law with ``ACCEL_FEEDBACK`` (ACC, CCC, ATC) whose
    ``gamma`` is not 0 (for a batch, in any run); the engines then pass it ``a_ahead``."""
    return bool(getattr(law, "ACCEL_FEEDBACK", False) and np.any(np.asarray(law.gamma) != 0.0))


def accel_feedback(law_name: str, gamma, a_ahead: Sequence[ArrayLike]):
    """gamma a_1: the acceleration feedback of eqs. (ACC), (CCC), (ATC) extended as in CCC with acceleration
    feedback (u += gamma a_1, a_1 the acceleration of the vehicle ahead [m/s^2], gamma [s]); 0 when gamma = 0,
    which then reads nothing (a_ahead may be empty)."""
    if np.ndim(gamma) == 0 and gamma == 0.0:
        return 0.0
    if len(a_ahead) < 1:
        raise ValueError(f"{law_name}.accel: gamma = {gamma!r} needs the acceleration of the vehicle ahead "
                         f"(a_ahead), got none")
    return gamma * np.asarray(a_ahead[0], dtype=float)


def need(law_name: str, what: str, got: Sequence, n: int) -> None:
    """Guard: the law needs ``n`` entries of ``what``."""
    if len(got) != n:
        raise ValueError(f"{law_name}.accel: needs {n} {what} speed(s), got {len(got)}")
