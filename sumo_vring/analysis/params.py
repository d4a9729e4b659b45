"""Chain parameters of the stability analysis (paper Sec. 5 and the Appendix table).

The gains and delays default to the controllers' dataclasses (which hold the Appendix table); the range
policy gradients default to the table's "stability charts" row, kappa_H = 0.7 1/s and kappa = 0.6 1/s.
(Linearising the laws themselves at v* = 20 m/s gives kappa = 0.6 1/s and kappa_H = 0.6928 1/s, see
:mod:`sumo_vring.analysis.linearise`.)
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from numbers import Integral, Real

from controllers import ATC, OVM

from sumo_vring.analysis.errors import AnalysisError

KAPPA_H_CHART = 0.7   #: kappa_H of the Appendix table's stability-chart row [1/s]
KAPPA_CHART = 0.6     #: kappa of the Appendix table's stability-chart row [1/s]
OMEGA_MAX = 6.283185307179586  #: upper end of the frequency ranges of the table, 2 pi [rad/s]
V_STAR = 20.0         #: equilibrium speed used for linearising laws [m/s]

_ATC = ATC()
_OVM = OVM()

CONTROLLERS: tuple[str, ...] = ("acc", "atc", "tc", "cc", "human")

#: parameters each controller's chain depends on (the rest are forced: ACC beta_b = 0, TC alpha = 0, ...)
USES: dict[str, tuple[str, ...]] = {
    "acc": ("alpha", "beta", "sigma", "kappa", "alpha_h", "beta_h", "tau", "kappa_h"),
    "atc": ("alpha", "beta", "beta_b", "sigma", "kappa", "alpha_h", "beta_h", "tau", "kappa_h"),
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

    def with_(self, **changes) -> "ChainParams":
        return replace(self, **changes)


PARAM_NAMES: tuple[str, ...] = tuple(f.name for f in fields(ChainParams))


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


def check_n(n: object, field: str = "N") -> int:
    """N must be a non-negative integer (number of human drivers behind the ego)."""
    if isinstance(n, bool) or not isinstance(n, (Integral, Real)) or float(n) != int(n) or int(n) < 0:
        raise AnalysisError(f"{field} = {n!r}: must be a non-negative integer")
    return int(n)


def forced(controller: str, p: ChainParams) -> ChainParams:
    """Apply the controller's special case: ACC beta_b = 0, TC alpha = 0, CC alpha = beta_b = 0 (Sec. 4)."""
    check_controller(controller)
    if controller == "acc":
        return p.with_(beta_b=0.0)
    if controller == "tc":
        return p.with_(alpha=0.0)
    if controller == "cc":
        return p.with_(alpha=0.0, beta_b=0.0)
    return p
