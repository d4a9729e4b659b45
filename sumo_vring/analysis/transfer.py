"""Transfer functions with the exact delay exp(-s tau) (no Pade), vectorised over s and parameter grids.

Closed forms (paper Example 4):

* link TF, eqs. (HV_TF), (ACC_TF):  T(s) = (c_a s + c_h) / (s^2 e^{s tau} - c_v s + c_h)
  e.g. T_H(s) = (beta_H s + alpha_H kappa_H) / (s^2 e^{s tau} + (alpha_H + beta_H) s + alpha_H kappa_H)
* ATC, eq. (ATC_TF): T_F = (beta s + alpha kappa) / D_FB, T_B = beta_B s / D_FB
* Gamma(s) = T_H(s)^N, eq. (HV_H2TTF)
* head-to-tail, eqs. (ACC_H2TTF), (ATC_H2TTF): G = T_F Gamma / (1 - T_B Gamma)

Everything is written multiplied by e^{-s tau} so that nothing overflows for Re s > 0, and for laws with
c_h = 0 (CC, TC) a common factor s is cancelled so that T(0) = 1 holds exactly.
Frequencies omega are in rad/s; s = i omega on the imaginary axis.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from sumo_vring.analysis.chain import Chain, DDE, chain_dde
from sumo_vring.analysis.params import ChainParams, check_controller, check_n, forced

ArrayC = np.ndarray


def _link_parts(s, c_h, c_v, c_a, c_b, delay):
    """(E, num, den, back) with T_ahead = num/den, T_behind = back/den, E = e^{-s delay}; reduced if c_h == 0."""
    s = np.asarray(s, dtype=complex)
    c_h = np.asarray(c_h, dtype=float)
    e = np.exp(-s * delay)
    full = c_h != 0.0
    if np.all(full):
        return e, e * (c_a * s + c_h), s * s + e * (c_h - c_v * s), e * (c_b * s)
    if not np.any(full):
        return e, e * c_a, s - e * c_v, e * c_b
    num = np.where(full, e * (c_a * s + c_h), e * c_a)
    den = np.where(full, s * s + e * (c_h - c_v * s), s - e * c_v)
    back = np.where(full, e * c_b * s, e * c_b)
    return e, num, den, back


def link_tf(s, c_h, c_v, c_a, delay, c_b=0.0) -> tuple[ArrayC, ArrayC]:
    """(T_ahead(s), T_behind(s)) of one vehicle from its linear coefficients, eq. (ATC_TF_general)."""
    with np.errstate(invalid="ignore", divide="ignore"):
        _, num, den, back = _link_parts(s, c_h, c_v, c_a, c_b, delay)
        return num / den, back / den


def t_h(s, alpha_h, beta_h, kappa_h, tau) -> ArrayC:
    """Human link TF T_H(s), eq. (HV_TF)."""
    return link_tf(s, alpha_h * np.asarray(kappa_h), -(np.asarray(alpha_h) + beta_h), beta_h, tau)[0]


def t_acc(s, alpha, beta, kappa, sigma) -> ArrayC:
    """ACC link TF T(s), eq. (ACC_TF)."""
    return link_tf(s, alpha * np.asarray(kappa), -(np.asarray(alpha) + beta), beta, sigma)[0]


def t_atc(s, alpha, beta, beta_b, kappa, sigma) -> tuple[ArrayC, ArrayC]:
    """ATC link TFs (T_F(s), T_B(s)), eq. (ATC_TF)."""
    return link_tf(s, alpha * np.asarray(kappa), -(np.asarray(alpha) + beta + beta_b), beta, sigma, beta_b)


def gamma(s, n: int, p: ChainParams) -> ArrayC:
    """Gamma(s) = T_H(s)^N of N identical human drivers, eq. (HV_H2TTF)."""
    n = check_n(n)
    return t_h(s, p.alpha_h, p.beta_h, p.kappa_h, p.tau) ** n


def ego_coefficients(controller: str, p: ChainParams):
    """(c_h, c_v, c_a, c_b, delay) of the ego for each controller (eqs. ACC_matrices, ATC_matrices;
    TC/CC are the alpha = 0 cases; 'human' puts a human driver in the ego's place)."""
    p = forced(check_controller(controller), p)
    if controller == "human":
        a, b = np.asarray(p.alpha_h, float), np.asarray(p.beta_h, float)
        return a * p.kappa_h, -(a + b), b, 0.0 * a, p.tau
    a, b, bb = np.asarray(p.alpha, float), np.asarray(p.beta, float), np.asarray(p.beta_b, float)
    return a * p.kappa, -(a + b + bb), b, bb, p.sigma


def chain_parts(controller: str, p: ChainParams, n: int, s):
    """(num, R, degree) with G(s) = num / R for the ego + N humans (+ tail connected for ATC/TC).

    R(s) = e^{-s sigma} D_FB(s) - e^{-s sigma} beta_B s Gamma(s) is the (virtual-)ring characteristic
    function divided by D_H^N (second line of eq. ATC_plant_stability_decomposition); ``degree`` is its
    leading power of s (2, or 1 when c_h = 0 and s was cancelled).
    """
    c_h, c_v, c_a, c_b, delay = ego_coefficients(controller, p)
    with np.errstate(invalid="ignore", divide="ignore"):
        _, num, den, back = _link_parts(s, c_h, c_v, c_a, c_b, delay)
        g = gamma(s, n, p)
    degree = np.where(np.asarray(c_h) != 0.0, 2, 1)
    if np.all(np.asarray(c_b) == 0.0):
        return num * g, den, degree
    return num * g, den - back * g, degree


def head_to_tail(controller: str, p: ChainParams, n: int, s) -> ArrayC:
    """G(s) of eq. (ACC_H2TTF) / (ATC_H2TTF) for the controller followed by N human drivers."""
    num, r, _ = chain_parts(controller, p, n, s)
    with np.errstate(invalid="ignore", divide="ignore"):
        return num / r


CHAIN_TF_CELLS = 4_000_000   #: complex matrix entries per batched solve of :func:`chain_tf` (memory bound)


def chain_tf(chain: Chain | DDE, s) -> ArrayC:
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


def amplification(g: Callable | Chain | DDE | np.ndarray, omega) -> np.ndarray:
    """|G(i omega)| [-] for a callable G(s), a chain/DDE, or already evaluated values; omega in rad/s."""
    omega = np.asarray(omega, dtype=float)
    if isinstance(g, (Chain, DDE)):
        return np.abs(chain_tf(g, 1j * omega))
    if callable(g):
        return np.abs(g(1j * omega))
    return np.abs(np.asarray(g))
