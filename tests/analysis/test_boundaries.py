"""Every closed-form Appendix boundary, sampled, lies on |G(i w)| = 1 or has a root on the imaginary axis,
and the classification changes across it."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from sumo_vring.analysis import chain_dde
from sumo_vring.analysis import boundaries as bd
from sumo_vring.analysis.roots import rightmost_roots
from sumo_vring.analysis.closed_forms import t_h

from analysis_helpers import P, chain, parts, point
from analysis_helpers import g as head_to_tail


W = np.linspace(0.4, 2.4, 6)


@pytest.mark.parametrize("n", [0, 1, 3])
@pytest.mark.parametrize("k", [0.7, 2.0, 3.5, 5.5])
def test_atc_string_curve_has_unit_gain(n, k):
    a, b = bd.string_alpha_beta(P, n, W, k)           # eq. (ATC_string)
    g = head_to_tail("atc", {**P, **dict(alpha=a, beta=b)}, n, 1j * W)
    assert_allclose(np.abs(g), 1.0, atol=1e-6)
    assert_allclose(np.angle(g * np.exp(1j * k)), 0.0, atol=1e-6)   # G = e^{-iK}


@pytest.mark.parametrize("controller,alpha", [("atc", 0.1), ("tc", 0.0)])
@pytest.mark.parametrize("k", [1.0, 3.0, 5.0])
def test_beta_b_form_string_curve_has_unit_gain(controller, alpha, k):
    p = {**P, **dict(alpha=alpha)}
    bb, b = bd.string_beta_b_beta(p, 3, W, k)
    assert_allclose(np.abs(head_to_tail(controller, {**p, **dict(beta_b=bb, beta=b)}, 3, 1j * W)), 1.0, atol=1e-6)


@pytest.mark.parametrize("k", [0.5, 2.0, 4.0])
def test_human_string_curve_eq_hv_string(k):
    a, b = bd.human_string(P, W, k)
    assert_allclose(np.abs(t_h(1j * W, a, b, P["kappa_h"], P["tau"])), 1.0, atol=1e-6)


def test_omega0_string_boundaries():
    # eq. (ACC_string0) and the ATC omega = 0 forms: P(0) = 0, i.e. (ln G)''(0) = 0
    from sumo_vring.analysis.stability import low_frequency_index
    for n in (0, 2):
        beta = 0.9
        a = float(bd.string0_alpha(P, n, beta))
        g = lambda s: head_to_tail("atc", {**P, **dict(alpha=a, beta=beta)}, n, s)
        assert_allclose(low_frequency_index(g, 1e-4), 0.0, atol=1e-5)
    bb = float(bd.string0_beta_b({**P, **dict(alpha=0.1)}, 3, 0.8))
    g = lambda s: head_to_tail("atc", {**P, **dict(alpha=0.1, beta=0.8, beta_b=bb)}, 3, s)
    assert_allclose(low_frequency_index(g, 1e-4), 0.0, atol=1e-5)


@pytest.mark.parametrize("n", [1, 3])
def test_plant_curves_put_a_root_on_the_axis(n):
    w = np.linspace(0.5, 2.0, 4)
    a, b = bd.ring_plant(P, n, w, "alpha")               # eq. (ATC_plant_4)
    _, r, _ = parts("atc", {**P, **dict(alpha=a, beta=b)}, n, 1j * w)
    assert_allclose(np.abs(r), 0.0, atol=1e-9)
    a, b = bd.ego_plant({**P, **dict(beta_b=0.0)}, w)           # eq. (ACC_plant)
    _, r, _ = parts("acc", {**P, **dict(alpha=a, beta=b)}, 0, 1j * w)
    assert_allclose(np.abs(r), 0.0, atol=1e-9)
    a, b = bd.human_plant(P, w)
    _, r, _ = parts("human", {**P, **dict(alpha_h=a, beta_h=b)}, 0, 1j * w)
    assert_allclose(np.abs(r), 0.0, atol=1e-9)
    # the spectral method finds that root on the axis (to 1e-6)
    a, b = bd.ring_plant(P, n, np.array([1.0]), "alpha")
    lam = rightmost_roots(chain_dde(chain("atc", n, dict(alpha=a[0], beta=b[0])).linear_chain()), 1)[0]
    assert_allclose([lam.real, lam.imag], [0.0, 1.0], atol=1e-6)


def _cls(p, n, controller="acc"):
    r = point(controller, {k: p[k] for k in ("alpha", "beta")}, n)
    return 2 if r.string_stable else int(r.plant_stable)


def test_classification_changes_across_curves():
    # ACC N = 0: plant boundary (ACC_plant) at Omega = 1.5; omega = 0 string boundary alpha = 2 (kappa - beta)
    a, b = bd.ego_plant({**P, **dict(beta_b=0.0)}, np.array([1.5]))
    assert _cls({**P, **dict(alpha=a[0], beta=b[0] + 0.05)}, 0) >= 1       # more damping: plant stable
    assert _cls({**P, **dict(alpha=a[0], beta=b[0] - 0.05)}, 0) == 0
    beta = 0.4
    a0 = 2 * (P["kappa"] - beta)
    assert _cls({**P, **dict(alpha=a0 - 0.02, beta=beta)}, 0) == 1
    assert _cls({**P, **dict(alpha=a0 + 0.02, beta=beta)}, 0) == 2
