"""Synthetic recordings: trajectories of our own model, degraded the way field data are.

Field recordings of the experiments this project is validated against (GPS position and speed of each car)
come at about 10 Hz, with irregular drop-outs and with noise. :func:`degrade` turns a simulated run into
exactly that, so that tests and the shipped example (``sumo_vring/presets/realdata-demo.csv``, written by
``tools/make_realdata_demo.py``) use recordings whose true parameters are known; no third party's data is
needed or shipped.

* resampled at ``rate`` [Hz] (the run's own samples at t = 0, 1/rate, 2/rate, ...);
* ``gaps`` drop-outs: runs of consecutive samples removed so that the time between the samples around
  each is a uniform draw from ``gap_range`` [s] (rounded to the sample period);
* white Gaussian noise of ``speed_noise`` [m/s] on the speeds (clipped at 0) and ``position_noise`` [m] on
  the positions (GPS-like), and, where an acceleration is given, ``accel_noise`` [m/s^2] on it (an
  IMU-like channel, the acceleration realised over the step that starts at each sample); every draw comes
  from ``numpy.random.default_rng(seed)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Degradation:
    """How a simulated trajectory is degraded (see the module docstring)."""

    rate: float = 10.0                     #: samples per second [Hz]
    gaps: int = 12                         #: number of drop-outs
    gap_range: tuple[float, float] = (0.2, 0.7)   #: time between the samples around a drop-out [s]
    speed_noise: float = 0.05              #: standard deviation of the speed noise [m/s]
    position_noise: float = 0.2            #: standard deviation of the position noise [m]
    accel_noise: float = 0.02              #: standard deviation of the acceleration noise [m/s^2]
    seed: int = 0

    def __post_init__(self) -> None:
        lo, hi = self.gap_range
        if not (self.rate > 0 and 0 < lo <= hi and self.gaps >= 0 and self.speed_noise >= 0
                and self.position_noise >= 0 and self.accel_noise >= 0):
            raise ValueError(f"Degradation: invalid settings {self}")


def sample_times(duration: float, d: Degradation) -> np.ndarray:
    """The times [s] of the kept samples in [0, duration]: the rate's grid minus the drop-outs."""
    period = 1.0 / d.rate
    n = int(np.floor(duration * d.rate + 1e-9)) + 1
    keep = np.ones(n, dtype=bool)
    rng = np.random.default_rng(d.seed)
    lo, hi = (int(round(g / period)) - 1 for g in d.gap_range)   # samples removed per drop-out
    placed = 0
    for _ in range(100 * d.gaps + 100):
        if placed == d.gaps:
            break
        width = int(rng.integers(max(lo, 1), max(hi, 1) + 1))
        first = int(rng.integers(1, max(n - width - 1, 2)))
        if keep[first - 1: first + width + 1].all():     # drop-outs do not touch each other or the ends
            keep[first: first + width] = False
            placed += 1
    return np.flatnonzero(keep) * period


def degrade(time: np.ndarray, speed: np.ndarray, position: np.ndarray | None, d: Degradation = Degradation(),
            *, stream: int = 0, accel: np.ndarray | None = None) -> dict[str, np.ndarray]:
    """``{"time", "speed", "position"}`` (and ``"accel"``) of one vehicle, sampled and noisy as in the
    module docstring.

    ``time`` [s] (from 0), ``speed`` [m/s], ``position`` [m] and ``accel`` [m/s^2] (the realised
    acceleration over [t_k, t_k+1)) are the run's own samples; the sample times are the same for every
    ``stream`` (vehicle) of one Degradation, the noise is drawn per stream (the acceleration's last, so the
    speeds and positions do not depend on whether it is asked for)."""
    t = sample_times(float(time[-1]), d)
    rng = np.random.default_rng([d.seed, stream + 1])
    out = {"time": t, "speed": np.maximum(np.interp(t, time, speed) + rng.normal(0.0, d.speed_noise, t.size), 0.0)}
    if position is not None:
        out["position"] = np.interp(t, time, position) + rng.normal(0.0, d.position_noise, t.size)
    if accel is not None:
        k = np.clip(np.searchsorted(time, t + 1e-9, side="right") - 1, 0, time.size - 1)   # the step t is in
        out["accel"] = np.asarray(accel)[k] + rng.normal(0.0, d.accel_noise, t.size)
    return out
