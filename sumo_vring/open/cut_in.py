"""Cut-ins and cut-outs: the headway a law uses after a jump (``headway_transition = T`` of a ``[[types]]`` entry).

Without it (T = 0, the default) every law reads SUMO's headway as it is: when a vehicle cuts in (or the leader
leaves the lane) h jumps in one step and the law's command jumps with it at once, u(h + J) - u(h) (e.g. ACC's
alpha (V(h + J) - V(h)) through the range policy V), realised after the law's delay and bounded by the
saturation [-a_min, a_max] (docs/open-world.md, "Cut-ins and cut-outs", lists each law's jump).

With T > 0 (the standard remedy of a real ACC: a bounded transition of the headway it regulates to) a jump is
absorbed into an offset that decays with time constant T:

    predicted   h_pred,k = h_{k-1} + dt (v_ahead,{k-1} - v_{k-1})            (kinematics of the last step)
    jump        J_k = h_k - h_pred,k   when |J_k| > JUMP, else 0
    offset      e_k = e_{k-1} exp(-dt / T) - J_k
    law's       h_law,k = h_k + e_k

So the law sees no step: at the jump h_law = h_pred + e_{k-1} exp(-dt/T), and the difference to the real
headway decays as exp(-t / T) (below 5 % of the jump after 3 T). Between jumps (|J| <= JUMP: ordinary following,
where the ballistic step moves h by dt (dv_k + dv_{k+1}) / 2, off the prediction by dt^2 |a_ahead - a| / 2,
millimetres) nothing changes once e has decayed below E_ZERO (then e = 0 exactly). A vehicle's first step
has no prediction (e = 0). The collision check and the recorded ``headway`` are the real h; with a cut-in the
law at first regulates to a longer headway than the real one, so keep ``safety = "sumo"`` (SUMO's safe speed
bounds the command) with it.
"""

from __future__ import annotations

import numpy as np

#: a headway deviating from its one-step kinematic prediction by more than this counts as a jump [m]
JUMP = 1.0
#: an offset below this is dropped: the law reads the real headway again, bit for bit [m]
E_ZERO = 1e-6


def transition(h: np.ndarray, h_prev: np.ndarray, dv_prev: np.ndarray, e_prev: np.ndarray, fresh: np.ndarray,
               dt: float, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(h_law, e) of one step (module docstring); arrays over vehicles, ``fresh`` marks a vehicle's first step,
    ``tau`` its T [s] (> 0). Headways [m], speeds [m/s]."""
    jump = h - (h_prev + dt * dv_prev)
    jump = np.where(fresh | (np.abs(jump) <= JUMP), 0.0, jump)
    e = np.where(fresh, 0.0, e_prev * np.exp(-dt / tau)) - jump
    e = np.where(np.abs(e) < E_ZERO, 0.0, e)
    return h + e, e
