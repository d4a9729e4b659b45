"""Issue 21 section 1 and issue 20 section 4: one door from names to a system (law_chain), every law's
parameters as flags and axes (list gains by index, negative gains), rings without delay and without string
stability, --scenario's own N, predecessor_gain of a scenario, the CLI without a subcommand.

Reference values are derived in each test (closed-form transfer functions and characteristic equations
written out here) or quoted from Orosz & Molnar, Dynamics and Control of Connected Vehicles (2025).
"""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose

from controllers import registry
from sumo_vring.analysis.__main__ import main
from sumo_vring.analysis.charts import classify, grid_values
from sumo_vring.analysis.errors import AnalysisError
from sumo_vring.analysis.laws import law_chain, paper_chart
from sumo_vring.analysis.scenario_link import load, scenario_chain
from sumo_vring.analysis.stability import analyse, analyse_chain
from sumo_vring.analysis.transfer import predecessor_tfs


def cli(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


# ---- rings ------------------------------------------------------------------------------------------------

def test_ring_point_without_delay_gives_the_books_root(capsys):
    # the book's ring of 24 human drivers, tau = 0 (Sec. 2.2.2): rightmost root -0.010976 + 0.15363i. Derived:
    # with no delay every Fourier mode k of the ring solves T_H(s) = e^{i 2 pi k / M}, i.e. the quadratic
    # s^2 + (alpha + beta) s + alpha kappa = (beta s + alpha kappa) e^{-i 2 pi k / M}, k = 1..M-1
    a, b, k, m = 0.4, 0.5, 0.6, 24
    roots = [r for j in range(1, m) for r in np.roots([1.0, a + b - b * np.exp(-2j * np.pi * j / m),
                                                        a * k * (1 - np.exp(-2j * np.pi * j / m))])]
    ref = max(roots, key=lambda z: z.real)
    rc, out, err = cli(capsys, "point", "--controller", "human", "--ring", "--N", str(m - 1), "--tau", "0",
                       "--kappa-h", "0.6", "--alpha-h", "0.4", "--beta-h", "0.5")
    assert rc == 0, err
    d = json.loads(out)
    assert_allclose(d["rightmost_root"], [ref.real, abs(ref.imag)], rtol=0, atol=1e-9)
    assert_allclose(d["rightmost_root"], [-0.010976, 0.15363], rtol=0, atol=5e-6)     # the book's digits
    assert d["plant_stable"] is True


def test_a_ring_point_has_no_string_stability(capsys):
    # no head-to-tail transfer function on a ring: no max_gain, no string stability (null, not true)
    rc, out, err = cli(capsys, "point", "--controller", "acc", "--ring", "--N", "4")
    assert rc == 0, err
    d = json.loads(out)
    assert d["max_gain"] is None and d["string_stable"] is None and isinstance(d["plant_stable"], bool)
    assert analyse(law_chain("acc", 4, ring=True)).string_stable is None


# ---- --scenario -------------------------------------------------------------------------------------------

def test_point_scenario_refuses_another_n_as_chart_does(capsys):
    rc, out, err = cli(capsys, "point", "--scenario", "fig5-atc", "--N", "3")
    assert rc == 2 and out == ""
    assert "--N: with --scenario only the scenario's own N = 10" in one_line(err)
    rc, own, err = cli(capsys, "point", "--scenario", "fig5-atc", "--N", "10", "--omega", "0.5")
    assert rc == 0, err
    rc, plain, err = cli(capsys, "point", "--scenario", "fig5-atc", "--omega", "0.5")
    assert own == plain
    rc, out, err = cli(capsys, "point", "--scenario", "ring-human", "--N", "3")
    assert rc == 2 and "--N: not with --scenario ring-human" in one_line(err)
    rc, out, err = cli(capsys, "point", "--scenario", "fig5-atc", "--controller", "acc")
    assert rc == 2 and "--controller: not with --scenario" in one_line(err)


def test_predecessor_gain_of_a_scenario_is_its_first_cav(capsys):
    # fig1c: ATC with the Appendix gains, kappa = v_max / (h_go - h_st) = 0.6 1/s; eq. (ATC_TF):
    # T_F = (beta s + alpha kappa) / (s^2 e^{s sigma} + (alpha + beta + beta_B) s + alpha kappa)
    a, b, bb, k, sig = 0.4, 0.5, 0.2, 0.6, 0.6
    s = 1j * np.array([0.5, 1.5])
    t_f = (b * s + a * k) / (s**2 * np.exp(s * sig) + (a + b + bb) * s + a * k)
    rc, out, err = cli(capsys, "point", "--scenario", "fig1c", "--omega", "0.5", "1.5")
    assert rc == 0, err
    assert_allclose(json.loads(out)["predecessor_gain"], [np.abs(t_f)], rtol=1e-8)
    rc, out, err = cli(capsys, "point", "--scenario", "ring-human", "--omega", "0.5")
    assert rc == 0 and json.loads(out)["predecessor_gain"] is None      # no AV/CAV: no ego


def test_beta_on_a_ccc_vehicle_is_beta_1(capsys):
    # the ccc preset's CAV has betas = (0.3, 0, 0.2); --beta is beta_1 there, with --controller and --scenario
    sc = load("ccc")
    cav = [v.id for v in sc.vehicles if v.role != "lead"].index("cav")
    chain = scenario_chain(sc, {"beta": 0.45})
    assert_allclose(chain.links[cav].c_ahead, (0.45, 0.0, 0.2), rtol=1e-8, atol=1e-10)   # du/dv_m = beta_m
    rc, out, err = cli(capsys, "point", "--scenario", "ccc", "--beta", "0.45", "--omega", "0.5")
    assert rc == 0, err
    want = analyse_chain(scenario_chain(sc, {"betas": (0.45, 0.0, 0.2)}), [0.5])
    assert_allclose(json.loads(out)["gain"], want.gain, rtol=1e-12)
    by_alias = law_chain("ccc", 2, {"betas": (0.5, 0.3), "beta": -0.4})
    by_index = law_chain("ccc", 2, {"betas": (0.5, 0.3), "betas[0]": -0.4})
    assert by_alias == by_index and by_alias.ego.c_ahead[0] == pytest.approx(-0.4, abs=1e-10)



def test_a_list_beta_b_makes_atc_the_multi_law(capsys):
    # eq. (ATC_multi): one gain per connected vehicle behind; du/dv_-n = beta_-n, their sum in du/dv
    chain = law_chain("atc", 4, {"beta_b": (0.2, 0.3)})
    assert_allclose(chain.ego.c_behind, (0.2, 0.3), rtol=1e-8)
    one = law_chain("atc", 4, {"beta_b": 0.5})
    assert chain.ego.c_v == pytest.approx(one.ego.c_v, rel=1e-8)
    rc, out, err = cli(capsys, "point", "--controller", "atc", "--N", "4", "--beta-b", "0.2,0.3", "--omega", "0.5")
    assert rc == 0, err
    paper = law_chain("atc", 4, {**paper_chart("atc"), "beta_b": (0.2, 0.3)})   # --values paper, atc's default
    assert_allclose(json.loads(out)["gain"], analyse(paper, [0.5]).gain, rtol=1e-12)
    rc, out, err = cli(capsys, "point", "--controller", "atc", "--beta-b", "0.2,99")
    assert rc == 2 and "--beta-b[1] = '99'" in err
    with pytest.raises(AnalysisError, match=r"a list is only for a list gain \(beta is one number\)"):
        law_chain("acc", 4, {"beta": (0.2, 0.3)})

# ---- every law's parameters, list gains by index, negative gains ------------------------------------------

def test_ccc_chart_in_the_beta1_beta2_plane_with_negative_gains(tmp_path, capsys):
    rc, out, err = cli(capsys, "chart", "--controller", "ccc", "--betas", "0.5,0.3", "--x", "betas[0]=-1:1:0.25",
                       "--y", "betas[1]=-1:1:0.25", "--N", "2", "--out", str(tmp_path))
    assert rc == 0, err
    z = np.load(tmp_path / "chart_ccc_betas[0]-betas[1]_N2.npz")
    x, y, classes = z["x"], z["y"], z["classes"]
    assert x[0] == -1.0 and classes.shape == (9, 9)
    # each pixel against the point analysis of the same values (the law's own gradients: --values law)
    for i in range(0, 9, 2):
        for j in range(0, 9, 2):
            r = analyse(law_chain("ccc", 2, {"betas": (x[j], y[i])}))
            assert classes[i, j] == (2 if r.string_stable else int(r.plant_stable)), (x[j], y[i])
    # the ego's links at a negative pixel against eq. (CCC) written out: T_01 = (b1 s + a k) / D,
    # T_02 = b2 s / D, D = s^2 e^{s sigma} + (a + b1 + b2) s + a k, kappa = 0.6 1/s of the linear policy
    a, b1, b2, k, sig = 0.4, -0.5, 0.75, 0.6, 0.6
    s = 1j * np.linspace(0.1, 3.0, 7)
    d = s**2 * np.exp(s * sig) + (a + b1 + b2) * s + a * k
    t01, t02 = predecessor_tfs(law_chain("ccc", 2, {"betas": (b1, b2)}).ego, s)
    assert_allclose(t01, (b1 * s + a * k) / d, rtol=1e-8)
    assert_allclose(t02, b2 * s / d, rtol=1e-8)


def test_ccc_with_one_gain_is_acc_when_the_values_agree():
    # CCC with betas = (beta,) and gamma = 0 is eq. (ACC): through one door, with the same values (the paper's
    # chart row) the two names give the same chart, pixel for pixel (issue 21: 88 of 3721 pixels differed)
    x, y = np.linspace(0.0, 2.0, 61), np.linspace(0.0, 2.0, 61)
    grids = [classify(law_chain(name, 2, {**paper_chart(name), **grid_values(plane, x, y)}), plane, x, y)
             for name, plane in (("acc", ("beta", "alpha")), ("ccc", ("beta", "alpha")))]
    assert (grids[0].classes == grids[1].classes).all()


def test_every_law_parameter_is_a_flag(capsys):
    # IDM's time gap T: a flag of idm (within IDM's own bound), refused on acc
    rc, base, err = cli(capsys, "point", "--controller", "idm", "--N", "2", "--omega", "0.5")
    assert rc == 0, err
    rc, changed, err = cli(capsys, "point", "--controller", "idm", "--T", "1.0", "--N", "2", "--omega", "0.5")
    assert rc == 0, err
    assert json.loads(base)["gain"] != json.loads(changed)["gain"]
    rc, out, err = cli(capsys, "point", "--controller", "idm", "--T", "50")
    assert rc == 2 and "IDM.T" in one_line(err)
    rc, out, err = cli(capsys, "point", "--controller", "acc", "--T", "1.0")
    assert rc == 2 and "--T: controller 'acc' has no parameter T" in one_line(err)
    with pytest.raises(AnalysisError, match=r"betas\[2\]: betas has 2 entries"):
        law_chain("ccc", 3, {"betas": (0.5, 0.3), "betas[2]": 0.1})


# ---- the command line itself ------------------------------------------------------------------------------

def test_no_subcommand_names_the_subcommands(capsys):
    rc, out, err = cli(capsys)
    assert rc == 2 and out == ""
    line = one_line(err)
    assert all(c in line for c in ("chart", "point", "preset")), line


@pytest.mark.parametrize("sub", ["point", "chart"])
def test_help_lists_every_registered_law(sub):
    r = subprocess.run([sys.executable, "-m", "sumo_vring.analysis", sub, "--help"], capture_output=True,
                       text=True, timeout=1800)
    assert r.returncode == 0, r.stderr
    text = " ".join(r.stdout.split())
    for name in list(registry.laws()) + ["human"]:
        assert f"{name}:" in text, name


# ---- rings of several CCC vehicles (the book's Sec. 4.4 ring: K CAVs, each followed by n - 1 humans) --------

BOOK_RING = {"alpha_h": 0.1, "beta_h": 0.6, "tau": 1.0, "kappa_h": 0.6, "kappa": 0.6, "betas": (0.3, 0.0, 0.3)}
PLANE = ("betas[0]", "betas[2]")      # the book's (beta_01, beta_0n) plane, n = 3


def test_ring_of_several_ccc_chart_agrees_with_the_whole_rings_roots():
    # K = 4 CAVs (CCC reading the human ahead and the CAV three ahead), N = 2 humans each: a ring of 12; the
    # chart counts the roots mode by mode, the reference is the spectral root finder on the whole ring's DDE
    x, y = np.linspace(-0.5, 1.5, 4), np.linspace(-0.5, 1.5, 4)
    grid = classify(law_chain("ccc", 2, {**BOOK_RING, **grid_values(PLANE, x, y)}, ring=True, cavs=4), PLANE, x, y)
    for i in range(y.size):
        for j in range(x.size):
            chain = law_chain("ccc", 2, {**BOOK_RING, "betas": (x[j], 0.0, y[i])}, ring=True, cavs=4)
            assert chain.linear_chain().size == 12
            r = analyse(chain)
            assert grid.classes[i, j] == (2 if r.plant_stable else 0), (x[j], y[i], r.rightmost_root)
    assert set(np.unique(grid.classes)) == {0, 2}


@pytest.mark.parametrize("k", [1, 2, 3])
def test_the_books_ring_boundary_zeroes_a_mode(k):
    # StabilityChartRingCCC.m: on its k-th omega > 0 curve (beta_01, beta_0n) one Fourier mode has the root
    # s = i omega; Gh = T_H^(n-1) with the book's T_H (delay tau), NN = 4 CAVs, n = 3
    from sumo_vring.analysis import ego_chain as ec
    nn, n, a, kap, sig = 4, 3, 0.4, 0.6, 0.6
    ah, bh, kh, tau = 0.1, 0.6, 0.6, 1.0
    om = 0.9
    s = 1j * om
    gh = ((bh * s + ah * kh) / (s**2 * np.exp(s * tau) + (ah + bh) * s + ah * kh)) ** (n - 1)
    gr, gi, th = gh.real, gh.imag, 2 * k * np.pi / nn
    d = om * ((gr - 1) * np.sin(th) - gi * (1 - np.cos(th)))
    betan = (-om**2 * (np.cos(om * sig) - gr * np.cos(om * sig - th) - gi * np.sin(om * sig - th))
             - a * om * (gr * np.sin(th) + gi * np.cos(th))
             + a * kap * (1 - 2 * gr * np.cos(th) + 2 * gi * np.sin(th) + gr**2 + gi**2)) / d
    beta = (om**2 * (np.cos(om * sig) - np.cos(om * sig - th)) + a * om * np.sin(th)
            - a * kap * ((gr + 1) * (1 - np.cos(th)) + gi * np.sin(th))) / d
    chain = law_chain("ccc", n - 1, {**BOOK_RING, "betas": (beta, 0.0, betan)}, ring=True, cavs=nn)
    r = [abs(complex(ec.parts(chain, np.array([s]), mode)[1][0])) for mode in range(nn)]
    scale = abs(complex(ec.parts(chain, np.array([s]), 0)[1][0] + s**2))
    assert min(r) < 1e-9 * max(1.0, scale), r


def test_cli_ring_chart_with_several_cavs(tmp_path, capsys):
    rc, out, err = cli(capsys, "chart", "--controller", "ccc", "--ring", "--cavs", "4", "--N", "2",
                       "--betas", "0.3,0,0.3", "--alpha-h", "0.1", "--tau", "1.0", "--kappa-h", "0.6",
                       "--x", "betas[0]=-0.5:1.5:1", "--y", "betas[2]=-0.5:1.5:1", "--out", str(tmp_path))
    assert rc == 0, err
    assert np.load(tmp_path / "chart_ccc_betas[0]-betas[2]_N2.npz")["classes"].shape == (3, 3)
    rc, out, err = cli(capsys, "chart", "--controller", "ccc", "--cavs", "4", "--out", str(tmp_path / "x"))
    assert rc == 2 and "--cavs: only with --ring" in one_line(err)
