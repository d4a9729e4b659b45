"""Scenarios: frozen dataclasses, TOML loading with validation, ``--set`` overrides and the shipped presets.

A scenario file (TOML) lists the vehicles from the lead backwards::

    name = "fig5-atc"
    duration = 60.0        # s
    step = 0.01            # s
    v_star = 20.0          # equilibrium speed, m/s
    n_behind = 10          # optional: resize the chain between the CAV and its connected vehicle

    [network]
    kind = "straight"      # or "ring"
    length = 6000.0        # straight: road length, m;  ring: circumference = number | "auto"

    [lead]                 # prescribed acceleration of the lead vehicle (no delay, no saturation)
    accel = [[0.0, -1.0], [10.0, 0.5], [30.0, 0.0]]   # [t_start s, a m/s^2] pieces
    sine_amplitude = 0.0   # optional speed sinusoid on top, m/s
    sine_omega = 0.0       # its angular frequency, rad/s

    [human]                # defaults for every HV/CHV entry
    law = "ovm"
    tau = 0.8

    [automated]            # defaults for every AV/CAV entry
    law = "acc"

    [[vehicles]]
    id = "lead"
    role = "lead"
    [[vehicles]]
    id = "cav"
    role = "CAV"
    law = "atc"
    connected = ["chv"]
    [[vehicles]]
    id = "hv"              # with ``count`` the ids are hv1, hv2, ...
    role = "HV"
    count = 9
    [[vehicles]]
    id = "chv"
    role = "CHV"

Each vehicle entry takes its law's parameters (e.g. alpha, beta, beta_b, sigma or tau), the range-policy
parameters (h_st, h_go, v_max, shape) and the vehicle parameters (length, a_min, a_max). Unknown keys,
values out of range and inconsistent references are :class:`ScenarioError` with a one-line message.
"""

from __future__ import annotations

import copy
import dataclasses
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Iterable, Literal, Mapping

import numpy as np

from controllers import RangePolicy, registry
from controllers.validate import LIMITS, VEHICLES_MAX, check_limit, check_range
from sumo_vring.energy import EnergyModel
from sumo_vring.errors import ScenarioError
from sumo_vring.outputs import check_identifier

Role = Literal["lead", "HV", "CHV", "AV", "CAV"]
ROLES: tuple[str, ...] = ("lead", "HV", "CHV", "AV", "CAV")
HUMAN_ROLES = ("HV", "CHV")
AUTOMATED_ROLES = ("AV", "CAV")

TOP_KEYS = ("name", "description", "duration", "step", "v_star", "n_behind",
            "network", "lead", "human", "automated", "perturbation", "energy", "vehicles", "composition")
TABLE_KEYS = ("network", "lead", "human", "automated", "perturbation", "energy", "composition")
BODY_KEYS = ("length", "a_min", "a_max")
ENTRY_KEYS = ("id", "role", "law", "count", "connected", "link", "replay")
#: ``connected = "auto"``: the farthest live CHV/CAV among link.max_behind vehicles behind (sumo_vring.connectivity)
AUTO = "auto"

PRESET_PACKAGE = "sumo_vring.presets"
#: longest ring lap a scenario may ask for [m] (a straight road: LIMITS["network.length"])
RING_LENGTH_MAX = 100_000.0
#: highest speed any vehicle may be given or reach [m/s]: the max speed of the SUMO vehicle types
LANE_SPEED_MAX = 100.0


@dataclass(frozen=True)
class Body:
    """Vehicle properties of the Appendix table."""

    length: float = 5.0   #: l [m]
    a_min: float = 7.0    #: braking limit [m/s^2] (sat lower bound is -a_min)
    a_max: float = 3.0    #: acceleration limit [m/s^2]

    def __post_init__(self) -> None:
        for name in ("length", "a_min", "a_max"):
            check_limit("vehicle", name, getattr(self, name))


@dataclass(frozen=True)
class LeadProfile:
    """Prescribed lead acceleration: piecewise constant pieces plus an optional speed sinusoid.

    a_1(t_k) = accel of the last piece with t_start <= t_k (0 before the first), plus the exact speed
    increment of v(t) = A sin(omega t) over the step. The paper's default brakes at -1 m/s^2 for
    t < 10 s, accelerates at 0.5 m/s^2 for 10 <= t < 30 s, then cruises.
    """

    accel: tuple[tuple[float, float], ...] = ((0.0, -1.0), (10.0, 0.5), (30.0, 0.0))
    sine_amplitude: float = 0.0   #: A [m/s]
    sine_omega: float = 0.0       #: omega [rad/s]

    def __post_init__(self) -> None:
        try:
            pieces = tuple((float(t), float(a)) for t, a in self.accel)
        except (TypeError, ValueError):
            raise ScenarioError(f"lead.accel = {self.accel!r}: must be a list of [t_start s, accel m/s^2] pairs")
        object.__setattr__(self, "accel", pieces)
        times = [t for t, _ in pieces]
        if any(b <= a for a, b in zip(times, times[1:])) or any(not np.isfinite(x) for p in pieces for x in p):
            raise ScenarioError(f"lead.accel = {list(map(list, pieces))}: start times must be finite and increasing")
        bound = LIMITS["lead.accel"]
        for i, (_, a) in enumerate(pieces):
            check_range("lead", f"accel[{i}][1]", a, bound.lo, bound.hi, unit=bound.unit)
        check_limit("lead", "sine_amplitude", self.sine_amplitude)
        check_limit("lead", "sine_omega", self.sine_omega)

    def speed_range(self, v0: float, duration: float) -> tuple[float, float]:
        """Bounds of the lead's prescribed speed over [0, duration] starting from v0 [m/s] (the
        sinusoid adds at most its amplitude either way; a lead that brakes to 0 stops there)."""
        v, lo, hi = v0, v0, v0
        bounds = [t for t, _ in self.accel if 0.0 < t < duration] + [duration]
        t_prev, a_prev = 0.0, 0.0
        for t_end in bounds:
            a_prev = next((a for t0, a in reversed(self.accel) if t0 <= t_prev + 1e-12), 0.0)
            v = max(0.0, v + a_prev * (t_end - t_prev))
            lo, hi = min(lo, v), max(hi, v)
            t_prev = t_end
        amp = self.sine_amplitude if self.sine_omega > 0.0 else 0.0
        return lo - amp, hi + amp

    def accel_series(self, n_steps: int, dt: float) -> np.ndarray:
        """a_1 applied over [t_k, t_k + dt) for k = 0..n_steps-1 [m/s^2]."""
        t = np.arange(n_steps) * dt
        a = np.zeros(n_steps)
        for t0, a0 in self.accel:
            a[t >= t0 - 1e-9 * dt] = a0
        if self.sine_amplitude > 0.0 and self.sine_omega > 0.0:
            a += self.sine_amplitude * (np.sin(self.sine_omega * (t + dt)) - np.sin(self.sine_omega * t)) / dt
        return a


@dataclass(frozen=True)
class Network:
    """Road: a single-lane straight road or ring. ``size`` is the length [m] (ring: the driven lap)."""

    kind: Literal["straight", "ring"] = "straight"
    size: float | Literal["auto"] = "auto"
    file: str = ""   #: a .net.xml to use instead of generating one (relative to the scenario file)
    speed: float = 50.0  #: lane speed limit written into generated networks [m/s]; our laws ignore it

    def __post_init__(self) -> None:
        if self.kind not in ("straight", "ring"):
            raise ScenarioError(f"network.kind = {self.kind!r}: must be 'straight' or 'ring'")
        if self.size != "auto":
            check_limit("network", "length", self.size, hi=RING_LENGTH_MAX if self.kind == "ring" else None)
        check_limit("network", "speed", self.speed)

    @property
    def is_ring(self) -> bool:
        return self.kind == "ring"


@dataclass(frozen=True)
class Perturbation:
    """Initial deviation of one vehicle from the equilibrium (rings start here)."""

    vehicle: str = ""        #: vehicle id; "" = none
    speed: float = 0.0       #: added to v* at t = 0 [m/s]
    position: float = 0.0    #: added to s*(0) [m] (positive = forward)

    def __post_init__(self) -> None:
        if not isinstance(self.vehicle, str):
            raise ScenarioError(f"perturbation.vehicle = {self.vehicle!r}: must be a vehicle id")
        check_limit("perturbation", "speed", self.speed)
        check_limit("perturbation", "position", self.position)


@dataclass(frozen=True)
class VehicleSpec:
    """One vehicle: its id, role, law (None only for the prescribed lead), body and connected ids."""

    id: str
    role: Role
    law: Any = None
    body: Body = field(default_factory=Body)
    connected: tuple[str, ...] = ()  #: ids of the connected vehicles behind, in the order of the gains
    link: Any = None                 #: connectivity.LinkSpec of its V2X links (None: ideal links)
    candidates: tuple[str, ...] = ()  #: connected = "auto": the CHV/CAV ids it may listen to, nearest first
    replay: Any = field(default=None, compare=False)  #: replay.Recording driving this vehicle (None: its law)

    @property
    def is_lead(self) -> bool:
        return self.role == "lead"

    @property
    def delay(self) -> float:
        return 0.0 if self.law is None else float(self.law.delay)


@dataclass(frozen=True)
class Scenario:
    """A validated scenario; build it with :func:`load_scenario` or :meth:`from_dict`."""

    name: str
    vehicles: tuple[VehicleSpec, ...]
    network: Network = field(default_factory=Network)
    lead: LeadProfile = field(default_factory=LeadProfile)
    perturbation: Perturbation = field(default_factory=Perturbation)
    energy: EnergyModel = field(default_factory=EnergyModel)
    duration: float = 60.0   #: t_f [s]
    step: float = 0.01       #: dt [s]
    v_star: float = 20.0     #: equilibrium speed [m/s]
    description: str = ""
    source: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)
    #: a drawn ``[composition]``: {"input": table, "seed", "roles", "vehicles": expanded entries}; {} otherwise
    composition: Mapping[str, Any] = field(default_factory=dict, compare=False, repr=False)

    @property
    def n_steps(self) -> int:
        return int(round(self.duration / self.step))

    @property
    def ids(self) -> tuple[str, ...]:
        return tuple(v.id for v in self.vehicles)

    def index(self, vehicle_id: str) -> int:
        return self.ids.index(vehicle_id)

    @classmethod
    def from_dict(cls, raw: Mapping[str, Any], *, base_dir: Path | None = None) -> "Scenario":
        """Validate a raw (TOML-shaped) dict; every error is one ScenarioError line."""
        try:
            return _build(copy.deepcopy(dict(raw)), base_dir)
        except ScenarioError:
            raise
        except ValueError as exc:  # a dataclass range check
            raise ScenarioError(str(exc)) from None


# ----------------------------------------------------------------------------------------------------------
# loading
def preset_names() -> list[str]:
    """Names of the shipped presets (TOML files in sumo_vring/presets)."""
    return sorted(p.name[:-5] for p in resources.files(PRESET_PACKAGE).iterdir() if p.name.endswith(".toml"))


def read_raw(name_or_path: str | Path) -> tuple[dict[str, Any], Path | None]:
    """The raw dict of a preset name or a TOML path, and the directory relative paths resolve against."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise ScenarioError(f"scenario file {str(path)!r} does not exist")
        try:
            text, base = path.read_text(encoding="utf-8"), path.resolve().parent
        except (OSError, UnicodeDecodeError) as exc:
            raise ScenarioError(f"scenario file {str(path)!r}: cannot be read as UTF-8 TOML: {exc}") from None
    else:
        names = preset_names()
        if str(name_or_path) not in names:
            raise ScenarioError(f"unknown scenario {str(name_or_path)!r}: must be a TOML file or one of "
                                f"{', '.join(names)}")
        text, base = resources.files(PRESET_PACKAGE).joinpath(f"{name_or_path}.toml").read_text(), None
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"scenario {str(name_or_path)!r}: invalid TOML: {exc}") from None
    raw.setdefault("name", path.stem if base is not None and path.suffix == ".toml" else str(name_or_path))
    return raw, base


def load_scenario(name_or_path: str | Path, overrides: Iterable[str] = ()) -> Scenario:
    """Load a preset or a TOML file, apply ``KEY=VALUE`` overrides, validate."""
    raw, base = read_raw(name_or_path)
    for item in overrides:
        apply_override(raw, item)
    return Scenario.from_dict(raw, base_dir=base)


def parse_value(text: str) -> Any:
    """A --set value as TOML (numbers, booleans, arrays, quoted strings), else the bare string."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def apply_override(raw: dict[str, Any], item: str) -> None:
    """Apply one ``KEY=VALUE``: KEY is a top-level key, ``table.key`` or ``<vehicle id>.<parameter>``.

    ``lead.accel``, ``lead.sine_amplitude`` and ``lead.sine_omega`` set the [lead] table; another
    ``lead.<key>`` (e.g. ``lead.replay``) sets the vehicle whose id is "lead"."""
    if "=" not in item:
        raise ScenarioError(f"--set {item!r}: must be KEY=VALUE")
    key, text = (part.strip() for part in item.split("=", 1))
    set_path(raw, key, parse_value(text))


def set_path(raw: dict[str, Any], key: str, value: Any) -> None:
    """Set a dotted key (see :func:`apply_override`) in the raw scenario dict."""
    parts = key.split(".")
    head = parts[0]
    if len(parts) == 1 and head in TOP_KEYS and head not in TABLE_KEYS + ("vehicles",):
        raw[head] = value
        return
    entries = [e for e in raw.get("vehicles", []) if e.get("id") == head]
    lead_keys = [f.name for f in dataclasses.fields(LeadProfile)]
    lead_vehicle_key = head == "lead" and entries and parts[-1] not in lead_keys   # e.g. lead.replay
    if len(parts) == 2 and head in TABLE_KEYS and not lead_vehicle_key:
        raw.setdefault(head, {})[parts[1]] = value
        return
    if len(parts) == 2 and entries:
        entries[0][parts[1]] = value
        return
    if len(parts) == 3 and entries and parts[1] == "link":
        link = entries[0].setdefault("link", {})
        if isinstance(link, dict):
            link[parts[2]] = value
            return
    ids = [str(e.get("id")) for e in raw.get("vehicles", [])]
    raise ScenarioError(f"unknown key {key!r}: must be one of {', '.join(k for k in TOP_KEYS if k not in TABLE_KEYS + ('vehicles',))}, "
                        f"<table>.<key> with table in {', '.join(TABLE_KEYS)}, or <vehicle id>.<parameter> "
                        f"with id in {', '.join(ids)}")


# ----------------------------------------------------------------------------------------------------------
# validation
def _reject_unknown(where: str, table: Mapping[str, Any], allowed: Iterable[str]) -> None:
    allowed = tuple(allowed)
    for key in table:
        if key not in allowed:
            raise ScenarioError(f"{where}: unknown key {key!r}: allowed keys are {', '.join(allowed)}")


def _number(where: str, value: Any) -> float:
    """A top-level number checked against its LIMITS entry (``where`` = "scenario.<key>")."""
    owner, name = where.rsplit(".", 1)
    try:
        check_limit(owner, name, value)
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    return float(value)


def _table(raw: Mapping[str, Any], key: str) -> dict[str, Any]:
    table = raw.get(key, {})
    if not isinstance(table, dict):
        raise ScenarioError(f"{key}: must be a table, got {table!r}")
    return dict(table)


def _make(cls, where: str, kwargs: dict[str, Any]):
    fields = {f.name for f in dataclasses.fields(cls)}
    _reject_unknown(where, kwargs, sorted(fields))
    try:
        return cls(**kwargs)
    except ScenarioError:
        raise
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"{where}: {exc}") from None


def _law(where: str, role: str, params: dict[str, Any], group: str = "", group_keys: Iterable[str] = ()):
    """Build the law of one vehicle from its merged parameters (law fields + policy fields); a key that
    came from the ``[human]`` / ``[automated]`` table (``group_keys``) is reported there."""
    name = params.pop("law", registry.default_for(role))
    allowed_laws = registry.laws_for(role)
    if name not in allowed_laws:
        raise ScenarioError(f"{where}.law = {name!r}: a {role} may use {', '.join(allowed_laws)}")
    law = registry.get(name)
    policy_keys = law.policy_keys()
    policy_kw = {k: params.pop(k) for k in list(params) if k in policy_keys}
    allowed = list(law.parameters) + list(policy_keys) + list(BODY_KEYS) + list(ENTRY_KEYS)
    from_group = {k: v for k, v in params.items() if k in set(group_keys)}
    _reject_unknown(f"{group} (law {name} of {where})", from_group, allowed)
    _reject_unknown(f"{where} ({name})", params, allowed)
    try:
        return registry.build(name, {k: params[k] for k in law.parameters if k in params}, policy_kw)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"{where}: {exc}") from None


def _expand(raw: dict[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    """Expand ``count`` groups into (where, entry) pairs with final ids."""
    entries = raw.get("vehicles")
    if not isinstance(entries, list) or not entries:
        raise ScenarioError("vehicles: must list at least one [[vehicles]] entry")
    out: list[tuple[str, dict[str, Any]]] = []
    for i, entry in enumerate(entries):
        if not isinstance(entry, dict):
            raise ScenarioError(f"vehicles[{i}]: must be a table")
        where = f"vehicles[{entry.get('id', i)}]"
        if "id" not in entry:
            raise ScenarioError(f"vehicles[{i}].id: missing: every [[vehicles]] entry needs an id")
        check_identifier(f"vehicles[{i}].id", entry["id"], ScenarioError)
        if "count" in entry:
            count = entry["count"]
            if isinstance(count, bool) or not isinstance(count, int) or not 0 <= count <= VEHICLES_MAX - len(out):
                raise ScenarioError(f"{where}.count = {count!r}: must be an integer in [0, {VEHICLES_MAX - len(out)}] "
                                    f"(at most {VEHICLES_MAX} vehicles in a scenario)")
            for k in range(1, count + 1):
                item = {key: val for key, val in entry.items() if key != "count"}
                item["id"] = f"{entry['id']}{k}"
                out.append((f"vehicles[{item['id']}]", item))
        else:
            out.append((where, dict(entry)))
        if len(out) > VEHICLES_MAX:
            raise ScenarioError(f"vehicles: {len(out)} vehicles: a scenario may have at most {VEHICLES_MAX}")
    return out


def _apply_n_behind(raw: dict[str, Any]) -> None:
    """n_behind = N: resize the one counted group between the CAV and its connected vehicle to N - 1."""
    n = raw.pop("n_behind")
    if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= VEHICLES_MAX:
        raise ScenarioError(f"n_behind = {n!r}: must be an integer in [1, {VEHICLES_MAX}]")
    entries = raw.get("vehicles", [])
    cav = [i for i, e in enumerate(entries) if e.get("role") == "CAV" and e.get("connected")]
    if len(cav) != 1 or len(entries[cav[0]]["connected"]) != 1:
        raise ScenarioError("n_behind: needs exactly one CAV with exactly one connected vehicle")
    target = entries[cav[0]]["connected"][0]
    tail = [i for i, e in enumerate(entries) if e.get("id") == target and "count" not in e]
    groups = [i for i in range(cav[0] + 1, tail[0] if tail else 0) if "count" in entries[i]]
    if not tail or len(groups) != 1 or tail[0] != cav[0] + 2:
        raise ScenarioError("n_behind: the chain must be CAV, one [[vehicles]] group with count, then the "
                            "connected vehicle")
    entries[groups[0]]["count"] = n - 1


def _build(raw: dict[str, Any], base_dir: Path | None) -> Scenario:
    _reject_unknown("scenario", raw, TOP_KEYS)
    composition = _apply_composition(raw)
    if "n_behind" in raw:
        _apply_n_behind(raw)
    name = str(raw.get("name", "scenario"))
    name = check_identifier("scenario.name", name, ScenarioError)
    duration = _number("scenario.duration", raw.get("duration", 60.0))
    step = _number("scenario.step", raw.get("step", 0.01))
    v_star = _number("scenario.v_star", raw.get("v_star", 20.0))

    net_raw = _table(raw, "network")
    _reject_unknown("network", net_raw, ("kind", "length", "file", "speed"))
    net_file = str(net_raw.get("file", ""))
    if net_file and base_dir is not None and not Path(net_file).is_absolute():
        net_file = str((base_dir / net_file).resolve())
    if net_file and not Path(net_file).is_file():
        raise ScenarioError(f"network.file = {net_file!r}: file does not exist")
    if net_file:
        _check_network_file(net_file, net_raw.get("kind", "straight"))
    network = _make(Network, "network", {"kind": net_raw.get("kind", "straight"),
                                         "size": net_raw.get("length", "auto"), "file": net_file,
                                         **({"speed": net_raw["speed"]} if "speed" in net_raw else {})})

    lead = _make(LeadProfile, "lead", _table(raw, "lead"))
    energy = _make(EnergyModel, "energy", _table(raw, "energy"))
    perturbation = _make(Perturbation, "perturbation", _table(raw, "perturbation"))
    defaults = {"human": _table(raw, "human"), "automated": _table(raw, "automated")}
    for group, table in defaults.items():
        for key in ("link", "replay"):   # per-vehicle only: a default would silently apply to every vehicle
            if key in table:
                raise ScenarioError(f"{group}.{key}: set it on the vehicle entry ([[vehicles]] or composition.link)")

    vehicles: list[VehicleSpec] = []
    for where, entry in _expand(raw):
        role = entry.get("role")
        if role not in ROLES:
            raise ScenarioError(f"{where}.role = {role!r}: must be one of {', '.join(ROLES)}")
        body_kw = {k: entry.pop(k) for k in BODY_KEYS if k in entry}
        connected = entry.pop("connected", [])
        if isinstance(connected, str):
            connected = [connected]
        if not isinstance(connected, list) or not all(isinstance(c, str) for c in connected):
            raise ScenarioError(f"{where}.connected = {connected!r}: must be a vehicle id, a list of ids or 'auto'")
        if len(set(connected)) != len(connected):
            dup = next(c for c in connected if connected.count(c) > 1)
            raise ScenarioError(f"{where}.connected = {connected!r}: {dup!r} is listed twice: each connected "
                                f"vehicle is one distinct vehicle behind")
        link = _link(where, entry.pop("link", None), step)
        replay = _replay(where, entry.pop("replay", None), base_dir, duration, step)
        if role == "lead":
            _reject_unknown(where, entry, ("id", "role") + BODY_KEYS)
            if link is not None:
                raise ScenarioError(f"{where}.link: the lead has no controller to use a link")
            law = None
        else:
            group = defaults["human" if role in HUMAN_ROLES else "automated"]
            params = {**{k: v for k, v in group.items() if k not in BODY_KEYS},
                      **{k: v for k, v in entry.items() if k not in ("id", "role")}}
            body_kw = {**{k: v for k, v in group.items() if k in BODY_KEYS}, **body_kw}
            law = _law(where, role, params, "human" if role in HUMAN_ROLES else "automated",
                       [k for k in group if k not in entry])
        if link is not None and (law is None or law.n_behind == 0):
            readers = [n for n, i in registry.laws().items() if i.fallback]
            raise ScenarioError(f"{where}.link: law {registry.name_of(law) if law else None!r} reads no vehicle "
                                f"behind: a link needs one of {', '.join(readers)}")
        vehicles.append(VehicleSpec(id=entry["id"], role=role, law=law, body=_make(Body, where, body_kw),
                                    connected=tuple(connected), link=link, replay=replay))
    vehicles = _resolve_auto(vehicles, network.is_ring)
    scenario = Scenario(name=name, vehicles=tuple(vehicles), network=network, lead=lead,
                        perturbation=perturbation, energy=energy, duration=duration, step=step,
                        v_star=v_star, description=str(raw.get("description", "")), source=raw,
                        composition=composition)
    _check_structure(scenario)
    return scenario


def _apply_composition(raw: dict[str, Any]) -> dict[str, Any]:
    """Expand ``[composition]`` into ``vehicles`` in place (see sumo_vring.composition); the drawn record."""
    if "composition" not in raw:
        return {}
    from sumo_vring.composition import expand
    table = _table(raw, "composition")
    if "vehicles" in raw:
        raise ScenarioError("composition: give either [composition] or [[vehicles]], not both")
    ring = _table(raw, "network").get("kind", "straight") == "ring"
    law = _table(raw, "automated").get("law", registry.default_for("CAV"))
    entries, record = expand(table, ring=ring, automated_law=law)
    del raw["composition"]
    raw["vehicles"] = entries
    return record


def _link(where: str, table: Any, step: float):
    """The LinkSpec of a vehicle's ``link`` table (None without one)."""
    if table is None:
        return None
    from sumo_vring.connectivity import LinkSpec
    if not isinstance(table, dict):
        raise ScenarioError(f"{where}.link = {table!r}: must be a table like {{ loss = 0.1, period = 0.1 }}")
    spec = _make(LinkSpec, f"{where}.link", dict(table))
    try:
        spec.check_timing(step, f"{where}.link")
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    return spec


def _replay(where: str, file: Any, base_dir: Path | None, duration: float, step: float):
    """The Recording of a vehicle's ``replay`` file (None without one); relative paths: scenario folder,
    for presets the preset folder."""
    if file is None:
        return None
    from sumo_vring.replay import check_covers, load_recording
    if not isinstance(file, str) or not file:
        raise ScenarioError(f"{where}.replay = {file!r}: must be the path of a CSV recording")
    path = Path(file)
    if not path.is_absolute():
        if base_dir is not None:
            path = base_dir / path
        else:
            packaged = resources.files(PRESET_PACKAGE).joinpath(file)
            path = Path(str(packaged)) if packaged.is_file() else path
    rec = load_recording(path, f"{where}.replay")
    check_covers(rec, duration, step, f"{where}.replay")
    return rec


def _resolve_auto(vehicles: list[VehicleSpec], ring: bool) -> list[VehicleSpec]:
    """connected = "auto": candidates are the CHV/CAVs among link.max_behind vehicles behind; the farthest
    one stands in ``connected`` (the chain's index structure)."""
    out = []
    n = len(vehicles)
    for i, veh in enumerate(vehicles):
        where = f"vehicles[{veh.id}]"
        if AUTO not in veh.connected:
            if veh.link is not None and veh.link.max_behind:
                raise ScenarioError(f"{where}.link.max_behind = {veh.link.max_behind}: only used with "
                                    f"connected = 'auto'; with the ids {list(veh.connected)} it would be ignored")
            out.append(veh)
            continue
        if veh.connected != (AUTO,):
            raise ScenarioError(f"{where}.connected = {list(veh.connected)}: 'auto' stands alone")
        if veh.law is None or veh.law.n_behind != 1:
            raise ScenarioError(f"{where}.connected = 'auto': needs a law with exactly one connected vehicle "
                                f"behind (atc, or tc/ctc with one gain behind)")
        if veh.link is None or veh.link.max_behind < 1:
            raise ScenarioError(f"{where}.link.max_behind: connected = 'auto' needs link.max_behind >= 1 "
                                f"(how many vehicles behind to search)")
        behind = [(i + k) % n if ring else i + k for k in range(1, veh.link.max_behind + 1)]
        behind = [j for j in behind if j < n and j != i]
        cands = tuple(vehicles[j].id for j in behind if vehicles[j].role in ("CHV", "CAV"))
        if not cands:
            raise ScenarioError(f"{where}.connected = 'auto': no CHV or CAV among the {veh.link.max_behind} "
                                f"vehicle(s) behind it")
        out.append(dataclasses.replace(veh, connected=(cands[-1],), candidates=cands))
    return out


def _check_network_file(net_file: str, kind: Any) -> None:
    """A given .net.xml must be a readable SUMO network of the stated kind (one lane per edge)."""
    from sumo_vring import networks
    reader = networks.ring_geometry if kind == "ring" else networks.straight_geometry
    try:
        reader(net_file)
    except networks.NetworkError as exc:
        raise ScenarioError(f"network.file: {exc}") from None
    except Exception as exc:  # sumolib's XML parser: not a network at all
        raise ScenarioError(f"network.file = {net_file!r}: not a readable SUMO network "
                            f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else 'parse error'})") from None


def _check_speeds(sc: Scenario) -> None:
    """Every stated speed is one the laws and SUMO can hold: v* <= each v_max (IDM: v* < v0), the lane
    limit above every speed a vehicle may reach, and the perturbed and the lead's speeds in range."""
    laws = [(v.id, v.law) for v in sc.vehicles if v.law is not None]
    for vid, law in laws:
        v_max = law.policy.v_max
        if sc.v_star > v_max or not np.isfinite(law.equilibrium_headway(sc.v_star)):
            raise ScenarioError(f"scenario.v_star = {sc.v_star:g}: vehicles[{vid}] ({registry.name_of(law)}, "
                                f"v_max = {v_max:g} m/s) has no equilibrium headway at it: must be below v_max")
    top = max([law.policy.v_max for _, law in laws] + [sc.v_star])
    if sc.network.speed < top:
        raise ScenarioError(f"network.speed = {sc.network.speed:g}: must be >= {top:g} m/s (v_star and every "
                            f"v_max): SUMO would clip the commanded speeds at the lane's limit")
    limit = LANE_SPEED_MAX
    if sc.perturbation.vehicle:
        v0 = sc.v_star + sc.perturbation.speed
        if not 0.0 <= v0 <= limit:
            raise ScenarioError(f"perturbation.speed = {sc.perturbation.speed:g}: v_star + speed = {v0:g} m/s "
                                f"must be in [0, {limit:g}] m/s")
    if any(v.is_lead for v in sc.vehicles) and not sc.network.is_ring:
        lo, hi = sc.lead.speed_range(sc.v_star, sc.duration)
        if hi > min(limit, sc.network.speed):
            raise ScenarioError(f"lead: its prescribed speed reaches {hi:.3g} m/s: must stay <= "
                                f"{min(limit, sc.network.speed):g} m/s (network.speed)")
        if sc.lead.sine_amplitude > 0.0 and lo < 0.0:
            raise ScenarioError(f"lead.sine_amplitude = {sc.lead.sine_amplitude:g}: the lead's speed would go "
                                f"below 0 m/s (min {lo:.3g}): must be <= its lowest speed without the sinusoid")
    for veh in sc.vehicles:
        if veh.replay is not None:
            top_rec = float(np.max(veh.replay.speed))
            if top_rec > min(limit, sc.network.speed):
                raise ScenarioError(f"vehicles[{veh.id}].replay = {veh.replay.file!r}: speed {top_rec:.4g} m/s "
                                    f"above the lane limit {min(limit, sc.network.speed):g} m/s (network.speed)")


def _check_structure(sc: Scenario) -> None:
    """Cross-field checks: ids, the lead, connectivity, delays versus the step."""
    ids = sc.ids
    if len(set(ids)) != len(ids):
        dup = next(i for i in ids if ids.count(i) > 1)
        raise ScenarioError(f"vehicles: duplicate id {dup!r}")
    leads = [i for i, v in enumerate(sc.vehicles) if v.is_lead]
    if sc.network.is_ring and leads:
        raise ScenarioError("vehicles: a ring has no 'lead' vehicle (the first vehicle follows the last)")
    if not sc.network.is_ring and leads != [0]:
        raise ScenarioError("vehicles: a straight road needs exactly one role = 'lead' vehicle, listed first")
    n_min = 2 if not sc.network.is_ring else 2
    if len(ids) < n_min:
        raise ScenarioError(f"vehicles: need at least {n_min} vehicles, got {len(ids)}")
    if sc.perturbation.vehicle and sc.perturbation.vehicle not in ids:
        raise ScenarioError(f"perturbation.vehicle = {sc.perturbation.vehicle!r}: must be one of {', '.join(ids)}")
    if sc.duration < sc.step:
        raise ScenarioError(f"scenario.duration = {sc.duration:g}: must be at least one step ({sc.step:g} s)")
    _check_speeds(sc)
    for i, veh in enumerate(sc.vehicles):
        if veh.law is None:
            if veh.connected:
                raise ScenarioError(f"vehicles[{veh.id}].connected: the lead has no controller to use it")
            continue
        if veh.law.delay < sc.step * (1 - 1e-9):
            raise ScenarioError(f"vehicles[{veh.id}]: delay {veh.law.delay:g} s is shorter than the step "
                                f"{sc.step:g} s: must be >= step")
        if not sc.network.is_ring and veh.law.n_ahead > i:
            raise ScenarioError(f"vehicles[{veh.id}]: law {registry.name_of(veh.law)} reads {veh.law.n_ahead} "
                                f"vehicle(s) ahead but only {i} are ahead of it")
        if len(veh.connected) != veh.law.n_behind:
            raise ScenarioError(f"vehicles[{veh.id}].connected = {list(veh.connected)}: law "
                                f"{registry.name_of(veh.law)} needs exactly {veh.law.n_behind} connected vehicle id(s)")
        for cid in veh.connected:
            if cid not in ids:
                raise ScenarioError(f"vehicles[{veh.id}].connected: {cid!r} is not in the scenario; "
                                    f"vehicle ids are {', '.join(ids)}")
            if not sc.network.is_ring and ids.index(cid) <= i:
                raise ScenarioError(f"vehicles[{veh.id}].connected: {cid!r} must be behind {veh.id!r}")
            if sc.vehicles[ids.index(cid)].role not in ("CHV", "CAV"):
                raise ScenarioError(f"vehicles[{veh.id}].connected: {cid!r} has role "
                                    f"{sc.vehicles[ids.index(cid)].role}: must be CHV or CAV")
