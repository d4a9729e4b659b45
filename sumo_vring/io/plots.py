"""Figures of one run, like the paper's Figs. 1 and 5: speeds, the automated vehicles' headways, energy,
and a time-space diagram for rings. Each panel function draws into a given ``ax`` and returns its artists.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure   # not pyplot: no GUI backend machinery to import (~0.1 s)

from sumo_vring.io.figure_data import FigureData

if TYPE_CHECKING:   # the figure worker draws without the engines and scenarios (io/figure_worker.py)
    from sumo_vring.engines.result import RunResult

#: colours of Fig. 1: lead black, HVs gray, CAV blue, CHV red, AV green
COLOURS = {"lead": "black", "HV": "0.6", "CHV": "tab:red", "AV": "tab:green", "CAV": "tab:blue"}
Z = {"lead": 4, "HV": 1, "CHV": 3, "AV": 2, "CAV": 3}


def _lines(result: RunResult, ax, values: np.ndarray, roles=None):
    artists = []
    for i, (vid, role) in enumerate(zip(result.ids, result.roles)):
        if roles is not None and role not in roles:
            continue
        label = vid if role != "HV" else None
        artists += ax.plot(result.time, values[:, i], color=COLOURS[role], lw=1.4 if role != "HV" else 0.9,
                           zorder=Z[role], label=label)
    return artists


def plot_speeds(result: RunResult, ax):
    """Speed of every vehicle vs time [m/s]."""
    artists = _lines(result, ax, result.speed)
    ax.set_ylabel("speed v [m/s]")
    return artists


def plot_headways(result: RunResult, ax):
    """Headway of the automated vehicles (all vehicles if there are none) [m]."""
    auto = [r for r in result.roles if r in ("AV", "CAV")]
    artists = _lines(result, ax, result.headway, roles=("AV", "CAV") if auto else None)
    ax.set_ylabel("headway h [m]")
    return artists


def plot_energy(result: RunResult, ax):
    """Energy w(t) of every vehicle [kJ/kg]."""
    artists = _lines(result, ax, result.energy / 1000.0)
    ax.set_ylabel("energy w [kJ/kg]")
    return artists


def plot_time_space(result: RunResult, ax, stride: int = 10):
    """Ring time-space diagram: position around the lap vs time, coloured by speed."""
    t = result.time[::stride]
    pos = np.mod(result.position[::stride], result.road_length)
    spd = result.speed[::stride]
    sc = ax.scatter(np.repeat(t, pos.shape[1]), pos.ravel(), c=spd.ravel(), s=0.5, cmap="RdYlGn",
                    vmin=0.0, vmax=max(1.0, float(np.nanmax(result.speed))), rasterized=True)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("position on the ring [m]")
    return [sc]


def save_run_figures(result: RunResult, folder: Path) -> list[Path]:
    """Write ``figure.png`` (speeds, headways, energy) and, for rings, ``time_space.png``."""
    return save_figures(FigureData.of(result), folder)


def warm_up() -> None:
    """Render one text into a small canvas: the fonts and the renderer load before the run's figure needs them
    (the figure worker calls this while the run goes on)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    fig = Figure(figsize=(1, 1))
    ax = fig.subplots()
    ax.set_title("t")
    FigureCanvasAgg(fig).draw()


def save_figures(result: FigureData, folder: Path) -> list[Path]:
    """:func:`save_run_figures` from the run's :class:`~sumo_vring.io.figure_data.FigureData`."""
    folder = Path(folder)
    out = []
    fig = Figure(figsize=(7, 8))
    axes = fig.subplots(3, 1, sharex=True)
    plot_speeds(result, axes[0])
    plot_headways(result, axes[1])
    plot_energy(result, axes[2])
    axes[2].set_xlabel("time t [s]")
    title = f"{result.name} ({result.engine})"
    if result.status != "ok":
        title += f": {result.status} at t = {result.time[-1]:.2f} s"
    axes[0].set_title(title)
    handles, labels = axes[0].get_legend_handles_labels()
    if handles and len(handles) <= 12:
        axes[0].legend(fontsize=7, ncol=4, loc="lower right")
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    out.append(folder / "figure.png")
    fig.savefig(out[-1], dpi=110)
    if result.is_ring:
        fig = Figure(figsize=(7, 4.5))
        ax = fig.subplots()
        art = plot_time_space(result, ax)
        fig.colorbar(art[0], ax=ax, label="speed [m/s]")
        ax.set_title(f"{result.name}: time-space diagram")
        fig.tight_layout()
        out.append(folder / "time_space.png")
        fig.savefig(out[-1], dpi=110)
    return out
