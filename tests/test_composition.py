"""Mixed-traffic composition generator (issue 5, part 2).

Reference values: round(rate x count) vehicles of each role; human parameters inside their ranges and
different per driver; the same seed gives the same traffic; the expanded ``Scenario.source`` reruns exactly
the drawn traffic (equal VehicleSpecs) without the composition table.
"""
import numpy as np
import pytest

from controllers import OVM
from sumo_vring.engines.single import simulate
from sumo_vring.scenario import Scenario, ScenarioError, load_scenario


def _raw(**composition):
    table = {"count": 20, "seed": 3, "cav": 0.1, "av": 0.1, "chv": 0.2, "cav_law": "atc",
             "human": {"tau": [0.6, 1.0], "alpha": [0.08, 0.12], "beta": 0.6}, "link": {"max_behind": 10}}
    table.update(composition)
    return {"name": "mix", "duration": 30.0, "network": {"kind": "ring", "length": "auto"},
            "perturbation": {"vehicle": "v1", "speed": -1.0}, "composition": table}


def test_drawn_counts_ranges_and_seed():
    sc = Scenario.from_dict(_raw())
    roles = [v.role for v in sc.vehicles]
    assert sc.ids == tuple(f"v{k}" for k in range(1, 21))
    assert (roles.count("CAV"), roles.count("AV"), roles.count("CHV"), roles.count("HV")) == (2, 2, 4, 12)
    humans = [v.law for v in sc.vehicles if v.role in ("HV", "CHV")]
    taus = np.array([law.tau for law in humans])
    alphas = np.array([law.alpha for law in humans])
    assert all(isinstance(law, OVM) for law in humans)
    assert taus.min() >= 0.6 and taus.max() <= 1.0 and np.unique(taus).size == taus.size
    assert alphas.min() >= 0.08 and alphas.max() <= 0.12 and {law.beta for law in humans} == {0.6}
    for v in sc.vehicles:
        if v.role == "CAV":   # connected = "auto": listening to the CHVs/CAVs among the 10 behind
            assert type(v.law).__name__ == "ATC" and v.candidates and v.link.max_behind == 10
    assert Scenario.from_dict(_raw()).vehicles == sc.vehicles              # same seed, same traffic
    assert Scenario.from_dict(_raw(seed=4)).vehicles != sc.vehicles
    assert sc.composition["seed"] == 3 and sc.composition["roles"] == roles
    assert [e["id"] for e in sc.composition["vehicles"]] == list(sc.ids)


def test_source_reruns_the_drawn_traffic():
    sc = Scenario.from_dict(_raw())
    assert "composition" not in sc.source and len(sc.source["vehicles"]) == 20
    again = Scenario.from_dict(sc.source)
    assert again.vehicles == sc.vehicles and again.composition == {}


def test_explicit_positions_and_straight_road_lead():
    raw = _raw(positions={"cav": [2], "chv": [6, 9]})
    for key in ("cav", "av", "chv"):
        raw["composition"].pop(key)
    raw["network"] = {"kind": "straight"}
    raw.pop("perturbation")
    sc = Scenario.from_dict(raw)
    assert sc.ids[0] == "lead" and sc.vehicles[0].role == "lead" and len(sc.vehicles) == 21
    assert [v.id for v in sc.vehicles if v.role == "CAV"] == ["v2"]
    assert [v.id for v in sc.vehicles if v.role == "CHV"] == ["v6", "v9"]
    assert sc.vehicles[2].candidates == ("v6", "v9") and sc.vehicles[2].connected == ("v9",)


@pytest.mark.sumo
def test_mixed_traffic_preset_runs_in_sumo():
    sc = load_scenario("mixed-traffic", ["duration=30"])
    r = simulate(sc)
    assert r.status == "ok"
    cavs = [v.id for v in sc.vehicles if v.role == "CAV"]
    assert len(cavs) == 3 and set(r.feedback_missing_s) == set(cavs)
    assert all(0.0 <= r.feedback_missing_s[c] <= 30.0 for c in cavs)


@pytest.mark.parametrize("change, message", [
    ({"cav": 0.6, "chv": 0.5}, r"composition: rates .* make 24 vehicles: more than count = 20"),
    ({"cav": 1.5}, r"composition.cav = 1.5: must be a penetration rate in \[0, 1\]"),
    ({"positions": {"cav": [1]}}, r"composition: give either rates \(cav, av, chv\) or positions, not both"),
    ({"count": 0}, r"composition.count = 0: must be an integer >= 1"),
    ({"human": {"tau": [1.0, 0.5]}}, r"composition.human.tau = \[1.0, 0.5\]: must be a number or a range"),
    ({"human": {"tau": [0.001, 0.002]}}, r"vehicles\[v\d+\]: delay 0.00\d+ s is shorter than the step"),
    ({"link": {}}, r"composition.link.max_behind: missing"),
    ({"penetration": 0.1}, r"composition: unknown key 'penetration'"),
])
def test_bad_composition_is_one_clear_line(change, message):
    with pytest.raises(ScenarioError, match=message):
        Scenario.from_dict(_raw(**change))


def test_composition_and_vehicles_are_exclusive():
    raw = _raw()
    raw["vehicles"] = [{"id": "a", "role": "HV"}]
    with pytest.raises(ScenarioError, match=r"give either \[composition\] or \[\[vehicles\]\], not both"):
        Scenario.from_dict(raw)
