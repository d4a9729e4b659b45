"""CSV text from arrays at disk speed: numbers as C's ``%.13g`` and rows assembled in numpy.

:func:`g13` prints an array of float64 the way ``f"{x:.13g}"`` prints each value (an empty field for NaN), byte
for byte, without a Python call per value: the 13 significant digits are the correctly rounded mantissa
``M = round(|x| 10^(12 - e))``, computed in float64 with an error below 0.004 (two roundings of a number
below 1e13, whose ulp is at most 2^-9); where that product lies within 0.005 of a half (a rounding too close
to call), and for infinities and magnitudes beyond 1e+-290, the value is printed by Python itself. The
layout is then that of ``%g`` (C99 7.21.6.1): with X the decimal exponent after rounding, fixed notation for
-4 <= X < 13, else ``d.ddde+XX`` (at least two exponent digits), trailing zeros and a bare point removed.

:func:`rows` joins such fields (and fixed strings per row) into comma-separated lines, one boolean-mask
gather over a padded byte matrix instead of a ``join`` per row (~2-5 us a row of ten fields).
:func:`rows_compiled` writes the same bytes in one compiled pass per row (numba, the "fast" extra; ~1-2 us a
row), with the same hand-over to Python; the writers take it where :func:`use_compiled` says it pays.
"""

from __future__ import annotations

import importlib.util
import math
import os
from functools import lru_cache
from typing import Sequence

import numpy as np

#: significant digits
DIGITS = 13
#: the widest field: "-1.234567890123e-289"
WIDTH = 24
#: where the fast path hands over to Python's own formatting
_TINY, _HUGE, _TIE = 1e-290, 1e290, 0.005

# columns of the per-value source row that the layout table indexes
_MINUS, _POINT, _ZERO, _E, _PLUS, _EMINUS, _EXP, _PAD = 13, 14, 15, 16, 17, 18, 19, 22
#: layouts: fixed notation with X = -4 .. 12 (0 .. 16), then exponent +/- with 2 or 3 digits (17 .. 20)
_FIXED = 17


#: 10^k for k = -_P0 .. _P0, each Python's (C's pow, within an ulp)
_P0 = 305


_POW10 = np.array([10.0 ** k for k in range(-_P0, _P0 + 1)])


@lru_cache(maxsize=1)
def _tables() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per case (sign, layout, significant digits) the source columns of each output byte and the length;
    the digit tables of 5 and 4 digits."""
    index = np.full((2 * 21 * DIGITS, WIDTH), _PAD, dtype=np.uint8)
    length = np.zeros(2 * 21 * DIGITS, dtype=np.int64)
    for neg in (0, 1):
        for lay in range(21):
            for nd in range(1, DIGITS + 1):
                cols = [_MINUS] if neg else []
                digits = list(range(nd))
                if lay < _FIXED:
                    x = lay - 4
                    if x >= 0:
                        whole = digits[:x + 1] + [_ZERO] * max(0, x + 1 - nd)
                        frac = digits[x + 1:]
                        cols += whole + ([_POINT] + frac if frac else [])
                    else:
                        cols += [_ZERO, _POINT] + [_ZERO] * (-x - 1) + digits
                else:
                    sign = _PLUS if lay in (17, 18) else _EMINUS
                    three = lay in (18, 20)
                    cols += digits[:1] + ([_POINT] + digits[1:] if nd > 1 else [])
                    cols += [_E, sign] + ([_EXP, _EXP + 1, _EXP + 2] if three else [_EXP + 1, _EXP + 2])
                c = (neg * 21 + lay) * DIGITS + nd - 1
                index[c, :len(cols)] = cols
                length[c] = len(cols)
    d5 = np.array([list(f"{i:05d}".encode()) for i in range(100000)], dtype=np.uint8)
    d4 = d5[:10000, 1:]
    return index, length, d5, d4


def g13(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``f"{v:.13g}"`` of every value of ``x`` (flattened), "" for NaN, as (bytes [N, WIDTH] uint8 padded with
    zeros, lengths [N])."""
    index, length, d5, d4 = _tables()
    x = np.ascontiguousarray(x, dtype=np.float64).reshape(-1)
    a = np.abs(x)
    fast = (a >= _TINY) & (a < _HUGE)
    zero = a == 0.0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        e = np.floor(np.log10(np.where(fast, a, 1.0))).astype(np.int64)
        pow10 = _POW10
        y = a * pow10[12 - e + _P0]
        for wrong, step in ((y < 1e12, -1), (y >= 1e13, 1)):   # log10 a unit off next to a power of ten
            if wrong.any():
                e[wrong] += step
                y[wrong] = a[wrong] * pow10[12 - e[wrong] + _P0]
        m = np.rint(y)
        slow = ~(fast | zero) | (fast & (np.abs(y - np.floor(y) - 0.5) < _TIE))
    up = m >= 1e13                                     # 9.9999999999995 -> 10.00000000000
    m[up] = 1e12
    e[up] += 1
    m[~fast] = 0.0
    e[~fast] = 0
    hi = np.floor(m / 1e8)                             # exact: m < 1e13 is an integer in float64
    lo = m - hi * 1e8
    mid = np.floor(lo / 1e4)
    width = _PAD + 1
    src = np.empty((x.size, width), dtype=np.uint8)
    src[:, 0:5] = d5[hi.astype(np.intp)]
    src[:, 5:9] = d4[mid.astype(np.intp)]
    src[:, 9:13] = d4[(lo - mid * 1e4).astype(np.intp)]
    src[:, _MINUS:_EXP] = np.frombuffer(b"-.0e+-", dtype=np.uint8)
    src[:, _EXP:_PAD] = d5[np.minimum(np.abs(e), 999), 2:]
    src[:, _PAD] = 0
    nd = DIGITS - np.argmax(src[:, DIGITS - 1::-1] != 48, axis=1)
    nd[zero] = 1
    lay = np.where((e >= -4) & (e < DIGITS), e + 4, np.where(e >= 0, 17, 19) + (np.abs(e) >= 100))
    case = (np.signbit(x) * 21 + lay) * DIGITS + nd - 1
    rows = np.arange(0, x.size * width, width, dtype=np.intp)
    out = src.reshape(-1)[rows[:, None] + index[case]]
    n = length[case]
    which = np.flatnonzero(slow)
    if which.size:
        text, size = strings(["" if v != v else f"{v:.{DIGITS}g}" for v in x[which].tolist()], WIDTH)
        out[which], n[which] = text, size
    return out, n


def strings(values: Sequence[str], width: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Strings as (UTF-8 bytes [N, width] uint8 padded with zeros, at least ``width`` wide; lengths [N])."""
    data = [str(v).encode() for v in values]
    size = np.array([len(d) for d in data], dtype=np.int64)
    width = max(width, int(size.max(initial=1)))
    out = np.frombuffer(b"".join(d.ljust(width, b"\0") for d in data), dtype=np.uint8).reshape(len(data), width)
    return out, size


def rows(fields: Sequence[tuple[np.ndarray, np.ndarray]]) -> bytes:
    """Comma-separated lines, each ending in "\\n": field j of line i is ``fields[j][0][i, :fields[j][1][i]]``."""
    count = fields[0][0].shape[0]
    widths = [min(text.shape[1], int(np.max(n, initial=0))) for text, n in fields]
    total = sum(widths) + len(fields)
    table = np.empty((count, total), dtype=np.uint8)
    keep = np.ones((count, total), dtype=bool)
    col = 0
    for (text, n), w in zip(fields, widths):
        table[:, col:col + w] = text[:, :w]
        np.less(np.arange(w)[None, :], np.asarray(n)[:, None], out=keep[:, col:col + w])
        table[:, col + w] = ord(",")
        col += w + 1
    table[:, -1] = ord("\n")
    return table[keep].tobytes()


# ----------------------------------------------------------------------------------------------------------
# the same text compiled (numba, the optional "fast" extra): one pass per row writing bytes, ~0.1 us a value

#: rows from which a writer compiles (loads numba and its cache, ~0.5 s the first time in a process) when
#: numba is not in use yet; below it the numpy path
COMPILED_ROWS = 200_000


def compiled_available() -> bool:
    """Whether numba can be imported (without importing it) and SUMO_VRING_KERNEL does not say ``numpy``."""
    return os.environ.get("SUMO_VRING_KERNEL", "") != "numpy" and importlib.util.find_spec("numba") is not None


def use_compiled(rows: int) -> bool:
    """The compiled writer for ``rows`` rows: where it was built ahead of time (nothing to load:
    :mod:`sumo_vring.engines.kernel_aot`), where numba is already loaded for the run's kernel, or where the
    rows are many enough to repay loading it."""
    from sumo_vring.engines import kernel, kernel_aot
    if kernel_aot.ready():
        return True
    if not compiled_available():
        return False
    return rows >= COMPILED_ROWS or kernel.loaded()


def _decade_py(a):
    """(e, y) for a finite a > 0: its decimal exponent e and y = a 10^(12 - e), the 13-digit mantissa scaled
    into [1e12, 1e13) (log10's estimate of e corrected by one either way)."""
    e = int(math.floor(math.log10(a)))
    y = a * _POW10[12 - e + _P0]
    if y < 1e12:
        e -= 1
        y = a * _POW10[12 - e + _P0]
    if y >= 1e13:
        e += 1
        y = a * _POW10[12 - e + _P0]
    return e, y


def _slow_py(x):
    """Whether ``%.13g`` of x is left to Python (see the module docstring); NaN is not (an empty field)."""
    a = abs(x)
    if a != a or a == 0.0:
        return False
    if not (a >= _TINY and a < _HUGE):
        return True
    e, y = _decade(a)
    return abs(y - math.floor(y) - 0.5) < _TIE


def _slow_all_py(vals, out):
    R, F = vals.shape
    for r in range(R):
        for f in range(F):
            out[r, f] = _slow(vals[r, f])


def _put_py(x, out, pos):
    """Write ``%.13g`` of x (finite, not left to Python: see :func:`_slow_py`) at out[pos:]; returns the
    position after it. The 13 digits go straight to where the layout puts them (C's %g: fixed notation for
    -4 <= X < 13, else d.ddde+XX), then the point and the trailing zeros are settled."""
    if x < 0.0 or (x == 0.0 and math.copysign(1.0, x) < 0.0):
        out[pos] = 45
        pos += 1
    a = abs(x)
    if a == 0.0:
        out[pos] = 48
        return pos + 1
    e, y = _decade(a)
    m = math.floor(y + 0.5)          # = rint(y): y is not within _TIE of a half
    if m >= 10 ** 12 * 10:
        m = 10 ** 12
        e += 1
    fixed = -4 <= e < DIGITS
    start = pos + (1 if not fixed or e >= 0 else 1 - e)   # where digit 0 goes: a free byte before it
    mi = np.uint64(m)
    for i in range(DIGITS - 1, -1, -1):
        q = mi // np.uint64(10)
        out[start + i] = np.uint8(48 + (mi - q * np.uint64(10)))
        mi = q
    nd = DIGITS
    while nd > 1 and out[start + nd - 1] == 48:
        nd -= 1
    if fixed and e >= 0:             # ddd.ddd: the whole part moves one byte back, the point after it
        for i in range(e + 1):
            out[pos + i] = out[start + i]
        if nd <= e + 1:
            return pos + e + 1
        out[pos + e + 1] = 46
        return start + nd
    if fixed:                        # 0.000ddd
        out[pos] = 48
        out[pos + 1] = 46
        for i in range(pos + 2, start):
            out[i] = 48
        return start + nd
    out[pos] = out[start]            # d.ddde+XX
    if nd > 1:
        out[pos + 1] = 46
        pos = start + nd
    else:
        pos += 1
    out[pos] = 101
    out[pos + 1] = 43 if e >= 0 else 45
    pos += 2
    ae = abs(e)
    if ae >= 100:
        out[pos] = 48 + ae // 100
        pos += 1
    out[pos] = 48 + (ae // 10) % 10
    out[pos + 1] = 48 + ae % 10
    return pos + 2


def _rows_py(vals, spec, codes, blob, offs, alt, out):
    """The lines of :func:`rows` from numbers ``vals`` [R, F] (``%.13g``; ``alt`` >= 0: that string of
    ``blob`` instead) and strings ``codes`` [R, T] of ``blob`` (string j is blob[offs[j]:offs[j + 1]]):
    field f of a line is number spec[f] if spec[f] >= 0, else string column -1 - spec[f]. Returns the
    bytes written to ``out``."""
    R = vals.shape[0]
    pos = 0
    for r in range(R):
        for f in range(spec.size):
            if f:
                out[pos] = 44
                pos += 1
            k = spec[f]
            j = codes[r, -1 - k] if k < 0 else alt[r, k]
            if j >= 0:
                for i in range(offs[j], offs[j + 1]):
                    out[pos] = blob[i]
                    pos += 1
            else:
                x = vals[r, k]
                if x == x:
                    pos = _put(x, out, pos)
        out[pos] = 10
        pos += 1
    return pos


_decade, _slow, _slow_all, _put, _rows = _decade_py, _slow_py, _slow_all_py, _put_py, _rows_py
#: the helpers the compiled passes call, inlined where they are compiled (here, and in sumo_vring.kernel_build)
INLINED = ("_decade", "_slow", "_put")
_jitted = False


def _compile() -> None:
    """The compiled passes: the module built ahead of time where it is ready (kernel_aot), else numba's."""
    global _slow_all, _rows, _jitted
    if not _jitted:
        from sumo_vring.engines import kernel_aot
        if kernel_aot.ready():
            slow_all, rows_ = kernel_aot.load("slow_all"), kernel_aot.load("rows")
            if slow_all is not None and rows_ is not None:
                _slow_all, _rows, _jitted = slow_all, rows_, True
                return
        import numba
        inline = numba.njit(cache=True, inline="always", error_model="numpy")
        globals().update({h: inline(globals()[h + "_py"]) for h in INLINED})   # before their callers compile
        _slow_all = numba.njit(cache=True, error_model="numpy")(_slow_all_py)
        _rows = numba.njit(cache=True, error_model="numpy")(_rows_py)
        _jitted = True


def rows_compiled(numbers: np.ndarray, texts: np.ndarray, table: Sequence[str], spec: Sequence[int]) -> bytes:
    """The bytes of :func:`rows` (numbers as :func:`g13`), compiled: ``numbers`` [R, F] float64, ``texts``
    [R, T] indices into the strings ``table``, ``spec`` the fields of a line in order (>= 0: that number
    column, < 0: text column -1 - spec)."""
    _compile()
    vals = np.require(numbers, np.float64, ("C", "W"))
    R, F = vals.shape
    slow = np.zeros((R, F), dtype=np.bool_)
    _slow_all(vals, slow)
    alt = np.full((R, F), -1, dtype=np.int64)
    strings_ = [str(t) for t in table]
    where = np.flatnonzero(slow.reshape(-1))
    if where.size:
        alt.reshape(-1)[where] = len(strings_) + np.arange(where.size)
        strings_ += [f"{v:.{DIGITS}g}" for v in vals.reshape(-1)[where].tolist()]
    data = [t.encode() for t in strings_]
    offs = np.zeros(len(data) + 1, dtype=np.int64)
    np.cumsum([len(d) for d in data], out=offs[1:])
    blob = np.frombuffer(bytearray(b"".join(data) or b"\0"), dtype=np.uint8)   # writable: one argument type
    widest = max([len(d) for d in data] + [0])
    out = np.empty(R * (len(spec) * max(WIDTH, widest) + 1) + 1, dtype=np.uint8)
    size = _rows(vals, np.array(spec, dtype=np.int64), np.require(texts, np.int64, ("C", "W")), blob, offs, alt,
                 out)
    return out[:size].tobytes()
