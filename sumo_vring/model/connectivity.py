"""V2X links from connected vehicles behind (CHV/CAV) to a traffic-controlling CAV, and the ACC fallback.

A CAV whose law reads vehicles behind (TC, ATC, CTC) takes a ``link`` table; each connected vehicle then
broadcasts its speed over its own link (one random stream per link, seeded):

* ``period`` [s]: a message is generated at t = 0, period, 2 period, ... (0: every simulation step);
  between messages the CAV holds the last one (zero-order hold);
* ``range`` [m]: a message generated while the rear-to-rear distance between the two vehicles along the
  road exceeds the range is not received;
* ``loss`` in [0, 1]: each message is lost with this probability (one uniform draw per message);
* ``delay`` [s]: a message generated at t_g arrives at the first step t_k >= t_g + delay, so the speed term
  sees v_n(t - delay) and the law's own delay sigma comes on top: W(v_n(t - delay - sigma));
* ``timeout`` [s]: a term is *live* while its last received message is at most ``timeout`` old
  (age = t - t_g). A term that is not live is dropped from the law (its gain taken as 0): an ATC CAV then
  drives exactly ACC (TC -> CC, CTC -> CCC) and returns to its law when messages resume.

With ``connected = "auto"`` and ``max_behind = N`` the CAV listens to every CHV/CAV among the N vehicles
behind it and uses, at each step, the farthest one whose messages are live.

Before t = 0 the traffic is in equilibrium and the links are taken to have been working: a vehicle within
range at t = 0 counts as having delivered its t = 0 speed ``delay`` seconds ago.

Per CAV the run records a mode per step (``<law>``: every term live; ``<fallback>``: none; ``partial``: some)
and ``feedback_missing_s``, the time during which at least one term was not live [s].
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from controllers import registry
from controllers.validate import check_limit

if TYPE_CHECKING:
    from sumo_vring.model.chain import Chain
    from sumo_vring.scenario import Scenario

FULL, PARTIAL, MISSING = 0, 1, 2
_EPS = 1e-9


@dataclass(frozen=True)
class LinkSpec:
    """One V2X link's parameters (see the module docstring); the defaults are an ideal link."""

    range: float = math.inf   #: communication range [m]
    loss: float = 0.0         #: packet loss probability [-]
    delay: float = 0.0        #: communication delay [s]
    period: float = 0.0       #: update period [s]; 0 = every simulation step
    timeout: float = 0.5      #: feedback counts as missing when the last message is older [s]
    seed: int = 0             #: seed of the loss draws
    max_behind: int = 0       #: with connected = "auto": how many vehicles behind to search (N)

    def __post_init__(self) -> None:
        if not (isinstance(self.range, (int, float)) and not isinstance(self.range, bool) and self.range > 0):
            raise ValueError(f"link.range = {self.range!r}: must be a number > 0 m (inf: unlimited)")
        check_limit("link", "loss", self.loss)
        check_limit("link", "delay", self.delay)
        check_limit("link", "period", self.period)
        check_limit("link", "timeout", self.timeout)
        for name in ("seed", "max_behind"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ValueError(f"link.{name} = {value!r}: must be an integer >= 0")

    def check_timing(self, step: float, where: str = "link") -> None:
        """period is 0 or >= step; the timeout must cover one period plus the delay."""
        if 0.0 < self.period < step * (1 - _EPS):
            raise ValueError(f"{where}.period = {self.period:g} s: must be 0 (every step) or >= step {step:g} s")
        needed = self.delay + max(self.period, step)
        if self.timeout < needed * (1 - _EPS):
            raise ValueError(f"{where}.timeout = {self.timeout:g} s: must be >= delay + period = {needed:g} s "
                             f"(else the feedback would count as missing between two good messages)")


class _Channel:
    """Messages from one connected vehicle (index ``source``) to one CAV."""

    def __init__(self, source: int, spec: LinkSpec, seed_key: tuple[int, ...]):
        self.source, self.spec = source, spec
        self.rng = np.random.default_rng([spec.seed, *seed_key])
        self.queue: deque[tuple[float, float, float]] = deque()   # (t_arrive, t_gen, speed)
        self.t_gen = -math.inf
        self.value = math.nan

    def generates(self, k: int, dt: float) -> bool:
        p = self.spec.period
        if p <= 0.0 or k == 0:
            return True
        return math.floor(k * dt / p + _EPS) > math.floor((k - 1) * dt / p + _EPS)

    def age(self, t: float) -> float:
        return t - self.t_gen


class _Feedback:
    """The connected terms of one CAV."""

    def __init__(self, index: int, law, terms: list[list[_Channel]], auto: bool, ahead: list[int]):
        self.index, self.law, self.terms, self.auto, self.ahead = index, law, terms, auto, ahead
        declared = registry.info(law)
        self.names = (declared.name, "partial", declared.fallback or declared.name)
        self.received = [math.nan] * len(terms)
        self.live = (True,) * len(terms)
        self.laws: dict[tuple[bool, ...], object] = {}

    def masked_law(self):
        if self.live not in self.laws:
            self.laws[self.live] = registry.mask_behind(self.law, self.live)
        return self.laws[self.live]


class V2X:
    """Runtime of the links of every vehicle whose law reads vehicles behind (no ``link`` table: ideal link)."""

    def __init__(self, scenario: "Scenario", chain: "Chain", dt: float):
        self.dt, self.chain, self.n = dt, chain, chain.n
        ids = scenario.ids
        self.feedback: list[_Feedback] = []
        for i, veh in enumerate(scenario.vehicles):
            if veh.law is None or veh.law.n_connected == 0:
                continue
            ahead = [(i - m) % chain.n for m in range(1, veh.law.n_ahead + 1)]
            if veh.candidates:
                sources = [[ids.index(c) for c in veh.candidates]]
            else:
                sources = [[ids.index(c)] for c in veh.connected]
            spec = veh.link if veh.link is not None else LinkSpec()   # no link table: an ideal link
            terms = [[_Channel(c, spec, (i, t, j)) for j, c in enumerate(group)]
                     for t, group in enumerate(sources)]
            self.feedback.append(_Feedback(i, veh.law, terms, bool(veh.candidates), ahead))
        self.by_index = {fb.index: fb for fb in self.feedback}
        self.codes: list[list[int]] = [[] for _ in self.feedback]

    def __bool__(self) -> bool:
        return bool(self.feedback)

    def _distance(self, s: np.ndarray, i: int, c: int) -> float:
        d = float(s[i] - s[c])
        return d % self.chain.lap if self.chain.ring else d

    def start(self, s0: np.ndarray, v0: np.ndarray) -> None:
        """Equilibrium history: every source within range has delivered its t = 0 speed ``delay`` ago."""
        for fb in self.feedback:
            for term in fb.terms:
                for ch in term:
                    if self._distance(s0, fb.index, ch.source) <= ch.spec.range:
                        ch.t_gen, ch.value = -ch.spec.delay, float(v0[ch.source])

    def observe(self, k: int, s: np.ndarray, v: np.ndarray) -> None:
        """Generate, lose, deliver the messages of step k; decide which terms are live."""
        t = k * self.dt
        for f_idx, fb in enumerate(self.feedback):
            live, received = [], []
            for term in fb.terms:
                for ch in term:
                    spec = ch.spec
                    if ch.generates(k, self.dt):
                        lost = ch.rng.random() < spec.loss
                        if not lost and self._distance(s, fb.index, ch.source) <= spec.range:
                            ch.queue.append((t + spec.delay, t, float(v[ch.source])))
                    while ch.queue and ch.queue[0][0] <= t + _EPS * self.dt:
                        _, ch.t_gen, ch.value = ch.queue.popleft()
                fresh = [ch for ch in term if ch.age(t) <= ch.spec.timeout + _EPS * self.dt]
                # auto: the farthest live candidate (candidates are listed nearest first)
                chosen = fresh[-1] if fresh else None
                live.append(chosen is not None)
                received.append(chosen.value if chosen is not None else math.nan)
            fb.live, fb.received = tuple(live), received
            self.codes[f_idx].append(FULL if all(live) else MISSING if not any(live) else PARTIAL)

    def received(self, g_idx: int, true_speeds: np.ndarray, v_members: np.ndarray) -> np.ndarray:
        """Chain.decide hook: the speeds a linked CAV (a group of its own) received, its own speed in place
        of a term that is not live (that term's gain is 0 in :meth:`law_for`)."""
        member = int(self.chain.groups[g_idx].members[0])
        fb = self.by_index.get(member)
        if fb is None:
            return true_speeds
        out = np.array(true_speeds, dtype=float, copy=True)
        for t, (value, ok) in enumerate(zip(fb.received, fb.live)):
            out[t, ..., 0] = value if ok else v_members[..., 0]
        return out

    def law_for(self, g_idx: int, law):
        """Chain.decide hook: the group's law with the terms that are not live dropped."""
        fb = self.by_index.get(int(self.chain.groups[g_idx].members[0]))
        return law if fb is None or all(fb.live) else fb.masked_law()

    def results(self, rows: int, ids: tuple[str, ...]) -> tuple[dict[str, np.ndarray], dict[str, float]]:
        """(mode per step, feedback_missing_s) per linked CAV id, for the first ``rows`` steps."""
        modes, missing = {}, {}
        for fb, codes in zip(self.feedback, self.codes):
            c = np.array(codes[:rows], dtype=int)
            modes[ids[fb.index]] = np.array(fb.names, dtype=object)[c].astype(str)
            missing[ids[fb.index]] = round(float(np.count_nonzero(c != FULL)) * self.dt, 10)
        return modes, missing
