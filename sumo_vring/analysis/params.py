"""Chain parameters of the stability analysis (paper Sec. 5 and the Appendix table).

The gains and delays default to the controllers' dataclasses (which hold the Appendix table); the range
policy gradients default to the table's "stability charts" row, kappa_H = 0.7 1/s and kappa = 0.6 1/s.
(Linearising the laws themselves at v* = 20 m/s gives kappa = 0.6 1/s and kappa_H = 0.6928 1/s, see
:mod:`sumo_vring.analysis.linearise`.)

Bounds of the analysis (:data:`BOUNDS`, checked by :func:`check_value`; wider than the simulation's, since a
linear analysis may take negative gains, e.g. Fig. 7's point E at alpha = -0.25 1/s): gains alpha, beta,
beta_B, alpha_H, beta_H in [-10, 10] 1/s; delays sigma, tau in [0, 5] s (tau = 0: no delay); range-policy gradients kappa,
kappa_H in [0, 10] 1/s; the acceleration feedback gamma of ACC/ATC in [0, 1] s, the simulation's bound
(controllers/validate.py LIMITS: at 1 a ring of such vehicles is neutral-unstable). Sizes (:data:`N_MAX`, ...): at most N_MAX = 100 vehicles behind the ego (a chain or
ring of at most 101 vehicles).

Convention at alpha = 0. A law with a headway term (ACC, ATC, a human driver) whose headway coefficient
c_h = alpha kappa vanishes (alpha = 0 or kappa = 0) has a marginal root s = 0: its headway is a neutral mode
(eq. ATC_plant_1, the s = 0 plant boundary; alpha_H = 0 for a human driver). Such a point is on the plant
stability boundary: not plant stable, its rightmost root is s = 0 unless another root lies further right.
TC and CC have no headway term (alpha is not a gain of theirs); their plant stability is that of the speeds,
with the s = 0 boundary beta = 0 (:mod:`sumo_vring.analysis.boundaries`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from numbers import Integral, Real

from controllers import ATC, OVM
from controllers.validate import LIMITS

from sumo_vring.analysis.errors import AnalysisError

KAPPA_H_CHART = 0.7   #: kappa_H of the Appendix table's stability-chart row [1/s]
KAPPA_CHART = 0.6     #: kappa of the Appendix table's stability-chart row [1/s]
OMEGA_MAX = 6.283185307179586  #: upper end of the frequency ranges of the table, 2 pi [rad/s]
V_STAR = 20.0         #: equilibrium speed used for linearising laws [m/s]

GAIN_BOUND = 10.0     #: |alpha|, |beta|, |beta_B|, |alpha_H|, |beta_H| <= GAIN_BOUND [1/s]
DELAY_MAX = 5.0       #: sigma, tau in [0, DELAY_MAX] [s]
KAPPA_MAX = 10.0      #: kappa, kappa_H in [0, KAPPA_MAX] [1/s]
OMEGA_BOUND = 100.0   #: frequencies (--omega, --omega-max) in (0, OMEGA_BOUND] [rad/s]
N_MAX = 100           #: vehicles behind the ego: a chain or ring of at most N_MAX + 1 vehicles
N_VALUES_MAX = 20     #: values of N in one chart (panels)
SIZE_MAX = 1001       #: chart points per axis (a 1001 x 1001 chart takes about a minute per panel)
OMEGAS_MAX = 1000     #: --omega values of one point

_ATC = ATC()
_OVM = OVM()

CONTROLLERS: tuple[str, ...] = ("acc", "atc", "tc", "cc", "human")

#: parameters each controller's chain depends on (the rest are forced: ACC beta_b = 0, TC alpha = 0, ...)
USES: dict[str, tuple[str, ...]] = {
    "acc": ("alpha", "beta", "sigma", "kappa", "alpha_h", "beta_h", "tau", "kappa_h", "gamma"),
    "atc": ("alpha", "beta", "beta_b", "sigma", "kappa", "alpha_h", "beta_h", "tau", "kappa_h", "gamma"),
    "tc": ("beta", "beta_b", "sigma", "alpha_h", "beta_h", "tau", "kappa_h"),
    "cc": ("beta", "sigma", "alpha_h", "beta_h", "tau", "kappa_h"),
    "human": ("alpha_h", "beta_h", "tau", "kappa_h"),
}


@dataclass(frozen=True)
class ChainParams:
    """Ego CAV (index 0) followed by N identical human drivers; vehicle -N is connected for ATC/TC.

    Gains in 1/s, delays in s. Fields may be numpy arrays (broadcast together) for charts.
    """

    alpha: object = _ATC.alpha      #: headway gain of the ego [1/s]
    beta: object = _ATC.beta        #: speed gain on the vehicle ahead [1/s]
    beta_b: object = _ATC.beta_b    #: gain on the connected vehicle -N [1/s]
    sigma: object = _ATC.sigma      #: ego delay [s]
    kappa: object = KAPPA_CHART     #: ego range-policy gradient V'(h*) [1/s]
    alpha_h: object = _OVM.alpha    #: human headway gain [1/s]
    beta_h: object = _OVM.beta      #: human speed-difference gain [1/s]
    tau: object = _OVM.tau          #: human delay [s]
    kappa_h: object = KAPPA_H_CHART  #: human range-policy gradient V_H'(h*) [1/s]
    gamma: object = _ATC.gamma      #: ego acceleration feedback on the vehicle ahead, u += gamma a_1 [s]

    def with_(self, **changes) -> "ChainParams":
        return replace(self, **changes)


PARAM_NAMES: tuple[str, ...] = tuple(f.name for f in fields(ChainParams))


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


_GAIN = Bound(-GAIN_BOUND, GAIN_BOUND, unit="1/s")
_DELAY = Bound(0.0, DELAY_MAX, unit="s")
_KAPPA = Bound(0.0, KAPPA_MAX, unit="1/s")
_GAMMA = Bound(float(LIMITS["ACC.gamma"].lo), float(LIMITS["ACC.gamma"].hi), unit="s")
#: allowed values of every chain parameter
BOUNDS: dict[str, Bound] = {"alpha": _GAIN, "beta": _GAIN, "beta_b": _GAIN, "sigma": _DELAY, "kappa": _KAPPA,
                            "alpha_h": _GAIN, "beta_h": _GAIN, "tau": _DELAY, "kappa_h": _KAPPA,
                            "gamma": _GAMMA}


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


def check_params(p: ChainParams, field=lambda name: name) -> ChainParams:
    """Every scalar field of ``p`` within :data:`BOUNDS` (array fields, the axes of a chart, are left alone)."""
    for name in PARAM_NAMES:
        value = getattr(p, name)
        if isinstance(value, (Real, str)) or getattr(value, "ndim", 1) == 0:
            check_value(field(name), value if isinstance(value, (Real, str)) else float(value), BOUNDS[name])
    return p


def has_headway_term(controller: str) -> bool:
    """Whether the ego's law has a headway gain (ACC, ATC, human); TC and CC have none (see the docstring)."""
    return check_controller(controller) in ("acc", "atc", "human")


def check_controller(controller: str) -> str:
    if controller not in CONTROLLERS:
        raise AnalysisError(f"controller = {controller!r}: must be one of {', '.join(CONTROLLERS)}")
    return controller


def check_param(controller: str, name: str) -> str:
    """The parameter must exist and be one the controller's chain depends on."""
    check_controller(controller)
    if name not in PARAM_NAMES:
        raise AnalysisError(f"plane parameter {name!r}: unknown; allowed: {', '.join(USES[controller])}")
    if name not in USES[controller]:
        raise AnalysisError(f"plane parameter {name!r}: controller {controller!r} has no such parameter; "
                            f"allowed: {', '.join(USES[controller])}")
    return name


def check_uses(controller: str, names, flag=lambda name: name) -> None:
    """Every parameter in ``names`` must be one the controller's chain depends on (:data:`USES`)."""
    check_controller(controller)
    for name in names:
        if name not in USES[controller]:
            raise AnalysisError(f"{flag(name)}: controller {controller!r} has no parameter {name}; "
                                f"it has {', '.join(USES[controller])}")


def check_n(n: object, field: str = "N", n_max: int = N_MAX) -> int:
    """N must be an integer in [0, n_max] (number of human drivers behind the ego)."""
    if (isinstance(n, bool) or not isinstance(n, (Integral, Real)) or not math.isfinite(float(n))
            or float(n) != int(n) or not 0 <= int(n) <= n_max):
        raise AnalysisError(f"{field} = {n!r}: must be an integer in [0, {n_max}]")
    return int(n)


def forced(controller: str, p: ChainParams) -> ChainParams:
    """Apply the controller's special case: ACC beta_b = 0, TC alpha = 0, CC alpha = beta_b = 0 (Sec. 4);
    gamma (acceleration feedback) only for ACC and ATC."""
    check_controller(controller)
    if controller == "acc":
        return p.with_(beta_b=0.0)
    if controller == "tc":
        return p.with_(alpha=0.0, gamma=0.0)
    if controller == "cc":
        return p.with_(alpha=0.0, beta_b=0.0, gamma=0.0)
    if controller == "human":
        return p.with_(gamma=0.0)
    return p
