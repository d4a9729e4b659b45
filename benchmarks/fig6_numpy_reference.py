"""A plain numpy reference for the Fig. 6 energy map: the loop a user would write by hand (not sumo-vring's).

    python benchmarks/fig6_numpy_reference.py [--check]

651 runs (beta = 0:1:0.05 x beta_B = 0:0.3:0.01) of the fig5-atc chain (lead, ATC CAV, 9 OVM drivers, CHV)
over 6000 steps of 0.01 s, every run a row of arrays [651, 12], one numpy pass per operation per step:
eq. (OVM) for the humans, eq. (ATC) for the CAV (W = min(v, v_max)), the lead's prescribed acceleration, the
delay lines u(t - tau) (a whole number of steps plus a linear fraction), the saturation, the ballistic
update and the energy w' = v max(0, a + a_r + c_r v^2), eq. (energy_consumption), by the trapezoid rule.
The parameters and the equilibrium placement at t = 0 are read from the preset through sumo-vring (set-up,
not timed apart); the stepping is independent of sumo-vring's engines. Prints its wall and CPU time and
writes nothing. ``--check``: also compares the ego energies with ``energy_map()`` (they agree to ~1e-9
relative: the same model, operations in another order).
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def reference() -> np.ndarray:
    """w_cav(t_f) [J/kg] over the grid, [21, 31] (beta rows, beta_B columns)."""
    from sumo_vring.engines.prepare import prepare_run
    from sumo_vring.scenario import load_scenario
    sc = load_scenario("fig5-atc")
    run = prepare_run(sc)
    betas, bbs = np.round(np.arange(21) * 0.05, 10), np.round(np.arange(31) * 0.01, 10)
    R, n, dt, K = betas.size * bbs.size, len(sc.vehicles), sc.step, sc.n_steps
    veh = sc.vehicles
    cav, chv = sc.index("cav"), sc.index("chv")
    law = [v.law for v in veh]
    lengths = np.array([v.body.length for v in veh])
    a_min = np.array([v.body.a_min for v in veh])
    a_max = np.array([v.body.a_max for v in veh])
    delay = np.array([0.0] + [x.delay for x in law[1:]]) / dt
    d = np.floor(delay + 1e-9).astype(int)
    f = delay - d
    alpha = np.array([0.0] + [x.alpha for x in law[1:]])
    beta_h = np.array([0.0] + [getattr(x, "beta", 0.0) for x in law[1:]])
    h_st = np.array([1.0] + [x.policy.h_st for x in law[1:]])
    h_go = np.array([2.0] + [x.policy.h_go for x in law[1:]])
    v_max = np.array([1.0] + [x.policy.v_max for x in law[1:]])
    quad = np.array([False] + [x.policy.shape == "quadratic" for x in law[1:]])
    beta = np.repeat(betas, bbs.size)
    beta_b = np.tile(bbs, betas.size)
    lead = sc.lead.accel_series(K + 1, dt)
    s = np.tile(run.s0, (R, 1))
    v = np.tile(run.v0, (R, 1))
    w = np.zeros((R, n))
    size = int(d.max()) + 2
    buf = np.zeros((size, R, n))
    cols = np.arange(n)
    a_r, c_r = sc.energy.a_r, sc.energy.c_r
    for k in range(K):
        h = np.empty((R, n))
        h[:, 1:] = s[:, :-1] - s[:, 1:] - lengths[:-1]
        h[:, 0] = np.inf
        x = np.clip((h - h_st) / (h_go - h_st), 0.0, 1.0)
        V = v_max * np.where(quad, 1.0 - (1.0 - x) ** 2, x)
        ahead = np.empty((R, n))
        ahead[:, 1:] = v[:, :-1]
        ahead[:, 0] = v[:, 0]
        u = alpha * (V - v) + beta_h * (ahead - v)
        u[:, cav] = (alpha[cav] * (V[:, cav] - v[:, cav]) + beta * (np.minimum(v[:, cav - 1], v_max[cav]) - v[:, cav])
                     + beta_b * (np.minimum(v[:, chv], v_max[cav]) - v[:, cav]))
        buf[k % size] = u
        u_d = (1.0 - f) * buf[(k - d) % size, :, cols].T + f * buf[(k - d - 1) % size, :, cols].T
        u_d[:, :] = np.where(k - d >= 0, u_d, 0.0)
        a = np.clip(u_d, -a_min, a_max)
        a[:, 0] = lead[k]
        v1 = np.maximum(0.0, v + a * dt)
        a = np.where(v + a * dt < 0.0, -v / dt, a)
        w += 0.5 * dt * (v * np.maximum(0.0, a + a_r + c_r * v * v) + v1 * np.maximum(0.0, a + a_r + c_r * v1 * v1))
        s = s + 0.5 * dt * (v + v1)
        v = v1
    return w[:, cav].reshape(betas.size, bbs.size)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="compare with energy_map() (not timed)")
    args = p.parse_args()
    t, c = time.perf_counter(), time.process_time()
    w = reference()
    print(f"plain numpy reference, Fig. 6 map (651 runs x 6000 steps x 12 vehicles): "
          f"{time.perf_counter() - t:.2f} s wall, {time.process_time() - c:.2f} s CPU")
    if args.check:
        from sumo_vring.energy_study import energy_map
        m = energy_map(workers=1, progress=False)
        rel = np.max(np.abs(w - m.ego_energy) / np.abs(m.ego_energy))
        print(f"largest relative difference from energy_map(): {rel:.2e}")


if __name__ == "__main__":
    main()
