"""Plant, string and ring stability of one parameter point or one chain (paper Sec. 5.1).

* plant stability, eq. (plant_stability): every root of the whole chain's characteristic function has
  Re s < 0 (spectral roots of the chain DDE, Newton refined, see :mod:`roots`);
* string stability, eq. (string_stability): |G(i omega)| < 1 for all omega in (0, omega_max]; the supremum
  is searched on a dense log/lin grid, refined by bounded optimisation around every local maximum and
  around the imaginary part of every root near the axis (so a narrow resonance cannot be missed),
  together with the omega -> 0 condition P(0) > 0, eq. (string_stability_limit0), evaluated as
  (ln G)''(0) > 0 (|G(i omega)|^2 = 1 - (ln G)''(0) omega^2 + O(omega^4), G real on the real axis);
* ring stability, eq. (ring_chareq): roots of G(s) = 1 other than the trivial s = 0.

Entry points: :func:`analyse` (one system in, a :class:`PointResult` out) and :func:`curves` (what the
``--plot`` figures draw); the system comes from :func:`sumo_vring.analysis.laws.law_chain`.

Convention at alpha = 0 (see :mod:`sumo_vring.analysis.params`): a headway gain of zero (alpha = 0 for ACC/ATC,
alpha_H = 0 for a human driver, or kappa = 0) is a marginal root s = 0, the s = 0 plant boundary: such a
point is not plant stable, and its rightmost root is s = 0 unless another root lies further right.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass
from typing import Callable, Sequence

import numpy as np

from sumo_vring.analysis.chain import LinearChain, chain_dde
from sumo_vring.analysis.errors import AnalysisError
from sumo_vring.analysis.linearise import LinearLink
from sumo_vring.analysis.params import OMEGA_MAX
from sumo_vring.analysis.roots import NODES, chain_spectrum, rightmost_roots
import sumo_vring.analysis.ego_chain as ec
from sumo_vring.analysis.transfer import chain_tf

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
RING_STABLE = "ring stable"                               # a ring (no G, no string stability)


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
    from scipy.optimize import minimize_scalar   # imported here: ~0.4 s that a refused flag need not pay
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
    string_stable: bool | None       #: None on a ring: no head-to-tail transfer function
    low_frequency_index: float       #: (ln G)''(0) [s^2], > 0 <=> P(0) > 0
    roots: tuple[tuple[float, float], ...] = ()

    @property
    def regime(self) -> str:
        """Which of the paper's Fig. 7 cases A-E the point is (a stable ring: :data:`RING_STABLE`).

        Plant unstable: a complex rightmost pair (A) or a real rightmost root (E). Plant stable: string
        stable (C), otherwise omega -> 0 string unstable if (ln G)''(0) < 0 (B), else |G| > 1 at some omega > 0 (D).
        """
        if not self.plant_stable:
            return PLANT_UNSTABLE_COMPLEX if self.rightmost_root[1] > 0.0 else PLANT_UNSTABLE_REAL
        if self.string_stable is None:
            return RING_STABLE
        if self.string_stable:
            return STRING_STABLE
        return STRING_UNSTABLE_OMEGA0 if self.low_frequency_index < 0.0 else STRING_UNSTABLE_OMEGA

    def to_dict(self) -> dict:
        """Plain JSON types; non-finite numbers (a ring has no G, hence no max_gain) become None."""
        return _finite_or_none(asdict(self))

    def to_json(self, **kw) -> str:
        """Strict JSON (no NaN / Infinity tokens: they are null)."""
        return json.dumps(self.to_dict(), allow_nan=False, **kw)


def _finite_or_none(x):
    if isinstance(x, dict):
        return {k: _finite_or_none(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite_or_none(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def analyse_chain(chain: LinearChain, omegas: Sequence[float] = (), omega_max: float = OMEGA_MAX,
                  omega_min: float = 0.0, nodes: int = NODES, count: int = 6,
                  g: Callable | None = None) -> PointResult:
    """Plant and string stability of a chain following a lead (or ring stability if ``chain.ring``).

    ``g``: G(s) in closed form if known (the same function as :func:`chain_tf` of the chain, cheaper)."""
    check_omega_range(omega_min, omega_max)
    roots = chain_spectrum(chain, count, nodes).roots
    lam = roots[0]
    plant = bool(lam.real < 0.0)
    tup = tuple((float(r.real), float(r.imag)) for r in roots)
    if chain.ring:
        nan = float("nan")
        return PointResult(nan, nan, (), (float(lam.real), float(abs(lam.imag))), plant, None, nan, tup)
    if g is None:
        dde = chain_dde(chain)
        g = lambda s: chain_tf(dde, s)
    near = [r for r in roots if r.real > -SEED_RE and r.imag > 0]
    peak, w_peak = sup_gain(g, omega_min, omega_max, [r.imag for r in near], [abs(r.real) for r in near])
    gains = tuple(float(x) for x in np.abs(g(1j * np.asarray(omegas, dtype=float)))) if len(omegas) else ()
    lf = low_frequency_index(g)
    string = plant and lf > 0.0 and peak < 1.0
    return PointResult(float(peak), float(w_peak), gains, (float(lam.real), float(abs(lam.imag))), plant, string,
                       lf, tup)


@dataclass(frozen=True)
class PointCurves:
    """What the ``--plot`` figures draw: rightmost roots and |G(i omega)| on a frequency grid."""

    roots: np.ndarray     #: rightmost characteristic roots, Im >= 0 of each pair, decreasing Re [1/s]
    omega: np.ndarray     #: frequencies [rad/s] (empty for a ring: no head-to-tail transfer function)
    gain: np.ndarray      #: |G(i omega)| [-]


def chain_curves(chain: LinearChain, omega_min: float = 0.0, omega_max: float = OMEGA_MAX,
                 count: int = ROOTS_PLOTTED, nodes: int = NODES, g: Callable | None = None) -> PointCurves:
    """The ``count`` rightmost roots of the chain and |G(i omega)| on :func:`frequency_grid` (omega_min, omega_max].

    Only roots that Newton confirms on det Delta are kept (the deep collocation eigenvalues are not roots),
    and the rightmost one."""
    check_omega_range(omega_min, omega_max)
    spec = chain_spectrum(chain, count, nodes)
    keep = spec.verified.copy()
    keep[:1] = True
    roots = spec.roots[keep]
    if chain.ring:
        return PointCurves(roots, np.empty(0), np.empty(0))
    if g is None:
        dde = chain_dde(chain)
        g = lambda s: chain_tf(dde, s)
    w = frequency_grid(omega_min, omega_max)
    return PointCurves(roots, w, np.abs(g(1j * w)))


def _prepared(chain: "LinearChain | ec.EgoChain") -> tuple[LinearChain, Callable | None]:
    """(the LinearChain, G(s) from the EgoChain's structure or None: from the DDE)."""
    if isinstance(chain, ec.EgoChain):
        return chain.linear_chain(), (None if chain.ring else (lambda s: ec.head_to_tail(chain, s)))
    if isinstance(chain, LinearChain):
        return chain, None
    raise AnalysisError(f"analyse: needs an EgoChain (laws.law_chain) or a LinearChain, got {type(chain).__name__}")


def analyse(chain: "ec.EgoChain | LinearChain", omegas: Sequence[float] = (), omega_max: float = OMEGA_MAX,
            omega_min: float = 0.0, nodes: int = NODES) -> PointResult:
    """Plant and string stability (ring stability on a ring) of one system: the entry point of a point
    (``python -m sumo_vring.analysis point`` prints it). An :class:`~sumo_vring.analysis.ego_chain.EgoChain`
    (:func:`sumo_vring.analysis.laws.law_chain`) has G(s) from its structure (:func:`ego_chain.head_to_tail`),
    a LinearChain (a scenario's chain of several laws) from its DDE (:func:`analyse_chain`)."""
    linear, g = _prepared(chain)
    return analyse_chain(linear, omegas, omega_max, omega_min, nodes, g=g)


def curves(chain: "ec.EgoChain | LinearChain", omega_min: float = 0.0, omega_max: float = OMEGA_MAX,
           count: int = ROOTS_PLOTTED, nodes: int = NODES) -> PointCurves:
    """What ``point --plot`` draws for one system (:func:`chain_curves`; G as in :func:`analyse`)."""
    linear, g = _prepared(chain)
    return chain_curves(linear, omega_min, omega_max, count, nodes, g=g)


@dataclass(frozen=True)
class Decomposition:
    """Eq. (ATC_plant_stability_decomposition) of the paper versus the whole chain."""

    ego_root: tuple[float, float]     #: rightmost root of D(T_B) = 0 (ego alone, eq. before ATC_plant_1)
    human_root: tuple[float, float]   #: rightmost root of D(T_H) = 0 (one human)
    ring_root: tuple[float, float]    #: rightmost root of 1 - T_B Gamma = 0 (virtual ring)
    chain_root: tuple[float, float]   #: rightmost root of the whole chain DDE
    paper_plant_stable: bool          #: all three of ego, human, ring stable (the paper's condition)
    chain_plant_stable: bool          #: chain_root.real < 0


def decomposition(chain: ec.EgoChain, nodes: int = NODES) -> Decomposition:
    """Eq. (ATC_plant_stability_decomposition) of a straight :func:`~sumo_vring.analysis.laws.law_chain`: the ego
    alone (its D(T_B): the speed gains behind stay in c_v), one of its followers alone, the whole chain."""
    ego = chain.ego
    f = lambda x: float(np.asarray(x))
    ego_alone = LinearChain((LinearLink(f(ego.c_h), f(ego.c_v), tuple(map(f, ego.c_ahead[:1])), (), f(ego.delay),
                                        bool(ego.headway_term), f(ego.c_accel)),))
    humans = chain.behind + chain.ahead
    full = chain.linear_chain()
    pick = lambda c: complex(rightmost_roots(c, 1, nodes)[0])
    ego_r, chain_r = pick(ego_alone), pick(full)
    hum_r = pick(LinearChain((humans[0],))) if humans else complex(-np.inf)   # no human: no D_H
    # the virtual ring 1 - T_B Gamma = 0 has the same roots as the whole chain when beta_B != 0
    c_b = sum(f(c) for c in ego.c_behind)
    n = chain.n
    ring_r = chain_r if (c_b != 0.0 and n > 0) else complex(-np.inf)
    tup = lambda z: (float(z.real), float(abs(z.imag)))
    paper = ego_r.real < 0 and (n == 0 or hum_r.real < 0) and ring_r.real < 0
    return Decomposition(tup(ego_r), tup(hum_r), tup(ring_r), tup(chain_r), bool(paper), bool(chain_r.real < 0))
