"""Linear coefficients of a law at the uniform-flow equilibrium (paper eqs. HV_linear, ACC_linear, ATC_linear).

For a law u = f(h, v, v_ahead, v_behind) the linearisation about h = h*(v*), every speed = v*, is

    u~ = c_h h~ + c_v v~ + sum_m c_ahead[m] v~_m + sum_n c_behind[n] v~_n + c_accel a~_1

with partial derivatives taken by central differences of ``law.accel`` itself, so any law (OVM, ACC, ATC,
a future IDM ...) gets its transfer functions without new algebra. ``c_accel`` = du/da_1 [s] is the
acceleration feedback on the (realised) acceleration a_1 = v_1' of the vehicle ahead (``gamma`` of ACC, CCC,
ATC; a law with ``ACCEL_FEEDBACK`` is called with ``a_ahead``); a law with one integral state z
(``LINEAR_STATE``, e.g. the book's ACC with an integral term) adds u~ += c_int z~, z~' = int_h h~ + int_v v~;
``drag`` (the vehicle's road resistance, set by the chain, not the law) v~' = -d v~ + ... . ``c_accel`` makes the delayed equation neutral:
v~_0'(t) = u~_0(t - tau) contains c_accel v~_1'(t - tau), see :mod:`sumo_vring.analysis.roots`. For OVM this gives eq. (HV_matrices):
c_h = alpha_H kappa_H, c_v = -(alpha_H + beta_H), c_ahead = (beta_H,).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sumo_vring.analysis.errors import AnalysisError

DIFF_STEP_H = 1e-4   #: central-difference step in the headway [m]
DIFF_STEP_V = 1e-4   #: central-difference step in the speeds [m/s]
DIFF_STEP_A = 1e-4   #: central-difference step in the acceleration of the vehicle ahead [m/s^2]


@dataclass(frozen=True)
class LinearLink:
    """Linearised response of one vehicle; v~_n' = u~_n(t - delay)."""

    c_h: float                          #: du/dh [1/s^2]
    c_v: float                          #: du/dv (own speed) [1/s]
    c_ahead: tuple[float, ...] = ()     #: du/dv_m, m = 1.. (nearest ahead first) [1/s]
    c_behind: tuple[float, ...] = ()    #: du/dv_n of the connected vehicles behind [1/s]
    delay: float = 0.0                  #: response delay [s]
    headway_term: bool = True           #: the law has a headway gain (False: CC, TC)
    c_accel: float = 0.0                #: du/da_1, the acceleration of the vehicle ahead [s] (gamma)
    c_int: float = 0.0                  #: du/dz of the law's integral state z [1/s^2] (eta), 0: none
    int_h: float = 0.0                  #: dz/dt per unit headway h~ [1/s] (kappa for z' = V(h) - v)
    int_v: float = 0.0                  #: dz/dt per unit own speed v~ [-] (-1 for z' = V(h) - v)
    drag: float = 0.0                   #: d [1/s], the vehicle's linearised resistance: v~' = -d v~ + u~(t - delay)

    @property
    def neutral(self) -> bool:
        """The link feeds back the acceleration ahead (c_accel != 0): a neutral delay term."""
        return bool(np.any(np.asarray(self.c_accel) != 0.0))

    @property
    def integral(self) -> bool:
        """The law feeds back an integral state z (c_int != 0): one more state, z' = int_h h~ + int_v v~."""
        return bool(np.any(np.asarray(self.c_int) != 0.0))

    @property
    def extended(self) -> bool:
        """An integral state or a drag term (beyond the paper's links: see :mod:`sumo_vring.analysis.transfer`)."""
        return self.integral or bool(np.any(np.asarray(self.drag) != 0.0))

    @property
    def uses_headway(self) -> bool:
        """False when c_h = 0 and no integral reads h: the chain then carries no headway state for it."""
        if not self.integral:
            return self.c_h != 0.0
        return np.logical_or(np.asarray(self.c_h) != 0.0, np.asarray(self.int_h) != 0.0)

    @property
    def neutral_headway(self) -> bool:
        """A law with a headway term but c_h = alpha kappa = 0 (and no integral of it): its headway is a
        marginal s = 0 mode (the s = 0 plant boundary, see :mod:`sumo_vring.analysis.params`)."""
        if not self.integral:
            return self.headway_term and self.c_h == 0.0
        return self.headway_term and np.logical_not(self.uses_headway)


def unchecked(law, **changes):
    """A copy of ``law`` with fields replaced and *without* its ``__post_init__`` checks: the simulation's
    bounds (controllers/validate.py) do not apply to a linearisation, so a value may be negative (a gain),
    0 (a delay) or an array (one value per chart pixel). Only for the linear analysis; never simulated."""
    import dataclasses
    names = {f.name for f in dataclasses.fields(law)}
    bad = [k for k in changes if k not in names]
    if bad:
        raise AnalysisError(f"{type(law).__name__} has no parameter {bad[0]!r}")
    obj = object.__new__(type(law))
    for name in names:
        object.__setattr__(obj, name, changes.get(name, getattr(law, name)))
    return obj


def linearise(law, v_star: float) -> LinearLink:
    """Central-difference partial derivatives of ``law.accel`` at h*(v*), all speeds v* [m/s].

    A stateful law (:class:`controllers.base.StatefulLaw`) is evaluated with ``state=None``, its equilibrium
    state. The law's parameters may be arrays (from :func:`unchecked`): the coefficients are then arrays.
    A law with acceleration feedback (``ACCEL_FEEDBACK``: ACC, CCC, ATC) is called with the accelerations
    ahead a_ahead = 0 (the equilibrium) and c_accel is du/da_1 by central differences as well; any other
    law is called without a_ahead and has c_accel = 0."""
    if not np.isfinite(v_star) or v_star <= 0.0:
        raise AnalysisError(f"v_star = {v_star!r}: must be a speed > 0 m/s")
    h0 = np.asarray(law.equilibrium_headway(v_star), dtype=float)
    na, nb = int(law.n_ahead), int(law.n_connected)
    ahead = [v_star] * na
    behind = [v_star] * nb
    feedback = bool(getattr(law, "ACCEL_FEEDBACK", False)) and na >= 1
    accels = [0.0] * na

    def u(h=h0, v=v_star, a=None, b=None, acc=None):
        va, vb = tuple(ahead if a is None else a), tuple(behind if b is None else b)
        if feedback:
            return np.asarray(law.accel(h, v, va, vb, a_ahead=tuple(accels if acc is None else acc)), dtype=float)
        return np.asarray(law.accel(h, v, va, vb), dtype=float)

    def d(f_plus, f_minus, step: float):
        return (f_plus - f_minus) / (2.0 * step)

    c_h = d(u(h=h0 + DIFF_STEP_H), u(h=h0 - DIFF_STEP_H), DIFF_STEP_H)
    c_v = d(u(v=v_star + DIFF_STEP_V), u(v=v_star - DIFF_STEP_V), DIFF_STEP_V)
    c_a, c_b = [], []
    for m in range(na):
        plus, minus = list(ahead), list(ahead)
        plus[m] += DIFF_STEP_V
        minus[m] -= DIFF_STEP_V
        c_a.append(d(u(a=plus), u(a=minus), DIFF_STEP_V))
    for n in range(nb):
        plus, minus = list(behind), list(behind)
        plus[n] += DIFF_STEP_V
        minus[n] -= DIFF_STEP_V
        c_b.append(d(u(b=plus), u(b=minus), DIFF_STEP_V))
    c_g = 0.0
    if feedback:
        plus, minus = list(accels), list(accels)
        plus[0] += DIFF_STEP_A
        minus[0] -= DIFF_STEP_A
        c_g = d(u(acc=plus), u(acc=minus), DIFF_STEP_A)

    def rnd(x):   # exact zeros (CC has no headway term) stay exact; scalars stay floats
        x = np.where(np.abs(x) < 1e-9, 0.0, x)
        return float(x) if x.ndim == 0 else x

    c_h = rnd(c_h)
    c_int = int_h = int_v = 0.0
    if getattr(law, "LINEAR_STATE", False):
        c_int, int_h, int_v = _integral(law, h0, v_star, ahead, behind, d, rnd)
    delay = np.asarray(law.delay, dtype=float)
    # a law without a headway gain alpha (CC, TC) has no headway term; IDM has none either but c_h != 0
    return LinearLink(c_h=c_h, c_v=rnd(c_v), c_ahead=tuple(map(rnd, c_a)), c_behind=tuple(map(rnd, c_b)),
                      delay=float(delay) if delay.ndim == 0 else delay,
                      headway_term=bool(np.any(np.asarray(c_h) != 0.0)) or hasattr(law, "alpha"),
                      c_accel=rnd(np.asarray(c_g, dtype=float)), c_int=c_int, int_h=int_h, int_v=int_v)


DIFF_STEP_Z = 1e-4   #: central-difference step in an integral state [its unit]


def _integral(law, h0, v_star, ahead, behind, d, rnd):
    """(c_int, int_h, int_v) of a law with one integral state (``LINEAR_STATE``: its state's last axis holds
    z, with update z += r(h, v) dt): c_int = du/dz at the equilibrium state, r's partial derivatives by
    central differences of one step of ``update`` with dt = 1 s (r is its rate)."""
    va, vb = tuple(ahead), tuple(behind)
    z0 = np.asarray(law.init_state(h0, v_star, va, 1.0), dtype=float)

    def u_at(z):
        return np.asarray(law.accel(h0, v_star, va, vb, state=z), dtype=float)

    c_int = d(u_at(z0 + DIFF_STEP_Z), u_at(z0 - DIFF_STEP_Z), DIFF_STEP_Z)

    def rate(h=h0, v=v_star):
        z = np.array(z0, copy=True)
        return (np.asarray(law.update(z, h, v, va, 0.0, 1.0), dtype=float) - z0)[..., 0]

    int_h = d(rate(h=h0 + DIFF_STEP_H), rate(h=h0 - DIFF_STEP_H), DIFF_STEP_H)
    int_v = d(rate(v=v_star + DIFF_STEP_V), rate(v=v_star - DIFF_STEP_V), DIFF_STEP_V)
    return rnd(np.asarray(c_int, float)), rnd(np.asarray(int_h, float)), rnd(np.asarray(int_v, float))
