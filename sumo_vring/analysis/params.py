"""Input bounds of the stability analysis (checked by :func:`check_value`, :func:`check_n`).

The analysis is wider than the simulation, since a linear analysis may take negative gains (e.g. Fig. 7's
point E at alpha = -0.25 1/s, or the book's CCC charts in the (beta_1, beta_2) plane): every gain of a law
(alpha, beta, beta_b, the entries of betas and betas_behind, k_v, eta) and of the human drivers (alpha_h,
beta_h) lies in [-10, 10] 1/s; delays sigma, tau in [0, 5] s (tau = 0: no delay); range-policy gradients
kappa, kappa_h in [0, 10] 1/s; the ego's drag derivative d (linearised road resistance) in [0, 10] 1/s;
the acceleration feedback gamma of ACC/ATC/CCC in [0, 1] s, the simulation's
bound (controllers/validate.py LIMITS: at 1 a ring of such vehicles is neutral-unstable). Any other parameter
of a registered law (IDM's T, s0, ...) keeps the simulation's bound, checked by the law's own dataclass.
Sizes: at most N_MAX = 100 vehicles behind the ego (a chain or ring of at most 101 vehicles).

Convention at alpha = 0. A law with a headway term (ACC, ATC, a human driver) whose headway coefficient
c_h = alpha kappa vanishes (alpha = 0 or kappa = 0) has a marginal root s = 0: its headway is a neutral mode
(eq. ATC_plant_1, the s = 0 plant boundary; alpha_H = 0 for a human driver). Such a point is on the plant
stability boundary: not plant stable, its rightmost root is s = 0 unless another root lies further right.
TC and CC have no headway term (alpha is not a gain of theirs); their plant stability is that of the speeds,
with the s = 0 boundary beta = 0 (:mod:`sumo_vring.analysis.boundaries`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral, Real

from controllers.validate import LIMITS

from sumo_vring.analysis.errors import AnalysisError

OMEGA_MAX = 6.283185307179586  #: upper end of the frequency ranges of the table, 2 pi [rad/s]
V_STAR = 20.0         #: equilibrium speed used for linearising laws [m/s]

GAIN_BOUND = 10.0     #: |gain| <= GAIN_BOUND [1/s]
DELAY_MAX = 5.0       #: sigma, tau in [0, DELAY_MAX] [s]
KAPPA_MAX = 10.0      #: kappa, kappa_h in [0, KAPPA_MAX] [1/s]
OMEGA_BOUND = 100.0   #: frequencies (--omega, --omega-max) in (0, OMEGA_BOUND] [rad/s]
N_MAX = 100           #: vehicles behind the ego: a chain or ring of at most N_MAX + 1 vehicles
N_VALUES_MAX = 20     #: values of N in one chart (panels)
SIZE_MAX = 1001       #: chart points per axis (a 1001 x 1001 chart takes about a minute per panel)
OMEGAS_MAX = 1000     #: --omega values of one point


@dataclass(frozen=True)
class Bound:
    """lo <= value <= hi (lo < value if ``lo_open``), in ``unit``."""

    lo: float
    hi: float
    lo_open: bool = False
    unit: str = ""

    def text(self) -> str:
        return f"{'(' if self.lo_open else '['}{self.lo:g}, {self.hi:g}] {self.unit}".rstrip()

    def holds(self, v: float) -> bool:
        return (self.lo < v if self.lo_open else self.lo <= v) and v <= self.hi


GAIN = Bound(-GAIN_BOUND, GAIN_BOUND, unit="1/s")
DELAY = Bound(0.0, DELAY_MAX, unit="s")
KAPPA = Bound(0.0, KAPPA_MAX, unit="1/s")
GAMMA = Bound(float(LIMITS["ACC.gamma"].lo), float(LIMITS["ACC.gamma"].hi), unit="s")
#: the analysis bound of every parameter name it widens (module docstring); list gains: each entry
BOUNDS: dict[str, Bound] = {
    "alpha": GAIN, "beta": GAIN, "beta_b": GAIN, "betas": GAIN, "betas_behind": GAIN, "k_v": GAIN, "eta": GAIN,
    "sigma": DELAY, "kappa": KAPPA, "gamma": GAMMA, "d": Bound(0.0, GAIN_BOUND, unit="1/s"),
    "alpha_h": GAIN, "beta_h": GAIN, "tau": DELAY, "kappa_h": KAPPA,
}


def check_value(field: str, value: object, bound: Bound) -> float:
    """``value`` as a float if it is a finite number within ``bound``, else AnalysisError naming ``field``."""
    if isinstance(value, bool) or not isinstance(value, (Real, str)):
        raise AnalysisError(f"{field} = {value!r}: must be a number in {bound.text()}")
    try:
        v = float(value)
    except ValueError:
        raise AnalysisError(f"{field} = {value!r}: must be a number in {bound.text()}") from None
    if not math.isfinite(v) or not bound.holds(v):
        raise AnalysisError(f"{field} = {value!r}: must be a finite number in {bound.text()}")
    return v


def check_n(n: object, field: str = "N", n_max: int = N_MAX) -> int:
    """N must be an integer in [0, n_max] (number of vehicles behind the ego)."""
    if (isinstance(n, bool) or not isinstance(n, (Integral, Real)) or not math.isfinite(float(n))
            or float(n) != int(n) or not 0 <= int(n) <= n_max):
        raise AnalysisError(f"{field} = {n!r}: must be an integer in [0, {n_max}]")
    return int(n)
