"""A (possibly heterogeneous) chain or ring of linearised vehicles and its DDE (paper eqs. HV_linear..ATC_linear).

Vehicles are listed from the one directly behind the lead (index 0) to the tail (index n-1). Each vehicle
reads ``len(c_ahead)`` vehicles ahead (the lead counts as index -1 and is the input) and the connected
vehicles named by ``behind`` (one per gain c_behind; usually behind it, but a connected term may read a
vehicle ahead, e.g. the CAV ahead of issue 16 §2: in a straight chain any index other than its own, -1 the
lead). In a ring (eq. periodicBC_linear) vehicle 0 follows vehicle n-1.

State per vehicle, in headway coordinates: (h~_k, v~_k), with h~_k' = v~_ahead - v~_k and
v~_k'(t) = u~_k(t - tau_k) (- d_k v~_k with road resistance); a law with an integral state adds z~_k,
z~_k' = int_h h~_k + int_v v~_k, read by u~_k as c_int z~_k. A law with acceleration feedback (``c_accel`` = gamma) makes u~_k contain
gamma v~_{k-1}'(t): the DDE is neutral, x' = ... + sum_k E_k x'(t - tau_k) (:class:`DDE`). A vehicle whose law ignores the headway (c_h = 0: CC, TC) carries v~_k only;
otherwise its headway would be a neutral s = 0 mode that no speed transfer function sees.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from sumo_vring.analysis.errors import AnalysisError
from sumo_vring.analysis.linearise import LinearLink, linearise


@dataclass(frozen=True)
class LinearChain:
    links: tuple[LinearLink, ...]
    behind: tuple[tuple[int, ...], ...] = ()   #: per vehicle, indices of its connected vehicles (-1: the lead)
    ring: bool = False

    def __post_init__(self) -> None:
        links = tuple(self.links)
        object.__setattr__(self, "links", links)
        n = len(links)
        if n == 0:
            raise AnalysisError("chain: needs at least one vehicle")
        behind = tuple(tuple(b) for b in self.behind) if self.behind else tuple(
            (n - 1,) * len(l.c_behind) if len(l.c_behind) == 1 else () for l in links)
        if len(behind) != n:
            raise AnalysisError(f"chain.behind: needs one entry per vehicle ({n}), got {len(behind)}")
        for k, (l, b) in enumerate(zip(links, behind)):
            coefficients = (l.c_h, l.c_v, *l.c_ahead, *l.c_behind, l.c_int, l.int_h, l.int_v, l.drag)
            if not all(np.isfinite(c) for c in coefficients):
                raise AnalysisError(f"chain vehicle {k}: coefficients {coefficients} must be finite")
            if not (np.isfinite(l.delay) and l.delay >= 0.0):
                raise AnalysisError(f"chain vehicle {k}: delay = {l.delay!r}: must be a finite number >= 0 s")
            if len(b) != len(l.c_behind):
                raise AnalysisError(f"chain vehicle {k}: law reads {len(l.c_behind)} vehicle(s) behind, "
                                    f"behind = {b} names {len(b)}; give 'behind' explicitly")
            for j in b:
                if self.ring and not 0 <= j < n:
                    raise AnalysisError(f"chain vehicle {k}: connected vehicle {j} must be in 0..{n - 1}")
                if not self.ring and (not -1 <= j < n or j == k):
                    raise AnalysisError(f"chain vehicle {k}: connected vehicle {j} must be another vehicle, "
                                        f"in -1..{n - 1} (-1: the lead)")
            if not self.ring and k - len(l.c_ahead) < -1:
                raise AnalysisError(f"chain vehicle {k}: law reads {len(l.c_ahead)} vehicles ahead, "
                                    f"only {k + 1} (incl. the lead) exist")
        object.__setattr__(self, "behind", behind)

    @property
    def size(self) -> int:
        return len(self.links)


def chain_from_laws(laws: Sequence, v_star: float, behind: Sequence[Sequence[int]] | None = None,
                    ring: bool = False) -> LinearChain:
    """Linearise every law (see :func:`linearise`) and assemble the chain (followers of the lead, in order)."""
    return LinearChain(tuple(linearise(l, v_star) for l in laws), tuple(tuple(b) for b in behind) if behind else (), ring)


@dataclass(frozen=True)
class DDE:
    """x' = A0 x + sum_k A[k] x(t - delays[k]) + B0 w + sum_k B[k] w(t - delays[k]); output y = v~_tail.

    Neutral terms (acceleration feedback): + sum_k E[k] x'(t - delays[k]) + sum_k F[k] w'(t - delays[k]);
    ``e`` and ``f`` are empty when there are none (a retarded DDE), else one matrix / vector per delay."""

    a0: np.ndarray
    delays: tuple[float, ...]
    a: tuple[np.ndarray, ...]
    b0: np.ndarray
    b: tuple[np.ndarray, ...]
    out: int                                  #: state index of the tail speed
    speed_index: tuple[int, ...] = field(default=())
    e: tuple[np.ndarray, ...] = ()            #: neutral E_k (same delays), () if none
    f: tuple[np.ndarray, ...] = ()            #: neutral F_k of the input (same delays), () if none
    f0: np.ndarray | None = None              #: undelayed F_0 w' of the input (a delay-0 link), None if none
    integral_index: tuple[int, ...] = ()      #: state indices of integral states (neither speed nor headway)

    @property
    def dim(self) -> int:
        return self.a0.shape[0]

    @property
    def neutral(self) -> bool:
        return any(np.any(ek != 0) for ek in self.e)

    def char_matrix(self, s) -> np.ndarray:
        """Delta(s) = s I - A0 - sum_k (A_k + s E_k) exp(-s tau_k), shape s.shape + (d, d)."""
        s = np.asarray(s, dtype=complex)[..., None, None]
        m = s * np.eye(self.dim) - self.a0
        if self.e:
            for tau, ak, ek in zip(self.delays, self.a, self.e):
                m = m - (ak + s * ek) * np.exp(-s * tau)
            return m
        for tau, ak in zip(self.delays, self.a):
            m = m - ak * np.exp(-s * tau)
        return m

    def char_matrix_derivative(self, s) -> np.ndarray:
        s = np.asarray(s, dtype=complex)[..., None, None]
        m = np.eye(self.dim) + 0.0 * s
        if self.e:
            for tau, ak, ek in zip(self.delays, self.a, self.e):
                m = m + (tau * (ak + s * ek) - ek) * np.exp(-s * tau)
            return m
        for tau, ak in zip(self.delays, self.a):
            m = m + tau * ak * np.exp(-s * tau)
        return m

    def input_vector(self, s) -> np.ndarray:
        """B0 + sum_k (B_k + s F_k) exp(-s tau_k), shape s.shape + (d,)."""
        s = np.asarray(s, dtype=complex)[..., None]
        v = self.b0 + 0.0 * s
        if self.f or self.f0 is not None:
            if self.f0 is not None:
                v = v + s * self.f0
            for tau, bk, fk in zip(self.delays, self.b, self.f):
                v = v + (bk + s * fk) * np.exp(-s * tau)
            return v
        for tau, bk in zip(self.delays, self.b):
            v = v + bk * np.exp(-s * tau)
        return v


def chain_dde(chain: LinearChain) -> DDE:
    """Assemble the linear DDE of the whole chain (ring) in headway coordinates."""
    n = chain.size
    idx_h: list[int | None] = []
    idx_v: list[int] = []
    idx_z: list[int | None] = []
    d = 0
    for l in chain.links:
        if l.uses_headway:
            idx_h.append(d)
            d += 1
        else:
            idx_h.append(None)
        idx_v.append(d)
        d += 1
        if l.integral:           # the law's integral state z, z' = int_h h + int_v v (undelayed)
            idx_z.append(d)
            d += 1
        else:
            idx_z.append(None)
    delays = tuple(sorted({float(l.delay) for l in chain.links}))
    a0 = np.zeros((d, d))
    b0 = np.zeros(d)
    a = {tau: np.zeros((d, d)) for tau in delays}
    b = {tau: np.zeros(d) for tau in delays}
    neutral = any(l.neutral for l in chain.links)
    e = {tau: np.zeros((d, d)) for tau in delays}
    f = {tau: np.zeros(d) for tau in delays}

    def ahead(k: int, m: int) -> int:   # index of the m-th vehicle ahead of k (-1: the lead input)
        j = k - 1 - m
        return j % n if chain.ring else j

    for k, (l, bk) in enumerate(zip(chain.links, chain.behind)):
        hk, vk = idx_h[k], idx_v[k]
        j = ahead(k, 0)
        if hk is not None:
            a0[hk, vk] -= 1.0
            if j >= 0:
                a0[hk, idx_v[j]] += 1.0
            else:
                b0[hk] += 1.0
            a[l.delay][vk, hk] += l.c_h
        a[l.delay][vk, vk] += l.c_v
        if l.drag != 0.0:        # road resistance acts on the speed at once: v' = -d v + u(t - delay)
            a0[vk, vk] -= l.drag
        zk = idx_z[k]
        if zk is not None:
            a[l.delay][vk, zk] += l.c_int
            a0[zk, vk] += l.int_v
            if hk is not None:
                a0[zk, hk] += l.int_h
        for m, c in enumerate(l.c_ahead):
            j = ahead(k, m)
            if j >= 0:
                a[l.delay][vk, idx_v[j]] += c
            else:
                b[l.delay][vk] += c
        for c, jb in zip(l.c_behind, bk):
            if jb >= 0:
                a[l.delay][vk, idx_v[jb]] += c
            else:                 # a connected term reading the lead (straight chain): the input, like c_ahead
                b[l.delay][vk] += c
        if l.neutral:     # c_accel a~_1 = c_accel v~_1': the speed derivative of the vehicle ahead
            j = ahead(k, 0)
            if j >= 0:
                e[l.delay][vk, idx_v[j]] += l.c_accel
            else:
                f[l.delay][vk] += l.c_accel
    if not neutral:
        if 0.0 in a:          # no delay (tau = 0): those terms are instantaneous, part of A0 and B0
            a0, b0 = a0 + a.pop(0.0), b0 + b.pop(0.0)
            delays = tuple(t for t in delays if t != 0.0)
        return DDE(a0, delays, tuple(a[t] for t in delays), b0, tuple(b[t] for t in delays), idx_v[-1],
                   tuple(idx_v), integral_index=tuple(z for z in idx_z if z is not None))
    if 0.0 in a:
        # tau = 0: (I - E_0) x' = A0 x + ... (+ F_0 w'); premultiplying every term by (I - E_0)^-1 keeps the
        # roots and the transfer function (Delta -> M Delta, B -> M B), and leaves an explicit neutral DDE
        e0 = e.pop(0.0)
        mass = np.eye(d) - e0
        if abs(np.linalg.det(mass)) < 1e-12:
            raise AnalysisError("chain: acceleration feedback without delay closes a loop of gains 1 "
                                "(I - E_0 singular): the equations do not determine the accelerations")
        inv = np.linalg.inv(mass)
        a0, b0 = inv @ (a0 + a.pop(0.0)), inv @ (b0 + b.pop(0.0))
        f0 = f.pop(0.0)
        delays = tuple(t for t in delays if t != 0.0)
        a = {t: inv @ a[t] for t in delays}
        b = {t: inv @ b[t] for t in delays}
        e = {t: inv @ e[t] for t in delays}
        f = {t: inv @ f[t] for t in delays}
        f0 = inv @ f0               # an undelayed lead acceleration term (input only, no root)
    else:
        f0 = np.zeros(d)
    return DDE(a0, delays, tuple(a[t] for t in delays), b0, tuple(b[t] for t in delays), idx_v[-1],
               tuple(idx_v), tuple(e[t] for t in delays), tuple(f[t] for t in delays), f0,
               tuple(z for z in idx_z if z is not None))
