"""The vectorised and compiled CSV text (sumo_vring.io.csvtext) is Python's own formatting, byte for byte.

The reference is ``f"{x:.13g}"`` per value (what the writers printed before) and ``csv.writer`` for the open
mode's text fields; the values cover every layout of %g (fixed and exponent notation, 2- and 3-digit
exponents, the -4 and 13 switch points), roundings at a half in the 13th digit (left to Python), signed
zeros, infinities, NaN, subnormals and random bit patterns.
"""

from __future__ import annotations

import csv
import io
import types

import numpy as np
import pytest

from sumo_vring.io import csvtext
from sumo_vring.open import export as open_export


def _values() -> np.ndarray:
    rng = np.random.default_rng(19)
    n = 20_000
    bits = np.frombuffer(rng.bytes(8 * n), dtype=np.float64)
    scaled = rng.standard_normal(n) * 10.0 ** rng.integers(-320, 300, n)
    halves = (rng.integers(0, 10**13, n) + 0.5) * 10.0 ** rng.integers(-20, 5, n)   # ties in the 13th digit
    edges = [0.0, -0.0, np.inf, -np.inf, np.nan, 1e13, 1e12, 9999999999999.5, 9999999999999.4, 99999999999995.0,
             1e-5, 1e-4, 0.0001, 0.00009999999999999, 123456789012345678.0, 5e-324, 1e-300, 1e-290, 1e290,
             1.7976931348623157e308, 0.1, 0.3, 1 / 3, 2 / 3, 1e100, 1e-100, 1.5e-7, -1e-17, 3.2e-310, 20.0,
             6000.0, -0.5, 1234.5678]
    return np.concatenate([bits, scaled, halves, rng.random(n) * 1000.0, np.array(edges)])


def _expected(x: np.ndarray) -> list[str]:
    return ["" if v != v else f"{v:.13g}" for v in x.tolist()]


def test_g13_is_pythons_13g_for_every_value():
    x = _values()
    text, size = csvtext.g13(x)
    got = [bytes(text[i, :size[i]]).decode() for i in range(x.size)]
    assert got == _expected(x)


def test_rows_joins_fields_with_commas_and_newlines():
    x = _values()[:500]
    ids = csvtext.strings([f"v{i}" for i in range(x.size)])
    text = csvtext.rows([ids, csvtext.g13(x), csvtext.g13(-x)])
    want = "".join(f"v{i},{a},{b}\n" for i, (a, b) in enumerate(zip(_expected(x), _expected(-x))))
    assert text.decode() == want


def assert_compiled_rows_are_pythons_text() -> None:
    """csvtext.rows_compiled, with whichever compiled passes it has, on every value of :func:`_values`."""
    x = _values()
    numbers = np.stack([x, x[::-1]], axis=-1)
    table = ["a", "b,c", "é"]
    texts = (np.arange(x.size) % 3)[:, None]
    got = csvtext.rows_compiled(numbers, texts, table, [0, -1, 1])
    want = "".join(f"{a},{table[i % 3]},{b}\n" for i, (a, b) in enumerate(zip(_expected(x), _expected(x[::-1]))))
    assert got.decode() == want


def test_compiled_rows_are_the_same_bytes():
    pytest.importorskip("numba")
    assert_compiled_rows_are_pythons_text()


def test_numbas_jit_rows_are_the_same_bytes(monkeypatch):
    """numba's passes compiled at run time (SUMO_VRING_KERNEL=jit: no build of the loops ahead of time), which
    the test above does not take where dev.sh built them."""
    pytest.importorskip("numba")
    monkeypatch.setenv("SUMO_VRING_KERNEL", "jit")
    for name in ("_decade", "_slow", "_slow_all", "_put", "_rows", "_jitted"):
        monkeypatch.setattr(csvtext, name, getattr(csvtext, name))   # put back afterwards
    csvtext._jitted = False
    assert_compiled_rows_are_pythons_text()
    assert hasattr(csvtext._rows, "signatures")  # numba's dispatcher, not the built module


def test_the_pure_python_row_writer_is_the_same_algorithm():
    """The compiled function's source run as plain Python (no numba) gives the same text."""
    x = _values()[::50]
    vals = np.ascontiguousarray(x[:, None])
    slow = np.zeros(vals.shape, dtype=bool)
    for r in range(vals.shape[0]):
        slow[r, 0] = csvtext._slow_py(vals[r, 0])
    alt = np.full(vals.shape, -1, dtype=np.int64)
    extra = [f"{v:.13g}" for v in vals[slow].tolist()]
    alt[slow] = np.arange(len(extra))
    data = [t.encode() for t in extra] or [b""]
    offs = np.concatenate([[0], np.cumsum([len(d) for d in data])]).astype(np.int64)
    blob = np.frombuffer(b"".join(data) or b"\0", dtype=np.uint8)
    out = np.zeros(vals.shape[0] * 30, dtype=np.uint8)
    saved = csvtext._put
    csvtext._put = csvtext._put_py     # what the compiled _rows calls, here in Python
    try:
        size = csvtext._rows_py(vals, np.array([0]), np.zeros((vals.shape[0], 0), dtype=np.int64), blob, offs,
                                alt, out)
    finally:
        csvtext._put = saved
    assert bytes(out[:size]).decode() == "".join(v + "\n" for v in _expected(x))


@pytest.mark.parametrize("compiled_rows", [10**9, 0])
def test_open_trajectories_are_what_csv_writer_wrote(tmp_path, monkeypatch, compiled_rows):
    if compiled_rows == 0:
        pytest.importorskip("numba")
    monkeypatch.setattr(csvtext, "COMPILED_ROWS", compiled_rows)
    rng = np.random.default_rng(7)
    n = 3000
    rows = {k: rng.standard_normal(n) * 10.0 ** rng.integers(-6, 6, n) for k in open_export.NUMBERS}
    for k in rows:
        rows[k][rng.random(n) < 0.1] = np.nan
    weird = ["a", "b,c", 'q"x', "l\nm", "r\rs", "", " sp", "é", "x%sy"]
    for k in open_export.TEXTS:
        rows[k] = np.array([weird[i] for i in rng.integers(0, len(weird), n)], dtype=object)
    path = open_export.write_trajectories(types.SimpleNamespace(rows=rows), tmp_path / "t.csv")
    want = io.StringIO()
    w = csv.writer(want, lineterminator="\n")
    w.writerow(open_export.OPEN_COLUMNS)
    for i in range(n):
        num = {k: ("" if rows[k][i] != rows[k][i] else f"{rows[k][i]:.13g}") for k in open_export.NUMBERS}
        w.writerow([num["time"], rows["id"][i], rows["role"][i], num["position"], num["speed"], num["accel_cmd"],
                    num["accel"], num["headway"], num["energy"], rows["mode"][i], rows["lane"][i], rows["edge"][i],
                    rows["vtype"][i]])
    with open(path, newline="") as handle:
        assert handle.read() == want.getvalue()


@pytest.mark.parametrize("compiled_rows", [10**9, 0])
def test_closed_trajectories_are_the_per_value_text(tmp_path, monkeypatch, compiled_rows):
    """CsvWriter (chunks, NaN anywhere, V2X-style per-row modes) against the row-by-row text of the old writer:
    time, id, role, the six numbers as f"{x:.13g}" ("" for NaN), mode."""
    if compiled_rows == 0:
        pytest.importorskip("numba")
    from sumo_vring.io import export
    from sumo_vring.scenario import load_scenario
    monkeypatch.setattr(csvtext, "COMPILED_ROWS", compiled_rows)
    sc = load_scenario("fig5-atc")
    n, rng = len(sc.ids), np.random.default_rng(3)
    chunks = [np.arange(0, 30), np.arange(30, 40), np.arange(40, 200, 7)]
    total = sum(len(c) for c in chunks)
    modes = [np.array(rng.choice(["atc", "acc", "partial"], total)) if i == 1 else m
             for i, m in enumerate(export.constant_modes(sc))]
    writer = export.CsvWriter(tmp_path / "t.csv", sc, sc.step, modes=modes)
    lines, row = [",".join(export.COLUMNS)], 0
    for steps in chunks:
        data = {q: rng.standard_normal((len(steps), n)) * 10.0 ** rng.integers(-8, 8, (len(steps), n))
                for _, q in export.NUMERIC}
        for q in data:
            data[q][rng.random((len(steps), n)) < 0.05] = np.nan
        writer.write(steps, data)
        for k, step in enumerate(steps.tolist()):
            for i, (vid, veh) in enumerate(zip(sc.ids, sc.vehicles)):
                m = modes[i] if isinstance(modes[i], str) else str(modes[i][row + k])
                nums = ["" if x != x else f"{x:.13g}" for x in (data[q][k, i] for _, q in export.NUMERIC)]
                lines.append(",".join([f"{step * sc.step:.13g}", vid, veh.role] + nums + [m]))
        row += len(steps)
    assert writer.close().read_text() == "\n".join(lines) + "\n"
