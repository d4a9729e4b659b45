"""Open scenarios: TOML load and validation (everything is checked before SUMO starts).

An open scenario names a SUMO configuration (``[sumo] config``, or ``net`` + ``routes``) and the vehicles
whose longitudinal control we take over (``[[types]]``, by vType id or by vehicle ids). Each type has one law
from :mod:`controllers.registry` (or ``law = "sumo"``: SUMO's own car following), its saturation limits, an
optional dynamic connected vehicle(s) behind (``connected = { behind = N | [N1, N2, ..], range = R }``),
``safety``,
``lane_change`` and the delay-line ``history`` of a departing vehicle. ``[roles]`` instead assigns the CAV
role at insertion by a seeded penetration rate. Every error is one line (:class:`ScenarioError`).
"""

from __future__ import annotations

import tomllib
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Iterable, Mapping

from controllers import registry
from controllers.validate import LIMITS, check_limit, check_range
from sumo_vring.dynamics import split_delay
from sumo_vring.energy import EnergyModel
from sumo_vring.errors import ScenarioError
from sumo_vring.outputs import check_identifier
from sumo_vring.scenario.load import parse_value
from sumo_vring.scenario.parts import Body, LeadProfile
from sumo_vring.scenario.validate import build_law, checked_number, make_checked, reject_unknown, sub_table

TOP_KEYS = ("name", "description", "duration", "step", "sumo", "types", "roles", "lead", "energy")
SUMO_KEYS = ("config", "net", "routes", "additional", "args")
TYPE_KEYS = ("vtype", "ids", "role", "law", "connected", "safety", "lane_change", "history", "a_min", "a_max")
CONNECTED_KEYS = ("behind", "range", "ids")
ROLES_KEYS = ("seed", "cav")
OPEN_ROLES = ("lead", "HV", "CHV", "AV", "CAV")
SAFETY = ("none", "sumo")
LANE_CHANGE = ("sumo", "off")
HISTORY = ("zero", "hold")
#: the open presets live apart from the closed ones (whose loader reads every TOML of sumo_vring/presets)
OPEN_PRESETS = "sumo_vring.open.presets"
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

    @property
    def positions(self) -> tuple[int, ...]:
        """The positions behind (1 = the follower) of the connected vehicles, in the order of the gains."""
        return self.behind if isinstance(self.behind, tuple) else ((self.behind,) if self.behind else ())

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

    @property
    def driven(self) -> bool:
        return self.law_name != SUMO_LAW

    @property
    def label(self) -> str:
        return self.vtype or ",".join(self.ids)


@dataclass(frozen=True)
class Roles:
    """``[roles]``: at insertion, a vehicle of an HV type becomes a CAV with probability ``cav``."""

    seed: int = 0
    cav: float = 0.0


@dataclass(frozen=True)
class SumoFiles:
    """What the SUMO configuration consists of (absolute paths) and what it declares."""

    config: str                  #: the .sumocfg ("" with net + routes)
    net: str
    routes: tuple[str, ...]
    additional: tuple[str, ...]
    args: tuple[str, ...]        #: extra SUMO options from [sumo] args
    vtypes: frozenset[str]
    vehicle_ids: frozenset[str]
    flow_ids: frozenset[str]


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

    @property
    def n_steps(self) -> int:
        return int(round(self.duration / self.step))

    def cav_type(self) -> OpenType | None:
        return next((t for t in self.types if t.role == "CAV"), None)


# ----------------------------------------------------------------------------------------------------------
def is_open(raw: Mapping[str, Any]) -> bool:
    """A scenario with a ``[sumo]`` table is an open scenario."""
    return "sumo" in raw


def _read_text(name_or_path: str | Path) -> tuple[str, Path | None, str]:
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise ScenarioError(f"scenario file {str(path)!r} does not exist")
        try:
            return path.read_text(encoding="utf-8"), path.resolve().parent, path.stem
        except (OSError, UnicodeDecodeError) as exc:
            raise ScenarioError(f"scenario file {str(path)!r}: cannot be read as UTF-8 TOML: {exc}") from None
    item = resources.files(OPEN_PRESETS).joinpath(f"{name_or_path}.toml")
    if not item.is_file():
        raise ScenarioError(f"unknown open scenario {str(name_or_path)!r}: must be a TOML file or one of "
                            f"{', '.join(open_preset_names())}")
    return item.read_text(encoding="utf-8"), Path(str(item)).parent, str(name_or_path)


def open_preset_names() -> list[str]:
    """Names of the shipped open presets."""
    return sorted(p.name[:-5] for p in resources.files(OPEN_PRESETS).iterdir() if p.name.endswith(".toml"))


def read_raw(name_or_path: str | Path) -> tuple[dict[str, Any], Path | None]:
    """The raw dict of a preset or TOML file, and the folder its relative paths resolve against."""
    text, base, stem = _read_text(name_or_path)
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"scenario {str(name_or_path)!r}: invalid TOML: {exc}") from None
    raw.setdefault("name", stem)
    return raw, base


def peek_is_open(name_or_path: str | Path) -> bool:
    """Whether a preset name or file is an open scenario (False when it cannot be read: the closed loader
    then reports the problem)."""
    try:
        return is_open(read_raw(name_or_path)[0])
    except ScenarioError:
        return False


def apply_override(raw: dict[str, Any], item: str) -> None:
    """``--set KEY=VALUE`` for open scenarios: a top-level key, ``sumo.<k>``, ``roles.<k>``, ``lead.<k>``,
    ``energy.<k>``, or ``<vtype>.<k>`` (a key of the [[types]] entry of that vType)."""
    if "=" not in item:
        raise ScenarioError(f"--set {item!r}: must be KEY=VALUE")
    key, text = (part.strip() for part in item.split("=", 1))
    value = parse_value(text)
    parts = key.split(".")
    if len(parts) == 1 and parts[0] in ("name", "description", "duration", "step"):
        raw[parts[0]] = value
        return
    if len(parts) == 2 and parts[0] in ("sumo", "roles", "lead", "energy"):
        table = raw.setdefault(parts[0], {})
        if not isinstance(table, dict):
            raise ScenarioError(f"--set {key}: {parts[0]} is not a table")
        table[parts[1]] = value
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
    raise ScenarioError(f"--set {key}: unknown key: use duration, step, sumo.<key>, roles.<key>, lead.<key>, "
                        f"energy.<key> or <vtype>.<key> with a vtype of [[types]] ({', '.join(map(str, vtypes))})")


def load_open(name_or_path: str | Path, overrides: Iterable[str] = ()) -> OpenScenario:
    """Load, override and validate an open scenario."""
    raw, base = read_raw(name_or_path)
    if not is_open(raw):
        raise ScenarioError(f"scenario {str(name_or_path)!r}: not an open scenario (no [sumo] table)")
    for item in overrides:
        apply_override(raw, item)
    return from_dict(raw, base_dir=base)


# ----------------------------------------------------------------------------------------------------------
def _path(where: str, value: Any, base: Path | None, what: str) -> str:
    if not isinstance(value, str) or not value:
        raise ScenarioError(f"{where} = {value!r}: must be the path of a {what}")
    p = Path(value)
    if not p.is_absolute() and base is not None:
        p = base / p
    if not p.is_file():
        raise ScenarioError(f"{where} = {value!r}: file does not exist ({p})")
    return str(p.resolve())


def _parse_xml(where: str, file: str) -> ET.Element:
    try:
        return ET.parse(file).getroot()
    except (ET.ParseError, OSError) as exc:
        raise ScenarioError(f"{where}: {file!r} is not readable SUMO XML: {exc}") from None


def _files_of(value: str) -> list[str]:
    return [x for x in value.replace(",", " ").split() if x]


def _sumo_files(table: dict[str, Any], base: Path | None) -> SumoFiles:
    reject_unknown("sumo", table, SUMO_KEYS)
    args = table.get("args", [])
    if not isinstance(args, list) or not all(isinstance(a, str) for a in args):
        raise ScenarioError(f"sumo.args = {args!r}: must be a list of SUMO option strings")
    routes: list[str] = []
    additional: list[str] = []
    config, net = "", ""
    if "config" in table:
        if "net" in table or "routes" in table:
            raise ScenarioError("sumo: give either config, or net and routes, not both")
        config = _path("sumo.config", table["config"], base, "SUMO configuration (.sumocfg)")
        root = _parse_xml("sumo.config", config)
        cdir = Path(config).parent
        inp = root.find("input")
        if inp is None:
            raise ScenarioError(f"sumo.config = {table['config']!r}: no <input> section (net-file, route-files)")
        def value(tag: str) -> list[str]:
            el = inp.find(tag)
            return _files_of(el.get("value", "")) if el is not None else []
        nets = value("net-file")
        if len(nets) != 1:
            raise ScenarioError(f"sumo.config = {table['config']!r}: must name exactly one net-file")
        net = _path("sumo.config net-file", nets[0], cdir, "SUMO network")
        routes = [_path("sumo.config route-files", f, cdir, "route file") for f in value("route-files")]
        additional = [_path("sumo.config additional-files", f, cdir, "additional file")
                      for f in value("additional-files")]
    else:
        if "net" not in table or "routes" not in table:
            raise ScenarioError("sumo: needs config (a .sumocfg), or net and routes")
        net = _path("sumo.net", table["net"], base, "SUMO network (.net.xml)")
        rts = table["routes"] if isinstance(table["routes"], list) else [table["routes"]]
        routes = [_path("sumo.routes", r, base, "route file") for r in rts]
    adds = table.get("additional", [])
    adds = adds if isinstance(adds, list) else [adds]
    additional += [_path("sumo.additional", a, base, "additional file") for a in adds]

    net_root = _parse_xml("sumo net", net)
    edges = {e.get("id") for e in net_root.iter("edge") if e.get("function") != "internal"}
    if not edges:
        raise ScenarioError(f"sumo net {net!r}: has no edges")
    vtypes: set[str] = set()
    vehicle_ids: set[str] = set()
    flow_ids: set[str] = set()
    routes_by_id: dict[str, list[str]] = {}
    for file in routes + additional:
        root = _parse_xml("sumo route/additional file", file)
        for el in root.iter():
            tag = el.tag
            if tag == "vType":
                vtypes.add(el.get("id", ""))
            elif tag == "vTypeDistribution":
                vtypes.add(el.get("id", ""))
            elif tag == "route" and el.get("id"):
                routes_by_id[el.get("id")] = el.get("edges", "").split()
            if tag in ("vehicle", "trip"):
                vehicle_ids.add(el.get("id", ""))
            elif tag == "flow":
                flow_ids.add(el.get("id", ""))
            if tag in ("route", "trip", "flow"):
                named = el.get("edges", "").split() + [el.get(k) for k in ("from", "to") if el.get(k)]
                named += el.get("via", "").split()
                missing = [e for e in named if e not in edges]
                if missing:
                    raise ScenarioError(f"sumo: {Path(file).name}: {tag} {el.get('id', '')!r} names edge "
                                        f"{missing[0]!r}, which the network {Path(net).name} does not have")
    return SumoFiles(config=config, net=net, routes=tuple(routes), additional=tuple(additional),
                     args=tuple(args), vtypes=frozenset(vtypes), vehicle_ids=frozenset(vehicle_ids),
                     flow_ids=frozenset(flow_ids))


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
        if len(set(items)) != len(items):
            raise ScenarioError(f"{where}.connected.behind = {behind!r}: names a position twice")
        if isinstance(behind, list):
            behind = tuple(behind)
        if ids:
            raise ScenarioError(f"{where}.connected: give behind or ids, not both")
    if not isinstance(ids, list) or not all(isinstance(i, str) for i in ids):
        raise ScenarioError(f"{where}.connected.ids = {ids!r}: must be a list of vehicle ids")
    rng = value.get("range", float("inf"))
    if rng != float("inf"):
        try:
            check_range(f"{where}.connected", "range", rng, 0.0, RANGE_MAX, lo_open=True, unit="m")
        except ValueError as exc:
            raise ScenarioError(str(exc)) from None
    return Connected(behind=behind, ids=tuple(ids), range=float(rng))


def _choice(where: str, value: Any, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise ScenarioError(f"{where} = {value!r}: must be one of {', '.join(allowed)}")
    return value


def _type(i: int, entry: Any, files: SumoFiles, step: float) -> OpenType:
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
    if vtype and vtype not in files.vtypes:
        known = ", ".join(sorted(files.vtypes)) or "none"
        raise ScenarioError(f"{where}.vtype = {vtype!r}: no such vType in the SUMO configuration (known: {known})")
    for vid in ids:
        if vid not in files.vehicle_ids and not any(vid.startswith(f + ".") for f in files.flow_ids):
            raise ScenarioError(f"{where}.ids: no vehicle {vid!r} in the SUMO route files")
    role = entry.pop("role", None)
    if role not in OPEN_ROLES:
        raise ScenarioError(f"{where}.role = {role!r}: must be one of {', '.join(OPEN_ROLES)}")
    connected = _connected(where, entry.pop("connected")) if "connected" in entry else Connected()
    safety = _choice(f"{where}.safety", entry.pop("safety", "none"), SAFETY)
    lane_change = _choice(f"{where}.lane_change", entry.pop("lane_change", "sumo"), LANE_CHANGE)
    history = _choice(f"{where}.history", entry.pop("history", "zero"), HISTORY)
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
        law = build_law(where, role, entry)   # gamma (acc, ccc, atc) in [0, 1] s: see sumo_vring.open.loop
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
    if law is not None and not law.n_connected and (connected.behind or connected.ids):
        raise ScenarioError(f"{where}.connected: law {law_name!r} reads no vehicle behind")
    return OpenType(vtype=vtype, ids=tuple(ids), role=role, law_name=law_name, law=law, body=body,
                    connected=connected, safety=safety, lane_change=lane_change, history=history)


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


def from_dict(raw: Mapping[str, Any], *, base_dir: Path | None = None) -> OpenScenario:
    """Validate a raw open scenario (see the module docstring); ScenarioError naming the field."""
    raw = {k: v for k, v in raw.items()}
    source = dict(raw)
    reject_unknown("scenario", raw, TOP_KEYS)
    name = check_identifier("scenario.name", str(raw.get("name", "scenario")), ScenarioError)
    duration = checked_number("scenario.duration", raw.get("duration", 60.0))
    if duration > DURATION_MAX:
        raise ScenarioError(f"scenario.duration = {duration!r}: must be in (0, {DURATION_MAX:g}] s in open mode")
    step = checked_number("scenario.step", raw.get("step", 0.1))
    files = _sumo_files(sub_table(raw, "sumo"), base_dir)
    entries = raw.get("types")
    if not isinstance(entries, list) or not entries:
        raise ScenarioError("types: must list at least one [[types]] entry (the vehicles we drive)")
    types = tuple(_type(i, e, files, step) for i, e in enumerate(entries))
    seen: set[str] = set()
    for t in types:
        if t.vtype and t.vtype in seen:
            raise ScenarioError(f"types[{t.vtype}]: the vType is listed twice")
        seen.add(t.vtype)
    roles = None
    if "roles" in raw:
        table = sub_table(raw, "roles")
        reject_unknown("roles", table, ROLES_KEYS)
        seed = table.get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= SEED_MAX:
            raise ScenarioError(f"roles.seed = {seed!r}: must be an integer in [0, {SEED_MAX}]")
        cav = table.get("cav", 0.0)
        try:
            check_limit("roles", "cav", cav)
        except ValueError as exc:
            raise ScenarioError(str(exc)) from None
        cav_types = [t for t in types if t.role == "CAV"]
        if len(cav_types) != 1 or not cav_types[0].vtype:
            raise ScenarioError("roles: needs exactly one [[types]] entry with role = 'CAV' and a vtype "
                                "(the vType drawn CAVs get)")
        if not any(t.role in ("HV", "CHV") and t.vtype for t in types):
            raise ScenarioError("roles: needs a [[types]] entry with role = 'HV' (the vehicles drawn from)")
        roles = Roles(seed=seed, cav=float(cav))
    if any(t.role == "lead" for t in types) or "lead" in raw:
        lead = make_checked(LeadProfile, "lead", sub_table(raw, "lead"))
    else:
        lead = LeadProfile()
    energy = make_checked(EnergyModel, "energy", sub_table(raw, "energy"))
    return OpenScenario(name=name, description=str(raw.get("description", "")), duration=duration, step=step,
                        sumo=files, types=types, roles=roles, lead=lead, energy=energy, source=source)
