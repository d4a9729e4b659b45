"""Laws of one structure as one law with array parameters: the vehicles of a group (one law call per step)
and the runs of a batch (arrays [runs, members]) share a law object whose differing numbers are arrays."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np


def signature(x: Any) -> Any:
    """The structural part of a parameter object: classes, strings, tuple lengths; numbers are 'num'."""
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return (type(x).__module__, type(x).__qualname__,
                tuple((f.name, signature(getattr(x, f.name))) for f in dataclasses.fields(x)))
    if isinstance(x, tuple):
        return ("tuple", tuple(signature(e) for e in x))
    if x is None or isinstance(x, (str, bool)):
        return x
    return "num"


def stack_value(vals: list[list[Any]]) -> Any:
    """One field across runs (rows) and members (columns): the scalar if all equal, else an array."""
    x0 = vals[0][0]
    if dataclasses.is_dataclass(x0) and not isinstance(x0, type):
        return stack_params(vals)
    if isinstance(x0, tuple):
        return tuple(stack_value([[v[i] for v in row] for row in vals]) for i in range(len(x0)))
    if x0 is None or isinstance(x0, (str, bool)):
        return x0                                   # structural: equal in the whole batch by construction
    arr = np.array(vals, dtype=float)
    if np.all(arr == arr.flat[0]):
        return x0
    if np.all(arr == arr[:, :1]):
        return np.ascontiguousarray(arr[:, :1])
    return arr


def stack_params(objs: list[list[Any]]) -> Any:
    """A frozen parameter dataclass whose differing numeric fields are arrays [runs, members].

    ``objs[r][j]`` is the (validated) object of run r and member j. The result bypasses ``__post_init__``:
    every run's own object was validated when its scenario was built.
    """
    first = objs[0][0]
    cls = type(first)
    new = object.__new__(cls)
    for f in dataclasses.fields(cls):
        object.__setattr__(new, f.name, stack_value([[getattr(o, f.name) for o in row] for row in objs]))
    return new


def stack_members(objs: list[Any]) -> Any:
    """:func:`stack_params` of one run: the differing numbers are arrays [members]."""
    return _first_row(stack_params([objs]))


def _first_row(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x[0]
    if isinstance(x, tuple):
        return tuple(_first_row(e) for e in x)
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        for f in dataclasses.fields(x):
            object.__setattr__(x, f.name, _first_row(getattr(x, f.name)))   # x was made by stack_params
    return x
