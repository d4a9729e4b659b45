"""Every law around a ring for three minutes in SUMO, in the style of SUMO's own ``drive_in_circles``
regression (each car-following model around a circle; pass condition: zero collisions).

12 vehicles on a ring built for the 20 m/s equilibrium, one human driver perturbed by -2 m/s at t = 0.
Human laws (OVM, IDM) drive every vehicle; every other law drives one CAV among 10 HVs and one CHV (the
CHV is the connected vehicle of the traffic controllers, 11 vehicles behind on the ring). Every registered
law runs: a law that needs more than its defaults (gains of a vector, connected vehicles) has an entry in
``CASES``, and a registered law with vehicles behind but no entry fails ``test_every_law_has_a_ring_case``.
"""
import numpy as np
import pytest

from controllers import registry
from sumo_vring.engines.single import simulate
from sumo_vring.scenario import Scenario

DURATION = 180.0   # s: three minutes of driving
N_VEHICLES = 12

CASES = {
    "ovm": {}, "idm": {}, "cc": {}, "acc": {},
    "ccc": {"betas": [0.3, 0.2]},
    "tc": {"connected": ["chv"]},
    "atc": {"connected": ["chv"]},
    "atc-multi": {"law": "atc", "beta_b": [0.1, 0.1], "connected": ["hv5", "chv"], "hv5_connected": True},
    "ctc": {"betas": [0.3, 0.2], "connected": ["chv"]},
    # the published envelopes (4.5-6 m) are for the ~7 m/s field ring; widened for 20 m/s as in its preset
    "followerstopper": {"v_max": 20.0, "dx1": 20.0, "dx2": 26.0, "dx3": 32.0},
}


ALL_CASES = sorted(set(CASES) | set(registry.laws()))


def ring_scenario(case: str) -> Scenario:
    extra = dict(CASES.get(case, {}))
    law = extra.pop("law", case)
    if "CAV" not in registry.get(law).roles:
        vehicles = [{"id": "hv", "role": "HV", "law": law, "count": N_VEHICLES}]
    elif extra.pop("hv5_connected", False):   # eq. (ATC_multi): two connected vehicles behind
        vehicles = [{"id": "x", "role": "CAV", "law": law, **extra}, {"id": "hv", "role": "HV", "count": 4},
                    {"id": "hv5", "role": "CHV"}, {"id": "hv_b", "role": "HV", "count": N_VEHICLES - 7},
                    {"id": "chv", "role": "CHV"}]
    else:
        vehicles = [{"id": "x", "role": "CAV", "law": law, **extra},
                    {"id": "hv", "role": "HV", "count": N_VEHICLES - 2}, {"id": "chv", "role": "CHV"}]
    return Scenario.from_dict({"name": f"ring-{case}", "duration": DURATION, "step": 0.01, "v_star": 20.0,
                               "network": {"kind": "ring", "length": "auto"},
                               "perturbation": {"vehicle": "hv1", "speed": -2.0}, "vehicles": vehicles})


def test_every_law_has_a_ring_case():
    readers_behind = {name for name, law in registry.laws().items() if law.reads_behind}
    assert readers_behind <= set(CASES)


@pytest.mark.parametrize("case", ALL_CASES)
def test_law_drives_in_circles_without_collision(case):
    sc = ring_scenario(case)
    r = simulate(sc)
    assert r.status == "ok" and r.collisions == []
    assert r.time[-1] == pytest.approx(DURATION, abs=1e-9)   # the whole three minutes ran
    assert np.nanmin(r.headway) > 0.0
    # every vehicle kept driving (speeds stay physical: 0 <= v <= 30 m/s = v_max of the Appendix table)
    assert r.speed.min() >= 0.0 and r.speed.max() <= 30.0 + 1e-9
