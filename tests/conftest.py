"""Two test tiers, every test in exactly one (README, "Quick start"):

* ``pure``: in-process tests that never start SUMO (no libsumo, no sumo / netconvert process) nor any other
  process: the laws, policies, analysis, scenario validation. ``pytest -m "not sumo"`` runs this tier alone.
* ``sumo``: everything else: SUMO runs, and the commands run as a user would, in a process of their own. This
  is the default for a module not listed below, so that a new test is never left out of the full run, at
  worst run in the slower tier.

A module is pure when it is listed in :data:`PURE_MODULES`; one test of a pure module that does start SUMO says
so with ``@pytest.mark.sumo``. A pure test that imports libsumo or starts a process fails (:func:`_stays_pure`),
so the list cannot silently go stale.
"""

from __future__ import annotations

# One BLAS thread per process, set before numpy is first imported here (and inherited by every process a test
# starts): the suite runs on 2 workers of a 2-core machine, and OpenBLAS's own threads then spin against the
# other worker. Measured on tests/analysis/test_analysis_gamma.py::test_neutral_ring_chart_agrees_with_the_roots
# (72 small eigvals): 9.9 s CPU with 2 BLAS threads beside a busy core, 0.5 s with 1. Set only when not given.
from sumo_vring.core.threads import one_blas_thread  # (imports nothing heavy)

one_blas_thread()

import signal
import subprocess
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
#: test modules (paths relative to tests/) whose tests run in-process and never start SUMO
PURE_MODULES = frozenset({
    "test_controllers.py", "test_policies.py", "test_scenario.py", "test_composition.py", "test_atomic.py",
    "test_import_graph.py", "test_csvtext.py", "test_suite_order.py",
    "analysis/test_analysis_gamma.py",
    "analysis/test_boundaries.py", "analysis/test_convention.py", "analysis/test_linear_links.py",
    "analysis/test_plots_cli.py", "analysis/test_rings.py", "analysis/test_roots.py", "analysis/test_transfer.py",
})
#: modules a pure test must not import
SUMO_MODULES = ("libsumo", "traci")
#: the longest tests (node ids relative to tests/), longest first, started before all others so that the two
#: xdist workers finish together: a long test handed out near the end stretches the whole run by its length.
#: CPU seconds (user + sys, its processes included) measured alone on one core, 2026-12-25; none uses a module
#: fixture (moving such a test away from its module would set the fixture up twice). tests/test_suite_order.py
#: checks that every entry names a test that exists.
SLOW_FIRST = (
    "test_open_highway.py::test_fifteen_minute_mixed_run_with_ten_percent_cavs_has_no_collision",   # ~31 s
    "test_open_highway.py::test_stop_and_go_waves_upstream_of_the_merge_without_cavs",              # ~25 s
    "test_docs.py::test_reproduction_page_is_fresh",                         # ~23 s, on a pool of 2 processes
    "test_batch_engine.py::test_batch_engine_matches_sumo_at_every_step_and_the_single_run_loop_bitwise"
    "[mixed-traffic]",                             # ~20 s (84 s before its drivers shared one law call)
    "hostile/test_analysis_cli.py::test_concurrent_charts_into_one_out_never_mix",   # ~15 s, 6 chart processes
)


def pytest_configure(config: pytest.Config) -> None:
    # A suite started as a background job inherits SIGINT ignored, and so would every command a test starts
    # (a Python process keeps an ignored SIGINT): the Ctrl-C tests need a terminal's Ctrl-C semantics.
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    # matplotlib builds its font cache on first use by running fc-list: on a fresh machine that would be the
    # first pure plot test's process. Build it here, before any test runs.
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.font_manager  # noqa: F401  (the import builds and caches the font list)
    config.addinivalue_line("markers", "sumo: the full tier: starts SUMO, or runs a command in a process")
    config.addinivalue_line("markers", "pure: in-process, no SUMO: the fast tier, pytest -m 'not sumo'")


def _uses_a_module_fixture(item: pytest.Item) -> bool:
    """Whether the test uses a module-scoped fixture (an expensive shared run, built once per worker)."""
    info = getattr(item, "_fixtureinfo", None)
    return info is not None and any(defs and defs[-1].scope == "module" for defs in info.name2fixturedefs.values())


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    rank = {name: i for i, name in enumerate(SLOW_FIRST)}
    order = {}
    for item in items:
        rel = str(Path(item.fspath).resolve().relative_to(TESTS))
        pure = rel in PURE_MODULES and item.get_closest_marker("sumo") is None
        item.add_marker(pytest.mark.pure if pure else pytest.mark.sumo)
        order[item.nodeid] = rank.get(f"{rel}::{item.name}", len(SLOW_FIRST))
        if _uses_a_module_fixture(item):   # one worker builds it (dev.sh runs xdist with --dist loadgroup)
            item.add_marker(pytest.mark.xdist_group(rel))
    items.sort(key=lambda item: order[item.nodeid])     # stable: every other test keeps its place


@pytest.fixture(autouse=True)
def _stays_pure(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch):
    """A pure test that imports libsumo or starts a process fails: it belongs in the sumo tier."""
    if request.node.get_closest_marker("pure") is None:
        yield
        return
    loaded = {m for m in SUMO_MODULES if m in sys.modules}

    def refuse(self, args, *a, **kw):
        raise AssertionError(f"a pure test starts a process ({args!r}): mark it @pytest.mark.sumo or move it")

    monkeypatch.setattr(subprocess.Popen, "__init__", refuse)
    yield
    new = [m for m in SUMO_MODULES if m in sys.modules and m not in loaded]
    assert not new, f"a pure test imported {new}: mark it @pytest.mark.sumo or move it out of the pure tier"
