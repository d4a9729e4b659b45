"""The SUMO side of the co-simulation: the only module that imports libsumo (or traci).

SUMO runs headless with the ballistic update, teleporting off and collisions only reported. Each
controlled vehicle has speed mode 0 and lane-change mode 0, so SUMO's own car following and lane changing
never act, on internal junction lanes too; every step we set the speed that eq. (dyn) gives,
v_{k+1} = v_k + a_k dt, and SUMO moves the vehicle by dt (v_k + v_{k+1}) / 2.

Data crosses the boundary once per step in each direction, and only what SUMO decides. Through libsumo
(an in-process call costs well under a microsecond) the odometers are read with the raw getter
``_libsumo.vehicle_getDistance`` mapped over all ids (~0.2 us a call; the ``libsumo.vehicle`` wrappers
double that, and subscriptions measured slower still and slow down ``simulationStep``), and the speeds go
back with the raw ``vehicle_setSpeed``, only where they changed: a speed set stays in force until the next
``setSpeed`` (a vehicle at equilibrium, a = 0 exactly, needs no new command; ``resend=True`` sends every
speed every step, the worst case, for benchmarks). Speeds are not read back: with speed mode 0 SUMO applies
the commanded speed exactly (measured: bit for bit), so the speed of step k + 1 is the one commanded at step k.
Every ``verify_every`` steps (default :data:`VERIFY_EVERY`; 1 = every step) the engine reads SUMO's
speeds anyway and raises :class:`SumoDivergence` if one differs from the command by more than
:data:`SPEED_TOLERANCE`. Through TraCI (a socket round trip per call) one ``getAllSubscriptionResults()``
fetches speeds and odometers together, and the speeds read are used.

Controlled vehicles get an ``actionStepLength`` of :data:`ACTION_STEP` (1 s): SUMO then computes its own
car following for them (which speed mode 0 overrides anyway) once a second instead of every step, while our
``setSpeed`` still acts every step. Not longer: the action step also renews a vehicle's plan of the lanes
ahead, and with an action step longer than the run a ring vehicle stopped dead at the end of its planned
lanes after ~200 m (caught by the speed check). On the 1000-vehicle benchmark roads this cuts SUMO's share
of a step by half or more (docs/benchmarks.md).

SUMO's quirks (getLeader's gap without minGap, odometers and front bumpers, setSpeed persisting, vehicles
appearing after the first step, the raw getters) are listed once, in :mod:`sumo_vring.engines.adapter`, whose
:class:`~sumo_vring.engines.adapter.SumoCalls` both modes call.
"""

from __future__ import annotations

from collections import deque
from pathlib import Path
from typing import Any

import numpy as np

from sumo_vring.core.sumo_home import sumo_binary
from sumo_vring.engines.adapter import SumoCalls
from sumo_vring.core.errors import ScenarioError
from sumo_vring.engines.prepare import PreparedRun
from sumo_vring.engines.roads import locate
from sumo_vring.scenario import LANE_SPEED_MAX

ROLE_COLOURS = {"lead": (0, 0, 0, 255), "HV": (150, 150, 150, 255), "CHV": (220, 30, 30, 255),
                "AV": (40, 170, 60, 255), "CAV": (30, 80, 220, 255)}
#: speed cap written into the vehicle types so SUMO never clips our commands [m/s]
TYPE_MAX_SPEED = LANE_SPEED_MAX
#: steps between two checks that SUMO's speeds equal the commanded ones (libsumo; see the module docstring)
VERIFY_EVERY = 100
#: SUMO's action step for the controlled vehicles [s] (see the module docstring)
ACTION_STEP = 1.0
#: largest accepted difference between SUMO's speed and the commanded one [m/s] (measured: 0)
SPEED_TOLERANCE = 1e-9


class SumoDivergence(RuntimeError):
    """SUMO did not apply a commanded speed: the co-simulation no longer follows eq. (dyn)."""


def sumo_version() -> str:
    import libsumo
    return str(libsumo.getVersion()[1]) if hasattr(libsumo, "getVersion") else "unknown"


class SumoEngine:
    """Moves the chain in SUMO. ``api`` is the libsumo module (default) or traci (for --gui / comparison)."""

    def __init__(self, run: PreparedRun, *, api: Any = None, gui: bool = False,
                 fcd_file: Path | None = None, extra_args: tuple[str, ...] = (), verify_every: int = VERIFY_EVERY,
                 resend: bool = False):
        if api is None:
            import traci
            import libsumo
            api = traci if gui else libsumo
        if isinstance(verify_every, bool) or not isinstance(verify_every, int) or verify_every < 1:
            raise ValueError(f"verify_every = {verify_every!r}: must be an integer >= 1 (steps)")
        self.api = api
        self.verify_every, self.resend = verify_every, resend
        self.sent = 0   # speeds sent through setSpeed (for benchmarks)
        self.run = run
        self.sc, self.road, self.chain = run.scenario, run.road, run.chain
        self.gui, self.fcd_file, self.extra_args = gui, fcd_file, extra_args
        self.ids = list(run.scenario.ids)
        self._id_array = np.array(self.ids, dtype=object)
        self.s_start = np.zeros(run.chain.n)
        self.odo_start = np.zeros(run.chain.n)
        self._open = False
        c = api.constants
        self._vars = (c.VAR_SPEED, c.VAR_DISTANCE)
        self.subscribe = getattr(api, "__name__", "") != "libsumo"   # see the module docstring
        self.calls = calls = SumoCalls(api)                           # the raw getters/setters of libsumo
        self._get_distance, self._get_speed, self._set_speed = calls.get_distance, calls.get_speed, calls.set_speed
        self._step = calls.step
        self._v_cmd: np.ndarray | None = None   # the speeds commanded for this step (None: read them)
        self._k = 0

    # ------------------------------------------------------------------------------------------------------
    def command(self) -> list[str]:
        cmd = [sumo_binary(self.gui), "-n", str(self.road.net_file),
               "--step-length", repr(self.sc.step), "--step-method.ballistic", "true",
               "--time-to-teleport", "-1", "--collision.action", "warn", "--collision.check-junctions", "true",
               "--no-step-log", "true", "--seed", "0", "--default.speeddev", "0",
               "--max-depart-delay", "0", "--insertion-checks", "none"]
        if not self.gui:
            cmd += ["--no-warnings", "true"]
        else:
            cmd += ["--start", "--quit-on-end", "--delay", "20"]
        if self.fcd_file is not None:
            cmd += ["--fcd-output", str(self.fcd_file), "--device.fcd.period", repr(self.sc.step)]
        return cmd + list(self.extra_args)

    def start(self, s0: np.ndarray, v0: np.ndarray, *, takeover: bool = True) -> None:
        """Launch SUMO and insert every vehicle at rear position s0 and speed v0.

        ``takeover=False`` leaves the vehicles to SUMO's own car following (for benchmarks only).
        """
        self.api.start(self.command())
        self._open = True
        api, ring = self.api, self.road.ring
        shift = self.run.insert_shift
        edges = list(self.road.geometry.edges)
        laps = self.run.ring_laps()
        for i, (veh, s, v) in enumerate(zip(self.sc.vehicles, s0, v0)):
            front = s + veh.body.length + shift
            if ring:
                front %= self.road.length
            edge_index, pos = locate(self.road, front, veh.id)
            route = edges[edge_index:] + (edges[:edge_index] + edges[edge_index:]) * laps if ring else edges
            if ring:
                route = route + edges[:edge_index]
            rid, tid = f"r_{veh.id}", f"t_{veh.id}"
            api.route.add(rid, route)
            api.vehicletype.copy("DEFAULT_VEHTYPE", tid)
            api.vehicletype.setLength(tid, veh.body.length)
            api.vehicletype.setMaxSpeed(tid, TYPE_MAX_SPEED)
            api.vehicletype.setAccel(tid, max(veh.body.a_max, 0.1))
            api.vehicletype.setDecel(tid, veh.body.a_min)
            api.vehicletype.setEmergencyDecel(tid, max(veh.body.a_min, 9.0))
            api.vehicletype.setImperfection(tid, 0.0)
            api.vehicletype.setColor(tid, ROLE_COLOURS[veh.role])
            api.vehicle.add(veh.id, rid, typeID=tid, depart="now", departLane="0",
                            departPos=repr(float(pos)), departSpeed=repr(float(v)))
        api.simulationStep()
        present = set(api.vehicle.getIDList())
        missing = [i for i in self.ids if i not in present]
        if missing:
            self.close()
            raise ScenarioError(f"vehicles[{missing[0]}]: SUMO could not insert it at its equilibrium position "
                                f"(insertion refused): check the spacing and the road length")
        action_step = self.action_step_length()
        for vid in self.ids:
            if takeover:
                api.vehicle.setSpeedMode(vid, 0)
                api.vehicle.setLaneChangeMode(vid, 0)
                api.vehicle.setActionStepLength(vid, action_step, True)
            if self.subscribe:
                api.vehicle.subscribe(vid, self._vars)
        self.takeover = takeover
        self.s_start = np.zeros(len(self.ids))
        self._v_cmd, self._k = None, 0
        self.odo_start = self.read()[0]
        self.s_start = np.array(s0, dtype=float)

    def action_step_length(self) -> float:
        """SUMO action step of the controlled vehicles: :data:`ACTION_STEP` as a whole number of steps [s]."""
        return self.sc.step * max(1, round(ACTION_STEP / self.sc.step))

    # ------------------------------------------------------------------------------------------------------
    def read(self) -> tuple[np.ndarray, np.ndarray]:
        """Rear-bumper coordinates s [m] and speeds v [m/s] of every vehicle, in chain order.

        Through libsumo the speeds are the ones commanded by the last :meth:`advance` (SUMO applies them
        exactly), checked against SUMO's own every ``verify_every`` steps (see the module docstring)."""
        n = len(self.ids)
        try:
            if self.subscribe:
                results = self.api.vehicle.getAllSubscriptionResults()
                k_v, k_d = self._vars
                rows = [results[i] for i in self.ids]
                v = np.fromiter((r[k_v] for r in rows), float, n)
                odo = np.fromiter((r[k_d] for r in rows), float, n)
            else:
                odo = np.fromiter(map(self._get_distance, self.ids), float, n)
                v = self._v_cmd
                if v is None or self._k % self.verify_every == 0:
                    v = self._verified(v)
                v = v.copy()   # the caller's: the engine compares the next command with its own
        except (KeyError, self._error_types()) as exc:
            raise RuntimeError(f"a vehicle left the SUMO network: {exc}") from None
        return self.s_start + (odo - self.odo_start), v

    def _verified(self, v_cmd: np.ndarray | None) -> np.ndarray:
        """SUMO's speeds; SumoDivergence if they differ from the commanded ones (see the module docstring)."""
        v = np.fromiter(map(self._get_speed, self.ids), float, len(self.ids))
        if v_cmd is not None:
            diff = np.abs(v - v_cmd)
            worst = int(np.argmax(diff))
            if not diff[worst] <= SPEED_TOLERANCE:
                raise SumoDivergence(f"vehicles[{self.ids[worst]}]: SUMO's speed {float(v[worst])!r} m/s differs "
                                     f"from the commanded {float(v_cmd[worst])!r} m/s at t = {self._k * self.sc.step:g} s (by more "
                                     f"than {SPEED_TOLERANCE:g} m/s): SUMO no longer applies the commands")
            return v_cmd
        return v

    def _error_types(self):
        return getattr(self.api, "TraCIException", RuntimeError)

    def advance(self, s_next: np.ndarray, v_next: np.ndarray) -> None:
        """Command the speeds of the next step and let SUMO move (positions come from SUMO)."""
        v_next = np.array(v_next, dtype=float)   # our own copy: what SUMO drives at from now on
        if self._v_cmd is None or self.resend or self.subscribe:
            ids, speeds = self.ids, v_next.tolist()
        else:
            # the others keep the speed set before (see the module docstring)
            idx = (v_next != self._v_cmd).nonzero()[0]
            if idx.size == v_next.size:
                ids, speeds = self.ids, v_next.tolist()
            else:
                ids, speeds = self._id_array[idx].tolist(), v_next[idx].tolist()
        deque(map(self._set_speed, ids, speeds), maxlen=0)
        self.sent += len(ids)
        self._step()
        self._k += 1
        self._v_cmd = v_next if self.takeover else None

    def collisions(self) -> list[str]:
        return self.calls.colliding()

    def close(self) -> None:
        if self._open:
            self._open = False
            try:
                self.api.close()
            except Exception:  # SUMO already gone (e.g. the GUI window was closed)
                pass
