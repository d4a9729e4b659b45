"""One ego vehicle among linearised neighbours: the chain every chart and point is computed on.

On a straight road (the lead drives the input V_L)::

    lead -> ahead[k-1] -> ... -> ahead[0] -> ego -> behind[0] -> ... -> behind[N-1]

the ego reads M <= k + 1 vehicles ahead (``ego.c_ahead``, nearest first; the (k + 1)-th is the lead) and
the connected vehicles behind at the distances ``connected`` (``ego.c_behind``, 1..N). A negative distance
-a names a connected vehicle *ahead* instead, the a-th ahead of the ego (a <= k + 1, the lead at k + 1; on a
ring of K units any a <= K (N + 1) - 1): a term of ``c_behind`` (same form, e^{-s tau} c_b s / D) that reads,
e.g., the CAV ahead (issue 16 §2, the open world's ``pick = "cav-ahead"``). On a ring
(``ring=True``, no ``ahead``) the ego and its N followers close the loop: the m-th vehicle ahead of the ego is
behind[N - m]. Every link is a :class:`~sumo_vring.analysis.linearise.LinearLink` whose coefficients may be
arrays (one value per chart pixel, broadcast together); they come from linearising the registered laws
(:func:`sumo_vring.analysis.laws.law_chain`, or a scenario's vehicles).

With T_j the link TF of each neighbour (:func:`~sumo_vring.analysis.transfer.link_terms`), P_m = prod_{j >= m}
T(ahead[j - 1]) (V_m = P_m V_L, P_{k+1} = 1) and Q_n = prod_{j <= n} T(behind[j - 1]) (V_-n = Q_n V_0):

* straight: G = V_-N / V_L = Q_N (sum_m num_m P_m + sum_{a} back_a P_a) / R,  R = den - sum_n back_n
  Q_{connected[n]} (n over the terms behind, a over those ahead: feedforward, like num_m);
* ring:     R = den - sum_m num_m Q_{N+1-m} - sum_n back_n Q_{connected[n]} (R(0) = 0: the trivial root), a
  term ahead entering as the vehicle ahead it reads, like num_m;
  a ring of K identical units (``copies``: K egos, each followed by its N humans) factors into K Fourier
  modes, :func:`parts` with ``mode``.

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
from sumo_vring.analysis.transfer import degree as link_degree, link_terms

COEFFS = ("c_h", "c_v", "delay")


@dataclass(frozen=True)
class EgoChain:
    ego: LinearLink
    ahead: tuple[LinearLink, ...] = ()     #: neighbours between the lead and the ego, nearest the ego first
    behind: tuple[LinearLink, ...] = ()    #: followers, nearest first
    connected: tuple[int, ...] = ()        #: distance behind (1..N) of each ego.c_behind entry
    ring: bool = False
    name: str = ""                         #: the ego's law (:func:`laws.law_chain`), the label of its charts
    copies: int = 1                        #: ring only: K identical units (ego + its N followers) around it

    def __post_init__(self) -> None:
        n, m = len(self.behind), len(self.ego.c_ahead)
        if len(self.connected) != len(self.ego.c_behind):
            raise AnalysisError(f"chain: the ego reads {len(self.ego.c_behind)} connected vehicle(s) behind, "
                                f"{len(self.connected)} distance(s) given")
        room = self.copies * (n + 1) - 1 if self.ring else len(self.ahead) + 1
        for d in self.connected:
            if d > n:
                raise AnalysisError(f"chain: connected vehicle at distance {d} behind, only {n} follow the ego")
            if -d > room:
                raise AnalysisError(f"chain: connected vehicle at distance {-d} ahead, only {room} "
                                    f"{'besides the ego on the ring' if self.ring else '(incl. the lead)'} "
                                    f"are ahead of it")
        if not (isinstance(self.copies, int) and self.copies >= 1):
            raise AnalysisError(f"chain: copies = {self.copies!r}: must be an integer >= 1")
        if self.copies > 1 and not self.ring:
            raise AnalysisError("chain: several copies of the ego's unit only on a ring")
        if self.ring:
            if self.ahead:
                raise AnalysisError("ring: the vehicles ahead of the ego are its followers; give none 'ahead'")
            if m > self.copies * (n + 1) - 1:
                raise AnalysisError(f"ring: the ego reads {m} vehicles ahead, the ring has "
                                    f"{self.copies * (n + 1) - 1} besides it")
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
        connection at distance 0 (ATC with N = 0: beta_B (v_0 - v_0)) is folded into c_v; one at distance -a
        reads the a-th vehicle ahead (the lead, index -1, at a = k + 1; on a ring, around it)."""
        ego = self.ego
        conn = [(d, c) for d, c in zip(self.connected, ego.c_behind)]
        folded = sum(float(c) for d, c in conn if d == 0)
        conn = [(d, c) for d, c in conn if d != 0]
        ego = replace(ego, c_v=float(ego.c_v) + folded, c_behind=tuple(float(c) for _, c in conn))
        k = len(self.ahead)
        unit = tuple(reversed(self.ahead)) + (ego,) + self.behind
        links, behind = (), []
        for c in range(self.copies):          # a ring of K units: unit c starts at c (N + 1)
            start = len(links)
            links += unit
            row = [()] * len(unit)
            row[k] = tuple((start + k + d) % (self.copies * len(unit)) if self.ring else start + k + d
                           for d, _ in conn)
            behind += row
        return LinearChain(tuple(_scalar(l) for l in links), tuple(behind), self.ring)


def _scalar(l: LinearLink) -> LinearLink:
    return replace(map_coefficients(l, lambda x: float(np.asarray(x))), headway_term=bool(l.headway_term))


def map_coefficients(link: LinearLink, t) -> LinearLink:
    """The link with t applied to every coefficient (c_h, c_v, c_ahead, c_behind, delay, c_accel, c_int,
    int_h, int_v, drag)."""
    return LinearLink(t(link.c_h), t(link.c_v), tuple(map(t, link.c_ahead)), tuple(map(t, link.c_behind)),
                      t(link.delay), link.headway_term, t(link.c_accel), t(link.c_int), t(link.int_h),
                      t(link.int_v), t(link.drag))


def take(link: LinearLink, index) -> LinearLink:
    """The link's coefficients at some pixels: 2-d (grid) fields indexed by ``index``, others kept."""
    return map_coefficients(link, lambda x: np.asarray(x)[index] if np.ndim(x) == 2 else x)


def expand(link: LinearLink) -> LinearLink:
    """Array fields get a trailing frequency axis."""
    return map_coefficients(link, lambda x: np.asarray(x)[..., None] if np.ndim(x) else x)


def coefficients(link: LinearLink) -> tuple:
    """Every coefficient of the link (scalars or arrays)."""
    return (link.c_h, link.c_v, link.delay, link.c_accel, link.c_int, link.int_h, link.int_v, link.drag,
            *link.c_ahead, *link.c_behind)


def is_grid(link: LinearLink) -> bool:
    return any(np.ndim(x) == 2 for x in coefficients(link))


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


def ahead_in_ring(m: int, n: int) -> tuple[int, int]:
    """The m-th vehicle ahead of an ego on a ring of units (ego + n followers): (q, p) with q = ceil(m / (n + 1))
    units back, the p = q (n + 1) - m -th follower of that unit's ego (p = 0: the ego)."""
    q = -(-m // (n + 1))
    return q, q * (n + 1) - m


def parts(chain: EgoChain, s, mode: int = 0):
    """(num, R, degree): G(s) = num / R on a straight road (num = 0 on a ring), R of the module docstring,
    ``degree`` its leading power of s (3 with an integral state, 2, or 1 where the ego's c_h = 0 and s was
    cancelled). On a ring of K = ``chain.copies`` units, R of Fourier mode ``mode`` (0..K-1): with
    w = e^{i 2 pi mode / K} the m-th vehicle ahead, q units back at position p (:func:`ahead_in_ring`), has
    the speed Q_p w^{-q} V_0, so R_k = den - sum_m num_m Q_p w^{-q} - sum_n back_n Q_{connected[n]}; the
    characteristic function of the ring is prod_k R_k times the followers' own D_j^K (K = 1: the module
    docstring's R)."""
    s = np.asarray(s, dtype=complex)
    cache: dict = {}
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        den, nums, backs = link_terms(chain.ego, s)
        q = _identical_powers(chain.behind, s, cache)
        r = den
        fore = []                                     # (a, back): terms reading the a-th vehicle ahead
        for d, b in zip(chain.connected, backs):
            if d < 0:
                fore.append((-d, b))
            else:
                r = r - b * q(d)
        if chain.ring:
            n = chain.n
            w = np.exp(2j * np.pi * mode / chain.copies)
            for m, a in list(enumerate(nums, start=1)) + fore:
                back_units, pos = ahead_in_ring(m, n)
                r = r - a * q(pos) * (w ** (-back_units) if mode else 1.0)
            num = np.zeros_like(r)
        else:
            k = len(chain.ahead)
            pm = [1.0] * (k + 2)                      # pm[m] = P_m, V_m = P_m V_L (m = k + 1: the lead)
            for j in range(k, 0, -1):
                den_j, nums_j, _ = link_terms(chain.ahead[j - 1], s)
                pm[j] = nums_j[0] / den_j * pm[j + 1]
            total = 0.0
            for m, a in list(enumerate(nums, start=1)) + fore:
                total = total + a * pm[m]
            num = q(chain.n) * total
    degree = link_degree(chain.ego)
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
    return den, link_degree(link)
