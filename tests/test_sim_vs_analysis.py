"""Simulation agrees with analysis (issue 3, section 4): SUMO runs against the linearised chain.

* A lead speed carrying a small sinusoid A sin(omega t): in steady state the tail's speed amplitude over the
  lead's equals |G(i omega)| of the head-to-tail transfer function, within 3 %.
* ring-human: the growth rate of a small perturbation equals the real part of the rightmost ring root,
  within 10 %.
The linearisation is taken at v* = 20 m/s from the laws themselves (kappa_H = 0.6928, kappa = 0.6 1/s).

Discretisation: the command u(t_k - tau) is held over [t_k, t_k + dt) (zero-order hold, SUMO's ballistic
step), which delays it by dt/2 more on average. The analysis is therefore evaluated with the effective delays
tau + dt/2 and sigma + dt/2; with the nominal delays the 11-human chain's gain at 0.58 rad/s is 1.3718
against the measured 1.4136 (3.0 %), with the effective ones 1.41365 (2e-5).
"""
import dataclasses

import numpy as np
import pytest

from sumo_vring.analysis.chain import chain_from_laws
from sumo_vring.analysis.roots import ring_rightmost_root
from sumo_vring.analysis.stability import analyse_chain
from sumo_vring.engines.single import simulate
from sumo_vring.scenario import Scenario, load_scenario, set_path

AMPLITUDE = 0.1   # m/s: small enough that no acceleration saturates and the range policies stay smooth


def _steady_amplitude(t, v, omega, window):
    """Least-squares amplitude of v = c + a cos(wt) + b sin(wt) over the last ``window`` seconds."""
    m = t >= t[-1] - window
    basis = np.column_stack([np.ones(m.sum()), np.cos(omega * t[m]), np.sin(omega * t[m])])
    coef, *_ = np.linalg.lstsq(basis, v[m], rcond=None)
    return float(np.hypot(coef[1], coef[2]))


def _delay_field(law) -> str:
    return "tau" if hasattr(law, "tau") else "sigma"


def _analysis_gain(sc: Scenario, omega: float) -> tuple[float, object]:
    followers = sc.vehicles[1:]
    ids = [v.id for v in followers]
    behind = [[ids.index(c) for c in v.connected] for v in followers]
    laws = [dataclasses.replace(v.law, **{_delay_field(v.law): v.law.delay + sc.step / 2}) for v in followers]
    res = analyse_chain(chain_from_laws(laws, sc.v_star, behind=behind), omegas=[omega])
    return res.gain[0], res


ACC_ALONE = {"name": "acc-alone", "vehicles": [{"id": "lead", "role": "lead"}, {"id": "av", "role": "AV", "law": "acc"}]}


def _sinusoidal(scenario: str | dict, omega: float, duration: float) -> Scenario:
    overrides = {"lead.accel": [[0.0, 0.0]], "lead.sine_amplitude": AMPLITUDE, "lead.sine_omega": omega,
                 "duration": duration}
    if isinstance(scenario, str):
        return load_scenario(scenario, [f"{k}={v}" for k, v in overrides.items()])
    raw = dict(scenario)
    for key, value in overrides.items():
        set_path(raw, key, value)
    return Scenario.from_dict(raw)


@pytest.mark.parametrize("scenario, omega, duration, expect_stable", [
    (ACC_ALONE, 0.3, 150.0, True),       # ACC, N = 0: string stable, |G(0.3i)| = 0.957
    ("fig1a", 0.58, 250.0, False),       # 11 humans, near the peak: |G| = 1.37
    ("fig5-atc", 0.415, 300.0, False),   # ATC virtual ring, N = 10, near the peak: |G| = 1.28
    ("ccc", 0.5, 180.0, False),          # CCC with a non-connected vehicle ahead (issue 5): |G| = 0.765
])
def test_sinusoidal_lead_amplitude_ratio_equals_gain(scenario, omega, duration, expect_stable):
    sc = _sinusoidal(scenario, omega, duration)
    gain, res = _analysis_gain(sc, omega)
    assert res.string_stable is expect_stable and res.plant_stable
    r = simulate(sc)
    assert r.status == "ok"
    window = 4 * 2 * np.pi / omega
    lead = _steady_amplitude(r.time, r.speed[:, 0], omega, window)
    tail = _steady_amplitude(r.time, r.speed[:, -1], omega, window)
    assert lead == pytest.approx(AMPLITUDE, rel=1e-3)
    assert tail / lead == pytest.approx(gain, rel=0.03)    # the tolerance ...
    assert tail / lead == pytest.approx(gain, rel=2e-3)    # ... and what it really achieves


def test_ring_human_growth_rate_equals_rightmost_ring_root():
    sc = load_scenario("ring-human", ["perturbation.speed=-0.01", "duration=250"])
    r = simulate(sc)
    root = ring_rightmost_root([v.law for v in sc.vehicles], r.v_star)
    assert root.real > 0                                      # the human ring is unstable
    dev = r.speed - r.speed.mean(axis=1, keepdims=True)
    rms = np.sqrt((dev ** 2).mean(axis=1))
    m = (r.time >= 100.0) & (r.time <= 250.0)                 # past the transient, still linear (rms < 0.5 m/s)
    assert rms[m].max() < 0.5
    rate = np.polyfit(r.time[m], np.log(rms[m]), 1)[0]
    assert rate == pytest.approx(root.real, rel=0.10)
