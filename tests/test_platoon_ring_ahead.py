"""Rings of several CAVs whose connected term reads the CAV *ahead* (issue 16 §2, ``platoon_chain(ahead=...)``)
against closed forms assembled by hand from the paper's link transfer functions (eqs. HV_TF, ATC_TF):

* straight platoon behind a lead, every CAV reading only the CAV ahead: CAV_0's vehicle ahead and CAV ahead
  are both the lead, C_0 = (T_F + T_B) V_L; CAV_j (j >= 1) follows the n humans of unit j - 1 and reads
  CAV_{j-1}: C_j = (T_F T_H^n + T_B) C_{j-1}; the tail is T_H^n C_{M-1}, so
  G = T_H^n (T_F + T_B) (T_F T_H^n + T_B)^(M-1);
* ring of M units: with C_j = z^j C_0 (z^M = 1), C_j = (T_F T_H^n + T_B) C_{j-1} gives
  T_F T_H^n + T_B = z. The z = 1 mode is the same as the ring reading the next CAV behind (1 - T_F T_H^n - T_B
  = 0 both ways), the other modes differ; M = 3 (on M = 2 the CAV ahead is the next CAV behind).
"""

from __future__ import annotations

import numpy as np
import pytest

from sumo_vring.analysis.chain import LinearChain
from sumo_vring.analysis.errors import AnalysisError
from sumo_vring.analysis.platoon_ring import platoon_chain, platoon_point
from sumo_vring.analysis.roots import chain_spectrum
from sumo_vring.analysis.transfer import chain_tf
from test_platoon_ring import _parts


@pytest.mark.parametrize("n, m", [(3, 2), (9, 2), (4, 3)])
def test_straight_platoon_reading_the_cav_ahead_is_the_product_of_its_units(n: int, m: int) -> None:
    s = 1j * np.array([0.05, 0.2, 0.5, 1.0, 2.0])
    t_f, t_b, th = _parts()(s)
    g = th ** n
    expected = g * (t_f + t_b) * (t_f * g + t_b) ** (m - 1)
    chain = platoon_chain("atc", n, m, ring=False, ahead=True)
    assert chain.behind[0] == (-1,) and chain.behind[n + 1] == (0,)
    # the same rational functions of exp(-s sigma), exp(-s tau): agreement to the linearisation's central
    # differences (relative 1e-8)
    np.testing.assert_allclose(chain_tf(chain, s), expected, rtol=1e-7)


@pytest.mark.parametrize("n", [4, 9])
def test_ring_reading_the_cav_ahead_has_the_roots_of_its_bloch_modes(n: int) -> None:
    m = 3
    roots = chain_spectrum(platoon_chain("atc", n, m, ring=True, ahead=True), 8).roots
    zs = np.exp(2j * np.pi * np.arange(m) / m)
    differs = 0
    for s in roots:
        t_f, t_b, th = _parts()(np.array([s]))
        g = th[0] ** n
        ahead = min(abs(1.0 - (t_f[0] * g + t_b[0]) / z) for z in zs)
        behind = min(abs(1.0 - t_f[0] * g / z - t_b[0] * z) for z in zs)
        assert ahead < 1e-6, (s, ahead)      # Newton-refined roots: residual ~1e-8 at worst, O(1) elsewhere
        differs += behind > 0.1
    assert differs >= 2                      # the z != 1 modes are not those of the ring reading behind
    pt = platoon_point("atc", n, m, ahead=True)
    assert pt.ring_root == pytest.approx(complex(roots[0]), abs=1e-9)


def test_ahead_flags_and_chain_indices_are_checked() -> None:
    with pytest.raises(AnalysisError, match=r"one true/false per gain"):
        platoon_chain("atc", 4, 2, ahead=(True, False))
    link = platoon_chain("atc", 2, 2, ring=False).links[0]
    with pytest.raises(AnalysisError, match=r"another vehicle"):
        LinearChain((link, link), ((0,), (0,)))
    with pytest.raises(AnalysisError, match=r"must be in 0\.\.1"):
        LinearChain((link, link), ((-1,), (0,)), ring=True)
    assert LinearChain((link, link), ((-1,), (0,))).behind == ((-1,), (0,))


def test_open_check_tool_writes_the_cav_ahead_pick(tmp_path) -> None:
    import importlib.util
    from pathlib import Path
    from sumo_vring.scenario.open import load_open
    path = Path(__file__).resolve().parents[1] / "tools" / "platoon_ring_open.py"
    spec = importlib.util.spec_from_file_location("platoon_ring_open", path)
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    sc = load_open(tool.scenario(tmp_path, 2, 3, 0.6, 10.0, 0.05, "cav-ahead"))
    assert [t.connected.pick for t in sc.types if t.role == "CAV"] == ["cav-ahead"]


@pytest.mark.parametrize("n", [4, 9])
def test_ring_reading_the_cav_behind_and_the_cav_ahead_has_the_roots_of_its_bloch_modes(n: int) -> None:
    """ATC_multi with beta_b = (b0, b1), term 0 on the next CAV behind, term 1 on the CAV ahead: C_j = T_F T_H^n
    C_{j-1} + T_B0 C_{j+1} + T_B1 C_{j-1}, so with C_j = z^j C_0 every ring root solves
    1 = (T_F T_H^n + T_B1) / z + T_B0 z for a z with z^M = 1. The terms share ATC's denominator
    s + (alpha + beta + b0 + b1) e^{-s sigma} (eq. ATC_TF), so T_Bi = T_B(b0 + b1) b_i / (b0 + b1)."""
    m, b0, b1 = 3, 0.2, 0.3
    chain = platoon_chain("atc", n, m, {"beta_b": (b0, b1)}, ring=True, ahead=(False, True))
    assert chain.behind[0] == (n + 1, 2 * (n + 1))     # CAV_0: CAV_1 behind, CAV_2 (= CAV_{-1}) ahead
    roots = chain_spectrum(chain, 8).roots
    zs = np.exp(2j * np.pi * np.arange(m) / m)
    one_way = 0
    for s in roots:
        t_f, t_b, th = _parts(beta_b=b0 + b1)(np.array([s]))
        g, tb0, tb1 = th[0] ** n, t_b[0] * b0 / (b0 + b1), t_b[0] * b1 / (b0 + b1)
        both = min(abs(1.0 - (t_f[0] * g + tb1) / z - tb0 * z) for z in zs)
        assert both < 1e-6, (s, both)
        one_way += min(abs(1.0 - t_f[0] * g / z - t_b[0] * z) for z in zs) > 0.1   # all of b0 + b1 behind
    assert one_way >= 2
