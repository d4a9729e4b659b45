"""Pure control laws against the paper's formulas (no SUMO)."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from controllers import ACC, ATC, CC, CCC, CTC, OVM, TC, RangePolicy, speed_policy
from controllers.policies import AV_POLICY, HUMAN_POLICY


def test_appendix_defaults():
    # Appendix table of the paper
    assert (OVM().alpha, OVM().beta, OVM().tau) == (0.1, 0.6, 0.8)
    assert (ATC().alpha, ATC().beta, ATC().beta_b, ATC().sigma) == (0.4, 0.5, 0.2, 0.6)
    assert (AV_POLICY.h_st, AV_POLICY.h_go, AV_POLICY.v_max) == (5.0, 55.0, 30.0)


def test_range_policies_closed_form():
    h = np.array([0.0, 5.0, 30.0, 55.0, 80.0])
    # F(h) = v_max (h - h_st)/(h_go - h_st), clipped to [0, v_max]
    assert_allclose(AV_POLICY(h), [0, 0, 15, 30, 30], atol=1e-12)
    # F_H(h) = v_max (1 - ((h_go - h)/(h_go - h_st))^2); held at v_max past h_go (not bent down)
    assert_allclose(HUMAN_POLICY(h), [0, 0, 30 * (1 - 0.25), 30, 30], atol=1e-12)
    # equilibrium headways at v* = 20: h = 5 + 50*2/3 and h = 55 - 50 sqrt(1/3)
    assert_allclose(AV_POLICY.headway(20.0), 5 + 100 / 3, rtol=1e-14)
    assert_allclose(HUMAN_POLICY.headway(20.0), 55 - 50 / np.sqrt(3), rtol=1e-14)
    assert_allclose(HUMAN_POLICY(HUMAN_POLICY.headway(np.linspace(0.5, 29.5, 30))), np.linspace(0.5, 29.5, 30),
                    rtol=1e-12)
    # slopes: kappa = 0.6 1/s; kappa_H = 2 v_max (h_go - h*)/(h_go - h_st)^2 = 1.2/sqrt(3)
    assert_allclose(AV_POLICY.slope(AV_POLICY.headway(20.0)), 0.6, rtol=1e-14)
    assert_allclose(HUMAN_POLICY.slope(HUMAN_POLICY.headway(20.0)), 1.2 / np.sqrt(3), rtol=1e-14)
    assert speed_policy(35.0, 30.0) == 30.0 and speed_policy(12.0, 30.0) == 12.0


def test_laws_match_their_equations():
    h, v, v1, vb = 30.0, 18.0, 21.0, 17.0
    V, VH = AV_POLICY(h), HUMAN_POLICY(h)
    assert_allclose(OVM().accel(h, v, [v1]), 0.1 * (VH - v) + 0.6 * (v1 - v), rtol=1e-14)          # eq. (OVM)
    assert_allclose(ACC().accel(h, v, [v1]), 0.4 * (V - v) + 0.5 * (v1 - v), rtol=1e-14)           # eq. (ACC)
    assert_allclose(ATC().accel(h, v, [v1], [vb]),
                    0.4 * (V - v) + 0.5 * (v1 - v) + 0.2 * (vb - v), rtol=1e-14)                 # eq. (ATC)
    assert_allclose(CC(reference="constant", v_ref=25.0).accel(h, v), 0.5 * (25 - v), rtol=1e-14)  # eq. (CC)
    assert_allclose(CCC(betas=(0.5, 0.1)).accel(h, v, [v1, 35.0]),
                    0.4 * (V - v) + 0.5 * (v1 - v) + 0.1 * (30.0 - v), rtol=1e-14)               # eq. (CCC), W caps
    assert_allclose(TC(betas_behind=(0.2, 0.1)).accel(h, v, [v1], [vb, 16.0]),
                    0.5 * (v1 - v) + 0.2 * (vb - v) + 0.1 * (16 - v), rtol=1e-14)                # eq. (TC_multi)
    assert_allclose(CTC(betas=(0.5,), betas_behind=(0.2,)).accel(h, v, [v1], [vb]),
                    ATC().accel(h, v, [v1], [vb]), rtol=1e-15)                                     # CTC -> ATC


def test_laws_on_arrays_and_equilibrium():
    h = np.full((3, 4), AV_POLICY.headway(20.0))
    v = np.full((3, 4), 20.0)
    for law, args in ((ACC(), ([v],)), (ATC(), ([v], [v])), (OVM(), ([v],))):
        hh = np.full((3, 4), law.equilibrium_headway(20.0))
        u = law.accel(hh, v, *args)
        assert u.shape == (3, 4)
        assert_allclose(u, 0.0, atol=1e-12)   # zero command at the equilibrium h*(v*)
    assert ACC(beta=np.array([[0.1], [0.2], [0.3]])).accel(h, v + 1, [v]).shape == (3, 4)


@pytest.mark.parametrize("make, match", [
    (lambda: ACC(alpha=-0.1), r"ACC.alpha = -0.1: must be in \[0, 10\] 1/s"),
    (lambda: ATC(beta_b=float("nan")), r"ATC.beta_b = nan: must be a finite number"),
    (lambda: OVM(tau=0.0), r"OVM.tau = 0.0: must be in \(0, 5\] s"),
    (lambda: RangePolicy(h_st=10, h_go=5), r"RangePolicy.h_go = 5"),
    (lambda: RangePolicy(shape="quartic"), r"RangePolicy.shape = 'quartic'"),
    (lambda: CCC(betas=(0.5, -1.0)), r"CCC.betas\[1\] = -1.0"),
    (lambda: CC(reference="behind"), r"CC.reference = 'behind'"),
])
def test_validation_messages(make, match):
    with pytest.raises(ValueError, match=match):
        make()
