"""Vectorised chart classification vs the root-based point analysis; CLI behaviour; import hygiene."""

import json
import subprocess
import sys

import numpy as np
import pytest

from sumo_vring.analysis.charts import classify, grid_values
from sumo_vring.analysis.errors import AnalysisError
from sumo_vring.analysis.laws import law_chain

from analysis_helpers import chart, point

PY = sys.executable


@pytest.mark.parametrize("controller,plane,n,fixed", [
    ("acc", ("beta", "alpha"), 2, {}), ("atc", ("beta", "alpha"), 2, {}),
    ("atc", ("beta", "beta_b"), 3, {"alpha": 0.1}), ("tc", ("beta", "beta_b"), 6, {}),
    ("human", ("beta_h", "alpha_h"), 1, {})])
def test_chart_agrees_with_roots(controller, plane, n, fixed):
    x = np.linspace(0.05, 2.0, 41)
    y = np.linspace(0.02, 1.0 if plane[1] == "beta_b" else 2.0, 41)
    g = chart(controller, plane, x, y, n, fixed)
    rng = np.random.default_rng(7)
    for i, j in rng.integers(0, 41, (12, 2)):
        r = point(controller, {**fixed, plane[0]: x[j], plane[1]: y[i]}, n)
        ref = 2 if r.string_stable else int(r.plant_stable)
        assert g.classes[i, j] == ref, (x[j], y[i], r)


def test_chart_rejects_bad_input():
    with pytest.raises(AnalysisError, match="beta_b"):
        classify(law_chain("acc", 1, grid_values(("beta", "beta_b"), [0, 1], [0, 1])), ("beta", "beta_b"), [0, 1], [0, 1])
    with pytest.raises(AnalysisError, match="N = -1"):
        classify(law_chain("acc", -1, grid_values(("beta", "alpha"), [0, 1], [0, 1])), ("beta", "alpha"), [0, 1], [0, 1])
    with pytest.raises(AnalysisError, match="unknown"):
        classify(law_chain("acc", 1, grid_values(("beta", "zeta"), [0, 1], [0, 1])), ("beta", "zeta"), [0, 1], [0, 1])


def run(*args):
    return subprocess.run([PY, "-m", "sumo_vring.analysis", *args], capture_output=True, text=True, timeout=1800)


def test_cli_point_json():
    r = run("point", "--controller", "atc", "--alpha", "0.4", "--beta", "0.5", "--beta-b", "0.2", "--N", "10",
            "--omega", "0.5", "1.0")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert set(d) >= {"max_gain", "omega_peak", "gain", "rightmost_root", "plant_stable", "string_stable"}
    assert len(d["gain"]) == 2 and d["rightmost_root"][1] >= 0


@pytest.mark.parametrize("args,field", [
    (["point", "--controller", "atc", "--N", "-2"], "N"),
    (["point", "--controller", "atc", "--N", "2.5"], "N"),
    (["point", "--controller", "atc", "--omega-min", "3", "--omega-max", "1"], "omega"),
    (["point", "--controller", "nope"], "controller"),
    (["chart", "--controller", "acc", "--plane", "beta,xi", "--out", "/tmp/_x"], "xi"),
    (["chart", "--controller", "tc", "--plane", "beta,alpha", "--out", "/tmp/_x"], "alpha"),
])
def test_cli_bad_input_exit_2_one_line(args, field):
    r = run(*args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and field in lines[0]


def test_import_pulls_no_libsumo_or_matplotlib():
    code = ("import sys, sumo_vring.analysis, sumo_vring.analysis.charts, sumo_vring.analysis.boundaries,"
            " sumo_vring.analysis.stability, sumo_vring.analysis.presets, sumo_vring.analysis.scenario_link;"
            "print(any(m.split('.')[0] in ('libsumo', 'matplotlib', 'traci') for m in sys.modules))")
    r = subprocess.run([PY, "-c", code], capture_output=True, text=True, timeout=1800)
    assert r.stdout.strip() == "False", r.stderr
