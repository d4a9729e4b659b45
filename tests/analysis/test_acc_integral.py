"""The book's ACC with an integral term (eta) and the drag derivative d (Orosz & Molnar 2025, Sec. 3.3;
controllers/acc_integral.py), a registered law like any other: linearised, charted, simulated in SUMO.

Reference, derived from the book's model h' = v_1 - v, v' = -p(v) + u(t - sigma), z' = V(h) - v,
u = alpha (V(h) - v) + beta (v_1 - v) + eta z, linearised (p'(v*) = d, V'(h*) = kappa) and Laplace transformed:

    T(s) = (beta s^2 + alpha kappa s + eta kappa)
           / ((s^3 + d s^2) e^{s sigma} + (alpha + beta) s^2 + (alpha kappa + eta) s + eta kappa),

its s = i Omega plant boundary as the book's StabilityChartChainACC.m writes it,
    alpha = (Omega^2 cos(Omega sigma) + d Omega sin(Omega sigma) - eta) / kappa,
    beta = Omega sin(Omega sigma) - d cos(Omega sigma) + eta kappa / Omega^2 - alpha,
and, for eta = 0, its omega = 0 string boundary alpha = -(beta + d - kappa - kappa d sigma)
+- sqrt((beta + d - kappa - kappa d sigma)^2 - d (d + 2 beta)).
"""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from controllers.acc_integral import ACCIntegral
from sumo_vring.analysis.charts import classify, grid_values
from sumo_vring.analysis.laws import law_chain
from sumo_vring.analysis.linearise import linearise
from sumo_vring.analysis.scenario_link import load, scenario_chain
from sumo_vring.analysis.stability import analyse, low_frequency_index
from sumo_vring.analysis.transfer import predecessor_tfs

A, B, ETA, KAPPA, SIGMA = 0.4, 0.5, 0.1, 0.6, 0.6     # the law's defaults; kappa of the linear policy
D = 2 * 0.45 / 1500 * 20.0                             # the book's car: 2 k / m v*, k = 0.45, m = 1500 kg
S = 1j * np.linspace(0.05, 4.0, 30)


def t_book(s, a=A, b=B, eta=ETA, k=KAPPA, sig=SIGMA, d=D):
    return (b * s**2 + a * k * s + eta * k) / ((s**3 + d * s**2) * np.exp(s * sig) + (a + b) * s**2
                                              + (a * k + eta) * s + eta * k)


def test_linearised_integral_state():
    link = linearise(ACCIntegral(), 20.0)
    assert_allclose([link.c_int, link.int_h, link.int_v], [ETA, KAPPA, -1.0], rtol=1e-9)
    assert_allclose([link.c_h, link.c_v, link.c_ahead[0]], [A * KAPPA, -(A + B), B], rtol=1e-8)


def test_link_tf_is_the_books():
    ego = law_chain("acc_integral", 0, {"d": D}).ego
    assert_allclose(predecessor_tfs(ego, S)[0], t_book(S), rtol=1e-8)
    # a scenario vehicle with resistance = true gets d = 2 c_r v* (c_r = 0.0003 1/m, the [energy] default:
    # the book's k / m for a car), so the shipped preset's ego has the book's d
    sc = load("acc-integral")
    assert_allclose(scenario_chain(sc).links[0].drag, D, rtol=1e-12)
    assert_allclose(predecessor_tfs(scenario_chain(sc).links[0], S)[0], t_book(S), rtol=1e-8)


@pytest.mark.parametrize("omega", [0.4, 1.2, 2.5])
def test_the_books_plant_boundary_puts_a_root_on_the_axis(omega):
    a = (omega**2 * np.cos(omega * SIGMA) + D * omega * np.sin(omega * SIGMA) - ETA) / KAPPA
    b = omega * np.sin(omega * SIGMA) - D * np.cos(omega * SIGMA) + ETA * KAPPA / omega**2 - a
    r = analyse(law_chain("acc_integral", 0, {"d": D, "alpha": a, "beta": b}))
    assert_allclose(r.rightmost_root, (0.0, omega), atol=1e-7)


@pytest.mark.parametrize("beta", [0.1, 0.2])
def test_the_books_omega0_string_boundary_without_integral(beta):
    c = beta + D - KAPPA - KAPPA * D * SIGMA
    # the upper branch (the lower one, alpha ~ 0.003 1/s here, is too close to alpha kappa = 0 for the finite
    # difference of low_frequency_index at its step)
    for a in (-c + np.sqrt(c * c - D * (D + 2 * beta)),):
        g = lambda s: t_book(s, a=a, b=beta, eta=0.0)
        assert_allclose(low_frequency_index(g, 1e-4), 0.0, atol=1e-5)      # the book's formula
        chain = law_chain("acc_integral", 0, {"d": D, "alpha": a, "beta": beta, "eta": 0.0})
        assert_allclose(low_frequency_index(lambda s: predecessor_tfs(chain.ego, s)[0], 1e-4), 0.0, atol=1e-5)


@pytest.mark.parametrize("plane,ring", [(("beta", "alpha"), False), (("beta", "eta"), False),
                                        (("beta", "alpha"), True)])
def test_chart_agrees_with_the_roots(plane, ring):
    # the argument principle (degree 3 with the integral) against the spectral roots, pixel by pixel
    x = np.linspace(-0.5, 1.5, 9)
    y = np.linspace(0.0, 1.0, 7) if plane[1] == "eta" else np.linspace(-0.2, 1.4, 7)
    n = 3 if ring else 1
    grid = classify(law_chain("acc_integral", n, {"d": D, **grid_values(plane, x, y)}, ring), plane, x, y)
    for i in range(y.size):
        for j in range(x.size):
            r = analyse(law_chain("acc_integral", n, {"d": D, plane[0]: x[j], plane[1]: y[i]}, ring))
            want = (2 if r.plant_stable else 0) if ring else (2 if r.string_stable else int(r.plant_stable))
            assert grid.classes[i, j] == want, (x[j], y[i], r.rightmost_root)


def test_without_integral_and_drag_it_is_acc():
    x, y = np.linspace(0.0, 2.0, 31), np.linspace(0.0, 2.0, 31)
    plane = ("beta", "alpha")
    acc = classify(law_chain("acc", 2, grid_values(plane, x, y)), plane, x, y)
    acci = classify(law_chain("acc_integral", 2, {"eta": 0.0, **grid_values(plane, x, y)}), plane, x, y)
    assert (acc.classes == acci.classes).all()


def test_in_sumo_the_integral_removes_the_steady_headway_error(tmp_path):
    # lead at constant v* = 20 m/s, the CAV with road resistance p(v) = a_r + c_r v^2 = 0.0981 + 0.0003 * 400
    # m/s^2: at equilibrium ACC needs alpha (V(h) - v*) = p(v*), i.e. h = h* + p / (alpha kappa); with the
    # integral eta z* = p and h = h*(v*) = h_st + v* / kappa = 5 + 20 / 0.6 m
    from sumo_vring.engines.single import simulate
    from sumo_vring.scenario import load_scenario
    root = __import__("pathlib").Path(__file__).resolve().parents[2]
    text = (root / "sumo_vring" / "presets" / "acc-integral.toml").read_text()
    plain = tmp_path / "acc.toml"
    plain.write_text(text.replace('law = "acc_integral"\neta = 0.1', 'law = "acc"'))
    h_star, p = 5.0 + 20.0 / 0.6, 0.0981 + 0.0003 * 400.0
    over = ["duration=150", "step=0.05", "lead.accel=[[0.0, 0.0]]"]
    for scenario, want in ((load_scenario("acc-integral", over), h_star),
                           (load_scenario(str(plain), over), h_star + p / (A * KAPPA))):
        r = simulate(scenario, "sumo")
        assert r.status == "ok"
        assert_allclose(r.headway[-1, 1], want, atol=2e-3)      # metres; the slowest root decays as e^{-0.12 t}
