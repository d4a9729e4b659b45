"""The energy study's data and figures (Fig. 6): :class:`EnergyMap`, :class:`Savings`, the plot functions that take
them (plus an optional matplotlib ``ax``, returning the artists) and the two PNGs of
``python -m sumo_vring.energy_study``.

Apart from :mod:`sumo_vring.energy_study` (which computes them by sweeps and re-exports every name here), so that
the figure worker (:mod:`sumo_vring.io.figure_worker`) unpickles the data and draws them with numpy and
matplotlib alone, without the sweep machinery, and so that ``python -m sumo_vring.energy_study`` starts that
worker before it imports numpy. matplotlib is imported by the plot functions only.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from sumo_vring.core.atomic import replacing

if TYPE_CHECKING:   # the arrays' type only: importing this module imports neither numpy nor matplotlib
    import numpy as np


@dataclass(frozen=True)
class EnergyMap:
    """Fig. 6 left: arrays [len(beta), len(beta_b)]."""

    beta: np.ndarray             #: [1/s]
    beta_b: np.ndarray           #: [1/s]
    ego_energy: np.ndarray       #: w_0(t_f) [J/kg] (NaN where the run did not finish: see status)
    ego_min_headway: np.ndarray  #: min_t h_0(t) [m]
    status: np.ndarray           #: "ok", "collision", ... per grid point
    point_a: tuple[float, float]  #: (beta, beta_B) of ACC
    point_b: tuple[float, float]  #: (beta, beta_B) of ATC
    engine: str = "batch"


@dataclass(frozen=True)
class Savings:
    """Fig. 6 right: arrays [len(N)]."""

    n: np.ndarray
    ego_energy_acc: np.ndarray   #: w_0(t_f) with ACC [J/kg]
    ego_energy_atc: np.ndarray   #: w_0(t_f) with ATC [J/kg]
    chv_energy_acc: np.ndarray   #: w_-N(t_f) with ACC [J/kg]
    chv_energy_atc: np.ndarray   #: w_-N(t_f) with ATC [J/kg]
    engine: str = "batch"

    @property
    def ego_saving_pct(self) -> np.ndarray:
        """100 (w_ACC - w_ATC) / w_ACC for the ego CAV [%]."""
        return 100.0 * (self.ego_energy_acc - self.ego_energy_atc) / self.ego_energy_acc

    @property
    def chv_saving_pct(self) -> np.ndarray:
        """100 (w_ACC - w_ATC) / w_ACC for the CHV [%]."""
        return 100.0 * (self.chv_energy_acc - self.chv_energy_atc) / self.chv_energy_acc


# ----------------------------------------------------------------------------------------------------------
# plots (matplotlib is imported here only)
def _axes(ax):
    if ax is not None:
        return ax
    from matplotlib.figure import Figure
    return Figure(figsize=(5.5, 4.2)).add_subplot()


def plot_energy_map(m: EnergyMap, ax=None, *, quantity: str = "ego_energy", levels: int = 20):
    """Filled contours of ``quantity`` ("ego_energy" or "ego_min_headway") over (beta_B, beta), with
    points A and B marked. Returns (contour set, colorbar, [marker artists])."""
    ax = _axes(ax)
    z = getattr(m, quantity)
    cs = ax.contourf(m.beta_b, m.beta, z, levels=levels, cmap="viridis" if quantity == "ego_energy" else "magma")
    cbar = ax.figure.colorbar(cs, ax=ax)
    cbar.set_label(r"$w_0(t_{\rm f})$ [J/kg]" if quantity == "ego_energy" else r"$\min_t h_0(t)$ [m]")
    marks = []
    for (beta, beta_b), label in ((m.point_a, "A (ACC)"), (m.point_b, "B (ATC)")):
        marks += ax.plot([beta_b], [beta], "o", color="white", mec="black", ms=7)
        marks.append(ax.annotate(label, (beta_b, beta), xytext=(6, 6), textcoords="offset points",
                                 color="white", fontweight="bold"))
    ax.set_xlabel(r"$\beta_{\rm B}$ [1/s]")
    ax.set_ylabel(r"$\beta$ [1/s]")
    ax.set_title("ego CAV energy" if quantity == "ego_energy" else "ego CAV minimum headway")
    return cs, cbar, marks


def plot_savings(s: Savings, ax=None):
    """Relative saving of ATC over ACC [%] versus N for the ego CAV and the CHV. Returns the lines."""
    ax = _axes(ax)
    lines = ax.plot(s.n, s.ego_saving_pct, "o-", label="ego CAV")
    lines += ax.plot(s.n, s.chv_saving_pct, "s-", label="CHV")
    ax.axhline(0.0, color="grey", lw=0.8)
    ax.set_xlabel("N (CHV position behind the CAV)")
    ax.set_ylabel(r"energy saving $100 (w_{\rm ACC} - w_{\rm ATC}) / w_{\rm ACC}$ [%]")
    ax.set_xticks(s.n[:: max(1, len(s.n) // 10)])
    ax.grid(alpha=0.3)
    ax.legend()
    return lines


def render(fig, path: str | Path) -> None:
    """The figure laid out tight, as a 150 dpi PNG written to ``path`` in place."""
    fig.tight_layout()
    fig.savefig(path, dpi=150)


def save_figure(fig, path: Path) -> None:
    """:func:`render` into ``path`` atomically (a temporary file renamed over it)."""
    with replacing(path) as tmp:
        render(fig, tmp)


#: the study's two figures: size [in], resolution [dpi] and margins (fractions of the figure). Their texts are
#: the same for every study (labels, titles, ticks of a fixed grid), so the margins are fixed where
#: :func:`render`'s ``tight_layout`` would put them: measuring every text for that layout took ~40 % of drawing
#: energy_map.png (tests/test_energy_study.py checks that every text stays inside the figure)
MAP_SIZE, SAVINGS_SIZE, DPI = (11.0, 4.2), (5.5, 4.2), 150
#: their PNG encoding: zlib level 1, not Pillow's 6 (energy_map.png 110 kB instead of 93 kB, the same pixels;
#: encoding took 25 ms instead of 80 ms, the largest part of drawing it after the layout)
PNG = {"compress_level": 1}
MAP_MARGINS = {"left": 0.06, "right": 0.96, "bottom": 0.14, "top": 0.915, "wspace": 0.18}
SAVINGS_MARGINS = {"left": 0.15, "right": 0.97, "bottom": 0.14, "top": 0.96}


def map_figure(m: EnergyMap):
    """The figure of energy_map.png: energy and minimum headway over the gains (a matplotlib Figure)."""
    from matplotlib.figure import Figure
    fig = Figure(figsize=MAP_SIZE)
    fig.subplots_adjust(**MAP_MARGINS)
    plot_energy_map(m, fig.add_subplot(1, 2, 1))
    plot_energy_map(m, fig.add_subplot(1, 2, 2), quantity="ego_min_headway")
    return fig


def savings_figure(s: Savings):
    """The figure of savings.png (a matplotlib Figure)."""
    from matplotlib.figure import Figure
    fig = Figure(figsize=SAVINGS_SIZE)
    fig.subplots_adjust(**SAVINGS_MARGINS)
    plot_savings(s, fig.add_subplot())
    return fig


def draw_map_figure(m: EnergyMap, path: str | Path) -> None:
    """energy_map.png (:func:`map_figure`) into ``path``, written in place (a :class:`sumo_vring.energy_study.Staged`
    temporary file, removed on any failure; also the figure worker's job: :mod:`sumo_vring.io.figure_worker`, a
    process that may be ended mid-way)."""
    map_figure(m).savefig(path, dpi=DPI, pil_kwargs=PNG)


def draw_savings_figure(s: Savings, path: str | Path) -> None:
    """savings.png (:func:`savings_figure`) into ``path``, written in place (as :func:`draw_map_figure`)."""
    savings_figure(s).savefig(path, dpi=DPI, pil_kwargs=PNG)


def draw_figures(m: EnergyMap, s: Savings, map_png: str | Path, savings_png: str | Path) -> None:
    """Both figures in this process: :func:`draw_map_figure` and :func:`draw_savings_figure`."""
    draw_map_figure(m, map_png)
    draw_savings_figure(s, savings_png)


#: the figure worker's jobs of this study's figures
MAP_FIGURE_JOB = "sumo_vring.energy_figures:draw_map_figure"
SAVINGS_FIGURE_JOB = "sumo_vring.energy_figures:draw_savings_figure"
