"""Rings of several CAVs (issue 16 §2): M CAVs, each followed by n human drivers, each CAV connected to the
next CAV behind (the open world's ``connected = { pick = "cav", behind = 1 }``), so that the CAVs and the
humans between them close one virtual ring.

The vehicles, in the order of travel (vehicle k follows k - 1)::

    CAV_0, h, ..., h (n), CAV_1, h, ..., h, ..., CAV_{M-1}, h, ..., h        size M (n + 1)

CAV_j's connected vehicle behind (its gain on vehicles behind: ATC's beta_B, TC's, CTC's ``betas_behind`` one
per CAV behind) is CAV_{j+1}, n + 1 places behind it; a law with K > 1 gains behind reads the next K CAVs.
``ahead`` (one flag per gain, or one for all) turns a connected term around: it reads the CAV *ahead*
(the open world's ``pick = "cav-ahead"``): CAV_j's i-th such term reads CAV_{j-i} (mod M on the ring; in the
straight platoon CAV_0's CAV ahead is the lead, the chain's input, index -1). A term reading the CAV ahead is
feedforward (like CCC's vehicles ahead); with every CAV reading both, the ring closes both ways. With M = 2
on the ring the CAV ahead and the next CAV behind are the same vehicle.
Penetration p = 1 / (n + 1); a spacing of n humans at equilibrium headway h* is (n + 1) h* per CAV.

* ``ring=True``: the ring road of M (n + 1) vehicles (eq. periodicBC_linear); CAV_{M-1}'s next CAV behind is
  CAV_0 (M >= 2; M = 1 would read itself). Ring stability: the rightmost root other than the trivial s = 0
  (:func:`sumo_vring.analysis.stability.analyse_chain`).
* ``ring=False``: a straight platoon behind a lead; the last CAV has no CAV behind and reads the tail, n
  behind it (the paper's single-CAV ATC, N = n). Head-to-tail G = V_tail / V_lead over the M units: plant
  stability and string stability (sup |G(i omega)| < 1).

Only the law door is used: the links come from :func:`sumo_vring.analysis.laws.law_chain` (the registered law
linearised at v*, the OVM humans), the stability from the chain functions (LinearChain, analyse_chain), so
the same numbers follow for any registered law.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Mapping, Sequence

import numpy as np

from sumo_vring.analysis.chain import LinearChain
from sumo_vring.analysis.errors import AnalysisError
from sumo_vring.analysis.laws import law_chain
from sumo_vring.analysis.linearise import LinearLink
from sumo_vring.analysis.params import V_STAR
from sumo_vring.analysis.stability import analyse_chain

#: largest ring (vehicles) a chart computes: M (n + 1)
SIZE_MAX = 120
#: :func:`platoon_links` terms: the next CAV behind (``pick = "cav"``), the CAV ahead (``"cav-ahead"``)
BEHIND, AHEAD = "cav", "cav-ahead"


def platoon_chain(law: str, n: int, m: int, values: Mapping[str, object] = {}, ring: bool = True,
                  v_star: float = V_STAR, ahead: bool | Sequence[bool] = False) -> LinearChain:
    """The chain of M units (CAV + n humans) described in the module docstring (scalar values only);
    ``ahead``: per gain behind (or one for all), read the CAV ahead instead of the next CAV behind."""
    _check_size(n, m, ring)
    base = law_chain(law, max(n, len(_behind_gains(law)), 1), values, v_star=v_star)
    cav, human = base.ego, base.behind[0]
    k = len(cav.c_behind)
    if k == 0:
        raise AnalysisError(f"law {law!r} reads no vehicle behind: a ring of CAVs needs a gain on vehicles behind")
    return platoon_links(cav, human, n, m, ring, tuple(AHEAD if f else BEHIND for f in _ahead_flags(ahead, k)))


def platoon_links(cav: LinearLink, human: LinearLink, n: int, m: int, ring: bool = True,
                  terms: Sequence[str | int] = (), held_last: bool = False) -> LinearChain:
    """The chain of M units (the linearised ``cav`` + n ``human``), one entry of ``terms`` per ``cav.c_behind``
    gain: :data:`BEHIND` (the i-th such term reads the i-th CAV behind), :data:`AHEAD` (the i-th CAV ahead) or
    an integer N in 1..n (the N-th human behind the CAV, in its own unit: the open world's ``pick = "edge"``).
    ``held_last`` (straight platoon): a CAV with no CAV behind reads none (that input held at equilibrium, its
    gain kept in the CAV's damping c_v): with CAV speeds C_j the platoon is then the tridiagonal Toeplitz system
    R C_j = num C_{j-1} + back C_{j+1} (docs/design.md); without it, it reads the tail (the paper's single ATC)."""
    size = _check_size(n, m, ring)
    terms = tuple(terms)
    k = len(cav.c_behind)
    if len(terms) != k or not all(t in (AHEAD, BEHIND) or (isinstance(t, int) and not isinstance(t, bool)
                                                          and 1 <= t <= n) for t in terms):
        raise AnalysisError(f"terms = {terms!r}: one per gain behind ({k}), each {BEHIND!r}, {AHEAD!r} or an "
                            f"integer N in 1..{n} (the N-th human behind)")
    # the i-th term of its kind (behind / ahead) reads the i-th CAV that way
    order = [sum(1 for f in terms[:t + 1] if f == terms[t]) for t in range(k)]
    n_front = terms.count(AHEAD)
    n_back = terms.count(BEHIND)
    links, behind = [], []
    for j in range(m):
        idx = j * (n + 1)
        conn, keep = [], []
        for t, (kind, i) in enumerate(zip(terms, order)):
            if not isinstance(kind, str):
                c = idx + kind
            elif ring:
                c = ((j - i if kind == AHEAD else j + i) % m) * (n + 1)
            elif kind == AHEAD:                    # before the first CAV: the lead; beyond the last: the tail
                c = (j - i) * (n + 1) if j >= i else -1
            else:
                c = (j + i) * (n + 1) if j + i < m else (None if held_last else size - 1)
            if c is not None:
                conn.append(c)
                keep.append(t)
        if not ring:
            rear = [c for c, t in zip(conn, keep) if terms[t] == BEHIND]
            fore = [c for c, t in zip(conn, keep) if terms[t] == AHEAD]
            if len(set(rear)) != len(rear) or (not held_last and len(rear) != n_back) or \
                    (rear and min(rear) <= idx):
                raise AnalysisError(f"straight platoon: CAV {j} reads {n_back} vehicles behind; with n = {n} and "
                                    f"M = {m} they are not distinct vehicles behind it (give n >= 1, or M > {k})")
            if len(set(fore)) != n_front:
                raise AnalysisError(f"straight platoon: CAV {j} reads {n_front} CAVs ahead; only {j} CAVs and "
                                    f"the lead are ahead of it")
        links.append(cav if len(keep) == k else replace(cav, c_behind=tuple(cav.c_behind[t] for t in keep)))
        behind.append(tuple(conn))
        links += [human] * n
        behind += [()] * n
    return LinearChain(tuple(links), tuple(behind), ring)


def _check_size(n: int, m: int, ring: bool) -> int:
    """M (n + 1), the vehicles of the chain (AnalysisError naming M or n)."""
    if isinstance(m, bool) or not isinstance(m, int) or m < 1:
        raise AnalysisError(f"M = {m!r}: must be an integer >= 1 (CAVs)")
    if isinstance(n, bool) or not isinstance(n, int) or n < 0:
        raise AnalysisError(f"n = {n!r}: must be an integer >= 0 (humans between two CAVs)")
    if ring and m < 2:
        raise AnalysisError("ring of CAVs: needs M >= 2 (a single CAV's next CAV behind is itself)")
    size = m * (n + 1)
    if size > SIZE_MAX:
        raise AnalysisError(f"M (n + 1) = {size}: at most {SIZE_MAX} vehicles")
    return size


def _ahead_flags(ahead: bool | Sequence[bool], k: int) -> tuple[bool, ...]:
    """One flag per gain behind: True = the term reads the CAV ahead."""
    if isinstance(ahead, bool):
        return (ahead,) * k
    flags = tuple(ahead)
    if len(flags) != k or not all(isinstance(f, bool) for f in flags):
        raise AnalysisError(f"ahead = {ahead!r}: one true/false per gain behind ({k}), or one for all")
    return flags


def _behind_gains(law: str) -> tuple:
    from controllers import registry
    obj = registry.get(law).cls()
    for name in ("betas_behind", "beta_b"):
        g = getattr(obj, name, None)
        if isinstance(g, tuple):
            return g
    return ()


@dataclass(frozen=True)
class PlatoonPoint:
    """One point: the ring's rightmost root, the straight platoon's plant stability and head-to-tail gain."""

    ring_root: complex          #: rightmost non-trivial root of the ring [1/s]
    ring_stable: bool
    plant_stable: bool          #: straight platoon behind a lead
    max_gain: float             #: sup |G(i omega)| of the straight platoon, head to tail [-]
    string_stable: bool


def platoon_point(law: str, n: int, m: int, values: Mapping[str, object] = {}, v_star: float = V_STAR,
                  omega_max: float | None = None, ahead: bool | Sequence[bool] = False) -> PlatoonPoint:
    """Ring and head-to-tail stability of M CAVs with n humans between (module docstring)."""
    kw = {} if omega_max is None else {"omega_max": omega_max}
    r = analyse_chain(platoon_chain(law, n, m, values, True, v_star, ahead), **kw)
    s = analyse_chain(platoon_chain(law, n, m, values, False, v_star, ahead), **kw)
    root = complex(*r.rightmost_root)
    return PlatoonPoint(root, bool(r.plant_stable), bool(s.plant_stable), float(s.max_gain), bool(s.string_stable))


@dataclass(frozen=True)
class PlatoonChart:
    """A chart over two CAV parameters: per pixel (rows: y, columns: x) the ring's rightmost real part and the
    straight platoon's head-to-tail peak gain (NaN where the platoon is plant unstable)."""

    law: str
    n: int
    m: int
    plane: tuple[str, str]
    x: np.ndarray
    y: np.ndarray
    ring_real: np.ndarray
    max_gain: np.ndarray
    string_stable: np.ndarray

    @property
    def ring_stable(self) -> np.ndarray:
        return self.ring_real < 0.0


def platoon_chart(law: str, n: int, m: int, plane: tuple[str, str], x: Sequence[float], y: Sequence[float],
                  values: Mapping[str, object] = {}, v_star: float = V_STAR,
                  ahead: bool | Sequence[bool] = False) -> PlatoonChart:
    """:func:`platoon_point` on the grid x (plane[0]) by y (plane[1]), the other parameters from ``values``."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    ring_real = np.empty((y.size, x.size))
    gain = np.empty((y.size, x.size))
    string = np.zeros((y.size, x.size), dtype=bool)
    for iy, vy in enumerate(y):
        for ix, vx in enumerate(x):
            p = platoon_point(law, n, m, {**values, plane[0]: float(vx), plane[1]: float(vy)}, v_star,
                              ahead=ahead)
            ring_real[iy, ix] = p.ring_root.real
            gain[iy, ix] = p.max_gain if p.plant_stable else np.nan
            string[iy, ix] = p.string_stable
    return PlatoonChart(law, n, m, tuple(plane), x, y, ring_real, gain, string)


def plot_platoon_chart(chart: PlatoonChart, ax=None):
    """Two panels side by side (or on ``ax``, a pair of axes): the ring's rightmost real part (stable where
    < 0, contour at 0) and the straight platoon's head-to-tail peak gain (contour at 1). Returns the axes."""
    import matplotlib.pyplot as plt
    if ax is None:
        _, ax = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    ext = (chart.x[0], chart.x[-1], chart.y[0], chart.y[-1])
    title = f"{chart.law}: M = {chart.m} CAVs, n = {chart.n} humans between"
    im = ax[0].imshow(chart.ring_real, origin="lower", extent=ext, aspect="auto", cmap="cividis")
    if chart.ring_real.size > 1 and np.nanmin(chart.ring_real) < 0 < np.nanmax(chart.ring_real):
        ax[0].contour(chart.x, chart.y, chart.ring_real, levels=[0.0], colors="w")
    ax[0].set_title(f"ring: rightmost Re s [1/s]\n{title}", fontsize=9)
    plt.colorbar(im, ax=ax[0])
    im = ax[1].imshow(chart.max_gain, origin="lower", extent=ext, aspect="auto", cmap="cividis")
    g = np.nan_to_num(chart.max_gain, nan=np.nanmax(chart.max_gain) if np.isfinite(chart.max_gain).any() else 2.0)
    if g.size > 1 and g.min() < 1.0 < g.max():
        ax[1].contour(chart.x, chart.y, g, levels=[1.0], colors="w")
    ax[1].set_title(f"straight platoon: head-to-tail sup |G| (1 = string boundary)\n{title}", fontsize=9)
    plt.colorbar(im, ax=ax[1])
    for a in ax:
        a.set_xlabel(chart.plane[0])
        a.set_ylabel(chart.plane[1])
    return ax
