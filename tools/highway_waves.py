"""Stop-and-go waves upstream of the merge of the shipped highway (``networks/highway-onramp/``), measured.

    python tools/highway_waves.py OUT/highway-onramp/trajectories.csv [--png heat.png] [--t0 S]
    python tools/highway_waves.py --run highway-onramp [--set duration=600 ...] [--png heat.png]

reads the main road of an open run's trajectories.csv (or runs the preset through the library, sampling every
vehicle off the ramp once a second without recording trajectories) and prints, for the ``up`` edge (the
2466.5 m of main road before the merge; x = the route position, 0 = the start of ``up``):

* ``speed_std``: standard deviation of the space-time mean speed field (all lanes, cells of ``DX`` m x ``DT`` s
  over ``[0, X_END]`` m, ``t >= t0``) [m/s]: ~0 for free flow or a uniform queue;
* ``congested``: the fraction of those cells with a mean speed below ``V_JAM`` (10 m/s);
* ``stop_and_go_cycles``, ``stop_and_go_vehicles``: a vehicle's speed going from > ``V_HIGH`` (20 m/s) to
  < ``V_LOW`` (5 m/s) and back above ``V_HIGH`` while it is on ``up`` before ``X_END`` (200 m before the merge, so
  a queue discharging at the merge does not count): the cycles, and the vehicles with at least one;
* ``waves_at``: at virtual detectors every 500 m, per lane (0 = rightmost, the one the ramp merges into), the
  waves passing: the lane's cell speed falling below ``V_JAM`` after being above ``V_HIGH``; a standing queue
  gives at most 1;
* ``front_speed_kmh``: the propagation speed of the speed pattern [km/h], negative = upstream (stop-and-go
  waves typically travel at -15 .. -20 km/h): each lane's cell speeds minus their ``TREND`` s moving average
  (the waves without the slow onset of the congestion), stacked along lines x = x_ref + c t over ``SEGMENT`` m
  stretches; the c of ``SPEEDS`` whose stack has the largest variance (summed over stretches and lanes);
* ``upstream_over_downstream``: that variance at the best upstream c over the best downstream c (>> 1: the
  pattern travels upstream);
* ``upstream_reach_m``: the farthest distance upstream of the merge where a cell was jammed (< ``V_JAM``).

``--png``: the time-space speed heatmap of the whole main road (up, acc, down: 0 .. 4000 m), all lanes and each
lane.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
NET = ROOT / "networks" / "highway-onramp" / "highway-onramp.net.xml"
MERGE = 2466.5    #: x of the merge: the length of up in the built net (the junction takes the rest of 2500 m) [m]
X_END = MERGE - 200.0   #: analysed part of up: [0, X_END] [m], up to 200 m before the merge
ROAD = 4000.0     #: the heatmap's x range: the main road, up + acc + down [m]
DX, DT = 50.0, 5.0   #: cell size [m], [s]
V_HIGH, V_LOW, V_JAM = 20.0, 5.0, 10.0   #: [m/s]
DETECTOR_SPACING = 500.0   #: [m]
TREND = 150.0     #: moving-average window removed from a detector's series before correlating [s]
SEGMENT = 1000.0  #: length of the stretches the slant stack aligns [m]
SPEEDS = np.concatenate([np.arange(-40.0, -4.9, 0.5), np.arange(5.0, 40.1, 0.5)])  #: tried wave speeds [km/h]
SAMPLE = 1.0      #: sampling period of the trajectories [s]


@dataclass
class Samples:
    """Main-road vehicles sampled every SAMPLE s: time [s], vehicle id, x along the main road (the route
    position; 0 = start of up) [m], speed [m/s], edge."""

    time: np.ndarray
    vid: np.ndarray
    x: np.ndarray
    speed: np.ndarray
    edge: np.ndarray
    lane: np.ndarray   #: main-road lane, 0 = rightmost; -1: the acceleration lane (acc_0) and junctions

    def select(self, keep: np.ndarray) -> "Samples":
        return Samples(self.time[keep], self.vid[keep], self.x[keep], self.speed[keep], self.edge[keep],
                       self.lane[keep])

    def main_road(self) -> "Samples":
        """Only the vehicles that were on up (the ramp's positions count from the ramp's start)."""
        up = set(self.vid[self.edge == "up"].tolist())      # (np.isin on object ids compares pair by pair)
        return self.select(np.fromiter((v in up for v in self.vid.tolist()), dtype=bool, count=self.vid.size))

    def on_up(self) -> "Samples":
        return self.select(self.edge == "up")


def main_lane(lane_id: str) -> int:
    """Main-road lane index of a SUMO lane id: up_i, down_i -> i, acc_i -> i - 1, junction lanes -> -1."""
    if lane_id.startswith(":") or "_" not in lane_id:
        return -1
    edge, idx = lane_id.rsplit("_", 1)
    return int(idx) - (edge == "acc")


def read_csv(path: Path) -> Samples:
    """Rows off the ramp at whole multiples of SAMPLE from an open run's trajectories.csv."""
    t, ids, x, v, e, ln = [], [], [], [], [], []
    with open(path, newline="") as fh:
        rd = csv.reader(fh)
        head = next(rd)
        it, ii, ip, iv, ie, il = (head.index(c) for c in ("time", "id", "position", "speed", "edge", "lane"))
        every = round(SAMPLE * 10)
        for row in rd:
            if row[ie] == "ramp":
                continue
            tt = float(row[it])
            if round(tt * 10) % every:
                continue
            t.append(tt)
            ids.append(row[ii])
            x.append(float(row[ip]))
            v.append(float(row[iv]))
            e.append(row[ie])
            ln.append(main_lane(row[il]))
    return Samples(np.array(t), np.array(ids, dtype=object), np.array(x), np.array(v),
                   np.array(e, dtype=object), np.array(ln)).main_road()


class Sampler:
    """A libsumo proxy for :class:`OpenLoop` that records every vehicle off the ramp once per SAMPLE s of
    simulated time (its route position as trajectories.csv has it, speed, edge), nothing else."""

    def __init__(self, api=None):
        if api is None:
            import libsumo as api
        self._api = api
        self._t, self._id, self._x, self._v, self._e, self._l = [], [], [], [], [], []
        self._s0: dict[str, float] = {}

    def __getattr__(self, name):
        return getattr(self._api, name)

    def simulationStep(self, *a):
        self._api.simulationStep(*a)
        t = self._api.simulation.getTime()
        if abs(t / SAMPLE - round(t / SAMPLE)) > 1e-6:
            return
        veh = self._api.vehicle
        ids = veh.getIDList()
        edges = list(map(veh.getRoadID, ids))
        keep = [i for i, e in enumerate(edges) if e != "ramp"]
        ids = [ids[i] for i in keep]
        odo = list(map(veh.getDistance, ids))
        for vid, d in zip(ids, odo):    # the rear bumper at departure (departPos="base": 0.1 m)
            self._s0.setdefault(vid, veh.getLanePosition(vid) - veh.getLength(vid) - d)
        self._t.extend([t] * len(ids))
        self._id.extend(ids)
        self._x.extend(self._s0[vid] + d for vid, d in zip(ids, odo))
        self._v.extend(map(veh.getSpeed, ids))
        self._e.extend(edges[i] for i in keep)
        self._l.extend(main_lane(x) for x in map(veh.getLaneID, ids))

    def samples(self) -> Samples:
        return Samples(np.array(self._t), np.array(self._id, dtype=object), np.array(self._x),
                       np.array(self._v), np.array(self._e, dtype=object), np.array(self._l)).main_road()


def field(s: Samples, t0: float = 0.0, t1: float | None = None, x_end: float = X_END):
    """Mean speed per cell (DX x DT) over x in [0, x_end], t in [t0, t1): (edges_x, edges_t, V[x, t]),
    NaN where no vehicle was sampled."""
    t1 = float(s.time.max()) + SAMPLE if t1 is None else t1
    ex = np.arange(0.0, x_end + DX / 2, DX)
    et = np.arange(t0, t1 + DT / 2, DT)
    m = (s.x >= 0) & (s.x < ex[-1]) & (s.time >= t0) & (s.time < t1)
    ix = np.digitize(s.x[m], ex) - 1
    itt = np.digitize(s.time[m], et) - 1
    ok = (ix >= 0) & (ix < ex.size - 1) & (itt >= 0) & (itt < et.size - 1)
    shape = (ex.size - 1, et.size - 1)
    sums = np.zeros(shape)
    cnt = np.zeros(shape)
    np.add.at(sums, (ix[ok], itt[ok]), s.speed[m][ok])
    np.add.at(cnt, (ix[ok], itt[ok]), 1)
    with np.errstate(invalid="ignore"):
        return ex, et, np.where(cnt > 0, sums / np.maximum(cnt, 1), np.nan)


def stop_and_go(s: Samples, t0: float = 0.0) -> tuple[int, int]:
    """(cycles, vehicles with >= 1 cycle): > V_HIGH, then < V_LOW, then > V_HIGH again, on up before X_END."""
    m = (s.x < X_END) & (s.time >= t0)
    vid, t, v = s.vid[m], s.time[m], s.speed[m]
    order = np.lexsort((t, vid))
    vid, v = vid[order], v[order]
    cycles, vehicles = 0, 0
    bounds = np.flatnonzero(vid[1:] != vid[:-1]) + 1
    for seg in np.split(v, bounds):
        state, n = 0, 0          # 0: not yet fast, 1: fast, 2: stopped after fast
        for x in seg:
            if x > V_HIGH:
                if state == 2:
                    n += 1
                state = 1
            elif x < V_LOW and state == 1:
                state = 2
        cycles += n
        vehicles += n > 0
    return cycles, vehicles


def _filled(series: np.ndarray) -> np.ndarray:
    """NaN cells of a detector's speed series: linear interpolation (free road at the ends: V_HIGH)."""
    y = series.copy()
    bad = np.isnan(y)
    if bad.all():
        return np.full_like(y, V_HIGH)
    idx = np.arange(y.size)
    y[bad] = np.interp(idx[bad], idx[~bad], y[~bad])
    return y


def _detrended(y: np.ndarray) -> np.ndarray:
    """y minus its moving average over TREND s: the waves, without the slow onset of the congestion."""
    n = max(int(round(TREND / DT)), 1)
    pad = np.pad(y, n // 2, mode="edge")
    return y - np.convolve(pad, np.ones(n) / n, mode="same")[n // 2: n // 2 + y.size]


def _shifted(y: np.ndarray, k: int) -> np.ndarray:
    """y(t - k cells), NaN where it would come from outside the series."""
    out = np.full(y.size, np.nan)
    if k >= 0:
        out[k:] = y[: y.size - k] if k < y.size else []
    else:
        out[:k] = y[-k:]
    return out


def slant_power(D: np.ndarray, centers: np.ndarray, c_kmh: float) -> float:
    """Variance of the mean of the rows of D (x, t) shifted along lines x = x_ref + c (t - t_ref), over
    SEGMENT m long stretches: large when D's pattern travels at c."""
    c = c_kmh / 3.6
    total = 0.0
    for lo in np.arange(0.0, X_END - SEGMENT / 2, SEGMENT):
        rows = np.flatnonzero((centers >= lo) & (centers < lo + SEGMENT))
        x_ref = centers[rows[-1]]
        stack = np.nanmean([_shifted(D[i], -int(round((centers[i] - x_ref) / c / DT))) for i in rows], axis=0)
        ok = np.isfinite(stack)
        if ok.sum() > 10:
            total += float(np.var(stack[ok]))
    return total


def measure(s: Samples, t0: float = 0.0) -> dict:
    """The figures of the module docstring (from the samples on up)."""
    s = s.on_up()
    ex, et, V = field(s, t0)
    valid = V[np.isfinite(V)]
    centers = (ex[:-1] + ex[1:]) / 2
    det_x = np.arange(DETECTOR_SPACING, X_END, DETECTOR_SPACING)
    rows = [int(np.argmin(np.abs(centers - xd))) for xd in det_x]
    waves: dict[int, list[int]] = {int(xd): [] for xd in det_x}
    power = np.zeros(SPEEDS.size)
    for lane in range(3):
        _, _, VL = field(s.select(s.lane == lane), t0)
        filled = np.array([_filled(row) for row in VL])
        for xd, i in zip(det_x, rows):
            n, state = 0, 0
            for val in filled[i]:
                if val > V_HIGH:
                    state = 1
                elif val < V_JAM and state == 1:
                    n, state = n + 1, 2
            waves[int(xd)].append(n)
        D = np.array([_detrended(row) for row in filled])
        if np.nanstd(D) > 0.5:
            power += [slant_power(D, centers, c) for c in SPEEDS]
    best = int(np.argmax(power)) if power.any() else None
    up, down = SPEEDS < 0, SPEEDS > 0
    jam = np.isfinite(V) & (V < V_JAM)
    reach = float(MERGE - ex[np.flatnonzero(jam.any(axis=1))[0]]) if jam.any() else 0.0
    cycles, vehicles = stop_and_go(s, t0)
    return {"t0": t0, "speed_std": round(float(valid.std()), 2) if valid.size else 0.0,
            "congested": round(float(jam.sum() / max(valid.size, 1)), 3),
            "stop_and_go_cycles": cycles, "stop_and_go_vehicles": vehicles,
            "waves_at": waves, "front_speed_kmh": float(SPEEDS[best]) if best is not None else None,
            "upstream_over_downstream": round(float(power[up].max() / power[down].max()), 2)
            if best is not None else None, "upstream_reach_m": reach,
            "vehicles_sampled": int(np.unique(s.vid).size)}


def heatmap(s: Samples, png: Path, title: str = "") -> None:
    """Time-space mean speed of the main road: all lanes, then each lane (0 = rightmost, the one the ramp
    merges into)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    panels = [("all lanes", s)] + [(f"lane {i}", s.select(s.lane == i)) for i in range(3)]
    fig, axes = plt.subplots(len(panels), 1, figsize=(11, 3.0 * len(panels)), sharex=True)
    for ax, (label, part) in zip(axes, panels):
        ex, et, V = field(part, 0.0, t1=float(s.time.max()) + SAMPLE, x_end=ROAD)
        im = ax.pcolormesh(et, ex, np.ma.masked_invalid(V), cmap="RdYlGn", vmin=0, vmax=32, shading="flat")
        ax.axhline(MERGE, color="k", lw=0.8, ls="--")
        ax.axhline(X_END, color="k", lw=0.5, ls=":")
        ax.set_ylabel("x [m]")
        ax.set_title(f"{title}: {label}" if title else label, fontsize=10)
        fig.colorbar(im, ax=ax, label="speed [m/s]")
    axes[-1].set_xlabel(f"time [s]  (x along the main road, merge at {MERGE:.0f} m: dashed)")
    fig.tight_layout()
    fig.savefig(png, dpi=80)
    plt.close(fig)


def run_preset(name: str, overrides: list[str]):
    """Run an open scenario (preset name or TOML) through OpenLoop without trajectories: (result, samples)."""
    sys.path.insert(0, str(ROOT))
    from sumo_vring.open.command import sumo_command
    from sumo_vring.open.loop import OpenLoop
    from sumo_vring.scenario.open import load_open

    path = Path(name) if name.endswith(".toml") else ROOT / "sumo_vring" / "open" / "presets" / f"{name}.toml"
    sc = load_open(path, overrides)
    sampler = Sampler()
    res = OpenLoop(sc, api=sampler, record=False).run(sumo_command(sc, None))
    return res, sampler.samples()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("csv", nargs="?", help="an open run's trajectories.csv")
    p.add_argument("--run", help="run this preset (or TOML) instead of reading a CSV")
    p.add_argument("--set", action="append", default=[], help="KEY=VALUE override for --run")
    p.add_argument("--t0", type=float, default=0.0, help="ignore samples before t0 [s]")
    p.add_argument("--png", type=Path, help="write the time-space speed heatmap")
    a = p.parse_args(argv)
    if bool(a.csv) == bool(a.run):
        p.error("give a trajectories.csv or --run PRESET")
    extra = {}
    if a.run:
        res, s = run_preset(a.run, a.set)
        extra = {"status": res.status, "collisions": len(res.collisions), "teleports": res.teleports,
                 "max_vehicles": res.max_vehicles, "wall_time_s": round(res.wall_time, 1),
                 "vehicles": {k: st.vehicles for k, st in res.types.items()}}
    else:
        s = read_csv(Path(a.csv))
    out = {**extra, **measure(s, a.t0)}
    print(json.dumps(out, indent=1))
    if a.png:
        heatmap(s, a.png, title=Path(a.run or a.csv).name)
        print(f"wrote {a.png}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
