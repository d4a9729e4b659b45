"""What a study is: its constants, the (penetration, seed) points and their validation."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence


from sumo_vring.core.errors import ScenarioError
from sumo_vring.sweep.grid import Axis, canonical
from sumo_vring.study.names import (AS_WRITTEN, CELL_M, CELL_S, GRID_MAX, PENETRATIONS_MAX, SEEDS_MAX, StudyError,
                                    cav_parameters)
from sumo_vring.study.road import Road, road_of


@dataclass(frozen=True)
class Point:
    """One run of a study: a CAV share and a seed under one setting of the --grid axes (``setting`` its tag,
    ``g<k>``, or "" without a grid); ``penetration`` None is the user's configuration as written."""

    penetration: float | None
    seed: int
    setting: str = ""

    @property
    def as_written(self) -> bool:
        return self.penetration is None

    @property
    def name(self) -> str:
        """The run folder name: ``[g<k>-]p<penetration>-s<seed>`` (penetration as its shortest repr), or
        ``as-written-s<seed>``."""
        if self.penetration is None:
            return f"{AS_WRITTEN}-s{self.seed}"
        return f"{self.setting + '-' if self.setting else ''}p{canonical(self.penetration)}-s{self.seed}"


@dataclass(frozen=True)
class Plan:
    """A validated study: the scenario, its grid settings, penetrations and seeds, and each point's scenario.

    Points: the configuration as written (one per seed) first, then per setting (grid order) per penetration
    (as given) the seeds. A 0 % point whose setting differs from another only in the CAV type's keys is the same
    run: it is run once, under the first such setting (``baseline_tag``)."""

    scenario: str
    overrides: tuple[str, ...]
    penetrations: tuple[float, ...]
    seeds: int
    road: Road
    warmup: float
    scenarios: Mapping[tuple[str, float], Any]   #: (setting tag, penetration) -> OpenScenario
    vtypes: tuple[str, ...]               #: the vTypes of the scenario's [[types]], as per-type columns
    cav_vtype: str
    axes: tuple[Axis, ...] = ()
    settings: tuple[tuple[str, Mapping[str, Any]], ...] = (("", {}),)
    emissions: bool = False
    base: Any = None                      #: the scenario for the configuration as written (its SUMO files)

    def baseline_tag(self, tag: str) -> str:
        """The tag of the setting whose 0 % run stands for ``tag``'s (the first with the same non-CAV values)."""
        own = {k: v for k, v in dict(self.settings)[tag].items() if not k.startswith(f"{self.cav_vtype}.")}
        for t, values in self.settings:
            if {k: v for k, v in values.items() if not k.startswith(f"{self.cav_vtype}.")} == own:
                return t
        return tag

    @property
    def points(self) -> tuple[Point, ...]:
        out = [Point(None, s) for s in range(1, self.seeds + 1)]
        for tag, _ in self.settings:
            for p in self.penetrations:
                if p == 0.0 and self.baseline_tag(tag) != tag:
                    continue
                out += [Point(p, s, tag) for s in range(1, self.seeds + 1)]
        return tuple(out)

    def groups(self) -> tuple[tuple[str, float | None], ...]:
        """The summary's rows: ("as-written", None), then (tag, penetration) in point order."""
        out: list[tuple[str, float | None]] = [(AS_WRITTEN, None)]
        for pt in self.points:
            if pt.penetration is not None and (pt.setting, pt.penetration) not in out:
                out.append((pt.setting, pt.penetration))
        return tuple(out)

    def group_of(self, point: Point) -> tuple[str, float | None]:
        return (AS_WRITTEN, None) if point.as_written else (point.setting, point.penetration)

    def setting_values(self, tag: str) -> Mapping[str, Any]:
        return {} if tag == AS_WRITTEN else dict(self.settings)[tag]

    @property
    def route_classes(self) -> tuple[str, ...]:
        from sumo_vring.study.names import ROUTE_CLASSES
        return ROUTE_CLASSES

    @property
    def columns(self) -> tuple[str, ...]:
        per = [f"{q}_{vt}" for vt in self.vtypes for q in ("vehicles", "arrived", "mean_travel_time_s",
                                                            "energy_per_km")]
        routes = [f"{q}_{c}{u}" for c in self.route_classes for q, u in (("trips", ""), ("travel_time", "_s"),
                                                                          ("time_loss", "_s"))]
        emissions = ["fuel_g_per_km", "co2_g_per_km"] if self.emissions else []
        return ("setting", *[a.key for a in self.axes], "penetration", "seed", "status", "collisions",
                "teleports", "throughput_veh_h", "mean_travel_time_s", "speed_std", "upstream_mean_speed",
                "energy_per_km", "vehicles", "arrived", "cav_share", "stopped_vehicles", "not_inserted", "depart_delay_s",
                "connected_live_share", *routes, *emissions, *per)

    def scenario_of(self, point: Point):
        """The point's scenario: its setting's and penetration's, with roles.seed = the seed."""
        if point.as_written:
            return self.base
        sc = self.scenarios[(point.setting, point.penetration)]
        return dataclasses.replace(sc, roles=dataclasses.replace(sc.roles, seed=point.seed))

    def cav_label(self, tag: str) -> str:
        """The CAV law and its parameters under setting ``tag`` (for titles): ``atc alpha=0.4 ... behind=10``."""
        if tag == AS_WRITTEN:
            return "configuration as written (SUMO drives every vehicle)"
        sc = self.scenarios[(tag, next(p for p in self.penetrations))]
        cav = sc.cav_type()
        if cav is None or cav.law is None:
            return f"CAV {cav.law_name if cav else 'none'}"
        return f"CAV {cav.law_name} " + cav_parameters(cav)

    def base_cav_label(self) -> str:
        """The CAV law and parameters as the scenario (with --set) has them, and the keys --grid varies."""
        cav = self.base.cav_type() if self.base is not None else None
        text = "no CAV type" if cav is None or cav.law is None else f"CAV {cav.law_name} " + cav_parameters(cav)
        return text + (f"; varied: {', '.join(a.key for a in self.axes)}" if self.axes else "")

    def meta(self) -> dict[str, Any]:
        """What study.json records: a folder holds one study (its points may grow: more seeds, penetrations)."""
        return {"study": "open", "scenario": self.scenario, "overrides": list(self.overrides),
                "road": list(self.road.edges), "warmup": self.warmup, "cell_m": CELL_M, "cell_s": CELL_S,
                "grid": {a.key: [canonical(v) for v in a.values] for a in self.axes}, "emissions": self.emissions,
                "throughput": self.road.throughput_source}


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
    from sumo_vring.scenario.reader import open_preset_names, read_scenario
    try:
        raw, _, kind = read_scenario(name, want="open")
    except ScenarioError as exc:
        raise StudyError(f"scenario: {exc}") from None
    if kind != "open":
        raise StudyError(f"scenario {name!r} is a closed (chain/ring) scenario: the study runs open scenarios "
                         f"(a TOML file with a [sumo] table, or one of {', '.join(open_preset_names())})")
    return raw


#: the keys the study sets per point (--penetration, --seeds): refused in --set and --grid, and so is every key
#: inside them (``roles.cav.<vtype>``, one vType's penetration)
STUDY_KEYS = ("roles.cav", "roles.seed")


def study_key(key: str) -> bool:
    """Whether ``key`` (a --set or --grid key) is, or lies inside, a key the study sets per point."""
    return any(key == k or key.startswith(f"{k}.") for k in STUDY_KEYS)


def check_swept_or_fixed(axes: Sequence[Axis], overrides: Sequence[str]) -> None:
    """A key is swept (--grid) or fixed (--set), not both: the grid's values would replace the --set's (as the
    sweep refuses it); so is a --set inside a swept key (``--set cav.connected.behind`` with ``--grid
    cav.connected``) or around it (``--set cav.connected={...}`` with ``--grid cav.connected.behind``)."""
    fixed = [item.split("=", 1)[0].strip() for item in overrides]
    for a in axes:
        both = next((k for k in fixed if k == a.key or k.startswith(f"{a.key}.") or a.key.startswith(f"{k}.")),
                    None)
        if both is not None:
            raise StudyError(f"--grid {a.key} and --set {both}: the key is both swept and fixed: give one of them")


def parse_grid(specs: Sequence[str], cav_vtype: str) -> tuple[Axis, ...]:
    """``--grid KEY=VALUES`` axes (the sweep's syntax: ``KEY=V1,V2,...`` or ``KEY=START:STOP[:STEP]``); a key is
    one ``--set`` accepts (``cav.h_go``, ``cav.connected.behind``, ``human.alpha``, ``duration`` ...)."""
    from sumo_vring.sweep import parse_axis
    axes = []
    for spec in specs:
        axis = parse_axis(spec, max_points=GRID_MAX)
        if study_key(axis.key):
            raise StudyError(f"--grid {axis.key}: the study sets it per point (--penetration, --seeds)")
        if any(a.key == axis.key for a in axes):
            raise StudyError(f"--grid {axis.key}: given twice")
        axes.append(axis)
    n = math.prod(len(a) for a in axes)
    if n > GRID_MAX:
        raise StudyError(f"--grid: {n} settings, at most {GRID_MAX}")
    return tuple(axes)


def prepare(scenario: str, penetrations: Sequence[str | float], seeds: int, overrides: Sequence[str] = (), *,
            road: Sequence[str] | None = None, warmup: float = 0.0, grid: Sequence[str] = (),
            emissions: bool = False) -> Plan:
    """Validate a study (StudyError / ScenarioError, one line, naming the flag): every point's scenario is
    built, the road (``None``: found, :func:`road.main_road`) and its detectors are read."""
    import itertools
    from sumo_vring.scenario.open import load_open
    from sumo_vring.study.road import main_road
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
        if study_key(key):
            raise StudyError(f"--set {key}: the study sets it per point (--penetration, --seeds)")
    try:
        base = load_open(scenario, [*overrides, "roles.cav=0.0", "roles.seed=1"])
    except ScenarioError as exc:
        raise StudyError(f"scenario {Path(scenario).name}: {exc}") from None
    cav0 = base.cav_type()
    axes = parse_grid(grid, cav0.vtype if cav0 else "")
    check_swept_or_fixed(axes, overrides)
    settings = tuple((f"g{k}" if axes else "", dict(zip([a.key for a in axes], combo)))
                     for k, combo in enumerate(itertools.product(*[a.values for a in axes])))
    scenarios = {}
    for tag, values in settings:
        sets = [f"{k}={_text(v)}" for k, v in values.items()]
        for p in pens:
            try:
                scenarios[(tag, p)] = load_open(scenario, [*overrides, *sets, f"roles.cav={p!r}", "roles.seed=1"])
            except ScenarioError as exc:
                where = f" (--grid {', '.join(sets)})" if sets else ""
                raise StudyError(f"scenario {Path(scenario).name}{where}: {exc}") from None
    sc = scenarios[(settings[0][0], pens[0])]
    if any(a.startswith(("--seed", "--random")) for a in sc.sumo.args):
        raise StudyError("sumo.args: the study sets SUMO's --seed per seed: remove --seed / --random from it")
    if not math.isfinite(warmup) or not 0.0 <= warmup < sc.duration:
        raise StudyError(f"--warmup {warmup:g}: must be in [0, {sc.duration:g}) s (the scenario's duration)")
    cav = sc.cav_type()
    the_road = road_of(sc, road) if road is not None else main_road(sc)
    return Plan(scenario=scenario, overrides=overrides, penetrations=pens, seeds=seeds, road=the_road,
                warmup=float(warmup), scenarios=scenarios,
                vtypes=tuple(t.vtype for t in sc.types if t.vtype), cav_vtype=cav.vtype, axes=axes,
                settings=settings, emissions=bool(emissions), base=base)


def _text(value: Any) -> str:
    """A grid value as --set text (TOML: strings quoted, lists as arrays)."""
    import json
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_text(v) for v in value) + "]"
    return repr(value)
