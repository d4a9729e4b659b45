"""What each registered law does when its headway jumps in one step (a cut-in J < 0, a cut-out J > 0).

    python tools/cut_in_response.py [--v 20] [--jump 20]

From the law's equilibrium at v* (h* = law.equilibrium_headway(v*), every neighbour at v*, accelerations ahead 0,
a stateful law in its equilibrium state), prints the command's change at h* - J (at least 0.1 m) and h* + J
[m/s^2] in the step of the jump, with the default saturation [-a_min, a_max] applied in brackets, and the delay
after which the vehicle realises it. The
table in docs/open-world.md ("Cut-ins and cut-outs") comes from here.
"""

from __future__ import annotations

import argparse

import numpy as np

from controllers import registry
from sumo_vring.scenario.parts import Body


def response(name: str, v: float, jump: float) -> tuple[float, float, float, float] | None:
    """(h*, u at h* - jump, u at h* + jump, delay) of law ``name`` (defaults), None if it reads no headway."""
    law = registry.get(name).cls()
    h0 = float(np.asarray(law.equilibrium_headway(v)))
    if not np.isfinite(h0):
        return None
    ahead, behind = [np.array([v])] * law.n_ahead, [np.array([v])] * law.n_connected
    kw = {"a_ahead": [np.zeros(1)] * law.n_ahead} if getattr(law, "ACCEL_FEEDBACK", False) and law.n_ahead else {}
    if registry.info(law).stateful:
        kw["state"] = law.init_state(np.array([h0]), np.array([v]), ahead, 0.1)

    def u(h: float) -> float:
        return float(law.accel(np.array([h]), np.array([v]), ahead, behind, **kw)[0])
    base = u(h0)
    if abs(u(h0 + 1.0) - base) < 1e-12 and abs(u(max(h0 - 1.0, 0.1)) - base) < 1e-12:
        return None
    return h0, u(max(h0 - jump, 0.1)) - base, u(h0 + jump) - base, float(law.delay)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--v", type=float, default=20.0, help="equilibrium speed v* [m/s]")
    p.add_argument("--jump", type=float, default=20.0, help="headway jump |J| [m]")
    args = p.parse_args()
    body = Body()
    sat = lambda x: min(max(x, -body.a_min), body.a_max)
    print(f"| law | h* at {args.v:g} m/s [m] | cut-in, J = -{args.jump:g} m: du (saturated) [m/s²] | "
          f"cut-out, J = +{args.jump:g} m: du (saturated) [m/s²] | realised after [s] |")
    print("|---|---|---|---|---|")
    for name in sorted(registry.laws()):
        got = response(name, args.v, args.jump)
        if got is None:
            print(f"| `{name}` | – | reads no headway: no change | no change | – |")
            continue
        h0, du_in, du_out, delay = got
        print(f"| `{name}` | {h0:.1f} | {du_in:+.2f} ({sat(du_in):+.2f}) | {du_out:+.2f} ({sat(du_out):+.2f}) | "
              f"{delay:g} |")


if __name__ == "__main__":
    main()
