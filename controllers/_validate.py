"""Field validation shared by every parameter dataclass (messages name the field and the range)."""

from __future__ import annotations

import math
from numbers import Real

import numpy as np


def check_range(owner: str, name: str, value: object, lo: float | None = None,
                hi: float | None = None, *, lo_open: bool = False, unit: str = "") -> None:
    """Raise ``ValueError`` unless ``lo <= value <= hi`` (``lo < value`` if ``lo_open``).

    The message names ``owner.name``, the offending value and the allowed range, in one line.
    """
    if isinstance(value, np.ndarray):  # batch engines pass one value per run
        for item in value.ravel():
            check_range(owner, name, float(item), lo, hi, lo_open=lo_open, unit=unit)
        return
    lo_txt = "-inf" if lo is None else f"{lo:g}"
    hi_txt = "inf" if hi is None else f"{hi:g}"
    bracket = "(" if lo_open or lo is None else "["
    allowed = f"{bracket}{lo_txt}, {hi_txt}]" + (f" {unit}" if unit else "")
    if isinstance(value, bool) or not isinstance(value, Real) or not math.isfinite(float(value)):
        raise ValueError(f"{owner}.{name} = {value!r}: must be a finite number in {allowed}")
    v = float(value)
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ValueError(f"{owner}.{name} = {value!r}: must be in {allowed}")
    if hi is not None and v > hi:
        raise ValueError(f"{owner}.{name} = {value!r}: must be in {allowed}")


def check_gains(owner: str, name: str, gains: tuple, unit: str = "1/s") -> None:
    """Every entry of a gain vector must be a finite number >= 0."""
    if not isinstance(gains, tuple):
        raise ValueError(f"{owner}.{name} = {gains!r}: must be a list of gains >= 0 {unit}")
    for i, g in enumerate(gains):
        check_range(owner, f"{name}[{i}]", g, 0.0, None, unit=unit)
