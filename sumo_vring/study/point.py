"""One point of a study, run in a worker: the open run (or the user's configuration as written, SUMO driving
every vehicle) and its aggregates (table row, travel times, the space-time grid, the throughput, SUMO's trip
information per route class, fuel and CO2)."""

from __future__ import annotations

import json
import math
import os
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from sumo_vring.study.names import CELL_M, CELL_S, ROUTE_CLASSES, SCRATCH, TRIPINFO
from sumo_vring.study.plan import Point
from sumo_vring.study.road import Road

#: SUMO reports fuel and CO2 in tripinfo's <emissions> in mg
MG_PER_G = 1000.0


def leaving_throughput(times: Sequence[float], t_end: float, warmup: float = 0.0) -> float:
    """Vehicles per hour leaving the road's last edge: ``times`` [s] at which a vehicle was last seen on it and
    then was not (it moved on or arrived), counted from ``warmup`` to ``t_end`` [s]. NaN for an empty window."""
    span = t_end - warmup
    if span <= 0:
        return math.nan
    n = sum(1 for t in times if t >= warmup - 1e-9)
    return n * 3600.0 / span


def leaving_times(rows: Mapping[str, np.ndarray], edge: str, t_end: float) -> list[float]:
    """From a run's records: per vehicle seen on ``edge``, the time of its last sample there, if it left (a later
    sample elsewhere, or none at all while the run went on: it arrived)."""
    if not rows or rows["time"].size == 0:
        return []
    on = rows["edge"].astype(str) == edge
    t = rows["time"].astype(float)
    uniq, vid = np.unique(rows["id"].astype(str), return_inverse=True)
    last_any = np.full(uniq.size, -np.inf)
    np.maximum.at(last_any, vid, t)
    last_on = np.full(uniq.size, -np.inf)
    np.maximum.at(last_on, vid[on], t[on])
    times = np.unique(t)
    dt = float(np.min(np.diff(times))) if times.size > 1 else 0.0
    seen = np.isfinite(last_on)
    left = seen & ((last_any > last_on) | (last_on < t_end - 0.5 * dt))
    return sorted(float(x) for x in last_on[left])


def route_class(depart_edge: str, arrival_edge: str, road: Road) -> str | None:
    """through (starts and ends on the road), onramp (joins it), offramp (leaves it); None: neither."""
    a, b = depart_edge in road.edges, arrival_edge in road.edges
    return "through" if a and b else "onramp" if b else "offramp" if a else None


def undeparted(el: ET.Element) -> bool:
    """A tripinfo of a vehicle SUMO could not insert by the end (``write-undeparted``: depart = -1)."""
    return float(el.get("depart", 0.0)) < 0


def trip_columns(text: str | None, road: Road) -> dict[str, Any]:
    """From SUMO's tripinfo output (every vehicle due to depart: unfinished ones with arrival -1, those not
    inserted by the end with depart -1): per route class the finished trips, their mean ``duration`` (travel
    time) and ``timeLoss``; ``stopped_vehicles`` (inserted trips with ``waitingCount`` >= 1: the speed fell to
    0.1 m/s or below at least once); ``not_inserted`` (the queue at the network's entries at the end) and
    ``depart_delay_s`` (the mean ``departDelay`` of every vehicle due to depart, the time it waited to enter,
    so far for those not inserted); ``fuel_g_per_km`` and ``co2_g_per_km`` (the ``<emissions>`` of every
    inserted trip, summed, per km of their ``routeLength``; with the emissions device only)."""
    out: dict[str, Any] = {}
    if text is None:
        return out
    per = {c: [0, 0.0, 0.0] for c in ROUTE_CLASSES}
    stopped, fuel, co2, dist, with_em = 0, 0.0, 0.0, 0.0, False
    waiting, delay, due = 0, 0.0, 0
    for el in ET.fromstring(text).iter("tripinfo"):
        due += 1
        delay += float(el.get("departDelay", 0.0))
        if undeparted(el):
            waiting += 1
            continue
        if int(float(el.get("waitingCount", 0))) > 0:
            stopped += 1
        em = el.find("emissions")
        if em is not None:
            with_em = True
            fuel += float(em.get("fuel_abs", 0.0))
            co2 += float(em.get("CO2_abs", 0.0))
            dist += float(el.get("routeLength", 0.0))
        if float(el.get("arrival", -1)) < 0:
            continue
        c = route_class(el.get("departLane", "").rpartition("_")[0], el.get("arrivalLane", "").rpartition("_")[0],
                        road)
        if c is not None:
            per[c][0] += 1
            per[c][1] += float(el.get("duration", 0.0))
            per[c][2] += float(el.get("timeLoss", 0.0))
    for c, (n, tt, tl) in per.items():
        out[f"trips_{c}"] = n
        out[f"travel_time_{c}_s"] = tt / n if n else None
        out[f"time_loss_{c}_s"] = tl / n if n else None
    out["stopped_vehicles"] = stopped
    out["not_inserted"] = waiting
    out["depart_delay_s"] = delay / due if due else None
    if with_em and dist > 0:
        out["fuel_g_per_km"] = fuel / MG_PER_G / (dist / 1000.0)
        out["co2_g_per_km"] = co2 / MG_PER_G / (dist / 1000.0)
    return out


def live_share(res) -> float | None:
    """The share of the CAVs' time in the network with every connected vehicle live: the run's own
    ``connected_live_share`` (:meth:`sumo_vring.open.result.OpenResult.connected_live_share`; None without
    connected vehicles)."""
    return res.connected_live_share()


def throughput(texts: Sequence[str], detectors: Sequence[str], warmup: float = 0.0) -> float:
    """Vehicles per hour past ``detectors`` (summed over them, i.e. over the lanes): the sum of their
    ``nVehContrib`` over the intervals beginning at or after ``warmup`` [s], divided by the time those
    intervals cover (last end - first begin, from SUMO's detector XML). NaN without such an interval."""
    wanted = set(detectors)
    count, begin, end = 0, math.inf, -math.inf
    for text in texts:
        for el in ET.fromstring(text).iter("interval"):
            if el.get("id") in wanted and float(el.get("begin")) >= warmup - 1e-9:
                count += int(el.get("nVehContrib"))
                begin, end = min(begin, float(el.get("begin"))), max(end, float(el.get("end")))
    return count * 3600.0 / (end - begin) if end > begin else math.nan


def _road_samples(rows: Mapping[str, np.ndarray], road: Road):
    """(road coordinate x [m], track index, road-edge index) per recorded sample (-1: not on the road).

    A vehicle departing on a road edge E: x = start(E) + its route position (measured from the start of its
    departure lane). One joining from elsewhere (the ramp): x = start(E) + position - position at its first
    sample on a road edge E (so x is early by at most one step's travel at the merge)."""
    n = rows["time"].size if rows else 0
    if n == 0:
        z = np.zeros(0)
        return z, z.astype(int), z.astype(int)
    pos = rows["position"].astype(float)
    uniq_e, inv_e = np.unique(rows["edge"].astype(str), return_inverse=True)
    eidx = np.array([road.edges.index(e) if e in road.edges else -1 for e in uniq_e], dtype=int)[inv_e]
    lt = road.lane_track()
    uniq_l, inv_l = np.unique(rows["lane"].astype(str), return_inverse=True)
    track = np.array([lt.get(ln, -1) for ln in uniq_l], dtype=int)[inv_l]
    _, vid = np.unique(rows["id"].astype(str), return_inverse=True)
    n_v = int(vid.max()) + 1
    first = np.full(n_v, -1)
    first[vid[::-1]] = np.arange(n - 1, -1, -1)          # first sample of each vehicle (rows are in time order)
    on = np.flatnonzero(eidx >= 0)
    first_road = np.full(n_v, -1)
    first_road[vid[on][::-1]] = on[::-1]
    starts = np.array(road.starts)
    dep = eidx[first]
    fr = np.where(first_road >= 0, first_road, 0)
    base = np.where(dep >= 0, starts[np.maximum(dep, 0)], starts[np.maximum(eidx[fr], 0)] - pos[fr])
    x = pos + base[vid]
    track = np.where(eidx >= 0, track, -1)
    return x, track, eidx


def space_time_grid(rows, road: Road, duration: float, samples=None) -> tuple[np.ndarray, np.ndarray]:
    """Speed sums and sample counts per (track, CELL_M road cell, CELL_S time cell): arrays
    [len(tracks), nx, nt]; the cell's mean speed is sum / count (one sample per vehicle per step).
    ``samples``: :func:`_road_samples` of ``rows`` if already computed."""
    nx, nt = max(1, math.ceil(road.length / CELL_M)), max(1, math.ceil(duration / CELL_S))
    shape = (len(road.tracks), nx, nt)
    x, track, _ = samples if samples is not None else _road_samples(rows, road)
    keep = track >= 0
    if not keep.any():
        return np.zeros(shape), np.zeros(shape, dtype=np.int64)
    ix = np.clip((x[keep] // CELL_M).astype(int), 0, nx - 1)
    it = np.clip((rows["time"][keep] // CELL_S).astype(int), 0, nt - 1)
    flat = (track[keep] * nx + ix) * nt + it
    size = math.prod(shape)
    sums = np.bincount(flat, weights=rows["speed"][keep], minlength=size).reshape(shape)
    counts = np.bincount(flat, minlength=size).astype(np.int64).reshape(shape)
    return sums, counts


def _num(x) -> float | None:
    """A JSON-safe number (None for missing / NaN)."""
    if x is None:
        return None
    x = float(x)
    return None if math.isnan(x) else x


def point_row(plan_like: Mapping[str, Any], res, texts: Sequence[str], road: Road, warmup: float,
              samples=None, tripinfo: str | None = None) -> dict:
    """The study.csv row of a finished run (see docs/study.md for every column); ``plan_like`` has the
    ``vtypes`` and the ``cav_vtype``, ``samples`` is :func:`_road_samples` of the rows if already computed,
    ``tripinfo`` the text of SUMO's tripinfo output."""
    rows = res.rows
    vtypes, cav_vtype = plan_like["vtypes"], plan_like["cav_vtype"]
    st = res.types
    energy = sum(s.energy for s in st.values())
    km = sum(s.distance for s in st.values()) / 1000.0
    arrived = sum(s.arrived for s in st.values())
    vehicles = sum(s.vehicles for s in st.values())
    tt = sum(s.travel_time for s in st.values())
    _, _, eidx = samples if samples is not None else _road_samples(rows, road)
    up = {road.edges.index(e) for e in road.upstream}
    mask = np.isin(eidx, list(up)) & (rows["time"] >= warmup - 1e-9) if rows else np.zeros(0, bool)
    speeds = rows["speed"][mask] if rows else np.zeros(0)
    if road.detectors:
        flow = throughput(texts, road.detectors, warmup)
    else:
        t_end = float(rows["time"].max()) if rows and rows["time"].size else 0.0
        flow = leaving_throughput(leaving_times(rows, road.edges[-1], t_end), t_end, warmup)
    row: dict[str, Any] = {
        "status": res.status, "collisions": len(res.collisions), "teleports": int(res.teleports),
        "throughput_veh_h": _num(flow),
        "mean_travel_time_s": _num(tt / arrived) if arrived else None,
        "speed_std": _num(np.std(speeds)) if speeds.size else None,
        "upstream_mean_speed": _num(np.mean(speeds)) if speeds.size else None,
        "energy_per_km": _num(energy / km) if km > 0 else None,
        "vehicles": vehicles, "arrived": arrived,
        "cav_share": _num(st[cav_vtype].vehicles / vehicles) if vehicles and cav_vtype in st else
        (0.0 if vehicles else None),
        "connected_live_share": _num(live_share(res)),
        **{k: (_num(v) if isinstance(v, float) else v) for k, v in trip_columns(tripinfo, road).items()},
    }
    for vt in vtypes:
        s = st.get(vt)
        d = s.as_dict() if s is not None else {}
        row[f"vehicles_{vt}"] = s.vehicles if s is not None else 0
        row[f"arrived_{vt}"] = s.arrived if s is not None else 0
        row[f"mean_travel_time_s_{vt}"] = _num(d.get("mean_travel_time_s"))
        row[f"energy_per_km_{vt}"] = _num(d.get("energy_per_km"))
    return row


def _scratch(info: Mapping[str, Any], point: Point):
    scratch = info.get("scratch")
    where = scratch if scratch and os.path.isdir(scratch) else None
    return tempfile.TemporaryDirectory(prefix=f"{SCRATCH}{info.get('owner', 0)}-{point.name}-", dir=where)


def _outputs(folder: Path, emissions: bool) -> tuple[tuple[str, str], ...]:
    """SUMO options of every study run, as (name, value): the trip information (unfinished and undeparted
    trips too) and, with ``emissions``, the emissions device on every vehicle (its totals go into the
    tripinfo)."""
    extra = (("tripinfo-output", str(folder / TRIPINFO)), ("tripinfo-output.write-unfinished", "true"),
             ("tripinfo-output.write-undeparted", "true"))
    return extra + ((("device.emissions.probability", "1"),) if emissions else ())


def study_options(cmd: Sequence[str], folder: Path, emissions: bool) -> list[str]:
    """What the study adds to the SUMO command line ``cmd`` (the user's configuration and ``[sumo] args``,
    their outputs already redirected into ``folder``): each of :func:`_outputs` the command does not set yet.
    SUMO quits on an option given twice, so one the user set stays theirs: a ``tripinfo-output`` of the
    configuration or of ``[sumo] args`` is written where the command sends it (``folder``, under its own
    name) and is the file the study reads (:func:`tripinfo_file`)."""
    from sumo_vring.open.command import extra_names
    have = set(extra_names(cmd))
    return [x for name, value in _outputs(folder, emissions) if name not in have for x in (f"--{name}", value)]


def tripinfo_file(cmd: Sequence[str]) -> Path | None:
    """The file a SUMO command line sends the trip information to (its last ``--tripinfo-output``)."""
    out = None
    for i, t in enumerate(cmd):
        if t == "--tripinfo-output" and i + 1 < len(cmd):
            out = cmd[i + 1]
        elif t.startswith("--tripinfo-output="):
            out = t.split("=", 1)[1]
    return None if out is None else Path(out)


def read_tripinfo(path: Path | None) -> str | None:
    """The text of SUMO's tripinfo output (gzip-compressed when its name ends in .gz, as SUMO writes it);
    None if SUMO wrote none."""
    if path is None or not path.is_file():
        return None
    if path.suffix == ".gz":
        import gzip
        with gzip.open(path, "rt", encoding="utf-8") as fh:
            return fh.read()
    return path.read_text(encoding="utf-8")


def run_point(sc, point: Point, road: Road, info: Mapping[str, Any]) -> dict[str, Any]:
    """Run one point in this process (a worker) and return its aggregates only: ``row`` (study.csv),
    ``travel_times`` (of every arrived vehicle [s]), ``grid`` (seed 1: :func:`space_time_grid`) and
    ``detectors`` (the text of SUMO's detector files). SUMO writes into a temporary folder in ``info['scratch']``
    (DIR/runs, when this machine has it; else the system's temporary folder), removed afterwards."""
    if point.as_written:
        return run_as_written(sc, point, road, info)
    from sumo_vring.open.command import sumo_command
    from sumo_vring.open.loop import OpenLoop

    with _scratch(info, point) as tmp:
        folder = Path(tmp).absolute()   # SUMO runs in it: every path it is given absolute
        cmd = sumo_command(sc, folder, extra=("--seed", str(point.seed)))
        cmd += study_options(cmd, folder, bool(info.get("emissions")))
        res = OpenLoop(sc, record=True).run(cmd, cwd=folder)
        texts = {name: (folder / name).read_text(encoding="utf-8") for name in road.detector_files
                 if (folder / name).is_file()}
        trips = read_tripinfo(tripinfo_file(cmd))
    samples = _road_samples(res.rows, road)
    row = point_row(info, res, list(texts.values()), road, float(info.get("warmup", 0.0)), samples, trips)
    times = [t for s in res.types.values() for t in s.travel_times]
    grid = space_time_grid(res.rows, road, sc.duration, samples) if point.seed == 1 else None
    res.rows = {}
    return {"row": json.loads(json.dumps(row)), "travel_times": np.array(times, dtype=float), "grid": grid,
            "detectors": texts}


def as_written_command(sc, folder: Path, seed: int, emissions: bool) -> list[str]:
    """The user's configuration as SUMO runs it (``sumo -c``, or ``-n``/``-r``/``-a``), with only what the study
    needs added: its outputs redirected into ``folder``, SUMO's ``--seed`` (the study's seed), ``--end`` (the
    scenario's duration after the configuration's begin, so every row covers the same time), the trip
    information (:func:`study_options`: the user's own tripinfo output if the configuration or [sumo] args ask
    for one); [sumo] args as given, their output files redirected into ``folder`` as in every open run (an
    option they set replaces the configuration's, as on SUMO's own command line).
    Nothing else: SUMO's own step, integration and warnings."""
    from sumo_vring.core.sumo_home import sumo_binary
    from sumo_vring.open.files import input_args, redirected_outputs
    from sumo_vring.scenario.sumo_options import given, redirected_args
    f = sc.sumo
    user = given(f.args)
    cmd = [sumo_binary(False)] + input_args(f, folder)
    if f.config:
        configured = redirected_outputs(f.config, folder)
        for name, value in zip(configured[::2], configured[1::2]):
            if name[2:] not in user:
                cmd += [name, value]
    cmd += ["--seed", str(seed), "--end", repr(config_begin(sc) + sc.duration)]
    if "no-step-log" not in user:
        cmd += ["--no-step-log", "true"]
    args = redirected_args(f.args, folder)
    return cmd + study_options(cmd + args, folder, emissions) + args


def config_begin(sc) -> float:
    """The configuration's <begin> [s] (0 when it has none)."""
    if not sc.sumo.config:
        return 0.0
    el = ET.parse(sc.sumo.config).getroot().find("time/begin")
    try:
        return float(el.get("value")) if el is not None else 0.0
    except (TypeError, ValueError):
        return 0.0


def run_as_written(sc, point: Point, road: Road, info: Mapping[str, Any]) -> dict[str, Any]:
    """The user's configuration as written (:func:`as_written_command`), SUMO driving every vehicle: the row has
    what SUMO's own outputs give (throughput, trips, travel times, stops, fuel, CO2, collisions, teleports); the
    columns computed from our records (speed_std, energy_per_km) stay empty."""
    import libsumo as api
    warmup = float(info.get("warmup", 0.0))
    from sumo_vring.open.loop import captured_stderr, printed_so_far, refuse_start_errors, working_directory
    from sumo_vring.scenario.sumo_files import is_sumo_error, sumo_error
    with _scratch(info, point) as tmp, working_directory(Path(tmp).absolute()), captured_stderr() as err:
        folder = Path(tmp).absolute()   # SUMO runs in it (files no option names land there)
        cmd = as_written_command(sc, folder, point.seed, bool(info.get("emissions")))
        try:
            api.start(cmd)
        except Exception as exc:   # as an open run's: SUMO's reason, one line
            if is_sumo_error(exc):
                raise sumo_error(sc.sumo, exc, "at start", printed_so_far(err)) from None
            raise
        last = road.edges[-1]
        collisions, teleports, leaving = 0, 0, []
        try:
            refuse_start_errors(sc.sumo, err, "at start")
            t0 = api.simulation.getTime()
            end = t0 + sc.duration
            before: set[str] = set()
            while api.simulation.getTime() < end - 1e-9:
                api.simulationStep()
                t = api.simulation.getTime() - t0
                now = set(api.edge.getLastStepVehicleIDs(last))
                leaving += [t] * len(before - now)
                before = now
                collisions += api.simulation.getCollidingVehiclesNumber()
                teleports += api.simulation.getStartingTeleportNumber()
            span = api.simulation.getTime() - t0
        finally:
            api.close()
        texts = {name: (folder / name).read_text(encoding="utf-8") for name in road.detector_files
                 if (folder / name).is_file()}
        trips = read_tripinfo(tripinfo_file(cmd))
    flow = throughput(list(texts.values()), road.detectors, warmup) if road.detectors else \
        leaving_throughput(leaving, span, warmup)
    per_type: dict[str, list[float]] = {}
    times: list[float] = []
    vehicles = 0
    if trips is not None:
        for el in ET.fromstring(trips).iter("tripinfo"):
            if undeparted(el):
                continue
            vt = el.get("vType", "")
            vehicles += 1
            per_type.setdefault(vt, [0, 0, 0.0])
            per_type[vt][0] += 1
            if float(el.get("arrival", -1)) >= 0:
                per_type[vt][1] += 1
                per_type[vt][2] += float(el.get("duration", 0.0))
                times.append(float(el.get("duration", 0.0)))
    arrived = len(times)
    row: dict[str, Any] = {
        "status": "collision" if collisions else "ok", "collisions": collisions, "teleports": teleports,
        "throughput_veh_h": _num(flow), "mean_travel_time_s": _num(sum(times) / arrived) if arrived else None,
        "speed_std": None, "upstream_mean_speed": None, "energy_per_km": None, "vehicles": vehicles,
        "arrived": arrived, "cav_share": 0.0 if vehicles else None, "connected_live_share": None,
        **{k: (_num(v) if isinstance(v, float) else v) for k, v in trip_columns(trips, road).items()},
    }
    for vt in info.get("vtypes", ()):
        n, a, tt = per_type.get(vt, [0, 0, 0.0])
        row[f"vehicles_{vt}"], row[f"arrived_{vt}"] = n, a
        row[f"mean_travel_time_s_{vt}"] = _num(tt / a) if a else None
        row[f"energy_per_km_{vt}"] = None
    return {"row": json.loads(json.dumps(row)), "travel_times": np.array(times, dtype=float), "grid": None,
            "detectors": texts}
