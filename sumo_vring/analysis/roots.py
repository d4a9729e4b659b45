"""Rightmost characteristic roots of a linear DDE with several discrete delays.

1. Spectral collocation of the infinitesimal generator on Chebyshev nodes of [-tau_max, 0] (Breda, Maset,
   Vermiglio; as in TRACE-DDE / DDE-BIFTOOL): the eigenvalues of a ((n+1) d) x ((n+1) d) matrix
   approximate the rightmost roots of det Delta(s) = 0, Delta(s) = s I - A0 - sum_k A_k e^{-s tau_k}.
2. Newton refinement on the scalar characteristic quasi-polynomial f(s) = det Delta(s), with
   f'/f = tr(Delta^{-1} Delta') (Jacobi's formula).
Roots are in 1/s (rad/s for the imaginary part).
"""

from __future__ import annotations

import numpy as np

from sumo_vring.analysis.chain import Chain, DDE, chain_dde
from sumo_vring.analysis.errors import AnalysisError

NODES = 24            #: Chebyshev collocation degree n (nodes n+1) per unit of the default problem
NEWTON_TOL = 1e-13    #: Newton step tolerance [1/s]
NEWTON_MAXIT = 30
ZERO_TOL = 1e-7       #: |s| below this is the trivial s = 0 root of a ring [1/s]


def cheb(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Chebyshev differentiation matrix and nodes t_j = cos(j pi / n) on [-1, 1] (Trefethen, SMM ch. 6)."""
    t = np.cos(np.pi * np.arange(n + 1) / n)
    c = np.ones(n + 1)
    c[0] = c[-1] = 2.0
    c *= (-1.0) ** np.arange(n + 1)
    dt = t[:, None] - t[None, :]
    d = np.outer(c, 1.0 / c) / (dt + np.eye(n + 1))
    d -= np.diag(d.sum(axis=1))
    return d, t


def _lagrange_row(t: np.ndarray, x: float) -> np.ndarray:
    """Lagrange basis on Chebyshev points of the 2nd kind evaluated at x (barycentric)."""
    hit = np.isclose(t, x, rtol=0.0, atol=1e-14)
    if hit.any():
        return hit.astype(float)
    w = (-1.0) ** np.arange(t.size)
    w[0] *= 0.5
    w[-1] *= 0.5
    q = w / (x - t)
    return q / q.sum()


def generator_matrix(dde: DDE, n: int = NODES) -> np.ndarray:
    """Collocation matrix of the infinitesimal generator on n+1 Chebyshev nodes of [-tau_max, 0]."""
    tau_max = max(dde.delays)
    if tau_max <= 0.0:
        raise AnalysisError("delays: the spectral method needs a delay > 0 s")
    d_cheb, t = cheb(n)
    dim = dde.dim
    big = np.kron(d_cheb * (2.0 / tau_max), np.eye(dim))     # theta = tau_max (t - 1) / 2
    row0 = np.zeros((dim, (n + 1) * dim))
    row0[:, :dim] += dde.a0
    for tau, ak in zip(dde.delays, dde.a):
        ell = _lagrange_row(t, 2.0 * (-tau) / tau_max + 1.0)
        row0 += np.kron(ell[None, :], ak)
    big[:dim, :] = row0
    return big


def spectral_roots(dde: DDE, n: int = NODES) -> np.ndarray:
    """Eigenvalues of the collocated generator, sorted by decreasing real part (unrefined)."""
    ev = np.linalg.eigvals(generator_matrix(dde, n))
    return ev[np.argsort(-ev.real)]


def newton(dde: DDE, s0: complex, deflate_zero: int = 0) -> tuple[complex, bool]:
    """Newton on f(s) = det Delta(s) / s^deflate_zero; returns (root, converged)."""
    s = complex(s0)
    for _ in range(NEWTON_MAXIT):
        m = dde.char_matrix(s)
        dm = dde.char_matrix_derivative(s)
        try:
            ratio = np.trace(np.linalg.solve(m, dm))      # f'/f of det Delta
        except np.linalg.LinAlgError:
            return s, True
        ratio -= deflate_zero / s if deflate_zero and s != 0 else 0.0
        if ratio == 0 or not np.isfinite(ratio):
            return s, np.isfinite(ratio)
        step = 1.0 / ratio
        s -= step
        if abs(step) < NEWTON_TOL * max(1.0, abs(s)):
            return s, True
    return s, False


CLUSTER_RADIUS = 0.1   #: eigenvalues closer than this [1/s] are tried as one multiple root


def _clusters(ev: np.ndarray, radius: float) -> list[np.ndarray]:
    """Single-linkage groups of eigenvalues (a multiple root of order m splits by ~eps^(1/m))."""
    left = list(range(ev.size))
    groups = []
    while left:
        group = [left.pop(0)]
        grew = True
        while grew:
            grew = False
            for j in list(left):
                if np.min(np.abs(ev[group] - ev[j])) < radius:
                    group.append(j)
                    left.remove(j)
                    grew = True
        groups.append(ev[group])
    return groups


def _log_derivative(dde: DDE, s: complex, deflate: int) -> complex | None:
    """f'/f of f(s) = det Delta(s) / s^deflate (Jacobi's formula)."""
    try:
        r = complex(np.trace(np.linalg.solve(dde.char_matrix(s), dde.char_matrix_derivative(s))))
    except np.linalg.LinAlgError:
        return None
    if deflate and s != 0:
        r -= deflate / s
    return r if np.isfinite(r) else None


def _multiple_root(dde: DDE, group: np.ndarray, deflate: int) -> complex | None:
    """Newton with multiplicity m = len(group) from the centroid; None unless it is an m-fold root."""
    m = group.size
    s = complex(group.mean())
    for _ in range(NEWTON_MAXIT):
        ratio = _log_derivative(dde, s, deflate)
        if ratio is None or ratio == 0:
            return None
        step = m / ratio
        s -= step
        if abs(step) < NEWTON_TOL * max(1.0, abs(s)):
            break
    else:
        return None
    eta = 1e-4 * max(1.0, abs(s))
    r = _log_derivative(dde, s + eta, deflate)
    if r is None or abs(eta * r - m) > 0.05 or abs(s - group.mean()) > 2 * CLUSTER_RADIUS:
        return None
    return s


def rightmost_roots(dde: DDE, count: int = 6, n: int = NODES, ring: bool = False,
                    with_multiplicity: bool = False):
    """The ``count`` rightmost distinct roots (Im >= 0 of each pair), spectral + Newton refined.

    Exact multiple roots (e.g. D_H(s)^N of N identical humans behind an ACC vehicle) split in the
    eigenvalue solver by ~eps^(1/m); they are recognised by a converging multiplicity-m Newton iteration
    from the cluster's centroid. ``ring``: one trivial root s = 0 (fixed ring length) is removed; a
    second root at s = 0 (the ring stability boundary) is kept.
    """
    ev = spectral_roots(dde, n)
    if ring:
        ev = np.delete(ev, int(np.argmin(np.abs(ev))))
    deflate = 1 if ring else 0
    ev = ev[: max(6 * count, 40)]
    found: list[tuple[complex, int]] = []
    for group in _clusters(ev, CLUSTER_RADIUS):
        if group.mean().imag < -1e-9:
            continue
        if ring and np.min(np.abs(group)) < ZERO_TOL:
            found.append((0j, 1))
            continue
        s = _multiple_root(dde, group, deflate) if group.size > 1 else None
        if s is not None:
            found.append((s, group.size))
            continue
        for s0 in group:
            if s0.imag < -1e-9:
                continue
            s, ok = newton(dde, s0, deflate_zero=deflate)
            found.append((s if ok and abs(s - s0) < 1e-3 * max(1.0, abs(s0)) else s0, 1))
    roots = np.array([f[0] for f in found])
    mult = np.array([f[1] for f in found])
    roots = np.where(np.abs(roots.imag) < 1e-9, roots.real + 0j, roots)
    order = np.argsort(-roots.real, kind="stable")
    roots, mult = roots[order][:count], mult[order][:count]
    return (roots, mult) if with_multiplicity else roots


def chain_rightmost_root(chain: Chain, n: int = NODES) -> complex:
    """Rightmost characteristic root of the whole chain DDE (or ring if ``chain.ring``) [1/s], Im >= 0."""
    dde = chain_dde(chain)
    return complex(rightmost_roots(dde, 1, n, ring=chain.ring)[0])


def ring_rightmost_root(laws, v_star: float = 20.0, n: int = NODES, behind=None) -> complex:
    """Rightmost non-trivial root of a ring of the given laws (homogeneous or not) at equilibrium v* [m/s].

    ``laws`` are listed in the order of travel from the vehicle behind vehicle n-1 (vehicle 0 follows
    vehicle n-1). The trivial s = 0 root (fixed ring length) is removed; a second root at s = 0 is kept.
    """
    from sumo_vring.analysis.chain import chain_from_laws
    chain = chain_from_laws(list(laws), v_star, behind=behind, ring=True)
    return chain_rightmost_root(chain, n)
