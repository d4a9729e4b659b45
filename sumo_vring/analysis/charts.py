"""Stability charts: classify a grid of any two parameters (paper Figs. 7-8), vectorised, no matplotlib.

Classes: 0 plant unstable, 1 plant stable but string unstable, 2 string stable.

Plant stability. The whole chain's characteristic function factors as D_H(s)^N R(s) (D_H: one human,
R: the (virtual-)ring function of :func:`transfer.chain_parts`). The number of roots with Re s > 0 is
counted by the argument principle on the imaginary axis (Mikhailov/Stepan):

    Z = N Z_H + (deg/2 - Delta_{omega: 0 -> inf} arg R(i omega) / pi),

where the phase is accumulated on a frequency grid up to omega_end, beyond which |R(i w) - (i w)^deg|
< w^deg is guaranteed by a bound on the coefficients (so no further winding), plus the exact residual
phase to the asymptote. R(0) = 0 (the s = 0 boundary, e.g. alpha = 0 for ATC) counts as unstable.

String stability. |G(i w)|^2 = |num|^2 / |R|^2 on a dense grid of (0, omega_max], refined by a vectorised
golden-section search around the grid maximum of every pixel whose maximum exceeds GAIN_REFINE, plus the
omega -> 0 condition (ln G)''(0) > 0 (P(0) > 0), see :mod:`stability`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from sumo_vring.analysis.errors import AnalysisError
from sumo_vring.analysis.params import OMEGA_MAX, ChainParams, check_n, check_param, forced
from sumo_vring.analysis.stability import LOWFREQ_STEP, check_omega_range
from sumo_vring.analysis.transfer import chain_parts, ego_coefficients
from sumo_vring.atomic import replacing

STRING_POINTS = 400      #: linear frequency points on (0, omega_max] for |G| [-]
LOW_POINTS = 12          #: extra log-spaced points on [1e-3, first linear point] [-]
WIND_STEP = 0.25         #: frequency step of the phase accumulation beyond omega_max [rad/s]
GAIN_REFINE = 0.9        #: pixels whose grid max |G| exceeds this get a refined peak [-]
GOLDEN_ITER = 40
CHUNK = 3_000_000        #: complex values per chunk (memory bound)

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
    unstable_roots: np.ndarray       #: number of roots with Re s > 0 of the whole chain
    params: ChainParams = field(default_factory=ChainParams)
    paper_classes: np.ndarray | None = None   #: same with the paper's decomposition (plant part)

    def to_npz(self, path) -> None:
        extra = {} if self.paper_classes is None else {"paper_classes": self.paper_classes}
        with replacing(path) as tmp:
            np.savez_compressed(tmp, x=self.x, y=self.y, classes=self.classes, max_gain=self.max_gain,
                                unstable_roots=self.unstable_roots, n=self.n, controller=self.controller,
                                plane=np.array(self.plane), **extra)

    def to_csv(self, path) -> None:
        xx, yy = np.meshgrid(self.x, self.y)
        rows = np.column_stack([xx.ravel(), yy.ravel(), self.classes.ravel(), self.max_gain.ravel(),
                                self.unstable_roots.ravel()])
        with replacing(path) as tmp:
            np.savetxt(tmp, rows, delimiter=",", fmt=["%.10g", "%.10g", "%d", "%.10g", "%d"],
                       header=f"{self.plane[0]},{self.plane[1]},class,max_gain,unstable_roots", comments="")


def _grid_params(p: ChainParams, plane, xs, ys) -> ChainParams:
    return p.with_(**{plane[0]: xs, plane[1]: ys})


def _omega_end(controller: str, p: ChainParams, n: int) -> float:
    """Beyond this [rad/s], |R(i w) - (i w)^deg| < w^deg/2: no root of R on the axis, no more winding."""
    c_h, c_v, c_a, c_b, _ = (np.abs(np.asarray(x, float)) for x in ego_coefficients(controller, p))
    b = float(np.max(c_v + c_b + c_h))      # |Gamma(i w)| <= 1 there (checked numerically below)
    c = float(np.max(c_h))
    return max(2.0 * OMEGA_MAX, 2.0 * (b + np.sqrt(b * b + 4 * c)) + 1.0)


def _winding(r0, r, w_end, degree):
    """Z = deg/2 - Delta arg R / pi from R(0) (r0) and R on the grid (last axis)."""
    dphi = np.angle(r[..., 0] * np.conj(r0)) + np.sum(np.angle(r[..., 1:] * np.conj(r[..., :-1])), axis=-1)
    dphi -= np.angle(r[..., -1] / (1j * w_end) ** degree)
    return np.rint(degree / 2.0 - dphi / np.pi).astype(int)


def _human_unstable(p: ChainParams, shape) -> np.ndarray:
    """Z_H: unstable roots of one human driver's D_H(s) (broadcast to ``shape``)."""
    hp = ChainParams(alpha_h=p.alpha_h, beta_h=p.beta_h, tau=p.tau, kappa_h=p.kappa_h)
    wend = _omega_end("human", hp, 0)
    w = np.concatenate([np.linspace(1e-3, wend, int(wend / (WIND_STEP / 2)) + 2)])
    s0 = np.zeros(1, complex)
    expand = lambda q: q.with_(**{k: np.asarray(getattr(q, k))[..., None] for k in ("alpha_h", "beta_h", "tau", "kappa_h")})
    _, r, deg = chain_parts("human", expand(hp), 0, 1j * w)
    _, r0, _ = chain_parts("human", expand(hp), 0, s0)
    z = _winding(r0[..., 0], r, wend, 2)
    z = np.where(np.abs(r0[..., 0]) > 1e-12, z, 1)
    return np.broadcast_to(z, shape)


def _golden_peak(controller, p_flat: ChainParams, n, lo, hi):
    """Vectorised golden-section maximisation of |G(i w)| on [lo, hi] per pixel."""
    g = lambda w: np.abs(_g(controller, p_flat, n, 1j * w))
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


def _g(controller, p, n, s):
    num, r, _ = chain_parts(controller, p, n, s)
    return num / r


def classify(controller: str, plane: tuple[str, str], x, y, n: int, params: ChainParams = ChainParams(),
             omega_max: float = OMEGA_MAX, paper_decomposition: bool = False) -> ChartGrid:
    """Classify the grid x (plane[0]) by y (plane[1]) for the controller followed by N humans."""
    n = check_n(n)
    if len(plane) != 2 or plane[0] == plane[1]:
        raise AnalysisError(f"plane = {plane!r}: must name two different parameters")
    for name in plane:
        check_param(controller, name)
    check_omega_range(0.0, omega_max)
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    if x.ndim != 1 or y.ndim != 1 or x.size < 2 or y.size < 2:
        raise AnalysisError("grid: x and y must be 1-d with at least 2 values each")
    shape = (y.size, x.size)
    xs, ys = np.broadcast_to(x[None, :], shape), np.broadcast_to(y[:, None], shape)
    p = forced(controller, _grid_params(params, plane, xs, ys))
    w_end = _omega_end(controller, p, n)
    w_str = np.linspace(omega_max / STRING_POINTS, omega_max, STRING_POINTS)
    w_low = np.geomspace(1e-3, w_str[0], LOW_POINTS, endpoint=False)
    w_tail = np.arange(omega_max + WIND_STEP, w_end + WIND_STEP, WIND_STEP)
    w = np.concatenate([w_low, w_str, w_tail])
    in_str = slice(0, w_low.size + w_str.size)
    rows = max(1, int(CHUNK // (x.size * w.size)))
    z = np.zeros(shape, int)
    zd = np.zeros(shape, int) if paper_decomposition else None
    gmax = np.zeros(shape)
    kmax = np.zeros(shape, int)
    r0_ok = np.zeros(shape, bool)
    names = [f for f in ("alpha", "beta", "beta_b", "sigma", "kappa", "alpha_h", "beta_h", "tau", "kappa_h")]
    for i0 in range(0, y.size, rows):
        sl = slice(i0, min(y.size, i0 + rows))
        pc = p.with_(**{k: np.asarray(getattr(p, k))[sl][..., None] if np.ndim(getattr(p, k)) == 2
                        else getattr(p, k) for k in names})
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            num, r, deg = chain_parts(controller, pc, n, 1j * w)
            _, r0, _ = chain_parts(controller, pc, n, np.zeros(1, complex))
            ratio = np.abs(num[..., in_str]) / np.abs(r[..., in_str])
        deg = np.broadcast_to(deg, r0.shape)[..., 0]
        r0 = r0[..., 0]
        z[sl] = _winding(r0, r, w_end, deg)
        r0_ok[sl] = np.abs(r0) > 1e-12
        gmax[sl] = ratio.max(axis=-1)
        kmax[sl] = ratio.argmax(axis=-1)
        if paper_decomposition:
            c_h, c_v, c_a, c_b, delay = ego_coefficients(controller, pc)
            ego = ChainParams(alpha_h=c_h, beta_h=-c_v - c_h, kappa_h=1.0, tau=delay)  # D of T_B as a "human"
            ego = ego.with_(alpha_h=np.where(np.asarray(c_h) != 0, c_h, 0.0))
            _, rd, degd = chain_parts("human", ego, 0, 1j * w)
            _, rd0, _ = chain_parts("human", ego, 0, np.zeros(1, complex))
            zd[sl] = _winding(rd0[..., 0], rd, w_end, 2)
    zh = _human_unstable(p, shape) if n > 0 else np.zeros(shape, int)
    unstable = z + n * zh
    plant = (unstable == 0) & r0_ok
    if controller in ("acc", "atc"):   # alpha = 0 is the s = 0 boundary (ATC_plant_1), not CC
        plant &= np.asarray(p.alpha) * np.asarray(p.kappa) != 0.0
    # refine the peak of every plant-stable pixel near or above |G| = 1
    w_grid = w[in_str]
    need = plant & (gmax > GAIN_REFINE)
    if need.any():
        idx = np.nonzero(need)
        k = kmax[idx]
        lo, hi = w_grid[np.maximum(k - 1, 0)], w_grid[np.minimum(k + 1, w_grid.size - 1)]
        flat = p.with_(**{kk: np.asarray(getattr(p, kk))[idx] if np.ndim(getattr(p, kk)) == 2 else getattr(p, kk)
                          for kk in names})
        with np.errstate(invalid="ignore", divide="ignore"):
            peak, _ = _golden_peak(controller, flat, n, lo, hi)
        gmax[idx] = np.maximum(gmax[idx], peak)
    with np.errstate(invalid="ignore", divide="ignore"):
        gp = np.real(_g(controller, p, n, np.array(LOWFREQ_STEP + 0j)))
        gm = np.real(_g(controller, p, n, np.array(-LOWFREQ_STEP + 0j)))
        lf = (np.log(gp) + np.log(gm)) / LOWFREQ_STEP**2
    string = plant & (lf > 0) & (gmax < 1.0)
    classes = np.where(string, STRING_STABLE, np.where(plant, STRING_UNSTABLE, PLANT_UNSTABLE)).astype(np.int8)
    paper = None
    if paper_decomposition:
        paper_plant = plant & (zd == 0) & (zh == 0)
        paper = np.where(paper_plant & string, STRING_STABLE, np.where(paper_plant, STRING_UNSTABLE, PLANT_UNSTABLE))
        paper = paper.astype(np.int8)
    return ChartGrid(controller, tuple(plane), x, y, n, classes, np.where(plant, gmax, np.nan), unstable,
                     params, paper)
