"""Hostile values of run_scenario.py's --record-every and --format: one line naming the flag and the allowed
range, exit 2, the work folder byte-identical (as every other flag, tests/hostile/test_run_cli.py)."""

from __future__ import annotations

from pathlib import Path

import pytest
from harness import assert_refused

RANGE = r"--record-every: .*must be an integer in \[1, 1000000\]"
CASES = [
    ("zero", ["--record-every", "0"], RANGE),
    ("negative", ["--record-every=-1"], RANGE),
    ("word", ["--record-every", "abc"], RANGE),
    ("fraction", ["--record-every", "1.5"], RANGE),
    ("exponent", ["--record-every", "1e3"], RANGE),
    ("too-large", ["--record-every", "1000001"], RANGE),
    ("empty", ["--record-every", ""], RANGE),
    ("nan", ["--record-every", "nan"], RANGE),
    ("missing-value", ["--record-every"], r"--record-every"),
    ("format-unknown", ["--format", "xml"], r"--format: invalid choice: 'xml' \(choose from '?csv'?, '?parquet'?\)"),
    ("format-case", ["--format", "CSV"], r"--format"),
    ("format-empty", ["--format", ""], r"--format"),
]


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    (tmp_path / "out" / "fig5-atc").mkdir(parents=True)
    (tmp_path / "out" / "fig5-atc" / "summary.json").write_text('{"earlier": true}\n')
    return tmp_path


@pytest.mark.parametrize("case, args, pattern", CASES, ids=[c[0] for c in CASES])
def test_bad_streaming_flags_are_refused(workdir, case, args, pattern):
    assert_refused("run", ["fig5-atc", "--out", "out", "--no-plots", *args], pattern, workdir)
