"""The paper's closed-form transfer functions (Example 4, Sec. 5), as pure functions of its symbols
(scipy.signal style: arrays in, arrays out, s in 1/s): the boundary curves (:mod:`boundaries`) and the tests'
cross-check of the linearised laws (``tests/analysis/test_linear_links.py``: the same transfer functions and
charts to round-off). Systems are built by :func:`sumo_vring.analysis.laws.law_chain`, never from here.

The chain is an ego vehicle followed by N identical human drivers; for ATC/TC the ego reads vehicle -N:

* link TF, eqs. (HV_TF), (ACC_TF):  T(s) = (gamma s^2 + c_a s + c_h) / (s^2 e^{s tau} - c_v s + c_h)
  (gamma: the acceleration feedback of ACC/ATC, 0 in the paper and by default)
  e.g. T_H(s) = (beta_H s + alpha_H kappa_H) / (s^2 e^{s tau} + (alpha_H + beta_H) s + alpha_H kappa_H)
* ATC, eq. (ATC_TF): T_F = (beta s + alpha kappa) / D_FB, T_B = beta_B s / D_FB
* Gamma(s) = T_H(s)^N, eq. (HV_H2TTF)
* head-to-tail, eqs. (ACC_H2TTF), (ATC_H2TTF): G = T_F Gamma / (1 - T_B Gamma)

The paper's special cases are values of the symbols (Sec. 4): ACC is beta_B = 0, TC is alpha = 0, CC both,
and a human ego has the humans' symbols (:func:`sumo_vring.analysis.laws.symbols` gives them for a law).
Frequencies omega in rad/s.
"""

from __future__ import annotations

import numpy as np

from sumo_vring.analysis.linearise import LinearLink
from sumo_vring.analysis.params import check_n
from sumo_vring.analysis.transfer import ArrayC, link_parts, link_tf


def t_h(s, alpha_h, beta_h, kappa_h, tau) -> ArrayC:
    """Human link TF T_H(s), eq. (HV_TF)."""
    return link_tf(s, alpha_h * np.asarray(kappa_h), -(np.asarray(alpha_h) + beta_h), beta_h, tau)[0]


def t_acc(s, alpha, beta, kappa, sigma, gamma=0.0) -> ArrayC:
    """ACC link TF T(s), eq. (ACC_TF); with acceleration feedback gamma [s] the numerator gains gamma s^2."""
    return link_tf(s, alpha * np.asarray(kappa), -(np.asarray(alpha) + beta), beta, sigma, 0.0, gamma)[0]


def t_atc(s, alpha, beta, beta_b, kappa, sigma, gamma=0.0) -> tuple[ArrayC, ArrayC]:
    """ATC link TFs (T_F(s), T_B(s)), eq. (ATC_TF); gamma as in :func:`t_acc` (T_F only)."""
    return link_tf(s, alpha * np.asarray(kappa), -(np.asarray(alpha) + beta + beta_b), beta, sigma, beta_b, gamma)


def gamma(s, n: int, alpha_h, beta_h, kappa_h, tau) -> ArrayC:
    """Gamma(s) = T_H(s)^N of N identical human drivers, eq. (HV_H2TTF)."""
    return t_h(s, alpha_h, beta_h, kappa_h, tau) ** check_n(n)


def link_from_gains(alpha: float, beta: float, kappa: float, delay: float,
                    beta_b: tuple[float, ...] = (), gamma: float = 0.0) -> LinearLink:
    """Closed-form coefficients of eqs. (ACC_matrices)/(ATC_matrices): c_h = alpha kappa, c_v = -(alpha + beta + sum beta_B),
    c_accel = gamma."""
    return LinearLink(c_h=alpha * kappa, c_v=-(alpha + beta + sum(beta_b)), c_ahead=(beta,),
                      c_behind=tuple(beta_b), delay=delay, c_accel=gamma)


def human_link(alpha_h, beta_h, kappa_h, tau) -> LinearLink:
    """One human driver, eq. (HV_matrices): c_h = alpha_H kappa_H, c_v = -(alpha_H + beta_H), c_ahead = beta_H
    (arrays allowed)."""
    a_h, b_h = np.asarray(alpha_h, float), np.asarray(beta_h, float)
    return LinearLink(a_h * kappa_h, -(a_h + b_h), (b_h,), (), tau)


def chain_parts(s, n: int, *, alpha, beta, beta_b, kappa, sigma, alpha_h, beta_h, kappa_h, tau, gamma=0.0):
    """(num, R, degree) with G(s) = num / R for the ego + N humans, the ego connected to vehicle -N.

    R(s) = e^{-s sigma} D_FB(s) - e^{-s sigma} beta_B s Gamma(s) is the (virtual-)ring characteristic
    function divided by D_H^N (second line of eq. ATC_plant_stability_decomposition); ``degree`` is its
    leading power of s (2, or 1 when c_h = alpha kappa = 0 and s was cancelled).
    """
    a, b, bb = np.asarray(alpha, float), np.asarray(beta, float), np.asarray(beta_b, float)
    c_h = a * kappa
    c_g = 0.0 if np.ndim(gamma) == 0 and float(gamma) == 0.0 else np.asarray(gamma, float)
    with np.errstate(invalid="ignore", divide="ignore"):
        _, num, den, back = link_parts(s, c_h, -(a + b + bb), b, bb, sigma, c_g)
        g = t_h(s, alpha_h, beta_h, kappa_h, tau) ** check_n(n)
    degree = np.where(np.asarray(c_h) != 0.0, 2, 1)
    if np.all(bb == 0.0):
        return num * g, den, degree
    return num * g, den - back * g, degree


def head_to_tail(s, n: int, **symbols) -> ArrayC:
    """G(s) of eq. (ACC_H2TTF) / (ATC_H2TTF) for the ego followed by N human drivers (symbols of
    :func:`chain_parts`)."""
    num, r, _ = chain_parts(s, n, **symbols)
    with np.errstate(invalid="ignore", divide="ignore"):
        return num / r
