"""The study's names and bounds: defaults, file names, the space-time grid, and its one-line error."""

from __future__ import annotations

from sumo_vring.errors import InputError


PROG = "sumo_vring.study"
DEFAULT_OUT = "out/study"
DEFAULT_PENETRATIONS = ("0", "0.05", "0.1", "0.2")
DEFAULT_SEEDS = 5
#: --seeds N runs the seeds 1..N, N in [1, SEEDS_MAX]
SEEDS_MAX = 1000
#: at most this many --penetration values
PENETRATIONS_MAX = 101
#: the main road of the shipped highway (--road): its edges in driving order
DEFAULT_ROAD = ("up", "acc", "down")
#: the space-time grid of the heatmaps: cells of CELL_M metres x CELL_S seconds
CELL_M = 50.0
CELL_S = 10.0
META_NAME, CSV_NAME, SUMMARY_NAME = "study.json", "study.csv", "study_summary.csv"
RUNS = "runs"
TRAVEL_PNG, ENERGY_PNG = "travel_time.png", "energy_per_km.png"
#: prefix of the temporary SUMO folders the workers make in DIR/runs (removed after each run)
SCRATCH = ".sumo-"
#: the quantities of a row that study_summary.csv averages over the seeds
SUMMARY_METRICS = ("throughput_veh_h", "mean_travel_time_s", "speed_std", "upstream_mean_speed", "energy_per_km",
                   "cav_share", "vehicles", "arrived")


class StudyError(InputError):
    """Bad study input (a flag, the scenario, the road, the --out folder's record): one line, exit 2."""


# the plan
