"""Sweep grids: an axis is ``KEY=START:STOP[:STEP]`` (inclusive, decimal) or ``KEY=V1,V2,...``; the
points are their Cartesian product, the first axis slowest, counted before any value is made."""

from __future__ import annotations

import decimal
import itertools
import json
import math
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from typing import Any, Mapping, Sequence

from sumo_vring.core.errors import SweepError
from sumo_vring.scenario import parse_value


#: the most grid points a sweep may have unless ``max_points`` / ``--max-points`` says otherwise
MAX_POINTS = 100_000


@dataclass(frozen=True)
class Axis:
    """One swept parameter: its dotted key and its values."""

    key: str
    values: tuple

    def __len__(self) -> int:
        return len(self.values)


def _decimal(spec: str, text: str) -> Decimal:
    try:
        d = Decimal(text.strip())
    except InvalidOperation:
        raise SweepError(f"--grid {spec}: {text.strip()!r} is not a number") from None
    if not d.is_finite():
        raise SweepError(f"--grid {spec}: {text.strip()!r} is not a finite number")
    return d


def _is_int(text: str) -> bool:
    t = text.strip().lstrip("+-")
    return t.isdigit()


def _too_many(what: str, count: int | Decimal, max_points: int) -> SweepError:
    text = str(count) if count < 10 ** 15 else f"about {Decimal(count):.3E}"
    return SweepError(f"{what}: {text} points, more than the limit of {max_points} (--max-points N allows "
                      f"more; every point is built and held in memory)")


def range_count(spec: str, start: Decimal, stop: Decimal, step: Decimal) -> Decimal:
    """How many values START:STOP:STEP has, from the decimal bounds, without making any of them."""
    with decimal.localcontext() as ctx:
        ctx.prec = 60
        ctx.traps[decimal.Inexact] = False
        try:
            return ((stop - start) / step).to_integral_value(rounding=decimal.ROUND_FLOOR) + 1
        except decimal.DecimalException:
            raise SweepError(f"--grid {spec}: the range has too many points to count") from None


def parse_axis(spec: str, *, max_points: int = MAX_POINTS) -> Axis:
    """``KEY=START:STOP[:STEP]`` or ``KEY=V1,V2,...`` -> :class:`Axis` (SweepError on bad input).

    A range longer than ``max_points`` is refused before any of its values is made."""
    if "=" not in spec:
        raise SweepError(f"--grid {spec!r}: must be KEY=START:STOP[:STEP] or KEY=V1,V2,...")
    key, text = (p.strip() for p in spec.split("=", 1))
    if not key:
        raise SweepError(f"--grid {spec!r}: the parameter name is empty")
    if not text:
        raise SweepError(f"--grid {spec}: no values")
    if ":" in text:
        parts = text.split(":")
        if len(parts) not in (2, 3):
            raise SweepError(f"--grid {spec}: a range is START:STOP or START:STOP:STEP")
        start, stop = _decimal(spec, parts[0]), _decimal(spec, parts[1])
        step = _decimal(spec, parts[2]) if len(parts) == 3 else Decimal(1)
        if step <= 0:
            raise SweepError(f"--grid {spec}: step {step} must be > 0")
        if stop < start:
            raise SweepError(f"--grid {spec}: empty range (stop {stop} < start {start})")
        count = range_count(spec, start, stop, step)
        if count > max_points:
            raise _too_many(f"--grid {spec}", count, max_points)
        as_int = all(_is_int(p) for p in parts)
        values = tuple(int(start + i * step) if as_int else float(start + i * step) for i in range(int(count)))
    else:
        items = [t.strip() for t in text.split(",")]
        if any(not t for t in items):
            raise SweepError(f"--grid {spec}: empty value in the list")
        if len(items) > max_points:
            raise _too_many(f"--grid {spec[:60]}...", len(items), max_points)
        values = tuple(parse_value(t, f"--grid {key}") for t in items)
    seen: dict[Any, Any] = {}
    for value in values:   # one point per value: 1 and 1.0 are the same point
        same = float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else canonical(value)
        if same in seen:
            raise SweepError(f"--grid {key}: the value {canonical(seen[same])} is listed twice (the same point "
                             f"would run twice)")
        seen[same] = value
    return Axis(key, values)


def count_points(axes: Sequence[Axis]) -> int:
    """The number of grid points: the product of the axis lengths."""
    return math.prod(len(a) for a in axes)


def grid_points(axes: Sequence[Axis]) -> list[dict[str, Any]]:
    """Cartesian product of the axes, first axis slowest, as ``{key: value}`` dicts."""
    keys = [a.key for a in axes]
    return [dict(zip(keys, combo)) for combo in itertools.product(*(a.values for a in axes))]


def canonical(value: Any) -> str:
    """The text a value is written as (and a point keyed by): shortest round-trip repr for floats."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (int, str)):
        return str(value)
    return json.dumps(value, sort_keys=True)


def point_key(point: Mapping[str, Any]) -> str:
    return ";".join(f"{k}={canonical(v)}" for k, v in point.items())


def parse_grid(specs: Sequence[Axis | str], *, max_points: int = MAX_POINTS) -> tuple[Axis, ...]:
    """Parse the axes and check their number, duplicates and point count (SweepError, one line)."""
    axes = tuple(parse_axis(a, max_points=max_points) if isinstance(a, str) else a for a in specs)
    if not axes:
        raise SweepError("sweep: give at least one --grid KEY=START:STOP[:STEP]")
    keys = [a.key for a in axes]
    dup = next((k for k in keys if keys.count(k) > 1), None)
    if dup:
        raise SweepError(f"--grid {dup}: swept twice")
    n = count_points(axes)
    if n > max_points:
        raise _too_many(f"--grid {' x '.join(str(len(a)) for a in axes)}", n, max_points)
    return axes
