"""Open mode --emissions with a fuel class and SUMO's electric ``Energy`` model (issue 11, §2).

The shipped highway is copied with the CAV vType switched to ``Energy/unknown`` (SUMO's electric vehicle model);
humans keep ``HBEFA4/PC_petrol_Euro-6ab``. ``summary.json``'s ``emission_energy_per_km`` must equal an
independent sum over ``emissions.xml`` (fuel mg/s x 43 J/mg, electricity Wh/s x 3600 J/Wh, times the step, per
kg of the vType's mass, per km the vType drove).
"""

from __future__ import annotations

import csv
import json
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
HIGHWAY = ROOT / "networks" / "highway-onramp"
PRESET = ROOT / "sumo_vring" / "open" / "presets" / "highway-onramp-10.toml"
MASS = {"cav": 1700.0, "human": 1400.0}   #: set on the vTypes [kg] (SUMO's defaults differ per emission model)


@pytest.fixture(scope="module")
def run(tmp_path_factory) -> Path:
    work = tmp_path_factory.mktemp("em")
    for name in ("highway-onramp.net.xml", "highway-onramp.rou.xml", "highway-onramp.det.xml",
                 "highway-onramp.sumocfg"):
        shutil.copy(HIGHWAY / name, work / name)
    routes = work / "highway-onramp.rou.xml"
    text = routes.read_text()
    cav = text.index('<vType id="cav"')
    end = text.index("/>", cav)
    text = text[:cav] + text[cav:end].replace("HBEFA4/PC_petrol_Euro-6ab", "Energy/unknown") + text[end:]
    routes.write_text(text.replace('<vType id="cav"', f'<vType id="cav" mass="{MASS["cav"]}"')
                          .replace('<vType id="human"', f'<vType id="human" mass="{MASS["human"]}"'))
    scenario = PRESET.read_text().replace("../../../networks/highway-onramp/highway-onramp.sumocfg",
                                          "highway-onramp.sumocfg")
    (work / "em.toml").write_text('name = "em"\n' + "\n".join(scenario.splitlines()[1:]) + "\n")
    proc = subprocess.run([sys.executable, str(ROOT / "run_scenario.py"), str(work / "em.toml"), "--set",
                           "duration=40", "--emissions", "--out", str(work / "out")], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return work / "out" / "em"


def test_emission_energy_per_km_equals_an_independent_sum(run: Path) -> None:
    summary = json.loads((run / "summary.json").read_text())
    dt = summary["settings"]["step"]
    energy: dict[str, float] = {}
    classes: dict[str, set[str]] = {}
    for el in ET.parse(run / "emissions.xml").getroot().iter("vehicle"):
        vt = el.get("type")
        classes.setdefault(vt, set()).add(el.get("eclass"))
        energy[vt] = energy.get(vt, 0.0) + dt * (43.0 * float(el.get("fuel")) + 3600.0 * float(el.get("electricity")))
    assert classes["human"] == {"HBEFA4/PC_petrol_Euro-6ab"} and all(c.startswith("Energy/") for c in classes["cav"])
    # km per vType from the trajectories: each vehicle's last minus first rear-bumper position along its route
    first: dict[str, float] = {}
    last: dict[str, float] = {}
    with open(run / "trajectories.csv", newline="") as f:
        for r in csv.DictReader(f):
            first.setdefault(r["id"], float(r["position"]))
            last[r["id"]] = float(r["position"])
    type_of = {el.get("id"): el.get("type") for el in ET.parse(run / "emissions.xml").getroot().iter("vehicle")}
    km: dict[str, float] = {}
    for vid, pos in last.items():
        km[type_of[vid]] = km.get(type_of[vid], 0.0) + (pos - first[vid]) / 1000.0
    for vt, row in summary["types"].items():
        # the same sums, so rounding only
        assert row["emission_energy_per_km"] == pytest.approx(energy[vt] / MASS[vt] / km[vt], rel=1e-9), vt
    # a petrol car's tank energy per km is several times the paper's wheel-side w; the EV's is below the car's
    assert summary["types"]["human"]["emission_energy_per_km"] > 2.0 * summary["types"]["human"]["energy_per_km"]
    assert summary["types"]["cav"]["emission_energy_per_km"] < summary["types"]["human"]["emission_energy_per_km"]
