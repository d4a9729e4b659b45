"""Everything a run needs before its first step, checked once for every engine.

:func:`prepare_run` resolves the road, places the vehicles and checks every condition that would otherwise
only fail inside a run: the recording fits in memory, a straight road holds the chain for the whole run, the
vehicles do not overlap and can be inserted on normal edges (SUMO refuses junction lanes and positions off
the road), a replayed vehicle stays on the road, and a ring's route stays bounded. The SUMO, array and batch
engines all start from it, so they accept and refuse exactly the same scenarios; the command-line tools call
it for every scenario before the first run starts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers.validate import RECORD_CELLS_MAX
from sumo_vring.model.chain import Chain
from sumo_vring.core.errors import ScenarioError
from sumo_vring.engines.roads import Road, check_fits, insertion_shift, locate, resolve_road
from sumo_vring.scenario import Scenario
from sumo_vring.scenario.validate import max_speed

#: the most route entries (edges) the SUMO ring routes of one run may hold
ROUTE_EDGES_MAX = 5_000_000


@dataclass(frozen=True, eq=False)
class PreparedRun:
    """A scenario ready to run: its road, chain, equilibrium speed and initial state (rear bumpers)."""

    scenario: Scenario
    road: Road
    chain: Chain
    v_star: float          #: equilibrium speed [m/s] (a ring's: from its lap)
    s0: np.ndarray         #: initial rear-bumper coordinates [m]
    v0: np.ndarray         #: initial speeds [m/s]
    insert_shift: float    #: rotation of a ring that keeps every front off the junctions [m]

    def ring_laps(self) -> int:
        """Laps of a ring vehicle's SUMO route: enough for the whole run at up to v_max, plus two."""
        if not self.road.ring:
            return 0
        return int(math.ceil(self.scenario.duration * max_speed(self.scenario) / self.road.length)) + 2


def check_memory(sc: Scenario, held_rows: int | None = None) -> None:
    """The recorded trajectories (steps held in memory, default every step, x vehicles) must fit in the
    documented budget."""
    rows = sc.n_steps + 1 if held_rows is None else held_rows
    cells = rows * len(sc.vehicles)
    if cells > RECORD_CELLS_MAX:
        gib = cells * 7 * 8 / 2**30
        raise ScenarioError(f"scenario.duration = {sc.duration:g}: {rows} steps x {len(sc.vehicles)} "
                            f"vehicles = {cells:.3g} recorded values ({gib:.1f} GiB) exceed the limit of "
                            f"{RECORD_CELLS_MAX:.3g}: shorten the run, take a longer step or fewer vehicles")


def one_by_one_reason(sc: Scenario) -> str:
    """Why the vectorised batch engine runs a scenario through the single-run array engine instead ("" if
    it need not): virtual headways and chosen speed sources (per-run index structures) and collisions =
    "report" (per-run collision lists). The single-run loop implements them exactly as the SUMO loop."""
    for veh in sc.vehicles:
        if veh.headway_to is not None:
            return f"vehicles[{veh.id}].headway_to: virtual headways run one by one"
        if veh.speeds_from:
            return f"vehicles[{veh.id}].speeds_from: chosen speed sources run one by one"
    if sc.collisions == "report":
        return "collisions = 'report': runs that list their collisions run one by one"
    return ""


def prepare_run(sc: Scenario, road: Road | None = None, *, held_rows: int | None = None) -> PreparedRun:
    """Resolve, place and check one scenario (see the module docstring); ScenarioError on any problem.

    ``held_rows``: the steps the run will keep in memory (default all; fewer when it streams them to disk,
    :func:`sumo_vring.engines.recorder.held_rows`)."""
    check_memory(sc, held_rows)
    road = road or resolve_road(sc)
    chain = Chain(sc, lap_length=road.length if road.ring else None)
    v_star = chain.ring_speed() if road.ring else sc.v_star
    s0, v0 = chain.initial_state(v_star)   # equilibrium, or the vehicles' initial states and recordings
    if not road.ring:
        check_fits(sc, road)
        _check_replays_stay_on(sc, road, s0, chain)
    shift = insertion_shift(road, s0, chain.lengths)
    for veh, s, length in zip(sc.vehicles, s0, chain.lengths):
        front = s + length + shift
        locate(road, front % road.length if road.ring else front, veh.id)
    prepared = PreparedRun(sc, road, chain, float(v_star), s0, v0, shift)
    edges = prepared.ring_laps() * len(road.geometry.edges) * len(sc.vehicles)
    if edges > ROUTE_EDGES_MAX:
        raise ScenarioError(f"scenario.duration = {sc.duration:g}: the ring routes would need {edges:.3g} edges "
                            f"(limit {ROUTE_EDGES_MAX:.3g}): shorten the run or use a longer ring")
    return prepared


def _check_replays_stay_on(sc: Scenario, road: Road, s0: np.ndarray, chain: Chain) -> None:
    """A replayed vehicle's recorded distance must keep its front on a straight road for the run."""
    for i, veh in enumerate(sc.vehicles):
        if veh.replay is None:
            continue
        steps = min(veh.replay.replayed_steps(sc.step, sc.n_steps), sc.n_steps)
        t = np.arange(steps + 1) * sc.step
        v = veh.replay.speeds_at(t)
        travelled = float(np.sum(0.5 * sc.step * (v[1:] + v[:-1])))
        front = float(s0[i] + chain.lengths[i]) + travelled
        if front > road.length:
            raise ScenarioError(f"vehicles[{veh.id}].replay = {veh.replay.file!r}: the recording drives "
                                f"{travelled:.0f} m and would leave the {road.length:.0f} m road: set a longer "
                                f"network.length or a shorter duration")
