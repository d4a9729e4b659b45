"""Open-mode cost per step beside plain SUMO on the shipped highway, scaled from 500 to 5000 vehicles.

    python benchmarks/bench_open.py [--sizes 500,1000,2000,5000] [--warmup 100] [--steps 300] [--repeats 3]

The shipped 3-lane highway with its on-ramp (``networks/highway-onramp/``: plain XML) holds at most ~1600
vehicles at jam density, so each size builds a variant in a temporary folder: the node x coordinates scaled
(a longer main road, the on-ramp still 1500 m before the end of the acceleration lane's scaled position), the
shipped main-road and ramp flows (5400 + 900 veh/h), and the main road filled at t = 0 with vehicles about
52 m apart on each lane at 25 m/s (close to the OVM's equilibrium at that spacing), so the network holds the
size from the first step instead of after an hour of filling. Every size, side by side in one process, the
variants of one repeat one after the other and the repeats interleaved:

* plain SUMO: the same configuration and demand through libsumo, SUMO's own car following (Krauss) for every
  vehicle, ``simulationStep()`` only;
* open loop: :class:`sumo_vring.open.loop.OpenLoop` itself on the ``highway-onramp-10`` setup (OVM humans
  with ``safety = "sumo"``, 10 % ATC CAVs by ``[roles]`` with the 10th vehicle behind within 300 m), recording
  the trajectories as ``run_scenario.py`` does (``record=True``).

Each run steps ``--warmup`` steps unmeasured, then ``--steps`` steps whose median wall time per step is taken
(libsumo's step included); printed: the mean number of vehicles in the network over the measured steps, the
medians of the repeats, and the median of the per-repeat ratios. The machine's load average is printed
before and after: other jobs show up in every number.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sumo_vring.core.sumo_home import netconvert_binary  # noqa: E402
from sumo_vring.model.networks import NETCONVERT_OPTIONS  # noqa: E402
from sumo_vring.open.command import sumo_command  # noqa: E402
from sumo_vring.open.loop import OpenLoop  # noqa: E402
from sumo_vring.open.network import HIGHWAY_DIR, STEM  # noqa: E402
from sumo_vring.scenario.open import load_open  # noqa: E402

#: the filled main road: one vehicle per lane every SPACING m at FILL_SPEED (OVM equilibrium ~25 m/s there)
SPACING, FILL_SPEED, LANES = 52.0, 25.0, 3
MAIN_FLOW, RAMP_FLOW = 5400, 900
ROUTES = """<routes>
    <vType id="human" length="5" minGap="2.5" maxSpeed="40" accel="3" decel="7" emergencyDecel="9" sigma="0.5"
           speedDev="0" emissionClass="HBEFA4/PC_petrol_Euro-6ab"/>
    <vType id="cav" length="5" minGap="2.5" maxSpeed="40" accel="3" decel="7" emergencyDecel="9" sigma="0"
           speedDev="0" emissionClass="HBEFA4/PC_petrol_Euro-6ab"/>
    <route id="main" edges="up acc down"/>
    <route id="onramp" edges="ramp acc down"/>
    <route id="from_acc" edges="acc down"/>
    <route id="from_down" edges="down"/>
{fill}
    <flow id="mainflow" type="human" route="main" begin="0" end="36000" vehsPerHour="{main}" departLane="best"
          departSpeed="desired" departPos="base"/>
    <flow id="rampflow" type="human" route="onramp" begin="0" end="36000" vehsPerHour="{ramp}" departLane="best"
          departSpeed="desired" departPos="base"/>
</routes>
"""
CONFIG = """<configuration>
    <input><net-file value="{stem}.net.xml"/><route-files value="{stem}.rou.xml"/></input>
    <processing><time-to-teleport value="-1"/><collision.action value="warn"/>
        <collision.check-junctions value="true"/></processing>
    <random_number><seed value="1"/></random_number>
</configuration>
"""
OPEN = """name = "bench-{size}"
duration = {duration}
step = 0.1
[sumo]
config = "{stem}.sumocfg"
[[types]]
vtype = "human"
role = "HV"
law = "ovm"
safety = "sumo"
[[types]]
vtype = "cav"
role = "CAV"
law = "atc"
beta_b = 0.2
connected = {{ behind = 10, range = 300.0 }}
safety = "sumo"
[roles]
seed = 1
cav = 0.10
"""


def build_variant(size: int, folder: Path) -> tuple[Path, float]:
    """The scaled highway for about ``size`` vehicles in ``folder``: (open TOML, main-road length [m])."""
    length = size / LANES * SPACING          # the filled main road holds `size` vehicles
    scale = max(1.0, length / 4000.0)
    nod = (HIGHWAY_DIR / f"{STEM}.nod.xml").read_text()
    nod = re.sub(r'x="([-0-9.]+)"', lambda m: f'x="{float(m.group(1)) * scale:.1f}"', nod)
    (folder / f"{STEM}.nod.xml").write_text(nod)
    for ext in ("edg", "con"):
        (folder / f"{STEM}.{ext}.xml").write_text((HIGHWAY_DIR / f"{STEM}.{ext}.xml").read_text())
    subprocess.run([netconvert_binary(), "-n", f"{STEM}.nod.xml", "-e", f"{STEM}.edg.xml", "-x",
                    f"{STEM}.con.xml", "-o", f"{STEM}.net.xml", *NETCONVERT_OPTIONS], cwd=folder, check=True,
                   capture_output=True)
    up, acc, down = 2500.0 * scale, 300.0 * scale, 1200.0 * scale
    lines, n = [], 0
    for edge, route, lanes, edge_len, lane_off in (("up", "main", 3, up, 0), ("acc", "from_acc", 3, acc, 1),
                                                    ("down", "from_down", 3, down, 0)):
        x = SPACING
        while x < edge_len - 10.0:
            for lane in range(lanes):
                lines.append(f'    <vehicle id="fill{n}" type="human" route="{route}" depart="0" '
                             f'departLane="{lane + lane_off}" departPos="{x:.1f}" departSpeed="{FILL_SPEED}"/>')
                n += 1
            x += SPACING
    (folder / f"{STEM}.rou.xml").write_text(ROUTES.format(fill="\n".join(lines), main=MAIN_FLOW, ramp=RAMP_FLOW))
    (folder / f"{STEM}.sumocfg").write_text(CONFIG.format(stem=STEM))
    toml = folder / "bench.toml"
    toml.write_text(OPEN.format(size=size, duration=1.0, stem=STEM))
    return toml, up + acc + down


def plain(toml: Path, warmup: int, steps: int) -> tuple[float, float]:
    """(median s/step, mean vehicles) of SUMO alone on the variant's configuration."""
    import libsumo
    sc = load_open(toml, [f"duration={(warmup + steps) * 0.1}"])
    libsumo.start(sumo_command(sc, None))
    try:
        for _ in range(warmup + 1):
            libsumo.simulationStep()
        times, counts = np.zeros(steps), np.zeros(steps)
        for k in range(steps):
            t = time.perf_counter()
            libsumo.simulationStep()
            times[k] = time.perf_counter() - t
            counts[k] = libsumo.vehicle.getIDCount()
        return float(np.median(times)), float(counts.mean())
    finally:
        libsumo.close()


def open_loop(toml: Path, warmup: int, steps: int) -> tuple[float, float]:
    """(median s/step, mean vehicles) of the open loop (record=True) over the measured steps."""
    sc = load_open(toml, [f"duration={(warmup + steps) * 0.1}"])
    res = OpenLoop(sc, time_steps=True).run(sumo_command(sc, None))
    assert res.status == "ok", res.collisions[:3]
    return float(np.median(res.step_times[warmup:])), float(res.vehicle_counts[warmup:].mean())


def _load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} {five:.2f} {fifteen:.2f} on {os.cpu_count()} cores"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--sizes", default="500,1000,2000,5000", help="vehicles in the network, comma-separated")
    p.add_argument("--warmup", type=int, default=100, help="unmeasured steps first")
    p.add_argument("--steps", type=int, default=300, help="measured steps per run")
    p.add_argument("--repeats", type=int, default=3)
    args = p.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    print(_load(), flush=True)
    print(f"{'size':>5} {'road':>8} {'vehicles':>9} {'plain ms/step':>14} {'open ms/step':>13} {'ratio':>6}")
    with tempfile.TemporaryDirectory() as tmp:
        for size in sizes:
            folder = Path(tmp) / str(size)
            folder.mkdir()
            toml, length = build_variant(size, folder)
            rows = {"plain": [], "open": []}
            veh = {"plain": [], "open": []}
            for _ in range(args.repeats):
                for name, fn in (("plain", plain), ("open", open_loop)):
                    t, n = fn(toml, args.warmup, args.steps)
                    rows[name].append(t)
                    veh[name].append(n)
            ratio = statistics.median(o / q for o, q in zip(rows["open"], rows["plain"]))
            print(f"{size:>5} {length / 1000:>6.1f}km {statistics.mean(veh['open']):>9.0f} "
                  f"{1e3 * statistics.median(rows['plain']):>14.2f} {1e3 * statistics.median(rows['open']):>13.2f} "
                  f"{ratio:>5.2f}x", flush=True)
    print(_load())


if __name__ == "__main__":
    main()
