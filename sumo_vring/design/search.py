"""The design search: which CAV (range policy, gains, connected vehicle) makes the mixed traffic string stable at
the most of the speeds that occur, and then lets waves grow the least per period, without removing capacity.

The traffic at CAV share p is modelled as a repeated period: a CAV followed by M = round((1 - p) / p) humans.
The CAV (ATC, eq. ATC; ACC when beta_B = 0) reads the vehicle ahead and the N-th human behind it (N <= M), so
with T_F, T_B the CAV's link transfer functions and T_H a human's (eq. ATC_TF_general, linearised at v*),

    V_0 = T_F V_L + T_B V_-N,  V_-k = T_H^k V_0   =>   G(s) = V_-M / V_L = T_F T_H^M / (1 - T_B T_H^N)

is the head-to-tail transfer function of one period (eq. ATC_H2TTF for N = M); the whole traffic is string
stable when |G(i omega)| < 1 (eq. string_stability), since the periods repeat. A CAV that also reads the CAV
ahead (M + 1 vehicles ahead: the previous period's CAV, the open world's ``pick = "cav-ahead"``) with its own
gain beta_A (eq. ATC_multi, beta_b = [beta_B, beta_A]) has T_B, T_A sharing ATC's denominator, and with
C_j the CAV of period j, C_j = T_F T_H^M C_{j-1} + T_B T_H^N C_j + T_A C_{j-1}, so one period is

    G(s) = V_-M,j / V_-M,j-1 = (T_F T_H^M + T_A) / (1 - T_B T_H^N)

(the per-unit factor of the analysis' straight platoon of CAVs reading the CAV ahead,
:mod:`sumo_vring.analysis.platoon_ring`); it is computed as the analysis' chain from the previous CAV to this
period's tail (:class:`~sumo_vring.analysis.ego_chain.EgoChain` with the connected term at distance -(M + 1))
divided by the M humans' T_H^M. A CAV that reads the next CAV behind (M + 1 vehicles behind: the next period's
CAV, ``pick = "cav"``) with the gain beta_R couples each period to the next both ways: C_j = G_0 C_{j-1} +
rho C_{j+1}, G_0 the period above with that CAV held, rho = T_R / (1 - T_B T_H^N); a wave C_j = z^j C_0 solves
rho z^2 - z + G_0 = 0, and its factor per period upstream is the root of smaller modulus (:func:`factor`,
:func:`bloch_root`); a straight platoon of such periods is plant stable, however long, when the period with the
next CAV held is and the two roots never meet on the imaginary axis (:func:`branch_crossed`; docs/design.md).
The margin at one speed v* is

    m(v*) = 1 - sup |G(i omega)| over omega in [omega_min, omega_max]

(positive: every wave in that band decays over a period; the omega -> 0 limit, where |G| -> 1 for any design,
is the separate condition (ln G)''(0) > 0). The speeds v*_k are the ones that occur (e.g. the deciles of the
humans' recorded speeds, each standing for the same share w_k of the driving time). The design maximises, in
this order,

1. the number of those speeds (and human vTypes) at which the mixed traffic is string stable, m(v*) > 0: the
   share of the driving time in which waves decay;
2. minus the **growth per period** g = sum_k w_k ln sup |G(i omega; v*_k)| (:func:`growth`; the worst human
   vType at each speed): a wave that crosses K periods of the road, of which the share w_k runs at v*_k, is
   amplified by at most exp(K g), since the periods' head-to-tail functions multiply along the chain (the
   heterogeneous chain's product after eq. HV_H2TTF). Where no design is string stable (a jam) this ranks a
   design by the amplification it leaves over the whole road, not by its worst speed alone;

subject to

* plant stability of the period chain at every speed (rightmost root Re s < 0, eq. plant_stability),
* capacity: h_CAV(v) <= h_H(v) for every v in [0, v_max] and every human vType (equilibrium headways), and
* the CAV's own response: sup |V_0 / V_L| = sup |T_F / (1 - T_B T_H^N)| (eq. ATC_TF_general) <= a human's
  sup |T_H| (eq. HV_TF_general) at every speed: the CAV follows the vehicle ahead no more strongly than the
  human it replaces (with a term on the CAV ahead: its response to its leader with the CAV ahead held, the
  path a disturbance at the leader -- a cut-in, a lane change -- takes; the CAV ahead, downstream, does not
  see it; the CAV ahead's own disturbances reach the CAV through G). G sees the CAV's own response only
  through T_H^M, which hides a resonance at a frequency
  the humans filter out (a CAV amplifying its leader's 2.5 s oscillations 14-fold had |G| < 1 there); in SUMO
  the CAV's energy rises with it (docs/design.md, tools/design_criteria.py).

The design space: the range policy's shape (linear, quadratic, cubic) and standstill gap h_st, with h_go the
longest the capacity bound allows (a longer h_go is a flatter slope, kappa = V'(h*), hence more damping);
the gains alpha, beta, beta_B, gamma (acceleration feedback); the connected vehicle N; the gain beta_A on the
CAV ahead and beta_R on the next CAV behind (0: none). sigma is the CAV's own delay (the scenario's), not a
design choice. A coarse grid is screened on a coarse frequency grid, the best candidates are checked exactly
(:func:`sumo_vring.analysis.stability.analyse_chain`: roots and the refined supremum), and the best of them by
the exact score among those plant stable and within the own-response bound is refined locally (bounded
Powell) on the gains.
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from controllers import registry
from controllers.policies import RangePolicy
from sumo_vring.analysis.ego_chain import EgoChain, expand, head_to_tail, parts
from sumo_vring.analysis.linearise import LinearLink, linearise, unchecked
from sumo_vring.analysis.stability import analyse_chain, low_frequency_index, sup_gain
from sumo_vring.analysis.transfer import link_terms
from sumo_vring.design.model import Human

OMEGA_MIN = 0.01          #: lower end of the margin's band [rad/s]: waves of periods up to ~10 min
OMEGA_MAX = 2 * np.pi     #: upper end [rad/s]
SHAPES = ("linear", "quadratic", "cubic")
#: the screening grid of the gains
ALPHAS = (0.05, 0.1, 0.2, 0.4, 0.6, 0.8)
BETAS = (0.2, 0.4, 0.6, 0.8, 1.0, 1.3, 1.6)
BETA_BS = (0.0, 0.1, 0.2, 0.3, 0.5, 0.7, 1.0)
GAMMAS = (0.0, 0.2, 0.4, 0.6)
#: the grid of the gain on the CAV ahead, beta_A [1/s], measured in docs/design.md (``--ahead`` with these
#: values; 0: the CAV reads no CAV ahead). Not searched by default (:data:`DEFAULT_AHEADS`): on the shipped
#: highway its design cost throughput, travel time and the connected vehicles' live share in SUMO
BETA_AS = (0.0, 0.1, 0.2, 0.3, 0.5)
#: the default: no term on the CAV ahead (the space the shipped presets were designed in)
DEFAULT_AHEADS = (0.0,)
#: a grid of the gain on the next CAV behind, beta_R [1/s] (``--ring-cav`` with these values; 0: none), the
#: CAVs and the humans between them one virtual ring (the open world's ``pick = "cav"``)
BETA_RS = (0.0, 0.1, 0.2, 0.3, 0.5)
#: the default: no term on the next CAV behind
DEFAULT_RINGS = (0.0,)
#: bounds of the local refinement (alpha, beta, beta_B, gamma, beta_A, beta_R) [1/s, 1/s, 1/s, s, 1/s, 1/s]
BOUNDS = ((0.05, 1.2), (0.0, 2.0), (0.0, 1.2), (0.0, 0.6), (0.0, 1.2), (0.0, 1.2))
#: candidates of the screening checked exactly (the coarse grid can miss a narrow peak of |G|): the best of them
#: by the exact :func:`score` among the plant-stable ones is the design
VERIFY = 12
#: relative tolerance of the bound on the CAV's own response (the coarse grid's supremum is below the refined one)
OWN_TOL = 1e-6
#: speeds [m/s] on which the capacity bound is checked: 0..v_max
CAPACITY_POINTS = 601
_COARSE = np.unique(np.concatenate([np.geomspace(OMEGA_MIN, 0.1, 25), np.linspace(0.1, OMEGA_MAX, 160)]))
_FINE = np.unique(np.concatenate([np.geomspace(OMEGA_MIN, 0.1, 60), np.linspace(0.1, OMEGA_MAX, 600)]))
#: frequencies [rad/s] on which the exact check looks for the Bloch roots meeting (:func:`branch_crossed`): beyond
#: the band, up to where |4 rho G_0| is far below 1 (the humans' T_H^M, the CAV's 1 / omega)
PLANT_OMEGA = np.unique(np.concatenate([np.geomspace(1e-4, 0.1, 200), np.linspace(0.1, 30.0, 15000)]))


@dataclass(frozen=True)
class Candidate:
    """One CAV design: its range policy, gains and connected vehicles (``behind`` = N, 0: none; ``beta_a``
    the gain on the CAV ahead, ``beta_r`` on the next CAV behind, 0: none; none of them: ACC)."""

    shape: str
    h_st: float
    h_go: float
    v_max: float
    alpha: float
    beta: float
    beta_b: float
    gamma: float
    behind: int
    beta_a: float = 0.0      #: gain on the CAV ahead (eq. ATC_multi's second term) [1/s]
    beta_r: float = 0.0      #: gain on the next CAV behind, M + 1 vehicles behind (eq. ATC_multi's last term) [1/s]

    @property
    def reads_behind(self) -> bool:
        return bool(self.behind) and self.beta_b > 0.0

    @property
    def reads_ahead(self) -> bool:
        return self.beta_a > 0.0

    @property
    def reads_ring(self) -> bool:
        """The CAV reads the next CAV behind: the CAVs and the humans between them one virtual ring."""
        return self.beta_r > 0.0

    @property
    def law_name(self) -> str:
        return "atc" if self.reads_behind or self.reads_ahead or self.reads_ring else "acc"

    @property
    def gains_connected(self) -> tuple[float, ...]:
        """ATC's beta_b: those of beta_B (the N-th vehicle behind), beta_A (the CAV ahead) and beta_R (the next
        CAV behind) that are > 0, in this order."""
        return (self.beta_b,) * self.reads_behind + (self.beta_a,) * self.reads_ahead + \
            (self.beta_r,) * self.reads_ring

    def policy(self) -> RangePolicy:
        return RangePolicy(h_st=self.h_st, h_go=self.h_go, v_max=self.v_max, shape=self.shape)

    def law(self, sigma: float):
        """The registered law object (validated: these are simulated values)."""
        kw = dict(alpha=self.alpha, beta=self.beta, sigma=sigma, gamma=self.gamma, policy=self.policy())
        if self.law_name == "atc":
            g = self.gains_connected
            kw["beta_b"] = g[0] if len(g) == 1 else g
        return registry.get(self.law_name).cls(**kw)


@dataclass(frozen=True)
class SpeedResult:
    """The design at one speed and human vType."""

    speed: float
    vtype: str
    gain: float             #: sup |G(i omega)| over [OMEGA_MIN, OMEGA_MAX] (one period)
    omega_peak: float       #: [rad/s]
    plant_stable: bool
    rightmost: float        #: Re of the rightmost root of the period chain [1/s]
    low_frequency: float    #: (ln G)''(0) [s^2], > 0: string stable as omega -> 0
    humans_gain: float      #: sup |T_H(i omega)|^(M + 1): the same period with a human in the CAV's place
    own_gain: float = float("nan")    #: sup |V_0 / V_L| = sup |T_F / (1 - T_B T_H^N)|: the CAV's own response
    own_bound: float = float("nan")   #: sup |T_H|: a human's own response, the bound of own_gain

    @property
    def margin(self) -> float:
        return 1.0 - self.gain


@dataclass(frozen=True)
class Design:
    candidate: Candidate
    sigma: float
    followers: int                     #: M
    results: tuple[SpeedResult, ...]
    capacity_slack: float              #: min over v and human vTypes of h_H(v) - h_CAV(v) [m] (>= 0)

    @property
    def margin(self) -> float:
        return min(r.margin for r in self.results)

    @property
    def score(self) -> tuple[int, float]:
        """:func:`score`, the count being :attr:`stable_count` (the exact check: also (ln G)''(0) > 0 and plant
        stability)."""
        return self.stable_count, score(self.gains())[1]

    def gains(self) -> np.ndarray:
        """sup |G| as [speeds, human vTypes] (the results are speed-major)."""
        return np.array([r.gain for r in self.results]).reshape(-1, len({r.vtype for r in self.results}))

    @property
    def growth(self) -> float:
        """:func:`growth` of this design at its speeds."""
        return growth(self.gains())

    @property
    def stable_count(self) -> int:
        """Speeds (and human vTypes) at which the traffic is string stable: margin > 0, (ln G)''(0) > 0 and
        plant stable."""
        return sum(1 for r in self.results if r.margin > 0 and r.low_frequency > 0 and r.plant_stable)

    @property
    def worst(self) -> SpeedResult:
        return min(self.results, key=lambda r: r.margin)

    @property
    def plant_stable(self) -> bool:
        return all(r.plant_stable for r in self.results)

    @property
    def own_ok(self) -> bool:
        """The CAV responds to the vehicle ahead no more than a human: own_gain <= own_bound at every speed."""
        return all(r.own_gain <= r.own_bound * (1.0 + OWN_TOL) for r in self.results)

    @property
    def string_stable(self) -> bool:
        return self.plant_stable and all(r.margin > 0 and r.low_frequency > 0 for r in self.results)


def growth(gains, weights=None) -> float:
    """The growth per period g = sum_k w_k ln max_h sup |G(i omega; v*_k, h)|: ``gains`` as [speeds, human
    vTypes] (the worst vType at each speed), ``weights`` the speeds' time shares w_k (default equal: the design's
    speeds are quantiles of the driving time). exp(g) is the mean amplification per period of a wave crossing
    the road (eq. ATC_H2TTF per period, multiplied along the chain as after eq. HV_H2TTF)."""
    g = np.atleast_2d(np.asarray(gains, dtype=float))
    w = np.ones(g.shape[0]) if weights is None else np.asarray(weights, dtype=float)
    w = w / np.sum(w)
    with np.errstate(divide="ignore"):
        return float(np.sum(w * np.log(np.max(g, axis=1))))


def score(gains) -> tuple[int, float]:
    """(number of speeds and human vTypes with sup |G| < 1, -:func:`growth`): the design's objective, compared
    lexicographically (larger is better). ``gains``: sup |G| as [speeds, human vTypes]."""
    g = np.atleast_2d(np.asarray(gains, dtype=float))
    return int(np.sum(g < 1.0)), -growth(g)


def capacity_slack(policy: RangePolicy, humans: Sequence[Human]) -> float:
    """min over v in [0, v_max] and the humans of h_H(v) - h_CAV(v) [m]: >= 0 means no capacity removed. The
    speeds: :data:`CAPACITY_POINTS` evenly spaced, more towards v_max (where a policy's inverse is steep), and
    v_max itself (h_go against h_go)."""
    out = np.inf
    for h in humans:
        top = min(h.v_max, policy.v_max)
        v = np.unique(np.concatenate([np.linspace(0.0, top, CAPACITY_POINTS),
                                      top * (1.0 - np.geomspace(1e-8, 0.2, CAPACITY_POINTS))]))
        with np.errstate(invalid="ignore"):
            gap = h.headway(v) - policy.headway(v)
        out = min(out, float(np.min(np.where(np.isnan(gap), -np.inf, gap))))
    return out


def longest_h_go(shape: str, h_st: float, v_max: float, humans: Sequence[Human]) -> float | None:
    """The longest h_go of the shape with capacity_slack >= 0 (bisection: the headway grows with h_go at
    every speed), None if even h_go -> h_st removes capacity."""
    ok = lambda h_go: capacity_slack(RangePolicy(h_st=h_st, h_go=h_go, v_max=v_max, shape=shape), humans) >= -1e-9
    lo, hi = h_st + 1e-3, 1000.0
    if not ok(lo):
        return None
    if ok(hi):
        return hi
    for _ in range(50):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return round(lo - 5e-4, 3) if ok(round(lo - 5e-4, 3)) else lo


def policies(humans: Sequence[Human], v_max: float) -> list[tuple[str, float, float]]:
    """(shape, h_st, h_go) of every policy of the design space within the capacity bound."""
    h_st0 = min(float(h.headway(0.0)) for h in humans)
    out = []
    for shape, h_st in itertools.product(SHAPES, (h_st0, 0.5 * h_st0)):
        h_go = longest_h_go(shape, round(h_st, 3), v_max, humans)
        if h_go is not None:
            out.append((shape, round(h_st, 3), h_go))
    return out


def _held(ego: LinearLink) -> LinearLink:
    """The CAV with its last connected term's input held at equilibrium (the term removed, its gain kept in the
    damping c_v, which the linearisation already summed)."""
    return dataclasses.replace(ego, c_behind=ego.c_behind[:-1])


def _period(ego: LinearLink, human: LinearLink, m: int, behind: int, ahead: bool = False,
            ring: bool = False) -> EgoChain:
    """The chain of one period: the CAV (``ego``, its terms in the order of :attr:`Candidate.gains_connected`)
    and its M humans. ``ahead``: the CAV's term after the one behind reads the CAV ahead, so the previous
    period's M humans stand between the lead (that CAV) and the ego, at distance -(M + 1): G of the chain is
    V_-M / V_C,j-1 = T_H^M times one period's (:func:`period_gain`). ``ring``: the CAV's last term reads the
    next CAV behind, outside the period: it is held here (:func:`_held`; :func:`factor` closes it)."""
    if ring:
        ego = _held(ego)
    if not ahead:
        return EgoChain(ego, (), (human,) * m, (behind,) if ego.c_behind else ())
    return EgoChain(ego, (human,) * m, (human,) * m, ((behind,) if len(ego.c_behind) == 2 else ()) + (-(m + 1),))


def _leader_chain(ego: LinearLink, human: LinearLink, m: int, behind: int, ahead: bool = False,
                  ring: bool = False) -> EgoChain:
    """The period with the CAV ahead and the next CAV behind held (their terms' inputs removed, their gains
    kept in the CAV's damping c_v): V_-M / V_L = T_F T_H^M / (1 - T_B T_H^N), the CAV's response to its leader
    times the humans'."""
    if ring:
        ego = _held(ego)
    if ahead:
        ego = _held(ego)
    return _period(ego, human, m, behind)


def bloch_root(g0, rho):
    """z = 2 G_0 / (1 + sqrt(1 - 4 rho G_0)) (principal root): of the two roots of rho z^2 - z + G_0 = 0 the one
    of smaller modulus (Re sqrt >= 0 gives |1 + sqrt| >= |1 - sqrt|), continuous in rho and equal to G_0 at
    rho = 0; the two have equal modulus only on the square root's branch cut, 1 - 4 rho G_0 <= 0."""
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        return 2.0 * g0 / (1.0 + np.sqrt(1.0 - 4.0 * rho * g0))


def _ring_terms(ego: LinearLink, human: LinearLink, m: int, behind: int, ahead: bool, s):
    """(G_0, rho) of the ring-of-CAVs period: G_0 = C_j / C_j-1 with the next CAV behind held (the period of
    eq. ATC_H2TTF, or with the CAV ahead), rho = T_R / (1 - T_B T_H^N) the CAV's response to the next CAV
    behind through its own loop (T_R = back_R / den, eq. ATC_TF_general; 1 - T_B T_H^N = R / den)."""
    held = _period(ego, human, m, behind, ahead, ring=True)
    _, r, _ = parts(held, s)
    back = link_terms(ego, s)[2][-1]
    with np.errstate(invalid="ignore", divide="ignore"):
        return period_gain(held, human, m, s), back / r


def factor(ego: LinearLink, human: LinearLink, m: int, behind: int, ahead: bool = False, ring: bool = False, s=0j):
    """The per-period factor of a wave travelling upstream: G(s) of one period (:func:`period_gain`), or, with
    a term on the next CAV behind (``ring``), the Bloch factor z(s) of C_j = G_0 C_j-1 + rho C_j+1, the root
    of rho z^2 - z + G_0 = 0 of smaller modulus (:func:`bloch_root`, docs/design.md)."""
    if not ring:
        return period_gain(_period(ego, human, m, behind, ahead), human, m, s)
    return bloch_root(*_ring_terms(ego, human, m, behind, ahead, s))


def roots_meet(g0, rho) -> np.ndarray:
    """True where x = 1 - 4 rho G_0, given along the imaginary axis (last axis, from omega > 0 up; x = 1 at
    omega = 0), reaches (-inf, 0]: there the two Bloch roots have equal modulus, and a straight platoon of K
    periods long enough has a characteristic root on the imaginary axis (its roots solve x = 1 - 1 /
    cos^2(pi k / (K + 1)), the tridiagonal Toeplitz platoon, :func:`sumo_vring.analysis.platoon_ring.platoon_links`
    with ``held_last``). Found as the continuous phase of x reaching pi; nan counts as crossed."""
    x = 1.0 - 4.0 * rho * g0
    bad = ~np.all(np.isfinite(x), axis=-1)
    x = np.where(np.isfinite(x), x, 1.0)
    phase = np.unwrap(np.concatenate([np.zeros(x.shape[:-1] + (1,)), np.angle(x)], axis=-1), axis=-1)
    return bad | (np.max(np.abs(phase), axis=-1) >= np.pi)


def branch_crossed(ego: LinearLink, human: LinearLink, m: int, behind: int, ahead: bool, omega) -> np.ndarray:
    """:func:`roots_meet` of the ring-of-CAVs period on ``omega`` [rad/s] (last axis)."""
    return roots_meet(*_ring_terms(ego, human, m, behind, ahead, 1j * np.asarray(omega, dtype=float)))


def _factor_checked(ego: LinearLink, human: LinearLink, m: int, behind: int, ahead: bool, ring: bool, s):
    """(:func:`factor` on ``s``, whether the Bloch roots meet there: :func:`roots_meet`, False without the ring
    term), the ring terms computed once for both."""
    if not ring:
        return factor(ego, human, m, behind, ahead, False, s), False
    g0, rho = _ring_terms(ego, human, m, behind, ahead, s)
    return bloch_root(g0, rho), roots_meet(g0, rho)


def period_gain(chain: EgoChain, human: LinearLink, m: int, s):
    """G(s) of one period of :func:`_period`: V_-M,j / V_-M,j-1 (the analysis' head-to-tail; with a term on
    the CAV ahead divided by T_H^M, the previous period's humans between that CAV and this one)."""
    g = head_to_tail(chain, s)
    if not chain.ahead:
        return g
    with np.errstate(invalid="ignore", divide="ignore"):
        return g / head_to_tail(EgoChain(human, (), ()), s) ** m


def _human_response(hl: LinearLink, s) -> np.ndarray:
    """|T_H(s)| of one human (eq. HV_TF_general)."""
    return np.abs(head_to_tail(EgoChain(hl, (), ()), s))


def _ego_link(law_cls, policy: RangePolicy, sigma: float, gains: dict, v: float) -> LinearLink:
    return linearise(unchecked(law_cls(policy=policy, sigma=sigma), **gains), v)


def screen(humans: Sequence[Human], speeds: Sequence[float], sigma: float, m: int, v_max: float,
           behinds: Sequence[int], aheads: Sequence[float] = (0.0,),
           rings: Sequence[float] = (0.0,)) -> list[tuple[tuple[int, float], Candidate]]:
    """Every grid candidate with its :func:`score` on the coarse frequency grid, best first; ``aheads``: the
    gains beta_A on the CAV ahead (0: the period of eq. ATC_H2TTF, no such term); ``rings``: the gains beta_R
    on the next CAV behind (0: none; > 0: a candidate whose Bloch roots meet on the axis, :func:`branch_crossed`,
    is dropped)."""
    atc_cls = registry.get("atc").cls
    grid = np.array(list(itertools.product(ALPHAS, BETAS, BETA_BS, GAMMAS)))
    s = 1j * _COARSE
    scored: list[tuple[tuple[int, float], Candidate]] = []
    for shape, h_st, h_go in policies(humans, v_max):
        policy = RangePolicy(h_st=h_st, h_go=h_go, v_max=v_max, shape=shape)
        for n, b_a, b_r in itertools.product(behinds, aheads, rings):
            fore, ring = b_a > 0.0, b_r > 0.0
            terms = (grid[:, 2],) + (np.full(len(grid), float(b_a)),) * fore + \
                (np.full(len(grid), float(b_r)),) * ring
            gains = {"alpha": grid[:, 0], "beta": grid[:, 1], "gamma": grid[:, 3],
                     "beta_b": terms if len(terms) > 1 else terms[0]}
            sups, own_ok = [], np.ones(len(grid), dtype=bool)
            for v in speeds:
                ego = expand(_ego_link(atc_cls, policy, sigma, gains, v))
                for h in humans:
                    hl = linearise(h.law, v)
                    z, crossed = _factor_checked(ego, hl, m, n, fore, ring, s[None, :])
                    g = np.abs(z)
                    g = np.where(np.isfinite(g), g, np.inf)
                    sups.append(np.nanmax(g, axis=-1))
                    t_h = _human_response(hl, s)
                    lead = np.abs(head_to_tail(_leader_chain(ego, hl, m, n, fore, ring), s[None, :])) \
                        if fore or ring else g
                    own_ok &= np.nanmax(lead / t_h ** m, axis=-1) <= np.max(t_h)
                    if ring:
                        own_ok &= ~crossed
            sups = np.array(sups).T.reshape(len(grid), len(speeds), len(humans))
            for k, row in enumerate(grid):
                if not own_ok[k]:
                    continue
                cand = Candidate(shape, h_st, h_go, v_max, *map(float, row), n if row[2] > 0 else 0, float(b_a),
                                 float(b_r))
                scored.append((score(sups[k]), cand))
    scored.sort(key=lambda x: (-x[0][0], -x[0][1]))
    unique, seen = [], set()
    for sc, c in scored:             # beta_B = 0 makes N irrelevant: one per (policy, gains, beta_A, beta_R)
        if c not in seen:
            seen.add(c)
            unique.append((sc, c))
    return unique


def evaluate(c: Candidate, humans: Sequence[Human], speeds: Sequence[float], sigma: float, m: int,
             roots: bool = True) -> Design:
    """The candidate at every speed and human vType, exactly: plant stability from the period chain's roots
    (:func:`analyse_chain`), the margin from the refined supremum of |G| (:func:`sup_gain`). With a term on the
    next CAV behind, G is the Bloch factor (:func:`factor`), the roots are the held period's (R = 0: the CAV's
    own loop, and the humans'), and plant stability also needs the Bloch roots apart on the axis
    (:func:`branch_crossed` on :data:`PLANT_OMEGA`): with both, every straight platoon of such periods is plant
    stable (docs/design.md)."""
    law = c.law(sigma)
    out = []
    for v in speeds:
        ego = linearise(law, v)
        for h in humans:
            hl = linearise(h.law, v)
            chain = _period(ego, hl, m, c.behind, c.reads_ahead, c.reads_ring)
            g = lambda s, ego=ego, hl=hl: factor(ego, hl, m, c.behind, c.reads_ahead, c.reads_ring, s)
            if roots:
                res = analyse_chain(chain.linear_chain(), omega_min=OMEGA_MIN, omega_max=OMEGA_MAX, g=g)
                gain, w, plant, right, lf = (res.max_gain, res.omega_peak, res.plant_stable, res.rightmost_root[0],
                                             res.low_frequency_index)
            else:
                gain, w = sup_gain(g, OMEGA_MIN, OMEGA_MAX)
                plant, right, lf = True, float("nan"), low_frequency_index(g)
            if c.reads_ring:
                plant = plant and not bool(branch_crossed(ego, hl, m, c.behind, c.reads_ahead, PLANT_OMEGA))
            th = lambda s, hl=hl: head_to_tail(EgoChain(hl, (), (hl,) * m), s)
            lead = _leader_chain(ego, hl, m, c.behind, c.reads_ahead, c.reads_ring)
            own = lambda s, lead=lead, hl=hl: head_to_tail(lead, s) / head_to_tail(EgoChain(hl, (), ()), s) ** m
            out.append(SpeedResult(float(v), h.vtype, float(gain), float(w), bool(plant), float(right), float(lf),
                                   float(sup_gain(th, OMEGA_MIN, OMEGA_MAX)[0]),
                                   float(sup_gain(own, OMEGA_MIN, OMEGA_MAX)[0]),
                                   float(sup_gain(lambda s, hl=hl: head_to_tail(EgoChain(hl, (), ()), s),
                                                  OMEGA_MIN, OMEGA_MAX)[0])))
    return Design(c, sigma, m, tuple(out), capacity_slack(c.policy(), humans))


def _fine_score(c: Candidate, humans, speeds, sigma: float, m: int) -> float:
    """:func:`score` on the fine frequency grid as one number: count - 0.5 tanh(growth) (the count first)."""
    law = c.law(sigma)
    s = 1j * _FINE
    sups = []
    for v in speeds:
        ego = linearise(law, v)
        for h in humans:
            hl = linearise(h.law, v)
            z, crossed = _factor_checked(ego, hl, m, c.behind, c.reads_ahead, c.reads_ring, s)
            g = np.abs(z)
            g = np.where(np.isfinite(g), g, np.inf)
            t_h = _human_response(hl, s)
            lead = np.abs(head_to_tail(_leader_chain(ego, hl, m, c.behind, c.reads_ahead, c.reads_ring), s)) \
                if c.reads_ahead or c.reads_ring else g
            if np.max(lead / t_h ** m) > np.max(t_h):
                return -1e6                     # the CAV's own response above a human's: outside the design
            if c.reads_ring and np.any(crossed):
                return -1e6                     # a long platoon of such periods is plant unstable
            sups.append(float(np.max(g)))
    count, minus_growth = score(np.reshape(sups, (len(speeds), len(humans))))
    return count + 0.5 * float(np.tanh(minus_growth))


def refine(best: Design, humans, speeds, sigma: float, m: int) -> Design:
    """Bounded Powell (:data:`BOUNDS`) on (alpha, beta, beta_B, gamma), and beta_A / beta_R if the candidate
    reads the CAV ahead / the next CAV behind, from the best verified candidate; kept only if plant stable at
    every speed and better by :func:`score`."""
    from scipy.optimize import minimize
    c0 = best.candidate
    behind = c0.reads_behind
    names = ("alpha", "beta", "beta_b", "gamma") + ("beta_a",) * c0.reads_ahead + ("beta_r",) * c0.reads_ring
    bounds = tuple(BOUNDS[k] for k in range(4)) + (BOUNDS[4],) * c0.reads_ahead + (BOUNDS[5],) * c0.reads_ring

    def cand(x) -> Candidate:
        values = dict(zip(names, (float(np.clip(xi, lo, hi)) for xi, (lo, hi) in zip(x, bounds))))
        if not behind:
            values["beta_b"] = 0.0
        return dataclasses.replace(c0, **values)

    x0 = np.clip(np.array([getattr(c0, k) for k in names]), *np.array(bounds).T)
    res = minimize(lambda x: -_fine_score(cand(x), humans, speeds, sigma, m), x0, method="Powell",
                   bounds=bounds, options={"xtol": 1e-3, "ftol": 1e-5, "maxfev": 400 + 100 * (len(names) - 4)})
    c1 = cand(res.x)
    c1 = dataclasses.replace(c1, **{k: round(getattr(c1, k), 4)
                                    for k in ("alpha", "beta", "beta_b", "gamma", "beta_a", "beta_r")})
    if not c1.reads_behind:
        c1 = dataclasses.replace(c1, behind=0, beta_b=0.0)
    d1 = evaluate(c1, humans, speeds, sigma, m)
    return d1 if d1.plant_stable and d1.own_ok and d1.score > best.score else best


def design(humans: Sequence[Human], speeds: Sequence[float], sigma: float, m: int, v_max: float,
           behinds: Sequence[int] | None = None, do_refine: bool = True,
           aheads: Sequence[float] | None = None, rings: Sequence[float] | None = None) -> Design:
    """The design of the module docstring (DesignError-free: the inputs are validated by the caller);
    ``aheads``: the grid of beta_A on the CAV ahead (default :data:`DEFAULT_AHEADS`, no such term; e.g.
    :data:`BETA_AS`); ``rings``: the grid of beta_R on the next CAV behind (default :data:`DEFAULT_RINGS`,
    none; e.g. :data:`BETA_RS`)."""
    from sumo_vring.core.errors import DesignError
    behinds = tuple(behinds) if behinds else tuple(sorted({n for n in (1, 2, 3, 5, 8, 10, 15, 20, m) if n <= m}))
    aheads = tuple(sorted(set(aheads))) if aheads is not None else DEFAULT_AHEADS
    rings = tuple(sorted(set(rings))) if rings is not None else DEFAULT_RINGS
    scored = screen(humans, speeds, sigma, m, v_max, behinds, aheads, rings)
    if not scored:
        raise DesignError("no design of the space keeps h_CAV(v) <= h_H(v) at every speed with the CAV's own "
                          "response sup |V_0 / V_L| <= a human's sup |T_H|")
    checked = [d for d in (evaluate(c, humans, speeds, sigma, m) for _, c in scored[:VERIFY])
               if d.plant_stable and d.own_ok]
    best = max(checked, key=lambda d: d.score, default=None)
    if best is None:
        raise DesignError(f"none of the {VERIFY} best screened designs is plant stable, with the CAV's own response "
                          f"<= a human's, at every speed: give other --speeds or --sigma")
    return refine(best, humans, speeds, sigma, m) if do_refine else best


def gain_curve(c: Candidate | None, human: Human, v: float, sigma: float, m: int, omega) -> np.ndarray:
    """|G(i omega)| of one period at v (eq. ATC_H2TTF; the Bloch factor with a term on the next CAV behind,
    :func:`factor`); ``c = None``: a human in the CAV's place, |T_H|^(M+1)."""
    hl = linearise(human.law, v)
    s = 1j * np.asarray(omega, dtype=float)
    if c is None:
        return np.abs(period_gain(EgoChain(hl, (), (hl,) * m), hl, m, s))
    return np.abs(factor(linearise(c.law(sigma), v), hl, m, c.behind, c.reads_ahead, c.reads_ring, s))


def own_curve(c: Candidate, human: Human, v: float, sigma: float, m: int, omega) -> np.ndarray:
    """|V_0 / V_L (i omega)| = |T_F / (1 - T_B T_H^N)| at v: the CAV's response to its leader (the CAV ahead and
    the next CAV behind held, :func:`_leader_chain`), the quantity of the own-response bound."""
    hl = linearise(human.law, v)
    s = 1j * np.asarray(omega, dtype=float)
    lead = _leader_chain(linearise(c.law(sigma), v), hl, m, c.behind, c.reads_ahead, c.reads_ring)
    return np.abs(head_to_tail(lead, s)) / _human_response(hl, s) ** m


def baseline(humans: Sequence[Human], speeds: Sequence[float], m: int) -> dict[tuple[float, str], float]:
    """sup |T_H|^(M+1) per (speed, vtype): the period with a human in the CAV's place (0 % CAVs)."""
    out = {}
    for v in speeds:
        for h in humans:
            hl = linearise(h.law, v)
            out[(v, h.vtype)] = float(sup_gain(lambda s: head_to_tail(EgoChain(hl, (), (hl,) * m), s),
                                               OMEGA_MIN, OMEGA_MAX)[0])
    return out
