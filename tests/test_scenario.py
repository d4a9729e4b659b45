"""Scenario files: presets, overrides and one-line validation errors."""

import pytest

from sumo_vring.scenario import ScenarioError, load_scenario, preset_names

CORE_PRESETS = ("fig1a", "fig1b", "fig1c", "fig5-acc", "fig5-atc", "ring-human", "ring-acc")


def test_core_presets_exist_and_load():
    assert set(CORE_PRESETS) <= set(preset_names())
    sc = load_scenario("fig1c")
    assert sc.ids[0] == "lead" and sc.ids[1] == "cav" and sc.ids[-1] == "chv" and len(sc.ids) == 12
    assert sc.vehicles[1].connected == ("chv",) and sc.vehicles[1].law.beta_b == 0.2
    b = load_scenario("fig1b")
    assert [i for i, v in enumerate(b.vehicles) if v.role == "AV"] == [3, 7, 11]   # 4th, 8th, 12th
    assert load_scenario("fig5-acc").vehicles[1].law.beta_b == 0.0
    assert len(load_scenario("ring-human").vehicles) == 22


def test_overrides_and_n_behind():
    sc = load_scenario("fig5-atc", ["cav.beta=0.3", "duration=5", "human.tau=0.9", "n_behind=3"])
    assert sc.vehicles[1].law.beta == 0.3 and sc.duration == 5.0
    assert sc.ids == ("lead", "cav", "hv1", "hv2", "chv")
    assert all(v.law.tau == 0.9 for v in sc.vehicles[2:])
    assert load_scenario("fig5-atc", ["n_behind=1"]).ids == ("lead", "cav", "chv")


@pytest.mark.parametrize("overrides, match", [
    (["cav.beta=-1"], r"ATC.beta = -1: must be in \[0, 10\] 1/s"),
    (["cav.beta=fast"], r"ATC.beta = 'fast': must be a finite number"),
    (["cav.gain=1"], r"unknown key 'gain'"),
    (["nonsense=1"], r"unknown key 'nonsense'"),
    (["duration=-3"], r"scenario.duration = -3: must be in \(0, 1e\+06\] s"),
    (["human.tau=0.001"], r"delay 0.001 s is shorter than the step 0.01 s"),
    (["cav.law=ovm"], r"a CAV may use cc, acc, ccc, tc, atc, ctc"),
    (["network.kind=circle"], r"network.kind = 'circle'"),
    (["lead.accel=[[10.0, 1.0], [5.0, 0.0]]"], r"start times must be finite and increasing"),
])
def test_bad_values(overrides, match):
    with pytest.raises(ScenarioError, match=match):
        load_scenario("fig1c", overrides)


def test_bad_references(tmp_path):
    text = (tmp_path / "s.toml")
    text.write_text('[[vehicles]]\nid="lead"\nrole="lead"\n[[vehicles]]\nid="cav"\nrole="CAV"\nlaw="atc"\n'
                    'connected=["ghost"]\n[[vehicles]]\nid="chv"\nrole="CHV"\n')
    with pytest.raises(ScenarioError, match=r"'ghost' is not in the scenario; vehicle ids are lead, cav, chv"):
        load_scenario(text)
    text.write_text('[[vehicles]]\nid="lead"\nrole="lead"\n[[vehicles]]\nid="chv"\nrole="CHV"\n'
                    '[[vehicles]]\nid="cav"\nrole="CAV"\nlaw="atc"\nconnected=["chv"]\n')
    with pytest.raises(ScenarioError, match=r"'chv' must be behind 'cav'"):
        load_scenario(text)
    text.write_text('speed = 3\n[[vehicles]]\nid="lead"\nrole="lead"\n')
    with pytest.raises(ScenarioError, match=r"scenario: unknown key 'speed'"):
        load_scenario(text)
    with pytest.raises(ScenarioError, match=r"unknown scenario 'fig9'"):
        load_scenario("fig9")


def test_lead_overrides_reach_the_table_or_the_lead_vehicle():
    sc = load_scenario("fig1a", ["lead.sine_amplitude=0.1", "lead.length=4.5"])
    assert sc.lead.sine_amplitude == 0.1           # [lead] table key
    assert sc.vehicles[0].body.length == 4.5       # any other key: the vehicle with id "lead"
