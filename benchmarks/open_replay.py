"""The floor under a *driven* open run: the same SUMO traffic with only the calls a driven vehicle needs.

    python benchmarks/open_replay.py record SCENARIO DURATION LOG.npz   # one open run, its commands logged
    python benchmarks/open_replay.py replay LOG.npz [--leaders] [--busy N]   # SUMO replaying them (the floor)
    python benchmarks/open_replay.py split SCENARIO DURATION [--repeats 3]  # SUMO's own step: run and floor

``record`` runs the open loop (:class:`sumo_vring.open.loop.OpenLoop`, nothing recorded) through an API that
passes every call to libsumo and logs, step by step, each command the loop gives SUMO: every ``setSpeed``, and
at a departure ``setType`` / ``setSpeedMode`` / ``setLaneChangeMode`` (and the derived CAV vTypes' ``copy`` /
``setColor`` at the start), with the vehicle count after every step. ``replay`` starts SUMO with the same
command line in-process and, each step, gives it the logged commands, reads every vehicle's speed and
odometer (as the open loop does whatever it records) and, with ``--leaders``, asks ``getLeader`` of every
driven vehicle (a vehicle that got a ``setSpeedMode``, until it arrives): the inputs of a car-following law.
No law is evaluated and nothing is kept. SUMO then drives the very same traffic (``replay`` checks the vehicle
count of every step against the log and fails on the first difference), so its CPU time is what the run
costs before any law or bookkeeping of ours: bench_e2e.py's ``open`` section times it beside the run.
Each replay prints the seconds spent inside ``simulationStep`` (``sumo_step=``); ``--busy N`` makes Python
build and sum a list of N floats between the steps (a few MB of memory touched, as a loop's own work does).

``split`` records the scenario once, then alternates, ``--repeats`` times: the open loop itself (as
``run_scenario.py`` runs it, every row recorded), which prints the seconds inside ``simulationStep``, the
rest of its steps and the CPU seconds of writing its ``trajectories.csv`` afterwards; the replay with
``--leaders``; and the replay with ``--busy 100000``. Printed: the medians, i.e. how much of the run's cost
shows up inside SUMO's own step (the same traffic and commands in each), and what its file costs after it.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from sumo_vring.core.threads import one_blas_thread  # noqa: E402

one_blas_thread()   # as run_scenario.py does before numpy's import: the floor pays no more than the run

import numpy as np  # noqa: E402

LOGGED_VEHICLE = ("setType", "setSpeedMode", "setLaneChangeMode")
LOGGED_VTYPE = ("copy", "setColor")


class _Logged:
    """``target``'s attributes, the ``names`` among them logged as (prefix + name, args) into ``log[-1]``."""

    def __init__(self, target: Any, names: tuple[str, ...], prefix: str, log: list[list]):
        self._target, self._names, self._prefix, self._log = target, names, prefix, log

    def __getattr__(self, name: str) -> Any:
        got = getattr(self._target, name)
        if name not in self._names:
            return got

        def call(*args: Any) -> Any:
            self._log[-1].append([self._prefix + name, list(args)])
            return got(*args)
        return call


class RecordingAPI:
    """libsumo, with the loop's commands to SUMO logged per step (``steps``: one list per simulation step,
    the first for the commands before the first step) and the vehicle count after each step (``counts``)."""

    def __init__(self):
        import libsumo
        self._api = libsumo
        self.steps: list[list] = [[]]
        self.counts: list[int] = []
        self.vehicle = _Logged(libsumo.vehicle, LOGGED_VEHICLE, "vehicle.", self.steps)
        self.vehicletype = _Logged(libsumo.vehicletype, LOGGED_VTYPE, "vehicletype.", self.steps)
        self._libsumo = _Logged(libsumo._libsumo, ("vehicle_setSpeed",), "", self.steps)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._api, name)

    def simulationStep(self, *args: Any) -> Any:
        got = self._api.simulationStep(*args)
        self.counts.append(self._api.vehicle.getIDCount())
        self.steps.append([])
        return got


def record(scenario: str, duration: float, log_path: Path) -> None:
    """Run ``scenario`` for ``duration`` s in the open loop, its commands logged into ``log_path`` (.npz) and the
    run's folder beside it (``LOG.run/``: the input files SUMO's command line names, used again by replay)."""
    from sumo_vring.open.command import sumo_command
    from sumo_vring.open.loop import OpenLoop
    from sumo_vring.scenario.open import load_open
    sc = load_open(scenario, [f"duration={duration}"])
    api = RecordingAPI()
    folder = run_folder(log_path)
    folder.mkdir(parents=True, exist_ok=True)
    cmd = sumo_command(sc, folder)
    res = OpenLoop(sc, api=api, record=False).run(cmd)
    if res.status != "ok":
        raise SystemExit(f"the recorded run ended {res.status}")
    names: dict[str, int] = {}
    start, vid, speed, other = [0], [], [], []
    for k, commands in enumerate(api.steps):
        for name, args in commands:
            if name == "vehicle_setSpeed":
                vid.append(names.setdefault(args[0], len(names)))
                speed.append(args[1])
            else:
                other.append([k, name, args])
        start.append(len(vid))
    head = json.dumps({"cmd": cmd, "names": list(names), "other": other})
    np.savez(log_path, head=np.array(head), counts=np.array(api.counts), start=np.array(start),
             vid=np.array(vid, dtype=np.int64), speed=np.array(speed, dtype=float))


def run_folder(log_path: Path) -> Path:
    return log_path.with_suffix(".run")


def replay(log_path: Path, leaders: bool, busy: int = 0) -> None:
    import time

    import libsumo
    from sumo_vring.scenario.open import LOOKAHEAD   # the open loop's getLeader distance [m]
    with np.load(log_path) as z:
        head, counts, start = json.loads(str(z["head"])), z["counts"].tolist(), z["start"].tolist()
        vid, speed = z["vid"].tolist(), z["speed"].tolist()
    names = head["names"]
    other: dict[int, list] = {}
    for k, name, args in head["other"]:
        other.setdefault(k, []).append((name, args))
    raw = libsumo._libsumo
    get_speed, odometer, ids, leader = raw.vehicle_getSpeed, raw.vehicle_getDistance, raw.vehicle_getIDList, \
        raw.vehicle_getLeader
    set_speed = raw.vehicle_setSpeed
    call = {**{f"vehicle.{n}": getattr(libsumo.vehicle, n) for n in LOGGED_VEHICLE},
            **{f"vehicletype.{n}": getattr(libsumo.vehicletype, n) for n in LOGGED_VTYPE}}
    driven: set[str] = set()
    in_step = 0.0
    libsumo.start(head["cmd"])
    for k in range(len(start) - 1):
        if k:
            now = ids()
            np.fromiter(map(get_speed, now), float, len(now))
            np.fromiter(map(odometer, now), float, len(now))
            if leaders:
                driven.difference_update(libsumo.simulation.getArrivedIDList())
                for x in driven:
                    leader(x, LOOKAHEAD)
        for name, args in other.get(k, ()):
            call[name](*args)
            if name == "vehicle.setSpeedMode":
                driven.add(args[0])
        for i in range(start[k], start[k + 1]):
            set_speed(names[vid[i]], speed[i])
        if k == len(counts):
            break
        if busy:
            sum(list(map(float, range(busy))))
        tick = time.perf_counter()
        libsumo.simulationStep()
        in_step += time.perf_counter() - tick
        if libsumo.vehicle.getIDCount() != counts[k]:
            raise SystemExit(f"step {k + 1}: {libsumo.vehicle.getIDCount()} vehicles, the run had {counts[k]}: "
                             f"not the same traffic")
    libsumo.close()
    print(f"sumo_step={in_step:.3f}")


def run_split(scenario: str, duration: float) -> None:
    """The open loop on ``scenario`` (every row recorded): the seconds inside simulationStep and the rest of its
    steps, printed as ``sumo_step=`` and ``ours=``; then the CPU seconds of writing its trajectories.csv into a
    temporary folder as ``run_scenario.py`` writes it (``export=``), and the rows (``rows=``)."""
    import tempfile
    import time

    import libsumo
    from sumo_vring.open import export
    from sumo_vring.open.command import sumo_command
    from sumo_vring.open.loop import OpenLoop
    from sumo_vring.scenario.open import load_open
    sc = load_open(scenario, [f"duration={duration}"])
    res = OpenLoop(sc, api=libsumo, time_steps=True).run(sumo_command(sc, None))
    if res.status != "ok":
        raise SystemExit(f"the run ended {res.status}")
    sumo = float(res.sumo_step_times.sum())
    with tempfile.TemporaryDirectory() as tmp:
        tick = time.process_time()
        export.write_trajectories(res, Path(tmp) / "trajectories.csv")
        written = time.process_time() - tick
    print(f"sumo_step={sumo:.3f} ours={float(res.step_times.sum()) - sumo:.3f} export={written:.3f} "
          f"rows={res.rows['time'].size}")


def split(scenario: str, duration: float, repeats: int) -> None:
    import statistics
    import subprocess
    import tempfile

    def child(*args: str) -> dict[str, float]:
        out = subprocess.run([sys.executable, __file__, *args], check=True, capture_output=True, text=True).stdout
        return {k: float(v) for k, v in (x.split("=") for x in out.split() if "=" in x)}

    print(f"load average {os.getloadavg()[0]:.2f} at the start; {scenario}, {duration:g} s")
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "commands.npz"
        subprocess.run([sys.executable, __file__, "record", scenario, repr(duration), str(log)], check=True,
                       capture_output=True)
        rows: dict[str, list[dict[str, float]]] = {"run": [], "floor": [], "floor, busy": []}
        for _ in range(repeats):
            rows["run"].append(child("_run", scenario, repr(duration)))
            rows["floor"].append(child("replay", str(log), "--leaders"))
            rows["floor, busy"].append(child("replay", str(log), "--leaders", "--busy", "100000"))
    for name, got in rows.items():
        med = {k: statistics.median(r[k] for r in got) for k in got[0]}
        each = " ".join(f"{r['sumo_step']:.2f}" for r in got)
        rest = f", the rest of its steps {med['ours']:.2f} s" if "ours" in med else ""
        if "export" in med:
            rest += f", then trajectories.csv {med['export']:.2f} s of CPU ({med['rows']:.0f} rows)"
        print(f"  {name:12s} inside simulationStep {med['sumo_step']:.2f} s ({each}){rest}")
    print(f"load average {os.getloadavg()[0]:.2f} at the end")


def main(argv: list[str]) -> None:
    if argv[:1] == ["record"] and len(argv) == 4:
        record(argv[1], float(argv[2]), Path(argv[3]))
    elif argv[:1] == ["replay"] and 2 <= len(argv) <= 5:
        busy = int(argv[argv.index("--busy") + 1]) if "--busy" in argv else 0
        replay(Path(argv[1]), "--leaders" in argv[2:], busy)
    elif argv[:1] == ["_run"] and len(argv) == 3:
        run_split(argv[1], float(argv[2]))
    elif argv[:1] == ["split"] and len(argv) in (3, 5):
        split(argv[1], float(argv[2]), int(argv[4]) if len(argv) == 5 and argv[3] == "--repeats" else 3)
    else:
        raise SystemExit(__doc__.split("\n\n")[1])


if __name__ == "__main__":
    main(sys.argv[1:])
    os._exit(0)   # without the interpreter's tear-down, as run_scenario.py ends
