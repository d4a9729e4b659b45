"""Validation of scenarios: every check that can be made before anything runs.

:func:`fields` turns a raw TOML-shaped dict into the validated fields of a Scenario (unknown keys, bounds,
laws, links, recordings, compositions); :func:`check` makes the cross-field checks of the built scenario
(ids, the lead, connectivity, delays versus the step, speeds versus the policies and the lane, overlaps at
t = 0, a ring's equilibrium and a straight road's length). What needs the built network (insertion off the
junctions) is checked by :func:`sumo_vring.engines.prepare.prepare_run`, still before the first run.
"""

from __future__ import annotations

import dataclasses
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from controllers import registry
from controllers.validate import LIMITS, VEHICLES_MAX, check_limit
from sumo_vring.model import networks
from sumo_vring.model.chain import Chain
from sumo_vring.model.composition import expand
from sumo_vring.model.connectivity import LinkSpec
from sumo_vring.model.energy import EnergyModel
from sumo_vring.core.errors import ScenarioError
from sumo_vring.model.history import check as check_histories
from sumo_vring.core.outputs import check_identifier
from sumo_vring.model.replay import check_covers, load_recording
from sumo_vring.scenario.parts import (AUTO, AUTOMATED_ROLES, BODY_KEYS, COLLISIONS, HISTORIES,
                                       HUMAN_ROLES, LANE_SPEED_MAX, PRESET_PACKAGE, RECORDING, ROLES, TOP_KEYS, Body,
                                       HeadwayTo, InitialState, LeadProfile, Network, Perturbation, VehicleSpec)
from sumo_vring.scenario.tables import (SHAPE_KEYS, build_law, check_shape_keys, checked_number, checked_step,
                                       checked_string, make_checked, reject_unknown, sub_table)

#: keys of a vehicle entry only: a [human] / [automated] default would silently apply to every vehicle
PER_VEHICLE = ("link", "replay", "initial", "headway_to", "speeds_from")
#: keys of a replay table
REPLAY_KEYS = ("file", "time", "speed", "position", "acceleration", "start", "end", "until")

if TYPE_CHECKING:
    from sumo_vring.scenario.model import Scenario


#: margin kept between the lead's front and the end of a straight road after the run [m]
ROAD_END_MARGIN = 50.0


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
            if isinstance(count, bool) or not isinstance(count, int) or not 1 <= count <= VEHICLES_MAX - len(out):
                raise ScenarioError(f"{where}.count = {count!r}: must be an integer in [1, {VEHICLES_MAX - len(out)}] "
                                    f"(a group of 0 would vanish; at most {VEHICLES_MAX} vehicles in a scenario)")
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
    for i in cav:
        _connected(f"vehicles[{entries[i].get('id', i)}]", entries[i]["connected"])
    if len(cav) != 1 or len(entries[cav[0]]["connected"]) != 1:
        raise ScenarioError("n_behind: needs exactly one CAV with exactly one connected vehicle")
    target = entries[cav[0]]["connected"][0]
    tail = [i for i, e in enumerate(entries) if e.get("id") == target and "count" not in e]
    groups = [i for i in range(cav[0] + 1, tail[0] if tail else 0) if "count" in entries[i]]
    if not tail or len(groups) != 1 or tail[0] != cav[0] + 2:
        raise ScenarioError("n_behind: the chain must be CAV, one [[vehicles]] group with count, then the "
                            "connected vehicle")
    if n == 1:   # the CAV's connected vehicle is right behind it: the group goes
        del entries[groups[0]]
    else:
        entries[groups[0]]["count"] = n - 1


def fields(raw: dict[str, Any], base_dir: Path | None) -> dict[str, Any]:
    """The validated fields of a :class:`~sumo_vring.scenario.model.Scenario` from a raw dict (consumed)."""
    reject_unknown("scenario", raw, TOP_KEYS)
    composition = _apply_composition(raw)
    if "n_behind" in raw:
        _apply_n_behind(raw)
    name = check_identifier("scenario.name", checked_string("scenario.name", raw.get("name", "scenario")),
                            ScenarioError)
    description = checked_string("scenario.description", raw.get("description", ""))
    duration = checked_number("scenario.duration", raw.get("duration", 60.0))
    step = checked_step("scenario.step", raw.get("step", 0.01))
    v_star = checked_number("scenario.v_star", raw.get("v_star", 20.0))
    collisions = raw.get("collisions", "stop")
    if collisions not in COLLISIONS:
        raise ScenarioError(f"scenario.collisions = {collisions!r}: must be one of {', '.join(map(repr, COLLISIONS))}")

    net_raw = sub_table(raw, "network")
    reject_unknown("network", net_raw, ("kind", "length", "file", "speed"))
    net_file = str(net_raw.get("file", ""))
    if net_file and base_dir is not None and not Path(net_file).is_absolute():
        net_file = str((base_dir / net_file).resolve())
    if net_file and not Path(net_file).is_file():
        raise ScenarioError(f"network.file = {net_file!r}: file does not exist")
    if net_file:
        _check_network_file(net_file, net_raw.get("kind", "straight"))
    network = make_checked(Network, "network", {"kind": net_raw.get("kind", "straight"),
                                         "length": net_raw.get("length", "auto"), "file": net_file,
                                         **({"speed": net_raw["speed"]} if "speed" in net_raw else {})})

    lead = make_checked(LeadProfile, "lead", sub_table(raw, "lead"))
    energy = make_checked(EnergyModel, "energy", sub_table(raw, "energy"))
    perturbation = make_checked(Perturbation, "perturbation", sub_table(raw, "perturbation"))
    defaults = {"human": sub_table(raw, "human"), "automated": sub_table(raw, "automated")}
    for group, table in defaults.items():
        for key in PER_VEHICLE:
            if key in table:
                raise ScenarioError(f"{group}.{key}: set it on the vehicle entry ([[vehicles]] or composition.link)")
        if "history" in table:
            _history(group, table["history"])

    vehicles: list[VehicleSpec] = []
    for where, entry in _expand(raw):
        role = entry.get("role")
        if role not in ROLES:
            raise ScenarioError(f"{where}.role = {role!r}: must be one of {', '.join(ROLES)}")
        body_kw = {k: entry.pop(k) for k in BODY_KEYS if k in entry}
        connected = _connected(where, entry.pop("connected", []))
        if len(set(connected)) != len(connected):
            dup = next(c for c in connected if connected.count(c) > 1)
            raise ScenarioError(f"{where}.connected = {connected!r}: {dup!r} is listed twice: each connected "
                                f"vehicle is one distinct vehicle behind")
        link = _link(where, entry.pop("link", None), step)
        replay = _replay(where, entry.pop("replay", None), base_dir, duration, step)
        initial = _initial(where, entry.pop("initial", None), replay)
        headway_to = _headway_to(where, entry.pop("headway_to", None), role)
        speeds_from = _speeds_from(where, entry.pop("speeds_from", None), role)
        history = entry.pop("history", None)
        if role == "lead":
            reject_unknown(where, entry, ("id", "role") + BODY_KEYS[:3])
            for key in ("power_limit", "resistance"):
                if key in body_kw:
                    raise ScenarioError(f"{where}.{key}: the lead follows its prescribed acceleration (no dynamics)")
            if history is not None:
                raise ScenarioError(f"{where}.history: the lead has no controller (no delay line)")
            if link is not None:
                raise ScenarioError(f"{where}.link: the lead has no controller to use a link")
            if replay is not None and np.isfinite(replay.until):
                raise ScenarioError(f"{where}.replay.until: the lead has no law to drive it after the recording")
            law = None
        else:
            group = defaults["human" if role in HUMAN_ROLES else "automated"]
            body_kw = {**{k: v for k, v in group.items() if k in BODY_KEYS}, **body_kw}
            law = vehicle_law(where, role, entry, group)
            if history is None:
                history = group.get("history", "hold" if initial is not None else "zero")
            history = _history(where, history)
        check_vehicle_law(where, law, link, history, replay, speeds_from, step)
        vehicles.append(VehicleSpec(id=entry["id"], role=role, law=law, body=make_checked(Body, where, body_kw),
                                    connected=tuple(connected), link=link, replay=replay, initial=initial,
                                    history=history or "zero", headway_to=headway_to, speeds_from=speeds_from))
    vehicles = _resolve_auto(vehicles, network.is_ring)
    return dict(name=name, vehicles=tuple(vehicles), network=network, lead=lead, perturbation=perturbation,
                energy=energy, duration=duration, step=step, v_star=v_star, collisions=collisions,
                description=description, source=raw, composition=composition)


def _connected(where: str, value: Any) -> list[str]:
    """``connected``: a list of vehicle ids, or "auto" (a bare id is refused: the list is the documented form)."""
    if value == AUTO:
        return [AUTO]
    if not isinstance(value, list) or not all(isinstance(c, str) for c in value):
        example = f"[{value!r}]" if isinstance(value, str) else "['chv']"
        raise ScenarioError(f"{where}.connected = {value!r}: must be a list of vehicle ids (e.g. connected = "
                            f"{example}) or 'auto'")
    return value


def vehicle_law(where: str, role: str, entry: Mapping[str, Any], group: Mapping[str, Any]):
    """The law of a non-lead vehicle: its entry's law keys (the per-vehicle keys already taken out) over its
    ``[human]`` / ``[automated]`` table ``group``."""
    params = {**{k: v for k, v in group.items() if k not in BODY_KEYS + ("history",)},
              **{k: v for k, v in entry.items() if k not in ("id", "role")}}
    group_name = "human" if role in HUMAN_ROLES else "automated"
    shape_keys = {k: f"{group_name}.{k}" if k not in entry else f"{where}.{k}" for k in SHAPE_KEYS if k in params}
    law = build_law(where, role, params, group_name, [k for k in group if k not in entry])   # pops from params
    check_shape_keys(where, law, shape_keys)
    return law


def check_vehicle_law(where: str, law, link, history: str, replay, speeds_from: tuple[str, ...],
                      step: float) -> None:
    """The vehicle's keys that depend on its law: a link needs a law that reads behind; :func:`_check_law_fit`."""
    if link is not None and (law is None or law.n_connected == 0):
        readers = [n for n, i in registry.laws().items() if i.reads_behind]
        raise ScenarioError(f"{where}.link: law {registry.name_of(law) if law else None!r} reads no vehicle "
                            f"behind: a link needs one of {', '.join(readers)}")
    if law is not None:
        _check_law_fit(where, law, history, replay, speeds_from, step)


def _history(where: str, value: Any) -> str:
    if value not in HISTORIES:
        raise ScenarioError(f"{where}.history = {value!r}: must be one of {', '.join(map(repr, HISTORIES))}")
    return value


def _initial(where: str, value: Any, replay) -> InitialState | None:
    """``initial = { speed, headway | position }`` or ``"recording"`` (None without one)."""
    if value is None:
        return None
    if value == RECORDING:
        if replay is None:
            raise ScenarioError(f"{where}.initial = 'recording': needs the vehicle's replay (its recording)")
        if replay.position is None:
            raise ScenarioError(f"{where}.initial = 'recording': {replay.file!r} has no position column: set "
                                f"replay.position, or give initial = {{ speed = ..., headway = ... }}")
        return InitialState(recording=True)
    if not isinstance(value, dict):
        raise ScenarioError(f"{where}.initial = {value!r}: must be 'recording' or a table like "
                            f"{{ speed = 12.3, headway = 30.2 }} or {{ speed = 12.3, position = -41.0 }}")
    init = make_checked(InitialState, f"{where}.initial", {k: v for k, v in value.items()})
    if init.recording:
        raise ScenarioError(f"{where}.initial.recording: write initial = 'recording'")
    if replay is not None and init.speed is not None:
        raise ScenarioError(f"{where}.initial.speed: a replayed vehicle starts at its recorded speed: give "
                            f"headway or position only, or initial = 'recording'")
    return init


def _headway_to(where: str, value: Any, role: str) -> HeadwayTo | None:
    if value is None:
        return None
    if role not in AUTOMATED_ROLES:
        raise ScenarioError(f"{where}.headway_to: only an AV or CAV measures a virtual headway, not a {role}")
    if not isinstance(value, dict):
        raise ScenarioError(f"{where}.headway_to = {value!r}: must be a table like {{ vehicle = \"v3\", "
                            f"offset = 90.0 }}")
    if "vehicle" not in value or "offset" not in value:
        raise ScenarioError(f"{where}.headway_to: needs vehicle and offset, got {', '.join(value) or 'nothing'}")
    return make_checked(HeadwayTo, f"{where}.headway_to", dict(value))


def _speeds_from(where: str, value: Any, role: str) -> tuple[str, ...]:
    if value is None:
        return ()
    if role not in AUTOMATED_ROLES:
        raise ScenarioError(f"{where}.speeds_from: only an AV or CAV law takes it, not a {role}")
    if not isinstance(value, list) or not value or not all(isinstance(c, str) for c in value):
        example = f" (e.g. speeds_from = [{value!r}])" if isinstance(value, str) else ""
        raise ScenarioError(f"{where}.speeds_from = {value!r}: must be a list of vehicle ids, in the order of "
                            f"the gains{example}")
    if len(set(value)) != len(value):
        raise ScenarioError(f"{where}.speeds_from = {value!r}: lists a vehicle twice")
    return tuple(value)


def _check_law_fit(where: str, law, history: str, replay, speeds_from: tuple[str, ...], step: float) -> None:
    """The per-vehicle keys that depend on the law: speeds_from's length, a recorded history's span."""
    name = registry.name_of(law)
    if speeds_from and len(speeds_from) != law.n_ahead:
        raise ScenarioError(f"{where}.speeds_from = {list(speeds_from)}: law {name} reads {law.n_ahead} "
                            f"vehicle(s) ahead: give exactly {law.n_ahead} id(s)")
    if history in ("recording", "law") and replay is None:   # the data each needs: history.check
        raise ScenarioError(f"{where}.history = {history!r}: needs the vehicle's replay (its recording)")


def _apply_composition(raw: dict[str, Any]) -> dict[str, Any]:
    """Expand ``[composition]`` into ``vehicles`` in place (see sumo_vring.model.composition); the drawn record."""
    if "composition" not in raw:
        return {}
    table = sub_table(raw, "composition")
    if "vehicles" in raw:
        raise ScenarioError("composition: give either [composition] or [[vehicles]], not both")
    ring = sub_table(raw, "network").get("kind", "straight") == "ring"
    law = sub_table(raw, "automated").get("law", registry.default_for("CAV"))
    entries, record = expand(table, ring=ring, automated_law=law)
    del raw["composition"]
    raw["vehicles"] = entries
    return record


def _link(where: str, table: Any, step: float):
    """The LinkSpec of a vehicle's ``link`` table (None without one)."""
    if table is None:
        return None
    if not isinstance(table, dict):
        raise ScenarioError(f"{where}.link = {table!r}: must be a table like {{ loss = 0.1, period = 0.1 }}")
    spec = make_checked(LinkSpec, f"{where}.link", dict(table))
    try:
        spec.check_timing(step, f"{where}.link")
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    return spec


def _replay(where: str, spec: Any, base_dir: Path | None, duration: float, step: float):
    """The Recording of a vehicle's ``replay`` (a file name, or a table ``{ file, time, speed, position, start,
    end, until }``; None without one); relative paths: scenario folder, for presets the preset folder."""
    if spec is None:
        return None
    table = dict(spec) if isinstance(spec, dict) else {"file": spec}
    reject_unknown(f"{where}.replay", table, REPLAY_KEYS)
    file = table.get("file")
    if not isinstance(file, str) or not file:
        if isinstance(spec, dict):
            raise ScenarioError(f"{where}.replay.file = {file!r}: must be the path of a CSV recording")
        raise ScenarioError(f"{where}.replay = {file!r}: must be the path of a CSV recording")
    names = {}
    for key in ("time", "speed", "position", "acceleration"):
        if key in table:
            if not isinstance(table[key], str) or not table[key].strip():
                raise ScenarioError(f"{where}.replay.{key} = {table[key]!r}: must be a column name")
            names[key] = table[key]
    times = {}
    for key in ("start", "end", "until"):
        if key in table:
            try:
                check_limit("replay", key, table[key])
            except ValueError as exc:
                raise ScenarioError(f"{where}.{exc}") from None
            times[key] = float(table[key])
    path = Path(file)
    if not path.is_absolute():
        if base_dir is not None:
            path = base_dir / path
        else:
            packaged = resources.files(PRESET_PACKAGE).joinpath(file)
            path = Path(str(packaged)) if packaged.is_file() else path
    rec = load_recording(path, f"{where}.replay", **names, **times)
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
        if veh.law is None or veh.law.n_connected != 1:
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
    reader = networks.ring_geometry if kind == "ring" else networks.straight_geometry
    try:
        reader(net_file)
    except networks.NetworkError as exc:
        raise ScenarioError(f"network.file: {exc}") from None
    except Exception as exc:  # the XML parser (netxml): not a network at all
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
    top = max_speed(sc)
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
        pieces_lo = LeadProfile(accel=sc.lead.accel).speed_range(sc.v_star, sc.duration)[0]
        if pieces_lo < -1e-9:
            t_zero, t_end = _lead_stop(sc.lead.accel, sc.v_star, sc.duration)
            raise ScenarioError(f"lead.accel = {[list(p) for p in sc.lead.accel]}: the lead's prescribed speed "
                                f"(from v_star = {sc.v_star:g} m/s) reaches 0 m/s at t = {t_zero:.4g} s and "
                                f"{pieces_lo:.3g} m/s by t = {t_end:.4g} s: it must stay in [0, "
                                f"{min(limit, sc.network.speed):g}] m/s (end the braking by t = {t_zero:.4g} s or "
                                f"shorten the run)")
        if sc.lead.sine_amplitude > 0.0 and lo < 0.0:
            raise ScenarioError(f"lead.sine_amplitude = {sc.lead.sine_amplitude:g}: the lead's speed would go "
                                f"below 0 m/s (min {lo:.3g}): must be <= its lowest speed without the sinusoid")
    for veh in sc.vehicles:
        if veh.initial is not None and veh.initial.speed is not None and veh.initial.speed > min(limit, sc.network.speed):
            raise ScenarioError(f"vehicles[{veh.id}].initial.speed = {veh.initial.speed:g}: must be <= "
                                f"{min(limit, sc.network.speed):g} m/s (network.speed)")
        if veh.replay is not None:
            top_rec = float(np.max(veh.replay.speed))
            if top_rec > min(limit, sc.network.speed):
                raise ScenarioError(f"vehicles[{veh.id}].replay = {veh.replay.file!r}: speed {top_rec:.4g} m/s "
                                    f"above the lane limit {min(limit, sc.network.speed):g} m/s (network.speed)")


def _lead_stop(accel: tuple[tuple[float, float], ...], v0: float, duration: float) -> tuple[float, float]:
    """When the lead's speed under the accel pieces (from ``v0``) first reaches 0, and when that piece ends [s]."""
    v, t_prev = v0, 0.0
    bounds = [t for t, _ in accel if 0.0 < t < duration] + [duration]
    for t_end in bounds:
        a = next((a for t0, a in reversed(accel) if t0 <= t_prev + 1e-12), 0.0)
        if a < 0.0 and v + a * (t_end - t_prev) < 0.0:
            return t_prev + v / -a, t_end
        v, t_prev = v + a * (t_end - t_prev), t_end
    return duration, duration


def check(sc: Scenario) -> None:
    """Cross-field checks of a built scenario: structure, speeds, and whether its road holds it."""
    _check_structure(sc)
    _check_speeds(sc)
    _check_road(sc)
    check_histories(sc, Chain(sc, lap_length=1.0) if sc.network.is_ring else Chain(sc))


def _check_road(sc: Scenario) -> None:
    """No overlap at t = 0; a ring of stated length has an equilibrium; a straight road of stated length
    (or a given network file) holds the chain for the whole run at up to v_max."""
    net = sc.network
    if net.is_ring:
        lap = net.length if net.length != "auto" else Chain(sc, lap_length=1.0).ring_lap_for(sc.v_star)
        chain = Chain(sc, lap_length=float(lap))
        chain.initial_state(chain.ring_speed())
        return
    Chain(sc).initial_state(sc.v_star)
    length = None
    if net.file:
        length = networks.straight_geometry(net.file).length
    elif net.length != "auto":
        length = float(net.length)
    needed = required_length(sc)
    if length is not None and needed > length:
        raise ScenarioError(f"network.length = {length:.1f} m: too short for {len(sc.vehicles)} vehicles "
                            f"over {sc.duration:g} s at up to v_max: must be >= {needed:.0f} m")
    if needed > LIMITS["network.length"].hi:
        raise ScenarioError(f"scenario.duration = {sc.duration:g}: a straight road for it would be {needed:.0f} m, "
                            f"longer than the {LIMITS['network.length'].hi:g} m limit: shorten the run")


def max_speed(sc: Scenario) -> float:
    """The highest speed a vehicle of the scenario is meant to reach: its largest v_max or v* [m/s]."""
    return max([v.law.policy.v_max for v in sc.vehicles if v.law is not None] + [sc.v_star])


def required_length(sc: Scenario) -> float:
    """Road length a straight-road scenario needs: the chain at equilibrium plus t_f at up to v_max [m]."""
    chain = Chain(sc)
    s0, _ = chain.initial_state(sc.v_star)
    v_max = max_speed(sc)
    return float(s0[0] + chain.lengths[0]) + sc.duration * v_max + ROAD_END_MARGIN


def _check_structure(sc: Scenario) -> None:
    """Cross-field checks: ids, the lead, connectivity, delays versus the step."""
    ids = sc.ids
    if len(set(ids)) != len(ids):
        dup = next(i for i in ids if ids.count(i) > 1)
        raise ScenarioError(f"vehicles: duplicate id {dup!r}")
    leads = [i for i, v in enumerate(sc.vehicles) if v.is_lead]
    if sc.network.is_ring and leads:
        raise ScenarioError("vehicles: a ring has no 'lead' vehicle (the first vehicle follows the last)")
    virtual = not leads and bool(sc.vehicles) and sc.vehicles[0].headway_to is not None
    if not sc.network.is_ring and leads != [0] and not virtual:
        raise ScenarioError("vehicles: a straight road needs exactly one role = 'lead' vehicle, listed first "
                            "(or a first vehicle with headway_to: a virtual ring)")
    if len(ids) < 2:   # a straight road: the lead and a follower; a ring: two vehicles following each other
        raise ScenarioError(f"vehicles: need at least 2 vehicles, got {len(ids)}")
    if sc.perturbation.vehicle and sc.perturbation.vehicle not in ids:
        raise ScenarioError(f"perturbation.vehicle = {sc.perturbation.vehicle!r}: must be one of {', '.join(ids)}")
    if sc.perturbation.vehicle and sc.vehicles[ids.index(sc.perturbation.vehicle)].initial is not None:
        raise ScenarioError(f"perturbation.vehicle = {sc.perturbation.vehicle!r}: that vehicle has its own "
                            f"initial state: give the deviation there")
    if sc.duration < sc.step:
        raise ScenarioError(f"scenario.duration = {sc.duration:g}: must be at least one step ({sc.step:g} s)")
    for i, veh in enumerate(sc.vehicles):
        if i == 0 and veh.initial is not None and veh.initial.headway is not None:
            raise ScenarioError(f"vehicles[{veh.id}].initial.headway: the first vehicle is placed by position "
                                f"(default 0), not by a headway: give initial.position")
        if veh.law is None:
            if veh.connected:
                raise ScenarioError(f"vehicles[{veh.id}].connected: the lead has no controller to use it")
            continue
        if veh.law.delay < sc.step * (1 - 1e-9):
            raise ScenarioError(f"vehicles[{veh.id}]: delay {veh.law.delay:g} s is shorter than the step "
                                f"{sc.step:g} s: must be >= step")
        for key, ref in (("headway_to", veh.headway_to.vehicle if veh.headway_to else None),
                         *(("speeds_from", c) for c in veh.speeds_from)):
            if ref is not None and (ref not in ids or ref == veh.id):
                raise ScenarioError(f"vehicles[{veh.id}].{key}: {ref!r} must be another vehicle of the scenario; "
                                    f"vehicle ids are {', '.join(ids)}")
        if veh.headway_to is not None and not veh.speeds_from and veh.law.n_ahead:
            j = ids.index(veh.headway_to.vehicle)
            reads = [(j - k) % len(ids) for k in range(veh.law.n_ahead)]
            if i in reads or (not sc.network.is_ring and j - veh.law.n_ahead + 1 < 0):
                raise ScenarioError(f"vehicles[{veh.id}]: law {registry.name_of(veh.law)} reads "
                                    f"{veh.law.n_ahead} vehicle(s) from headway_to's {veh.headway_to.vehicle!r} "
                                    f"forward, which would include itself or leave the chain: give speeds_from")
        elif not sc.network.is_ring and not veh.speeds_from and veh.law.n_ahead > i:
            raise ScenarioError(f"vehicles[{veh.id}]: law {registry.name_of(veh.law)} reads {veh.law.n_ahead} "
                                f"vehicle(s) ahead but only {i} are ahead of it")
        if len(veh.connected) != veh.law.n_connected:
            raise ScenarioError(f"vehicles[{veh.id}].connected = {list(veh.connected)}: law "
                                f"{registry.name_of(veh.law)} needs exactly {veh.law.n_connected} connected vehicle id(s)")
        for cid in veh.connected:
            if cid not in ids:
                raise ScenarioError(f"vehicles[{veh.id}].connected: {cid!r} is not in the scenario; "
                                    f"vehicle ids are {', '.join(ids)}")
            if not sc.network.is_ring and ids.index(cid) <= i:
                raise ScenarioError(f"vehicles[{veh.id}].connected: {cid!r} must be behind {veh.id!r}")
            if sc.vehicles[ids.index(cid)].role not in ("CHV", "CAV"):
                raise ScenarioError(f"vehicles[{veh.id}].connected: {cid!r} has role "
                                    f"{sc.vehicles[ids.index(cid)].role}: must be CHV or CAV")
