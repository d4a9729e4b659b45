"""One command in two checkouts, alternated: the before and after of a change, measured side by side.

    python benchmarks/ab_trees.py BEFORE AFTER [--repeats 6] [--instructions] -- COMMAND ...

``BEFORE`` and ``AFTER`` are folders holding a checkout each (``git worktree add --detach DIR REV``; run
``python -m sumo_vring.kernel_build`` in each, so that each has its own compiled loops). ``COMMAND`` runs in
each folder in turn, with that folder first on ``PYTHONPATH`` (``run_scenario.py``, ``-m sumo_vring...`` and
``benchmarks/...`` then import that checkout's code), ``--repeats`` times each, alternating; ``{out}`` in the
command is replaced by a fresh temporary folder per run. Printed per checkout: the median wall time, the
median CPU time of the child (user + system), each run's, and the median of what the command printed as
"N steps in X s", where it did; then the ratio of the medians, AFTER / BEFORE. Each run is bench_e2e.py's
``timed`` (CPU time: this process's children's, ``os.times``, so the command's own children, SUMO or a
figure worker, count too; a failing run raises with its stderr). Writes nothing outside its temporary folder.

``--instructions``: also run the command once per checkout under valgrind's callgrind and print the
instructions it executed (the process itself, not its children: SUMO in-process through libsumo counts, a
figure worker or a ``sumo`` child does not). The count does not depend on the machine's load, so a change of a
few per cent shows where wall and CPU times move by +-30 % from run to run (the count is not time: cache
misses are not in it). Under callgrind the command runs with ``SUMO_VRING_KERNEL=numpy`` (the numpy step and CSV
writer: valgrind cannot execute the AVX-512 code the loops compiled for this processor may hold).
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from bench_e2e import _cpu_since, _loop_seconds, load, timed   # benchmarks/ is this script's import path


def run(folder: Path, command: list[str], out: Path) -> tuple[float, float, float | None]:
    """(wall, CPU, the printed loop seconds or None) of one run of ``command`` in ``folder``."""
    argv = [part.replace("{out}", str(out)) for part in command]
    wall, cpu, printed = timed(argv, cwd=folder, checkout=folder)
    return wall, cpu, _loop_seconds(printed)


def instructions(folder: Path, command: list[str], out: Path) -> int:
    """The instructions callgrind counts for one run of ``command`` in ``folder`` (the process itself)."""
    argv = [part.replace("{out}", str(out)) for part in command]
    env = {**os.environ, "PYTHONPATH": str(folder), "SUMO_VRING_KERNEL": "numpy"}
    with tempfile.TemporaryDirectory() as tmp:
        proc = subprocess.run(["valgrind", "--tool=callgrind", f"--callgrind-out-file={tmp}/cg.out", *argv],
                              cwd=folder, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} under callgrind: exit {proc.returncode}: {proc.stderr[-500:]}")
    return int(re.search(r"Collected : (\d+)", proc.stderr).group(1))


def main() -> None:
    argv = sys.argv[1:]
    if "--" not in argv:
        sys.exit("usage: python benchmarks/ab_trees.py BEFORE AFTER [--repeats N] -- COMMAND ...")
    cut = argv.index("--")
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("before", type=Path)
    p.add_argument("after", type=Path)
    p.add_argument("--repeats", type=int, default=6)
    p.add_argument("--instructions", action="store_true", help="also count each checkout's instructions "
                   "(valgrind --tool=callgrind, one run each)")
    args = p.parse_args(argv[:cut])
    if args.instructions and shutil.which("valgrind") is None:
        sys.exit("--instructions: needs valgrind (apt-get install valgrind)")
    command = argv[cut + 1:]
    trees = {"before": args.before.resolve(), "after": args.after.resolve()}
    got: dict[str, list[tuple[float, float, float | None]]] = {k: [] for k in trees}
    _cpu_since()
    print(f"{load()}; {' '.join(command)}")
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.repeats):
            for name, folder in trees.items():
                got[name].append(run(folder, command, Path(tmp) / f"{name}{r}"))
    med = {}
    for name, rows in got.items():
        wall, cpu = [x[0] for x in rows], [x[1] for x in rows]
        loops = [x[2] for x in rows if x[2] is not None]
        med[name] = (statistics.median(wall), statistics.median(cpu))
        loop = f"   loop {statistics.median(loops):.3f} s" if loops else ""
        print(f"  {name:6s} {trees[name]}: wall {med[name][0]:.3f} s  CPU {med[name][1]:.3f} s{loop}   "
              f"(wall {' '.join(f'{x:.2f}' for x in wall)})")
    ratio = [med["after"][i] / med["before"][i] for i in (0, 1)]
    print(f"  after / before: wall {ratio[0]:.2f}x, CPU {ratio[1]:.2f}x; {load()}")
    if args.instructions:
        with tempfile.TemporaryDirectory() as tmp:
            count = {name: instructions(folder, command, Path(tmp) / name) for name, folder in trees.items()}
        for name, n in count.items():
            print(f"  {name:6s} instructions {n / 1e9:.3f} G (callgrind)")
        print(f"  after / before: instructions {count['after'] / count['before']:.3f}x")


if __name__ == "__main__":
    main()
