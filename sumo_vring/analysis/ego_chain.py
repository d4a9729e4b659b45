"""One ego vehicle among linearised neighbours: the chain every chart and point is computed on.

On a straight road (the lead drives the input V_L)::

    lead -> ahead[k-1] -> ... -> ahead[0] -> ego -> behind[0] -> ... -> behind[N-1]

the ego reads M <= k + 1 vehicles ahead (``ego.c_ahead``, nearest first; the (k + 1)-th is the lead) and
the connected vehicles behind at the distances ``connected`` (``ego.c_behind``, 1..N). On a ring
(``ring=True``, no ``ahead``) the ego and its N followers close the loop: the m-th vehicle ahead of the ego is
behind[N - m]. Every link is a :class:`~sumo_vring.analysis.linearise.LinearLink` whose coefficients may be
arrays (one value per chart pixel, broadcast together); they come from the paper's closed forms
(:mod:`sumo_vring.analysis.closed_forms`, the fast path) or from linearising any registered law.

With T_j the link TF of each neighbour (:func:`~sumo_vring.analysis.transfer.link_terms`), P_m = prod_{j >= m}
T(ahead[j - 1]) (V_m = P_m V_L, P_{k+1} = 1) and Q_n = prod_{j <= n} T(behind[j - 1]) (V_-n = Q_n V_0):

* straight: G = V_-N / V_L = Q_N sum_m num_m P_m / R,  R = den - sum_n back_n Q_{connected[n]};
* ring:     R = den - sum_m num_m Q_{N+1-m} - sum_n back_n Q_{connected[n]} (R(0) = 0: the trivial root).

The characteristic function of the whole chain is prod_j D_j(s) R(s) (the ego's row is the only one that
reaches back: Schur complement), so its unstable roots are those of R plus each neighbour's own
(eq. ATC_plant_stability_decomposition, second line, for any law).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from sumo_vring.analysis.chain import LinearChain
from sumo_vring.analysis.errors import AnalysisError
from sumo_vring.analysis.linearise import LinearLink
from sumo_vring.analysis.transfer import link_terms

COEFFS = ("c_h", "c_v", "delay")


@dataclass(frozen=True)
class EgoChain:
    ego: LinearLink
    ahead: tuple[LinearLink, ...] = ()     #: neighbours between the lead and the ego, nearest the ego first
    behind: tuple[LinearLink, ...] = ()    #: followers, nearest first
    connected: tuple[int, ...] = ()        #: distance behind (1..N) of each ego.c_behind entry
    ring: bool = False

    def __post_init__(self) -> None:
        n, m = len(self.behind), len(self.ego.c_ahead)
        if len(self.connected) != len(self.ego.c_behind):
            raise AnalysisError(f"chain: the ego reads {len(self.ego.c_behind)} connected vehicle(s) behind, "
                                f"{len(self.connected)} distance(s) given")
        for d in self.connected:
            if not 0 <= d <= n:
                raise AnalysisError(f"chain: connected vehicle at distance {d} behind, only {n} follow the ego")
        if self.ring:
            if self.ahead:
                raise AnalysisError("ring: the vehicles ahead of the ego are its followers; give none 'ahead'")
            if m > n:
                raise AnalysisError(f"ring: the ego reads {m} vehicles ahead, the ring has {n} besides it")
        elif m > len(self.ahead) + 1:
            raise AnalysisError(f"chain: the ego reads {m} vehicles ahead, only {len(self.ahead) + 1} "
                                f"(incl. the lead) exist; put {m - 1} vehicles between the lead and the ego")
        for k, l in enumerate(self.ahead + self.behind):
            if len(l.c_ahead) != 1 or l.c_behind:
                raise AnalysisError(f"chain: neighbour {k} must read exactly the vehicle ahead (a human driver "
                                    f"or an ACC-like law), it reads {len(l.c_ahead)} ahead and "
                                    f"{len(l.c_behind)} behind")

    @property
    def n(self) -> int:
        return len(self.behind)

    @property
    def links(self) -> tuple[LinearLink, ...]:
        return (self.ego,) + self.ahead + self.behind

    def map_links(self, f) -> "EgoChain":
        """The same chain with every link replaced by f(link) (slicing / expanding array coefficients)."""
        return replace(self, ego=f(self.ego), ahead=tuple(f(l) for l in self.ahead),
                       behind=tuple(f(l) for l in self.behind))

    def linear_chain(self) -> LinearChain:
        """The chain (scalar coefficients) as a LinearChain for the spectral root finder and chain_tf; a
        connection at distance 0 (ATC with N = 0: beta_B (v_0 - v_0)) is folded into c_v."""
        ego = self.ego
        conn = [(d, c) for d, c in zip(self.connected, ego.c_behind)]
        folded = sum(float(c) for d, c in conn if d == 0)
        conn = [(d, c) for d, c in conn if d != 0]
        ego = replace(ego, c_v=float(ego.c_v) + folded, c_behind=tuple(float(c) for _, c in conn))
        k = len(self.ahead)
        links = tuple(reversed(self.ahead)) + (ego,) + self.behind
        behind = [()] * len(links)
        behind[k] = tuple(k + d for d, _ in conn)
        return LinearChain(tuple(_scalar(l) for l in links), tuple(behind), self.ring)


def _scalar(l: LinearLink) -> LinearLink:
    f = lambda x: float(np.asarray(x))
    return LinearLink(f(l.c_h), f(l.c_v), tuple(map(f, l.c_ahead)), tuple(map(f, l.c_behind)), f(l.delay),
                      bool(l.headway_term), f(l.c_accel))


def map_coefficients(link: LinearLink, t) -> LinearLink:
    """The link with t applied to every coefficient (c_h, c_v, c_ahead, c_behind, delay, c_accel)."""
    return LinearLink(t(link.c_h), t(link.c_v), tuple(map(t, link.c_ahead)), tuple(map(t, link.c_behind)),
                      t(link.delay), link.headway_term, t(link.c_accel))


def take(link: LinearLink, index) -> LinearLink:
    """The link's coefficients at some pixels: 2-d (grid) fields indexed by ``index``, others kept."""
    return map_coefficients(link, lambda x: np.asarray(x)[index] if np.ndim(x) == 2 else x)


def expand(link: LinearLink) -> LinearLink:
    """Array fields get a trailing frequency axis."""
    return map_coefficients(link, lambda x: np.asarray(x)[..., None] if np.ndim(x) else x)


def is_grid(link: LinearLink) -> bool:
    return any(np.ndim(x) == 2 for x in (link.c_h, link.c_v, link.delay, link.c_accel, *link.c_ahead,
                                          *link.c_behind))


def _products(links, s, cache):
    """Cumulative products [1, T_1, T_1 T_2, ...] of the links' TFs (each distinct link evaluated once)."""
    out = [1.0]
    for l in links:
        key = id(l)
        if key not in cache:
            den, nums, _ = link_terms(l, s)
            cache[key] = nums[0] / den
        out.append(out[-1] * cache[key])
    return out


def parts(chain: EgoChain, s):
    """(num, R, degree): G(s) = num / R on a straight road (num = 0 on a ring), R of the module docstring,
    ``degree`` its leading power of s (2, or 1 where the ego's c_h = 0 and s was cancelled)."""
    s = np.asarray(s, dtype=complex)
    cache: dict = {}
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        den, nums, backs = link_terms(chain.ego, s)
        q = _identical_powers(chain.behind, s, cache)
        r = den
        for d, b in zip(chain.connected, backs):
            r = r - b * q(d)
        if chain.ring:
            n = chain.n
            for m, a in enumerate(nums, start=1):
                r = r - a * q(n + 1 - m)
            num = np.zeros_like(r)
        else:
            k = len(chain.ahead)
            pm = [1.0] * (k + 2)                      # pm[m] = P_m, V_m = P_m V_L (m = k + 1: the lead)
            for j in range(k, 0, -1):
                den_j, nums_j, _ = link_terms(chain.ahead[j - 1], s)
                pm[j] = nums_j[0] / den_j * pm[j + 1]
            total = 0.0
            for m, a in enumerate(nums, start=1):
                total = total + a * pm[m]
            num = q(chain.n) * total
    degree = np.where(np.asarray(chain.ego.c_h) != 0.0, 2, 1)
    return num, r, degree


def _identical_powers(links, s, cache):
    """q(n) = prod_{j <= n} T(links[j - 1]); powers of one TF when every link is the same object."""
    if links and all(l is links[0] for l in links):
        den, nums, _ = link_terms(links[0], s)
        t = nums[0] / den
        return lambda n: t ** n if n else 1.0
    prods = _products(links, s, cache)
    return lambda n: prods[n]


def head_to_tail(chain: EgoChain, s):
    """G(s) = V_-N / V_L of a straight chain."""
    num, r, _ = parts(chain, s)
    with np.errstate(invalid="ignore", divide="ignore"):
        return num / r


def own_parts(link: LinearLink, s):
    """(D_j(s) in the normalised form of :func:`parts`, degree) of one neighbour by itself."""
    den, _, _ = link_terms(link, s)
    return den, np.where(np.asarray(link.c_h) != 0.0, 2, 1)
