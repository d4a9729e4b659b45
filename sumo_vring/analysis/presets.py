"""Chart presets regenerating the paper's Figs. 7 and 8 (parameter ranges in 1/s).

Every panel is ``law_chain(controller, n, {**paper_chart(controller), **fixed, axes})``: the paper's charts
take the Appendix table's chart row (:data:`sumo_vring.analysis.laws.PAPER_CHART`: kappa_H = 0.7, kappa =
0.6 1/s), not the laws' own gradients at v*.
"""

from __future__ import annotations

from dataclasses import dataclass

from sumo_vring.analysis.laws import PAPER_CHART, paper_chart, split_key  # noqa: F401  (the preset's values)
from sumo_vring.analysis.stability import (PLANT_UNSTABLE_COMPLEX, PLANT_UNSTABLE_REAL, STRING_STABLE,
                                           STRING_UNSTABLE_OMEGA, STRING_UNSTABLE_OMEGA0)

#: default axis ranges [1/s] of each sweepable parameter (gains); delays and gamma in s, gradients in 1/s
PLANES: dict[str, tuple[float, float]] = {
    "alpha": (0.0, 2.0), "beta": (0.0, 2.0), "beta_b": (0.0, 1.0), "sigma": (0.0, 1.5),
    "kappa": (0.1, 1.5), "alpha_h": (0.0, 2.0), "beta_h": (0.0, 2.0), "tau": (0.0, 1.5), "kappa_h": (0.1, 1.5),
    "gamma": (0.0, 1.0),
}

DEFAULT_RANGE = (0.0, 2.0)   #: axis range of a parameter PLANES does not name (e.g. betas[1])


def plane_range(name: str) -> tuple[float, float]:
    """The default axis range of a parameter (``betas[1]``: that of ``beta``)."""
    base, index = split_key(name)
    if base in ("betas", "betas_behind"):
        base = "beta" if base == "betas" else "beta_b"
    return PLANES.get(base, DEFAULT_RANGE)


GRID = 201            #: points per axis
FIXED_ALPHA = 0.1     #: "a fixed, reasonably small gain alpha" for the ATC (beta, beta_B) row [1/s]


@dataclass(frozen=True)
class Panel:
    controller: str
    plane: tuple[str, str]
    n: int
    fixed: tuple[tuple[str, float], ...] = ()
    xlim: tuple[float, float] | None = None   #: axis range of plane[0]; None: PLANES
    ylim: tuple[float, float] | None = None   #: axis range of plane[1]; None: PLANES

    def limits(self) -> tuple[tuple[float, float], tuple[float, float]]:
        return self.xlim or plane_range(self.plane[0]), self.ylim or plane_range(self.plane[1])

    def values(self, given: dict | None = None) -> dict:
        """The panel's fixed values: the paper's chart row, then ``given``, then the preset's own."""
        return {**paper_chart(self.controller), **(given or {}), **dict(self.fixed)}


@dataclass(frozen=True)
class ChartPoint:
    """A marked point of a chart: its letter, its coordinates in the panel's plane, and what it shows."""

    letter: str
    x: float
    y: float
    regime: str          #: the regime it must lie in (stability.PointResult.regime)
    roots: bool          #: draw its characteristic roots
    gain: bool           #: draw its |G(i omega)|


@dataclass(frozen=True)
class Preset:
    name: str
    rows: tuple[tuple[Panel, ...], ...]
    description: str
    points: tuple[ChartPoint, ...] = ()   #: marked on the first panel, analysed and drawn (Fig. 7)


#: Fig. 7's points A-E in the (beta, alpha) plane [1/s] of ACC, N = 0, table parameters. Picked from the
#: computed classification (26 x 26 map of stability.analyse on [-0.5, 2]^2, every 3 x 3 neighbourhood at
#: +-0.05 1/s in the same regime); tests/analysis/test_plots_cli.py asserts each regime. Real roots cross
#: only through s = 0, i.e. alpha kappa = 0, so E needs alpha < 0 and the Fig. 7 chart extends below 0.
FIG7_POINTS = (
    ChartPoint("A", 1.6, 1.5, PLANT_UNSTABLE_COMPLEX, roots=True, gain=False),
    ChartPoint("B", 0.1, 0.4, STRING_UNSTABLE_OMEGA0, roots=False, gain=True),
    ChartPoint("C", 0.55, 0.5, STRING_STABLE, roots=True, gain=True),
    ChartPoint("D", 1.2, 0.4, STRING_UNSTABLE_OMEGA, roots=False, gain=True),
    ChartPoint("E", 1.0, -0.25, PLANT_UNSTABLE_REAL, roots=True, gain=False),
)
FIG7_LIMITS = (-0.5, 2.0)   #: beta and alpha range of Fig. 7 [1/s]


PRESETS: dict[str, Preset] = {
    "fig7": Preset("fig7", ((Panel("acc", ("beta", "alpha"), 0, (), FIG7_LIMITS, FIG7_LIMITS),),),
                   "Fig. 7: ACC without the traffic behind (N = 0), (beta, alpha) plane; roots of A, C, E and "
                   "|G(i omega)| of B, C, D", FIG7_POINTS),
    "fig8": Preset("fig8", (
        tuple(Panel("acc", ("beta", "alpha"), n) for n in (1, 2, 3, 4)),
        tuple(Panel("atc", ("beta", "alpha"), n) for n in (1, 2, 3, 4)),
        tuple(Panel("atc", ("beta", "beta_b"), n, (("alpha", FIXED_ALPHA),)) for n in (1, 2, 3, 4)),
        tuple(Panel("tc", ("beta", "beta_b"), n) for n in (1, 4, 7, 10)),
    ), "Fig. 8: ACC (beta, alpha); ATC (beta, alpha); ATC (beta, beta_B) at fixed alpha; TC (beta, beta_B)"),
}
