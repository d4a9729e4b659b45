"""Transfer functions with the exact delay exp(-s tau) (no Pade), vectorised over s and parameter grids,
from the linear coefficients of a :class:`~sumo_vring.analysis.linearise.LinearLink` (any law, eq.
ATC_TF_general):

    D(s) V_0 = sum_m e^{-s tau} (c_a[m] s + [m = 1] (c_h + c_g s^2)) V_m + sum_n e^{-s tau} c_b[n] s V_-n,
    D(s) = s^2 + e^{-s tau} (c_h - c_v s),

so the per-predecessor transfer functions are T_0m = e^{-s tau} (c_a[m] s + [m = 1] (c_h + c_g s^2)) / D(s)
(m = 1..M, nearest vehicle ahead first; for CCC T_01 = (gamma s^2 + beta_1 s + alpha kappa) / ...,
T_0m = beta_m s / ...) and T_0,-n = e^{-s tau} c_b[n] s / D(s) for the connected vehicles behind.
c_g = c_accel [s] is the acceleration feedback u~ += c_g a~_1 with a~_1 = s V_1 (the realised acceleration
of the vehicle ahead, delayed with the rest of the law): s V_0 = e^{-s tau} (c_h H + c_v V_0 + c_a V_1 +
c_g s V_1), H = (V_1 - V_0) / s, times s. Hence |T_01(i omega)| -> |c_g| as omega -> infinity (neutral). The paper's closed forms (T_H, T,
T_F, T_B, Gamma, G) are :mod:`sumo_vring.analysis.closed_forms`; a chain of any links: :func:`chain_tf`.

Everything is written multiplied by e^{-s tau} so that nothing overflows for Re s > 0, and for laws with
c_h = 0 (CC, TC) a common factor s is cancelled so that T(0) = 1 holds exactly. A link with an integral
state (c_int: the book's ACC with an integral term) or a drag term d (road resistance) is written
multiplied by s^2 instead: :func:`_extended_terms`.
Frequencies omega are in rad/s; s = i omega on the imaginary axis.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from sumo_vring.analysis.chain import LinearChain, DDE, chain_dde

ArrayC = np.ndarray


def link_parts(s, c_h, c_v, c_a, c_b, delay, c_g=0.0):
    """(E, num, den, back) with T_ahead = num/den, T_behind = back/den, E = e^{-s delay}; reduced if c_h == 0.
    ``c_g``: the acceleration feedback c_accel [s] (num gains e^{-s delay} c_g s^2, or c_g s if reduced)."""
    s = np.asarray(s, dtype=complex)
    c_h = np.asarray(c_h, dtype=float)
    e = np.exp(-s * delay)
    full = c_h != 0.0
    accel = bool(np.any(np.asarray(c_g) != 0.0))
    if np.all(full):
        num = e * (c_a * s + c_h + c_g * s * s) if accel else e * (c_a * s + c_h)
        return e, num, s * s + e * (c_h - c_v * s), e * (c_b * s)
    if not np.any(full):
        return e, (e * (c_a + c_g * s) if accel else e * c_a), s - e * c_v, e * c_b
    if accel:
        num = np.where(full, e * (c_a * s + c_h + c_g * s * s), e * (c_a + c_g * s))
    else:
        num = np.where(full, e * (c_a * s + c_h), e * c_a)
    den = np.where(full, s * s + e * (c_h - c_v * s), s - e * c_v)
    back = np.where(full, e * c_b * s, e * c_b)
    return e, num, den, back


def link_tf(s, c_h, c_v, c_a, delay, c_b=0.0, c_g=0.0) -> tuple[ArrayC, ArrayC]:
    """(T_ahead(s), T_behind(s)) of one vehicle from its linear coefficients, eq. (ATC_TF_general);
    ``c_g`` the acceleration feedback [s]."""
    with np.errstate(invalid="ignore", divide="ignore"):
        _, num, den, back = link_parts(s, c_h, c_v, c_a, c_b, delay, c_g)
        return num / den, back / den


def link_terms(link, s):
    """(den, nums, backs) of a LinearLink (coefficients may be arrays): T_0m = nums[m-1] / den for the m-th
    vehicle ahead, T_0,-n = backs[n] / den for the n-th connected vehicle behind (reduced by s if c_h = 0);
    nums[0] carries the acceleration feedback c_accel s^2 (c_accel s if reduced)."""
    s = np.asarray(s, dtype=complex)
    if link.extended:
        return _extended_terms(link, s)
    c_h = np.asarray(link.c_h, dtype=float)
    e = np.exp(-s * np.asarray(link.delay, dtype=float))
    full = c_h != 0.0
    den = np.where(full, s * s + e * (c_h - link.c_v * s), s - e * link.c_v)
    ds = np.where(full, s, 1.0 + 0.0 * s)     # the factor s of the speed terms (cancelled if c_h = 0)
    nums = tuple(e * (c * ds + (np.where(full, c_h, 0.0) if m == 0 else 0.0)) for m, c in enumerate(link.c_ahead))
    if nums and link.neutral:                 # acceleration feedback on a_1 = s V_1: + c_accel s (s) V_1
        nums = (nums[0] + e * (link.c_accel * s * ds),) + nums[1:]
    backs = tuple(e * c * ds for c in link.c_behind)
    return den, nums, backs


def _extended_terms(link, s):
    """:func:`link_terms` of a link with an integral state or a drag term. The link's equation is
    (s + d) V_0 = e^{-s tau} U, U = c_h H + c_v V_0 + sum_m c_a[m] V_m + sum_n c_b[n] V_-n + c_g s V_1 + c_int Z,
    s H = V_1 - V_0, s Z = int_h H + int_v V_0; multiplied by s^2 (integral), s (c_h != 0) or 1 (c_h = 0):

        den = q(s) (s + d) + e^{-s tau} (c_h s + c_int int_h - c_v s^2 - c_int int_v s)   (integral, q = s^2)
        den = q(s) (s + d) + e^{-s tau} (c_h - c_v s)                                     (q = s; q = 1: c_h = 0)
        nums[0] = e^{-s tau} (c_a[0] q + head + c_g s q), nums[m] = e^{-s tau} c_a[m] q, backs[n] = e^{-s tau} c_b[n] q

    with head = c_h s + c_int int_h (integral), c_h or 0."""
    c_h = np.asarray(link.c_h, dtype=float)
    ci = np.asarray(link.c_int, dtype=float)
    e = np.exp(-s * np.asarray(link.delay, dtype=float))
    integ = ci != 0.0
    full = c_h != 0.0
    q = np.where(integ, s * s, np.where(full, s, 1.0 + 0.0 * s))
    head = np.where(integ, c_h * s + ci * link.int_h, np.where(full, c_h, 0.0))
    own = link.c_v * q + np.where(integ, ci * link.int_v * s, 0.0)
    den = q * (s + np.asarray(link.drag, dtype=float)) + e * (head - own)
    nums = tuple(e * (c * q + (head if m == 0 else 0.0)) for m, c in enumerate(link.c_ahead))
    if nums and link.neutral:
        nums = (nums[0] + e * (link.c_accel * s * q),) + nums[1:]
    backs = tuple(e * c * q for c in link.c_behind)
    return den, nums, backs


def degree(link):
    """The leading power of s in :func:`link_terms`'s den: 3 (integral), 2 (c_h != 0) or 1 (per pixel)."""
    deg = np.where(np.asarray(link.c_h) != 0.0, 2, 1)
    if link.integral:
        deg = np.where(np.asarray(link.c_int) != 0.0, 3, deg)
    return deg


def predecessor_tfs(link, s) -> tuple[ArrayC, ...]:
    """(T_01(s), .., T_0M(s)): the response of the vehicle to each of the M vehicles ahead it reads."""
    with np.errstate(invalid="ignore", divide="ignore"):
        den, nums, _ = link_terms(link, s)
        return tuple(num / den for num in nums)


CHAIN_TF_CELLS = 4_000_000   #: complex matrix entries per batched solve of :func:`chain_tf` (memory bound)


def chain_tf(chain: LinearChain | DDE, s) -> ArrayC:
    """Head-to-tail G(s) = V_tail / V_lead of any chain (batched solve of Delta(s) X = B(s), in chunks)."""
    dde = chain if isinstance(chain, DDE) else chain_dde(chain)
    s = np.asarray(s, dtype=complex)
    flat = s.reshape(-1)
    out = np.empty(flat.shape, complex)
    step = max(1, CHAIN_TF_CELLS // (dde.dim * dde.dim))
    for i in range(0, flat.size, step):
        part = flat[i:i + step]
        x = np.linalg.solve(dde.char_matrix(part), dde.input_vector(part)[..., None])[..., 0]
        out[i:i + step] = x[..., dde.out]
    return out.reshape(s.shape)


def amplification(g: Callable | LinearChain | DDE | np.ndarray, omega) -> np.ndarray:
    """|G(i omega)| [-] for a callable G(s), a chain/DDE, or already evaluated values; omega in rad/s."""
    omega = np.asarray(omega, dtype=float)
    if isinstance(g, (LinearChain, DDE)):
        return np.abs(chain_tf(g, 1j * omega))
    if callable(g):
        return np.abs(g(1j * omega))
    return np.abs(np.asarray(g))
