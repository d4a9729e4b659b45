"""docs/open-world.md's worked example on a SUMO demo scenario (issue 17): SUMO's own on/off-ramp
(``tools/game/ramp.sumocfg`` of the eclipse-sumo wheel, copied at test time, not redistributed), run as the page
says: step 1 (nothing driven) equals plain ``sumo -c`` trip for trip; step 3 draws CAVs from the passengers only,
with a derived vType."""

from __future__ import annotations

import csv
import json
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from sumo_vring.core.sumo_home import sumo_binary

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "open-world.md"


def demo_source() -> Path | None:
    try:
        import sumo
    except ImportError:
        return None
    src = Path(sumo.SUMO_HOME) / "tools" / "game"
    return src if (src / "ramp.sumocfg").is_file() else None


def doc_blocks() -> tuple[str, str, str]:
    """The page's copy script, its ramp.toml (step 1) and its step-3 addition, as written there."""
    text = DOC.read_text()
    script = re.search(r"bash dev\.sh python - <<'PY'\n(.*?)\nPY\n", text, re.S).group(1)
    toml = re.search(r"cat > ramp-demo/ramp\.toml <<'TOML'\n(.*?)\nTOML\n", text, re.S).group(1)
    step3 = re.search(r"Step 3 on the demo: append\n\n```toml\n(.*?)```", text, re.S).group(1)
    return script, toml, step3


def trips(path: Path) -> dict:
    return {t.get("id"): (t.get("vType"), t.get("depart"), t.get("arrival"), t.get("duration"))
            for t in ET.parse(path).getroot().iter("tripinfo")}


@pytest.mark.skipif(demo_source() is None, reason="the eclipse-sumo wheel ships no tools/game/ramp.sumocfg")
def test_the_pages_ramp_demo(tmp_path: Path) -> None:
    script, toml, step3 = doc_blocks()
    subprocess.run([sys.executable, "-c", script], cwd=tmp_path, check=True, timeout=1800)
    demo = tmp_path / "ramp-demo"
    (demo / "ramp.toml").write_text(toml + "\n")
    proc = subprocess.run([sys.executable, str(ROOT / "run_scenario.py"), "ramp-demo/ramp.toml", "--out", "runs"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=1800)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines()[0].startswith("ramp: ok, 2000 steps")   # 400 s / 0.2 s, nothing changed
    folder = tmp_path / "runs" / "ramp"
    assert {"trips.xml", "tlsstate.xml", "netstate.xml", "sumo.log"} <= {p.name for p in folder.iterdir()}
    assert not (demo / "tlsstate.xml").exists() and not (demo / "netstate.xml").exists()
    plain = tmp_path / "plain.xml"
    subprocess.run([sumo_binary(False), "-c", str(demo / "ramp.sumocfg"), "--tripinfo-output", str(plain),
                    "--no-step-log", "true"], check=True, capture_output=True, timeout=1800)
    ours = trips(folder / "trips.xml")
    assert len(ours) > 300 and ours == trips(plain)

    (demo / "ramp.toml").write_text(toml + "\n" + step3)
    proc = subprocess.run([sys.executable, str(ROOT / "run_scenario.py"), "ramp-demo/ramp.toml", "--out", "runs",
                           "--set", "duration=150"], cwd=tmp_path, capture_output=True, text=True, timeout=1800)
    assert proc.returncode in (0, 1), proc.stderr
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["settings"]["derived_cav_vtypes"] == {"passenger": "cav"}
    with open(folder / "trajectories.csv") as handle:
        rows = list(csv.DictReader(handle))
    cav = {r["id"] for r in rows if r["role"] == "CAV"}
    assert cav and {r["vtype"] for r in rows if r["role"] == "CAV"} == {"cav"}
    assert {r["mode"] for r in rows if r["vtype"] == "truck"} == {"sumo"}
    assert {r["role"] for r in rows if r["vtype"] == "truck"} == {"HV"}
