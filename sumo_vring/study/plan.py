"""What a study is: its constants, the (penetration, seed) points and their validation."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence


from sumo_vring.errors import ScenarioError
from sumo_vring.sweep import canonical
from sumo_vring.study.names import CELL_M, CELL_S, DEFAULT_ROAD, PENETRATIONS_MAX, SEEDS_MAX, StudyError
from sumo_vring.study.road import Road, road_of


@dataclass(frozen=True)
class Point:
    penetration: float
    seed: int

    @property
    def name(self) -> str:
        """The run folder name, ``p<penetration>-s<seed>`` (penetration as its shortest repr)."""
        return f"p{canonical(self.penetration)}-s{self.seed}"


@dataclass(frozen=True)
class Plan:
    """A validated study: the scenario, its points (penetration slowest) and each penetration's scenario."""

    scenario: str
    overrides: tuple[str, ...]
    penetrations: tuple[float, ...]
    seeds: int
    road: Road
    warmup: float
    scenarios: Mapping[float, Any]        #: penetration -> OpenScenario with roles.cav set
    vtypes: tuple[str, ...]               #: the vTypes of the scenario's [[types]], as per-type columns
    cav_vtype: str

    @property
    def points(self) -> tuple[Point, ...]:
        return tuple(Point(p, s) for p in self.penetrations for s in range(1, self.seeds + 1))

    @property
    def columns(self) -> tuple[str, ...]:
        per = [f"{q}_{vt}" for vt in self.vtypes for q in ("vehicles", "arrived", "mean_travel_time_s",
                                                            "energy_per_km")]
        return ("penetration", "seed", "status", "collisions", "teleports", "throughput_veh_h",
                "mean_travel_time_s", "speed_std", "upstream_mean_speed", "energy_per_km", "vehicles",
                "arrived", "cav_share", *per)

    def scenario_of(self, point: Point):
        """The point's scenario: its penetration's, with roles.seed = the seed."""
        sc = self.scenarios[point.penetration]
        return dataclasses.replace(sc, roles=dataclasses.replace(sc.roles, seed=point.seed))

    def meta(self) -> dict[str, Any]:
        """What study.json records: a folder holds one study (its points may grow: more seeds, penetrations)."""
        return {"study": "open", "scenario": self.scenario, "overrides": list(self.overrides),
                "road": list(self.road.edges), "warmup": self.warmup, "cell_m": CELL_M, "cell_s": CELL_S}


def parse_penetrations(values: Sequence[str]) -> tuple[float, ...]:
    out: list[float] = []
    if len(values) > PENETRATIONS_MAX:
        raise StudyError(f"--penetration: {len(values)} values, at most {PENETRATIONS_MAX}")
    for text in values:
        try:
            p = float(text)
        except ValueError:
            raise StudyError(f"--penetration {text!r}: not a number: must be in [0, 1]") from None
        if not math.isfinite(p) or not 0.0 <= p <= 1.0:
            raise StudyError(f"--penetration {text}: must be a number in [0, 1] (the share of CAVs)")
        if p in out:
            raise StudyError(f"--penetration {text}: given twice")
        out.append(p + 0.0)        # -0.0 -> 0.0
    return tuple(out)


def _read_scenario(name: str):
    """The open scenario's raw table; a closed scenario or an unknown name is a one-line StudyError."""
    from sumo_vring.open.scenario import is_open, open_preset_names, read_raw
    try:
        raw, _ = read_raw(name)
    except ScenarioError as exc:
        try:
            from sumo_vring.scenario import read_raw as closed_raw
            closed_raw(name)
        except ScenarioError:
            raise StudyError(f"scenario: {exc}") from None
        raw = {}
    if not is_open(raw):
        raise StudyError(f"scenario {name!r} is a closed (chain/ring) scenario: the study runs open scenarios "
                         f"(a TOML file with a [sumo] table, or one of {', '.join(open_preset_names())})")
    return raw


def prepare(scenario: str, penetrations: Sequence[str | float], seeds: int, overrides: Sequence[str] = (), *,
            road: Sequence[str] = DEFAULT_ROAD, warmup: float = 0.0) -> Plan:
    """Validate a study (StudyError / ScenarioError, one line, naming the flag): every penetration's scenario
    is built, the road and its detectors are read."""
    from sumo_vring.open.scenario import load_open
    pens = parse_penetrations([str(p) for p in penetrations])
    if not pens:
        raise StudyError("--penetration: give at least one value in [0, 1]")
    if isinstance(seeds, bool) or not isinstance(seeds, int) or not 1 <= seeds <= SEEDS_MAX:
        raise StudyError(f"--seeds {seeds}: must be an integer in [1, {SEEDS_MAX}] (the seeds 1..N)")
    scenario = str(scenario)
    _read_scenario(scenario)
    if Path(scenario).suffix == ".toml" or Path(scenario).exists():
        scenario = str(Path(scenario).resolve())
    overrides = tuple(overrides)
    for item in overrides:
        key = item.split("=", 1)[0].strip()
        if key in ("roles.cav", "roles.seed"):
            raise StudyError(f"--set {key}: the study sets it per point (--penetration, --seeds)")
    scenarios = {}
    for p in pens:
        try:
            scenarios[p] = load_open(scenario, [*overrides, f"roles.cav={p!r}", "roles.seed=1"])
        except ScenarioError as exc:
            raise StudyError(f"scenario {Path(scenario).name}: {exc}") from None
    sc = scenarios[pens[0]]
    if any(a.startswith(("--seed", "--random")) for a in sc.sumo.args):
        raise StudyError("sumo.args: the study sets SUMO's --seed per seed: remove --seed / --random from it")
    if not math.isfinite(warmup) or not 0.0 <= warmup < sc.duration:
        raise StudyError(f"--warmup {warmup:g}: must be in [0, {sc.duration:g}) s (the scenario's duration)")
    cav = sc.cav_type()
    return Plan(scenario=scenario, overrides=overrides, penetrations=pens, seeds=seeds, road=road_of(sc, road),
                warmup=float(warmup), scenarios=scenarios,
                vtypes=tuple(t.vtype for t in sc.types if t.vtype), cav_vtype=cav.vtype)
