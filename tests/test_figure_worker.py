"""The figures drawn by the second process (sumo_vring/io/figure_worker.py) are the run's own, byte for byte."""

from __future__ import annotations

from pathlib import Path

import pytest

from sumo_vring.engines.single import simulate
from sumo_vring.io.figure_worker import FigureWorker
from sumo_vring.io.plots import save_run_figures
from sumo_vring.scenario import load_scenario


@pytest.mark.parametrize("name", ["ring-acc", "fig5-atc"])
def test_the_worker_draws_the_figures_the_run_draws_itself(tmp_path: Path, name: str) -> None:
    """A ring (figure.png and time_space.png) and a straight road (figure.png): the same bytes either way."""
    result = simulate(load_scenario(name, ["duration=5"]), "array")
    own, worker = tmp_path / "own", tmp_path / "worker"
    own.mkdir()
    worker.mkdir()
    files = [p.name for p in save_run_figures(result, own)]
    w = FigureWorker()
    try:
        assert w.draw(result, worker), w.error
    finally:
        w.close()
    assert w.proc.returncode == 0
    assert sorted(p.name for p in worker.iterdir()) == sorted(files) and len(files) == (2 if name == "ring-acc" else 1)
    for f in files:
        assert (own / f).read_bytes() == (worker / f).read_bytes(), f


def test_an_unused_worker_ends_when_closed() -> None:
    """A run that fails or is interrupted closes its worker before drawing: the process is gone."""
    w = FigureWorker()
    w.close()
    assert w.proc.returncode is not None


def test_a_failed_worker_says_so_and_the_run_draws_its_figures(tmp_path: Path) -> None:
    """A worker that cannot write (here: no such folder) reports False with its error; run_scenario.py then
    draws in-process (sumo_vring/cli.py), so the worker never changes what a run writes or raises."""
    result = simulate(load_scenario("fig5-atc", ["duration=1"]), "array")
    w = FigureWorker()
    try:
        assert not w.draw(result, tmp_path / "missing")
    finally:
        w.close()
    assert "No such file or directory" in w.error
