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


def draw_roots(roots, ax=None, title: str = "characteristic roots"):
    ax = ax or plt.gca()
    r = np.asarray(roots)
    r = np.concatenate([r, np.conj(r[r.imag > 0])])
    ax.plot(r.real, r.imag, "kx")
    ax.axvline(0.0, color="0.5", lw=0.8)
    ax.set_xlabel(r"Re $s$ [1/s]")
    ax.set_ylabel(r"Im $s$ [rad/s]")
    ax.set_title(title)
    return ax


def draw_gain(omega, gain, ax=None, title: str = r"$|G(i\omega)|$"):
    ax = ax or plt.gca()
    ax.plot(omega, gain, "k-")
    ax.axhline(1.0, color="b", ls="--", lw=0.8)
    ax.set_xlabel(r"$\omega$ [rad/s]")
    ax.set_ylabel(r"$|G(i\omega)|$")
    ax.set_title(title)
    return ax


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


def save(fig, path_stem) -> list[str]:
    out = [f"{path_stem}.png", f"{path_stem}.pdf"]
    for p in out:
        fig.savefig(p, dpi=150)
    plt.close(fig)
    return out
