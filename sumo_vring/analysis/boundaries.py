"""Closed-form stability boundaries of the Appendix as parametric curves (paper eqs. ATC_plant_1..4,
ATC_string, ACC_plant0, ACC_plant, ACC_string0, ACC_string, HV_string and the ring cases).

Each curve is returned in the coordinates of a chart plane: (beta, alpha), (beta, beta_b) or, for human
chains, (beta_h, alpha_h). Frequencies Omega, omega in rad/s; K in [0, 2 pi) is the wave number of
eq. (string_stability_limit): G(i omega) = e^{-i K}.

The Appendix curves are for gamma = 0 (no acceleration feedback). With gamma != 0 (or gamma an axis) only
the curves gamma does not enter are drawn: the s = 0 line and the ego's own plant boundary (ATC_plant_1, _2:
the ego's D(s) has no gamma, which multiplies V_1 only); the ring and string curves are left to the grid.

Derived here (not in the paper): for TC/CC (alpha = 0, the headway state dropped) the s = 0 plant
boundary is beta = 0, since R(0) = beta for R(s) = s + e^{-s sigma} (beta + beta_B - beta_B Gamma(s)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from typing import Mapping

from sumo_vring.analysis.params import OMEGA_MAX, check_n
from sumo_vring.analysis.closed_forms import gamma

#: the paper's symbols (alpha, beta, beta_b, sigma, kappa, gamma, alpha_h, beta_h, tau, kappa_h), scalars:
#: :func:`sumo_vring.analysis.laws.symbols` of the chart's law and fixed values
Symbols = Mapping[str, float]

FREQ_POINTS = 600       #: samples of Omega or omega per curve
K_VALUES = 12           #: wave numbers K = 2 pi j / K_VALUES for the omega > 0 string curves


@dataclass(frozen=True)
class Curve:
    kind: str            #: 'plant0' (s = 0), 'plant' (s = +-i Omega), 'string0' (omega = 0), 'string', 'ring'
    x: np.ndarray        #: plane[0] values along the curve
    y: np.ndarray        #: plane[1] values
    freq: np.ndarray     #: Omega or omega along the curve [rad/s] (nan for straight lines)
    k: float = 0.0       #: wave number K [rad] (string curves)
    equation: str = ""


def _gamma_ri(w, n, p):
    g = gamma(1j * np.asarray(w), n, p["alpha_h"], p["beta_h"], p["kappa_h"], p["tau"])
    return g.real, g.imag


def ego_plant(p: Symbols, w):
    """eq. (ATC_plant_2) / (ACC_plant): D(T_B)(i Omega) = 0 -> (alpha, beta) for the given beta_B."""
    a = w**2 * np.cos(w * p["sigma"]) / p["kappa"]
    return a, w * np.sin(w * p["sigma"]) - a - p["beta_b"]


def ring_plant(p: Symbols, n: int, w, solve_for: str = "alpha"):
    """eq. (ATC_plant_4): the virtual ring 1 - T_B Gamma = 0 at s = i Omega.

    solve_for='alpha' -> (alpha, beta) given beta_B; 'beta_b' -> (beta_B, beta) given alpha.
    """
    gr, gi = _gamma_ri(w, n, p)
    c, s = np.cos(w * p["sigma"]), np.sin(w * p["sigma"])
    if solve_for == "alpha":
        a = (w**2 * c - w * gi * p["beta_b"]) / p["kappa"]
        return a, w * s - a - (1 - gr) * p["beta_b"]
    with np.errstate(divide="ignore", invalid="ignore"):
        bb = (w**2 * c - p["alpha"] * p["kappa"]) / (w * gi)
    return bb, w * s - p["alpha"] - (1 - gr) * bb


def string0_alpha(p: Symbols, n: int, beta):
    """eq. (ACC_string0) and its ATC form: the omega = 0 string boundary alpha(beta) (besides alpha = 0)."""
    q = n * p["kappa"]**2 / (p["alpha_h"] * p["kappa_h"]**2) * (p["alpha_h"] + 2 * p["beta_h"] - 2 * p["kappa_h"])
    return 2 * (p["kappa"] - beta + n * p["kappa"] / p["kappa_h"] * p["beta_b"]) / (1 + q)


def string0_beta_b(p: Symbols, n: int, beta):
    """The omega = 0 string boundary beta_B(beta) of ATC at fixed alpha (N >= 1)."""
    q = n * p["alpha"] * p["kappa"]**2 / (p["alpha_h"] * p["kappa_h"]**2) * (p["alpha_h"] + 2 * p["beta_h"] - 2 * p["kappa_h"])
    return p["kappa_h"] / (2 * n * p["kappa"]) * (p["alpha"] + 2 * beta - 2 * p["kappa"] + q)


def string_alpha_beta(p: Symbols, n: int, w, k: float):
    """eq. (ATC_string) (and ACC_string for beta_B = 0): (alpha, beta) on G(i omega) = e^{-iK}."""
    gr, gi = _gamma_ri(w, n, p)
    g2 = gr**2 + gi**2
    ws, bb, ka = w * p["sigma"], p["beta_b"], p["kappa"]
    den = w * (gr * np.sin(k) + gi * np.cos(k)) - ka * (1 + g2 - 2 * gr * np.cos(k) + 2 * gi * np.sin(k))
    a = (w**2 * (gi * np.sin(ws - k) + gr * np.cos(ws - k) - np.cos(ws))
         + bb * w * (g2 * np.sin(k) - gr * np.sin(k) + gi * (1 - np.cos(k)))) / den
    b = (w**2 * np.cos(ws) - ka * w * (gi * np.cos(ws - k) - gr * np.sin(ws - k) + np.sin(ws))
         + bb * (-w * gi + ka * (1 + g2 * np.cos(k) - gr * (1 + np.cos(k)) + gi * np.sin(k)))) / den
    return a, b


def string_beta_b_beta(p: Symbols, n: int, w, k: float):
    """Second form of eq. (ATC_string): (beta_B, beta) on G(i omega) = e^{-iK} at fixed alpha."""
    gr, gi = _gamma_ri(w, n, p)
    g2 = gr**2 + gi**2
    ws, a, ka = w * p["sigma"], p["alpha"], p["kappa"]
    den = w * (gi * (1 - np.cos(k)) - gr * np.sin(k) + g2 * np.sin(k))
    bb = (w**2 * (-gi * np.sin(ws - k) - gr * np.cos(ws - k) + np.cos(ws))
          + a * w * (gr * np.sin(k) + gi * np.cos(k))
          - a * ka * (1 + g2 - 2 * gr * np.cos(k) + 2 * gi * np.sin(k))) / den
    b = (w**2 * (gi * np.sin(ws) - (1 - gr) * np.cos(ws)) - a * w * gi
         + a * ka * (1 + g2 * np.cos(k) - gr * (1 + np.cos(k)) + gi * np.sin(k))) / den
    return bb, b


def human_plant(p: Symbols, w):
    """Human-driven chain: alpha_H = Omega^2 cos(Omega tau) / kappa_H, beta_H = Omega sin(Omega tau) - alpha_H."""
    a = w**2 * np.cos(w * p["tau"]) / p["kappa_h"]
    return a, w * np.sin(w * p["tau"]) - a


def human_string(p: Symbols, w, k: float):
    """eq. (HV_string): (alpha_H, beta_H) on T_H(i omega) = e^{-iK}; ring: K = 2 pi k / (N + 1)."""
    den = w * np.sin(k) - 2 * p["kappa_h"] * (1 - np.cos(k))
    a = w**2 * (np.cos(w * p["tau"] - k) - np.cos(w * p["tau"])) / den
    b = (w**2 * np.cos(w * p["tau"]) + p["kappa_h"] * w * (np.sin(w * p["tau"] - k) - np.sin(w * p["tau"]))) / den
    return a, b


def _line(kind, x, y, eq):
    return Curve(kind, np.asarray(x, float), np.asarray(y, float), np.full(len(x), np.nan), 0.0, eq)


def boundaries(controller: str, plane: tuple[str, str], p: Symbols, n: int,
               xlim: tuple[float, float], ylim: tuple[float, float], omega_max: float = OMEGA_MAX,
               k_values: int = K_VALUES) -> list[Curve]:
    """All closed-form boundary curves of the paper's ``controller`` (acc, atc, tc, cc, human; none for any other
    law) in this plane (clipped by the caller); ``p`` the chart's fixed symbols (:data:`Symbols`)."""
    n = check_n(n)
    p = {k: float(np.asarray(v)) for k, v in p.items()}
    w = np.linspace(omega_max / FREQ_POINTS, omega_max, FREQ_POINTS)
    ks = 2 * np.pi * np.arange(k_values) / k_values
    xs = np.linspace(*xlim, 2)
    out: list[Curve] = []
    plane = tuple(plane)
    if "gamma" in plane:
        return []
    if np.any(np.asarray(p["gamma"]) != 0.0):     # see the module docstring
        return [c for c in boundaries(controller, plane, {**p, "gamma": 0.0}, n, xlim, ylim, omega_max, k_values)
                if c.equation in ("ATC_plant_1", "ATC_plant_2")]
    with np.errstate(divide="ignore", invalid="ignore"):
        if controller in ("acc", "atc") and plane == ("beta", "alpha"):
            out.append(_line("plant0", xs, [0, 0], "ATC_plant_1"))
            a, b = ego_plant(p, w)
            out.append(Curve("plant", b, a, w, 0.0, "ATC_plant_2"))
            if controller == "atc" and n > 0:
                a, b = ring_plant(p, n, w, "alpha")
                out.append(Curve("plant", b, a, w, 0.0, "ATC_plant_4"))
            out.append(_line("string0", xs, string0_alpha(p, n, xs), "ACC_string0"))
            for k in ks[1:]:
                a, b = string_alpha_beta(p, n, w, k)
                out.append(Curve("string", b, a, w, float(k), "ATC_string"))
        elif controller in ("atc", "tc") and plane == ("beta", "beta_b"):
            if controller == "tc":
                out.append(_line("plant0", [0, 0], ylim, "TC s=0: beta = 0 (derived)"))
            if n > 0:
                bb, b = ring_plant(p, n, w, "beta_b")
                out.append(Curve("plant", b, bb, w, 0.0, "ATC_plant_4"))
                if controller == "atc":
                    out.append(_line("string0", xs, string0_beta_b(p, n, xs), "ATC omega=0"))
                for k in ks[1:]:
                    bb, b = string_beta_b_beta(p, n, w, k)
                    out.append(Curve("string", b, bb, w, float(k), "ATC_string (beta_B form)"))
        elif controller == "human" and plane == ("beta_h", "alpha_h"):
            out.append(_line("plant0", xs, [0, 0], "alpha_H = 0"))
            a, b = human_plant(p, w)
            out.append(Curve("plant", b, a, w, 0.0, "human plant"))
            out.append(_line("string0", xs, 2 * (p["kappa_h"] - xs), "alpha_H = 2 (kappa_H - beta_H)"))
            for k in ks[1:]:
                a, b = human_string(p, w, k)
                out.append(Curve("string", b, a, w, float(k), "HV_string"))
    return out
