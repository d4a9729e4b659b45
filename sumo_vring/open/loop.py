"""The open-world stepping loop over libsumo: SUMO keeps the network, demand and lane changing; we drive the
longitudinal motion of the vehicles the scenario's ``[[types]]`` designate.

SUMO is stepped exactly ``sc.n_steps`` times; snapshot k is the state after its k-th step, at t_k = begin + k dt
(the state before the next one). Each step k:

1. arrived vehicles are dropped (their slot freed, their totals added to their vType's);
2. departed vehicles get a slot: their type (by id, else by vType; with ``[roles]`` an HV becomes a CAV with the
   seeded probability ``roles.cav`` and takes the CAV vType), speed mode 0 (``safety = "sumo"``: 31, SUMO's safe
   speed bounds our command), lane-change mode 0 with ``lane_change = "off"`` (else SUMO's), and a column of the
   one delay line whose history is zero command (``history = "zero"``) or its first command
   (``history = "hold"``);
3. every present vehicle is read once (speed, odometer: the totals need no more, and a step with no driven
   vehicle does nothing else but record the vehicles listed); every driven one also its lane, edge and
   ``getLeader(id, LOOKAHEAD)`` (answered from the lanes' vehicle lists, bit for bit:
   :meth:`sumo_vring.engines.adapter.Walks.leaders`): the headway h = gap + minGap (SUMO's gap omits the
   follower's minGap) and the leader's speed, across lanes and junctions; with no leader within LOOKAHEAD the
   road is free (h = LOOKAHEAD, v_ahead = v);
   A law reading M > 1 vehicles ahead (ccc, ctc) walks the leader chain (each vehicle's ``getLeader`` once per
   step) while the m-th rear is within LOOKAHEAD of the own front; a missing one counts at the own speed;
   a type with ``headway_transition`` > 0 has its laws read the headway with each jump (cut-in, cut-out)
   absorbed and decaying (:mod:`sumo_vring.open.cut_in`); the collision check and the records keep h;
4. connected vehicles behind: ``behind = N`` (or a list of positions) chooses them by the type's
   ``connected.pick`` and follows them by id (:mod:`sumo_vring.open.partners`; the lane rule walks
   ``getFollower`` on the CAV's lane, :meth:`sumo_vring.engines.adapter.Walks.followers`); a term is live while
   its vehicle is behind within ``range`` m (rear to rear along the road); the others' gains drop out
   (``registry.mask_behind``: "partial"; none live: the registered fallback, ATC -> ACC) and
   ``feedback_missing_s`` grows by dt (``connected_time_s`` by dt for every such vehicle);
5. each type's law is called once with the arrays of all its vehicles (once per live pattern, and for a law
   with a state once per cohort departed in the same step: its state from ``init_state`` at the departure,
   then ``accel(state=)`` and ``update`` every step as in the closed loop), the commands go through the delay line
   and ``saturate`` (eq. dyn), and ``setSpeed(v + a dt)`` where it changed (SUMO keeps a speed set; its
   ballistic update moves the vehicle by dt (v_k + v_{k+1}) / 2, as in the closed mode; its Euler update, the
   default, by dt v_{k+1}: the configuration's choice); with ``speed_limit = "lane"`` each vehicle's law has
   the v_max min(law's, lane's, vType's) (:meth:`OpenLoop._drive_capped`); a ``lead`` type follows the
   ``[lead]`` profile from its departure, without delay or saturation;
   a law with acceleration feedback (acc, ccc, atc with ``gamma`` != 0: u += gamma a_1) is called after the
   others, once the realised accelerations over [t_k, t_k+1) of every driven vehicle are known (every delay
   is at least one step: the delay line's upcoming value, saturated; the prescribed lead's profile; the stop
   at v = 0 included, as the closed mode's ``ballistic_step``). a_1 is that of the leader SUMO reports (the
   headway's): a driven leader's, as above; a leader we do not drive (``law = "sumo"``, or no ``[[types]]``
   entry): SUMO's ``getAcceleration``, its acceleration over the last step, the best available before
   SUMO's next step; no leader within LOOKAHEAD: 0. ccc reads only a_1. A departing vehicle of such a law
   with ``history = "hold"`` holds its command with a_1 = 0 (as the closed mode's hold);
6. a headway <= 0 of a driven vehicle, or a collision SUMO reports, ends the run as ``collision``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import sys
import tempfile
import time as _time
from collections import deque
from contextlib import contextmanager
from itertools import compress, repeat
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from controllers import registry
from controllers.base import reads_accel_ahead
from sumo_vring.model.dynamics import saturate, split_delay
from sumo_vring.engines.adapter import SumoCalls, Walks, collision_record, headway, lateral_resolution
from sumo_vring.open.cut_in import transition
from sumo_vring.open.partners import Partners, RoadBehind
from sumo_vring.open.result import OpenResult, TypeStats
from sumo_vring.open.rows import RowRecorder
from sumo_vring.open.slots import EdgeOf, Lengths, Slots
from sumo_vring.scenario.open import LOOKAHEAD, RANGE_MAX, OpenScenario, OpenType
from sumo_vring.scenario.sumo_files import SumoFiles, is_sumo_error, sumo_error

#: speed below which a vehicle counts as stopped [m/s] (a stop: a fall below it from above it)
STOP_SPEED = 0.1
#: commanded and realised speeds differing by more than this count as a clamped step [m/s]
CLAMP_TOL = 1e-6
SPEED_MODE_FREE, SPEED_MODE_SAFE = 0, 31


@contextmanager
def captured_stderr() -> Iterator[Any]:
    """File descriptor 2 into a temporary file while SUMO runs in-process: libsumo prints SUMO's warnings and
    errors there (besides ``--log``, which SUMO flushes only at exit); the caller reads SUMO's reason for an
    error from it. Restored before any error is reported."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as capture:
        try:
            os.dup2(capture.fileno(), 2)
            yield capture
        finally:
            os.dup2(saved, 2)
            os.close(saved)


def printed_so_far(capture: Any) -> str:
    """What SUMO has printed to a :func:`captured_stderr` so far (further output is appended after it)."""
    capture.flush()
    capture.seek(0)
    printed = capture.read().decode("utf-8", errors="replace")
    capture.seek(0, os.SEEK_END)
    return printed


def refuse_start_errors(files: SumoFiles, capture: Any, when: str) -> None:
    """An ``Error:`` SUMO printed to ``capture`` while starting (an invalid option value, e.g.
    ``--collision.action explode``): the ``sumo`` binary quits on it, libsumo runs on with a default; refused
    as SUMO's one line (:func:`sumo_error`)."""
    printed = printed_so_far(capture)
    if any(line.startswith("Error:") for line in printed.splitlines()):
        raise sumo_error(files, RuntimeError(""), when, printed)


def items_at(items: list[str], idx: np.ndarray) -> list[str]:
    """``[items[i] for i in idx]`` for increasing indices ``idx`` (np.flatnonzero's), without a numpy scalar per
    item (all of them: a copy of ``items``)."""
    return list(items) if idx.size == len(items) else list(map(items.__getitem__, idx.tolist()))


@contextmanager
def working_directory(folder: Path | None) -> Iterator[None]:
    """The process's working directory is ``folder`` (None: a new temporary folder, removed after) while inside:
    SUMO runs in-process and writes a file no option names there."""
    with contextlib.ExitStack() as stack:
        if folder is None:
            folder = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="sumo-vring-cwd-")))
        stack.enter_context(contextlib.chdir(folder))
        yield


#: the colour of a derived CAV vType (RGBA)
DERIVED_CAV_COLOUR = (255, 0, 0, 255)


def vtype_index(types) -> dict[str, int]:
    """SUMO vType -> index of its [[types]] entry: every member of an entry naming a vTypeDistribution, and
    an entry naming the vType itself (which wins over its distribution's)."""
    out: dict[str, int] = {}
    for i, t in enumerate(types):
        for m in t.members:
            out.setdefault(m, i)
    for i, t in enumerate(types):
        if t.vtype:
            out[t.vtype] = i
    return out


@dataclasses.dataclass
class Driven:
    """One step of the driven vehicles (indices into the present ones: ``drv``): ids, slots, lanes ([] when not
    read), leaders ("" none), headways h [m], commands u [m/s^2], realised accelerations [m/s^2], modes (codes
    into the rows' table: ``OpenLoop.recorder.modes``), and the speeds to set [m/s]."""

    d_ids: list[str]
    d_slots: np.ndarray
    lanes: list[str]
    leaders: tuple[str, ...]
    h: np.ndarray
    u: np.ndarray
    a_real: np.ndarray
    mode: np.ndarray
    v_next: np.ndarray


class OpenLoop:
    """One open run over libsumo (see the module docstring)."""

    def __init__(self, sc: OpenScenario, *, api: Any = None, record: bool = True, time_steps: bool = False):
        if api is None:
            import libsumo as api
        self.api, self.sc, self.record, self.time_steps = api, sc, record, time_steps
        self.dt = sc.step
        self.types = sc.types
        self.by_vtype = vtype_index(sc.types)
        self.by_id = {vid: i for i, t in enumerate(sc.types) for vid in t.ids}
        self.cav_index = next((i for i, t in enumerate(sc.types) if t.role == "CAV"), None)
        self.rng = np.random.default_rng(sc.roles.seed) if sc.roles is not None else None
        delays = [t.law.delay for t in sc.types if t.law is not None] or [self.dt]
        self.slots = Slots(256, max(delays), self.dt)
        self.lead_accel = sc.lead.accel_series(sc.n_steps + 2, self.dt)
        self.multi_ahead = any(t.law is not None and t.law.n_ahead > 1 for t in sc.types)
        self.walks_behind = any(t.law is not None and t.law.n_connected and t.connected.behind for t in sc.types)
        self.masked: dict[tuple[int, tuple[bool, ...]], Any] = {}
        self.states: dict[int, np.ndarray] = {}           # per stateful type: its state rows by slot
        self.len_gap: dict[str, tuple[float, float]] = {}   # minGap, length per vehicle in the network
        self.lengths = Lengths(api)                          # length per vehicle [m]
        self.edge_of = EdgeOf(api)
        self.roles = np.array([t.role for t in sc.types] + [""], dtype=object)   # by type index (-1: "")
        # by type index: whether its law feeds back the acceleration ahead (gamma != 0)
        self.feedback = np.array([t.law is not None and reads_accel_ahead(t.law) for t in sc.types], dtype=bool)
        self._fn = SumoCalls(api)
        self.capped: dict[tuple[int, float], Any] = {}    # (type, v_max) -> its law with that v_max
        self.vtype_speed: dict[str, float] = {}           # vType -> maxSpeed
        self.speed_capped = np.array([t.law is not None and t.speed_limit == "lane" for t in sc.types] + [False])
        self.record_all = sc.record == "all"
        self.walks = Walks(self._fn, self.len_gap)   # this step's leader and follower walks (the adapter's)
        # per type index: headway_transition T [s] (0: off), and this step's headways for the laws (None: h)
        self.tau = np.array([t.headway_transition for t in sc.types] + [0.0], dtype=float)
        self.h_law: np.ndarray | None = None
        self.conn_k: dict[str, int] = {}          # per vehicle with connected terms: the last step counted
        self.conn_time: dict[str, float] = {}     # ... and its time with them in the network [s]
        self.lane_leaders = True   # leaders from the lanes' lists (adapter: Walks.leaders); set at start
        self.partners = Partners(RoadBehind(api, self._fn, self.walks.position, lambda: self.walks.lane_of,
                                            self.edge_of, self.walks.positions), self._lane_walk, self._is_cav,
                                 lambda: self.index, self.lengths.__getitem__)

    def _lane_walk(self, vid: str, positions: tuple[int, ...], last: int, rng: float, look: float) -> list[str]:
        return self._behind(vid, positions, last, rng, look, self.walks.follow_cache.setdefault(look, {}))

    def _is_cav(self, vid: str) -> bool:
        i = self.index.get(vid)
        return i is not None and self.roles[self.slots.type[self.slot_list[i]]] == "CAV"

    # ------------------------------------------------------------------------------------------------------
    def _classify(self, vid: str, vtype: str) -> int:
        """The [[types]] index of a departing vehicle (-1: none): by id, else by its vType (a distribution's
        member belongs to the distribution's entry unless it has its own); with ``[roles]`` an HV/CHV becomes a
        CAV with its vType's rate (one seeded draw per departing vehicle of such a type) and gets the CAV vType
        (the declared one, or the copy of its own vType derived at start: :meth:`_derive_cav_types`)."""
        i = self.by_id.get(vid, self.by_vtype.get(vtype, -1))
        if self.rng is not None and i >= 0 and self.types[i].role in ("HV", "CHV") and not self.types[i].ids:
            if self.rng.random() < self.sc.roles.rate(vtype, self.types[i].vtype):
                i = self.cav_index
                self.api.vehicle.setType(vid, self.sc.derived_cav.get(vtype, self.types[i].vtype))
        return i

    def _derive_cav_types(self) -> None:
        """The CAV vTypes the SUMO files do not declare: a copy of each convertible human vType under its
        derived id (``sc.derived_cav``), coloured red so that sumo-gui tells them apart."""
        for human, cav in self.sc.derived_cav.items():
            self.api.vehicletype.copy(human, cav)
            self.api.vehicletype.setColor(cav, DERIVED_CAV_COLOUR)

    def _depart(self, vid: str, k: int, t: float) -> None:
        api, sl = self.api, self.slots
        j = sl.take()
        vtype = api.vehicle.getTypeID(vid)
        ti = self._classify(vid, vtype)
        vtype = api.vehicle.getTypeID(vid)
        sl.type[j], sl.k_dep[j], sl.t_dep[j] = ti, k, t
        sl.min_gap[j], sl.length[j] = api.vehicle.getMinGap(vid), api.vehicle.getLength(vid)
        self.len_gap[vid] = (float(sl.min_gap[j]), float(sl.length[j]))
        self.lengths[vid] = float(sl.length[j])
        sl.w[j] = 0.0
        sl.odo0[j] = sl.odo_last[j] = api.vehicle.getDistance(vid)
        sl.s0[j] = api.vehicle.getLanePosition(vid) - sl.length[j]
        sl.v_prev[j] = sl.v_cmd[j] = api.vehicle.getSpeed(vid)
        typ = self.types[ti] if ti >= 0 else None
        sl.driven[j] = typ is not None and typ.driven
        if sl.driven[j]:
            sl.a_min[j], sl.a_max[j] = typ.body.a_min, typ.body.a_max
            api.vehicle.setSpeedMode(vid, SPEED_MODE_SAFE if typ.safety == "sumo" else SPEED_MODE_FREE)
            if typ.lane_change == "off":
                api.vehicle.setLaneChangeMode(vid, 0)
            delay = typ.law.delay if typ.law is not None else self.dt
            d, f = split_delay(np.array([delay]), self.dt)
            sl.delay.d[j], sl.delay.f[j] = d[0], f[0]
            self.new.append(j)
        self.vtype_of[vid] = vtype
        self.all_vtypes[vid] = vtype
        sl.id_code[j], sl.vtype_code[j] = self.recorder.ids[vid], self.recorder.vtypes[vtype]
        sl.sent[j] = np.nan   # no setSpeed yet
        if sl.driven[j]:
            top = self.vtype_speed.get(vtype)
            if top is None:
                top = self.vtype_speed[vtype] = api.vehicletype.getMaxSpeed(vtype)
            sl.top_speed[j] = top   # its vType's maxSpeed
        if vtype not in self.stats:
            self.stats[vtype] = TypeStats(mass=api.vehicletype.getMass(vtype))
        self.stats[vtype].vehicles += 1
        self.index[vid] = len(self.ids)
        self.ids.append(vid)
        self.slot_list.append(j)

    def _arrive(self, vid: str, t: float) -> bool:
        """Close an arrived vehicle's totals and free its slot (the caller drops it from ids and index)."""
        i = self.index.get(vid)
        if i is None:
            return False
        j = self.slot_list[i]
        st = self.stats[self.vtype_of.pop(vid)]
        st.arrived += 1
        st.travel_time += t - self.slots.t_dep[j]
        st.travel_times.append(t - self.slots.t_dep[j])
        self._close_vehicle(j, st, t)
        self.slots.type[j] = -1
        self.slots.driven[j] = False
        self.slots.free.append(j)
        self.len_gap.pop(vid, None)
        self.lengths.pop(vid, None)
        self.partners.forget(vid)
        return True

    def _drop(self, gone: set[str]) -> None:
        """Remove arrived vehicles from ids / slot_list (order kept) and rebuild the index once."""
        keep = [x not in gone for x in self.ids]
        self.ids = list(compress(self.ids, keep))
        self.slot_list = list(compress(self.slot_list, keep))
        self.index = dict(zip(self.ids, range(len(self.ids))))

    def _close_vehicle(self, j: int, st: TypeStats, t: float) -> None:
        sl = self.slots
        st.energy += sl.w[j]
        st.distance += sl.odo_last[j] - sl.odo0[j]
        st.time_in_net += t - sl.t_dep[j]

    # ------------------------------------------------------------------------------------------------------
    def _behind(self, vid: str, positions: tuple[int, ...], last: int, rng: float, look: float,
                cache: dict[str, tuple[str, float]]) -> list[str]:
        """The lane rule's walk behind ``vid``: :meth:`sumo_vring.engines.adapter.Walks.followers`."""
        return self.walks.followers(vid, positions, last, rng, look, cache)

    def _further_ahead(self, d_ids: list[str], sel: np.ndarray, h: np.ndarray, v: np.ndarray, own: np.ndarray,
                       n_ahead: int) -> list[np.ndarray]:
        """Speeds of the 2nd..n_ahead-th vehicles ahead of the driven vehicles ``sel``: the leader chain
        (leader of the leader ...) while the rear of the m-th one is within LOOKAHEAD of the own front; one
        that does not exist there counts at the vehicle's own speed (its speed term vanishes, as for the
        nearest on a free road)."""
        out = np.repeat(own[None, :], n_ahead - 1, axis=0)
        index = self.index
        for r, i in enumerate(sel):
            if h[i] >= LOOKAHEAD:
                continue
            for m, nxt in enumerate(self.walks.further_ahead(d_ids[i], h[i], n_ahead - 1, LOOKAHEAD)):
                j = index.get(nxt)
                out[m, r] = v[j] if j is not None else self._fn.get_speed(nxt)
        return list(out)

    def _headway_for_laws(self, k: int, d_slots: np.ndarray, h: np.ndarray, vd: np.ndarray,
                          v_ahead: np.ndarray) -> np.ndarray | None:
        """The headways the laws read this step: h, with each jump of a type with ``headway_transition`` > 0
        absorbed as :mod:`sumo_vring.open.cut_in` says (None when no such vehicle is driven)."""
        sl = self.slots
        tau = self.tau[sl.type[d_slots]]
        on = np.flatnonzero(tau > 0)
        out = None
        if on.size:
            js = d_slots[on]
            h_law, e = transition(h[on], sl.h_prev[js], sl.dv_prev[js], sl.h_off[js], sl.k_dep[js] == k, self.dt,
                                  tau[on])
            sl.h_off[js] = e
            out = h.copy()
            out[on] = h_law
            sl.h_prev[js], sl.dv_prev[js] = h[on], v_ahead[on] - vd[on]
        return out

    def _law_for(self, ti: int, live: tuple[bool, ...], base: Any = None):
        law = self.types[ti].law if base is None else base
        key = (ti, law.policy.v_max, live)
        if key not in self.masked:
            self.masked[key] = law if all(live) else registry.mask_behind(law, live)
        return self.masked[key]

    # ------------------------------------------------------------------------------------------------------
    def _speed_caps(self, d_slots: np.ndarray, lanes: list[str]) -> np.ndarray:
        """Each driven vehicle's speed limit [m/s]: the smaller of its lane's (``lane.getMaxSpeed``, once per
        lane and step) and its vType's maxSpeed (read at its departure)."""
        get = self.api.lane.getMaxSpeed
        lane_speed = {lane: (get(lane) if lane else np.inf) for lane in set(lanes)}
        return np.minimum(np.fromiter(map(lane_speed.__getitem__, lanes), float, len(lanes)),
                          self.slots.top_speed[d_slots])

    def _capped_law(self, ti: int, v_max: float):
        """Type ``ti``'s law with the range policy's v_max lowered to ``v_max`` (a constant set speed v_ref
        above it too), built once per (type, v_max)."""
        key = (ti, v_max)
        law = self.capped.get(key)
        if law is None:
            base = self.types[ti].law
            changes: dict[str, Any] = {"policy": dataclasses.replace(base.policy, v_max=v_max)}
            if getattr(base, "v_ref", None) is not None and base.v_ref > v_max:
                changes["v_ref"] = v_max
            law = self.capped[key] = dataclasses.replace(base, **changes)
        return law

    def _drive_capped(self, k: int, t_: OpenType, ti: int, sel: np.ndarray, *rest: Any,
                      a1: np.ndarray | None = None) -> None:
        """:meth:`_drive` with ``speed_limit = "lane"``: the vehicles ``sel`` grouped by their v_max = min(the
        law's v_max, the lane's speed limit, the vType's maxSpeed), each group with its law at that v_max."""
        if not self.speed_capped[ti]:
            self._drive(k, t_, ti, sel, *rest, a1)
            return
        own = t_.law.policy.v_max
        eff = np.minimum(self.caps[sel], own)
        if np.all(eff == own):
            self._drive(k, t_, ti, sel, *rest, a1)
            return
        for c in np.unique(eff):
            part = sel[eff == c]
            self._drive(k, t_, ti, part, *rest, a1, law=None if c == own else self._capped_law(ti, float(c)))

    def _drive(self, k: int, t_: OpenType, ti: int, sel: np.ndarray, d_ids: list[str], d_slots: np.ndarray,
               v: np.ndarray, vd: np.ndarray, h: np.ndarray, v_ahead: np.ndarray, u: np.ndarray,
               mode: np.ndarray, missing: dict[str, float], a1: np.ndarray | None = None, law: Any = None) -> None:
        """u of the driven vehicles ``sel`` (indices into the driven arrays) of type ``ti``: their law once per
        group of vehicles that share the live pattern of their connected vehicles behind (the fallback for
        the missing ones, see the module docstring) and, for a law with a state, their departure step (one
        state array per such cohort, initialised together and updated together as in the closed loop).
        ``a1``: the acceleration of each driven vehicle's leader over the coming step, for a law with
        acceleration feedback (``a_ahead``; None: none read). ``law``: the type's law with a lower v_max
        (:meth:`_drive_capped`), else its own."""
        law0 = t_.law if law is None else law
        own = vd[sel]
        h_in = h if self.h_law is None else self.h_law   # the laws' headways (cut_in.py); h for the walks
        n_ahead = law0.n_ahead
        va = [] if n_ahead == 0 else [v_ahead[sel]]
        if n_ahead > 1:
            va += self._further_ahead(d_ids, sel, h, v, own, n_ahead)
        vb: list[np.ndarray] = []
        live = None
        c = t_.connected
        if law0.n_connected:
            if c.behind:   # chosen by c.pick, followed by id with c.follow (open/partners.py)
                look = c.range if np.isfinite(c.range) else RANGE_MAX
                partners = [self.partners.of(k, vid, c, look) for vid in items_at(d_ids, sel)]
            else:
                partners = [[p if p in self.index else "" for p in c.ids] for i in sel]
            flat = [p for ps in partners for p in ps]   # "" (none) is not in the index: -1
            j = np.fromiter(map(self.index.get, flat, repeat(-1)), int, len(flat)).reshape(sel.size, -1)
            live = j >= 0
            vb = list(np.where(live, v[j], own[:, None]).T)
        stateful = registry.info(law0).stateful
        if not stateful and (live is None or live.all()):   # the common case: one call
            fb = {} if a1 is None else {"a_ahead": [a1[sel]]}
            u[d_slots[sel]] = law0.accel(h_in[sel], own, va, vb, **fb)
            mode[sel] = self.recorder.modes[t_.law_name]
            if live is not None:
                self._count_connected(k, d_ids, sel, missing)
            return
        labels = np.zeros(sel.size, dtype=np.int64)
        rows = None
        if live is not None:
            if live.shape[1] <= 62:   # each pattern as one integer, column 0 the top bit (the rows' order)
                codes = live.astype(np.int64) @ (np.int64(1) << np.arange(live.shape[1] - 1, -1, -1, dtype=np.int64))
                _, first, inverse = np.unique(codes, return_index=True, return_inverse=True)
                rows = live[first]
            else:
                rows, inverse = np.unique(live, axis=0, return_inverse=True)
            labels = inverse.ravel().astype(np.int64)
        slots = d_slots[sel]
        if stateful:
            cohorts, c_inv = np.unique(self.slots.k_dep[slots], return_inverse=True)
            labels = labels * cohorts.size + c_inv.ravel()
            states = self._state_table(ti)
        fallback = registry.info(law0).fallback
        for g in np.unique(labels):
            members = np.flatnonzero(labels == g)
            key = (True,) if rows is None else tuple(bool(x) for x in rows[g // (cohorts.size if stateful else 1)])
            law = law0 if rows is None else self._law_for(ti, key, law0)
            idx = sel[members]
            hm, vm = h_in[idx], own[members]
            vam = [x[members] for x in va]
            vbm_ = [x[members] for x in vb]
            fbm = {} if a1 is None else {"a_ahead": [a1[idx]]}
            if stateful:
                js = slots[members]
                if self.slots.k_dep[js[0]] == k:   # departed this step: the state from this first snapshot
                    states[js] = law.init_state(hm, vm, vam, self.dt)
                st = states[js]
                um = law.accel(hm, vm, vam, vbm_, state=st, **fbm)
                states[js] = law.update(st, hm, vm, vam, um, self.dt)
            else:
                um = law.accel(hm, vm, vam, vbm_, **fbm)
            u[d_slots[idx]] = um
            if rows is None:
                mode[idx] = self.recorder.modes[t_.law_name]
                continue
            mode[idx] = self.recorder.modes[t_.law_name if all(key) else (fallback if not any(key) else "partial")]
            if not all(key):
                for i in idx:
                    missing[d_ids[i]] = missing.get(d_ids[i], 0.0) + self.dt
        if live is not None:
            self._count_connected(k, d_ids, sel, missing)

    def _count_connected(self, k: int, d_ids: list[str], sel: np.ndarray, missing: dict[str, float]) -> None:
        """connected_time_s of the driven vehicles ``sel`` with connected terms grows by dt (once per vehicle
        and step: the hold call may drive one twice), and each has an entry in feedback_missing_s."""
        seen, timed, dt = self.conn_k, self.conn_time, self.dt
        for i in sel.tolist():
            vid = d_ids[i]
            missing.setdefault(vid, 0.0)
            if seen.get(vid) != k:
                seen[vid] = k
                timed[vid] = timed.get(vid, 0.0) + dt

    def _hold_of_feedback(self, k: int, later: np.ndarray, d_typ: np.ndarray, d_slots: np.ndarray,
                          d_ids: list[str], v: np.ndarray, vd: np.ndarray, h: np.ndarray,
                          v_ahead: np.ndarray) -> dict[int, float]:
        """slot -> held command of the vehicles departing this step with ``history = "hold"`` whose law reads
        a_1: their law with a_1 = 0, as the closed mode's hold (decided from the first snapshot before any
        acceleration is known); their own command of this step then reads the realised a_1. (The laws with
        acceleration feedback carry no state, so this extra call changes nothing else.)"""
        new = np.zeros(self.slots.cap, dtype=bool)
        new[self.new] = True
        out: dict[int, float] = {}
        zero_a = np.zeros(d_typ.size)
        for ti in later:
            if self.types[ti].history != "hold":
                continue
            sel = np.flatnonzero((d_typ == ti) & new[d_slots])
            if sel.size:
                u_h = np.zeros(self.slots.cap)
                self._drive_capped(k, self.types[ti], ti, sel, d_ids, d_slots, v, vd, h, v_ahead, u_h,
                                   np.empty(d_typ.size, dtype=np.int64), {}, a1=zero_a)
                out.update(zip(d_slots[sel].tolist(), u_h[d_slots[sel]].tolist()))
        return out

    def _leader_accel(self, drv: np.ndarray, n: int, j_ahead: np.ndarray, has: np.ndarray, lids,
                      a_real: np.ndarray) -> np.ndarray:
        """a_1 of every driven vehicle: its leader's realised acceleration over the coming step if we drive the
        leader (``a_real``, by the leaders' indices), SUMO's ``getAcceleration`` of a leader we do not drive
        (once per leader and step), 0 with no leader within LOOKAHEAD."""
        m = drv.size
        pos = np.full(n + 1, -1)     # index among the present vehicles -> among the driven ones (-1: not driven)
        pos[drv] = np.arange(m)
        p = pos[j_ahead]             # j_ahead = -1 (not listed) reads pos[n] = -1
        a1 = np.where(has & (p >= 0), a_real[p], 0.0)
        other = np.flatnonzero(has & (p < 0))
        if other.size:
            got: dict[str, float] = {}
            for i in other:
                lid = lids[i]
                x = got.get(lid)
                if x is None:
                    x = got[lid] = self._fn.get_accel(lid)
                a1[i] = x
        return a1

    def _state_table(self, ti: int) -> np.ndarray:
        """The state rows of type ``ti``'s stateful law, one per slot (grown with the slots)."""
        table = self.states.get(ti)
        cap = self.slots.cap
        if table is None or table.shape[0] < cap:
            shape = self.types[ti].law.init_state(np.zeros(1), np.zeros(1), [np.zeros(1)] * self.types[ti].law.n_ahead,
                                                  self.dt).shape[1:]
            new = np.zeros((cap,) + shape)
            if table is not None:
                new[: table.shape[0]] = table
            self.states[ti] = table = new
        return table

    def _totals(self, k: int, ids: list[str], slots: np.ndarray, v: np.ndarray, driven: bool) -> None:
        """Totals of every present vehicle: energy of the step just done (measured speeds), stops, clamps
        (``driven``: whether any present vehicle is driven; none, none clamped)."""
        sl, dt = self.slots, self.dt
        v0 = sl.v_prev[slots]
        fresh = sl.k_dep[slots] == k
        w_inc = self.sc.energy.step_energy(v0, v, (v - v0) / dt, dt)
        sl.w[slots] += np.where(fresh, 0.0, w_inc)
        stopped = (v < STOP_SPEED) & (v0 >= STOP_SPEED) & ~fresh
        if not driven:
            for i in np.flatnonzero(stopped):
                self.stats[self.vtype_of[ids[i]]].stops += 1
            return
        clamped = sl.driven[slots] & ~fresh & (np.abs(v - sl.v_cmd[slots]) > CLAMP_TOL)
        for i in np.flatnonzero(stopped | clamped):
            st = self.stats[self.vtype_of[ids[i]]]
            st.stops += int(stopped[i])
            st.clamped_steps += int(clamped[i])

    def _drive_step(self, k: int, ids: list[str], slots: np.ndarray, v: np.ndarray, drv: np.ndarray,
                    missing: dict[str, float]) -> Driven:
        """Steps 3-5 of the module docstring for the driven vehicles ``drv`` (indices into ``ids``, not empty)."""
        sl, fn, dt = self.slots, self._fn, self.dt
        n = len(ids)
        d_ids = items_at(ids, drv)
        d_slots = slots[drv]
        m = drv.size
        capping = bool(self.speed_capped[sl.type[d_slots]].any())
        lanes = self.walks.lanes(d_ids) if self.record or capping else []
        if capping:
            self.caps = self._speed_caps(d_slots, lanes)
        # every driven vehicle's leader once (kept for the walks of laws reading several ahead)
        self.walks.lane_of = dict(zip(d_ids, lanes)) if self.walks_behind else {}
        if lanes and self.lane_leaders:
            got = self.walks.leaders(d_ids, lanes, sl.min_gap[d_slots], sl.length[d_slots], LOOKAHEAD,
                                     row=self.index if m == n else None)   # every vehicle driven: ids' index
            lids, gaps, rows = got
            if self.multi_ahead:
                self.walks.lead_cache = dict(zip(d_ids, got.pairs()))
        else:
            leaders = list(map(fn.get_leader, d_ids, repeat(LOOKAHEAD, m)))
            if self.multi_ahead:
                self.walks.lead_cache = dict(zip(d_ids, leaders))
            lids, gaps = zip(*leaders)
            gaps, rows = np.array(gaps, dtype=float), np.full(m, -1)
        vd = v[drv]
        # each leader's index among the present vehicles (-1: none, or not listed): a driven leader's is its
        # row's, the others' asked of the index
        j_ahead = np.where(rows >= 0, drv[rows], -1)
        has = rows >= 0
        for i in np.flatnonzero(~has):
            if lids[i]:
                has[i] = True
                j_ahead[i] = self.index.get(lids[i], -1)
        h = np.where(has, headway(gaps, sl.min_gap[d_slots]), LOOKAHEAD)
        v_ahead = np.where(has, v[j_ahead], vd)
        for i in np.flatnonzero(has & (j_ahead < 0)):   # a leader not (yet) listed: ask SUMO
            v_ahead[i] = fn.get_speed(lids[i])
        self.h_law = self._headway_for_laws(k, d_slots, h, vd, v_ahead) if self.tau.any() else None
        u = np.zeros(sl.cap)
        mode = np.empty(m, dtype=np.int64)
        d_typ = sl.type[d_slots]
        prescribed = np.zeros(m, dtype=bool)
        present = np.unique(d_typ)
        later = present[self.feedback[present]]   # laws reading a_1: after the realised accelerations
        for ti in present[~self.feedback[present]]:
            t_ = self.types[ti]
            sel = np.flatnonzero(d_typ == ti)
            if t_.law is None:   # the prescribed lead
                prescribed[sel] = True
                mode[sel] = self.recorder.modes["prescribed"]
                continue
            self._drive_capped(k, t_, ti, sel, d_ids, d_slots, v, vd, h, v_ahead, u, mode, missing)
        if self.new:   # history of a new delay-line column
            held = (self._hold_of_feedback(k, later, d_typ, d_slots, d_ids, v, vd, h, v_ahead)
                    if later.size else {})
            for j in self.new:
                sl.delay.buffer[:, j] = held.get(j, u[j]) if self.types[sl.type[j]].history == "hold" else 0.0
        # the realised accelerations over [t_k, t_k+1): known before the commands (every delay >= 1 step)
        a = saturate(sl.delay.upcoming(d_slots), sl.a_min[d_slots], sl.a_max[d_slots])
        if prescribed.any():
            k_local = k - sl.k_dep[d_slots[prescribed]]
            a[prescribed] = self.lead_accel[k_local]
        v_free = vd + a * dt
        v_next = np.where(v_free < 0.0, 0.0, v_free)
        a_real = np.where(v_free < 0.0, -vd / dt, a)
        if later.size:
            a1 = self._leader_accel(drv, n, j_ahead, has, lids, a_real)
            for ti in later:
                sel = np.flatnonzero(d_typ == ti)
                self._drive_capped(k, self.types[ti], ti, sel, d_ids, d_slots, v, vd, h, v_ahead, u,
                                   mode, missing, a1=a1)
        sl.delay.push(u)
        if prescribed.any():
            u[d_slots[prescribed]] = a[prescribed]
        return Driven(d_ids, d_slots, lanes, lids, h, u[d_slots], a_real, mode, v_next)

    def _record(self, t: float, ids: list[str], slots: np.ndarray, v: np.ndarray, odo: np.ndarray, drv: np.ndarray,
                listed: np.ndarray, step: Driven | None) -> None:
        """This step's rows of the vehicles ``listed`` (indices into ``ids``; the driven ones ``drv``), texts as
        codes (:class:`sumo_vring.open.rows.RowRecorder`)."""
        sl, n, rec = self.slots, len(ids), self.recorder
        ls = slots[listed]
        if step is None:   # nothing driven: every row SUMO's, its lane from the lanes' lists
            lanes = rec.lanes.of(self.walks.lanes(items_at(ids, listed)))
            nan = np.full(listed.size, np.nan)
            speed, u, a, h = v[listed], nan, nan, nan
            mode = np.full(listed.size, rec.modes["sumo"], dtype=np.int64)
        else:
            u_all = np.full(n, np.nan)
            a_all = np.full(n, np.nan)
            h_all = np.full(n, np.nan)
            mode_all = np.full(n, rec.modes["sumo"], dtype=np.int64)
            lane_all = np.full(n, rec.lanes[""], dtype=np.int64)
            u_all[drv], a_all[drv], h_all[drv] = step.u, step.a_real, step.h
            h_all[drv[step.h >= LOOKAHEAD]] = np.nan
            mode_all[drv] = step.mode
            if step.lanes:   # read whenever rows are recorded
                lane_all[drv] = rec.lanes.of(step.lanes)
            und = listed[~sl.driven[ls]]
            if und.size:
                lane_all[und] = rec.lanes.of(self.walks.lanes(items_at(ids, und)))
            lanes = lane_all[listed]
            speed, u, a, h, mode = v[listed], u_all[listed], a_all[listed], h_all[listed], mode_all[listed]
        rec.add(time=np.full(listed.size, t), id=sl.id_code[ls], role=sl.type[ls], vtype=sl.vtype_code[ls],
                position=sl.s0[ls] + odo[listed] - sl.odo0[ls], speed=speed, accel_cmd=u, accel=a, headway=h,
                mode=mode, energy=sl.w[ls], lane=lanes, edge=rec.edge_codes(lanes))

    def _send(self, step: Driven) -> None:
        """setSpeed(v + a dt) of the driven vehicles whose command changed (SUMO keeps a speed set: the adapter's
        quirks)."""
        sl = self.slots
        sl.v_cmd[step.d_slots] = step.v_next
        changed = np.flatnonzero(step.v_next != sl.sent[step.d_slots])
        if changed.size:
            sl.sent[step.d_slots[changed]] = step.v_next[changed]
            deque(map(self._fn.set_speed, items_at(step.d_ids, changed), step.v_next[changed].tolist()), maxlen=0)

    def _sumo_failed(self, exc: BaseException, when: str) -> BaseException:
        """SUMO's error as one line naming the file and element (exit 2; the run folder is removed)."""
        if not is_sumo_error(exc):
            return exc
        return sumo_error(self.sc.sumo, exc, when, self._printed())

    def _printed(self) -> str:
        return printed_so_far(self.stderr)

    def run(self, cmd: list[str], cwd: Path | None = None) -> OpenResult:
        """Start SUMO with ``cmd``, step it ``sc.n_steps`` times, close it; SUMO's start and insertion errors
        are one-line ScenarioErrors naming the file and element (:func:`sumo_error`). ``cwd``: the working
        directory while SUMO runs, where it writes the files no option names (the SSM device's per-vehicle
        files without ``device.ssm.file``): the run folder; None: a temporary folder, removed after."""
        sc = self.sc
        res = OpenResult(sc, sumo_args=cmd[1:])
        self.cmd = cmd
        self.ids: list[str] = []
        self.slot_list: list[int] = []
        self.index: dict[str, int] = {}
        self.vtype_of: dict[str, str] = {}
        self.all_vtypes: dict[str, str] = {}
        self.stats: dict[str, TypeStats] = res.types
        self.new: list[int] = []
        missing = res.feedback_missing_s
        self.recorder = RowRecorder(self.roles.tolist(), self.edge_of)
        K = sc.n_steps
        step_times = np.zeros(K) if self.time_steps else None
        sumo_times = np.zeros(K)
        counts = np.zeros(K, dtype=int)
        with captured_stderr() as self.stderr, working_directory(cwd):
            return self._run(cmd, res, missing, K, step_times, sumo_times, counts)

    def _run(self, cmd, res, missing, K, step_times, sumo_times, counts) -> OpenResult:
        api, sc, dt, sl, fn = self.api, self.sc, self.dt, self.slots, self._fn
        started = _time.perf_counter()
        when = "at start"
        try:
            api.start(cmd)
        except Exception as exc:
            raise self._sumo_failed(exc, when) from None
        try:
            refuse_start_errors(self.sc.sumo, self.stderr, when)
            self._derive_cav_types()
            self.lane_leaders = not lateral_resolution(api)
            self.walks.all_lanes = tuple(api.lane.getIDList())
            when = "at the first step"
            api.simulationStep()
            when = "during the run"
            t_begin = sc.begin
            slots: np.ndarray | None = None
            for k in range(K):
                tick = _time.perf_counter()
                t = t_begin + k * dt
                gone = {vid for vid in fn.arrived() if self._arrive(vid, t)}
                if gone:
                    self._drop(gone)
                self.new = []
                departed = fn.departed()
                for vid in departed:
                    self._depart(vid, k, t)
                res.teleports += fn.teleports()
                res.max_vehicles = max(res.max_vehicles, len(self.ids))
                counts[k] = len(self.ids)
                ids = self.ids
                n = len(ids)
                if gone or departed or slots is None:   # the present vehicles' slots, driven ones among them
                    slots = np.array(self.slot_list, dtype=int)
                    drv = np.flatnonzero(sl.driven[slots])
                v = np.fromiter(map(fn.get_speed, ids), float, n)
                odo = np.fromiter(map(fn.get_distance, ids), float, n)
                if k > 0 and n:
                    self._totals(k, ids, slots, v, bool(drv.size))
                sl.v_prev[slots] = v
                sl.odo_last[slots] = odo
                self.walks.new_step({}, {})
                step = self._drive_step(k, ids, slots, v, drv, missing) if drv.size else None
                if self.record:
                    listed = np.arange(n) if self.record_all else drv
                    if listed.size:
                        self._record(t, ids, slots, v, odo, drv, listed, step)
                hit = np.flatnonzero(step.h <= 0.0) if step is not None else ()
                sumo_hits = fn.colliding()
                if len(hit) or sumo_hits:
                    for i in hit:
                        res.collisions.append(collision_record(
                            k, dt, step.d_ids[i], step.leaders[i], step.h[i], t0=t_begin))
                    for vid in sumo_hits:
                        if vid not in {c["vehicle"] for c in res.collisions}:
                            res.collisions.append(collision_record(k, dt, vid, "", None, t0=t_begin))
                    res.status = "collision"
                res.steps_run = k + 1
                if k == K - 1 or res.status != "ok":
                    if step_times is not None:
                        step_times[k] = _time.perf_counter() - tick
                    break
                if step is not None:
                    self._send(step)
                # time in the network over the coming step, distance: from the odometers at the end
                tick2 = _time.perf_counter()
                api.simulationStep()
                if step_times is not None:   # the whole step: ours and SUMO's
                    done = _time.perf_counter()
                    step_times[k] = done - tick
                    sumo_times[k] = done - tick2
            t_end = t_begin + (res.steps_run - 1) * dt
            for vid in list(self.ids):   # vehicles still in the network: their totals so far
                j = self.slot_list[self.index[vid]]
                self._close_vehicle(j, self.stats[self.vtype_of[vid]], t_end)
        except Exception as exc:
            if is_sumo_error(exc):
                raise self._sumo_failed(exc, when) from None
            raise
        finally:
            try:
                api.close()
            except Exception:   # SUMO already closed itself after a fatal error
                pass
        res.vehicle_types = self.all_vtypes
        res.connected_time_s = dict(self.conn_time)
        res.wall_time = _time.perf_counter() - started
        if step_times is not None:
            res.step_times = step_times[: res.steps_run]
            res.sumo_step_times = sumo_times[: res.steps_run]
            res.vehicle_counts = counts[: res.steps_run]
        if self.record:
            res.rows = self.recorder.rows()
        return res
