"""Field validation shared by every parameter dataclass, and the physical bounds of every parameter.

:data:`LIMITS` is the one table of what a simulated parameter may be (``owner.field`` -> :class:`Bound`):
wide enough for every study the paper and its field experiments run, narrow enough that no accepted input
ends in an overflow, an absurd allocation or a vehicle SUMO cannot drive. ``docs/limits.md`` is generated
from it (``python tools/make_limits.py``). The linear analysis does not go through these checks: a
linearisation may take negative gains or zero delays.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Real

import numpy as np

GAIN_MAX = 10.0        #: feedback gains [1/s] (the paper's charts span 0..2)
DELAY_MAX = 5.0        #: reaction / actuator delays [s]
SPEED_MAX = 60.0       #: speeds and speed limits of vehicles [m/s] (216 km/h)
HEADWAY_MAX = 1000.0   #: distances of range policies [m]
ACCEL_MAX = 20.0       #: acceleration limits [m/s^2] (2 g)
GAMMA_MAX = 1.0        #: acceleration feedback gains [s] (at 1 and above the delayed loop is neutral-unstable)
POWER_MAX = 1000.0     #: power per unit mass [W/kg] (a 1000 kW, 1000 kg race car)
POSITION_MAX = 1e7     #: recorded coordinates and clock times [m], [s] (any origin)


@dataclass(frozen=True)
class Bound:
    """lo <= value <= hi (lo < value if ``lo_open``), in ``unit``."""

    lo: float | None
    hi: float | None
    lo_open: bool = False
    unit: str = ""
    note: str = ""

    def text(self) -> str:
        lo = "-inf" if self.lo is None else _number_text(self.lo)
        hi = "inf" if self.hi is None else _number_text(self.hi)
        return f"{'(' if self.lo_open or self.lo is None else '['}{lo}, {hi}]" + (f" {self.unit}" if self.unit else "")


def _number_text(x: float) -> str:
    """``%g``, unless that rounds an integer bound (2**32 - 1 stays exact)."""
    short = f"{x:g}"
    return f"{int(x)}" if float(x).is_integer() and float(short) != x else short


_GAIN = Bound(0.0, GAIN_MAX, unit="1/s")
_DELAY = Bound(0.0, DELAY_MAX, lo_open=True, unit="s", note="and >= the step")

LIMITS: dict[str, Bound] = {
    # laws (controllers/)
    "OVM.alpha": _GAIN, "OVM.beta": _GAIN, "OVM.tau": _DELAY,
    "IDM.a": Bound(0.0, ACCEL_MAX, lo_open=True, unit="m/s^2"),
    "IDM.b": Bound(0.0, ACCEL_MAX, lo_open=True, unit="m/s^2"),
    "IDM.T": Bound(0.0, 10.0, unit="s"), "IDM.s0": Bound(0.0, 100.0, unit="m"),
    "IDM.delta": Bound(0.0, 20.0, lo_open=True), "IDM.tau": _DELAY,
    "CC.beta": _GAIN, "CC.sigma": _DELAY, "CC.v_ref": Bound(0.0, SPEED_MAX, unit="m/s", note="and <= v_max"),
    "ACC.alpha": _GAIN, "ACC.beta": _GAIN, "ACC.sigma": _DELAY,
    "CCC.alpha": _GAIN, "CCC.betas": Bound(0.0, GAIN_MAX, unit="1/s", note="each entry"), "CCC.sigma": _DELAY,
    "TC.betas_behind": Bound(0.0, GAIN_MAX, unit="1/s", note="each entry"), 
    "ATC.alpha": _GAIN, "ATC.beta": _GAIN, "ATC.beta_b": Bound(0.0, GAIN_MAX, unit="1/s", note="or each entry"),
    "ATC.sigma": _DELAY, "ATC.gamma": Bound(0.0, GAMMA_MAX, unit="s"),
    "ACC.gamma": Bound(0.0, GAMMA_MAX, unit="s"), "CCC.gamma": Bound(0.0, GAMMA_MAX, unit="s"),
    "CTC.alpha": _GAIN, "CTC.betas": Bound(0.0, GAIN_MAX, unit="1/s", note="each entry"),
    "CTC.betas_behind": Bound(0.0, GAIN_MAX, unit="1/s", note="each entry"), "CTC.sigma": _DELAY,
    "RangePolicy.h_st": Bound(0.0, HEADWAY_MAX, unit="m"),
    "RangePolicy.h_go": Bound(0.0, HEADWAY_MAX, lo_open=True, unit="m", note="and > h_st"),
    "RangePolicy.v_max": Bound(0.0, SPEED_MAX, lo_open=True, unit="m/s", note="and >= v_star"),
    "RangePolicy.kappa": Bound(0.0, GAIN_MAX, lo_open=True, unit="1/s", note="shape = \"idm\" only: 1 / time gap"),
    # scenarios (sumo_vring/scenario.py and the tables it reads)
    "scenario.duration": Bound(0.0, 1e6, lo_open=True, unit="s",
                               note="and the recorded trajectories must fit in memory (see below)"),
    "scenario.step": Bound(0.0, 1.0, lo_open=True, unit="s", note="a whole number of ms (SUMO's clock)"),
    "scenario.v_star": Bound(0.0, SPEED_MAX, lo_open=True, unit="m/s", note="and <= every v_max"),
    "vehicle.length": Bound(0.0, 50.0, lo_open=True, unit="m"),
    "vehicle.a_min": Bound(0.0, ACCEL_MAX, lo_open=True, unit="m/s^2"),
    "vehicle.a_max": Bound(0.0, ACCEL_MAX, lo_open=True, unit="m/s^2"),
    "lead.sine_amplitude": Bound(0.0, SPEED_MAX, unit="m/s", note="and the lead's speed stays in [0, 100] m/s"),
    "lead.sine_omega": Bound(0.0, 100.0, unit="rad/s"),
    "lead.accel": Bound(-ACCEL_MAX, ACCEL_MAX, unit="m/s^2", note="each piece"),
    "network.length": Bound(0.0, 200_000.0, lo_open=True, unit="m", note="straight; a ring: at most 100000 m"),
    "network.speed": Bound(0.0, 100.0, lo_open=True, unit="m/s", note="and >= v_star and every v_max"),
    "perturbation.speed": Bound(-SPEED_MAX, SPEED_MAX, unit="m/s", note="v_star + speed in [0, 100] m/s"),
    "perturbation.position": Bound(-HEADWAY_MAX, HEADWAY_MAX, unit="m", note="no overlap at t = 0"),
    "vehicle.power_limit": Bound(0.0, POWER_MAX, lo_open=True, unit="W/kg",
                                 note="realised acceleration <= power_limit / v"),
    "initial.speed": Bound(0.0, SPEED_MAX, unit="m/s", note="and <= network.speed"),
    "initial.headway": Bound(0.0, HEADWAY_MAX, lo_open=True, unit="m"),
    "initial.position": Bound(-POSITION_MAX, POSITION_MAX, unit="m", note="no overlap at t = 0"),
    "replay.start": Bound(-POSITION_MAX, POSITION_MAX, unit="s", note="within the file's time column"),
    "replay.end": Bound(-POSITION_MAX, POSITION_MAX, unit="s", note="> start, within the file's time column"),
    "replay.until": Bound(0.0, 1e6, unit="s", note="the recording must cover [0, min(until, duration)]"),
    "headway_to.offset": Bound(0.0, 100_000.0, unit="m", note="and the initial headway > 0"),
    "energy.a_r": Bound(0.0, 10.0, unit="m/s^2"),
    "energy.c_r": Bound(0.0, 1.0, unit="1/m"),
    "link.loss": Bound(0.0, 1.0),
    "link.delay": Bound(0.0, 60.0, unit="s"),
    "link.period": Bound(0.0, 60.0, unit="s", note="0 or >= the step"),
    "link.timeout": Bound(0.0, 3600.0, unit="s", note="and >= delay + period"),
    # open scenarios (sumo_vring/scenario/open.py: a user's SUMO configuration)
    "open.duration": Bound(0.0, 86_400.0, lo_open=True, unit="s", note="open scenarios: one simulated day"),
    "connected.behind": Bound(1.0, 100.0,
                              note="an integer (or a list of them): the N-th candidate behind by connected.pick"),
    "connected.range": Bound(0.0, 10_000.0, lo_open=True, unit="m", note="rear to rear along the road"),
    "connected.at_least": Bound(0.0, 10_000.0, unit="m", note="pick = \"distance\": rear to rear along the road"),
    "open.headway_transition": Bound(0.0, 60.0, unit="s", note="0: off; the time constant of a headway jump's "
                                     "transition (cut-in, cut-out)"),
    "roles.seed": Bound(0.0, 2.0**32 - 1, note="an integer"),
    "roles.cav": Bound(0.0, 1.0, note="the share of departing HVs that become CAVs"),
}
#: largest vehicle count of one scenario (count groups, n_behind and compositions included)
VEHICLES_MAX = 10_000
#: largest recorded trajectory size of one run: steps x vehicles (7 float64 arrays: about 3.4 GiB at this size)
RECORD_CELLS_MAX = 60_000_000


def check_range(owner: str, name: str, value: object, lo: float | None = None,
                hi: float | None = None, *, lo_open: bool = False, unit: str = "") -> None:
    """Raise ``ValueError`` unless ``lo <= value <= hi`` (``lo < value`` if ``lo_open``).

    The message names ``owner.name``, the offending value and the allowed range, in one line.
    """
    if isinstance(value, np.ndarray):  # batch engines pass one value per run
        for item in value.ravel():
            check_range(owner, name, float(item), lo, hi, lo_open=lo_open, unit=unit)
        return
    allowed = Bound(lo, hi, lo_open, unit).text()
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(float(value)):
        raise ValueError(f"{owner}.{name} = {value!r}: must be a finite number in {allowed}")
    v = float(value)
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ValueError(f"{owner}.{name} = {value!r}: must be in {allowed}")
    if hi is not None and v > hi:
        raise ValueError(f"{owner}.{name} = {value!r}: must be in {allowed}")


def check_limit(owner: str, name: str, value: object, *, lo: float | None = None, hi: float | None = None) -> None:
    """Check ``value`` against ``LIMITS[owner.name]``; ``lo``/``hi`` tighten the bound (e.g. h_go > h_st)."""
    b = LIMITS[f"{owner}.{name}"]
    lo_, lo_open = (b.lo, b.lo_open) if lo is None or (b.lo is not None and b.lo > lo) else (lo, True)
    hi_ = b.hi if hi is None or (b.hi is not None and b.hi < hi) else hi
    check_range(owner, name, value, lo_, hi_, lo_open=lo_open, unit=b.unit)


def check_gains(owner: str, name: str, gains: tuple, unit: str = "1/s") -> None:
    """Every entry of a gain vector must lie in ``LIMITS[owner.name]`` (default [0, GAIN_MAX])."""
    if not isinstance(gains, tuple):
        raise ValueError(f"{owner}.{name} = {gains!r}: must be a list of gains >= 0 {unit}")
    b = LIMITS.get(f"{owner}.{name}", _GAIN)
    for i, g in enumerate(gains):
        check_range(owner, f"{name}[{i}]", g, b.lo, b.hi, unit=b.unit)
