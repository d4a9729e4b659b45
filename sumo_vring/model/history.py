"""The delay line's history: what u(t_j) holds for the slots t_j = j dt, j < 0, the law has not filled.

Under eq. (dyn), v'(t) = sat(u(t - tau)): the command issued at t acts at t + tau. A vehicle's ``history``
says what its delay line holds on [-tau, 0) (and, for a replayed vehicle that switches to its law at
``until``, what the replayed steps push):

* ``"zero"``: u = 0 (equilibrium);
* ``"hold"``: u = the law's command on the snapshot at t = 0;
* ``"recording"``: u(t_j) = a_rec(t_j + tau), the recorded acceleration one delay later (what the car did
  at t_j + tau was commanded at t_j). The acceleration a recording holds is the net one, road resistance
  included: on the steps whose delayed command comes from it, the vehicle's power limit and resistance are
  not applied again (weights: :func:`recorded_weights`). A replayed vehicle pushes the same a_rec(t_k + tau)
  while it is replayed (with any history but ``"law"``), so at ``until`` it goes on as recorded for one delay;
* ``"law"``: u(t_j) = the vehicle's own law evaluated on the recorded states at t_j, its own and those of
  every vehicle it reads (headway, speeds ahead, connected vehicles behind, accelerations for gamma), which is
  what a model of a controller that was already running assumes; a replayed vehicle pushes its law's command
  on the replayed states.

Slots: with tau = (d + f) dt the line reads u_{k-d} and (f > 0) u_{k-d-1}, so step k >= 0 reaches back to
slot j_min = -d (f = 0) or -(d + 1). The data a history needs, in run time (t = 0 at ``replay.start``):
``"recording"`` the recording on [j_min dt + tau, tau - dt] (from (f - 1) dt > -dt: at most one step before
the start), ``"law"`` the recordings of the vehicle and the vehicles it reads on [j_min dt, -dt] (tau, or (d + 1) dt
before the start) -- both shifted by ``until`` for a replayed vehicle (:func:`needed_span`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sumo_vring.model.dynamics import split_delay

RECORDING, LAW = "recording", "law"


def first_slot(tau, dt: float) -> np.ndarray:
    """j_min: the earliest delay-line slot a step k >= 0 reads, -d or -(d + 1) (see the module docstring)."""
    d, f = split_delay(tau, dt)
    return -(d + (f > 0.0))


def needed_span(history: str, tau: float, dt: float, until_steps: int = 0) -> tuple[float, float] | None:
    """The run-time interval [lo, hi] of recorded data the history needs (None: none, or no slot < 0 is
    read). ``until_steps``: steps the vehicle is replayed before its law takes over (0 without ``until``)."""
    j0 = int(first_slot(tau, dt)) + until_steps
    if history == RECORDING:
        lo = j0 * dt + tau if j0 < 0 else None
        hi = (until_steps - 1) * dt + tau
        return None if lo is None and until_steps == 0 else ((lo if lo is not None else 0.0), hi)
    if history == LAW:
        return None if j0 >= 0 else (j0 * dt, -dt)
    return None


def read_by(chain, i: int) -> list[int]:
    """The vehicles whose states vehicle i's law reads: the one its headway is to, the speeds ahead, the
    connected vehicles behind (chain indices, without i itself)."""
    x = chain.scenario.vehicles[i]
    ids = chain.scenario.ids
    out = [int(chain.leader[i])] + list(chain.ahead_of(i, x.law.n_ahead)) + [ids.index(c) for c in x.connected]
    seen: list[int] = []
    for j in out:
        if j != i and j not in seen:
            seen.append(j)
    return seen


def check(sc, chain) -> None:
    """Cross-vehicle checks of ``"recording"`` / ``"law"`` histories: each needs its data, named by how much
    (raises ScenarioError)."""
    from controllers import registry
    from sumo_vring.core.errors import ScenarioError

    dt = sc.step
    for i, x in enumerate(sc.vehicles):
        if x.law is None or x.history not in (RECORDING, LAW):
            continue
        where = f"vehicles[{x.id}].history = {x.history!r}"
        if x.replay is None:
            raise ScenarioError(f"{where}: needs the vehicle's replay (its recording)")
        steps = x.replay.replayed_steps(dt, sc.n_steps)
        if steps > sc.n_steps:
            continue                      # replayed to the end: its law never takes over
        span = needed_span(x.history, x.delay, dt, steps if math.isfinite(x.replay.until) else 0)
        if x.history == RECORDING:
            if span is not None and x.replay.first > span[0] + 1e-9:
                raise ScenarioError(f"{where}: {x.replay.file!r} starts {-x.replay.first:g} s before replay.start: "
                                    f"the delay line needs its acceleration from t = {span[0]:.4g} s "
                                    f"({0.0 - span[0] + 0.0:.4g} s before replay.start; u(t) = a_rec(t + sigma)): a "
                                    f"later start, or history = 'hold'")
            if span is not None and x.replay.duration < span[1] - 1e-9:
                raise ScenarioError(f"{where}: {x.replay.file!r} covers {x.replay.duration:g} s: the delay line "
                                    f"needs its acceleration up to t = {span[1]:.4g} s (until + sigma - step)")
            continue
        if registry.info(x.law).stateful:
            raise ScenarioError(f"{where}: law {registry.name_of(x.law)} has a state: its past commands "
                                f"cannot be rebuilt from the recording (history = 'hold' or 'recording')")
        if span is None:
            continue
        reads = [i] + read_by(chain, i)
        for j in reads:
            if sc.vehicles[j].replay is None:
                raise ScenarioError(f"{where}: needs the recorded states of every vehicle its law reads before "
                                    f"t = 0: {sc.vehicles[j].id!r} has no replay (give it one, or history = "
                                    f"'recording')")
        for j in reads:
            y = sc.vehicles[j]
            if y.replay.first > span[0] + 1e-9:
                raise ScenarioError(f"{where}: needs {-span[0]:.4g} s of {y.id!r}'s recording before "
                                    f"replay.start (the states on [{span[0]:.4g}, {span[1]:.4g}] s), "
                                    f"{y.replay.file!r} has {0.0 - y.replay.first + 0.0:.4g} s: a later start, "
                                    f"or history = 'recording'")


def recorded_positions(x, s0, t: np.ndarray) -> np.ndarray:
    """s(t) in run coordinates from a vehicle's recording: s0 + s_rec(t) - s_rec(0), or s0 + the integral
    of v_rec from 0 (trapezoids on the rows) without a position column [m]."""
    rec = x.replay
    if rec.position is not None:
        return s0 + (rec.positions_at(t) - float(rec.positions_at(0.0)))
    dist = np.concatenate([[0.0], np.cumsum(0.5 * np.diff(rec.time) * (rec.speed[1:] + rec.speed[:-1]))])
    return s0 + (np.interp(t, rec.time, dist) - float(np.interp(0.0, rec.time, dist)))


def law_history(chain, s0: np.ndarray, v0: np.ndarray, columns: list[int], size: int, dt: float,
                shape: tuple[int, ...]) -> np.ndarray:
    """u(t_j) for j = -size..-1 ([size] + shape) of every vehicle: the laws on the recorded states at t_j.

    Vehicles with a recording take its speed, position (:func:`recorded_positions`) and acceleration at
    t_j; the others (which no ``"law"`` history reads, see :func:`check`) hold their state at t = 0.
    Only the ``columns`` matter to the caller."""
    t = np.arange(-size, 0) * dt
    lead = (size,) + (1,) * (len(shape) - 1)         # slot axis first, then the run axes
    s0b, v0b = np.broadcast_to(s0, shape), np.broadcast_to(v0, shape)
    S = s0b[None] + t.reshape(lead + (1,)) * v0b[None]
    V = np.repeat(v0b[None], size, axis=0)
    A = np.zeros_like(S)
    for j, x in enumerate(chain.scenario.vehicles):
        if x.replay is None:
            continue
        S[..., j] = s0b[..., j][None] + recorded_positions(x, 0.0, t).reshape(lead)
        V[..., j] = x.replay.speeds_at(t).reshape(lead)
        A[..., j] = x.replay.accels_at(t).reshape(lead)
    H = chain.headways(S)
    # one snapshot at a time: a batch chain's gathers index [runs, n] (its laws' parameters are [runs, k])
    return np.stack([chain.decide(H[m], V[m], accel=A[m] if chain.accel_feedback else None) for m in range(size)])


def recorded_weights(chain, delay, replays: tuple[Any, ...], dt: float) -> tuple[np.ndarray, np.ndarray] | None:
    """Per vehicle, the slots that hold a recorded acceleration: [lo, hi) (lo = -inf with history =
    "recording", hi = the replayed steps that push a_rec); None if no vehicle has any."""
    n = chain.n
    lo, hi = np.zeros(n), np.zeros(n)
    any_ = False
    by_index = {r.index: r for r in replays}
    for i, x in enumerate(chain.scenario.vehicles):
        if x.law is None:
            continue
        r = by_index.get(i)
        if x.history == RECORDING:
            lo[i], any_ = -np.inf, True
        if r is not None and r.accel is not None:
            hi[i], any_ = r.steps, True
            if x.history != RECORDING:
                lo[i] = 0.0
        elif x.history == RECORDING:
            hi[i] = 0.0
    return (lo, hi) if any_ else None


def weight_at(k: int, bounds: tuple[np.ndarray, np.ndarray], d: np.ndarray, f: np.ndarray) -> np.ndarray:
    """The share of step k's delayed command that comes from recorded slots: (1 - f) R(k - d) + f R(k - d - 1),
    R(j) = 1 on [lo, hi)."""
    lo, hi = bounds
    j0, j1 = k - d, k - d - 1
    r0 = ((j0 >= lo) & (j0 < hi)).astype(float)
    r1 = ((j1 >= lo) & (j1 < hi)).astype(float)
    return (1.0 - f) * r0 + f * r1
