"""A compiled batch loop (numba, optional): the steps of :class:`sumo_vring.engines.step.StepModel` fused per vehicle.

The numpy loop of :mod:`sumo_vring.engines.batch` walks ~60 array passes per step over arrays [runs, n];
this kernel does the same arithmetic in five passes per step, each a loop over the vehicles and, inside, over
the runs (vectorised: the runs are independent), in the same order, so its numbers are the numpy engine's
(the tests ask 1e-12 and measure bit for bit: no fast-math, no fused multiply-add).
It is used only where it is that same model, and the numpy loop stays the reference:

* numba installed (``pip install 'sumo-vring[fast]'``) and not switched off (``SUMO_VRING_KERNEL=numpy``);
* laws OVM, CC, ACC, CCC, TC, ATC, CTC (with ``gamma = 0``), whose formulas are written out in
  :func:`_run`; no V2X link model, replay, stateful law, power limit, road resistance or held history.

Anything else runs the numpy loop, unchanged. Per vehicle and step (eq. dyn, the laws' equations):

    h = s_leader + wrap - s - l;   a = sat((1 - f) u_{k-d} + f u_{k-d-1});   lead: a = a_lead(t_k)
    v' = max(0, v + a dt) (a_real = -v/dt on a stop);   s' = s + dt/2 (v + v')
    u_k = law(h, v, v_ahead, v_behind)  -> delay line;   w' = w + dt/2 (p(v, a) + p(v', a))
"""

from __future__ import annotations

import dataclasses
import importlib.util
import os
from dataclasses import dataclass

import numpy as np

#: numba (the optional extra) is imported, and the compiled loop loaded from its cache, on the first run that
#: uses it (:func:`compiled`), not when this module is imported: ~0.3 s of import and ~0.5 s of cache load
#: that a run on the numpy loop never pays
_HAS_NUMBA = importlib.util.find_spec("numba") is not None

#: law kinds of the kernel
NONE, OVM, FEEDBACK, CC = 0, 1, 2, 3
#: run outcomes in the kernel's status array
OK, COLLISION, UNSTABLE = 0, 1, 2


def available() -> bool:
    """Whether the compiled loop may be used (built ahead of time, or numba importable; not switched off by
    SUMO_VRING_KERNEL=numpy)."""
    return os.environ.get("SUMO_VRING_KERNEL", "") != "numpy" and (_HAS_NUMBA or _aot_ready())


def _aot_ready() -> bool:
    """Whether the loop built ahead of time for this kernel.py is there (:mod:`.kernel_aot`) and not switched
    off (SUMO_VRING_KERNEL=jit)."""
    from sumo_vring.engines import kernel_aot
    return kernel_aot.ready()


_compiled = None


def compiled():
    """The compiled :func:`_run`: the module built ahead of time (:mod:`.kernel_aot`) where it is there for this
    kernel.py, else numba's (imported, and the loop loaded from its cache, on the first call)."""
    global _compiled
    if _compiled is None and _aot_ready():
        from sumo_vring.engines import kernel_aot
        _compiled = kernel_aot.load("run")
    if _compiled is None:
        import numba
        # helpers inlined: a call passing a dozen arrays costs more than the arithmetic (reference counts)
        inline = numba.njit(cache=True, inline="always", error_model="numpy")
        globals().update({h: inline(globals()[h + "_py"]) for h in INLINED})
        _compiled = numba.njit(cache=True, nogil=True, error_model="numpy")(_run)
    return _compiled


def loaded() -> bool:
    """Whether numba's compiled loop has run in this process (numba and its target loaded: more numba is
    cheap; the loop built ahead of time loads no numba)."""
    return _compiled is not None and bool(getattr(_compiled, "signatures", ()))


@dataclass
class Plan:
    """Every number the kernel needs, as arrays [runs, n] (or [n] for what every run shares)."""

    kind: np.ndarray      #: law kind per vehicle [n]
    quad: np.ndarray      #: quadratic range policy [n]
    refc: np.ndarray      #: CC with a constant reference speed [n]
    ahead1: np.ndarray    #: index of the nearest vehicle ahead the law reads [n]
    alpha: np.ndarray
    beta: np.ndarray      #: OVM beta_H, CC beta
    h_st: np.ndarray
    h_go: np.ndarray
    v_max: np.ndarray
    v_ref: np.ndarray
    src: np.ndarray       #: [runs, n, M] vehicle of each speed-feedback term, in the law's order
    gain: np.ndarray      #: [runs, n, M] its gain
    nterm: np.ndarray     #: [n] terms per vehicle


def _known_laws():
    from controllers.cruise import ACC, CC as _CC, CCC
    from controllers.human import OVM as _OVM
    from controllers.traffic import ATC, CTC, TC
    return _OVM, _CC, ACC, CCC, TC, ATC, CTC


def _zero(x) -> bool:
    return np.ndim(x) == 0 and float(x) == 0.0


def plan(model, energy, runs: int) -> Plan | None:
    """The kernel's plan of a StepModel over arrays [runs, n], or None where it is not that model."""
    chain = model.chain
    if not available() or model.v2x is not None or model.replays or model.stateful:
        return None
    if getattr(model, "dynamics", None) is not None or getattr(model, "accel_feedback", False):
        return None
    if getattr(chain, "hold", None) is not None or getattr(model, "recorded_history", ()):
        return None
    if np.any(np.asarray(model.delay.buffer) != 0.0) or (model.lead_accel is not None) != bool(chain.has_lead):
        return None
    OVM_, CC_, ACC, CCC, TC, ATC, CTC = _known_laws()
    n = chain.n
    shape = (runs, n)
    kind = np.zeros(n, dtype=np.int64)
    quad = np.zeros(n, dtype=np.bool_)
    refc = np.zeros(n, dtype=np.bool_)
    ahead1 = np.zeros(n, dtype=np.int64)
    f64 = {k: np.zeros(shape) for k in ("alpha", "beta", "h_st", "h_go", "v_max", "v_ref")}
    terms: dict[int, list[tuple[np.ndarray, np.ndarray]]] = {}
    for g in chain.groups:
        law, m = g.law, np.asarray(g.members)
        if type(law) not in (OVM_, CC_, ACC, CCC, TC, ATC, CTC) or not _zero(getattr(law, "gamma", 0.0)):
            return None
        known = {"alpha", "beta", "betas", "beta_b", "betas_behind", "sigma", "tau", "policy", "reference",
                 "v_ref", "gamma"}
        if {f.name for f in dataclasses.fields(law)} - known:
            return None                                   # a field this kernel does not know of
        pol = law.policy
        if pol.shape not in ("linear", "quadratic"):
            return None

        def put(name, value):
            f64[name][:, m] = np.broadcast_to(np.asarray(value, dtype=float), (runs, m.size))

        put("h_st", pol.h_st), put("h_go", pol.h_go), put("v_max", pol.v_max)
        quad[m] = pol.shape == "quadratic"
        ahead = [np.broadcast_to(np.asarray(row), (runs, m.size)) for row in g.ahead]
        behind = [np.broadcast_to(np.asarray(row), (runs, m.size)) for row in g.behind]
        if ahead:
            if not all(np.all(a == a[:1]) for a in ahead[:1]):
                return None
            ahead1[m] = ahead[0][0]
        if type(law) is OVM_:
            kind[m] = OVM
            put("alpha", law.alpha), put("beta", law.beta)
            continue
        if type(law) in (CC_, TC):
            kind[m] = CC
            put("beta", law.beta), put("v_ref", law.v_ref)
            refc[m] = law.reference == "constant"
            gains = list(law.betas_behind) if type(law) is TC else []
            sources = behind
        else:
            kind[m] = FEEDBACK
            put("alpha", law.alpha)
            if type(law) is ACC:
                gains, sources = [law.beta], ahead[:1]
            elif type(law) is CCC:
                gains, sources = list(law.betas), ahead
            elif type(law) is ATC:
                gains, sources = [law.beta] + list(law.gains_behind), ahead[:1] + behind
            else:
                gains, sources = list(law.betas) + list(law.betas_behind), ahead + behind
        if len(gains) != len(sources):
            return None
        for col, j in enumerate(m):
            terms[int(j)] = [(src[:, col], np.broadcast_to(np.asarray(gn, dtype=float), (runs, m.size))[:, col])
                             for gn, src in zip(gains, sources) if not _zero(gn)]
    M = max([len(t) for t in terms.values()] + [1])
    src = np.zeros((runs, n, M), dtype=np.int64)
    gain = np.zeros((runs, n, M))
    nterm = np.zeros(n, dtype=np.int64)
    for j, t in terms.items():
        nterm[j] = len(t)
        for i, (s_idx, g_val) in enumerate(t):
            src[:, j, i], gain[:, j, i] = s_idx, g_val
    return Plan(kind, quad, refc, ahead1, src=src, gain=gain, nterm=nterm, **f64)


def _w(x, v_max):
    """W(v) = min(v, v_max) as np.minimum (NaN propagates)."""
    return x if (x != x or x <= v_max) else v_max


def _policy(h, h_st, h_go, v_max, quad):
    """V(h) of controllers.policies.RangePolicy.__call__, operation by operation."""
    x = (h - h_st) / (h_go - h_st)
    if x != x:
        return v_max * x
    x = 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)
    if quad:
        y = 1.0 - x
        x = 1.0 - y * y
    return v_max * x


def _fmax0(x):
    """np.maximum(0.0, x) (NaN propagates)."""
    return x if (x != x or x > 0.0) else 0.0


def _run(k0, k1, K, dt, s, v, w, lead_a, lead_col, has_lead, leader, wrap, length, a_min, a_max, d, f, size, a_r, c_r,
         real, p_kind, p_quad, p_refc, p_ahead1, alpha, beta, h_st, h_go, v_max, v_ref, src, gain, nterm,
         record, out, min_v, min_h, status, last, h_end, buf, h, u, a, s1, v1, alive, hit, finite):
    """Steps k0 .. k1 - 1 (at most K) of every run still going (``status`` 0; see the module docstring).

    Every per-vehicle array is [n, runs] (vehicle-major: a vehicle's numbers over the runs are contiguous, so
    each pass below is one loop over the runs that the compiler vectorises; the runs are independent, every
    operation elementwise over them as in the numpy loop). ``s, v, w`` are the state at t_k0 and become the
    state after the last step; ``buf`` [size, n, runs] the delay lines (zero before step 0); ``h .. v1`` hold
    h, u, a_realised, s_next, v_next of the last step; ``src, gain`` [n, terms, runs]; ``lead_a`` [steps,
    profiles] the lead's prescribed accelerations, run r's in column ``lead_col[r]``; ``out`` [6, rows, runs,
    n] every step if ``record``; ``alive, hit, finite`` [runs] are scratch. A run that ends (collision,
    non-finite state) keeps its state, minima and records of that step: every later write to them is masked.
    The batch engine calls this once for the whole run, the single-run loop once per step."""
    n, R = s.shape
    half = 0.5 * dt
    for r in range(R):
        alive[r] = status[r] == OK
    slot = k0 % size - 1
    for k in range(k0, min(k1, K + 1)):
        slot = slot + 1 if slot + 1 < size else 0     # k % size, without a division per step
        for i in range(n):
            li = leader[i]
            for r in range(R):
                h[i, r] = s[li, r] + wrap[i, r] - s[i, r] - length[i, r]
        if has_lead:
            for r in range(R):
                h[0, r] = np.nan
        for i in range(n):
            j = slot - d[i]                                # (k - d) % size, as 1 <= d < size - 1
            j = j + size if j < 0 else j
            j1 = j - 1 if j > 0 else size - 1
            fi = f[i]
            for r in range(R):
                u0 = buf[j, i, r]
                ua = u0 if fi == 0.0 else (1.0 - fi) * u0 + fi * buf[j1, i, r]
                lo = -a_min[i, r]
                ua = ua if (ua != ua or ua >= lo) else lo
                ua = ua if (ua != ua or ua <= a_max[i, r]) else a_max[i, r]
                vi = v[i, r]
                vf = vi + ua * dt
                stop = vf < 0.0
                v1[i, r] = 0.0 if stop else vf
                a[i, r] = -vi / dt if stop else ua
                s1[i, r] = s[i, r] + half * (vi + v1[i, r])
        if has_lead:   # the lead's row again, from its prescribed acceleration (a pass of its own: a look-up
            for r in range(R):   # of each run's profile inside the loop above kept it from being vectorised)
                ua = lead_a[k, lead_col[r]]
                vi = v[0, r]
                vf = vi + ua * dt
                stop = vf < 0.0
                v1[0, r] = 0.0 if stop else vf
                a[0, r] = -vi / dt if stop else ua
                s1[0, r] = s[0, r] + half * (vi + v1[0, r])
        for i in range(n):
            # u_i from the snapshot (h, v): the laws' formulas in the order numpy evaluates them
            # (written out here: a helper taking the arrays costs more than the arithmetic)
            kind, quad, ahead, nt = p_kind[i], p_quad[i], p_ahead1[i], nterm[i]
            if kind == NONE:
                for r in range(R):
                    u[i, r] = 0.0
            elif kind == OVM:
                for r in range(R):
                    vi = v[i, r]
                    u[i, r] = alpha[i, r] * (_policy(h[i, r], h_st[i, r], h_go[i, r], v_max[i, r], quad) - vi) \
                        + beta[i, r] * (v[ahead, r] - vi)
            else:
                refc = p_refc[i]
                for r in range(R):
                    vi = v[i, r]
                    total = 0.0
                    for t in range(nt):
                        total = total + gain[i, t, r] * (_w(v[src[i, t, r], r], v_max[i, r]) - vi)
                    if kind == FEEDBACK:
                        ui = alpha[i, r] * (_policy(h[i, r], h_st[i, r], h_go[i, r], v_max[i, r], quad) - vi) + total
                    else:   # CC, TC
                        ref = v_ref[i, r] if refc else _w(v[ahead, r], v_max[i, r])
                        ui = beta[i, r] * (ref - vi) + 0.0 * h[i, r]
                        if nt > 0:
                            ui = ui + total
                    u[i, r] = ui
            for r in range(R):
                buf[slot, i, r] = u[i, r]
        if has_lead:
            for r in range(R):
                u[0, r] = lead_a[k, lead_col[r]]
        if record:
            for r in range(R):
                if alive[r]:
                    for i in range(n):
                        out[0, k, r, i] = s[i, r]
                        out[1, k, r, i] = v[i, r]
                        out[2, k, r, i] = u[i, r]
                        out[3, k, r, i] = a[i, r]
                        out[4, k, r, i] = h[i, r]
                        out[5, k, r, i] = w[i, r]
        # minima as np.minimum (NaN propagates), then the run's end: collision, else non-finite
        for r in range(R):
            hit[r] = False
            finite[r] = True
        for i in range(n):
            for r in range(R):
                x = v[i, r]
                m = min_v[i, r]
                if alive[r] and m == m and (x != x or x < m):
                    min_v[i, r] = x
                x = h[i, r]
                m = min_h[i, r]
                if alive[r] and m == m and (x != x or x < m):
                    min_h[i, r] = x
                if real[i, r]:
                    if h[i, r] <= 0.0:
                        hit[r] = True
                    # x - x is 0 for a finite x and NaN for inf or NaN
                    if (s[i, r] - s[i, r]) + (v[i, r] - v[i, r]) + (u[i, r] - u[i, r]) + (s1[i, r] - s1[i, r]) \
                            + (v1[i, r] - v1[i, r]) != 0.0:
                        finite[r] = False
        for r in range(R):
            if alive[r] and (hit[r] or not finite[r]):
                alive[r] = False
                status[r] = COLLISION if hit[r] else UNSTABLE
                last[r] = k
                for i in range(n):
                    h_end[i, r] = h[i, r]
        if k == K:
            break
        for i in range(n):
            for r in range(R):
                vi, v2, ai = v[i, r], v1[i, r], a[i, r]
                p0 = vi * _fmax0(ai + a_r[r] + c_r[r] * vi * vi)
                p1 = v2 * _fmax0(ai + a_r[r] + c_r[r] * v2 * v2)
                if alive[r]:
                    w[i, r] = w[i, r] + half * (p0 + p1)
                    s[i, r] = s1[i, r]
                    v[i, r] = v2


_w_py, _policy_py, _fmax0_py = _w, _policy, _fmax0
#: the helpers :func:`_run` calls, inlined where it is compiled (here, and in sumo_vring.kernel_build); each
#: one's Python function is kept as ``<name>_py``
INLINED = ("_w", "_policy", "_fmax0")


class Loop:
    """The compiled loop of one StepModel over runs (see :func:`_run`): the arguments packed once, every
    per-vehicle array vehicle-major ([n, runs]), the state :meth:`steps` updates too."""

    def __init__(self, p: Plan, model, energy, runs: int, lead_a, real, K: int, dt: float, record: bool,
                 lead_col=None):
        chain, R, n = model.chain, runs, model.chain.n
        shape = (R, n)
        # every array C-ordered and writable (copies): the one argument type of each (kernel_aot.RUN)
        full = lambda x: np.ascontiguousarray(np.broadcast_to(np.asarray(x, dtype=float), shape).T)
        per_run = lambda x: np.array(np.broadcast_to(np.asarray(x, dtype=float).reshape(-1), (R,)), order="C")
        terms = lambda x: np.ascontiguousarray(np.transpose(x, (1, 2, 0)))
        # the lead's profiles [K + 1, profiles] and each run's column: one column for all runs, or one per run
        # where no lead_col says which (the 651 runs of a map share one profile, not 651 copies of it)
        lead = np.zeros((K + 1, 1)) if lead_a is None else np.ascontiguousarray(
            np.asarray(lead_a, dtype=float).reshape(K + 1, -1))
        if lead_col is None:
            lead_col = np.zeros(R, dtype=np.int64) if lead.shape[1] == 1 else np.arange(R, dtype=np.int64)
        lead_col = np.array(lead_col, dtype=np.int64)
        self.K, self.dt, self.record = K, dt, record
        self._run = compiled()
        self.out = np.full((6, K + 1, R, n), np.nan) if record else np.zeros((6, 1, 1, 1))
        self.min_v, self.min_h = np.full((n, R), np.inf), np.full((n, R), np.inf)
        self.status, self.last = np.zeros(R, dtype=np.int64), np.full(R, K, dtype=np.int64)
        self.h_end = np.full((n, R), np.nan)
        size = int(model.delay.size)
        self.buf = np.zeros((size, n, R))
        self.h, self.u, self.a, self.s1, self.v1 = (np.full((n, R), np.nan) for _ in range(5))
        real_ = (np.ones((n, R), dtype=np.bool_) if real is None
                 else np.ascontiguousarray(np.asarray(real, dtype=np.bool_).T))
        scratch = (np.ones(R, dtype=np.bool_), np.zeros(R, dtype=np.bool_), np.ones(R, dtype=np.bool_))
        self._model = (lead, lead_col, bool(chain.has_lead), np.array(chain.leader, dtype=np.int64), full(chain.wrap),
                       full(chain.lengths), full(chain.a_min), full(chain.a_max),
                       np.array(model.delay.d, dtype=np.int64), np.array(model.delay.f, dtype=float), size,
                       per_run(energy.a_r), per_run(energy.c_r), real_, p.kind, p.quad, p.refc, p.ahead1,
                       *(full(x) for x in (p.alpha, p.beta, p.h_st, p.h_go, p.v_max, p.v_ref)), terms(p.src),
                       terms(p.gain), p.nterm, bool(record), self.out, self.min_v, self.min_h, self.status, self.last,
                       self.h_end, self.buf, self.h, self.u, self.a, self.s1, self.v1, *scratch)

    def steps(self, k0: int, k1: int, s: np.ndarray, v: np.ndarray, w: np.ndarray) -> None:
        """Steps k0 .. k1 - 1: ``s, v, w`` [n, runs] (float64, C order) are updated in place."""
        self._run(k0, k1, self.K, self.dt, s, v, w, *self._model)


def run(p: Plan, model, energy, s: np.ndarray, v: np.ndarray, lead_a, real, K: int, dt: float, record: bool,
        lead_col=None):
    """The whole batch loop compiled: (w, min_v, min_h, status codes, last steps, h at the end, out), the
    per-vehicle ones [runs, n] as ``s`` and ``v``; ``lead_a`` [K + 1, profiles] and ``lead_col`` as
    :class:`Loop` takes them."""
    R = s.shape[0]
    loop = Loop(p, model, energy, R, lead_a, real, K, dt, record, lead_col)
    s, v = np.ascontiguousarray(np.asarray(s, dtype=float).T), np.ascontiguousarray(np.asarray(v, dtype=float).T)
    w = np.zeros(s.shape)
    loop.steps(0, K + 1, s, v, w)
    return (w.T, loop.min_v.T, loop.min_h.T, loop.status, loop.last, loop.h_end.T,
            (loop.out if record else None))


class SingleRun:
    """The compiled step of the single-run loop (:func:`sumo_vring.engines.single.run_steps`): one call per step."""

    def __init__(self, p: Plan, model, energy, lead_a, K: int, dt: float):
        self.loop = loop = Loop(p, model, energy, 1, lead_a, None, K, dt, False)
        n = model.chain.n
        self.w = np.zeros((n, 1))
        self._s, self._v = np.zeros((n, 1)), np.zeros((n, 1))   # the loop's state, updated in place
        self._out = (loop.h[:, 0], loop.u[:, 0], loop.a[:, 0], loop.s1[:, 0], loop.v1[:, 0])

    def step(self, k: int, s: np.ndarray, v: np.ndarray):
        """(h, u, a_realised, s_next, v_next, w_k, ended) of step k from the snapshot (s, v); w_k is the
        energy at t_k (what step k records). The first five are the loop's own arrays, overwritten by the
        next step."""
        loop = self.loop
        w_k = self.w[:, 0].copy()
        self._s[:, 0], self._v[:, 0] = s, v
        loop.steps(k, k + 1, self._s, self._v, self.w)
        return (*self._out, w_k, bool(loop.status[0] != OK))


#: what the compiled single-run step must repay when numba is not loaded yet in the process: importing it
#: and loading the compiled loop from its cache [s] (measured, 2 cores: 0.5-0.8 s of CPU); and what the
#: numpy step it replaces costs, per step and per vehicle and step [s] (measured: ~150 us at 12 vehicles)
LOAD_S, NUMPY_STEP_S, NUMPY_VEHICLE_S = 0.7, 120e-6, 0.5e-6


def worth_loading(steps: int, n: int) -> bool:
    """Whether a single run of ``steps`` steps of ``n`` vehicles repays loading the compiled loop: always
    once it is loaded or where it was built ahead of time (nothing to load), else when the numpy steps it
    saves cost more than :data:`LOAD_S`."""
    return loaded() or _aot_ready() or steps * (NUMPY_STEP_S + NUMPY_VEHICLE_S * n) >= LOAD_S


def single_run(model, energy, lead_a, K: int, dt: float, collisions=None) -> SingleRun | None:
    """The compiled step of a single run's StepModel, or None where it is not that model (see :func:`plan`)
    or where the run is too short to repay loading it (:func:`worth_loading`; the numpy step is the same
    numbers, bit for bit)."""
    if collisions is not None or not worth_loading(K + 1, model.chain.n):
        return None
    p = plan(model, energy, 1)
    return None if p is None else SingleRun(p, model, energy, lead_a, K, dt)
