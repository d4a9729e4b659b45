"""Open-mode cost per step beside plain SUMO on the shipped highway, scaled from 500 to 5000 vehicles.

    python benchmarks/bench_open.py [--sizes 500,2000,5000] [--warmup 100] [--steps 300] [--repeats 3] [--all-rows]

The shipped 3-lane highway with its on-ramp (``networks/highway-onramp/``: plain XML) holds at most ~1600
vehicles at jam density, so each size builds a variant in a temporary folder: the node x coordinates scaled
(a longer main road, the on-ramp still 1500 m before the end of the acceleration lane's scaled position), the
shipped main-road and ramp flows (5400 + 900 veh/h), and the main road filled at t = 0 with vehicles about
52 m apart on each lane at 25 m/s (close to the OVM's equilibrium at that spacing), so the network holds the
size from the first step instead of after an hour of filling. Every size, side by side in one process, the
variants of one repeat one after the other and the repeats interleaved:

* plain SUMO: the same configuration and demand through libsumo, SUMO's own car following (Krauss) for every
  vehicle, ``simulationStep()`` only;
* open loop, driven: :class:`sumo_vring.open.loop.OpenLoop` itself on the ``highway-onramp-10`` setup (OVM
  humans with ``safety = "sumo"``, 10 % ATC CAVs by ``[roles]`` with the 10th vehicle behind within 300 m),
  recording the trajectories as ``run_scenario.py`` does (``record=True``, ``record = "all"``);
* open loop, nothing driven: the same with ``law = "sumo"`` for the humans and 0 % CAVs, recording nothing
  beyond the totals (``record = "driven"``: no vehicle is listed), as a user's own configuration run only for
  its summary;
* with ``--all-rows``, also nothing driven with ``record = "all"`` (every vehicle's row every step).

Each run steps ``--warmup`` steps unmeasured, then ``--steps`` steps whose CPU time (``time.process_time``,
libsumo's step included, from the end of the warm-up step to SUMO's close) is taken per step; printed: the
mean number of vehicles in the network over the measured steps, the medians of the repeats, and the medians of
the per-repeat ratios to plain SUMO. The machine's load average is printed before and after: other jobs show
up in every number (CPU time much less than wall time).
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

from bench_e2e import ATC_CAV  # noqa: E402  (benchmarks/ is this script's import path; the CAVs of its open runs)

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
""" + ATC_CAV + """[roles]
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
    import sumolib
    net = sumolib.net.readNet(str(folder / f"{STEM}.net.xml"))
    up, acc, down = (net.getEdge(e).getLength() for e in ("up", "acc", "down"))   # junctions shorten them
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


NOTHING = {'law = "ovm"': 'law = "sumo"', "cav = 0.10": "cav = 0.0"}


def variant_toml(toml: Path, name: str, record: str) -> Path:
    """The variant's open TOML with nothing driven (the humans ``law = "sumo"``, 0 % CAVs) and ``record``."""
    text = toml.read_text()
    for old, new in NOTHING.items():
        text = text.replace(old, new)
    out = toml.with_name(f"{name}.toml")
    out.write_text(text.replace("step = 0.1\n", f'step = 0.1\nrecord = "{record}"\n', 1))
    return out


class Clocked:
    """libsumo, with the CPU time from the return of the ``after``-th ``simulationStep`` to ``close``."""

    def __init__(self, api, after: int):
        self._api, self._after, self._n = api, after, 0
        self.cpu = float("nan")

    def __getattr__(self, name: str):
        return getattr(self._api, name)

    def simulationStep(self, *args) -> None:
        self._api.simulationStep(*args)
        self._n += 1
        if self._n == self._after:
            self._t0 = time.process_time()

    def close(self) -> None:
        self.cpu = time.process_time() - self._t0
        self._api.close()


def plain(toml: Path, warmup: int, steps: int) -> tuple[float, float]:
    """(CPU s/step, mean vehicles) of SUMO alone on the variant's configuration."""
    import libsumo
    sc = load_open(toml, [f"duration={(warmup + steps + 1) * 0.1}"])
    libsumo.start(sumo_command(sc, None))
    try:
        for _ in range(warmup + 1):
            libsumo.simulationStep()
        counts = np.zeros(steps)
        t = time.process_time()
        for k in range(steps):
            libsumo.simulationStep()
            counts[k] = libsumo.vehicle.getIDCount()
        return (time.process_time() - t) / steps, float(counts.mean())
    finally:
        libsumo.close()


def open_loop(toml: Path, warmup: int, steps: int) -> tuple[float, float]:
    """(CPU s/step, mean vehicles) of the open loop (record=True) over the measured steps."""
    import libsumo
    sc = load_open(toml, [f"duration={(warmup + steps + 1) * 0.1}"])
    api = Clocked(libsumo, warmup + 1)
    res = OpenLoop(sc, api=api, time_steps=True).run(sumo_command(sc, None))
    assert res.status == "ok", res.collisions[:3]
    return api.cpu / steps, float(res.vehicle_counts[warmup:].mean())


def _load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} {five:.2f} {fifteen:.2f} on {os.cpu_count()} cores"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--sizes", default="500,2000,5000", help="vehicles in the network, comma-separated")
    p.add_argument("--warmup", type=int, default=100, help="unmeasured steps first")
    p.add_argument("--steps", type=int, default=300, help="measured steps per run")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--all-rows", action="store_true", help="also nothing driven with record = \"all\"")
    args = p.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    names = ["plain", "driven", "nothing"] + (["nothing-all"] if args.all_rows else [])
    print(_load(), flush=True)
    print("CPU ms per step (medians of the repeats) and ratio to plain SUMO (median of the per-repeat ratios)")
    print(f"{'size':>5} {'road':>8} {'vehicles':>9} {'plain':>8} " + " ".join(f"{n:>17}" for n in names[1:]))
    with tempfile.TemporaryDirectory() as tmp:
        for size in sizes:
            folder = Path(tmp) / str(size)
            folder.mkdir()
            toml, length = build_variant(size, folder)
            tomls = {"plain": toml, "driven": toml, "nothing": variant_toml(toml, "nothing", "driven"),
                     "nothing-all": variant_toml(toml, "nothing-all", "all")}
            cpu: dict[str, list[float]] = {n: [] for n in names}
            veh: list[float] = []
            for _ in range(args.repeats):
                for name in names:
                    t, n = (plain if name == "plain" else open_loop)(tomls[name], args.warmup, args.steps)
                    cpu[name].append(t)
                    if name == "driven":
                        veh.append(n)
            cells = []
            for name in names[1:]:
                ratio = statistics.median(o / q for o, q in zip(cpu[name], cpu["plain"]))
                cells.append(f"{1e3 * statistics.median(cpu[name]):>9.2f} {ratio:>6.2f}x")
            print(f"{size:>5} {length / 1000:>6.1f}km {statistics.mean(veh):>9.0f} "
                  f"{1e3 * statistics.median(cpu['plain']):>8.2f} " + " ".join(cells), flush=True)
    print(_load())


if __name__ == "__main__":
    main()
