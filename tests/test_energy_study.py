"""The Fig. 6 energy study: points A and B from the Appendix table, the map and the savings against
independent single runs, the files written by ``python -m sumo_vring.energy``."""

import csv
import subprocess
import sys

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from sumo_vring import energy_study as es
from sumo_vring.engines.single import simulate
from sumo_vring.scenario import load_scenario


def _run(preset, *sets):
    return simulate(load_scenario(preset, list(sets)), engine="array")


def test_points_a_and_b_are_the_appendix_gains():
    # Appendix table: beta = 0.5 1/s, beta_B = 0.2 1/s (ATC); ACC is the same law with beta_B = 0
    assert es.point_gains("fig5-acc") == (0.5, 0.0)
    assert es.point_gains("fig5-atc") == (0.5, 0.2)


def test_fig5_acc_is_fig5_atc_with_beta_b_zero():
    # savings() runs both points as one sweep of the ATC preset; that is valid only if this holds
    acc, atc0 = load_scenario("fig5-acc"), load_scenario("fig5-atc", ["cav.beta_b=0.0"])
    assert acc.vehicles == atc0.vehicles
    assert (acc.lead, acc.energy, acc.duration, acc.step, acc.v_star, acc.network) == \
           (atc0.lead, atc0.energy, atc0.duration, atc0.step, atc0.v_star, atc0.network)


def test_energy_map_equals_single_runs():
    m = es.energy_map(beta="cav.beta=0.4:0.6:0.1", beta_b="cav.beta_b=0:0.2:0.1", workers=1)
    assert m.ego_energy.shape == (3, 3) and np.all(m.status == "ok")
    assert_array_equal(m.beta, [0.4, 0.5, 0.6])
    assert_array_equal(m.beta_b, [0.0, 0.1, 0.2])
    r = _run("fig5-atc", "cav.beta=0.6", "cav.beta_b=0.1")
    assert m.ego_energy[2, 1] == r.energy[-1, 1]
    assert m.ego_min_headway[2, 1] == r.headway[:, 1].min()
    assert m.ego_energy[1, 2] == _run("fig5-atc").energy[-1, 1]             # point B
    assert m.ego_energy[1, 0] == _run("fig5-acc").energy[-1, 1]             # point A


def test_savings_equal_single_runs_and_the_formula():
    s = es.savings(n_grid="n_behind=4,12", workers=1)
    assert_array_equal(s.n, [4, 12])
    acc, atc = _run("fig5-acc", "n_behind=12"), _run("fig5-atc", "n_behind=12")
    ids = load_scenario("fig5-atc", ["n_behind=12"]).ids
    assert ids[-1] == "chv" and ids[1] == "cav"
    assert s.ego_energy_acc[1] == acc.energy[-1, 1] and s.ego_energy_atc[1] == atc.energy[-1, 1]
    assert s.chv_energy_acc[1] == acc.energy[-1, -1] and s.chv_energy_atc[1] == atc.energy[-1, -1]
    assert_allclose(s.ego_saving_pct[1], 100 * (acc.energy[-1, 1] - atc.energy[-1, 1]) / acc.energy[-1, 1],
                    rtol=1e-15)


def test_sumo_engine_gives_the_same_map():
    kw = dict(beta="cav.beta=0.5", beta_b="cav.beta_b=0,0.2", workers=2)
    batch, sumo = es.energy_map("batch", **kw), es.energy_map("sumo", **kw)
    # SUMO and the batch engine agree to 1e-6 m / 1e-9 m/s per step (test_batch_engine.py)
    assert_allclose(sumo.ego_energy, batch.ego_energy, rtol=1e-9)
    assert_allclose(sumo.ego_min_headway, batch.ego_min_headway, rtol=0, atol=1e-6)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("energy")
    proc = subprocess.run([sys.executable, "-m", "sumo_vring.energy_study", "--out", str(out), "--no-progress"],
                          capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return out, proc.stdout


def _read(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_cli_writes_the_map_and_the_savings(study):
    out, stdout = study
    rows = _read(out / "energy_map.csv")
    assert list(rows[0]) == ["beta", "beta_b", "ego_energy", "ego_min_headway"]
    assert len(rows) == 21 * 31
    assert {r["beta"] for r in rows} == {repr(round(0.05 * i, 2)) for i in range(21)}
    sav = _read(out / "savings.csv")
    assert list(sav[0]) == ["N", "ego_energy_acc", "ego_energy_atc", "chv_energy_acc", "chv_energy_atc",
                            "ego_saving_pct", "chv_saving_pct"]
    assert [int(r["N"]) for r in sav] == list(range(1, 21))
    for name in ("energy_map.png", "savings.png"):
        assert (out / name).stat().st_size > 10_000
    assert "ego saving for N >= 5" in stdout


def test_measured_values_documented_in_docs(study):
    # README.md (energy study) quotes these numbers (batch engine, Appendix-table parameters)
    out, _ = study
    rows = _read(out / "energy_map.csv")
    e = np.array([float(r["ego_energy"]) for r in rows]).reshape(21, 31)
    h = np.array([float(r["ego_min_headway"]) for r in rows]).reshape(21, 31)
    assert np.all(np.isfinite(e)) and h.min() > 0                       # no run of the map collides
    assert e[10, 20] < e[10, 0]                                          # B (ATC) below A (ACC)
    sav = {int(r["N"]): r for r in _read(out / "savings.csv")}
    ego = {n: float(r["ego_saving_pct"]) for n, r in sav.items() if r["ego_saving_pct"]}
    assert all(2.0 <= ego[n] <= 3.2 for n in range(5, 13))               # paper: about 2-3 % for N >= 5
    assert min(ego[n] for n in range(13, 20)) < 0                        # ...but not for every N >= 13
    # ACC with N = 20 crashes (string-unstable human chain): no energy, empty cells
    assert sav[20]["ego_energy_acc"] == "" and sav[20]["chv_saving_pct"] == ""
    chv = [float(sav[n]["chv_saving_pct"]) for n in range(14, 20)]
    assert max(chv) > 10 and min(chv) < 3                               # paper: about 6-8 % for N >= 14


# ----------------------------------------------------------------------------------------------------------
def test_the_files_are_written_all_or_nothing(tmp_path):
    old = {name: f"old {name}".encode() for name in es.OUTPUT_FILES}
    for name, data in old.items():
        (tmp_path / name).write_bytes(data)

    def new(path):
        path.write_text("new")

    def interrupted(path):
        path.write_text("half")
        raise KeyboardInterrupt

    done = []
    with pytest.raises(KeyboardInterrupt):      # Ctrl-C while the third file is being written
        es.write_all(tmp_path, {"energy_map.csv": new, "savings.csv": new, "energy_map.png": interrupted,
                                "savings.png": new}, on_written=lambda: done.append(1))
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == old     # no new file, no temporary one
    assert done == []
    es.write_all(tmp_path, dict.fromkeys(es.OUTPUT_FILES, new), on_written=lambda: done.append(1))
    assert {p.name: p.read_text() for p in tmp_path.iterdir()} == dict.fromkeys(es.OUTPUT_FILES, "new")
    assert done == [1]


def test_the_figure_worker_draws_the_study_figures_byte_for_byte(tmp_path):
    """write_study with a FigureWorker (the command's choice with one worker and a spare core) writes the files
    drawn in-process, byte for byte; a worker that fails leaves the drawing to the study, same files."""
    from sumo_vring.io.figure_worker import FigureWorker
    m = es.energy_map(beta="cav.beta=0.4:0.6:0.1", beta_b="cav.beta_b=0:0.2:0.1", workers=1)
    s = es.savings(n_grid="n_behind=4,12", workers=1)
    own, worker, broken = (tmp_path / d for d in ("own", "worker", "broken"))
    for d in (own, worker, broken):
        d.mkdir()
    es.write_study(own, m, s)
    w = FigureWorker.start(preload=(es.MAP_FIGURE_JOB.partition(":")[0],))
    try:
        es.write_study(worker, m, s, figures=w)
    finally:
        w.close()
    assert w.proc.returncode == 0 and w.error == ""
    w = FigureWorker.start()
    w.send = lambda job, *args: False    # as a worker whose process failed
    try:
        es.write_study(broken, m, s, figures=w)
    finally:
        w.close()
    for name in es.OUTPUT_FILES:
        assert (worker / name).read_bytes() == (own / name).read_bytes() == (broken / name).read_bytes(), name
    assert sorted(p.name for p in worker.iterdir()) == sorted(es.OUTPUT_FILES)   # no temporary file left


def test_the_study_figures_keep_every_text_inside_with_their_fixed_margins():
    """energy_map.png and savings.png have fixed margins instead of a measured layout (energy_figures.py): all
    that is drawn (titles, labels, tick labels, colorbars, legend, marks A and B) lies inside the figure, and
    no axes' texts reach into another axes' (a colorbar's label into the next panel)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.transforms import Bbox
    from sumo_vring import energy_figures as ef
    m, s = es.energy_map(workers=1), es.savings(workers=1)
    for fig in (ef.map_figure(m), ef.savings_figure(s)):
        renderer = FigureCanvasAgg(fig).get_renderer()
        fig.draw(renderer)
        drawn = fig.get_tightbbox(renderer)                  # [in]
        w, h = fig.get_size_inches()
        assert drawn.x0 >= 0 and drawn.y0 >= 0 and drawn.x1 <= w and drawn.y1 <= h, (drawn, w, h)
        boxes = [a.get_tightbbox(renderer) for a in fig.axes]   # each axes with its texts [px]
        for i, a in enumerate(boxes):
            for b in boxes[i + 1:]:
                assert not a.overlaps(Bbox.from_extents(b.x0 + 1, b.y0 + 1, b.x1 - 1, b.y1 - 1)), (a, b)
