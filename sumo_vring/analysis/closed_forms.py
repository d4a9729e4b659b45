"""Closed-form transfer functions of the paper's chain (Example 4, Sec. 5): the fast path of the charts and
the cross-check of the linearisation.

The chain is an ego vehicle followed by N identical human drivers; for ATC/TC the ego reads vehicle -N.
Its parameters are a :class:`~sumo_vring.analysis.params.ChainParams` (fields may be arrays, broadcast
together, for charts); the controller names the paper's special case (eqs. ACC_matrices, ATC_matrices; TC
and CC are the alpha = 0 cases, 'human' puts a human driver in the ego's place):

* link TF, eqs. (HV_TF), (ACC_TF):  T(s) = (gamma s^2 + c_a s + c_h) / (s^2 e^{s tau} - c_v s + c_h)
  (gamma: the acceleration feedback of ACC/ATC, 0 in the paper and by default)
  e.g. T_H(s) = (beta_H s + alpha_H kappa_H) / (s^2 e^{s tau} + (alpha_H + beta_H) s + alpha_H kappa_H)
* ATC, eq. (ATC_TF): T_F = (beta s + alpha kappa) / D_FB, T_B = beta_B s / D_FB
* Gamma(s) = T_H(s)^N, eq. (HV_H2TTF)
* head-to-tail, eqs. (ACC_H2TTF), (ATC_H2TTF): G = T_F Gamma / (1 - T_B Gamma)

:func:`ego_link` and :func:`human_link` give the same chain as :class:`~sumo_vring.analysis.linearise.LinearLink`
coefficients (c_h = alpha kappa, c_v = -(alpha + beta + beta_B), ...), which is what the charts and points
compute with (:mod:`sumo_vring.analysis.ego_chain`); ``tests/analysis/test_closed_forms.py`` checks that the
linearised laws give the same transfer functions and charts to round-off. Frequencies omega in rad/s.
"""

from __future__ import annotations

import numpy as np

from sumo_vring.analysis.ego_chain import EgoChain
from sumo_vring.analysis.linearise import LinearLink
from sumo_vring.analysis.params import ChainParams, check_controller, check_n, forced, has_headway_term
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


def gamma(s, n: int, p: ChainParams) -> ArrayC:
    """Gamma(s) = T_H(s)^N of N identical human drivers, eq. (HV_H2TTF)."""
    n = check_n(n)
    return t_h(s, p.alpha_h, p.beta_h, p.kappa_h, p.tau) ** n


def ego_coefficients(controller: str, p: ChainParams):
    """(c_h, c_v, c_a, c_b, delay) of the ego for each controller (eqs. ACC_matrices, ATC_matrices;
    TC/CC are the alpha = 0 cases; 'human' puts a human driver in the ego's place). The acceleration
    feedback is :func:`ego_accel`."""
    p = forced(check_controller(controller), p)
    if controller == "human":
        a, b = np.asarray(p.alpha_h, float), np.asarray(p.beta_h, float)
        return a * p.kappa_h, -(a + b), b, 0.0 * a, p.tau
    a, b, bb = np.asarray(p.alpha, float), np.asarray(p.beta, float), np.asarray(p.beta_b, float)
    return a * p.kappa, -(a + b + bb), b, bb, p.sigma


def ego_accel(controller: str, p: ChainParams):
    """c_accel = gamma [s] of the ego (ACC, ATC; 0 for TC, CC and a human ego): a float 0.0 if gamma is 0."""
    g = forced(check_controller(controller), p).gamma
    return 0.0 if np.ndim(g) == 0 and float(g) == 0.0 else np.asarray(g, float)


def ego_link(controller: str, p: ChainParams) -> LinearLink:
    """The ego's coefficients as a LinearLink (array fields for a chart); c_behind = (beta_B,) for ATC/TC."""
    c_h, c_v, c_a, c_b, delay = ego_coefficients(controller, p)
    behind = () if controller in ("acc", "cc", "human") else (c_b,)
    return LinearLink(c_h, c_v, (c_a,), behind, delay, has_headway_term(controller), ego_accel(controller, p))


def link_from_gains(alpha: float, beta: float, kappa: float, delay: float,
                    beta_b: tuple[float, ...] = (), gamma: float = 0.0) -> LinearLink:
    """Closed-form coefficients of eqs. (ACC_matrices)/(ATC_matrices): c_h = alpha kappa, c_v = -(alpha + beta + sum beta_B),
    c_accel = gamma."""
    return LinearLink(c_h=alpha * kappa, c_v=-(alpha + beta + sum(beta_b)), c_ahead=(beta,),
                      c_behind=tuple(beta_b), delay=delay, c_accel=gamma)


def human_link(alpha_h, beta_h, kappa_h, tau) -> LinearLink:
    """One human driver, eq. (HV_matrices): c_h = alpha_H kappa_H, c_v = -(alpha_H + beta_H), c_ahead = beta_H
    (arrays allowed: a chart's pixels)."""
    a_h, b_h = np.asarray(alpha_h, float), np.asarray(beta_h, float)
    return LinearLink(a_h * kappa_h, -(a_h + b_h), (b_h,), (), tau)


def chain_parts(controller: str, p: ChainParams, n: int, s):
    """(num, R, degree) with G(s) = num / R for the ego + N humans (+ tail connected for ATC/TC).

    R(s) = e^{-s sigma} D_FB(s) - e^{-s sigma} beta_B s Gamma(s) is the (virtual-)ring characteristic
    function divided by D_H^N (second line of eq. ATC_plant_stability_decomposition); ``degree`` is its
    leading power of s (2, or 1 when c_h = 0 and s was cancelled).
    """
    c_h, c_v, c_a, c_b, delay = ego_coefficients(controller, p)
    with np.errstate(invalid="ignore", divide="ignore"):
        _, num, den, back = link_parts(s, c_h, c_v, c_a, c_b, delay, ego_accel(controller, p))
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


def ego_chain(controller: str, p: ChainParams, n: int, ring: bool = False) -> EgoChain:
    """The paper's chain as LinearLink coefficients: the ego (:func:`ego_link`), N identical humans
    (:func:`human_link`), ATC/TC connected to vehicle -N (on a ring: N + 1 vehicles, the ego follows the last)."""
    n = check_n(n)
    ego = ego_link(controller, forced(controller, p))
    human = human_link(p.alpha_h, p.beta_h, p.kappa_h, p.tau)
    return EgoChain(ego, (), (human,) * n, (n,) * len(ego.c_behind), ring)
