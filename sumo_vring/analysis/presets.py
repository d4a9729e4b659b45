"""Chart presets regenerating the paper's Figs. 7 and 8 (parameter ranges in 1/s)."""

from __future__ import annotations

from dataclasses import dataclass

#: default axis ranges [1/s] of each sweepable parameter (gains); delays in s, gradients in 1/s
PLANES: dict[str, tuple[float, float]] = {
    "alpha": (0.0, 2.0), "beta": (0.0, 2.0), "beta_b": (0.0, 1.0), "sigma": (0.0, 1.5),
    "kappa": (0.1, 1.5), "alpha_h": (0.0, 2.0), "beta_h": (0.0, 2.0), "tau": (0.0, 1.5), "kappa_h": (0.1, 1.5),
}

GRID = 201            #: points per axis
FIXED_ALPHA = 0.1     #: "a fixed, reasonably small gain alpha" for the ATC (beta, beta_B) row [1/s]


@dataclass(frozen=True)
class Panel:
    controller: str
    plane: tuple[str, str]
    n: int
    fixed: tuple[tuple[str, float], ...] = ()


@dataclass(frozen=True)
class Preset:
    name: str
    rows: tuple[tuple[Panel, ...], ...]
    description: str


PRESETS: dict[str, Preset] = {
    "fig7": Preset("fig7", ((Panel("acc", ("beta", "alpha"), 0),),),
                   "Fig. 7: ACC without the traffic behind (N = 0), (beta, alpha) plane"),
    "fig8": Preset("fig8", (
        tuple(Panel("acc", ("beta", "alpha"), n) for n in (1, 2, 3, 4)),
        tuple(Panel("atc", ("beta", "alpha"), n) for n in (1, 2, 3, 4)),
        tuple(Panel("atc", ("beta", "beta_b"), n, (("alpha", FIXED_ALPHA),)) for n in (1, 2, 3, 4)),
        tuple(Panel("tc", ("beta", "beta_b"), n) for n in (1, 4, 7, 10)),
    ), "Fig. 8: ACC (beta, alpha); ATC (beta, alpha); ATC (beta, beta_B) at fixed alpha; TC (beta, beta_B)"),
}
