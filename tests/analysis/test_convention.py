"""One convention at alpha = 0 (sumo_vring.analysis.params): a zero headway coefficient c_h = alpha kappa of a
law that has a headway term is a marginal root s = 0, the s = 0 plant boundary; never plant stable. The
same verdict from the point analysis, the charts and the boundaries, for the ego (ACC, ATC, human) and for
the human drivers behind it; TC and CC have no headway term and are not affected.

Reference, derived: with c_h = 0 a vehicle's block of Delta(s) is [[s, 1], [0, s - e^{-s d} c_v]] (headway
h' = -v + v_ahead, nothing reads h), so det Delta has the factor s: a root at exactly 0.
"""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from sumo_vring.analysis.boundaries import boundaries
from sumo_vring.analysis.chain import LinearChain
from sumo_vring.analysis.charts import PLANT_UNSTABLE
from sumo_vring.analysis.closed_forms import human_link, link_from_gains
from sumo_vring.analysis.roots import chain_spectrum
from sumo_vring.analysis.stability import analyse_chain

from analysis_helpers import P, chart, closed, point

KAPPA_H = 0.6928203230


@pytest.mark.parametrize("controller,n,change", [
    ("acc", 0, {"alpha": 0.0}), ("atc", 3, {"alpha": 0.0}), ("acc", 2, {"kappa": 0.0}),
    ("human", 0, {"alpha_h": 0.0}), ("human", 3, {"alpha_h": 0.0}), ("acc", 2, {"alpha_h": 0.0}),
    ("atc", 2, {"kappa_h": 0.0}), ("tc", 2, {"alpha_h": 0.0}), ("cc", 1, {"alpha_h": 0.0})])
def test_zero_headway_gain_is_the_s0_boundary_in_point_and_chart(controller, n, change):
    # at the table's other parameters every other root is in the left half plane (checked: the same point
    # with the gain at 0.05 instead of 0 is plant stable), so the rightmost root is exactly s = 0
    (name, _), = change.items()
    near = point(controller, {name: 0.05}, n)
    assert near.plant_stable
    r = point(controller, change, n)
    assert not r.plant_stable and not r.string_stable
    assert r.rightmost_root == (0.0, 0.0)
    # the chart says the same: a 2 x 2 grid whose second column is the point
    axis = "beta" if controller != "human" else "beta_h"
    g = chart(controller, (axis, name), [0.3, P[axis]], [0.0, 0.05], n)
    assert g.classes[0, 1] == PLANT_UNSTABLE
    assert g.classes[1, 1] == (2 if near.string_stable else 1)


def test_tc_and_cc_have_no_headway_term():
    # alpha is not a parameter of TC/CC: the table point is plant stable although their c_h is 0
    for controller in ("tc", "cc"):
        r = point(controller, {}, 2)
        assert r.plant_stable and r.rightmost_root[0] < -0.1


def test_human_chart_row_alpha_h_0_is_a_plant_boundary_and_drawn_as_one():
    x = np.linspace(0.1, 1.5, 8)
    g = chart("human", ("beta_h", "alpha_h"), x, [0.0, 0.2, 0.4], 1)
    assert np.all(g.classes[0] == PLANT_UNSTABLE)
    for j, b in enumerate(x):      # the rows above agree with the point analysis
        for i, a in ((1, 0.2), (2, 0.4)):
            r = point("human", dict(alpha_h=a, beta_h=b), 1)
            assert g.classes[i, j] == (2 if r.string_stable else int(r.plant_stable)), (a, b)
    curves = boundaries("human", ("beta_h", "alpha_h"), closed("human", P), 1, (0.0, 2.0), (0.0, 2.0))
    plant0 = [c for c in curves if c.kind == "plant0"]
    assert len(plant0) == 1 and np.all(plant0[0].y == 0.0)     # drawn at alpha_H = 0
    curves = boundaries("acc", ("beta", "alpha"), closed("acc", P), 1, (0.0, 2.0), (0.0, 2.0))
    assert [np.all(c.y == 0.0) for c in curves if c.kind == "plant0"] == [True]


def test_multiplicity_of_the_marginal_root():
    # ACC followed by 3 humans with alpha_H = 0: det Delta = D_ACC (s (s - e c_v))^3, a triple root at 0
    spec = chain_spectrum(LinearChain((link_from_gains(0.4, 0.5, 0.6, 0.6),) + (human_link(0.0, 0.6, KAPPA_H, 0.8),) * 3),
                          3)
    assert spec.roots[0] == 0 and spec.mult[0] == 3


def test_ring_all_neutral_and_one_neutral():
    # a ring of 6 humans with alpha_H = 0: modes s (s - e^{-s tau} beta_H (omega^{-1} - 1)); mode 0 is s^2,
    # the trivial root removed leaves s = 0 (and 5 more from the other modes' headways): marginal
    res = analyse_chain(LinearChain((human_link(0.0, 0.6, KAPPA_H, 0.8),) * 6, ring=True))
    assert res.rightmost_root == (0.0, 0.0) and not res.plant_stable
    # one neutral driver among stable ones (alpha_H = 0.5, beta_H = 0.8, tau = 0.3: a stable ring, see
    # test_rings): every common speed is an equilibrium (the neutral driver's headway takes up the rest), a
    # root at s = 0 besides the trivial one: det Delta / s vanishes at s = 0 (telescoped product, see
    # test_rings.test_heterogeneous_ring_against_argument_principle: its j-th term has the factor
    # den_{j0}(0) = 0, num_{j0}(0) = 0 or p_{j0}(0) = alpha = 0)
    stable = human_link(0.5, 0.8, KAPPA_H, 0.3)
    assert analyse_chain(LinearChain((stable,) * 5, ring=True)).plant_stable
    res = analyse_chain(LinearChain((human_link(0.0, 0.8, KAPPA_H, 0.3),) + (stable,) * 4, ring=True))
    assert not res.plant_stable
    assert_allclose(res.rightmost_root, (0.0, 0.0), atol=1e-9)
