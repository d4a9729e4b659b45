"""The study's names and bounds: defaults, file names, the space-time grid, and its one-line error."""

from __future__ import annotations

from sumo_vring.core.errors import StudyError


PROG = "sumo_vring.study"
DEFAULT_OUT = "out/study"
DEFAULT_PENETRATIONS = ("0", "0.05", "0.1", "0.2")
DEFAULT_SEEDS = 5
#: --seeds N runs the seeds 1..N, N in [1, SEEDS_MAX]
SEEDS_MAX = 1000
#: at most this many --penetration values
PENETRATIONS_MAX = 101
#: the label of the runs of the user's configuration as written (SUMO drives every vehicle, its own settings)
AS_WRITTEN = "as-written"
#: at most this many settings (combinations of the --grid axes)
GRID_MAX = 1000
#: trips by where they start and end relative to the main road: on it / from elsewhere / to elsewhere
ROUTE_CLASSES = ("through", "onramp", "offramp")
#: the two-sided confidence level of the summary's intervals (Student t over the seeds)
CONFIDENCE = 0.95
#: the space-time grid of the heatmaps: cells of CELL_M metres x CELL_S seconds
CELL_M = 50.0
CELL_S = 10.0
META_NAME, CSV_NAME, SUMMARY_NAME = "study.json", "study.csv", "study_summary.csv"
RUNS = "runs"
TRAVEL_PNG, ENERGY_PNG, TRADEOFF_PNG = "travel_time.png", "energy_per_km.png", "tradeoff.png"
TRIPINFO = "tripinfo.xml"
#: prefix of the temporary SUMO folders the workers make in DIR/runs (removed after each run)
SCRATCH = ".sumo-"
#: the quantities of a row that study_summary.csv averages over the seeds
SUMMARY_METRICS = ("throughput_veh_h", "mean_travel_time_s", "speed_std", "upstream_mean_speed", "energy_per_km",
                   "cav_share", "vehicles", "arrived", "stopped_vehicles", "not_inserted", "depart_delay_s",
                   "connected_live_share",
                   *[f"{q}_{c}_s" for c in ROUTE_CLASSES for q in ("travel_time", "time_loss")],
                   "fuel_g_per_km", "co2_g_per_km")
#: the law parameters a title names (those the law has)
TITLE_PARAMETERS = ("alpha", "beta", "beta_b", "betas", "betas_behind", "gamma", "sigma", "tau")


def cav_parameters(t) -> str:
    """``alpha=0.4 beta=0.5 ... shape=linear h_st=5 h_go=55 behind=10`` of an OpenType (titles)."""
    law = t.law
    parts = [f"{k}={_short(getattr(law, k))}" for k in TITLE_PARAMETERS if hasattr(law, k)]
    pol = getattr(law, "policy", None)
    if pol is not None:
        parts += [f"{pol.shape}", f"h_st={_short(pol.h_st)}", f"h_go={_short(pol.h_go)}"]
    if t.connected.positions:
        parts.append(f"behind={','.join(map(str, t.connected.positions))}")
    return " ".join(parts)


def _short(x) -> str:
    if isinstance(x, tuple):
        return ",".join(_short(v) for v in x)
    return f"{x:.4g}" if isinstance(x, float) else str(x)


# the plan
