"""Figures of the open-highway study (:mod:`sumo_vring.study`), with matplotlib's object API (no pyplot, so
no GUI backend: the Agg canvas), saved as energy_study's figures are (:func:`sumo_vring.energy_figures.save_figure`).

* :func:`timespace_figure`: per penetration, seed 1: one panel per lane (track) of the main road, the mean
  speed in each cell (study.CELL_M x study.CELL_S) over road position (vertical) and time (horizontal);
* :func:`travel_time_figure`: the arrived vehicles' travel times per penetration, pooled over the seeds
  (histogram and ECDF);
* :func:`energy_figure`: energy per km [J/kg/km] and throughput [veh/h] versus penetration, mean ± the 95 %
  interval over the ok seeds, each seed a dot;
* :func:`tradeoff_figure`: throughput against energy per km (and SUMO's fuel per km), each point a setting
  (CAV parameters and share), mean ± 95 % interval both ways, the 0 % baseline and the configuration as
  written marked.

Colours are colour-blind safe: the heatmaps use viridis (one scale for every heatmap of a study:
:func:`common_speed_scale`), the lines and markers the Okabe-Ito palette. Every title names the CAV law and
its parameters.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from sumo_vring.core.atomic import replacing
from sumo_vring.energy_figures import save_figure

#: the colour map of the speed heatmaps: perceptually uniform and colour-blind safe
CMAP = "viridis"
#: Okabe & Ito's colour-blind-safe palette (black first), for lines and markers
OKABE_ITO = ("#000000", "#E69F00", "#56B4E9", "#009E73", "#F0E442", "#0072B2", "#D55E00", "#CC79A7")


def _figure(**kw):
    from matplotlib.figure import Figure
    return Figure(**kw)


def _colours(n: int):
    return [OKABE_ITO[i % len(OKABE_ITO)] for i in range(n)]


def _mean(grid):
    sums, counts = grid
    return np.where(counts > 0, sums / np.maximum(counts, 1), np.nan)


def common_speed_scale(grids: Sequence[tuple[np.ndarray, np.ndarray] | None]) -> float:
    """The top of the one colour scale of a study's heatmaps: the largest cell mean speed of any of them [m/s]
    (at least 1)."""
    tops = [float(np.nanmax(_mean(g))) for g in grids if g is not None and np.isfinite(_mean(g)).any()]
    return max([1.0] + tops)


def timespace_figure(path: Path, grid: tuple[np.ndarray, np.ndarray] | None, *, cell_m: float, cell_s: float,
                     starts: Sequence[float], labels: Sequence[str], title: str, edges: Sequence[str] = (),
                     merges: Sequence[str] = (), vmax: float | None = None) -> None:
    """Speed heatmaps, one panel per lane (track): ``grid`` = (speed sums, sample counts) [tracks, nx, nt] of
    cells ``cell_m`` x ``cell_s``; ``starts`` the road coordinates of the edges (dotted lines, named by
    ``edges``; the edges in ``merges`` start with a dashed line: another edge joins there); colours from 0 to
    ``vmax`` [m/s] (default: this grid's top; give :func:`common_speed_scale` to compare figures)."""
    n = max(1, len(labels))
    fig = _figure(figsize=(9.0, 1.0 + 2.1 * n))
    axes = [fig.add_subplot(n, 1, k + 1) for k in range(n)]
    if grid is None:
        axes[0].text(0.5, 0.5, "seed 1 not run", ha="center", va="center", transform=axes[0].transAxes)
        axes[0].set_title(title)
        save_figure(fig, path)
        return
    mean = _mean(grid)
    _, nx, nt = mean.shape
    x_edges = np.arange(nx + 1) * cell_m
    t_edges = np.arange(nt + 1) * cell_s
    if vmax is None:
        vmax = common_speed_scale([grid])
    mesh = None
    for k, ax in enumerate(axes):
        mesh = ax.pcolormesh(t_edges, x_edges, mean[k], cmap=CMAP, vmin=0.0, vmax=vmax, shading="flat",
                             rasterized=True)
        ax.set_facecolor("0.85")         # cells no vehicle of this lane visited
        for i, start in enumerate(starts):
            merge = i < len(edges) and edges[i] in merges
            if i > 0:
                ax.axhline(start, color=OKABE_ITO[6] if merge else "white", lw=1.2 if merge else 0.6,
                           ls="--" if merge else ":")
            if i < len(edges) and k == 0:
                ax.annotate(f"{edges[i]}{' (merge)' if merge else ''}", xy=(1.0, start), xycoords=("axes fraction",
                            "data"), xytext=(3, 2), textcoords="offset points", fontsize=7, va="bottom")
        ax.set_ylabel("position [m]")
        ax.set_title(labels[k], fontsize=8, loc="left")
        if k < n - 1:
            ax.tick_params(labelbottom=False)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(title, fontsize=8)
    fig.subplots_adjust(left=0.1, right=0.8, top=0.9 if n > 2 else 0.8, bottom=0.06 if n > 2 else 0.15, hspace=0.35)
    cax = fig.add_axes((0.9, 0.15, 0.02, 0.7))
    fig.colorbar(mesh, cax=cax, label="mean speed [m/s]")
    _save_no_tight(fig, path)


def _save_no_tight(fig, path: Path) -> None:
    """A figure laid out by hand (its colour bar axes do not go with tight_layout), saved atomically."""
    with replacing(path) as tmp:
        fig.savefig(tmp, dpi=150)


def travel_time_figure(path: Path, pooled: Mapping[str, np.ndarray], *, title: str) -> None:
    """Histogram and ECDF of the travel times [s] of the arrived vehicles, per setting (``pooled``: its label ->
    the travel times)."""
    fig = _figure(figsize=(10.0, 4.0))
    hist, ecdf = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    every = np.concatenate([np.zeros(0), *pooled.values()])
    bins = np.linspace(every.min(), every.max(), 41) if every.size > 1 and every.max() > every.min() else 10
    for (name, t), colour in zip(pooled.items(), _colours(len(pooled))):
        label = f"{name} ({t.size} vehicles)"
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
        ecdf.legend(fontsize=6, loc="lower right")
    fig.suptitle(title, fontsize=8)
    save_figure(fig, path)


def energy_figure(path: Path, rows: Sequence[Mapping[str, Any]], dots: Mapping[str, Sequence[tuple[float, float]]],
                  *, title: str) -> None:
    """Energy per km and throughput versus penetration: ``rows`` (study_summary.csv's) give mean ± the 95 %
    interval, ``dots[metric]`` the (penetration, value) of every ok seed."""
    fig = _figure(figsize=(10.0, 4.2))
    panels = ((fig.add_subplot(1, 2, 1), "energy_per_km", "energy per km [J/kg/km]"),
              (fig.add_subplot(1, 2, 2), "throughput_veh_h", "throughput [veh/h]"))
    rows = [r for r in rows if r["penetration"] is not None]
    pens = np.array([r["penetration"] for r in rows], dtype=float)
    for ax, metric, label in panels:
        mean = np.array([np.nan if r[f"{metric}_mean"] is None else r[f"{metric}_mean"] for r in rows], dtype=float)
        ci = np.array([0.0 if r.get(f"{metric}_ci95") is None else r[f"{metric}_ci95"] for r in rows], dtype=float)
        if dots.get(metric):
            ax.plot(*zip(*dots[metric]), ".", color="0.6", ms=4, label="one seed")
        order = np.argsort(pens, kind="stable")
        ax.errorbar(pens[order], mean[order], yerr=ci[order], fmt="o-", capsize=4, color=OKABE_ITO[5],
                    label="mean ± 95 % CI over seeds")
        ax.set_xlabel("CAV penetration (roles.cav)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    panels[0][0].legend(fontsize=8)
    fig.suptitle(title, fontsize=8)
    save_figure(fig, path)


def tradeoff_figure(path: Path, rows: Sequence[Mapping[str, Any]], *, label, title: str,
                    emissions: bool = False) -> None:
    """Throughput [veh/h] (x) against the paper's energy per km [J/kg/km] (y; with ``emissions`` a second panel:
    SUMO's fuel per km [g/km]): one point per summary row (a setting and CAV share), mean ± 95 % interval both
    ways; the 0 % rows are black stars, the configuration as written a diamond (in the fuel panel; its
    energy is not computed, so in the energy panel its throughput is a dashed vertical line)."""
    fig = _figure(figsize=(11.0 if emissions else 6.5, 5.0))
    panels = [(fig.add_subplot(1, 2 if emissions else 1, 1), "energy_per_km", "energy per km [J/kg/km]")]
    if emissions:
        panels.append((fig.add_subplot(1, 2, 2), "fuel_g_per_km", "SUMO fuel per km [g/km]"))
    val = lambda r, m: (np.nan if r.get(f"{m}_mean") is None else r[f"{m}_mean"],
                        0.0 if r.get(f"{m}_ci95") is None else r[f"{m}_ci95"])
    driven = [r for r in rows if r["penetration"] is not None and r["penetration"] > 0]
    colours = {id(r): c for r, c in zip(driven, _colours(len(driven) + 1)[1:])}
    for ax, metric, ylabel in panels:
        for r in rows:
            x, dx = val(r, "throughput_veh_h")
            y, dy = val(r, metric)
            if not np.isfinite(x):
                continue
            if r["penetration"] is None:
                if np.isfinite(y):
                    ax.errorbar([x], [y], xerr=[dx], yerr=[dy], fmt="D", color=OKABE_ITO[7], ms=8, capsize=3,
                                label=label(r))
                else:
                    ax.axvline(x, color=OKABE_ITO[7], ls="--", lw=1, label=f"{label(r)} (throughput)")
                continue
            if not np.isfinite(y):
                continue
            base = r["penetration"] == 0
            ax.errorbar([x], [y], xerr=[dx], yerr=[dy], fmt="*" if base else "o", ms=12 if base else 6,
                        color=OKABE_ITO[0] if base else colours.get(id(r), OKABE_ITO[5]), capsize=3,
                        label=label(r) + (" (baseline)" if base else ""))
        ax.set_xlabel("throughput [veh/h]  (right: more)")
        ax.set_ylabel(f"{ylabel}  (down: less)")
        ax.grid(alpha=0.3)
    handles, names = panels[0][0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, names, fontsize=6, loc="lower center", ncol=2, frameon=False)
    fig.suptitle(title, fontsize=8)
    n = len(handles)
    fig.subplots_adjust(bottom=min(0.5, 0.14 + 0.025 * ((n + 1) // 2)), top=0.86)
    with replacing(path) as tmp:
        fig.savefig(tmp, dpi=150)
