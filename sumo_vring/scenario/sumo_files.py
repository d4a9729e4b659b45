"""A user's SUMO files, read and checked before SUMO starts (open scenarios, docs/open-world.md).

:func:`read_files` reads the ``[sumo]`` table: the ``.sumocfg`` (its input files, its time window
``<begin>``/``<end>``/``<step-length>``, its ``step-method.ballistic``), the route and additional files (the vTypes
and vTypeDistributions they declare, their routes, vehicles, trips and flows) and checks ``args`` against SUMO's
option list (:mod:`sumo_vring.scenario.sumo_options`), then calls :func:`check_demand`, which checks on the
network's road graph (:mod:`sumo_vring.model.netxml`) what SUMO would otherwise refuse only once running (each a
one-line :class:`ScenarioError` naming the file, the element and the reason): a route whose consecutive edges are
not connected, a trip or flow with no path from ``from`` to ``to``, an undeclared ``type`` or ``route``, a
``departLane`` the edge lacks, a ``departPos`` beyond the edge, a ``departSpeed`` above the vType's ``maxSpeed``.
The run and the study call the same functions (through :func:`sumo_vring.scenario.open.from_dict`). What SUMO still
raises at start or insertion is turned into one line by :func:`sumo_error` (the file and element found from the
element id in SUMO's message).
"""

from __future__ import annotations

import dataclasses
import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

from sumo_vring.core.errors import ScenarioError
from sumo_vring.model import netxml
from sumo_vring.scenario.sumo_options import WRITTEN_STR
from sumo_vring.scenario.tables import reject_unknown

SUMO_KEYS = ("config", "net", "routes", "additional", "args")
#: the vTypes SUMO declares itself (a file may redefine DEFAULT_VEHTYPE, e.g. as a vTypeDistribution)
BUILTIN_VTYPES = ("DEFAULT_VEHTYPE", "DEFAULT_PEDTYPE", "DEFAULT_BIKETYPE", "DEFAULT_CONTAINERTYPE",
                  "DEFAULT_TAXITYPE", "DEFAULT_RAILTYPE")
#: SUMO's step length when a configuration sets none [s]
SUMO_DEFAULT_STEP = 1.0
#: maxSpeed of a vType that declares none (SUMO's passenger class) [m/s]
DEFAULT_MAX_SPEED = 55.55
DEMAND_TAGS = ("vehicle", "trip", "flow")


@dataclass(frozen=True)
class Demand:
    """One vehicle, trip or flow of the route files."""

    file: str
    tag: str
    id: str
    type: str
    attrs: Mapping[str, str]
    edges: tuple[str, ...] = ()      #: its own route's edges (a route attribute or an embedded <route>)


@dataclass(frozen=True)
class SumoFiles:
    """What the SUMO configuration consists of (absolute paths) and what it declares."""

    config: str                  #: the .sumocfg ("" with net + routes)
    net: str
    routes: tuple[str, ...]
    additional: tuple[str, ...]
    args: tuple[str, ...]        #: extra SUMO options from [sumo] args (checked against SUMO's option list)
    vtypes: frozenset[str]       #: every vType and vTypeDistribution id declared (and SUMO's builtins)
    vehicle_ids: frozenset[str]
    flow_ids: frozenset[str]
    begin: float = 0.0           #: the configuration's <begin> [s]
    end: float | None = None     #: its <end> [s] (None: not set)
    step_length: float | None = None   #: its <step-length> [s] (None: not set, SUMO's default 1 s)
    ballistic: bool = False      #: step-method.ballistic of the configuration or args (SUMO's default: Euler)
    #: vTypeDistribution id -> its member vType ids
    distributions: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    #: every concrete vType a vehicle of the demand can have (distributions resolved to their members)
    demand_vtypes: frozenset[str] = frozenset()
    #: vType id -> its attributes as declared (for the derived CAV vType and the speed checks)
    vtype_attrs: Mapping[str, Mapping[str, str]] = field(default_factory=dict)
    demand: tuple[Demand, ...] = field(default=(), compare=False, repr=False)
    routes_by_id: Mapping[str, tuple[str, ...]] = field(default_factory=dict, compare=False, repr=False)
    route_files: Mapping[str, str] = field(default_factory=dict, compare=False, repr=False)   #: route id -> file
    #: the route files that make SUMO write a file (a device output <param>) or <include> another: the run
    #: loads rewritten copies of them (:func:`sumo_vring.open.files.route_copies`)
    routes_writing: frozenset[str] = frozenset()

    @property
    def declared(self) -> frozenset[str]:
        """The vType and distribution ids the files declare (SUMO's builtins only where redefined)."""
        return frozenset(self.vtype_attrs) | frozenset(self.distributions)

    def members(self, name: str) -> tuple[str, ...]:
        """The concrete vTypes a [[types]] name stands for: a distribution's members, or the vType itself."""
        return self.distributions.get(name, (name,))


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
        return netxml.parse(file)   # gzip-compressed or not, as SUMO reads them
    except (ET.ParseError, OSError, EOFError) as exc:
        raise ScenarioError(f"{where}: {file!r} is not readable SUMO XML: {exc}") from None


def _check_includes(file: str, root: ET.Element, chain: tuple[str, ...] = ()) -> None:
    """Every file ``file`` ``<include>``s (resolved beside it, as SUMO does) exists and is XML, and none
    includes itself through the others (SUMO 1.28 crashes on an include cycle); one line naming the include."""
    here = str(Path(file).resolve())
    for inc in root.iter("include"):
        href = inc.get("href")
        if not href:
            continue
        target = Path(file).parent / href
        where = f"sumo: {Path(file).name}: include {href!r}"
        if str(target.resolve()) in chain + (here,):
            raise ScenarioError(f"{where}: an include cycle ({target.name} includes itself)")
        if not target.is_file():
            raise ScenarioError(f"{where}: file does not exist ({target})")
        _check_includes(str(target), _parse_xml(where, str(target)), chain + (here,))


def _files_of(value: str) -> list[str]:
    return [x for x in value.replace(",", " ").split() if x]


def sumo_time(where: str, text: str) -> float:
    """A SUMO time value: seconds, or [[[D:]H:]M:]S (SUMO's clock notation)."""
    try:
        parts = [float(x) for x in text.strip().split(":")]
        if len(parts) > 4 or not all(math.isfinite(x) for x in parts):
            raise ValueError(text)
    except ValueError:
        raise ScenarioError(f"{where} = {text!r}: not a SUMO time (seconds or H:M:S)") from None
    scale = (1.0, 60.0, 3600.0, 86400.0)
    return sum(x * s for x, s in zip(reversed(parts), scale))


def _is_true(text: str) -> bool:
    return text.strip().lower() in ("true", "on", "yes", "1", "t")


def _config_options(root: ET.Element) -> dict[str, str]:
    """Every option a .sumocfg sets: option name -> value (sections flattened)."""
    return {el.tag: el.get("value", "") for section in root for el in section}


def _refuse_not_a_run(cfg: str, options: dict[str, str]) -> None:
    """A configuration option that keeps SUMO from running our simulation, refused: a TraCI server port (SUMO
    would wait for a client forever; libsumo runs it in-process), or an option after which SUMO stops without
    running (``--save-configuration``, ``--help``, ...)."""
    from sumo_vring.scenario.sumo_options import NOT_A_RUN, lookup
    for tag, value in options.items():
        opt = lookup(tag)
        name = opt.name if opt is not None else tag
        if name == "remote-port" and value.strip() not in ("", "0"):
            raise ScenarioError(f"sumo.config: {cfg} sets remote-port = {value!r}, which would make SUMO wait for "
                                f"a TraCI client: remove it (libsumo runs SUMO in-process)")
        if name in NOT_A_RUN and value.strip() and (opt is None or opt.type != "BOOL" or _is_true(value)):
            raise ScenarioError(f"sumo.config: {cfg} sets {name} = {value!r}, which makes SUMO stop without "
                                f"running the simulation: remove it")


def read_files(table: dict[str, Any], base: Path | None) -> SumoFiles:
    """The ``[sumo]`` table's files and what they declare (see the module docstring)."""
    from sumo_vring.scenario.sumo_options import parse_args
    reject_unknown("sumo", table, SUMO_KEYS)
    args = table.get("args", [])
    if not isinstance(args, list) or not all(isinstance(a, str) for a in args):
        raise ScenarioError(f"sumo.args = {args!r}: must be a list of SUMO option strings")
    parsed = {opt.name: value for opt, value in parse_args(tuple(args))}
    routes: list[str] = []
    additional: list[str] = []
    config, net = "", ""
    options: dict[str, str] = {}
    if "config" in table:
        if "net" in table or "routes" in table:
            raise ScenarioError("sumo: give either config, or net and routes, not both")
        config = _path("sumo.config", table["config"], base, "SUMO configuration (.sumocfg)")
        root = _parse_xml("sumo.config", config)
        cdir = Path(config).parent
        if root.find("input") is None:
            raise ScenarioError(f"sumo.config = {table['config']!r}: no <input> section (net-file, route-files)")
        options = _config_options(root)
        nets = _files_of(options.get("net-file", ""))
        if len(nets) != 1:
            raise ScenarioError(f"sumo.config = {table['config']!r}: must name exactly one net-file")
        net = _path("sumo.config net-file", nets[0], cdir, "SUMO network")
        routes = [_path("sumo.config route-files", f, cdir, "route file") for f in _files_of(options.get("route-files", ""))]
        additional = [_path("sumo.config additional-files", f, cdir, "additional file")
                      for f in _files_of(options.get("additional-files", ""))]
        for key in ("output-prefix", "output-suffix"):
            if options.get(key):
                raise ScenarioError(f"sumo.config: {Path(config).name} sets {key} = {options[key]!r}, which would "
                                    f"move every output out of the run folder: remove it")
        _refuse_not_a_run(Path(config).name, options)
    else:
        if "net" not in table or "routes" not in table:
            raise ScenarioError("sumo: needs config (a .sumocfg), or net and routes")
        net = _path("sumo.net", table["net"], base, "SUMO network (.net.xml)")
        rts = table["routes"] if isinstance(table["routes"], list) else [table["routes"]]
        routes = [_path("sumo.routes", r, base, "route file") for r in rts]
    adds = table.get("additional", [])
    adds = adds if isinstance(adds, list) else [adds]
    additional += [_path("sumo.additional", a, base, "additional file") for a in adds]
    where = f"sumo.config ({Path(config).name})" if config else "sumo"
    begin = sumo_time(f"{where} begin", options["begin"]) if options.get("begin") else 0.0
    end = sumo_time(f"{where} end", options["end"]) if options.get("end") else None
    if end is not None and end < 0:   # SUMO's -1: no end
        end = None
    step_length = sumo_time(f"{where} step-length", options["step-length"]) if options.get("step-length") else None
    ballistic = _is_true(options.get("step-method.ballistic", "false"))
    if "step-method.ballistic" in parsed:
        ballistic = parsed["step-method.ballistic"] is None or _is_true(parsed["step-method.ballistic"])
    net_root = _parse_xml("sumo net", net)   # parsed once: the declared edges, then the road graph
    files = _declarations(SumoFiles(config=config, net=net, routes=tuple(routes), additional=tuple(additional),
                                    args=tuple(args), vtypes=frozenset(), vehicle_ids=frozenset(),
                                    flow_ids=frozenset(), begin=begin, end=end, step_length=step_length,
                                    ballistic=ballistic), net_root)
    check_demand(files, net_root)
    return files


def _declarations(files: SumoFiles, net_root: ET.Element) -> SumoFiles:
    """``files`` with what its route and additional files declare; edges named but absent from the network
    (``net_root``: its parsed XML) are refused here (the cheap check, before the road graph is built)."""
    edges = {e.get("id") for e in net_root.iter("edge") if e.get("function", "") == ""}   # normal ones
    if not edges:
        raise ScenarioError(f"sumo net {files.net!r}: has no edges")
    vtypes: set[str] = set(BUILTIN_VTYPES)
    attrs: dict[str, dict[str, str]] = {}
    dists: dict[str, tuple[str, ...]] = {}
    vehicle_ids: set[str] = set()
    flow_ids: set[str] = set()
    routes_by_id: dict[str, tuple[str, ...]] = {}
    route_files: dict[str, str] = {}
    route_dists: dict[str, tuple[str, ...]] = {}
    demand: list[Demand] = []
    routes_writing: set[str] = set()
    for file in files.routes + files.additional:
        root = _parse_xml("sumo route/additional file", file)
        _check_includes(file, root)
        for el in root.iter():
            tag = el.tag
            if (tag == "include" or tag == "param" and el.get("key") in WRITTEN_STR) and file in files.routes:
                routes_writing.add(file)
            if tag == "vType":
                vtypes.add(el.get("id", ""))
                attrs[el.get("id", "")] = dict(el.attrib)
            elif tag == "vTypeDistribution":
                members = tuple(el.get("vTypes", "").split()) + tuple(c.get("id", "") for c in el if c.tag == "vType")
                dists[el.get("id", "")] = members
                vtypes.add(el.get("id", ""))
            elif tag == "routeDistribution" and el.get("id"):
                route_dists[el.get("id")] = tuple(el.get("routes", "").split()) + tuple(
                    c.get("id", "") for c in el if c.tag == "route" and c.get("id"))
            elif tag == "route" and el.get("id"):
                routes_by_id[el.get("id")] = tuple(el.get("edges", "").split())
                route_files[el.get("id")] = file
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
                                        f"{missing[0]!r}, which the network {Path(files.net).name} does not have")
            if tag in DEMAND_TAGS and el.get("id") is not None:
                own = next((c for c in el if c.tag == "route"), None)
                edges_own = tuple(own.get("edges", "").split()) if own is not None else ()
                demand.append(Demand(file=file, tag=tag, id=el.get("id", ""), type=el.get("type", "DEFAULT_VEHTYPE"),
                                     attrs=dict(el.attrib), edges=edges_own))
    for name, members in dists.items():
        for m in members:
            if m not in attrs:
                raise ScenarioError(f"sumo: vTypeDistribution {name!r} names vType {m!r}, which no route or "
                                    f"additional file declares")
    for rd, members in route_dists.items():
        routes_by_id.setdefault(rd, routes_by_id.get(members[0], ()) if members else ())
    reachable: set[str] = set()
    for d in demand:
        reachable.update(dists.get(d.type, (d.type,)))
    return dataclasses.replace(files, vtypes=frozenset(vtypes), vehicle_ids=frozenset(vehicle_ids),
                               flow_ids=frozenset(flow_ids), distributions=dists, demand_vtypes=frozenset(reachable),
                               vtype_attrs=attrs, demand=tuple(demand), routes_by_id=routes_by_id,
                               route_files=route_files, routes_writing=frozenset(routes_writing))


# ----------------------------------------------------------------------------------------------------------
def _refuse(d: Demand, reason: str) -> ScenarioError:
    return ScenarioError(f"sumo: {Path(d.file).name}: {d.tag} {d.id!r}: {reason}")


def _number(text: str | None) -> float | None:
    try:
        x = float(text) if text is not None else None
    except ValueError:
        return None
    return x if x is not None and math.isfinite(x) else None


def check_demand(files: SumoFiles, net_root: ET.Element | None = None) -> None:
    """What SUMO would refuse or silently change once running, refused now (see the module docstring);
    ``net_root``: the network's parsed XML where the caller has it (else the file is read)."""
    try:
        net = netxml.read_net(files.net if net_root is None else net_root, with_internal=False)
    except (ValueError, OSError, EOFError, ET.ParseError) as exc:
        raise ScenarioError(f"sumo net {Path(files.net).name}: not a readable SUMO network: {exc}") from None
    for rid, edges in files.routes_by_id.items():
        where = Path(files.route_files[rid]).name if rid in files.route_files else "routeDistribution"
        _check_connected(net, edges, lambda reason: ScenarioError(f"sumo: {where}: route {rid!r}: {reason}"))
    paths: dict[tuple[str, str], bool] = {}
    for d in files.demand:
        if d.type not in files.vtypes:
            raise _refuse(d, f"type {d.type!r} is declared in no route or additional file (SUMO: \"The vehicle "
                             f"type '{d.type}' for {d.tag} '{d.id}' is not known.\")")
        route = d.attrs.get("route")
        if route is not None and route not in files.routes_by_id:
            raise _refuse(d, f"route {route!r} is defined in no route file")
        edges = d.edges or (files.routes_by_id.get(route, ()) if route else ())
        if d.edges:
            _check_connected(net, d.edges, lambda reason: _refuse(d, reason))
        if not edges and d.attrs.get("from") and d.attrs.get("to"):
            stops = [d.attrs["from"], *d.attrs.get("via", "").split(), d.attrs["to"]]
            for a, b in zip(stops, stops[1:]):
                key = (a, b)
                if key not in paths:
                    paths[key] = net.reachable(a, b)
                if not paths[key]:
                    raise _refuse(d, f"no path from edge {a!r} to edge {b!r} in {Path(files.net).name} (SUMO: "
                                     f"\"has no valid route\")")
            edges = (d.attrs["from"],)
        if edges:
            _check_depart(files, net, edges[0], d)


def _check_connected(net: netxml.Net, edges: tuple[str, ...], error) -> None:
    for a, b in zip(edges, edges[1:]):
        if b not in net.edges[a].outgoing:
            raise error(f"edge {b!r} does not follow edge {a!r}: the network has no connection from {a!r} to "
                        f"{b!r} (SUMO: \"has no valid route\")")


def _check_depart(files: SumoFiles, net: netxml.Net, edge_id: str, d: Demand) -> None:
    lanes = net.edges[edge_id].lanes
    length = net.edge_length(edge_id)
    lane = d.attrs.get("departLane")
    if lane is not None and lane.isdigit() and int(lane) >= len(lanes):
        raise _refuse(d, f"departLane = {lane}: edge {edge_id!r} has {len(lanes)} lane(s) (0 to "
                         f"{len(lanes) - 1})")
    pos = _number(d.attrs.get("departPos"))
    if pos is not None and not -length <= pos <= length:
        raise _refuse(d, f"departPos = {pos:g} m is beyond edge {edge_id!r} ({length:g} m long; "
                         f"SUMO would insert it elsewhere)")
    speed = _number(d.attrs.get("departSpeed"))
    if speed is not None:
        members = files.distributions.get(d.type, (d.type,))
        top = max(_number(files.vtype_attrs.get(m, {}).get("maxSpeed")) or DEFAULT_MAX_SPEED for m in members)
        if speed > top:
            raise _refuse(d, f"departSpeed = {speed:g} m/s is above the vType's maxSpeed {top:g} m/s (SUMO: "
                             f"\"Departure speed ... is too high for the vehicle type\")")


# ----------------------------------------------------------------------------------------------------------
#: exception class names libsumo / traci raise for SUMO's errors
SUMO_EXCEPTIONS = ("TraCIException", "FatalTraCIError")


def is_sumo_error(exc: BaseException) -> bool:
    return type(exc).__name__ in SUMO_EXCEPTIONS


def sumo_error(files: SumoFiles, exc: BaseException, when: str, printed: str = "") -> ScenarioError:
    """SUMO's own error as one line naming the file and element SUMO's message names (by id: a flow's
    vehicles are ``<flow>.<n>``), ``when`` it happened (e.g. "at start"). libsumo's start error says only
    "Process Error": the reason is then the last ``Error:`` line SUMO ``printed``."""
    reason = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    if "'" not in reason:
        errors = [line[len("Error:"):].strip() for line in printed.splitlines() if line.startswith("Error:")]
        if errors:
            reason = errors[-1]
    place = "sumo"
    for quoted in re.findall(r"'([^']+)'", reason):
        for d in files.demand:
            if quoted == d.id or (d.tag == "flow" and quoted.rsplit(".", 1)[0] == d.id):
                place = f"sumo: {Path(d.file).name}: {d.tag} {d.id!r}"
                break
        else:
            continue
        break
    return ScenarioError(f"{place}: SUMO refused it {when}: {reason}")
