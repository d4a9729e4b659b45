"""One step of the model, shared by every engine: observe -> decide -> delay -> apply (eq. dyn).

At step k (t_k = k dt) every vehicle is read once, every commanded acceleration u_n(t_k) is computed from
that one snapshot (:meth:`Chain.decide`), pushed into its delay line, and the realised acceleration
a_k = sat(u_n(t_k - tau_n)) is applied over [t_k, t_{k+1}) (eq. dyn). The lead follows its prescribed
acceleration without delay or saturation. Also here: the replayed vehicles, which headways <= 0 end a run
(:class:`Collisions`), and what an engine must offer (:class:`Engine`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from sumo_vring.model import history
from sumo_vring.model.chain import Chain
from sumo_vring.model.connectivity import V2X
from sumo_vring.model.dynamics import DelayLine, ballistic_step, saturate
from sumo_vring.engines.adapter import collision_record
from sumo_vring.scenario import Scenario


class Engine(Protocol):
    """What run_steps needs of an engine: start it, read the snapshot, move it by one step, close it."""

    def start(self, s0: np.ndarray, v0: np.ndarray) -> None: ...
    def read(self) -> tuple[np.ndarray, np.ndarray]: ...
    def advance(self, s_next: np.ndarray, v_next: np.ndarray) -> None: ...
    def close(self) -> None: ...


class StepModel:
    """The model of one step, shared by every loop: snapshot (s, v) at t_k -> what moves the vehicles.

    delay lines -> a_k = sat(u(t_k - tau)) (and a power limit and road resistance where a vehicle has them,
    :class:`~sumo_vring.model.dynamics.VehicleDynamics`) -> the prescribed lead and replayed vehicles -> eq. (dyn)
    over one step; and headways -> commanded accelerations u(t_k) (through the V2X links, if any; laws with
    acceleration feedback read the a_k of the vehicles ahead) -> delay lines. Every delay is at least one
    step, so a_k is known before u(t_k). Works on arrays of shape ``batch + (n,)``; ``lead_accel`` is
    [steps] or [steps, runs]; ``replays`` are the replayed vehicles (:func:`replayed_vehicles`).

    The delay-line history on [-tau, 0) is 0 (``history = "zero"``), the command from the initial snapshot
    (``"hold"``), the recorded acceleration one delay later, u(t_j) = a_rec(t_j + tau) (``"recording"``), or
    the law on the recorded states at t_j (``"law"``); while a vehicle is replayed its delay line takes
    a_rec(t_k + tau) (its law's command with ``"law"``), so at ``until`` it goes on from that history
    (:mod:`sumo_vring.model.history`). A recorded acceleration is net: the steps whose delayed command comes from
    it get no power limit or resistance on top. A replayed vehicle with an ``acceleration`` column reports
    that acceleration to the laws that read it (gamma), else its step's difference quotient.
    """

    def __init__(self, chain: Chain, dt: float, lead_accel: np.ndarray | None, shape: tuple[int, ...],
                 v2x: V2X | None = None, replays: tuple = ()):
        self.chain, self.dt, self.lead_accel, self.v2x = chain, dt, lead_accel, v2x
        self.replays = tuple(r if isinstance(r, Replayed) else Replayed(r[0], r[1]) for r in replays)
        self.delay = DelayLine(np.where(chain.controlled, chain.delays, dt), dt, shape)
        self.stateful = chain.stateful
        self.states: list | None = None
        self.dynamics = chain.dynamics if chain.dynamics.active else None
        self.accel_feedback = chain.accel_feedback
        self.law_history = [i for i, x in enumerate(chain.scenario.vehicles)
                             if x.law is not None and x.history == history.LAW]
        self.recorded_history = tuple(r for r in self.replays if r.history) + tuple(self.law_history)
        self.reported = tuple(r for r in self.replays if r.reported is not None)
        bounds = history.recorded_weights(chain, self.delay, self.replays, dt) if self.dynamics else None
        self.recorded_slots = bounds
        self.recorded_until = (0 if bounds is None else
                               int(np.max(np.where(np.isfinite(bounds[1]), bounds[1], 0))) + int(self.delay.d.max()) + 2)

    def _start(self, s: np.ndarray, h: np.ndarray, v: np.ndarray) -> None:
        """At t_0: the laws' states and the delay-line histories that are not 0."""
        chain = self.chain
        if self.stateful:
            self.states = chain.init_states(h, v, self.dt)
        if chain.hold is not None:
            self.delay.hold(chain.decide(h, v, links=self.v2x, states=self.states), chain.hold)
        for r in self.replays:
            if r.history is not None:
                self.delay.set_history(r.index, lambda j, r=r: r.history(j * self.dt))
        if self.law_history:
            size = self.delay.size
            u = history.law_history(chain, s, v, self.law_history, size, self.dt, np.shape(v))
            for i in self.law_history:
                self.delay.set_history(i, lambda j, i=i: u[size + j][..., i])

    def step(self, k: int, s: np.ndarray, v: np.ndarray):
        """(h, u, a_realised, s_next, v_next) of step k."""
        chain, dt = self.chain, self.dt
        h = chain.headways(s)
        if self.v2x is not None:
            if k == 0:
                self.v2x.start(s, v)
            self.v2x.observe(k, s, v)
        if k == 0:
            self._start(s, h, v)
        a = saturate(self.delay.upcoming(), chain.a_min, chain.a_max)
        if self.dynamics is not None:
            a_sat, a = a, self.dynamics.apply(a, v)
            if self.recorded_slots is not None and k < self.recorded_until:   # recorded: net already
                w = history.weight_at(k, self.recorded_slots, self.delay.d, self.delay.f)
                a = a + w * (a_sat - a)
        if self.lead_accel is not None:
            a[..., 0] = self.lead_accel[k]
        replaying = [r for r in self.replays if k < r.steps]
        for r in replaying:   # follow the recording exactly: v_{k+1} = v_rec(t_{k+1})
            a[..., r.index] = (r.speed[k + 1] - v[..., r.index]) / dt
        s_next, v_next, a_real = ballistic_step(s, v, a, dt)
        seen = a_real
        if self.accel_feedback and self.reported:
            seen = a_real.copy()
            for r in self.reported:
                if k < r.steps:
                    seen[..., r.index] = r.reported[k]
        u = chain.decide(h, v, links=self.v2x, states=self.states, accel=seen if self.accel_feedback else None)
        if self.stateful:
            self.states = chain.update_states(self.states, h, v, u, dt)
        if replaying and any(r.accel is not None for r in replaying):
            pushed = u.copy()
            for r in replaying:
                if r.accel is not None:
                    pushed[..., r.index] = r.accel[k]
            self.delay.push(pushed)
        else:
            self.delay.push(u)
        if self.lead_accel is not None:
            u[..., 0] = self.lead_accel[k]
        for r in replaying:
            u[..., r.index] = a[..., r.index]
        return h, u, a_real, s_next, v_next


@dataclass(frozen=True, eq=False)
class Replayed:
    """A vehicle driven by its recording for its first ``steps`` steps (see :mod:`sumo_vring.model.replay`)."""

    index: int
    speed: np.ndarray                 #: v_rec(t_k), k = 0..rows [m/s]
    steps: int = 1 << 62              #: steps k < steps follow the recording
    #: what the delay line takes at the replayed steps k < steps, a_rec(t_k + tau) ([steps] or [steps, runs]);
    #: None: its law's u (history = "law", or no law to hand over to)
    accel: np.ndarray | None = None
    history: Any = None               #: t -> a_rec(t + tau) for t < 0 (history = "recording")
    reported: np.ndarray | None = None   #: the recorded acceleration column at t_k, seen by gamma readers


def replayed_vehicles(sc: Scenario, rows: int, delays: np.ndarray | None = None) -> tuple[Replayed, ...]:
    """The replayed vehicles of a scenario, for a run of ``rows`` steps; ``delays`` [n] or [runs, n] are
    the vehicles' tau (default: the scenario's)."""
    dt, out = sc.step, []
    if delays is None:
        delays = np.array([x.delay for x in sc.vehicles])
    for i, x in enumerate(sc.vehicles):
        rec = x.replay
        if rec is None:
            continue
        steps = rec.replayed_steps(dt, sc.n_steps)
        t = np.arange(rows + 1) * dt
        tau = np.asarray(delays)[..., i]
        switches = x.law is not None and steps <= sc.n_steps
        pushed = None
        if switches and x.history != history.LAW:
            tk = t[:max(steps, 1)]
            pushed = rec.accels_at(tk.reshape((-1,) + (1,) * tau.ndim) + tau)
        past = None
        if x.law is not None and x.history == history.RECORDING:
            past = lambda t_j, rec=rec, tau=tau: rec.accels_at(t_j + tau)
        reported = rec.accels_at(t[:min(steps, rows + 1)]) if rec.accel_column is not None else None
        out.append(Replayed(i, rec.speeds_at(t), steps, pushed, past, reported))
    return tuple(out)


class Collisions:
    """Which headways <= 0 end a run: none between two prescribed vehicles (the lead, vehicles while they
    are replayed: recordings may overlap), and with ``collisions = "report"`` none at all: every collision
    (each time a headway drops to <= 0) is listed instead and the run goes on."""

    def __init__(self, sc: Scenario, chain: Chain, replays: tuple[Replayed, ...]):
        self.report = sc.collisions == "report"
        self.ids, self.leader, self.dt = sc.ids, chain.leader, sc.step
        self.prescribed = ~np.asarray(chain.controlled, dtype=bool)
        self.replays = replays
        self.touching = np.zeros(chain.n, dtype=bool)
        self.listed: list[dict[str, Any]] = []

    def screen(self, k: int, h: np.ndarray) -> np.ndarray:
        """The headways the recorder checks at step k: NaN where a headway <= 0 must not end the run."""
        pres = self.prescribed.copy()
        for r in self.replays:
            pres[r.index] |= k < r.steps
        both = pres & pres[self.leader]
        out = np.where(both, np.nan, h) if both.any() else h
        if not self.report:
            return out
        bad = out <= 0.0
        for i in np.flatnonzero(bad & ~self.touching):
            self.listed.append(collision_record(k, self.dt, self.ids[i], self.ids[self.leader[i]], h[i]))
        self.touching = bad
        return np.where(bad, np.nan, out)
