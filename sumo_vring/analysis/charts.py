"""Stability charts: classify a grid of any two parameters (paper Figs. 7-8), vectorised, no matplotlib.

Classes: 0 plant unstable, 1 plant stable but string unstable, 2 string stable.

Plant stability. The whole chain's characteristic function factors as D_H(s)^N R(s) (D_H: one human,
R: the (virtual-)ring function of :func:`ego_chain.parts`; for the paper's laws it is
:func:`closed_forms.chain_parts`). The number of roots with Re s > 0 is
counted by the argument principle on the imaginary axis (Mikhailov/Stepan):

    Z = N Z_H + (deg/2 - Delta_{omega: 0 -> inf} arg R(i omega) / pi),

where the phase is accumulated on a frequency grid up to omega_end, beyond which |R(i w) - (i w)^deg|
< w^deg is guaranteed by a bound on the coefficients (so no further winding), plus the exact residual
phase to the asymptote. R(0) = 0 (the s = 0 boundary, e.g. alpha = 0 for ATC) counts as unstable.

With acceleration feedback (gamma, a neutral term) R(s)/s^deg no longer tends to 1 but stays near
1 - P e^{-s T} (P: the product of |gamma| around a ring, 0 on a straight road); the count stays exact while
|R/s^deg - 1| < 1 beyond omega_end, which :func:`_neutral_end` picks from a coefficient bound (pixels where no
omega_end up to NEUTRAL_END_MAX achieves it, e.g. a ring of gamma = 1 vehicles, count -1: not stable).

String stability. |G(i w)|^2 = |num|^2 / |R|^2 on a dense grid of (0, omega_max], refined by a vectorised
golden-section search around the grid maximum of every pixel whose maximum exceeds GAIN_REFINE, plus the
omega -> 0 condition (ln G)''(0) > 0 (P(0) > 0), see :mod:`stability`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sumo_vring.analysis.errors import AnalysisError
from sumo_vring.analysis.params import OMEGA_MAX, SIZE_MAX
from sumo_vring.analysis.stability import LOWFREQ_STEP, check_omega_range
import sumo_vring.analysis.ego_chain as ec
from sumo_vring.analysis.ego_chain import (EgoChain, coefficients, expand, is_grid, map_coefficients, own_parts,
                                           take)
from sumo_vring.core.atomic import replacing

STRING_POINTS = 400      #: linear frequency points on (0, omega_max] for |G| [-]
LOW_POINTS = 12          #: extra log-spaced points on [1e-3, first linear point] [-]
WIND_STEP = 0.25         #: frequency step of the phase accumulation beyond omega_max [rad/s]
GAIN_REFINE = 0.9        #: pixels whose grid max |G| exceeds this get a refined peak [-]
GOLDEN_ITER = 40
CHUNK = 3_000_000        #: complex values per chunk (memory bound)
PHASE_STEP = np.pi / 4   #: a phase increment of R between grid points above this is resolved further [rad]
REFINE_SPLIT = 8         #: parts an unresolved frequency interval is split into
REFINE_DEPTH = 5         #: levels of splitting (8^5 = 32768 times finer); still unresolved: a root on the axis
REFINE_BATCH = 100_000   #: intervals refined at once (memory bound)

PLANT_UNSTABLE, STRING_UNSTABLE, STRING_STABLE = 0, 1, 2


@dataclass(frozen=True)
class ChartGrid:
    controller: str
    plane: tuple[str, str]           #: (x parameter, y parameter)
    x: np.ndarray
    y: np.ndarray
    n: int
    classes: np.ndarray              #: (len(y), len(x)) int8, see module docstring
    max_gain: np.ndarray             #: sup |G(i w)| over (0, omega_max] (nan where plant unstable)
    unstable_roots: np.ndarray       #: number of roots with Re s > 0 of the whole chain; -1: a root on the
                                     #: imaginary axis (a plant boundary) or no reliable count
    paper_classes: np.ndarray | None = None   #: same with the paper's decomposition (plant part)

    def to_npz(self, path) -> None:
        """Keys x, y, classes, max_gain, unstable_roots, n, controller, plane (written atomically)."""
        with replacing(path) as tmp:
            self.write_npz(tmp)

    def to_csv(self, path) -> None:
        """Columns x, y, class, max_gain, unstable_roots, one row per pixel (written atomically)."""
        with replacing(path) as tmp:
            self.write_csv(tmp)

    def write_npz(self, path) -> None:
        """:meth:`to_npz` without the temporary file (``path`` must end in .npz)."""
        extra = {} if self.paper_classes is None else {"paper_classes": self.paper_classes}
        np.savez_compressed(path, x=self.x, y=self.y, classes=self.classes, max_gain=self.max_gain,
                            unstable_roots=self.unstable_roots, n=self.n, controller=self.controller,
                            plane=np.array(self.plane), **extra)

    def write_csv(self, path) -> None:
        """:meth:`to_csv` without the temporary file."""
        xx, yy = np.meshgrid(self.x, self.y)
        rows = np.column_stack([xx.ravel(), yy.ravel(), self.classes.ravel(), self.max_gain.ravel(),
                                self.unstable_roots.ravel()])
        np.savetxt(path, rows, delimiter=",", fmt=["%.10g", "%.10g", "%d", "%.10g", "%d"],
                   header=f"{self.plane[0]},{self.plane[1]},class,max_gain,unstable_roots", comments="")


def _omega_end(chain: EgoChain) -> float:
    """Beyond this [rad/s], |R(i w) - (i w)^deg| < w^deg/2 and every neighbour's |T(i w)| <= 1: no root of R
    on the axis, no more winding (a bound on the coefficients of every link). With acceleration feedback
    (a neutral link) see :func:`_neutral_end`."""
    if any(l.neutral for l in chain.links):
        return _neutral_end(chain)[0]
    b = c = 0.0
    for l in chain.links:
        coeffs = [np.abs(np.asarray(x, float)) for x in (l.c_v, *l.c_ahead, *l.c_behind)]
        if l.extended:      # the s^2 form: c_int int_h / s^3, c_int int_v / s^2 and d / s, each below its / W
            coeffs += [np.abs(np.asarray(x, float)) for x in (np.asarray(l.c_int) * l.int_h,
                                                               np.asarray(l.c_int) * l.int_v, l.drag)]
        b = max(b, float(np.max(sum(coeffs) + np.abs(np.asarray(l.c_h, float)))))
        c = max(c, float(np.max(np.abs(np.asarray(l.c_h, float)))))
    return max(2.0 * OMEGA_MAX, 2.0 * (b + np.sqrt(b * b + 4 * c)) + 1.0)


NEUTRAL_END_MAX = 2000.0   #: the largest omega_end tried for a chain with acceleration feedback [rad/s]


def _radius_bound(chain: EgoChain, big: float):
    """(B, P): on |s| = big, Re s >= 0, |R(s) / s^deg - 1| <= B (per pixel), and P = lim B (the neutral part:
    |gamma| of the ego times those of its followers around a ring, 0 on a straight road). Each link's terms
    over s^deg are bounded by |e^{-s tau}| <= 1: |D/s^deg - 1| <= |c_v|/W + |c_h|/W^2, |num_1/s^deg| <=
    |c_accel| + |c_a1|/W + |c_h|/W^2, |num_m/s^deg|, |back_n/s^deg| <= |c|/W, |T_j| <= |num_1|/(1 - delta)."""
    a = lambda x: np.abs(np.asarray(x, float))

    def delta(l):
        extra = 0.0
        if l.extended:     # the s^2 form of transfer._extended_terms, over s^3
            ci = np.asarray(l.c_int, float)
            extra = a(l.drag) / big + a(ci * l.int_v) / big**2 + a(ci * l.int_h) / big**3
        return a(l.c_v) / big + a(l.c_h) / big**2 + extra

    def num1(l):
        extra = a(np.asarray(l.c_int, float) * l.int_h) / big**3 if l.integral else 0.0
        return a(l.c_accel) + a(l.c_ahead[0]) / big + a(l.c_h) / big**2 + extra

    q = [1.0]
    for l in chain.behind:
        d = delta(l)
        q.append(q[-1] * np.where(d < 1.0, num1(l) / np.maximum(1.0 - d, 1e-300), np.inf))
    ego = chain.ego
    b = delta(ego)
    for d, c in zip(chain.connected, ego.c_behind):
        if d >= 0:
            b = b + a(c) / big * q[d]
        elif chain.ring:         # a term reading the -d-th vehicle ahead: as the vehicles ahead below
            b = b + a(c) / big * q[ec.ahead_in_ring(-d, chain.n)[1]]
    p = 0.0
    if chain.ring:
        n = chain.n
        for m, c in enumerate(ego.c_ahead, start=1):
            b = b + (num1(ego) if m == 1 else a(c) / big) * q[ec.ahead_in_ring(m, n)[1]]
        p = a(ego.c_accel)
        for l in chain.behind:
            p = p * a(l.c_accel)
        p = p ** chain.copies
    return b, p


def _neutral_end(chain: EgoChain) -> tuple[float, np.ndarray]:
    """(omega_end, resolved) for a chain with acceleration feedback: the argument principle of the module
    docstring is exact when |R(s)/s^deg - 1| < 1 on and beyond |s| = omega_end in Re s >= 0 (then
    R/s^deg stays in the disc around 1: no zero, no winding, the residual phase is exact). omega_end is the
    first of 2 OMEGA_MAX * 1.25^k with B <= (1 + P)/2 at every pixel (:func:`_radius_bound`; B decreases
    with the radius), at most NEUTRAL_END_MAX; ``resolved`` marks the pixels with B < 1 there (P >= 1, a ring
    whose every vehicle has gamma = 1, never is: its neutral roots reach the axis)."""
    big = 2.0 * OMEGA_MAX
    while True:
        b, p = _radius_bound(chain, big)
        if big >= NEUTRAL_END_MAX or bool(np.all((b <= (1.0 + p) / 2.0) | (p >= 1.0))):
            return big, np.asarray((b < 1.0) & (p < 1.0))
        big = min(big * 1.25, NEUTRAL_END_MAX)


def _resolve(r_at, pix, a, b, fa, fb, unresolved, depth):
    """The phase increments of R over the intervals [a, b] of the pixels ``pix`` (index arrays), R = fa, fb
    at their ends, each resolved: split in REFINE_SPLIT parts, any part above PHASE_STEP again, down to
    REFINE_DEPTH levels, REFINE_BATCH intervals at a time. A non-finite R (overflow of Gamma = T_H^N) or a
    part still too large at the last level marks the pixel in ``unresolved``."""
    out = np.empty(a.size)
    t = np.linspace(0.0, 1.0, REFINE_SPLIT + 1)
    for i0 in range(0, a.size, REFINE_BATCH):
        sl = slice(i0, i0 + REFINE_BATCH)
        p = tuple(q[sl] for q in pix)
        ww = a[sl, None] + (b[sl] - a[sl])[:, None] * t
        rr = np.concatenate([fa[sl, None], r_at(p, ww[:, 1:-1]), fb[sl, None]], axis=-1)
        sub = np.angle(rr[:, 1:] * np.conj(rr[:, :-1]))
        i, j = np.nonzero(~(np.abs(sub) <= PHASE_STEP))
        if i.size:
            finite = np.isfinite(sub[i, j])
            if depth == REFINE_DEPTH:
                finite[:] = False
            np.logical_or.at(unresolved, tuple(q[i[~finite]] for q in p), True)
            sub[i[~finite], j[~finite]] = 0.0
            i, j = i[finite], j[finite]
            if i.size:
                sub[i, j] = _resolve(r_at, tuple(q[i] for q in p), ww[i, j], ww[i, j + 1], rr[i, j],
                                     rr[i, j + 1], unresolved, depth + 1)
        out[sl] = sub.sum(axis=-1)
    return out


def _count_rhp(r_at, r0, w, w_end, degree, r=None, rounded=True):
    """Roots of R with Re s > 0 by the argument principle (module docstring): Z = deg/2 - Delta arg R / pi on
    the grid 0, w[0], ..., w[-1] = w_end, every increment resolved (:func:`_resolve`). ``r_at(index, w)``
    gives R at the frequencies ``w`` (last axis) for the pixels ``index`` (a tuple of index arrays into the
    shape of ``r0``); ``r``: R on ``w`` if already known. Returns (Z, unresolved); ``rounded`` False: Z
unrounded (for a function without conjugate symmetry, the half of the count that [0, inf) sees)."""
    r0 = np.asarray(r0, complex)
    if r0.ndim == 0:                     # one pixel: as an array of one
        z, unresolved = _count_rhp(lambda i, ww: r_at((), ww), r0.reshape(1), w, w_end, degree,
                                   None if r is None else np.reshape(r, (1,) + w.shape), rounded)
        return z[0], unresolved[0]
    lead = r0.shape
    if r is None:
        r = r_at(tuple(np.indices(lead)), w)
    r = np.broadcast_to(r, lead + w.shape)
    d = np.empty(lead + w.shape)
    d[..., 0] = np.angle(r[..., 0] * np.conj(r0))
    d[..., 1:] = np.angle(r[..., 1:] * np.conj(r[..., :-1]))
    unresolved = np.zeros(lead, bool)
    where = np.nonzero(~(np.abs(d) <= PHASE_STEP))
    if where[0].size:
        k = where[-1]
        pix = where[:-1]
        fa = np.where(k == 0, r0[pix], r[pix + (np.maximum(k - 1, 0),)])
        finite = np.isfinite(d[where])
        np.logical_or.at(unresolved, tuple(q[~finite] for q in pix), True)
        d[tuple(q[~finite] for q in where)] = 0.0
        sel = tuple(q[finite] for q in where)
        k = k[finite]
        a = np.where(k == 0, 0.0, w[np.maximum(k - 1, 0)])
        d[sel] = _resolve(r_at, sel[:-1], a, w[k], fa[finite], r[sel], unresolved, 1)
    dphi = d.sum(axis=-1) - np.angle(r[..., -1] / (1j * w_end) ** degree)
    if not rounded:      # a complex R (a ring mode): half of its count on (-inf, inf), see _ring_modes
        return degree / 2.0 - dphi / np.pi, unresolved
    return np.rint(degree / 2.0 - dphi / np.pi).astype(int), unresolved


def _own_unstable(link, shape, index=None) -> np.ndarray:
    """Z_j: unstable roots of one neighbour's own D_j(s) (for the pixels ``index`` of the grid, or all)."""
    if index is not None:
        link = take(link, index)
    wend = _omega_end(EgoChain(link))
    w = np.linspace(1e-3, wend, int(wend / (WIND_STEP / 2)) + 2)

    def r_at(i, ww):
        return own_parts(expand(take(link, i)), 1j * ww)[0]

    r0, deg = own_parts(link, np.zeros(np.shape(link.c_h), complex))
    z, unresolved = _count_rhp(r_at, r0, w, wend, deg)
    z = np.where((np.abs(r0) > 1e-12) & ~unresolved, z, -1)    # a root on the axis (or no count): not stable
    return np.broadcast_to(z, shape)


def _golden_peak(chain: EgoChain, lo, hi):
    """Vectorised golden-section maximisation of |G(i w)| on [lo, hi] per pixel (``chain``: those pixels)."""
    g = lambda w: np.abs(ec.head_to_tail(chain, 1j * w))
    phi = (np.sqrt(5.0) - 1.0) / 2.0
    a, b = lo.copy(), hi.copy()
    c, d = b - phi * (b - a), a + phi * (b - a)
    fc, fd = g(c), g(d)
    for _ in range(GOLDEN_ITER):
        left = fc > fd
        b = np.where(left, d, b)
        a = np.where(left, a, c)
        c_new, d_new = b - phi * (b - a), a + phi * (b - a)
        c, d = c_new, d_new
        fc, fd = g(c), g(d)
    return np.maximum(fc, fd), np.where(fc > fd, c, d)


def _flat(link, idx):
    """The coefficients at the pixels ``idx`` (a tuple of index arrays): grid fields indexed, 1-d."""
    return map_coefficients(link, lambda x: np.asarray(x)[idx] if np.ndim(x) == 2 else x)


def grid_values(plane: tuple[str, str], x, y) -> dict[str, np.ndarray]:
    """The two axes as (len(y), len(x)) arrays, the values a chart passes to :func:`laws.law_chain`:
    ``law_chain(name, n, {**fixed, **grid_values(plane, x, y)})``."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    shape = (y.size, x.size)
    return {plane[0]: np.broadcast_to(x[None, :], shape), plane[1]: np.broadcast_to(y[:, None], shape)}


def classify(chain: EgoChain, plane: tuple[str, str], x, y, omega_max: float = OMEGA_MAX,
             paper_decomposition: bool = False) -> ChartGrid:
    """Classify the grid x (plane[0]) by y (plane[1]) of an :class:`EgoChain` whose coefficients are
    (len(y), len(x)) arrays where they depend on the axes, scalars elsewhere (:func:`grid_values`): any
    linearised law (:func:`laws.law_chain`) or a scenario's chain.

    On a ring (``chain.ring``) the classes are 0 ring unstable, 2 ring stable (eq. ring_chareq: the roots of
    R(s) / s, the trivial s = 0 removed); max_gain is nan there (no head-to-tail transfer function).

    Convention at alpha = 0 (see :mod:`sumo_vring.analysis.params`): a pixel where the ego or its neighbours
    have a zero headway coefficient (alpha kappa = 0, alpha_H kappa_H = 0) is on the s = 0 plant boundary:
    plant unstable (class 0)."""
    if not isinstance(chain, EgoChain):
        raise AnalysisError(f"classify: needs an EgoChain (laws.law_chain), got {type(chain).__name__}")
    if len(plane) != 2 or plane[0] == plane[1]:
        raise AnalysisError(f"plane = {plane!r}: must name two different parameters")
    check_omega_range(0.0, omega_max)
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    if x.ndim != 1 or y.ndim != 1 or not (2 <= x.size <= SIZE_MAX and 2 <= y.size <= SIZE_MAX):
        raise AnalysisError(f"grid: x and y must be 1-d with 2 to {SIZE_MAX} values each")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise AnalysisError("grid: x and y must be finite")
    for l in chain.links:
        for c in coefficients(l):
            if np.ndim(c) not in (0, 2) or (np.ndim(c) == 2 and np.shape(c) != (y.size, x.size)):
                raise AnalysisError(f"classify: coefficients must be scalars or ({y.size}, {x.size}) arrays "
                                    f"(the grid of y by x), got shape {np.shape(c)}")
    with np.errstate(all="ignore"):       # overflow of |G| = |T| |T_H|^N at large N is inf, not a warning
        return _classify_chain(chain, chain.name, tuple(plane), x, y, omega_max, paper_decomposition)


def _ring_modes(pc: EgoChain, w, w_end, degree):
    """(Z, resolved) of a ring of K = pc.copies units: the sum over its Fourier modes k of the roots of R_k
    (:func:`ego_chain.parts` with ``mode``) with Re s > 0, the trivial root of mode 0 removed (R_0 / s). Modes
    0 and K/2 are real functions (their count as for one unit); R_{K-k}(i w) is the conjugate of R_k(-i w),
    so the phases of R_k and R_{K-k} on [0, inf) together are R_k's on (-inf, inf): Z_k + Z_{K-k} is the sum
    of their unrounded half counts. A root at s = 0 of a mode k != 0, or an unresolved phase, is no count."""
    size = pc.copies
    total = np.zeros(np.shape(degree), int)
    resolved = np.ones(np.shape(degree), bool)
    zero = np.zeros(1, complex)
    for k in range(size // 2 + 1):
        pair = 0 < k and 2 * k != size
        halves = []
        for kk in ((k, size - k) if pair else (k,)):
            def r_of(c, s, kk=kk):
                r = ec.parts(c, s, kk)[1]
                return r / s if kk == 0 else r

            def r_at(i, ww, kk=kk):
                return r_of(pc.map_links(lambda l: expand(take(l, i))), 1j * ww, kk)

            r = r_of(pc.map_links(expand), 1j * w)
            if kk == 0:
                step = 1e-6
                r0 = (ec.parts(pc, np.array(step + 0j), 0)[1] - ec.parts(pc, np.array(-step + 0j), 0)[1]) / (2 * step)
                deg = degree - 1
            else:
                r0, deg = ec.parts(pc, zero, kk)[1], degree
            r0 = np.broadcast_to(r0, np.shape(degree))
            u, unresolved = _count_rhp(r_at, r0, w, w_end, deg, r, rounded=not pair)
            resolved &= (np.abs(r0) > 1e-12) & ~unresolved
            halves.append(u)
        total += np.rint(halves[0] + halves[1]).astype(int) if pair else halves[0]
    return total, resolved


def _classify_chain(chain, label, plane, x, y, omega_max, paper_decomposition) -> ChartGrid:
    shape = (y.size, x.size)
    n = chain.n
    ring = chain.ring
    w_end = _omega_end(chain)
    neutral_ok = _neutral_end(chain)[1] if any(l.neutral for l in chain.links) else np.True_
    w_str = np.linspace(omega_max / STRING_POINTS, omega_max, STRING_POINTS)
    w_low = np.geomspace(1e-3, w_str[0], LOW_POINTS, endpoint=False)
    w_tail = np.arange(omega_max + WIND_STEP, w_end + WIND_STEP, WIND_STEP)
    w = np.concatenate([w_low, w_str, w_tail])
    in_str = slice(0, w_low.size + w_str.size)
    rows = max(1, int(CHUNK // (x.size * w.size)))
    z = np.zeros(shape, int)
    zd = np.zeros(shape, int) if paper_decomposition else None
    zn = np.zeros(shape, int)           # sum of the neighbours' own unstable roots
    gmax = np.zeros(shape)
    kmax = np.zeros(shape, int)
    r0_ok = np.zeros(shape, bool)
    neighbours: dict[int, tuple] = {}
    for l in chain.ahead + chain.behind:
        neighbours.setdefault(id(l), [l, 0])[1] += chain.copies     # every unit of a ring has its own
    fixed = [(l, m) for l, m in neighbours.values() if not is_grid(l)]
    varying = [(l, m) for l, m in neighbours.values() if is_grid(l)]
    for l, m in fixed:
        zh = _own_unstable(l, ())
        zn = np.where((zn < 0) | (zh < 0), -1, zn + m * zh)

    def r_of(c, s):
        _, r, _ = ec.parts(c, s)
        return r / s if ring else r     # a ring: the trivial root s = 0 removed

    for i0 in range(0, y.size, rows):
        sl = slice(i0, min(y.size, i0 + rows))
        pc = chain.map_links(lambda l: take(l, sl))

        def r_at(i, ww, pc=pc):
            return r_of(pc.map_links(lambda l: expand(take(l, i))), 1j * ww)

        num, r, _ = ec.parts(pc.map_links(expand), 1j * w)
        if ring:
            r = r / (1j * w)
            step = 1e-6
            r0 = (ec.parts(pc, np.array(step + 0j))[1] - ec.parts(pc, np.array(-step + 0j))[1]) / (2 * step)
        else:
            r0 = ec.parts(pc, np.zeros(1, complex))[1]
        deg = ec.parts(pc, np.zeros(1, complex))[2] - (1 if ring else 0)
        r0 = np.broadcast_to(r0, (sl.stop - sl.start, x.size))
        deg = np.broadcast_to(deg, r0.shape)
        if ring and chain.copies > 1:
            z[sl], r0_ok[sl] = _ring_modes(pc, w, w_end, deg + 1)
        else:
            z[sl], unresolved = _count_rhp(r_at, r0, w, w_end, deg, r)
            r0_ok[sl] = (np.abs(r0) > 1e-12) & ~unresolved
        if not ring:
            ratio = np.abs(num[..., in_str]) / np.abs(r[..., in_str])
            gmax[sl] = ratio.max(axis=-1)
            kmax[sl] = ratio.argmax(axis=-1)
        for l, m in varying:
            zh = _own_unstable(l, (sl.stop - sl.start, x.size), sl)
            zn[sl] = np.where((zn[sl] < 0) | (zh < 0), -1, zn[sl] + m * zh)
        if paper_decomposition:
            ego = take(chain.ego, sl)

            def rd_at(i, ww, ego=ego):
                return own_parts(expand(take(ego, i)), 1j * ww)[0]

            rd0, dd = own_parts(ego, np.zeros(1, complex))
            zd[sl] = _count_rhp(rd_at, np.broadcast_to(rd0, r0.shape), w, w_end, np.broadcast_to(dd, r0.shape))[0]
    r0_ok &= np.broadcast_to(neutral_ok, shape)       # acceleration feedback: no exact count, see _neutral_end
    unstable = np.where(r0_ok & (zn >= 0), z + zn, -1)
    plant = (unstable == 0) & r0_ok
    if chain.ego.headway_term:      # alpha kappa = 0: the s = 0 boundary (ATC_plant_1), not stable
        plant &= np.asarray(chain.ego.uses_headway)
    for l, _ in neighbours.values():     # alpha_H kappa_H = 0: the humans' s = 0 boundary
        if l.headway_term:
            plant &= np.asarray(l.c_h) != 0.0
    if ring:
        classes = np.where(plant, STRING_STABLE, PLANT_UNSTABLE).astype(np.int8)
        return ChartGrid(label, tuple(plane), x, y, n, classes, np.full(shape, np.nan), unstable, None)
    # refine the peak of every plant-stable pixel near or above |G| = 1
    w_grid = w[in_str]
    need = plant & (gmax > GAIN_REFINE)
    if need.any():
        idx = np.nonzero(need)
        k = kmax[idx]
        lo, hi = w_grid[np.maximum(k - 1, 0)], w_grid[np.minimum(k + 1, w_grid.size - 1)]
        peak, _ = _golden_peak(chain.map_links(lambda l: _flat(l, idx)), lo, hi)
        gmax[idx] = np.maximum(gmax[idx], peak)
    gp = np.real(ec.head_to_tail(chain, np.array(LOWFREQ_STEP + 0j)))
    gm = np.real(ec.head_to_tail(chain, np.array(-LOWFREQ_STEP + 0j)))
    lf = (np.log(gp) + np.log(gm)) / LOWFREQ_STEP**2
    string = plant & (lf > 0) & (gmax < 1.0)
    classes = np.where(string, STRING_STABLE, np.where(plant, STRING_UNSTABLE, PLANT_UNSTABLE)).astype(np.int8)
    paper = None
    if paper_decomposition:
        zh_all = np.zeros(shape, int) if not neighbours else zn
        paper_plant = plant & (zd == 0) & (zh_all == 0)
        paper = np.where(paper_plant & string, STRING_STABLE, np.where(paper_plant, STRING_UNSTABLE, PLANT_UNSTABLE))
        paper = paper.astype(np.int8)
    return ChartGrid(label, tuple(plane), x, y, n, classes, np.where(plant, gmax, np.nan), unstable, paper)
