"""The pieces of a scenario: vehicle bodies, the lead's profile, the road, the perturbation, one vehicle.

Frozen dataclasses with the paper's defaults (Appendix table), each validating its own fields against
:data:`controllers.validate.LIMITS` with one-line messages; :mod:`sumo_vring.scenario.validate` assembles
them from a TOML-shaped dict.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from controllers.validate import LIMITS, check_limit, check_range
from sumo_vring.core.errors import ScenarioError

Role = Literal["lead", "HV", "CHV", "AV", "CAV"]
ROLES: tuple[str, ...] = ("lead", "HV", "CHV", "AV", "CAV")
HUMAN_ROLES = ("HV", "CHV")
AUTOMATED_ROLES = ("AV", "CAV")

TOP_KEYS = ("name", "description", "duration", "step", "v_star", "n_behind", "collisions",
            "network", "lead", "human", "automated", "perturbation", "energy", "vehicles", "composition")
TABLE_KEYS = ("network", "lead", "human", "automated", "perturbation", "energy", "composition")
BODY_KEYS = ("length", "a_min", "a_max", "power_limit", "resistance")
ENTRY_KEYS = ("id", "role", "law", "count", "connected", "link", "replay", "initial", "history", "headway_to",
              "speeds_from")
#: ``collisions = ...``: end the run at the first collision, or go on and list every one
COLLISIONS = ("stop", "report")
#: ``history = ...``: what a vehicle's delay line holds on [-tau, 0)
HISTORIES = ("zero", "hold", "recording", "law")
#: ``initial = "recording"``: start at the recorded speed and position
RECORDING = "recording"
#: ``connected = "auto"``: the farthest live CHV/CAV among link.max_behind vehicles behind (sumo_vring.model.connectivity)
AUTO = "auto"

PRESET_PACKAGE = "sumo_vring.presets"
#: longest ring lap a scenario may ask for [m] (a straight road: LIMITS["network.length"])
RING_LENGTH_MAX = 100_000.0
#: highest speed any vehicle may be given or reach [m/s]: the max speed of the SUMO vehicle types
LANE_SPEED_MAX = 100.0



@dataclass(frozen=True)
class Body:
    """Vehicle properties of the Appendix table."""

    length: float = 5.0   #: l [m]
    a_min: float = 7.0    #: braking limit [m/s^2] (sat lower bound is -a_min)
    a_max: float = 3.0    #: acceleration limit [m/s^2]
    #: P [W/kg]: the realised acceleration is at most P / v (None: no power limit, the paper's model)
    power_limit: float | None = None
    #: v' = sat(u(t - tau)) - a_r - c_r v^2 with the [energy] coefficients (False: the paper's model)
    resistance: bool = False

    def __post_init__(self) -> None:
        for name in ("length", "a_min", "a_max"):
            check_limit("vehicle", name, getattr(self, name))
        if self.power_limit is not None:
            check_limit("vehicle", "power_limit", self.power_limit)
        if not isinstance(self.resistance, bool):
            raise ValueError(f"vehicle.resistance = {self.resistance!r}: must be true or false")


@dataclass(frozen=True)
class LeadProfile:
    """Prescribed lead acceleration: piecewise constant pieces plus an optional speed sinusoid.

    a_1(t_k) = accel of the last piece with t_start <= t_k (0 before the first), plus the exact speed
    increment of v(t) = A sin(omega t) over the step. The paper's default brakes at -1 m/s^2 for
    t < 10 s, accelerates at 0.5 m/s^2 for 10 <= t < 30 s, then cruises.
    """

    accel: tuple[tuple[float, float], ...] = ((0.0, -1.0), (10.0, 0.5), (30.0, 0.0))
    sine_amplitude: float = 0.0   #: A [m/s]
    sine_omega: float = 0.0       #: omega [rad/s]

    def __post_init__(self) -> None:
        try:
            pieces = tuple((float(t), float(a)) for t, a in self.accel)
        except (TypeError, ValueError):
            raise ScenarioError(f"lead.accel = {self.accel!r}: must be a list of [t_start s, accel m/s^2] pairs")
        object.__setattr__(self, "accel", pieces)
        times = [t for t, _ in pieces]
        if any(b <= a for a, b in zip(times, times[1:])) or any(not np.isfinite(x) for p in pieces for x in p):
            raise ScenarioError(f"lead.accel = {list(map(list, pieces))}: start times must be finite and increasing")
        bound = LIMITS["lead.accel"]
        for i, (_, a) in enumerate(pieces):
            check_range("lead", f"accel[{i}][1]", a, bound.lo, bound.hi, unit=bound.unit)
        check_limit("lead", "sine_amplitude", self.sine_amplitude)
        check_limit("lead", "sine_omega", self.sine_omega)

    def speed_range(self, v0: float, duration: float) -> tuple[float, float]:
        """Bounds of the lead's prescribed speed over [0, duration] starting from v0 [m/s]: the accel pieces
        integrated as given (a negative low bound: the pieces would drive it backwards), the sinusoid adding
        at most its amplitude either way."""
        v, lo, hi = v0, v0, v0
        bounds = [t for t, _ in self.accel if 0.0 < t < duration] + [duration]
        t_prev, a_prev = 0.0, 0.0
        for t_end in bounds:
            a_prev = next((a for t0, a in reversed(self.accel) if t0 <= t_prev + 1e-12), 0.0)
            v = v + a_prev * (t_end - t_prev)
            lo, hi = min(lo, v), max(hi, v)
            t_prev = t_end
        amp = self.sine_amplitude if self.sine_omega > 0.0 else 0.0
        return lo - amp, hi + amp

    def accel_series(self, n_steps: int, dt: float) -> np.ndarray:
        """a_1 applied over [t_k, t_k + dt) for k = 0..n_steps-1 [m/s^2]."""
        t = np.arange(n_steps) * dt
        a = np.zeros(n_steps)
        for t0, a0 in self.accel:
            a[t >= t0 - 1e-9 * dt] = a0
        if self.sine_amplitude > 0.0 and self.sine_omega > 0.0:
            a += self.sine_amplitude * (np.sin(self.sine_omega * (t + dt)) - np.sin(self.sine_omega * t)) / dt
        return a


@dataclass(frozen=True)
class Network:
    """Road: a single-lane straight road or ring. ``length`` is its length [m] (ring: the driven lap)."""

    kind: Literal["straight", "ring"] = "straight"
    length: float | Literal["auto"] = "auto"
    file: str = ""   #: a .net.xml to use instead of generating one (relative to the scenario file)
    speed: float = 50.0  #: lane speed limit written into generated networks [m/s]; our laws ignore it

    def __post_init__(self) -> None:
        if self.kind not in ("straight", "ring"):
            raise ScenarioError(f"network.kind = {self.kind!r}: must be 'straight' or 'ring'")
        if self.length != "auto":
            check_limit("network", "length", self.length, hi=RING_LENGTH_MAX if self.kind == "ring" else None)
        check_limit("network", "speed", self.speed)

    @property
    def is_ring(self) -> bool:
        return self.kind == "ring"


@dataclass(frozen=True)
class Perturbation:
    """Initial deviation of one vehicle from the equilibrium (rings start here)."""

    vehicle: str = ""        #: vehicle id; "" = none
    speed: float = 0.0       #: added to v* at t = 0 [m/s]
    position: float = 0.0    #: added to s*(0) [m] (positive = forward)

    def __post_init__(self) -> None:
        if not isinstance(self.vehicle, str):
            raise ScenarioError(f"perturbation.vehicle = {self.vehicle!r}: must be a vehicle id")
        check_limit("perturbation", "speed", self.speed)
        check_limit("perturbation", "position", self.position)


@dataclass(frozen=True)
class InitialState:
    """A vehicle's state at t = 0 (``initial = { ... }`` or ``initial = "recording"``); what is not given
    stays the equilibrium placement: speed v*, headway h*(v*) behind the vehicle ahead."""

    speed: float | None = None      #: v(0) [m/s]
    headway: float | None = None    #: h(0) to the vehicle ahead [m] (not with ``position``)
    position: float | None = None   #: s(0), rear bumper, in the recordings' coordinates [m]
    recording: bool = False         #: speed and position from the vehicle's recording at t = 0

    def __post_init__(self) -> None:
        for name in ("speed", "headway", "position"):
            value = getattr(self, name)
            if value is not None:
                check_limit("initial", name, value)
        if self.headway is not None and self.position is not None:
            raise ValueError("give headway or position, not both")
        if self.recording and (self.speed, self.headway, self.position) != (None, None, None):
            raise ValueError("'recording' takes speed and position from the recording alone")
        if not self.recording and (self.speed, self.headway, self.position) == (None, None, None):
            raise ValueError("needs speed, headway or position (or initial = 'recording')")


@dataclass(frozen=True)
class HeadwayTo:
    """``headway_to = { vehicle, offset }``: h = s_vehicle + offset - s - l instead of the distance to the
    vehicle ahead (a virtual ring closed through ``vehicle``)."""

    vehicle: str = ""
    offset: float = 0.0   #: [m]

    def __post_init__(self) -> None:
        if not isinstance(self.vehicle, str) or not self.vehicle:
            raise ValueError(f"headway_to.vehicle = {self.vehicle!r}: must be a vehicle id")
        check_limit("headway_to", "offset", self.offset)


@dataclass(frozen=True)
class VehicleSpec:
    """One vehicle: its id, role, law (None only for the prescribed lead), body and connected ids."""

    id: str
    role: Role
    law: Any = None
    body: Body = field(default_factory=Body)
    connected: tuple[str, ...] = ()  #: ids of the connected vehicles behind, in the order of the gains
    link: Any = None                 #: connectivity.LinkSpec of its V2X links (None: ideal links)
    candidates: tuple[str, ...] = ()  #: connected = "auto": the CHV/CAV ids it may listen to, nearest first
    replay: Any = field(default=None, compare=False)  #: replay.Recording driving this vehicle (None: its law)
    initial: InitialState | None = None   #: its state at t = 0 (None: the equilibrium placement)
    history: str = "zero"                 #: its delay line on [-tau, 0): "zero", "hold", "recording" or "law"
    headway_to: HeadwayTo | None = None   #: a virtual headway (None: to the vehicle ahead)
    speeds_from: tuple[str, ...] = ()     #: ids whose speeds enter its law's beta terms (): the vehicles ahead

    @property
    def is_lead(self) -> bool:
        return self.role == "lead"

    @property
    def delay(self) -> float:
        return 0.0 if self.law is None else float(self.law.delay)


