"""Plant, string and ring stability of one parameter point or one chain (paper Sec. 5.1).

* plant stability, eq. (plant_stability): every root of the whole chain's characteristic function has
  Re s < 0 (spectral roots of the chain DDE, Newton refined, see :mod:`roots`);
* string stability, eq. (string_stability): |G(i omega)| < 1 for all omega in (0, omega_max]; the supremum
  is searched on a dense log/lin grid, refined by bounded optimisation around every local maximum and
  around the imaginary part of every root near the axis (so a narrow resonance cannot be missed),
  together with the omega -> 0 condition P(0) > 0, eq. (string_stability_limit0), evaluated as
  (ln G)''(0) > 0 (|G(i omega)|^2 = 1 - (ln G)''(0) omega^2 + O(omega^4), G real on the real axis);
* ring stability, eq. (ring_chareq): roots of G(s) = 1 other than the trivial s = 0.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, replace
from typing import Callable, Sequence

import numpy as np
from scipy.optimize import minimize_scalar

from sumo_vring.analysis.chain import Chain, DDE, chain_dde
from sumo_vring.analysis.errors import AnalysisError
from sumo_vring.analysis.linearise import LinearLink
from sumo_vring.analysis.params import OMEGA_MAX, ChainParams, check_controller, check_n
from sumo_vring.analysis.roots import NODES, newton, rightmost_roots
from sumo_vring.analysis.transfer import chain_tf, ego_coefficients

OMEGA_MIN = 1e-4          #: lower end of the string-stability frequency grid [rad/s]
GRID_LOG = 200            #: log-spaced points on [OMEGA_MIN, OMEGA_SPLIT]
GRID_LIN = 2000           #: linear points on [OMEGA_SPLIT, omega_max]
OMEGA_SPLIT = 0.1         #: [rad/s]
SEED_RE = 0.5             #: roots with Re s > -SEED_RE seed a refinement at omega = Im s [1/s]
LOWFREQ_STEP = 1e-3       #: real-axis step for (ln G)''(0) [1/s]
ROOTS_PLOTTED = 20        #: rightmost roots returned by :func:`chain_curves` for plotting

#: stability regimes of one point, the five cases A-E of the paper's Fig. 7 (see :attr:`PointResult.regime`)
PLANT_UNSTABLE_COMPLEX = "plant unstable, complex pair"   # A
STRING_UNSTABLE_OMEGA0 = "string unstable at omega -> 0"  # B
STRING_STABLE = "string stable"                           # C
STRING_UNSTABLE_OMEGA = "string unstable at omega > 0"    # D
PLANT_UNSTABLE_REAL = "plant unstable, real root"         # E


def check_omega_range(omega_min: float, omega_max: float) -> None:
    if not (np.isfinite(omega_min) and np.isfinite(omega_max)) or omega_min < 0 or omega_min >= omega_max:
        raise AnalysisError(f"omega range [{omega_min!r}, {omega_max!r}]: need 0 <= omega_min < omega_max (rad/s)")


def frequency_grid(omega_min: float, omega_max: float) -> np.ndarray:
    """Dense log/lin grid on (omega_min, omega_max] [rad/s]."""
    lo = max(omega_min, OMEGA_MIN)
    split = min(max(OMEGA_SPLIT, lo), omega_max)
    return np.unique(np.concatenate([np.geomspace(lo, split, GRID_LOG), np.linspace(split, omega_max, GRID_LIN)]))


def sup_gain(g: Callable, omega_min: float = 0.0, omega_max: float = OMEGA_MAX,
             seeds: Sequence[float] = (), widths: Sequence[float] = ()) -> tuple[float, float]:
    """(sup |G(i omega)|, omega_peak [rad/s]) over (omega_min, omega_max], see the module docstring."""
    check_omega_range(omega_min, omega_max)
    w = frequency_grid(omega_min, omega_max)
    mag = np.abs(g(1j * w))
    f = lambda x: -float(np.abs(g(1j * np.array([x])))[0])
    best_w, best = float(w[np.argmax(mag)]), float(mag.max())
    inner = np.flatnonzero((mag[1:-1] >= mag[:-2]) & (mag[1:-1] >= mag[2:])) + 1
    brackets = [(w[i - 1], w[i + 1]) for i in inner[np.argsort(-mag[inner])][:20]]
    for s0, width in zip(seeds, widths):
        if omega_min < s0 <= omega_max:
            brackets.append((max(w[0], s0 - 3 * width - 1e-3), min(omega_max, s0 + 3 * width + 1e-3)))
    for a, b in brackets:
        r = minimize_scalar(f, bounds=(a, b), method="bounded", options={"xatol": 1e-10})
        if -r.fun > best:
            best, best_w = -float(r.fun), float(r.x)
    return best, best_w


def low_frequency_index(g: Callable, step: float = LOWFREQ_STEP) -> float:
    """(ln G)''(0) [s^2]; > 0 is omega = 0 string stability (P(0) > 0), G(0) = 1 assumed."""
    try:
        vals = np.log(np.real(g(np.array([-step, step], dtype=complex))))
    except np.linalg.LinAlgError:      # R(+-step) singular: only at an s = 0 plant boundary
        return float("nan")
    return float((vals[0] + vals[1]) / step**2)   # ln G(0) = 0


@dataclass(frozen=True)
class PointResult:
    max_gain: float                  #: sup |G(i omega)| over (omega_min, omega_max]
    omega_peak: float                #: its frequency [rad/s]
    gain: tuple[float, ...]          #: |G(i omega)| at the requested omegas
    rightmost_root: tuple[float, float]  #: [Re, Im >= 0] of the rightmost chain root [1/s]
    plant_stable: bool
    string_stable: bool
    low_frequency_index: float       #: (ln G)''(0) [s^2], > 0 <=> P(0) > 0
    roots: tuple[tuple[float, float], ...] = ()

    @property
    def regime(self) -> str:
        """Which of the paper's Fig. 7 cases A-E the point is (ring chains: plant stable is string stable).

        Plant unstable: a complex rightmost pair (A) or a real rightmost root (E). Plant stable: string
        stable (C), otherwise omega -> 0 string unstable if (ln G)''(0) < 0 (B), else |G| > 1 at some omega > 0 (D).
        """
        if not self.plant_stable:
            return PLANT_UNSTABLE_COMPLEX if self.rightmost_root[1] > 0.0 else PLANT_UNSTABLE_REAL
        if self.string_stable:
            return STRING_STABLE
        return STRING_UNSTABLE_OMEGA0 if self.low_frequency_index < 0.0 else STRING_UNSTABLE_OMEGA

    def to_json(self, **kw) -> str:
        d = asdict(self)
        d["rightmost_root"] = list(self.rightmost_root)
        d["roots"] = [list(r) for r in self.roots]
        d["gain"] = list(self.gain)
        return json.dumps(d, **kw)


def analyse_chain(chain: Chain, omegas: Sequence[float] = (), omega_max: float = OMEGA_MAX,
                  omega_min: float = 0.0, nodes: int = NODES, count: int = 6) -> PointResult:
    """Plant and string stability of a chain following a lead (or ring stability if ``chain.ring``)."""
    check_omega_range(omega_min, omega_max)
    dde = chain_dde(chain)
    roots = rightmost_roots(dde, count, nodes, ring=chain.ring)
    lam = roots[0]
    plant = bool(lam.real < 0.0)
    if chain.ring:
        return PointResult(float("nan"), float("nan"), (), (float(lam.real), float(abs(lam.imag))), plant, plant,
                           float("nan"), tuple((float(r.real), float(r.imag)) for r in roots))
    g = lambda s: chain_tf(dde, s)
    near = [r for r in roots if r.real > -SEED_RE and r.imag > 0]
    peak, w_peak = sup_gain(g, omega_min, omega_max, [r.imag for r in near], [abs(r.real) for r in near])
    gains = tuple(float(x) for x in np.abs(g(1j * np.asarray(omegas, dtype=float)))) if len(omegas) else ()
    lf = low_frequency_index(g)
    string = plant and lf > 0.0 and peak < 1.0
    return PointResult(float(peak), float(w_peak), gains, (float(lam.real), float(abs(lam.imag))), plant, string,
                       lf, tuple((float(r.real), float(r.imag)) for r in roots))


@dataclass(frozen=True)
class PointCurves:
    """What the ``--plot`` figures draw: rightmost roots and |G(i omega)| on a frequency grid."""

    roots: np.ndarray     #: rightmost characteristic roots, Im >= 0 of each pair, decreasing Re [1/s]
    omega: np.ndarray     #: frequencies [rad/s] (empty for a ring: no head-to-tail transfer function)
    gain: np.ndarray      #: |G(i omega)| [-]


def chain_curves(chain: Chain, omega_min: float = 0.0, omega_max: float = OMEGA_MAX,
                 count: int = ROOTS_PLOTTED, nodes: int = NODES) -> PointCurves:
    """The ``count`` rightmost roots of the chain and |G(i omega)| on :func:`frequency_grid` (omega_min, omega_max]."""
    check_omega_range(omega_min, omega_max)
    dde = chain_dde(chain)
    roots = np.asarray(rightmost_roots(dde, count, nodes, ring=chain.ring), dtype=complex)
    # deep eigenvalues of the collocation are not roots (Newton left them unrefined): keep verified ones
    keep = [k for k, r in enumerate(roots) if k == 0 or _is_root(dde, r, chain.ring)]
    roots = roots[keep]
    if chain.ring:
        return PointCurves(roots, np.empty(0), np.empty(0))
    w = frequency_grid(omega_min, omega_max)
    return PointCurves(roots, w, np.abs(chain_tf(dde, 1j * w)))


def _is_root(dde: DDE, s0: complex, ring: bool) -> bool:
    """Newton from s0 stays at s0: s0 is a characteristic root, not a collocation artefact."""
    if ring and s0 == 0:
        return True
    s, ok = newton(dde, s0, deflate_zero=1 if ring else 0)
    return bool(ok and abs(s - s0) < 1e-8 * max(1.0, abs(s0)))


def _neutral_headway(controller: str, p: ChainParams) -> bool:
    """alpha kappa = 0 for ACC/ATC: the s = 0 plant boundary of eq. (ATC_plant_1), a neutral headway mode
    that the chain (which drops the headway state when c_h = 0) does not carry."""
    return controller in ("acc", "atc") and float(p.alpha) * float(p.kappa) == 0.0


def point_curves(controller: str, p: ChainParams, n: int, omega_min: float = 0.0, omega_max: float = OMEGA_MAX,
                 count: int = ROOTS_PLOTTED, nodes: int = NODES) -> PointCurves:
    """:func:`chain_curves` of :func:`params_chain`, with the neutral s = 0 root where :func:`analyse_point` has it."""
    check_controller(controller)
    c = chain_curves(params_chain(controller, p, n), omega_min, omega_max, count, nodes)
    if _neutral_headway(controller, p):
        c = replace(c, roots=np.concatenate([[0j], c.roots])[:count])
    return c


def params_chain(controller: str, p: ChainParams, n: int, ring: bool = False) -> Chain:
    """Ego (controller) followed by N identical humans; ATC/TC connect to vehicle -N (for N = 0 the
    feedback term beta_B (v_0 - v_0) vanishes, so G = T, eq. Special cases)."""
    n = check_n(n)
    c_h, c_v, c_a, c_b, delay = (float(np.asarray(x)) for x in ego_coefficients(controller, p))
    if n == 0 or c_b == 0.0:
        ego = LinearLink(c_h, c_v + c_b if n == 0 else c_v, (c_a,), (), delay)
    else:
        ego = LinearLink(c_h, c_v, (c_a,), (c_b,), delay)
    a_h, b_h = float(p.alpha_h), float(p.beta_h)
    human = LinearLink(a_h * float(p.kappa_h), -(a_h + b_h), (b_h,), (), float(p.tau))
    links = (ego,) + (human,) * n
    behind = ((n,) if ego.c_behind else (),) + ((),) * n
    return Chain(links, behind, ring)


def analyse_point(controller: str, p: ChainParams, n: int, omegas: Sequence[float] = (),
                  omega_max: float = OMEGA_MAX, omega_min: float = 0.0, nodes: int = NODES) -> PointResult:
    """:func:`analyse_chain` of :func:`params_chain` (what ``python -m sumo_vring.analysis point`` prints)."""
    check_controller(controller)
    res = analyse_chain(params_chain(controller, p, n), omegas, omega_max, omega_min, nodes)
    if _neutral_headway(controller, p):
        res = replace(res, rightmost_root=(0.0, 0.0), plant_stable=False, string_stable=False)
    return res


@dataclass(frozen=True)
class Decomposition:
    """Eq. (ATC_plant_stability_decomposition) of the paper versus the whole chain."""

    ego_root: tuple[float, float]     #: rightmost root of D(T_B) = 0 (ego alone, eq. before ATC_plant_1)
    human_root: tuple[float, float]   #: rightmost root of D(T_H) = 0 (one human)
    ring_root: tuple[float, float]    #: rightmost root of 1 - T_B Gamma = 0 (virtual ring)
    chain_root: tuple[float, float]   #: rightmost root of the whole chain DDE
    paper_plant_stable: bool          #: all three of ego, human, ring stable (the paper's condition)
    chain_plant_stable: bool          #: chain_root.real < 0


def decomposition(controller: str, p: ChainParams, n: int, nodes: int = NODES) -> Decomposition:
    n = check_n(n)
    c_h, c_v, c_a, c_b, delay = (float(np.asarray(x)) for x in ego_coefficients(controller, p))
    ego_alone = Chain((LinearLink(c_h, c_v, (c_a,), (), delay),))
    a_h, b_h = float(p.alpha_h), float(p.beta_h)
    human = Chain((LinearLink(a_h * float(p.kappa_h), -(a_h + b_h), (b_h,), (), float(p.tau)),))
    full = params_chain(controller, p, n)
    pick = lambda c: complex(rightmost_roots(chain_dde(c), 1, nodes)[0])
    ego_r, hum_r, chain_r = pick(ego_alone), pick(human), pick(full)
    # the virtual ring 1 - T_B Gamma = 0 has the same roots as the whole chain when beta_B != 0
    ring_r = chain_r if (c_b != 0.0 and n > 0) else complex(-np.inf)
    tup = lambda z: (float(z.real), float(abs(z.imag)))
    paper = ego_r.real < 0 and (n == 0 or hum_r.real < 0) and ring_r.real < 0
    return Decomposition(tup(ego_r), tup(hum_r), tup(ring_r), tup(chain_r), bool(paper), bool(chain_r.real < 0))
