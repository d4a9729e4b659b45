"""The slow-first list of tests/conftest.py stays true: every entry names a test function of its module (a
renamed test would silently fall back to its collection place and stretch the run again)."""

from __future__ import annotations

import re

from conftest import SLOW_FIRST, TESTS


def test_every_slow_first_entry_names_an_existing_test():
    for entry in SLOW_FIRST:
        module, name = entry.split("::")
        function = re.sub(r"\[.*\]$", "", name)
        source = (TESTS / module).read_text(encoding="utf-8")
        assert re.search(rf"^def {re.escape(function)}\(", source, re.M), entry
        if "[" in name:                      # a parametrised case: its id appears in the module
            case = name[name.index("[") + 1:-1]
            assert case in source or case in _preset_names(), entry


def _preset_names() -> set[str]:
    from sumo_vring.scenario import preset_names
    return set(preset_names())
