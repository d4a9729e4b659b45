"""`point --plot`, `preset fig7` (points A-E of the paper's Fig. 7) and `--scenario` through the CLI.

The CLI runs in-process (``main(argv)``) to keep the tests fast; exit codes and stdout/stderr are its own.
"""

import json
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose

from sumo_vring.analysis.__main__ import main
from sumo_vring.analysis.chain import LinearChain
from sumo_vring.analysis.closed_forms import human_link, link_from_gains
from sumo_vring.analysis.presets import FIG7_POINTS, PRESETS
from sumo_vring.analysis.scenario_link import scenario_chain
from sumo_vring.analysis.stability import analyse_chain
from sumo_vring.scenario import load_scenario

from analysis_helpers import point

JSON_KEYS = {"max_gain", "omega_peak", "gain", "rightmost_root", "plant_stable", "string_stable",
             "low_frequency_index", "predecessor_gain"}
NUMBERS = ("max_gain", "omega_peak", "low_frequency_index")


def cli(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


def assert_same_point(d: dict, res) -> None:
    # same chain, same code path: only float noise of JSON round-tripping (repr is exact) may differ
    for k in NUMBERS:
        assert_allclose(d[k], getattr(res, k), rtol=1e-9, atol=0.0)
    assert_allclose(d["rightmost_root"], res.rightmost_root, rtol=1e-9, atol=1e-12)
    assert_allclose(d["gain"], res.gain, rtol=1e-9, atol=0.0)
    assert (d["plant_stable"], d["string_stable"]) == (res.plant_stable, res.string_stable)


# ---- Fig. 7 points A-E: each lies in the class its letter names in the paper's caption --------------------

def fig7_result(letter: str):
    (pt,) = [p for p in FIG7_POINTS if p.letter == letter]
    return pt, point("acc", dict(beta=pt.x, alpha=pt.y), 0)


def test_fig7_point_a_plant_unstable_complex_pair():
    pt, r = fig7_result("A")
    assert not r.plant_stable and r.rightmost_root[0] > 0 and r.rightmost_root[1] > 0.1
    assert r.regime == pt.regime and pt.roots


def test_fig7_point_b_string_unstable_at_omega_0():
    pt, r = fig7_result("B")
    assert r.plant_stable and r.low_frequency_index < 0 and not r.string_stable   # P(0) < 0
    assert r.regime == pt.regime and pt.gain


def test_fig7_point_c_string_stable():
    pt, r = fig7_result("C")
    assert r.plant_stable and r.string_stable and r.max_gain < 1 and r.low_frequency_index > 0
    assert r.regime == pt.regime and pt.roots and pt.gain


def test_fig7_point_d_string_unstable_at_omega_positive():
    pt, r = fig7_result("D")
    assert r.plant_stable and r.low_frequency_index > 0 and r.max_gain > 1 and r.omega_peak > 0.1
    assert r.regime == pt.regime and pt.gain


def test_fig7_point_e_plant_unstable_real_root():
    pt, r = fig7_result("E")
    assert not r.plant_stable and r.rightmost_root[0] > 0 and r.rightmost_root[1] == 0.0
    assert r.regime == pt.regime and pt.roots


def test_fig7_points_inside_the_chart_and_the_paper_selection():
    pn = PRESETS["fig7"].rows[0][0]
    (x0, x1), (y0, y1) = pn.limits()
    assert all(x0 < p.x < x1 and y0 < p.y < y1 for p in FIG7_POINTS)
    assert [p.letter for p in FIG7_POINTS if p.roots] == ["A", "C", "E"]    # Fig. 7 right
    assert [p.letter for p in FIG7_POINTS if p.gain] == ["B", "C", "D"]     # Fig. 7 bottom


def test_cli_preset_fig7_draws_points(tmp_path, capsys):
    rc, out, err = cli(capsys, "preset", "fig7", "--out", str(tmp_path), "--size", "11")
    assert rc == 0, err
    assert err == ""                                       # no regime warning
    for name in ("fig7.png", "fig7.pdf", "fig7_points.json", "fig7_acc_beta-alpha_N0.npz"):
        assert (tmp_path / name).stat().st_size > 0
    rep = json.loads((tmp_path / "fig7_points.json").read_text())
    assert {k: v["regime"] for k, v in rep.items()} == {p.letter: p.regime for p in FIG7_POINTS}


# ---- point --plot -------------------------------------------------------------------------------------------

def test_cli_point_plot_writes_figures_json_unchanged(tmp_path, capsys):
    args = ["point", "--controller", "acc", "--beta", "0.1", "--alpha", "0.4", "--N", "1", "--omega", "0.5"]
    rc, out, err = cli(capsys, *args, "--plot", str(tmp_path / "figs"))
    assert rc == 0, err
    d = json.loads(out)
    assert set(d) == JSON_KEYS
    rc2, out2, _ = cli(capsys, *args)
    assert out == out2                                     # --plot changes nothing on stdout
    for name in ("roots.png", "roots.pdf", "gain.png", "gain.pdf"):
        assert (tmp_path / "figs" / name).stat().st_size > 0


# ---- --scenario ---------------------------------------------------------------------------------------------

def test_cli_point_scenario_equals_its_linearised_chain(capsys):
    rc, out, err = cli(capsys, "point", "--scenario", "fig1c", "--omega", "0.5", "1.0")
    assert rc == 0, err
    sc = load_scenario("fig1c")
    chain = scenario_chain(sc)
    human = chain.links[1]
    # kappa_H = V_H'(h*) of the linearised OVM, c_h = alpha_H kappa_H (eq. HV_matrices); 0.6928 as in the docs
    assert_allclose(human.c_h / sc.vehicles[2].law.alpha, 0.6928, atol=5e-5)
    assert_same_point(json.loads(out), analyse_chain(chain, [0.5, 1.0]))


def test_cli_point_scenario_kappa_h_override(capsys):
    rc, out, err = cli(capsys, "point", "--scenario", "fig1c", "--kappa-h", "0.7", "--omega", "0.5")
    assert rc == 0, err
    sc = load_scenario("fig1c")
    base = scenario_chain(sc)
    alpha_h = sc.vehicles[2].law.alpha
    # only the humans' headway coefficient changes, c_h = alpha_H * 0.7; the ego (an AV) keeps its own
    links = (base.links[0],) + tuple(replace(l, c_h=alpha_h * 0.7) for l in base.links[1:])
    d = json.loads(out)
    assert scenario_chain(sc, {"kappa_h": 0.7}) == LinearChain(links, base.behind) != base
    assert_same_point(d, analyse_chain(LinearChain(links, base.behind), [0.5]))
    # independent route: the chart parameters of the scenario give the closed-form coefficients
    # (eqs. ATC_matrices, HV_matrices); central differences of the laws differ by rounding only (~1e-11)
    vehicles = [v for v in sc.vehicles if v.role != "lead"]
    ego, humans = vehicles[0].law, [v.law for v in vehicles[1:]]
    kappa = float(ego.policy.slope(ego.equilibrium_headway(sc.v_star)))
    closed = LinearChain((link_from_gains(ego.alpha, ego.beta, kappa, ego.sigma, (ego.beta_b,)),)
                         + tuple(human_link(h.alpha, h.beta, 0.7, h.tau) for h in humans),
                         ((len(vehicles) - 1,),) + ((),) * len(humans))
    assert closed.behind == base.behind
    for a, b in zip(scenario_chain(sc, {"kappa_h": 0.7}).links, closed.links):
        assert_allclose([a.c_h, a.c_v, *a.c_ahead, *a.c_behind, a.delay],
                        [b.c_h, b.c_v, *b.c_ahead, *b.c_behind, b.delay], rtol=0, atol=1e-8)


def test_cli_chart_scenario_small_grid(tmp_path, capsys):
    rc, out, err = cli(capsys, "chart", "--scenario", "fig5-atc", "--plane", "beta,beta_b", "--N", "10",
                       "--size", "9", "--out", str(tmp_path))
    assert rc == 0, err
    z = np.load(tmp_path / "chart_atc_beta-beta_b_N10.npz")
    assert z["classes"].shape == (9, 9) and int(z["n"]) == 10 and str(z["controller"]) == "atc"
    assert (tmp_path / "chart.png").stat().st_size > 0


@pytest.mark.parametrize("argv,field", [
    (["point", "--scenario", "/nonexistent/x.toml"], "--scenario"),
    (["chart", "--scenario", "/nonexistent/x.toml", "--out", "/tmp/_x"], "--scenario"),
    (["point", "--scenario", "fig1c", "--sigma", "-1"], "sigma"),
    (["chart", "--plane", "beta,alpha", "--size", "1.5", "--out", "/tmp/_x"], "--size"),
])
def test_cli_bad_scenario_and_size_one_line_exit_2(argv, field, capsys):
    rc, out, err = cli(capsys, *argv)
    assert rc == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and field in lines[0], err


def test_cli_point_plot_of_a_ring_writes_roots_only(tmp_path, capsys):
    # a ring has no head-to-tail G: the file set is roots.png|pdf, nothing else, and stdout strict JSON
    rc, out, err = cli(capsys, "point", "--scenario", "ring-human", "--plot", str(tmp_path / "figs"))
    assert rc == 0, err
    d = json.loads(out, parse_constant=lambda c: pytest.fail(f"non-JSON token {c}"))
    assert d["max_gain"] is None and d["rightmost_root"][0] > 0      # the human ring is unstable
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == ["roots.pdf", "roots.png"]
