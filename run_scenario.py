#!/usr/bin/env python3
"""Run sumo-vring scenarios in SUMO: ``python run_scenario.py --help`` (see sumo_vring/cli.py)."""

ENTRY_POINT = "run_scenario.py"   # read by sumo_vring.core.interrupts: Ctrl-C from its import on is one line, exit 130
import sumo_vring.core.interrupts  # noqa: E402,F401  (first, before the heavy imports below)
from sumo_vring.core.threads import one_blas_thread  # noqa: E402

one_blas_thread()   # before numpy's first import
from sumo_vring.cli import main  # noqa: E402
from sumo_vring.core.interrupts import exit_now  # noqa: E402

if __name__ == "__main__":
    exit_now(main())   # the exit handlers run; the interpreter's tear-down of numba, libsumo ... is skipped
