"""Open scenarios: the model and its validation (everything is checked before SUMO starts).

An open scenario names a SUMO configuration (``[sumo] config``, or ``net`` + ``routes``) and the vehicles
whose longitudinal control we take over (``[[types]]``, by vType id or by vehicle ids). Each type has one law
from :mod:`controllers.registry` (or ``law = "sumo"``: SUMO's own car following), its saturation limits, an
optional dynamic connected vehicle(s) behind (``connected = { behind = N | [N1, N2, ..], range = R }``),
``safety``,
``lane_change``, the delay-line ``history`` of a departing vehicle and ``speed_limit``. A ``vtype`` may be a
vTypeDistribution (its members driven). ``[roles]`` instead assigns the CAV role at insertion by a seeded
penetration rate (one, or per vType), with the CAV vType derived from the human's when the files declare none.
Step and duration default to the configuration's (:func:`_time_window`); ``changes`` lists what the scenario
changes. The SUMO files are read and checked by :mod:`sumo_vring.scenario.sumo_files`. Every error is one line
(:class:`ScenarioError`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any, Iterable, Mapping

from controllers import registry
from controllers.validate import LIMITS, check_limit, check_range
from sumo_vring.model.dynamics import split_delay
from sumo_vring.model.energy import EnergyModel
from sumo_vring.core.errors import ScenarioError
from sumo_vring.core.outputs import check_identifier
from sumo_vring.scenario.load import parse_value
from sumo_vring.scenario.parts import Body, LeadProfile
from sumo_vring.scenario.reader import read_scenario
from sumo_vring.scenario.sumo_files import SUMO_DEFAULT_STEP, SumoFiles, read_files
from sumo_vring.scenario.tables import (SHAPE_KEYS, build_law, check_shape_keys, checked_number, checked_step,
                                       checked_string, make_checked, reject_unknown, sub_table)

#: the pick rules of ``connected.pick``: how a CAV's connected vehicle behind is chosen
#: (:mod:`sumo_vring.open.partners`)
PICKS = ("lane", "edge", "distance", "cav", "cav-ahead")

TOP_KEYS = ("name", "description", "duration", "step", "sumo", "types", "roles", "lead", "energy", "record")
TYPE_KEYS = ("vtype", "ids", "role", "law", "connected", "safety", "lane_change", "history", "a_min", "a_max",
             "speed_limit", "headway_transition")
CONNECTED_KEYS = ("behind", "range", "ids", "pick", "follow", "at_least")
ROLES_KEYS = ("seed", "cav")
OPEN_ROLES = ("lead", "HV", "CHV", "AV", "CAV")
SAFETY = ("none", "sumo")
LANE_CHANGE = ("sumo", "off")
HISTORY = ("zero", "hold")
#: a driven vehicle's v_max: "lane": the smaller of its law's, its lane's speed limit and its vType's maxSpeed
#: (default); "law": its law's alone
SPEED_LIMIT = ("lane", "law")
#: ``record``: every vehicle in the network (default), or only the driven ones
RECORD = ("all", "driven")
#: law name meaning "leave SUMO's own car following"
SUMO_LAW = "sumo"

#: bounds of the open-mode parameters: entries of the one bound table (docs/limits.md)
BEHIND_MAX = int(LIMITS["connected.behind"].hi)    #: connected.behind: the N-th vehicle behind, 1..BEHIND_MAX
RANGE_MAX = LIMITS["connected.range"].hi           #: connected.range [m]
SEED_MAX = int(LIMITS["roles.seed"].hi)            #: roles.seed
DURATION_MAX = LIMITS["open.duration"].hi          #: one simulated day [s]
#: how far ahead a driven vehicle looks for its leader [m]; nothing within it: free road (h = LOOKAHEAD)
LOOKAHEAD = 1000.0


@dataclass(frozen=True)
class Connected:
    """The connected vehicle(s) behind a CAV: the ``behind``-th vehicle behind on its lane (dynamic), or fixed
    ``ids``; received while within ``range`` m (rear to rear along the road)."""

    behind: int | tuple[int, ...] = 0   #: N (one vehicle), or the positions [5, 10] in the order of the gains
    ids: tuple[str, ...] = ()
    range: float = float("inf")
    #: how it is chosen: lane | edge | distance | cav | cav-ahead (open/partners.py), or one per position
    pick: str | tuple[str, ...] = "edge"
    follow: bool = True        #: keep a chosen vehicle by id while it is behind within range
    at_least: float = 0.0      #: pick = "distance": the nearest at least this far behind, rear to rear [m]

    @cached_property   # (asked per CAV and step by the open loop: computed once per instance)
    def positions(self) -> tuple[int, ...]:
        """The positions behind (1 = the follower) of the connected vehicles, in the order of the gains."""
        return self.behind if isinstance(self.behind, tuple) else ((self.behind,) if self.behind else ())

    @cached_property
    def picks(self) -> tuple[str, ...]:
        """The pick rule of each position, in the order of the gains."""
        return self.pick if isinstance(self.pick, tuple) else (self.pick,) * len(self.positions)

    @property
    def count(self) -> int:
        """How many connected vehicles (dynamic or fixed)."""
        return len(self.positions) if self.behind else len(self.ids)


@dataclass(frozen=True)
class OpenType:
    """One ``[[types]]`` entry: which vehicles, with which role and law."""

    vtype: str                 #: SUMO vType id ("" with ``ids``)
    ids: tuple[str, ...]       #: explicit vehicle ids (instead of, or besides, the vType)
    role: str
    law_name: str              #: registered law, or "sumo"
    law: Any                   #: the law object (None for "sumo" and the prescribed lead)
    body: Body                 #: saturation limits a_min, a_max (the length is SUMO's vType's)
    connected: Connected
    safety: str = "none"
    lane_change: str = "sumo"
    history: str = "zero"
    speed_limit: str = "lane"
    #: the concrete SUMO vTypes this entry stands for (a vTypeDistribution's members, or ``vtype`` itself)
    members: tuple[str, ...] = ()
    headway_transition: float = 0.0   #: [s]; 0: off (sumo_vring/open/cut_in.py)

    @property
    def driven(self) -> bool:
        return self.law_name != SUMO_LAW

    @property
    def label(self) -> str:
        return self.vtype or ",".join(self.ids)


@dataclass(frozen=True)
class Roles:
    """``[roles]``: at insertion, a vehicle of an HV type becomes a CAV with probability ``cav`` (one rate for
    every HV type) or ``per_vtype[its vType]`` (``cav = { passenger = 0.1 }``: other vTypes stay human)."""

    seed: int = 0
    cav: float = 0.0
    per_vtype: Mapping[str, float] = field(default_factory=dict)

    def rate(self, vtype: str, entry_vtype: str) -> float:
        """The conversion probability of a vehicle of SUMO vType ``vtype`` listed by the [[types]] entry of
        ``entry_vtype`` (a member's own rate wins over its distribution's)."""
        if not self.per_vtype:
            return self.cav
        return self.per_vtype.get(vtype, self.per_vtype.get(entry_vtype, 0.0))


@dataclass(frozen=True)
class OpenScenario:
    name: str
    description: str
    duration: float
    step: float
    sumo: SumoFiles
    types: tuple[OpenType, ...]
    roles: Roles | None
    lead: LeadProfile
    energy: EnergyModel
    source: dict = field(default_factory=dict, compare=False)
    begin: float = 0.0          #: SUMO's start time (the configuration's <begin>) [s]
    record: str = "all"
    #: what this scenario changes in the user's SUMO configuration, one phrase each (said in the run's first
    #: line and in summary.json's settings.changed)
    changes: tuple[str, ...] = ()
    #: the CAV vTypes derived from human vTypes (human vType -> derived id) when the CAV entry's vtype is not
    #: declared in the SUMO files
    derived_cav: Mapping[str, str] = field(default_factory=dict)

    @property
    def n_steps(self) -> int:
        return int(round(self.duration / self.step))

    def cav_type(self) -> OpenType | None:
        return next((t for t in self.types if t.role == "CAV"), None)


# ----------------------------------------------------------------------------------------------------------
def apply_override(raw: dict[str, Any], item: str) -> None:
    """``--set KEY=VALUE`` for open scenarios: a top-level key, ``sumo.<k>``, ``roles.<k>``
    (``roles.cav.<vtype>``: one vType's penetration), ``lead.<k>``,
    ``energy.<k>``, or ``<vtype>.<k>`` (a key of the [[types]] entry of that vType)."""
    if "=" not in item:
        raise ScenarioError(f"--set {item!r}: must be KEY=VALUE")
    key, text = (part.strip() for part in item.split("=", 1))
    value = parse_value(text)
    parts = key.split(".")
    if len(parts) == 1 and parts[0] in ("name", "description", "duration", "step", "record"):
        raw[parts[0]] = value
        return
    if len(parts) == 2 and parts[0] in ("sumo", "roles", "lead", "energy"):
        table = raw.setdefault(parts[0], {})
        if not isinstance(table, dict):
            raise ScenarioError(f"--set {key}: {parts[0]} is not a table")
        table[parts[1]] = value
        return
    if len(parts) == 3 and parts[:2] == ["roles", "cav"]:   # roles.cav.<vtype>: one vType's penetration
        table = raw.setdefault("roles", {})
        if not isinstance(table, dict):
            raise ScenarioError(f"--set {key}: roles is not a table")
        rates = table.get("cav")
        if not isinstance(rates, dict):
            rates = table["cav"] = {}
        rates[parts[2]] = value
        return
    entries = [t for t in raw.get("types", []) if isinstance(t, dict) and t.get("vtype") == parts[0]]
    if len(parts) >= 2 and entries:
        target = entries[0]
        for p in parts[1:-1]:
            target = target.setdefault(p, {})
            if not isinstance(target, dict):
                raise ScenarioError(f"--set {key}: {p} is not a table")
        target[parts[-1]] = value
        return
    vtypes = [t.get("vtype") for t in raw.get("types", []) if isinstance(t, dict)]
    raise ScenarioError(f"--set {key}: unknown key: use duration, step, record, sumo.<key>, roles.<key>, lead.<key>, "
                        f"energy.<key> or <vtype>.<key> with a vtype of [[types]] ({', '.join(map(str, vtypes))})")


def load_open(name_or_path: str | Path, overrides: Iterable[str] = ()) -> OpenScenario:
    """Load, override and validate an open scenario."""
    raw, base, kind = read_scenario(name_or_path, want="open")
    if kind != "open":
        raise ScenarioError(f"scenario {str(name_or_path)!r}: not an open scenario (no [sumo] table)")
    return open_from_raw(raw, base, overrides)


def open_from_raw(raw: dict[str, Any], base: Path | None, overrides: Iterable[str] = ()) -> OpenScenario:
    """Override and validate an open scenario already read by :func:`read_scenario` (``raw`` is changed)."""
    for item in overrides:
        apply_override(raw, item)
    return from_dict(raw, base_dir=base)


# ----------------------------------------------------------------------------------------------------------
def _connected(where: str, value: Any) -> Connected:
    if isinstance(value, list):
        value = {"ids": value}
    if not isinstance(value, dict):
        raise ScenarioError(f"{where}.connected = {value!r}: must be a table {{ behind = N, range = R }} "
                            f"or a list of vehicle ids")
    reject_unknown(f"{where}.connected", value, CONNECTED_KEYS)
    behind = value.get("behind", 0)
    ids = value.get("ids", [])
    if "behind" in value:
        items = behind if isinstance(behind, list) else [behind]
        if not items or any(isinstance(b, bool) or not isinstance(b, int) or not 1 <= b <= BEHIND_MAX
                            for b in items):
            raise ScenarioError(f"{where}.connected.behind = {behind!r}: must be an integer in [1, {BEHIND_MAX}] "
                                f"or a non-empty list of them (one per gain on vehicles behind)")
        if isinstance(behind, list):
            behind = tuple(behind)
        if ids:
            raise ScenarioError(f"{where}.connected: give behind or ids, not both")
    if not isinstance(ids, list) or not all(isinstance(i, str) for i in ids):
        raise ScenarioError(f"{where}.connected.ids = {ids!r}: must be a list of vehicle ids")
    rng = value.get("range", float("inf"))   # unbounded unless given: a range given is a number of metres
    if "range" in value:
        try:
            check_range(f"{where}.connected", "range", rng, 0.0, RANGE_MAX, lo_open=True, unit="m")
        except ValueError as exc:
            raise ScenarioError(f"{exc} (leave range out for no limit)") from None
    pick, follow, at_least = _pick(where, value, behind)
    c = Connected(behind=behind, ids=tuple(ids), range=float(rng), pick=pick, follow=follow, at_least=at_least)
    if len(set(zip(c.picks, c.positions))) != len(c.positions):
        raise ScenarioError(f"{where}.connected.behind = {value.get('behind')!r}: names a position twice"
                            f"{' with the same pick' if isinstance(pick, tuple) else ''}")
    return c


def _pick(where: str, value: dict[str, Any], behind: Any) -> tuple[str, bool, float]:
    """``connected.pick``, ``follow``, ``at_least`` (with ``behind`` only; see sumo_vring/open/partners.py)."""
    given = [k for k in ("pick", "follow", "at_least") if k in value]
    if given and not behind:
        raise ScenarioError(f"{where}.connected.{given[0]}: only with behind = N (fixed ids are not chosen)")
    pick = value.get("pick", Connected.pick)
    if isinstance(pick, list):     # one rule per term, in the order of behind's positions (the gains)
        n = len(behind) if isinstance(behind, (list, tuple)) else 1
        if len(pick) != n or not all(isinstance(p, str) and p in PICKS for p in pick):
            raise ScenarioError(f"{where}.connected.pick = {pick!r}: a list needs one of {', '.join(PICKS)} per "
                                f"position of behind ({n})")
        pick = tuple(pick)
    elif pick not in PICKS:
        raise ScenarioError(f"{where}.connected.pick = {pick!r}: must be one of {', '.join(PICKS)}")
    follow = value.get("follow", Connected.follow)
    if not isinstance(follow, bool):
        raise ScenarioError(f"{where}.connected.follow = {follow!r}: must be true or false")
    at_least = value.get("at_least", 0.0)
    if "at_least" in value and "distance" not in (pick if isinstance(pick, tuple) else (pick,)):
        raise ScenarioError(f"{where}.connected.at_least: only with pick = \"distance\"")
    try:
        b = LIMITS["connected.at_least"]
        check_range(f"{where}.connected", "at_least", at_least, b.lo, b.hi, unit=b.unit)
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    return pick, follow, float(at_least)


def _choice(where: str, value: Any, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise ScenarioError(f"{where} = {value!r}: must be one of {', '.join(allowed)}")
    return value


def _in_demand(files: SumoFiles, vid: str) -> bool:
    """Whether the route files' demand has a vehicle ``vid`` (a vehicle or trip id, or a flow's ``<id>.<n>``)."""
    return vid in files.vehicle_ids or any(vid.startswith(f + ".") for f in files.flow_ids)


def _type(i: int, entry: Any, files: SumoFiles, step: float, drawn_cav: bool = False) -> OpenType:
    """One [[types]] entry; ``drawn_cav``: the scenario has [roles], so a CAV entry's vType is the one drawn
    vehicles get (derived from each converted human's vType when the SUMO files do not declare it)."""
    if not isinstance(entry, dict):
        raise ScenarioError(f"types[{i}]: must be a table")
    entry = dict(entry)
    reject_unknown(f"types[{i}]", entry, TYPE_KEYS + tuple(_law_keys()))
    vtype, ids = entry.pop("vtype", ""), entry.pop("ids", [])
    where = f"types[{vtype or i}]"
    if not isinstance(vtype, str) or not isinstance(ids, list) or not all(isinstance(x, str) for x in ids):
        raise ScenarioError(f"{where}: vtype must be a vType id and ids a list of vehicle ids")
    if not vtype and not ids:
        raise ScenarioError(f"{where}: needs vtype (a SUMO vType id) or ids (vehicle ids)")
    role_given = entry.get("role")
    derived = drawn_cav and role_given == "CAV" and vtype and vtype not in files.vtypes
    if vtype and vtype not in files.vtypes and not derived:
        known = ", ".join(sorted(files.declared)) or "none"
        raise ScenarioError(f"{where}.vtype = {vtype!r}: no such vType in the SUMO configuration (known: {known})")
    members = () if not vtype or derived else files.members(vtype)
    if vtype and not derived and not (drawn_cav and role_given == "CAV") and \
            not set(members) & files.demand_vtypes:
        can = ", ".join(sorted(files.demand_vtypes)) or "none"
        raise ScenarioError(f"{where}.vtype = {vtype!r}: no vehicle of the demand can have this vType (the "
                            f"route files' vehicles, trips and flows have: {can})")
    for vid in ids:
        if not _in_demand(files, vid):
            raise ScenarioError(f"{where}.ids: no vehicle {vid!r} in the SUMO route files")
    if len(set(ids)) != len(ids):
        raise ScenarioError(f"{where}.ids: vehicle {next(x for x in ids if ids.count(x) > 1)!r} is listed twice")
    role = entry.pop("role", None)
    if role not in OPEN_ROLES:
        raise ScenarioError(f"{where}.role = {role!r}: must be one of {', '.join(OPEN_ROLES)}")
    connected = _connected(where, entry.pop("connected")) if "connected" in entry else Connected()
    for vid in connected.ids:
        if not _in_demand(files, vid):
            raise ScenarioError(f"{where}.connected: no vehicle {vid!r} in the SUMO route files")
    safety = _choice(f"{where}.safety", entry.pop("safety", "none"), SAFETY)
    lane_change = _choice(f"{where}.lane_change", entry.pop("lane_change", "sumo"), LANE_CHANGE)
    history = _choice(f"{where}.history", entry.pop("history", "zero"), HISTORY)
    speed_limit = _choice(f"{where}.speed_limit", entry.pop("speed_limit", "lane"), SPEED_LIMIT)
    transition = entry.pop("headway_transition", 0.0)
    b = LIMITS["open.headway_transition"]
    try:
        check_range(where, "headway_transition", transition, b.lo, b.hi, unit=b.unit)
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    body = make_checked(Body, where, {k: entry.pop(k) for k in ("a_min", "a_max") if k in entry})
    law_name = entry.get("law", SUMO_LAW if role == "lead" else registry.default_for(role))
    law = None
    if role == "lead":
        if entry.get("law", "prescribed") != "prescribed" or len(entry) > ("law" in entry):
            raise ScenarioError(f"{where}: a lead follows the [lead] profile: it takes no law or law parameters")
        law_name = "prescribed"
    elif law_name == SUMO_LAW:
        if len(entry) > 1:
            raise ScenarioError(f"{where}: law = 'sumo' leaves SUMO's car following: no law parameters "
                                f"({', '.join(k for k in entry if k != 'law')})")
    else:
        shape_keys = {k: f"{where}.{k}" for k in SHAPE_KEYS if k in entry}
        law = build_law(where, role, entry)   # gamma (acc, ccc, atc) in [0, 1] s: see sumo_vring.open.loop
        check_shape_keys(where, law, shape_keys)
        d, _ = _delay_steps(where, law.delay, step)
        if law.n_connected:
            if not (connected.behind or connected.ids):
                raise ScenarioError(f"{where}.connected: law {law_name!r} reads a vehicle behind: set "
                                    f"connected = {{ behind = N, range = R }} or a list of ids")
            n_conn = connected.count
            if n_conn != law.n_connected:
                raise ScenarioError(f"{where}.connected: law {law_name!r} has {law.n_connected} gain(s) on "
                                    f"vehicles behind but {n_conn} connected vehicle(s)")
    if law is None and (connected.behind or connected.ids):
        raise ScenarioError(f"{where}.connected: law {law_name!r} reads no vehicle behind")
    if law is None and transition:
        raise ScenarioError(f"{where}.headway_transition: law {law_name!r} reads no headway of ours")
    if law is not None and not law.n_connected and (connected.behind or connected.ids):
        raise ScenarioError(f"{where}.connected: law {law_name!r} reads no vehicle behind")
    return OpenType(vtype=vtype, ids=tuple(ids), role=role, law_name=law_name, law=law, body=body,
                    connected=connected, safety=safety, lane_change=lane_change, history=history,
                    speed_limit=speed_limit, members=tuple(members) if vtype else (),
                    headway_transition=float(transition))


def _delay_steps(where: str, delay: float, step: float):
    try:
        return split_delay(delay, step)
    except ValueError as exc:
        raise ScenarioError(f"{where}: {exc}") from None


_LAW_KEYS: tuple[str, ...] | None = None


def _law_keys() -> tuple[str, ...]:
    """Every key any law takes (its parameters, its policy's, ``law`` itself); the law checks its own."""
    global _LAW_KEYS
    if _LAW_KEYS is None:
        keys = {"law"}
        for info in registry.laws().values():
            keys |= set(info.parameters) | set(info.policy_keys())
        _LAW_KEYS = tuple(sorted(keys))
    return _LAW_KEYS


def _time_window(raw: Mapping[str, Any], files: SumoFiles) -> tuple[float, float, list[str]]:
    """The run's step and duration: the configuration's own (``<step-length>``, ``<end>`` - ``<begin>``) unless
    the scenario sets others, each such change said in one phrase."""
    changes: list[str] = []
    cfg = Path(files.config).name if files.config else "the SUMO files"
    own_step = files.step_length if files.step_length is not None else SUMO_DEFAULT_STEP
    step = checked_step("scenario.step", raw.get("step", own_step))
    if step != own_step:
        said = (f"{cfg}'s {own_step:g} s" if files.step_length is not None
                else f"SUMO's default {SUMO_DEFAULT_STEP:g} s ({cfg} sets no step-length)")
        changes.append(f"step {step:g} s replaces {said}")
    if "duration" in raw:
        duration = checked_number("scenario.duration", raw["duration"], hi=DURATION_MAX)
        if files.end is None:
            changes.append(f"end {files.begin + duration:g} s (duration {duration:g} s; {cfg} sets no <end>)")
        elif files.begin + duration != files.end:
            changes.append(f"end {files.begin + duration:g} s (duration {duration:g} s) replaces {cfg}'s "
                           f"<end> {files.end:g} s")
    elif files.end is not None:
        if files.end <= files.begin:
            raise ScenarioError(f"sumo.config: {cfg}'s <end> {files.end:g} s is not after its <begin> "
                                f"{files.begin:g} s")
        duration = checked_number("scenario.duration", files.end - files.begin, hi=DURATION_MAX)
    else:
        raise ScenarioError(f"scenario.duration: {cfg} sets no <end>: give duration (s) in the scenario file")
    k = duration / step
    if round(k) < 1:
        raise ScenarioError(f"scenario.duration = {duration:g}: must be at least one step ({step:g} s)")
    if abs(k - round(k)) > 1e-9 * max(1.0, k):
        raise ScenarioError(f"scenario.duration = {duration:g} s: must be a whole number of steps of {step:g} s")
    return step, duration, changes


def _roles(raw: Mapping[str, Any], types: tuple[OpenType, ...], files: SumoFiles) -> Roles | None:
    if "roles" not in raw:
        return None
    table = sub_table(raw, "roles")
    reject_unknown("roles", table, ROLES_KEYS)
    seed = table.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= SEED_MAX:
        raise ScenarioError(f"roles.seed = {seed!r}: must be an integer in [0, {SEED_MAX}]")
    cav = table.get("cav", 0.0)
    if not isinstance(cav, dict):
        try:
            check_limit("roles", "cav", cav)
        except ValueError as exc:
            raise ScenarioError(str(exc)) from None
    cav_types = [t for t in types if t.role == "CAV"]
    if len(cav_types) != 1 or not cav_types[0].vtype:
        raise ScenarioError("roles: needs exactly one [[types]] entry with role = 'CAV' and a vtype "
                            "(the vType drawn CAVs get; python -m sumo_vring.design SCENARIO writes one)")
    humans = [t for t in types if t.role in ("HV", "CHV") and t.vtype]
    if not humans:
        raise ScenarioError("roles: needs a [[types]] entry with role = 'HV' (the vehicles drawn from)")
    per: dict[str, float] = {}
    if isinstance(cav, dict):
        names = {t.vtype for t in humans} | {m for t in humans for m in t.members}
        if not cav:
            raise ScenarioError(f"roles.cav = {{}}: names no vType: give a share in [0, 1] or {{ VTYPE = share }} "
                                f"(allowed vTypes: {', '.join(sorted(names))})")
        for vt, p in cav.items():
            if vt not in names:
                raise ScenarioError(f"roles.cav.{vt}: not the vType of an HV/CHV [[types]] entry or one of its "
                                    f"members (allowed: {', '.join(sorted(names))})")
            try:
                check_limit("roles", "cav", p)
            except ValueError as exc:
                raise ScenarioError(f"roles.cav.{vt}: {exc}") from None
            per[vt] = float(p)
        cav = 0.0
    return Roles(seed=seed, cav=float(cav), per_vtype=per)


def _derived_cav(types: tuple[OpenType, ...], roles: Roles | None, files: SumoFiles) -> dict[str, str]:
    """human vType -> the vType a drawn CAV gets: the CAV entry's vtype when the files declare it, else (one
    converted human vType) that name, or (several) ``<cav vtype>.<human vType>``, derived at run start as a
    copy of the human's vType (see :mod:`sumo_vring.open.loop`)."""
    if roles is None:
        return {}
    cav = next(t for t in types if t.role == "CAV")
    if cav.vtype in files.vtypes:
        return {}
    humans = sorted({m for t in types if t.role in ("HV", "CHV") and t.vtype for m in t.members
                     if roles.rate(m, t.vtype) > 0 or not roles.per_vtype})
    if len(humans) == 1:
        return {humans[0]: cav.vtype}
    return {h: f"{cav.vtype}.{h}" for h in humans}


def from_dict(raw: Mapping[str, Any], *, base_dir: Path | None = None) -> OpenScenario:
    """Validate a raw open scenario (see the module docstring); ScenarioError naming the field."""
    raw = {k: v for k, v in raw.items()}
    source = dict(raw)
    reject_unknown("scenario", raw, TOP_KEYS)
    name = check_identifier("scenario.name", checked_string("scenario.name", raw.get("name", "scenario")),
                            ScenarioError)
    description = checked_string("scenario.description", raw.get("description", ""))
    files = read_files(sub_table(raw, "sumo"), base_dir)   # and sumo_files.check_demand
    step, duration, changes = _time_window(raw, files)
    record = _choice("scenario.record", raw.get("record", "all"), RECORD)
    entries = raw.get("types")
    if not isinstance(entries, list) or not entries:
        raise ScenarioError("types: must list at least one [[types]] entry (the vehicles we drive)")
    types = tuple(_type(i, e, files, step, drawn_cav="roles" in raw) for i, e in enumerate(entries))
    seen: set[str] = set()
    listed: dict[str, str] = {}
    for i, t in enumerate(types):
        if t.vtype and t.vtype in seen:
            raise ScenarioError(f"types[{t.vtype}]: the vType is listed twice")
        seen.add(t.vtype)
        for vid in t.ids:
            where = f"types[{t.vtype or i}]"
            if vid in listed:
                raise ScenarioError(f"{where}.ids: vehicle {vid!r} is also in {listed[vid]}: a vehicle has one "
                                    f"type entry")
            listed[vid] = where
    roles = _roles(raw, types, files)
    derived = _derived_cav(types, roles, files)
    if any(t.role == "lead" for t in types) or "lead" in raw:
        lead = make_checked(LeadProfile, "lead", sub_table(raw, "lead"))
    else:
        lead = LeadProfile()
    energy = make_checked(EnergyModel, "energy", sub_table(raw, "energy"))
    return OpenScenario(name=name, description=description, duration=duration, step=step,
                        sumo=files, types=types, roles=roles, lead=lead, energy=energy, source=source,
                        begin=files.begin, record=record, changes=tuple(changes), derived_cav=derived)
