"""Matplotlib drawing of charts, roots and |G(i w)| (imported only by the CLI / plot callers).

Colours as in the paper's Fig. 7: plant-stable region light gray bounded by red (dashed s = 0, solid
s = +-i Omega); string-stable region dark gray bounded by blue; omega > 0 string curves coloured by K.
"""

from __future__ import annotations

import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from sumo_vring.analysis.boundaries import Curve  # noqa: E402
from sumo_vring.analysis.charts import STRING_STABLE, STRING_UNSTABLE, ChartGrid  # noqa: E402
from sumo_vring.core.atomic import replacing  # noqa: E402

LIGHT, DARK = "0.85", "0.55"
LABELS = {"alpha": r"$\alpha$ [1/s]", "beta": r"$\beta$ [1/s]", "beta_b": r"$\beta_B$ [1/s]",
          "alpha_h": r"$\alpha_H$ [1/s]", "beta_h": r"$\beta_H$ [1/s]", "sigma": r"$\sigma$ [s]",
          "tau": r"$\tau$ [s]", "kappa": r"$\kappa$ [1/s]", "kappa_h": r"$\kappa_H$ [1/s]"}


def draw_chart(grid: ChartGrid, curves: list[Curve] = (), ax=None, title: str | None = None):
    """Shade the classification and overlay the closed-form curves; returns the axes."""
    ax = ax or plt.gca()
    c = grid.classes
    ext = (grid.x[0], grid.x[-1], grid.y[0], grid.y[-1])
    img = np.ones(c.shape + (3,))
    img[c >= STRING_UNSTABLE] = float(LIGHT)
    img[c == STRING_STABLE] = float(DARK)
    ax.imshow(img, origin="lower", extent=ext, aspect="auto", interpolation="nearest")
    cmap = plt.get_cmap("hsv")
    for cv in curves:
        style = {"plant0": dict(color="r", ls="--"), "plant": dict(color="r", ls="-"),
                 "string0": dict(color="b", ls="--"), "ring": dict(color="m", ls=":")}.get(
            cv.kind, dict(color=cmap(cv.k / (2 * np.pi)), ls="-", lw=0.6))
        ax.plot(cv.x, cv.y, **style)
    ax.contour(grid.x, grid.y, (c == STRING_STABLE).astype(float), levels=[0.5], colors="b", linewidths=1.2)
    ax.set_xlim(ext[:2])
    ax.set_ylim(ext[2:])
    ax.set_xlabel(LABELS.get(grid.plane[0], grid.plane[0]))
    ax.set_ylabel(LABELS.get(grid.plane[1], grid.plane[1]))
    ax.set_title(title or f"{grid.controller.upper()}, N = {grid.n}")
    return ax


IM_VIEW = 15.0   #: default |Im s| window of the root plots [rad/s] (the delay's root chain runs to infinity)


def draw_roots(roots, ax=None, title: str = "characteristic roots", im_max: float | None = IM_VIEW):
    """Roots (Im >= 0 of each pair, mirrored here) in the complex plane [1/s]; Re s > 0 shaded.

    ``im_max``: show |Im s| <= im_max [rad/s] (None: all roots)."""
    ax = ax or plt.gca()
    r = np.asarray(roots, dtype=complex)
    r = np.concatenate([r, np.conj(r[r.imag > 0])])
    ax.plot(r.real, r.imag, "kx")
    ax.axvline(0.0, color="0.5", lw=0.8)
    ax.axhline(0.0, color="0.5", lw=0.5)
    shown = r if im_max is None else r[np.abs(r.imag) <= im_max]
    if shown.size:
        lo, hi = min(shown.real.min(), -0.5), max(shown.real.max(), 0.5)
        pad = 0.1 * (hi - lo)
        ax.set_xlim(lo - pad, hi + pad)
        ax.axvspan(0.0, hi + pad, color="r", alpha=0.08, lw=0)
    if im_max is not None:
        ax.set_ylim(-im_max, im_max)
    ax.set_xlabel(r"Re $s$ [1/s]")
    ax.set_ylabel(r"Im $s$ [rad/s]")
    ax.set_title(title)
    return ax


def draw_gain(omega, gain, ax=None, title: str = r"$|G(i\omega)|$"):
    """|G(i omega)| against omega [rad/s] with the string-stability limit |G| = 1."""
    ax = ax or plt.gca()
    ax.plot(omega, gain, "k-")
    ax.axhline(1.0, color="b", ls="--", lw=0.8)
    if len(omega):
        ax.set_xlim(0.0, float(np.max(omega)))
    ax.set_ylim(0.0, max(1.5, 1.1 * float(np.nanmax(gain))) if len(gain) else 1.5)
    ax.set_xlabel(r"$\omega$ [rad/s]")
    ax.set_ylabel(r"$|G(i\omega)|$")
    ax.set_title(title)
    return ax


def mark_points(points, ax=None):
    """Label chart points: ``points`` are (letter, x, y)."""
    ax = ax or plt.gca()
    for letter, x, y in points:
        ax.plot([x], [y], "ko", ms=4)
        ax.annotate(letter, (x, y), textcoords="offset points", xytext=(4, 4), fontsize=9, weight="bold")
    return ax


def point_figures(curves, title: str = "") -> dict:
    """The ``--plot`` figures: ``{"roots": fig}`` and, unless the chain is a ring, ``"gain": fig``."""
    figs = {}
    fig, ax = plt.subplots(figsize=(4.0, 3.4))
    draw_roots(curves.roots, ax, title=title or "characteristic roots")
    fig.tight_layout()
    figs["roots"] = fig
    if len(curves.omega):
        fig, ax = plt.subplots(figsize=(4.0, 3.0))
        draw_gain(curves.omega, curves.gain, ax, title=title or r"$|G(i\omega)|$")
        fig.tight_layout()
        figs["gain"] = fig
    return figs


def fig7_figure(grid: ChartGrid, curves: list[Curve], points):
    """The paper's Fig. 7 layout: chart with the points marked (left), roots of the points with
    ``roots`` (top row) and |G(i omega)| of those with ``gain`` (bottom row). ``points`` are
    (ChartPoint, PointCurves)."""
    top = [(pt, c) for pt, c in points if pt.roots]
    bottom = [(pt, c) for pt, c in points if pt.gain]
    nc = max(len(top), len(bottom), 1)
    fig = plt.figure(figsize=(3.2 * (nc + 1.4), 5.8))
    gs = fig.add_gridspec(2, nc + 1, width_ratios=[1.4] + [1] * nc)
    ax = fig.add_subplot(gs[:, 0])
    draw_chart(grid, curves, ax=ax)
    mark_points([(pt.letter, pt.x, pt.y) for pt, _ in points], ax)
    for j, (pt, c) in enumerate(top):
        draw_roots(c.roots, fig.add_subplot(gs[0, j + 1]), title=f"{pt.letter}: roots")
    for j, (pt, c) in enumerate(bottom):
        draw_gain(c.omega, c.gain, fig.add_subplot(gs[1, j + 1]), title=f"{pt.letter}: " + r"$|G(i\omega)|$")
    fig.tight_layout()
    return fig


def chart_figure(rows: list[list[tuple[ChartGrid, list[Curve]]]]):
    """One figure with a panel per (grid, curves); returns the figure."""
    nr, nc = len(rows), max(len(r) for r in rows)
    fig, axes = plt.subplots(nr, nc, figsize=(3.2 * nc, 2.8 * nr), squeeze=False)
    for i, row in enumerate(rows):
        for j in range(nc):
            if j < len(row):
                draw_chart(*row[j], ax=axes[i][j])
            else:
                axes[i][j].axis("off")
    fig.tight_layout()
    return fig


FORMATS = ("png", "pdf")   #: every figure is written in these formats
DPI = 150


def write_figure(fig, path) -> None:
    """``fig`` to ``path`` as it is (the format from the suffix); no temporary file."""
    fig.savefig(path, dpi=DPI)


def close(fig) -> None:
    plt.close(fig)


def save(fig, path_stem) -> list[str]:
    """``path_stem.png`` and ``.pdf``, each written atomically; closes the figure."""
    out = [f"{path_stem}.{ext}" for ext in FORMATS]
    for p in out:
        with replacing(p) as tmp:
            write_figure(fig, tmp)
    plt.close(fig)
    return out
