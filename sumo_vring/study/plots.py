"""Figures of the open-highway study (:mod:`sumo_vring.study`), with matplotlib's object API (no pyplot, so
no GUI backend: the Agg canvas), saved as energy_study's figures are (:func:`sumo_vring.energy_study.save_figure`).

* :func:`timespace_figure`: per penetration, seed 1: one panel per lane (track) of the main road, the mean
  speed in each cell (study.CELL_M x study.CELL_S) over road position (vertical) and time (horizontal);
* :func:`travel_time_figure`: the arrived vehicles' travel times per penetration, pooled over the seeds
  (histogram and ECDF);
* :func:`energy_figure`: energy per km [J/kg/km] and throughput [veh/h] versus penetration, mean ± std over
  the ok seeds, each seed a dot.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from sumo_vring.atomic import replacing
from sumo_vring.energy_study import save_figure

#: the colour map of the speed heatmaps (as the ring time-space diagram of plots.py)
CMAP = "RdYlGn"


def _figure(**kw):
    from matplotlib.figure import Figure
    return Figure(**kw)


def _colours(n: int):
    from matplotlib import colormaps
    cmap = colormaps["viridis"]
    return [cmap(0.85 * i / max(1, n - 1)) for i in range(n)]


def timespace_figure(path: Path, grid: tuple[np.ndarray, np.ndarray] | None, *, cell_m: float, cell_s: float,
                     starts: Sequence[float], labels: Sequence[str], title: str) -> None:
    """Speed heatmaps, one panel per lane (track): ``grid`` = (speed sums, sample counts) [tracks, nx, nt] of
    cells ``cell_m`` x ``cell_s``; ``starts`` the road coordinates of the edges (dotted lines)."""
    n = max(1, len(labels))
    fig = _figure(figsize=(9.0, 1.0 + 2.1 * n))
    axes = [fig.add_subplot(n, 1, k + 1) for k in range(n)]
    if grid is None:
        axes[0].text(0.5, 0.5, "seed 1 not run", ha="center", va="center", transform=axes[0].transAxes)
        axes[0].set_title(title)
        save_figure(fig, path)
        return
    sums, counts = grid
    mean = np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)
    _, nx, nt = mean.shape
    x_edges = np.arange(nx + 1) * cell_m
    t_edges = np.arange(nt + 1) * cell_s
    vmax = max(1.0, float(np.nanmax(mean))) if np.isfinite(mean).any() else 1.0
    mesh = None
    for k, ax in enumerate(axes):
        mesh = ax.pcolormesh(t_edges, x_edges, mean[k], cmap=CMAP, vmin=0.0, vmax=vmax, shading="flat",
                             rasterized=True)
        ax.set_facecolor("0.85")         # cells no vehicle of this lane visited
        for start in starts[1:]:
            ax.axhline(start, color="black", lw=0.5, ls=":")
        ax.set_ylabel("position [m]")
        ax.set_title(labels[k], fontsize=8, loc="left")
        if k < n - 1:
            ax.tick_params(labelbottom=False)
    axes[-1].set_xlabel("time [s]")
    axes[0].set_title(title, loc="right", fontsize=9)
    fig.subplots_adjust(left=0.1, right=0.86, top=0.95, bottom=0.06 if n > 2 else 0.15, hspace=0.35)
    cax = fig.add_axes((0.89, 0.15, 0.02, 0.7))
    fig.colorbar(mesh, cax=cax, label="mean speed [m/s]")
    _save_no_tight(fig, path)


def _save_no_tight(fig, path: Path) -> None:
    """A figure laid out by hand (its colour bar axes do not go with tight_layout), saved atomically."""
    with replacing(path) as tmp:
        fig.savefig(tmp, dpi=150)


def travel_time_figure(path: Path, pooled: Mapping[float, np.ndarray], *, title: str) -> None:
    """Histogram and ECDF of the travel times [s] of the arrived vehicles, per penetration (``pooled``)."""
    fig = _figure(figsize=(10.0, 4.0))
    hist, ecdf = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    every = np.concatenate([np.zeros(0), *pooled.values()])
    bins = np.linspace(every.min(), every.max(), 41) if every.size > 1 and every.max() > every.min() else 10
    for (p, t), colour in zip(pooled.items(), _colours(len(pooled))):
        label = f"CAV share {p:g} ({t.size} vehicles)"
        if t.size:
            hist.hist(t, bins=bins, density=True, histtype="step", color=colour, label=label)
            s = np.sort(t)
            ecdf.step(s, np.arange(1, s.size + 1) / s.size, where="post", color=colour, label=label)
    hist.set_xlabel("travel time [s]")
    hist.set_ylabel("density [1/s]")
    ecdf.set_xlabel("travel time [s]")
    ecdf.set_ylabel("fraction of arrived vehicles")
    for ax in (hist, ecdf):
        ax.grid(alpha=0.3)
    if every.size:
        ecdf.legend(fontsize=8, loc="lower right")
    hist.set_title(title, fontsize=9)
    save_figure(fig, path)


def energy_figure(path: Path, rows: Sequence[Mapping[str, Any]], dots: Mapping[str, Sequence[tuple[float, float]]],
                  *, title: str) -> None:
    """Energy per km and throughput versus penetration: ``rows`` (study_summary.csv's) give mean ± std,
    ``dots[metric]`` the (penetration, value) of every ok seed."""
    fig = _figure(figsize=(10.0, 4.0))
    panels = ((fig.add_subplot(1, 2, 1), "energy_per_km", "energy per km [J/kg/km]"),
              (fig.add_subplot(1, 2, 2), "throughput_veh_h", "throughput downstream [veh/h]"))
    pens = np.array([r["penetration"] for r in rows], dtype=float)
    for ax, metric, label in panels:
        mean = np.array([np.nan if r[f"{metric}_mean"] is None else r[f"{metric}_mean"] for r in rows], dtype=float)
        std = np.array([0.0 if r[f"{metric}_std"] is None else r[f"{metric}_std"] for r in rows], dtype=float)
        if dots.get(metric):
            ax.plot(*zip(*dots[metric]), ".", color="0.6", ms=4, label="one seed")
        ax.errorbar(pens, mean, yerr=std, fmt="o-", capsize=4, color="tab:blue", label="mean ± std over seeds")
        ax.set_xlabel("CAV penetration (roles.cav)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    panels[0][0].legend(fontsize=8)
    panels[0][0].set_title(title, fontsize=9)
    save_figure(fig, path)
