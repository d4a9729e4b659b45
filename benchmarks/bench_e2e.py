"""What a user waits for: whole commands, end to end, beside plain SUMO and a plain numpy loop (child processes).

    python benchmarks/bench_e2e.py [--repeats 3] [--only closed,open,user,energy,cold,points] [--open-duration 300]
                                   [--user-duration 600]

Every figure is one child process from start to exit, timed twice: wall time, and CPU time (user + system of
the child and everything it waited for, ``os.wait4``), because other jobs on a shared machine inflate wall time
far more than CPU time. The variants of a section run one after the other within each repeat and the repeats
are interleaved; printed are the medians and the median of the per-repeat ratios, with the load average
before and after each section. The project's bytecode is compiled first (as in an installed copy), so that no
child compiles it under ``PYTHONDONTWRITEBYTECODE``.

* ``closed``: ``run_scenario.py`` on 1000 vehicles (a prescribed lead braking, one ACC, 998 OVM drivers) on the
  straight road for 1000 steps (10 s), ``--no-plots``: ``--format csv`` (the default), ``--format parquet``,
  ``--record-every 1000`` (the first and the last step kept) and the worst case (the 998 drivers start at
  18 m/s at their 20 m/s equilibrium spacing: every speed changes every step), against plain ``sumo`` on the
  same network with the same vehicles at the same places and speeds (a route file; SUMO's Krauss drives
  them), with and without ``--fcd-output``. Target (issue 19): the default CSV run <= 0.6x plain SUMO writing
  FCD. The compiled loops are the ones built ahead of time (``sumo_vring.engines.kernel_aot``, where
  ``dev.sh`` built them); "numba's JIT" variants (``SUMO_VRING_KERNEL=jit``) load numba instead.
* ``open``: ``run_scenario.py`` on the shipped highway (``highway-onramp-10``: OVM humans, 10 % ATC CAVs; the
  same with SUMO driving the humans, ``law = "sumo"``; and nothing driven: that with 0 % CAVs),
  ``--open-duration`` seconds, with and without ``--fcd``, against plain ``sumo`` with the very command line
  the open mode starts SUMO with (:func:`sumo_vring.open.command.sumo_command`, outputs redirected into a
  temporary folder) plus ``--end``; nothing driven also with ``record = "driven"`` (no rows), and the floor
  under it (``benchmarks/open_floor.py``: the interpreter with libsumo, SUMO stepped in-process, and the same
  reading every vehicle's speed and odometer each step), and the floor under the driven run
  (``benchmarks/open_replay.py``: SUMO given the OVM run's own commands, logged once before the section, with
  those reads and each driven vehicle's ``getLeader``, no law: the same traffic, checked step by step).
  Targets: <= 2x (goal 4), nothing driven <= 1.2x.
* ``user``: a user's own configuration, SUMO's A10KW motorway (``tools/game/A10KW.sumocfg`` of the eclipse-sumo
  wheel, copied at run time and not redistributed; a 0.5 s step, ~700 vehicles at once after 600 s, up to
  ~900 later), ``--user-duration`` seconds, against plain ``sumo`` with the very command line the open mode
  starts SUMO with and with ``--fcd-output``: SUMO driving the humans with 10 % of the passengers of each
  passenger vType ATC CAVs, the same with OVM passengers (trucks SUMO's), and nothing driven (0 % CAVs);
  and the floor under each driven run (``open_replay.py``, as in ``open``: SUMO given that run's commands, with
  the speed and odometer reads and each driven vehicle's ``getLeader``). Skipped where the wheel ships no
  A10KW.
* ``energy``: ``python -m sumo_vring.energy_study --out DIR --workers 1`` (the Fig. 6 map, the savings over N,
  their CSVs and figures) against ``benchmarks/fig6_numpy_reference.py`` (a plain numpy loop of the map
  alone), beside the same with its figures drawn in-process and with numba's JIT loop. Target: <= 0.55x.
* ``cold``: ``run_scenario.py fig5-atc`` (12 vehicles, 60 s, with its figure), whole process, and the stepping
  loop's own seconds as the command prints them ("6000 steps in X s"), with the figure drawn by the worker
  process and in-process (``SUMO_VRING_FIGURES``), without figures, with numba's JIT loop, with the numpy
  step; beside it the fixed costs alone: the interpreter, libsumo's import, 10 steps of fig5-atc on the array
  engine with the compiled step built ahead of time, with numba's (its import and cache load) and with the
  numpy one, matplotlib's import. Targets: <= 1.5 s and <= 0.2 s.
* ``points``: :func:`sumo_vring.sweep.prepare` of a 100 000-point grid (``cav.beta`` x ``cav.beta_b`` on
  fig5-atc) in this process, CPU time per point, beside :func:`sumo_vring.sweep.build_point` (every point
  validated from scratch, as before) on its first 1000 points. Target: <= 0.2 ms per point.
"""

from __future__ import annotations

import argparse
import compileall
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Sequence

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
PY = sys.executable
RUN = str(ROOT / "run_scenario.py")
FLOOR = str(ROOT / "benchmarks" / "open_floor.py")
REPLAY = str(ROOT / "benchmarks" / "open_replay.py")

CLOSED_TOML = """name = "e2e-1000"
description = "1000 vehicles on the straight road: a braking lead, one ACC vehicle, 998 OVM drivers"
duration = 10.0
[network]
kind = "straight"
[[vehicles]]
id = "lead"
role = "lead"
[[vehicles]]
id = "av"
role = "AV"
law = "acc"
[[vehicles]]
id = "hv"
role = "HV"
count = 998
{initial}"""
WORST = 'initial = { speed = 18.0 }\n'


def load() -> str:
    one, five, fifteen = os.getloadavg()
    return f"load average {one:.2f} {five:.2f} {fifteen:.2f} on {os.cpu_count()} cores"


def timed(cmd: Sequence[str], cwd: Path = ROOT, checkout: Path = ROOT) -> tuple[float, float, str]:
    """(wall [s], CPU [s], stdout) of a child process importing ``checkout``'s code; raises if it fails."""
    t = time.perf_counter()
    proc = subprocess.Popen(list(cmd), stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=cwd,
                            env={**os.environ, "PYTHONPATH": str(checkout)})
    out, err = proc.communicate()
    wall = time.perf_counter() - t
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}: exit {proc.returncode}: {err.decode().strip()[-500:]}")
    return wall, _cpu_since(), out.decode()


_LAST = [0.0]


def _cpu_since() -> float:
    """CPU time of the children reaped since the last call [s]."""
    r = os.times()
    total = r.children_user + r.children_system
    d, _LAST[0] = total - _LAST[0], total
    return d


def plain_closed_command(toml: Path, tmp: Path, fcd: bool) -> list[str]:
    """Plain ``sumo`` on the run's network with the same vehicles where the co-simulation inserts them."""
    from sumo_vring.core.sumo_home import sumo_binary
    from sumo_vring.engines.sumo import TYPE_MAX_SPEED
    from sumo_vring.engines.prepare import prepare_run
    from sumo_vring.engines.roads import locate
    from sumo_vring.scenario import load_scenario
    sc = load_scenario(str(toml))
    run = prepare_run(sc)
    edges = " ".join(run.road.geometry.edges)
    lines = ["<routes>", f'  <route id="r" edges="{edges}"/>']
    for veh in sc.vehicles:
        b = veh.body
        lines.append(f'  <vType id="t_{veh.id}" length="{b.length!r}" maxSpeed="{TYPE_MAX_SPEED!r}" '
                     f'accel="{max(b.a_max, 0.1)!r}" decel="{b.a_min!r}" emergencyDecel="{max(b.a_min, 9.0)!r}" '
                     f'sigma="0"/>')
    for veh, s, v in zip(sc.vehicles, run.s0, run.v0):
        _, pos = locate(run.road, s + veh.body.length + run.insert_shift, veh.id)
        lines.append(f'  <vehicle id="{veh.id}" type="t_{veh.id}" route="r" depart="0" departLane="0" '
                     f'departPos="{float(pos)!r}" departSpeed="{float(v)!r}"/>')
    lines.append("</routes>")
    routes = tmp / "plain.rou.xml"
    routes.write_text("\n".join(lines) + "\n")
    # SumoEngine.command()'s options (it needs a started API to build), the routes instead of vehicle.add
    out = [sumo_binary(), "-n", str(run.road.net_file), "-r", str(routes), "--step-length", repr(sc.step),
           "--step-method.ballistic", "true", "--time-to-teleport", "-1", "--collision.action", "warn",
           "--no-step-log", "true", "--seed", "0", "--default.speeddev", "0", "--max-depart-delay", "0",
           "--insertion-checks", "none", "--no-warnings", "true", "--end", repr(sc.duration + sc.step)]
    if fcd:
        out += ["--fcd-output", str(tmp / "fcd.xml"), "--device.fcd.period", repr(sc.step)]
    return out


def section(title: str, variants: dict[str, list[str]], repeats: int, base: str, notes: dict[str, str] | None = None,
            cleanup: Path | None = None, parse=None) -> dict[str, dict[str, float]]:
    print(f"\n{title}\n  {load()} at the start", flush=True)
    wall = {k: [] for k in variants}
    cpu = {k: [] for k in variants}
    extra: dict[str, list[float]] = {k: [] for k in variants}
    _cpu_since()
    for _ in range(repeats):
        for key, cmd in variants.items():
            if cleanup is not None:
                shutil.rmtree(cleanup, ignore_errors=True)
            w, c, out = timed(cmd)
            wall[key].append(w)
            cpu[key].append(c)
            if parse is not None:
                value = parse(out)
                if value is not None:
                    extra[key].append(value)
    out = {}
    for key in variants:
        rw = [a / b for a, b in zip(wall[key], wall[base])]
        rc = [a / b for a, b in zip(cpu[key], cpu[base])]
        out[key] = {"wall": statistics.median(wall[key]), "cpu": statistics.median(cpu[key]),
                    "ratio_wall": statistics.median(rw), "ratio_cpu": statistics.median(rc)}
        note = (notes or {}).get(key, "")
        loop = f"   loop {statistics.median(extra[key]):.2f} s" if extra[key] else ""
        print(f"  {key:44s} wall {out[key]['wall']:7.2f} s ({out[key]['ratio_wall']:5.2f}x)   CPU "
              f"{out[key]['cpu']:7.2f} s ({out[key]['ratio_cpu']:5.2f}x){loop}  {note}", flush=True)
    print(f"  (ratios: to '{base}' in the same repeat, median of {repeats}); {load()} at the end", flush=True)
    return out


def closed(repeats: int, tmp: Path) -> None:
    toml, worst = tmp / "e2e-1000.toml", tmp / "e2e-worst.toml"
    toml.write_text(CLOSED_TOML.format(initial=""))
    worst.write_text(CLOSED_TOML.format(initial=WORST).replace('name = "e2e-1000"', 'name = "e2e-worst"'))
    out = tmp / "closed"
    variants = {
        "plain SUMO": plain_closed_command(toml, tmp, False),
        "plain SUMO --fcd-output": plain_closed_command(toml, tmp, True),
        "run_scenario.py (csv)": [PY, RUN, str(toml), "--no-plots", "--out", str(out)],
        "the same, numba's JIT loops": [*JIT, PY, RUN, str(toml), "--no-plots", "--out", str(out)],
        "run_scenario.py --format parquet": [PY, RUN, str(toml), "--no-plots", "--format", "parquet", "--out", str(out)],
        "run_scenario.py --record-every 1000": [PY, RUN, str(toml), "--no-plots", "--record-every", "1000",
                                                "--out", str(out)],
        "run_scenario.py (csv), every speed changing": [PY, RUN, str(worst), "--no-plots", "--out", str(out)],
        "run_scenario.py --fcd (csv + SUMO's FCD)": [PY, RUN, str(toml), "--no-plots", "--fcd", "--out", str(out)],
    }
    res = section("closed mode: 1000 vehicles x 1000 steps, straight road, whole process", variants, repeats,
                  "plain SUMO --fcd-output", cleanup=out, parse=_loop_seconds)
    plain = res["plain SUMO"]
    print(f"  against plain SUMO without output: csv {res['run_scenario.py (csv)']['cpu'] / plain['cpu']:.2f}x CPU, "
          f"nothing recorded {res['run_scenario.py --record-every 1000']['cpu'] / plain['cpu']:.2f}x CPU, "
          f"--fcd {res['run_scenario.py --fcd (csv + SUMO' + chr(39) + 's FCD)']['cpu'] / plain['cpu']:.2f}x CPU")


def _loop_seconds(out: str) -> float | None:
    m = re.search(r"(\d+) steps in ([0-9.]+) s", out)
    return float(m.group(2)) if m else None


#: the CAVs of the open and user sections (a format template's text: braces doubled); on A10KW derived from
#: each passenger vType
ATC_CAV = """[[types]]
vtype = "cav"
role = "CAV"
law = "atc"
beta_b = 0.2
connected = {{ behind = 10, range = 300.0 }}
safety = "sumo"
"""
OPEN_SUMO_HUMANS = """description = "the shipped highway, SUMO driving the humans, 10 % ATC CAVs"
duration = {duration}
step = 0.1
[sumo]
config = "{config}"
[[types]]
vtype = "human"
role = "HV"
law = "sumo"
""" + ATC_CAV + """[roles]
seed = 1
cav = {share}
"""


def print_max_vehicles(log: Path) -> None:
    """The largest vehicle count of a driven run, from its commands' log (open_replay.py's vehicle count after
    every step; the section removes the runs' own folders, summary.json included, before each run)."""
    import numpy as np
    with np.load(log) as z:
        print(f"  (largest vehicle count of the driven run: {int(z['counts'].max())})")


def open_mode(repeats: int, tmp: Path, duration: float) -> None:
    from sumo_vring.open.command import sumo_command
    from sumo_vring.scenario.open import load_open
    config = ROOT / "networks" / "highway-onramp" / "highway-onramp.sumocfg"
    sumo_humans, nothing = tmp / "open-sumo-humans.toml", tmp / "open-nothing.toml"
    sumo_humans.write_text(OPEN_SUMO_HUMANS.format(duration=duration, config=config, share=0.1))
    nothing.write_text(OPEN_SUMO_HUMANS.format(duration=duration, config=config, share=0.0)
                       .replace("SUMO driving the humans, 10 % ATC CAVs", "nothing driven (0 % CAVs)"))
    only_driven = tmp / "open-nothing-driven.toml"   # the same, recording only the driven vehicles: none
    only_driven.write_text(nothing.read_text().replace("step = 0.1\n", 'step = 0.1\nrecord = "driven"\n', 1))
    out = tmp / "open"
    plain_dir = tmp / "plain-open"
    plain_dir.mkdir(exist_ok=True)
    sc = load_open("highway-onramp-10", [f"duration={duration}"])
    plain = sumo_command(sc, plain_dir)                      # its --end is the scenario's duration
    plain_fcd = sumo_command(sc, plain_dir, fcd=True)
    steps = round(duration / 0.1)
    ovm = [PY, RUN, "highway-onramp-10", "--set", f"duration={duration}", "--out", str(out)]
    log = tmp / "open-driven-commands.npz"   # the OVM run's commands to SUMO, for the driven floor (untimed)
    subprocess.run([PY, REPLAY, "record", "highway-onramp-10", repr(duration), str(log)], check=True)
    variants = {
        "plain sumo -c": plain,
        "plain sumo -c --fcd-output": plain_fcd,
        "open: OVM humans + 10 % ATC": ovm,
        "open: OVM humans + 10 % ATC, --fcd": ovm + ["--fcd"],
        "open: SUMO humans + 10 % ATC": [PY, RUN, str(sumo_humans), "--out", str(out)],
        "open: nothing driven (0 % CAVs)": [PY, RUN, str(nothing), "--out", str(out)],
        "open: nothing driven, record = \"driven\"": [PY, RUN, str(only_driven), "--out", str(out)],
        "floor: python + libsumo, SUMO stepped": [PY, FLOOR, str(steps), "--", *plain],
        "floor + every speed and odometer read": [PY, FLOOR, str(steps), "--read", "--", *plain],
        "driven floor: its commands replayed": [PY, REPLAY, "replay", str(log)],
        "driven floor + each driven getLeader": [PY, REPLAY, "replay", str(log), "--leaders"],
    }
    res = section(f"open mode: the shipped highway, {duration:g} s ({steps} steps), whole process",
                  variants, repeats, "plain sumo -c", cleanup=out)
    f = res["open: OVM humans + 10 % ATC, --fcd"]["cpu"] / res["plain sumo -c --fcd-output"]["cpu"]
    print(f"  with --fcd on both sides: {f:.2f}x CPU")
    f = res["open: OVM humans + 10 % ATC"]["cpu"] / res["driven floor + each driven getLeader"]["cpu"]
    print(f"  OVM humans + 10 % ATC against its floor (the same traffic, no law, nothing kept): {f:.2f}x CPU")
    f = res["open: nothing driven (0 % CAVs)"]["cpu"] / res["plain sumo -c --fcd-output"]["cpu"]
    print(f"  nothing driven, record = \"all\" (a row per vehicle and step) against plain with FCD: {f:.2f}x CPU")
    print_max_vehicles(log)


#: the A10KW configuration's passenger vTypes (trucks stay SUMO's)
A10_PASSENGERS = ("veh_passenger", "veh_mw_passenger", "veh_mwb_passenger", "passenger")
A10_TYPES = """
[[types]]
vtype = "{vtype}"
role = "HV"
law = "{law}"
safety = "sumo"                 # with law = "ovm": SUMO's safe speed bounds it (junctions, merges)
"""
A10_TOML = """description = "SUMO's A10KW motorway, {what}"
duration = {duration}
[sumo]
config = "A10KW.sumocfg"
{types}
""" + ATC_CAV + """
[roles]
seed = 1
cav = {{ {rates} }}
"""


def a10_source() -> Path | None:
    """SUMO's game folder with A10KW.sumocfg, or None where the wheel ships none."""
    try:
        import sumo
    except ImportError:
        return None
    src = Path(sumo.SUMO_HOME) / "tools" / "game"
    return src if (src / "A10KW.sumocfg").is_file() else None


def user_config(repeats: int, tmp: Path, duration: float) -> None:
    from sumo_vring.open.command import sumo_command
    from sumo_vring.scenario.open import load_open
    src = a10_source()
    if src is None:
        print("\nuser configuration: skipped (the eclipse-sumo wheel ships no tools/game/A10KW.sumocfg)")
        return
    demo = tmp / "a10"
    demo.mkdir()
    for name in ("A10KW.sumocfg", "input_additional.add.xml"):
        shutil.copy(src / name, demo)
    shutil.copytree(src / "A10KW", demo / "A10KW")

    def toml(name: str, what: str, law: str, share: float) -> Path:
        types = "".join(A10_TYPES.format(vtype=t, law=law) for t in A10_PASSENGERS)
        rates = ", ".join(f"{t} = {share}" for t in A10_PASSENGERS)
        path = demo / f"{name}.toml"
        path.write_text(A10_TOML.format(what=what, duration=duration, types=types, rates=rates))
        return path

    sumo_humans = toml("sumo-humans", "SUMO's humans, 10 % ATC CAVs", "sumo", 0.1)
    ovm = toml("ovm", "OVM passengers, 10 % ATC CAVs", "ovm", 0.1)
    nothing = toml("nothing", "nothing driven (0 % CAVs)", "sumo", 0.0)
    out, plain_dir = tmp / "user", tmp / "plain-user"
    plain_dir.mkdir()
    sc = load_open(str(nothing))
    logs = {name: tmp / f"user-{name}-commands.npz" for name in ("sumo-humans", "ovm")}   # for the floors (untimed)
    for name, log in logs.items():
        subprocess.run([PY, REPLAY, "record", str(demo / f"{name}.toml"), repr(duration), str(log)], check=True,
                       cwd=demo, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    variants = {
        "plain sumo -c": sumo_command(sc, plain_dir),
        "plain sumo -c --fcd-output": sumo_command(sc, plain_dir, fcd=True),
        "SUMO humans + 10 % ATC": [PY, RUN, str(sumo_humans), "--out", str(out)],
        "OVM passengers + 10 % ATC": [PY, RUN, str(ovm), "--out", str(out)],
        "nothing driven (0 % CAVs)": [PY, RUN, str(nothing), "--out", str(out)],
        "floor: SUMO humans' commands + getLeader": [PY, REPLAY, "replay", str(logs["sumo-humans"]), "--leaders"],
        "floor: OVM's commands + getLeader": [PY, REPLAY, "replay", str(logs["ovm"]), "--leaders"],
    }
    res = section(f"user configuration: SUMO's A10KW motorway, {duration:g} s, whole process", variants, repeats,
                  "plain sumo -c", cleanup=out)
    for key in ("SUMO humans + 10 % ATC", "nothing driven (0 % CAVs)"):
        f = res[key]["cpu"] / res["plain sumo -c --fcd-output"]["cpu"]
        print(f"  {key} against plain with FCD: {f:.2f}x CPU")
    for key, floor in (("SUMO humans + 10 % ATC", "floor: SUMO humans' commands + getLeader"),
                       ("OVM passengers + 10 % ATC", "floor: OVM's commands + getLeader")):
        print(f"  {key} against its floor (the same traffic, no law, nothing kept): "
              f"{res[key]['cpu'] / res[floor]['cpu']:.2f}x CPU")
    print_max_vehicles(logs["sumo-humans"])


def energy(repeats: int, tmp: Path) -> None:
    out = tmp / "energy"
    variants = {
        "plain numpy reference (map only)": [PY, str(ROOT / "benchmarks" / "fig6_numpy_reference.py")],
        "python -m sumo_vring.energy_study --workers 1": [PY, "-m", "sumo_vring.energy_study", "--out", str(out),
                                                         "--workers", "1", "--no-progress"],
        "the same, figures drawn in-process": ["env", "SUMO_VRING_FIGURES=inline", PY, "-m", "sumo_vring.energy_study",
                                               "--out", str(out), "--workers", "1", "--no-progress"],
        "the same, numba's JIT loop": [*JIT, PY, "-m", "sumo_vring.energy_study", "--out", str(out), "--workers", "1",
                                       "--no-progress"],
    }
    section("energy study: Fig. 6 map + savings + CSVs + figures, whole process", variants, repeats,
            "plain numpy reference (map only)", cleanup=out)


#: 10 steps of fig5-atc on the array engine, the compiled step ({0} = True: the loop built ahead of time, or with
#: SUMO_VRING_KERNEL=jit numba imported and the loop loaded from its cache) or the numpy one (False)
LOAD_KERNEL = ("from sumo_vring.engines import kernel; kernel.worth_loading = lambda steps, n: {0}; "
               "from sumo_vring.scenario import load_scenario; from sumo_vring.engines.single import simulate; "
               "simulate(load_scenario('fig5-atc', ['duration=0.1']), 'array') and None; "
               "import sys; sys.exit(0 if (kernel._compiled is not None) == {0} else 1)")
JIT = ["env", "SUMO_VRING_KERNEL=jit"]   # numba's loops, not the ones built ahead of time (kernel_aot)


def cold(repeats: int, tmp: Path) -> None:
    out = tmp / "cold"
    variants = {
        "run_scenario.py fig5-atc": [PY, RUN, "fig5-atc", "--out", str(out)],
        "the same, figure drawn by the worker": ["env", "SUMO_VRING_FIGURES=process", PY, RUN, "fig5-atc", "--out",
                                                 str(out)],
        "the same, figure drawn in-process": ["env", "SUMO_VRING_FIGURES=inline", PY, RUN, "fig5-atc", "--out",
                                              str(out)],
        "run_scenario.py fig5-atc --no-plots": [PY, RUN, "fig5-atc", "--no-plots", "--out", str(out)],
        "the same, numba's JIT loop": [*JIT, PY, RUN, "fig5-atc", "--no-plots", "--out", str(out)],
        "the same, numpy step (no numba)": ["env", "SUMO_VRING_KERNEL=numpy", PY, RUN, "fig5-atc", "--no-plots",
                                            "--out", str(out)],
        "python -c pass (the interpreter alone)": [PY, "-c", "pass"],
        "python: import libsumo": [PY, "-c", "import libsumo"],
        "python: 10 steps of fig5-atc (array engine, compiled)": [PY, "-c", LOAD_KERNEL.format(True)],
        "python: the same, numba's JIT loop": [*JIT, PY, "-c", LOAD_KERNEL.format(True)],
        "python: 10 steps of fig5-atc (array engine, numpy)": [PY, "-c", LOAD_KERNEL.format(False)],
        "python: import matplotlib's Figure": [PY, "-c", "import matplotlib.figure"],
    }
    section("small run: fig5-atc (12 vehicles, 6000 steps), whole process", variants, repeats,
            "run_scenario.py fig5-atc", cleanup=out, parse=_loop_seconds)


def points() -> None:
    from sumo_vring import sweep
    print(f"\npoint set-up: sweep.prepare of fig5-atc over cav.beta x cav.beta_b\n  {load()} at the start")
    grid = ["cav.beta=0:0.999:0.001", "cav.beta_b=0:0.099:0.001"]
    c, t = time.process_time(), time.perf_counter()
    plan = sweep.prepare("fig5-atc", grid)
    cpu, wall = time.process_time() - c, time.perf_counter() - t
    n = len(plan.points)
    raw, base = sweep.read_base("fig5-atc")
    c = time.process_time()
    for p in plan.points[:1000]:
        sweep.build_point(raw, base, p)
    before = (time.process_time() - c) / 1000
    print(f"  {n} points: {wall:.1f} s wall, {cpu:.1f} s CPU = {cpu / n * 1e3:.3f} ms CPU per point "
          f"(every point validated from scratch: {before * 1e3:.2f} ms per point)\n  {load()} at the end")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--only", default="closed,open,user,energy,cold,points")
    p.add_argument("--open-duration", type=float, default=300.0, help="seconds of the open runs")
    p.add_argument("--user-duration", type=float, default=600.0, help="seconds of the A10KW runs")
    args = p.parse_args()
    only = set(args.only.split(","))
    # the project's bytecode cached, as in any installed copy: under PYTHONDONTWRITEBYTECODE every child would
    # compile ~100 modules again (~0.1 s each time)
    compileall.compile_dir(str(ROOT / "sumo_vring"), quiet=1)
    compileall.compile_dir(str(ROOT / "controllers"), quiet=1)
    print(load(), flush=True)
    with tempfile.TemporaryDirectory(prefix="bench-e2e-") as tmp:
        tmp = Path(tmp)
        if "cold" in only:
            cold(args.repeats, tmp)
        if "closed" in only:
            closed(args.repeats, tmp)
        if "energy" in only:
            energy(args.repeats, tmp)
        if "open" in only:
            open_mode(args.repeats, tmp, args.open_duration)
        if "user" in only:
            user_config(args.repeats, tmp, args.user_duration)
        if "points" in only:
            points()
    print("\n" + load())


if __name__ == "__main__":
    main()
