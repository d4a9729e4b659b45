"""``python -m sumo_vring.design`` (issue 16 section 3): the chosen CAV is checked here independently of the
analysis package.

* String stability: |G(i omega)| of one traffic period (the CAV and M humans behind it) is written here from the
  closed-form link transfer functions of eqs. (HV_TF), (ATC_TF) -- T_H = (beta_H s + alpha_H kappa_H) /
  (s^2 e^{s tau} + (alpha_H + beta_H) s + alpha_H kappa_H), T_F = (gamma s^2 + beta s + alpha kappa) / D,
  T_B = beta_B s / D, D = s^2 e^{s sigma} + (alpha + beta + beta_B + beta_A) s + alpha kappa, G = (T_F T_H^M +
  T_A) / (1 - T_B T_H^N) with T_A = beta_A s / D the term on the CAV ahead (0 without one; G is then eq.
  ATC_H2TTF's T_F T_H^M / (1 - T_B T_H^N)) -- with kappa_H and kappa the slopes of the range policies' closed
  forms at h*(v*), and evaluated on a dense frequency grid.
* The objective's second criterion, the growth per period g = mean over the speeds of ln sup |G|: the chosen
  design's g equals that of the closed form's supremum on the dense grid (to 1e-3), and the objective ranks the
  count of string-stable speeds first, then g (not the worst speed).
* The CAV's own response |V_0 / V_L| = |T_F / (1 - T_B T_H^N)| (closed form) is at most a human's sup |T_H| at
  every speed, on the dense grid (the reported supremum agrees with it to 1e-3).
* Capacity: the CAV's equilibrium headway h*(v) of its policy's closed form is <= the human's quadratic
  h_H(v) = h_go - (h_go - h_st) sqrt(1 - v / v_max) at every speed of a fine grid.
* The command: its [[types]] table is valid TOML that the scenario accepts as written (pasted, or as --set),
  and bad input is one line, exit 2, nothing written.
"""

from __future__ import annotations

import math
import shlex
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from sumo_vring.design import design, humans
from sumo_vring.design.model import followers, load, probe_speeds
from sumo_vring.design.search import BETA_AS, OMEGA_MAX, OMEGA_MIN, growth, score

ROOT = Path(__file__).resolve().parents[1]
#: motorway speeds at which the shipped humans are near their string-stability boundary (|T_H| ~ 1)
SPEEDS = (24.0, 27.0, 29.0)
#: the OVM humans of the shipped highway (controllers/human.py defaults: the Appendix table)
ALPHA_H, BETA_H, TAU, H_ST, H_GO, V_MAX = 0.1, 0.6, 0.8, 5.0, 55.0, 30.0


def human_headway(v):
    """Inverse of V_H(h) = v_max (1 - ((h_go - h) / (h_go - h_st))^2) (the Appendix table's F_H)."""
    return H_GO - (H_GO - H_ST) * np.sqrt(1.0 - np.asarray(v) / V_MAX)


def human_slope(v):
    """kappa_H = V_H'(h*(v)) = 2 v_max (h_go - h*) / (h_go - h_st)^2."""
    return 2.0 * V_MAX * (H_GO - human_headway(v)) / (H_GO - H_ST) ** 2


def policy_closed_form(shape: str, h_st: float, h_go: float, v_max: float, v):
    """(h*(v), V'(h*)) of the linear, quadratic and cubic range policies (controllers/policies.py's docstring)."""
    y = np.asarray(v, dtype=float) / v_max
    d = h_go - h_st
    if shape == "linear":
        x = y
        slope = v_max / d * np.ones_like(y)
    elif shape == "quadratic":
        x = 1.0 - np.sqrt(1.0 - y)
        slope = 2.0 * v_max * (1.0 - x) / d
    else:                                   # cubic: 3 x^2 - 2 x^3 = y
        x = np.array([min((r.real for r in np.roots([-2.0, 3.0, 0.0, -yi]) if abs(r.imag) < 1e-9
                           and -1e-12 <= r.real <= 1 + 1e-12), key=lambda r: abs(r - yi)) for yi in np.atleast_1d(y)])
        slope = 6.0 * v_max * x * (1.0 - x) / d
    return h_st + x * d, slope


def human_tf(v: float, omega) -> np.ndarray:
    """T_H(i omega) of eq. (HV_TF)."""
    s = 1j * np.asarray(omega)
    k_h = human_slope(v)
    return (BETA_H * s + ALPHA_H * k_h) / (s * s * np.exp(s * TAU) + (ALPHA_H + BETA_H) * s + ALPHA_H * k_h)


def own_response(c, sigma: float, v: float, omega) -> np.ndarray:
    """|V_0 / V_L| = |T_F / (1 - T_B T_H^N)| of eq. (ATC_TF): the CAV's own speed over the vehicle ahead's
    (with a term on the CAV ahead: that CAV held, its gain beta_A in D)."""
    s = 1j * np.asarray(omega)
    _, kappa = policy_closed_form(c.shape, c.h_st, c.h_go, c.v_max, v)
    bb = c.beta_b if c.reads_behind else 0.0
    den = s * s * np.exp(s * sigma) + (c.alpha + c.beta + bb + c.beta_a) * s + c.alpha * kappa
    return np.abs((c.gamma * s * s + c.beta * s + c.alpha * kappa) / den
                  / (1.0 - bb * s / den * human_tf(v, omega) ** c.behind))


def period_gain(c, sigma: float, m: int, v: float, omega) -> np.ndarray:
    s = 1j * np.asarray(omega)
    k_h = human_slope(v)
    t_h = (BETA_H * s + ALPHA_H * k_h) / (s * s * np.exp(s * TAU) + (ALPHA_H + BETA_H) * s + ALPHA_H * k_h)
    _, kappa = policy_closed_form(c.shape, c.h_st, c.h_go, c.v_max, v)
    bb = c.beta_b if c.reads_behind else 0.0
    den = s * s * np.exp(s * sigma) + (c.alpha + c.beta + bb + c.beta_a) * s + c.alpha * kappa
    t_f = (c.gamma * s * s + c.beta * s + c.alpha * kappa) / den
    t_b, t_a = bb * s / den, c.beta_a * s / den
    return np.abs((t_f * t_h ** m + t_a) / (1.0 - t_b * t_h ** c.behind))


@pytest.fixture(scope="module")
def shipped():
    sc = load("highway-onramp")
    return sc, humans(sc)


@pytest.fixture(scope="module")
def chosen(shipped):
    _, hs = shipped
    return design(hs, SPEEDS, sigma=0.6, m=followers(0.1), v_max=V_MAX, do_refine=False)


def test_the_chosen_design_is_string_stable_by_the_closed_form(chosen):
    assert chosen.followers == 9 and chosen.string_stable
    omega = np.concatenate([np.geomspace(OMEGA_MIN, 0.1, 4000), np.linspace(0.1, OMEGA_MAX, 20000)])
    for r in chosen.results:
        g = period_gain(chosen.candidate, 0.6, 9, r.speed, omega)
        assert g.max() < 1.0, (r.speed, g.max())
        # the reported supremum is the closed form's, refined: never below the dense grid's maximum
        # (4e-6: the grid's own spacing), and not above it by more than the peak's curvature allows
        assert r.gain >= g.max() - 4e-6 and r.gain - g.max() < 1e-3, (r.speed, r.gain, g.max())
        assert r.margin == pytest.approx(1.0 - r.gain)
        # below the band the waves decay too: |G| <= 1 down to 1e-4 rad/s ((ln G)''(0) > 0)
        low = period_gain(chosen.candidate, 0.6, 9, r.speed, np.geomspace(1e-4, OMEGA_MIN, 200))
        assert low.max() <= 1.0 + 1e-9 and r.low_frequency > 0 and r.plant_stable


def test_the_chosen_design_removes_no_capacity(chosen):
    c = chosen.candidate
    v = np.linspace(0.0, V_MAX, 3001)[:-1]
    h_cav, _ = policy_closed_form(c.shape, c.h_st, c.h_go, c.v_max, v)
    assert np.all(h_cav <= human_headway(v) + 1e-6), float(np.max(h_cav - human_headway(v)))
    assert chosen.capacity_slack >= -1e-9
    # and h_go is the longest the bound allows: 1 % longer removes capacity somewhere
    h_longer, _ = policy_closed_form(c.shape, c.h_st, c.h_st + 1.01 * (c.h_go - c.h_st), c.v_max, v)
    assert np.any(h_longer > human_headway(v) + 1e-6)


def test_a_jam_speed_is_reported_not_string_stable(shipped):
    """At 5 m/s a period of 9 OVM humans amplifies by ~4 (|T_H| ~ 1.14 each); without the CAV ahead (a CAV
    reading the vehicles ahead of it and behind it, ``aheads=(0,)``) no design of the space makes it string
    stable, and the design says so (with the CAV ahead: test_jam_speeds_with_the_cav_ahead)."""
    _, hs = shipped
    d = design(hs, (5.0, 28.0), sigma=0.6, m=9, v_max=V_MAX, do_refine=False, aheads=(0.0,))
    slow = next(r for r in d.results if r.speed == 5.0)
    assert slow.margin < 0 and not d.string_stable and d.stable_count >= 1
    omega = np.linspace(0.01, 1.0, 5000)
    assert slow.humans_gain == pytest.approx(np.max(np.abs(
        (BETA_H * 1j * omega + ALPHA_H * human_slope(5.0)) / ((1j * omega) ** 2 * np.exp(1j * omega * TAU)
         + (ALPHA_H + BETA_H) * 1j * omega + ALPHA_H * human_slope(5.0)))) ** 10, rel=1e-3)


JAM_SPEEDS = (5.0, 12.0, 28.0)


@pytest.fixture(scope="module")
def jammed(shipped):
    _, hs = shipped
    return design(hs, JAM_SPEEDS, sigma=0.6, m=9, v_max=V_MAX, do_refine=False, aheads=(0.0,))


@pytest.fixture(scope="module")
def jammed_ahead(shipped):
    _, hs = shipped
    return design(hs, JAM_SPEEDS, sigma=0.6, m=9, v_max=V_MAX, do_refine=False, aheads=BETA_AS)


def test_jam_speeds_with_the_cav_ahead(jammed_ahead, jammed):
    """With the CAV ahead in the space (the measured grid BETA_AS) the chosen CAV reads it, and the closed form
    G = (T_F T_H^M + T_A) / (1 - T_B T_H^N) agrees with the report: the supremum to 1e-3 (refined upwards), and
    the count of string-stable speeds is the closed form's on the dense grid; it beats the best CAV without."""
    omega = np.concatenate([np.geomspace(OMEGA_MIN, 0.1, 4000), np.linspace(0.1, OMEGA_MAX, 20000)])
    c = jammed_ahead.candidate
    assert c.reads_ahead and jammed_ahead.own_ok and jammed_ahead.plant_stable
    stable = 0
    for r in jammed_ahead.results:
        g = period_gain(c, 0.6, 9, r.speed, omega)
        assert r.gain >= g.max() - 4e-6 and r.gain - g.max() < 1e-3, (r.speed, r.gain, g.max())
        stable += g.max() < 1.0 and r.low_frequency > 0
    assert stable == jammed_ahead.stable_count
    assert jammed_ahead.score > jammed.score


def test_the_growth_per_period_is_the_mean_log_gain_of_the_closed_form(jammed):
    """g = (1/K) sum_k ln sup |G(i omega; v_k)| with the closed-form |G| on a dense grid: the supremum is refined
    upwards by < 1e-3 of a gain >= 0.85, so ln differs by < 1.2e-3 at each speed."""
    omega = np.concatenate([np.geomspace(OMEGA_MIN, 0.1, 4000), np.linspace(0.1, OMEGA_MAX, 20000)])
    sups = [period_gain(jammed.candidate, 0.6, 9, v, omega).max() for v in JAM_SPEEDS]
    expected = sum(math.log(g) for g in sups) / len(sups)
    assert jammed.growth == pytest.approx(expected, abs=1.2e-3)
    assert expected > 0.0                       # the jam speeds amplify: waves grow on average per period
    # the CAV lowers it below the humans-only traffic's: sup |T_H|^10 at each speed
    hum = [r.humans_gain for r in jammed.results]
    assert jammed.growth < sum(math.log(g) for g in hum) / len(hum)


def test_the_cav_responds_to_the_vehicle_ahead_no_more_than_a_human(jammed, chosen):
    omega = np.concatenate([np.geomspace(OMEGA_MIN, 0.1, 4000), np.linspace(0.1, OMEGA_MAX, 20000)])
    for d in (jammed, chosen):
        assert d.own_ok
        for r in d.results:
            own = own_response(d.candidate, 0.6, r.speed, omega).max()
            bound = np.abs(human_tf(r.speed, omega)).max()
            assert own <= bound * (1 + 1e-6) + 4e-6, (r.speed, own, bound)
            assert r.own_gain == pytest.approx(own, abs=1e-3) and r.own_bound == pytest.approx(bound, abs=1e-3)


def test_the_objective_counts_stable_speeds_first_then_the_growth_not_the_worst_speed():
    worse_worst = [[0.9], [1.2], [2.5]]          # worst 2.5, mean ln 0.3310
    better_worst = [[0.9], [1.8], [1.8]]         # worst 1.8, mean ln 0.3568
    assert growth(worse_worst) == pytest.approx((math.log(0.9) + math.log(1.2) + math.log(2.5)) / 3, abs=1e-12)
    assert score(worse_worst) > score(better_worst)
    # one more string-stable speed wins whatever the growth
    assert score([[0.99], [3.0], [3.0]]) > score([[1.01], [1.1], [1.1]])
    # several human vTypes: the worst at each speed; weights: the speeds' time shares
    assert growth([[0.5, 2.0], [1.0, 1.0]]) == pytest.approx(math.log(2.0) / 2, abs=1e-12)
    assert growth([[2.0], [1.0]], weights=[3, 1]) == pytest.approx(0.75 * math.log(2.0), abs=1e-12)


def _run(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "sumo_vring.design", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=1800)


def test_the_command_writes_a_types_table_the_scenario_accepts(tmp_path):
    from sumo_vring.scenario.open import load_open
    out = tmp_path / "designs" / "cav.toml"   # a folder not there yet: made, as --out folders are
    proc = _run("highway-onramp", "--speeds", ",".join(map(str, SPEEDS)), "--no-refine", "--out", str(out))
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "objective:" in proc.stdout and "string stable at 3 of 3 speeds" in proc.stdout
    table = tomllib.loads(out.read_text())["types"][0]
    assert table["vtype"] == "cav" and table["role"] == "CAV" and table["law"] in ("atc", "acc")
    line = next(l for l in proc.stdout.splitlines() if l.startswith("# or: "))
    words = shlex.split(line[len("# or: "):])
    sets = [w for k, w in enumerate(words) if k % 2 and words[k - 1] == "--set"]
    sc = load_open("highway-onramp", sets)
    law = sc.cav_type().law
    assert law.alpha == table["alpha"] and law.policy.h_go == table["h_go"] and law.policy.shape == table["shape"]
    if table["law"] == "atc":
        behind = table["connected"]["behind"]
        assert sc.cav_type().connected.positions == tuple(behind if isinstance(behind, list) else [behind])


def test_a_user_scenario_without_a_cav_type_gets_one_to_paste_and_it_runs(tmp_path):
    """A scenario no one here wrote, with human types only: the design takes ATC's default delay (said in the
    objective), says how to add the table (--set cannot add a type), and the table pasted in with a CAV share
    runs in libsumo with CAVs derived from the humans' vTypes."""
    import json
    import shutil
    user = tmp_path / "user"
    shutil.copytree(ROOT / "tests" / "scenarios" / "mixed-road", user)
    scenario = user / "mixed-road.toml"
    scenario.write_text(scenario.read_text().replace('law = "sumo"', 'law = "ovm"'))
    out = tmp_path / "cav.toml"
    proc = _run(str(scenario), "--speeds", "15,22,28", "--no-refine", "--out", str(out))
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "CAV delay sigma 0.6 s: ATC's default (the scenario has no CAV type)" in proc.stdout
    assert "the scenario gives no [roles]" in proc.stdout and "# or: --set" not in proc.stdout
    assert "# add it to the scenario's [[types]], with [roles] cav = 0.1" in proc.stdout
    table = tomllib.loads(out.read_text())["types"][0]
    assert table["vtype"] == "cav" and table["sigma"] == 0.6 and table["law"] in ("atc", "acc")
    scenario.write_text(scenario.read_text() + "\n" + out.read_text() + "\n[roles]\nseed = 1\ncav = 0.1\n")
    run = subprocess.run([sys.executable, str(ROOT / "run_scenario.py"), str(scenario), "--set", "duration=120",
                          "--no-plots", "--out", str(tmp_path / "runs")], capture_output=True, text=True, timeout=1800)
    assert run.returncode == 0, run.stderr[-2000:]
    summary = json.loads((tmp_path / "runs" / "mixed-road" / "summary.json").read_text())
    assert summary["status"] == "ok" and summary["collisions"] == []
    assert any(vt.startswith("cav") and row["vehicles"] > 0 for vt, row in summary["types"].items())


def test_probe_speeds_are_the_quantiles_of_the_humans_recorded_speeds(shipped, tmp_path):
    import dataclasses
    from sumo_vring.open.command import sumo_command
    from sumo_vring.open.loop import OpenLoop
    sc, _ = shipped
    speeds, how = probe_speeds(sc, 40.0, V_MAX)
    probe = dataclasses.replace(sc, duration=40.0, roles=dataclasses.replace(sc.roles, cav=0.0))
    res = OpenLoop(probe, record=True).run(sumo_command(probe, tmp_path))
    v = res.rows["speed"][res.rows["role"].astype(str) == "HV"]
    expected = np.clip(np.quantile(v, np.arange(0.05, 1.0, 0.1)), 0.5, V_MAX - 0.5)
    np.testing.assert_allclose(speeds, expected, atol=5e-4)        # rounded to 1 mm/s
    assert f"{v.size} samples" in how


BAD = [
    (["--penetration", "0"], r"--penetration 0: must be in \(0, 1\)"),
    (["--penetration", "1.5"], r"--penetration 1.5: must be in \(0, 1\)"),
    (["--speeds", "10,40"], r"--speeds 10,40: 40 is outside \(0, 30\) m/s"),
    (["--speeds", "a:b"], r"--speeds a:b: must be V1,V2,... or LO:HI:STEP"),
    (["--speeds", "5:10:0"], r"--speeds 5:10:0: must be V1,V2,... or LO:HI:STEP"),
    (["--behind", "0"], r"--behind 0: each must be in \[1, 9\]"),
    (["--ahead", "2"], r"--ahead 2: must be gains B1,B2,.. in \[0, 1\.2\] 1/s"),
    (["--ahead", "x"], r"--ahead x: must be gains B1,B2,.. in \[0, 1\.2\] 1/s"),
    (["--ring-cav", "-0.1"], r"--ring-cav -0.1: must be gains B1,B2,.. in \[0, 1\.2\] 1/s \(0: no next-CAV-behind"),
    (["--ring-cav", "0.1,nan"], r"--ring-cav 0.1,nan: must be gains B1,B2,.. in \[0, 1\.2\] 1/s"),
    (["--probe", "-1"], r"--probe -1: must be > 0 s"),
    (["--human-fit", "nosuch.json"], r"--human-fit 'nosuch.json': cannot be read"),
    (["--out", "x.txt"], r"--out 'x.txt': must name a \.toml file"),
    (["--set", "human.law=sumo"], r"types\[human\]\.law = 'sumo': the design linearises the humans' law"),
]


@pytest.mark.parametrize("extra, pattern", BAD, ids=[b[1][:24] for b in BAD])
def test_bad_input_is_one_line_exit_2_nothing_written(tmp_path, extra, pattern):
    import re
    proc = _run("highway-onramp", "--speeds", "20", *extra, cwd=tmp_path) if "--speeds" not in extra else \
        _run("highway-onramp", *extra, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and re.search(pattern, lines[0]), lines
    assert list(tmp_path.iterdir()) == []


def test_a_closed_scenario_is_refused(tmp_path):
    proc = _run("fig5-atc", "--speeds", "20", cwd=tmp_path)
    assert proc.returncode == 2 and "is a closed (chain/ring) scenario" in proc.stderr


def test_a_human_fit_replaces_the_human_parameters(tmp_path, shipped):
    import json
    fit = tmp_path / "fit.json"
    fit.write_text(json.dumps({"estimates": {"alpha": 0.2, "tau": 0.5, "h_go": 50.0}}))
    sc, _ = shipped
    (h,) = humans(sc, {"alpha": 0.2, "tau": 0.5, "h_go": 50.0}, "fit.json")
    assert (h.law.alpha, h.law.tau, h.law.policy.h_go, h.law.beta) == (0.2, 0.5, 50.0, 0.6)
    assert h.source == "identify fit fit.json"
    assert math.isclose(float(h.headway(0.0)), 5.0)
