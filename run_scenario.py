#!/usr/bin/env python3
"""Run sumo-vring scenarios in SUMO: ``python run_scenario.py --help`` (see sumo_vring/cli.py)."""

import sys

from sumo_vring.cli import main

if __name__ == "__main__":
    sys.exit(main())
