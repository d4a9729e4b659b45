"""The resolved vehicle chain: who follows whom, who is connected to whom, and the decide step.

Vehicles are indexed from the lead backwards (index 0 = the first vehicle listed). Positions s are the
rear-bumper odometer coordinate [m]; the headway is h_n = s_{n+1} - s_n - l_n (vehicle n+1 is ahead of n, i.e.
index j-1 ahead of index j). On a ring the vehicle ahead of index 0 is the last one, one lap further on.

A vehicle with ``headway_to = { vehicle, offset }`` measures h = s_vehicle + offset - s - l instead (a
virtual ring: the first vehicle of a straight road without a prescribed lead may close one through the
vehicles behind it), and the speeds its law reads are those of ``speeds_from`` (default: that vehicle and
the ones physically ahead of it; without ``headway_to``: the vehicles ahead).

:meth:`Chain.decide` turns one snapshot (h, v) into every vehicle's commanded acceleration u_n(t). It
calls each distinct law once with the arrays of all its vehicles, so the order of vehicles never matters
and a 1000-vehicle ring costs two law calls per step. It works on arrays of shape ``batch + (n,)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from controllers import registry
from controllers.base import reads_accel_ahead
from sumo_vring.model.dynamics import VehicleDynamics
from sumo_vring.model.stacking import signature, stack_members
from sumo_vring.core.errors import ScenarioError

if TYPE_CHECKING:
    from sumo_vring.scenario import Scenario

#: a ring's lap matches the requested one to this many metres (netconvert rounds to 0.01 m; see roads.py)
RING_LAP_TOLERANCE = 1e-3


@dataclass(frozen=True)
class LawGroup:
    """The vehicles sharing one law object, with the indices of their neighbours."""

    law: object
    members: np.ndarray          #: vehicle indices [k]
    ahead: np.ndarray            #: [n_ahead, k] indices of the vehicles ahead, nearest first
    behind: np.ndarray           #: [n_behind, k] indices of the connected vehicles behind


class Chain:
    """Index structure of a scenario on a road of known length (ring: lap length)."""

    def __init__(self, scenario: Scenario, lap_length: float | None = None):
        self.scenario = scenario
        self.n = len(scenario.vehicles)
        self.ring = scenario.network.is_ring
        if self.ring and lap_length is None:
            raise ValueError("Chain: a ring needs its lap length")
        self.lap = float(lap_length) if self.ring else 0.0
        veh = scenario.vehicles
        self.lengths = np.array([v.body.length for v in veh])
        self.a_min = np.array([v.body.a_min for v in veh])
        self.a_max = np.array([v.body.a_max for v in veh])
        self.delays = np.array([v.delay for v in veh])
        self.has_lead = not self.ring and veh[0].is_lead
        self.controlled = np.array([v.law is not None for v in veh])
        self.leader = (np.arange(self.n) - 1) % self.n           # index of the vehicle ahead
        self.wrap = np.zeros(self.n)                              # lap offset of the vehicle ahead
        if self.ring:
            self.wrap[0] = self.lap
        self._virtual_headways()
        self.groups = self._group_laws()
        self.init_vehicle_model([veh], [scenario.energy])

    def _virtual_headways(self) -> None:
        """headway_to: the vehicle's 'leader' is the named vehicle, ``offset`` metres further on."""
        ids = self.scenario.ids
        for i, x in enumerate(self.scenario.vehicles):
            if x.headway_to is not None:
                self.leader[i] = ids.index(x.headway_to.vehicle)
                self.wrap[..., i] = x.headway_to.offset

    def init_vehicle_model(self, rows, energies) -> None:
        """Per-vehicle arrays of the realised-acceleration model and of the delay-line history, from
        ``rows[r][j]``, the VehicleSpec of vehicle j in run r (one row: a single run, arrays [n]):
        ``dynamics`` (:class:`sumo_vring.model.dynamics.VehicleDynamics`) and ``hold`` (history = "hold"; None
        when no vehicle has it)."""
        dyn = VehicleDynamics.of(rows, energies)
        hold = np.array([[x.law is not None and x.history == "hold" for x in row] for row in rows])
        if len(rows) == 1:
            dyn, hold = dyn.squeeze(), hold[0]
        self.dynamics = dyn
        self.hold = hold if hold.any() else None

    def physical_gaps(self, s: np.ndarray) -> np.ndarray:
        """Bumper-to-bumper gap to the physically preceding vehicle (index j - 1) [m]; NaN where there is
        none (index 0 of a straight road)."""
        g = np.roll(s, 1, axis=-1) - s - self.lengths
        if self.ring:
            g[..., 0] += self.lap
        else:
            g[..., 0] = np.nan
        return g

    def _group_laws(self) -> tuple[LawGroup, ...]:
        """Vehicles whose laws differ only in their numbers (e.g. drivers with their own gains) form a group:
        one law call per step, with those numbers as arrays over the members (:mod:`.stacking`; the same
        arithmetic per vehicle, so the same commands bit for bit). A vehicle that reads connected vehicles
        behind is a group of its own, so its V2X terms can be masked alone; a law with a state is shared
        only by vehicles of that very law."""
        ids = self.scenario.ids
        by_law: dict[object, list[int]] = {}
        for i, v in enumerate(self.scenario.vehicles):
            if v.law is not None:
                own = v.law.n_connected or v.headway_to is not None or v.speeds_from
                if own:
                    key = (v.law, v.connected, i)
                elif registry.info(v.law).stateful:
                    key = (v.law, (), -1)
                else:
                    key = ("numbers", signature(v.law))
                by_law.setdefault(key, []).append(i)
        groups = []
        for members in by_law.values():
            m = np.array(members)
            laws = [self.scenario.vehicles[i].law for i in members]
            law = laws[0] if all(x == laws[0] for x in laws) else stack_members(laws)
            ahead = np.array([self.ahead_of(i, law.n_ahead) for i in members], dtype=int).T.reshape(law.n_ahead, m.size)
            behind = np.array([[ids.index(c) for c in self.scenario.vehicles[i].connected] for i in members])
            groups.append(LawGroup(law, m, ahead, behind.T.reshape(law.n_connected, m.size)))
        return tuple(groups)

    def ahead_of(self, i: int, n_ahead: int) -> list[int]:
        """Indices of the vehicles whose speeds vehicle i's law reads, nearest first: ``speeds_from``;
        else with ``headway_to`` its vehicle and the ones physically ahead of that; else the vehicles ahead."""
        x = self.scenario.vehicles[i]
        if x.speeds_from:
            return [self.scenario.ids.index(c) for c in x.speeds_from]
        if x.headway_to is not None:
            j = self.scenario.ids.index(x.headway_to.vehicle)
            return [(j - k) % self.n for k in range(n_ahead)]
        return [(i - k) % self.n for k in range(1, n_ahead + 1)]

    @cached_property
    def _accel_groups(self) -> tuple[bool, ...]:
        """Per group: whether its law feeds back the acceleration ahead (a gamma that is not 0)."""
        return tuple(reads_accel_ahead(g.law) for g in self.groups)

    @property
    def accel_feedback(self) -> bool:
        """Whether any law reads the accelerations of the vehicles ahead (``gamma``)."""
        return any(self._accel_groups)

    @property
    def stateful(self) -> bool:
        """Whether any law carries a state (:class:`controllers.base.StatefulLaw`)."""
        return any(registry.info(g.law).stateful for g in self.groups)

    # ------------------------------------------------------------------------------------------------------
    def headways(self, s: np.ndarray) -> np.ndarray:
        """h_n = s_ahead + wrap - s_n - l_n [m]; NaN for the lead of a straight road."""
        h = s[..., self.leader] + self.wrap - s - self.lengths
        if self.has_lead:
            h[..., 0] = np.nan
        return h

    def neighbours(self, v: np.ndarray, g: LawGroup) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """Speeds of the vehicles ahead (nearest first) and of the connected vehicles behind of group g."""
        return [v[..., row] for row in g.ahead], [v[..., row] for row in g.behind]

    def decide(self, h: np.ndarray, v: np.ndarray, links=None, states: list | None = None,
               accel: np.ndarray | None = None) -> np.ndarray:
        """Commanded accelerations u_n(t) from one snapshot, the headways h = :meth:`headways` (s) and the
        speeds v; 0 for the prescribed lead. Each group's law is called once. ``accel`` are the
        accelerations over [t_k, t_k+1) of every vehicle, for the laws with acceleration feedback (gamma);
        None reads them as 0.

        ``links`` optionally models the V2X links (:class:`sumo_vring.model.connectivity.V2X`): its
        ``received(group_index, true_speeds, v_members)`` gives the speeds the group receives, and
        ``law_for(group_index, law)`` the law with the terms that are not live dropped. ``states`` are the
        groups' states (:meth:`init_states`), None for a group whose law has none.
        """
        u = np.zeros(np.broadcast(h, v).shape)
        for g_idx, g in enumerate(self.groups):
            va, vb = self.neighbours(v, g)
            law = g.law
            if links is not None and vb:
                vb = list(links.received(g_idx, np.stack(vb), v[..., g.members]))
                law = links.law_for(g_idx, law)
            kw = {} if states is None or states[g_idx] is None else {"state": states[g_idx]}
            if self._accel_groups[g_idx]:
                a = np.zeros_like(v) if accel is None else accel
                kw["a_ahead"] = self.neighbours(a, g)[0]
            u[..., g.members] = law.accel(h[..., g.members], v[..., g.members], va, vb, **kw)
        return u

    def init_states(self, h: np.ndarray, v: np.ndarray, dt: float) -> list:
        """The state of every group at t = 0, for steps of dt [s] (None for a law without one)."""
        out = []
        for g in self.groups:
            if registry.info(g.law).stateful:
                out.append(g.law.init_state(h[..., g.members], v[..., g.members], self.neighbours(v, g)[0], dt))
            else:
                out.append(None)
        return out

    def update_states(self, states: list, h: np.ndarray, v: np.ndarray, u: np.ndarray, dt: float) -> list:
        """The groups' states at t_{k+1}, after the commands u(t_k)."""
        return [st if st is None else g.law.update(st, h[..., g.members], v[..., g.members],
                                                     self.neighbours(v, g)[0], u[..., g.members], dt)
                for g, st in zip(self.groups, states)]

    # ------------------------------------------------------------------------------------------------------
    def equilibrium_headways(self, v_star: float) -> np.ndarray:
        """h_n*(v*) of each vehicle's own range policy (the lead's entry is 0)."""
        return np.array([0.0 if x.law is None else float(x.law.equilibrium_headway(v_star))
                         for x in self.scenario.vehicles])

    def ring_speed(self) -> float:
        """Equilibrium speed v* of the ring: sum_n (l_n + h_n*(v*)) = lap length."""
        def excess(v: float) -> float:
            return float(np.sum(self.lengths + self.equilibrium_headways(v)) - self.lap)
        v_max = min(x.law.policy.v_max for x in self.scenario.vehicles)
        lo, hi = 1e-9, v_max
        if not np.isfinite(excess(hi)):       # no equilibrium at v_max itself (IDM: h*(v0) = inf)
            hi = v_max * (1 - 1e-12)
        if abs(excess(hi)) <= RING_LAP_TOLERANCE:   # in equilibrium at the top speed (e.g. v* = U of a
            return hi                               # FollowerStopper), to the lap's build tolerance
        if excess(lo) > 0 or excess(hi) < 0:
            raise ScenarioError(f"network.length = {self.lap:.3f} m: a ring of {self.n} vehicles has an "
                                f"equilibrium only for laps in [{excess(lo) + self.lap:.1f}, "
                                f"{excess(hi) + self.lap:.1f}] m")
        from scipy.optimize import brentq   # here: scipy costs 0.3 s at import, most runs need no ring
        return brentq(excess, lo, hi, xtol=1e-13, rtol=1e-15)

    def ring_lap_for(self, v_star: float) -> float:
        """Lap length that puts the ring in equilibrium at v* [m]."""
        return float(np.sum(self.lengths + self.equilibrium_headways(v_star)))

    def initial_state(self, v_star: float, rear_of_last: float = 10.0) -> tuple[np.ndarray, np.ndarray]:
        """Positions s_n(0) (rear bumpers) and speeds at t = 0.

        Every vehicle at v* and at its equilibrium headway h*(v*) behind the vehicle physically ahead of it,
        except where its ``initial`` says otherwise: a speed, a headway, a position (the recordings'
        coordinates), or ``"recording"`` (its recording's speed and position at t = 0); a replayed vehicle
        starts at its recorded speed. Then the scenario's perturbation. Vehicles ahead of the first one with
        a position are placed so that each follower has its headway (without positions the first vehicle is
        at 0). A straight road is then shifted so that the rearmost rear bumper is at
        ``rear_of_last``; on a ring negative s is taken modulo the lap by the engine.
        """
        vehicles = self.scenario.vehicles
        h_eq = self.equilibrium_headways(v_star)
        v = np.full(self.n, float(v_star))
        placed = any(x.initial is not None and (x.initial.recording or x.initial.headway is not None
                                                or x.initial.position is not None) for x in vehicles)
        if not placed:
            spacing = h_eq + self.lengths          # rear-to-rear distance to the vehicle ahead
            spacing[0] = 0.0
            s = -np.cumsum(spacing)
            s = s - s[-1] + rear_of_last if not self.ring else s
        else:
            fixed: list[float | None] = []
            gap = np.empty(self.n)              # rear-to-rear distance of each vehicle to the one ahead
            for i, x in enumerate(vehicles):
                init = x.initial
                if init is not None and init.recording:
                    fixed.append(float(x.replay.positions_at(0.0)))
                elif init is not None and init.position is not None:
                    fixed.append(float(init.position))
                else:
                    fixed.append(None)
                h = init.headway if init is not None and init.headway is not None else h_eq[i]
                gap[i] = h + self.lengths[i]
            first = next((i for i, f in enumerate(fixed) if f is not None), 0)
            s = np.zeros(self.n)
            s[first] = fixed[first] or 0.0
            for i in range(first - 1, -1, -1):      # ahead of the first placed vehicle: by its followers
                s[i] = fixed[i] if fixed[i] is not None else s[i + 1] + gap[i + 1]
            for i in range(first + 1, self.n):      # behind it: by their own headways
                s[i] = fixed[i] if fixed[i] is not None else s[i - 1] - gap[i]
        for i, x in enumerate(vehicles):
            if x.replay is not None:
                v[i] = float(x.replay.speeds_at(0.0))
            elif x.initial is not None and x.initial.speed is not None:
                v[i] = x.initial.speed
        p = self.scenario.perturbation
        if p.vehicle:
            i = self.scenario.index(p.vehicle)
            v[i] += p.speed
            s[i] += p.position
        if np.any(v < 0):
            raise ScenarioError(f"perturbation.speed = {p.speed:g}: the initial speed must stay >= 0 m/s")
        if not self.ring and (placed or s.min() < rear_of_last):   # nobody starts behind the road's start
            s = s - s.min() + rear_of_last
        self.check_no_overlap(s)
        return s, v

    def check_no_overlap(self, s: np.ndarray) -> None:
        """ScenarioError if any vehicle would overlap the one ahead at insertion, or start at a virtual
        headway (``headway_to``) <= 0."""
        h = self.headways(s)
        bad = np.flatnonzero(np.nan_to_num(h, nan=1.0) <= 0.0)
        if bad.size:
            i = int(bad[0])
            x = self.scenario.vehicles[i]
            if x.headway_to is not None:
                raise ScenarioError(f"vehicles[{x.id}].headway_to: the headway s_{x.headway_to.vehicle} + offset "
                                    f"- s - l is {h[i]:.3f} m at t = 0: must be > 0 m (a larger offset)")
            raise ScenarioError(f"vehicles[{x.id}]: would overlap the vehicle ahead at insertion "
                                f"(headway {h[i]:.3f} m): headways must be > 0 m")
        gaps = self.physical_gaps(s)
        bad = np.flatnonzero(np.nan_to_num(gaps, nan=1.0) <= 0.0)
        if bad.size:
            i = int(bad[0])
            raise ScenarioError(f"vehicles[{self.scenario.ids[i]}]: would overlap the vehicle physically ahead "
                                f"({self.scenario.ids[i - 1]}) at insertion (gap {gaps[i]:.3f} m): gaps must "
                                f"be > 0 m")
