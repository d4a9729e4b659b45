"""Range-policy shapes (Orosz & Molnar 2025, Sec. 2.1): each V(h) is continuous, reaches v* at its own
h*(v*), its slope equals a central difference of V, and the book's closed forms hold at sample points."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from controllers import RangePolicy
from controllers.policies import SHAPES

H = np.linspace(0.0, 120.0, 2401)


@pytest.mark.parametrize("shape", SHAPES)
def test_inverse_slope_and_continuity(shape):
    p = RangePolicy(shape=shape)
    v = np.linspace(0.5, 29.5, 59)
    assert_allclose(p(p.headway(v)), v, rtol=0, atol=1e-9)           # V(h*(v)) = v
    V = p(H)
    assert np.all(np.diff(V) >= -1e-12) and np.max(np.abs(np.diff(V))) < 0.2   # monotone, no jumps (dh = 0.05 m)
    inner = (H > p.h_st + 0.01) & ((H < p.h_go - 0.01) | (H > p.h_go + 0.01))
    fd = (p(H + 1e-6) - p(H - 1e-6)) / 2e-6
    assert_allclose(p.slope(H)[inner], fd[inner], rtol=1e-5, atol=1e-7)


def test_book_closed_forms():
    h_st, h_go, v_max = 5.0, 55.0, 30.0
    h = np.array([6.0, 20.0, 35.0, 54.0])
    cube = (3 * h_go - h_st - 2 * h) * (h - h_st) ** 2 / (h_go - h_st) ** 3 * v_max   # the book's Vcube
    assert_allclose(RangePolicy(shape="cubic")(h), cube, rtol=1e-14)
    idm = RangePolicy(shape="idm", kappa=0.6)
    v = idm(h)
    assert_allclose((h_st + v / 0.6) / np.sqrt(1 - (v / v_max) ** 4), h, rtol=1e-12)   # its defining equation
    assert idm(h_st) == 0.0 and idm(1e6) < v_max
    with pytest.raises(ValueError, match=r"RangePolicy.kappa = 0: must be in \(0, 10\] 1/s"):
        RangePolicy(shape="idm", kappa=0)
