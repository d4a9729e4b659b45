"""Rightmost characteristic roots of a linear DDE with several discrete delays, and of chains and rings.

Delta(s) = s I - A0 - sum_k A_k e^{-s tau_k}; roots of det Delta(s) = 0 in 1/s (rad/s for Im s).

1. Structure first: det Delta factors exactly, so every factor is solved on its own.

   * Blocks. The strongly connected components of the state graph (state i reads state j) are the diagonal
     blocks of a block-triangular Delta: det Delta = prod_B det Delta_B. A chain without feedback from behind
     has one block per vehicle. Identical blocks (N identical human drivers behind an ACC vehicle, the D_H(s)^N
     of eq. ACC_plant_stability) give the same roots, with multiplicity: exact, no clustering of eigenvalues.
   * Rings (eq. periodicBC_linear). When every vehicle carries its headway, sum h is conserved: the row w
     selecting the headways has w Delta(s) = s w for every s. Taking sum h as a coordinate makes Delta block
     triangular with the 1 x 1 block s: the trivial root s = 0 (fixed ring length) is removed exactly, leaving
     a DDE of one state fewer (a second root at s = 0, the ring's stability boundary, stays).
   * Homogeneous rings: M identical vehicles with identical connections are block circulant; with
     x_j = omega^j x, omega = e^{2 pi i k / M}, Delta factors per Fourier mode k into M complex DDEs of one or
     two states, det Delta = prod_k det Delta_k (eq. homogeneous_ring_chareq: T_H(s) = omega_k^{-1} for OVM).
     Mode 0 carries the trivial root (its headway equation is h' = 0, dropped); modes k and M - k are
     complex conjugates, so only k <= M/2 are solved.

2. Each factor: spectral collocation of the infinitesimal generator on Chebyshev nodes of [-tau_max, 0]
   (Breda, Maset, Vermiglio; as in TRACE-DDE / DDE-BIFTOOL), with the history kept of the delayed outputs
   only (one command per vehicle instead of its two states, :func:`generator_matrix`): its rightmost
   eigenvalues approximate the rightmost roots.
3. Each of those eigenvalues is refined on its own by Newton on det Delta_B (f'/f = tr(Delta^{-1} Delta'),
   Jacobi's formula); one whose iteration does not converge close by is kept unrefined (``verified`` False).

Neutral DDEs (acceleration feedback gamma = c_accel, :mod:`sumo_vring.analysis.linearise`). Then
Delta(s) = s I - A0 - sum_k (A_k + s E_k) e^{-s tau_k}: the delayed command of a vehicle contains gamma times
the speed derivative of the vehicle ahead. The collocation keeps the delayed outputs z = A_k[i] x + E_k[i] x'
and imposes at theta = 0 the difference equation z(t) = C x + F (A0 x + sum z(t - tau)) (solved for z(t), the
node theta = 0 being algebraic), so the same steps 1-3 apply. Besides finitely many roots to its right, a
neutral equation has infinitely many roots whose real parts tend to those of the roots of the difference
operator det(I - sum_k E_k e^{-s tau_k}) = 0 (Hale & Verduyn Lunel, ch. 9); :func:`neutral_bound` computes its
largest real part exactly: -inf on a straight road (each vehicle feeds back only the one ahead: E is
nilpotent), and on a ring (a single loop of feedback) ln|prod_k gamma_k| / sum_k tau_k, -inf if any vehicle
of the ring has gamma = 0. :class:`Spectrum` reports it as ``neutral``; a neutral part with bound >= 0 (e.g. a
ring of gamma = 1 vehicles: roots accumulate on the imaginary axis) is refused (AnalysisError): no finite set
of rightmost roots describes it. Otherwise the returned roots are the rightmost roots found by collocation and
Newton; those of the neutral chain lie within O(1/|Im s|) of the bound and only the lowest of them
(|Im s| up to about NODES / tau_max) are among the collocation eigenvalues, so the supremum of Re s over all
roots is max(roots[0].real, about ``neutral``).

Convention (see :mod:`sumo_vring.analysis.params`): for a :class:`LinearChain`, every vehicle whose law has a
headway term but c_h = 0 adds a marginal root s = 0 (its neutral headway; in a ring one such headway is the
trivial one when no other vehicle carries a headway state). A bare :class:`DDE` has no such knowledge.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sumo_vring.analysis.chain import LinearChain, DDE, chain_dde
from sumo_vring.analysis.errors import AnalysisError

NODES = 24            #: Chebyshev collocation degree n (nodes n+1) per factor
NEWTON_TOL = 1e-13    #: Newton step tolerance, relative to max(1, |s|) [1/s]
NEWTON_MAXIT = 30
NEWTON_MOVE = 1e-3    #: a refined root must stay within this of its eigenvalue, relative to max(1, |s|)
REFINE_EXTRA = 6      #: rightmost eigenvalues refined per factor: the roots asked for plus this many
REAL_TOL = 1e-9       #: |Im s| below this is a real root [1/s]
SAME_ROOT = 1e-9      #: refined roots closer than this (relative to max(1, |s|)) are one root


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
    """Collocation matrix of the infinitesimal generator, with the history kept only of what is delayed.

    Every nonzero row i of A_k is a delayed output z = A_k[i] x entering x_i' as z(t - tau_k) (for a vehicle:
    its command u~, eq. dyn). The state is (x(t), z at the Chebyshev nodes theta_1..theta_n of [-tau_max, 0)),
    z(t + theta_0) = z(t) = C x(t); x' = A0 x + sum z(t - tau_k) (barycentric interpolation of z), and
    dz/dt = dz/dtheta at the nodes. Solutions e^{lambda t} give lambda x = A0 x + sum_k A_k e^{-lambda tau_k} x,
    the characteristic equation; the matrix has d + n m rows (m delayed outputs) instead of (n + 1) d."""
    tau_max = max(dde.delays, default=0.0)
    if tau_max <= 0.0:
        raise AnalysisError("delays: the spectral method needs a delay > 0 s")
    if dde.neutral:
        return _neutral_generator(dde, n, tau_max)
    d_cheb, t = cheb(n)
    d_cheb = d_cheb * (2.0 / tau_max)                     # theta = tau_max (t - 1) / 2, t_0 = 1 is theta = 0
    dim = dde.dim
    outs = [(k, i) for k, ak in enumerate(dde.a) for i in np.flatnonzero(np.any(ak != 0, axis=1))]
    m = len(outs)
    c = np.array([dde.a[k][i] for k, i in outs]).reshape(m, dim)
    dtype = np.result_type(dde.a0, *dde.a)
    big = np.zeros((dim + n * m, dim + n * m), dtype)
    big[:dim, :dim] = dde.a0
    for out, (k, i) in enumerate(outs):
        ell = _lagrange_row(t, 2.0 * (-dde.delays[k]) / tau_max + 1.0)
        big[i, :dim] += ell[0] * c[out]
        big[i, dim + out::m] += ell[1:]
    big[dim:, :dim] = np.kron(d_cheb[1:, :1], c)
    big[dim:, dim:] = np.kron(d_cheb[1:, 1:], np.eye(m))
    return big


def _neutral_generator(dde: DDE, n: int, tau_max: float) -> np.ndarray:
    """:func:`generator_matrix` of a neutral DDE: the outputs are z = C x + F x' (rows of A_k and E_k); with
    x' = A0 x + R d (d: the delayed outputs, d = L0 z(t) + W Z from the nodes, R puts each into its row),
    z(t) = C x + F (A0 x + R d) is solved for z(t) = (I - F R L0)^-1 ((C + F A0) x + F R W Z)."""
    d_cheb, t = cheb(n)
    d_cheb = d_cheb * (2.0 / tau_max)
    dim = dde.dim
    outs = [(k, i) for k in range(len(dde.delays))
            for i in np.flatnonzero(np.any(dde.a[k] != 0, axis=1) | np.any(dde.e[k] != 0, axis=1))]
    m = len(outs)
    dtype = np.result_type(dde.a0, *dde.a, *dde.e)
    c = np.array([dde.a[k][i] for k, i in outs], dtype).reshape(m, dim)
    fm = np.array([dde.e[k][i] for k, i in outs], dtype).reshape(m, dim)
    r = np.zeros((dim, m))
    l0 = np.zeros(m)
    w = np.zeros((m, n * m))
    for out, (k, i) in enumerate(outs):
        ell = _lagrange_row(t, 2.0 * (-dde.delays[k]) / tau_max + 1.0)
        r[i, out] = 1.0
        l0[out] = ell[0]
        w[out, out::m] = ell[1:]
    g = np.linalg.inv(np.eye(m) - fm @ r * l0[None, :])
    z_x = g @ (c + fm @ dde.a0)                 # z(t) = z_x x + z_z Z
    z_z = g @ (fm @ r @ w)
    big = np.zeros((dim + n * m, dim + n * m), dtype)
    big[:dim, :dim] = dde.a0 + r @ (l0[:, None] * z_x)
    big[:dim, dim:] = r @ (l0[:, None] * z_z + w)
    big[dim:, :dim] = np.kron(d_cheb[1:, :1], z_x)
    big[dim:, dim:] = np.kron(d_cheb[1:, 1:], np.eye(m)) + np.kron(d_cheb[1:, :1], z_z)
    return big


def neutral_bound(dde: DDE) -> float:
    """Largest real part of the roots of the difference operator det(I - sum_k E_k e^{-s tau_k}) [1/s]
    (the asymptote of the neutral roots, see the module docstring); -inf for a retarded DDE or a nilpotent E.

    Block by block (strongly connected components of the graph of the E_k): a block whose entries share one
    delay tau gives max ln|mu| / tau over the eigenvalues mu != 0 of its E; a block that is a single loop
    (each state feeds back exactly one other) gives ln|product of the loop gains| / (sum of its delays).
    Any other block (several delays in a meshed loop) is refused (AnalysisError)."""
    if not dde.neutral:
        return float("-inf")
    pattern = np.zeros((dde.dim, dde.dim), bool)
    for ek in dde.e:
        pattern |= ek != 0
    labels = _strong_components(pattern)
    best = float("-inf")
    for lab in np.unique(labels):
        idx = np.flatnonzero(labels == lab)
        subs = [(tau, ek[np.ix_(idx, idx)]) for tau, ek in zip(dde.delays, dde.e)]
        subs = [(tau, ek) for tau, ek in subs if np.any(ek != 0)]
        if not subs:
            continue
        total = sum((ek != 0).astype(int) for _, ek in subs)
        if np.all(np.sum(total, axis=1) == 1) and np.all(total <= 1):     # a single loop: exact product
            gain, delay = 1.0 + 0j, 0.0
            for tau, ek in subs:
                rows, cols = np.nonzero(ek)
                gain *= np.prod(ek[rows, cols])
                delay += tau * rows.size
            best = max(best, float(np.log(abs(gain)) / delay))
        elif len(subs) == 1:
            tau, ek = subs[0]
            mu = np.abs(np.linalg.eigvals(ek))
            mu = mu[mu > 1e-14]
            if mu.size:
                best = max(best, float(np.log(mu.max()) / tau))
        else:
            raise AnalysisError("neutral terms at several delays in one meshed loop: their asymptotic root "
                                "chain is not computed")
    return best


def spectral_roots(dde: DDE, n: int = NODES) -> np.ndarray:
    """Eigenvalues of the collocated generator (or of the ODE's matrix if every delay is 0), by decreasing real
    part."""
    if not any(np.any(ak != 0) for ak in dde.a):
        ev = np.linalg.eigvals(dde.a0)
    elif max(dde.delays, default=0.0) <= 0.0:
        # every delay is 0 (tau = 0: a ring mode of undelayed drivers): an ODE, (I - sum E) x' = (A0 + sum A) x
        a = dde.a0 + sum(dde.a)
        mass = np.eye(dde.dim) - sum(dde.e) if dde.e else None
        if mass is not None and abs(np.linalg.det(mass)) < 1e-12:
            raise AnalysisError("acceleration feedback without delay closes a loop of gains 1 (I - E singular): "
                                "the equations do not determine the accelerations")
        ev = np.linalg.eigvals(a if mass is None else np.linalg.solve(mass, a))
    else:
        ev = np.linalg.eigvals(generator_matrix(dde, n))
    return ev[np.argsort(-ev.real, kind="stable")]


def newton(dde: DDE, s0: complex) -> tuple[complex, bool]:
    """Newton on f(s) = det Delta(s) from s0; returns (root, converged)."""
    s = complex(s0)
    for _ in range(NEWTON_MAXIT):
        try:
            ratio = complex(np.trace(np.linalg.solve(dde.char_matrix(s), dde.char_matrix_derivative(s))))
        except np.linalg.LinAlgError:    # Delta(s) exactly singular: s is a root
            return s, True
        if ratio == 0 or not np.isfinite(ratio):
            return s, bool(np.isfinite(ratio))
        step = 1.0 / ratio
        s -= step
        if abs(step) < NEWTON_TOL * max(1.0, abs(s)):
            return s, True
    return s, False


@dataclass(frozen=True)
class Spectrum:
    """Rightmost roots (Im >= 0 of each conjugate pair), by decreasing real part."""

    roots: np.ndarray       #: complex [1/s]
    mult: np.ndarray        #: multiplicity of each root
    verified: np.ndarray    #: Newton converged on det Delta at the root (False: collocation eigenvalue only)
    neutral: float = float("-inf")   #: real part the neutral root chains tend to (:func:`neutral_bound`)

    def head(self, count: int) -> "Spectrum":
        return Spectrum(self.roots[:count], self.mult[:count], self.verified[:count], self.neutral)


def _sub_dde(dde: DDE, idx: np.ndarray) -> DDE:
    """The diagonal block of ``dde`` on the states ``idx`` (delays whose block is zero are dropped)."""
    a0 = dde.a0[np.ix_(idx, idx)]
    zeros = np.zeros(idx.size)
    if dde.neutral:
        triples = [(tau, ak[np.ix_(idx, idx)], ek[np.ix_(idx, idx)]) for tau, ak, ek in zip(dde.delays, dde.a, dde.e)]
        triples = [x for x in triples if np.any(x[1] != 0) or np.any(x[2] != 0)]
        e = tuple(x[2] for x in triples)
        return DDE(a0, tuple(x[0] for x in triples), tuple(x[1] for x in triples), zeros,
                   tuple(zeros for _ in triples), 0, (), e if any(np.any(ek != 0) for ek in e) else ())
    pairs = [(tau, ak[np.ix_(idx, idx)]) for tau, ak in zip(dde.delays, dde.a)]
    pairs = [(tau, ak) for tau, ak in pairs if np.any(ak != 0)]
    return DDE(a0, tuple(t for t, _ in pairs), tuple(a for _, a in pairs), zeros, tuple(zeros for _ in pairs), 0)


def _strong_components(pattern: np.ndarray) -> np.ndarray:
    """The strongly connected component of each state in the graph ``pattern[i, j]``: j feeds i."""
    from scipy.sparse import csr_matrix              # imported when needed: the CLI starts without scipy
    from scipy.sparse.csgraph import connected_components
    return connected_components(csr_matrix(pattern), directed=True, connection="strong")[1]


def _blocks(dde: DDE) -> list[tuple[DDE, int]]:
    """Distinct diagonal blocks of the block-triangular form of ``dde`` with how often each occurs."""
    pattern = dde.a0 != 0
    for ak in dde.a + dde.e:
        pattern = pattern | (ak != 0)
    labels = _strong_components(pattern)
    found: dict[bytes, list] = {}
    for lab in np.unique(labels):
        sub = _sub_dde(dde, np.flatnonzero(labels == lab))
        key = repr(sub.delays).encode() + b"".join(np.ascontiguousarray(m).tobytes()
                                                   for m in (sub.a0, *sub.a, *sub.e))
        key += repr(sub.a0.shape).encode()
        if key in found:
            found[key][1] += 1
        else:
            found[key] = [sub, 1]
    return [(sub, m) for sub, m in found.values()]


def _factor_roots(dde: DDE, n: int, keep: int, conjugate_symmetric: bool) -> list[tuple[complex, bool]]:
    """Refined rightmost roots of one factor: (root, verified) for its ``keep`` rightmost eigenvalues
    (of the upper half plane only if the factor is real, hence conjugate symmetric)."""
    ev = spectral_roots(dde, n)
    if conjugate_symmetric:
        ev = ev[ev.imag >= -REAL_TOL]
    out = []
    for s0 in ev[:keep]:
        s, ok = newton(dde, s0)
        if ok and abs(s - s0) < NEWTON_MOVE * max(1.0, abs(s0)):
            out.append((s, True))
        else:
            out.append((complex(s0), False))
    return out


def _collect(parts: list[tuple[complex, int, bool]], count: int) -> Spectrum:
    """Upper-half-plane representatives, equal roots merged (multiplicities added), the ``count`` rightmost."""
    rep = sorted(((complex(s.real, abs(s.imag)) if abs(s.imag) >= REAL_TOL else complex(s.real, 0.0), m, ok)
                  for s, m, ok in parts), key=lambda item: -item[0].real)
    merged: list[list] = []
    for s, m, ok in rep:
        tol = SAME_ROOT * max(1.0, abs(s))
        if len(merged) >= count and s.real < merged[-1][0].real - tol:
            break
        for item in merged:
            if abs(item[0] - s) < tol:
                item[1] += m
                item[2] = item[2] or ok
                break
        else:
            merged.append([s, m, ok])
    merged = merged[:count]
    return Spectrum(np.array([x[0] for x in merged], complex), np.array([x[1] for x in merged], int),
                    np.array([x[2] for x in merged], bool))


def _check_neutral(bound: float) -> float:
    if bound >= 0.0:
        raise AnalysisError(f"acceleration feedback: the neutral part is not stable (its roots tend to Re s = "
                            f"{bound:.6g} 1/s >= 0, e.g. gamma = 1 around a ring); no rightmost root exists")
    return bound


def dde_spectrum(dde: DDE, count: int = 6, n: int = NODES) -> Spectrum:
    """The ``count`` rightmost distinct roots of a real DDE, blockwise (see the module docstring); a
    neutral DDE also reports :func:`neutral_bound` (AnalysisError if it is >= 0)."""
    bound = _check_neutral(neutral_bound(dde))
    parts = []
    keep = count + REFINE_EXTRA
    for sub, m in _blocks(dde):
        parts += [(s, m, ok) for s, ok in _factor_roots(sub, n, keep, conjugate_symmetric=True)]
    spec = _collect(parts, count)
    return Spectrum(spec.roots, spec.mult, spec.verified, bound) if dde.neutral else spec


# ---- chains and rings -------------------------------------------------------------------------------------

def _circulant(chain: LinearChain) -> bool:
    """A ring of identical vehicles with identical connections (block circulant Delta)."""
    m = chain.size
    if not chain.ring or m < 2 or any(l != chain.links[0] for l in chain.links) or chain.links[0].extended:
        return False      # (an integral state or drag: the general path; _mode_dde has the paper's links only)
    offsets = [tuple((j - k) % m for j in b) for k, b in enumerate(chain.behind)]
    return all(o == offsets[0] for o in offsets)


def _mode_dde(chain: LinearChain, k: int) -> DDE:
    """Delta_k of Fourier mode k of a homogeneous ring: states (h, v) or (v); x_j = omega^j x (vehicle j
    follows j - 1, so the m-th vehicle ahead is a factor omega^{-m}, a vehicle d places behind omega^d)."""
    m = chain.size
    link = chain.links[0]
    omega = np.exp(2j * np.pi * k / m)
    speed = link.c_v + sum(c * omega ** (-(i + 1)) for i, c in enumerate(link.c_ahead))
    speed += sum(c * omega ** (j % m) for c, j in zip(link.c_behind, chain.behind[0]))
    if link.uses_headway and k != 0:            # h' = v_ahead - v; mode 0: h' = 0, the trivial root, dropped
        a0 = np.array([[0.0, omega ** -1 - 1.0], [0.0, 0.0]], complex)
        a = np.array([[0.0, 0.0], [link.c_h, speed]], complex)
    else:
        a0 = np.zeros((1, 1), complex)
        a = np.array([[speed]], complex)
    zeros = np.zeros(a0.shape[0])
    if link.neutral:                            # c_accel v'_ahead = c_accel omega^-1 v'
        e = np.zeros_like(a)
        e[-1, -1] = link.c_accel * omega ** -1
        return DDE(a0, (float(link.delay),), (a,), zeros, (zeros,), 0, (), (e,))
    return DDE(a0, (float(link.delay),), (a,), zeros, (zeros,), 0)


def _ring_reduced(dde: DDE, chain: LinearChain) -> DDE:
    """Remove the trivial root of a ring whose every vehicle carries a headway state (module docstring):
    coordinates with z = sum h in place of the last headway h_j; the reduced Delta drops row and column j and
    subtracts column j from the other headway columns."""
    heads = np.array([i for i in range(dde.dim) if i not in dde.speed_index and i not in dde.integral_index])
    j = int(heads[-1])
    others = heads[heads != j]
    keep = np.array([i for i in range(dde.dim) if i != j])

    def reduce(mat):
        mat = mat.copy()
        mat[:, others] -= mat[:, [j]]
        return mat[np.ix_(keep, keep)]

    zeros = np.zeros(keep.size)
    return DDE(reduce(dde.a0), dde.delays, tuple(reduce(a) for a in dde.a), zeros, tuple(zeros for _ in dde.a),
               0, (), tuple(reduce(e) for e in dde.e),
               integral_index=tuple(i - (i > j) for i in dde.integral_index))


def _marginal_zeros(chain: LinearChain) -> int:
    """How many marginal s = 0 roots the neutral headways add (convention of the module docstring).

    An open chain: one per neutral headway. A ring whose dropped headway states (c_h = 0) are all neutral:
    one fewer, since the trivial root (fixed ring length) is then one of them and not in the reduced DDE."""
    neutral = sum(l.neutral_headway for l in chain.links)
    dropped = [l for l in chain.links if not l.uses_headway]
    if chain.ring and neutral and all(l.neutral_headway for l in dropped):
        return neutral - 1
    return neutral


def chain_spectrum(chain: LinearChain, count: int = 6, n: int = NODES) -> Spectrum:
    """The ``count`` rightmost distinct roots of a chain (or ring: trivial root removed), see the module
    docstring; marginal roots s = 0 of neutral headways included. With acceleration feedback the spectrum
    also reports the asymptote of the neutral roots (:func:`neutral_bound`; AnalysisError if it is >= 0)."""
    parts: list[tuple[complex, int, bool]] = []
    keep = count + REFINE_EXTRA
    neutral = any(l.neutral for l in chain.links)
    bound = _check_neutral(neutral_bound(chain_dde(chain))) if neutral else float("-inf")
    if _circulant(chain):
        m = chain.size
        for k in range(m // 2 + 1):
            real = k == 0 or 2 * k == m
            parts += [(s, 1, ok) for s, ok in _factor_roots(_mode_dde(chain, k), n, keep, conjugate_symmetric=real)]
    else:
        dde = chain_dde(chain)
        if chain.ring and all(l.uses_headway for l in chain.links):
            dde = _ring_reduced(dde, chain)
        for sub, m in _blocks(dde):
            parts += [(s, m, ok) for s, ok in _factor_roots(sub, n, keep, conjugate_symmetric=True)]
    zeros = _marginal_zeros(chain)
    if zeros:
        parts.append((0j, zeros, True))
    spec = _collect(parts, count)
    return Spectrum(spec.roots, spec.mult, spec.verified, bound) if neutral else spec


def rightmost_roots(system: LinearChain | DDE, count: int = 6, n: int = NODES, with_multiplicity: bool = False):
    """The ``count`` rightmost distinct roots (Im >= 0 of each pair) of a chain / ring or a DDE, by
    decreasing real part (see :func:`chain_spectrum`, :func:`dde_spectrum`); with their multiplicities if
    ``with_multiplicity``."""
    spec = chain_spectrum(system, count, n) if isinstance(system, LinearChain) else dde_spectrum(system, count, n)
    return (spec.roots, spec.mult) if with_multiplicity else spec.roots


def chain_rightmost_root(chain: LinearChain, n: int = NODES) -> complex:
    """Rightmost characteristic root of the whole chain DDE (or ring if ``chain.ring``) [1/s], Im >= 0."""
    return complex(chain_spectrum(chain, 1, n).roots[0])


def ring_rightmost_root(laws, v_star: float = 20.0, n: int = NODES, behind=None) -> complex:
    """Rightmost non-trivial root of a ring of the given laws (homogeneous or not) at equilibrium v* [m/s].

    ``laws`` are listed in the order of travel from the vehicle behind vehicle n-1 (vehicle 0 follows
    vehicle n-1). The trivial s = 0 root (fixed ring length) is removed; a second root at s = 0 is kept.
    """
    from sumo_vring.analysis.chain import chain_from_laws
    chain = chain_from_laws(list(laws), v_star, behind=behind, ring=True)
    return chain_rightmost_root(chain, n)
