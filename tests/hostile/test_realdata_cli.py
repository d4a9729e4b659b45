"""Hostile input to the real-data features (issue 9): every new scenario key (initial, history, replay
tables, collisions, power_limit, resistance, gamma, headway_to, speeds_from) through run_scenario.py, and the
two new commands (python -m sumo_vring.compare, python -m sumo_vring.identify). Each case is one line naming
the field or flag, exit 2, no traceback, and the whole work folder byte-identical after."""

from __future__ import annotations

import shutil
import signal
import subprocess
import sys
from pathlib import Path

import harness
import pytest
from harness import ROOT, assert_refused

harness.COMMANDS.setdefault("compare", ["-m", "sumo_vring.compare"])
harness.COMMANDS.setdefault("identify", ["-m", "sumo_vring.identify"])

DEMO_CSV = ROOT / "sumo_vring" / "presets" / "realdata-demo.csv"


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    (tmp_path / "out" / "fig5-atc").mkdir(parents=True)
    (tmp_path / "out" / "fig5-atc" / "summary.json").write_text('{"earlier": true}\n')
    (tmp_path / "a_file").write_text("not a folder\n")
    return tmp_path


# (id, scenario, --set items, pattern naming the field)
SET_CASES = [
    ("collisions-unknown", "fig5-atc", ["collisions=halt"], r"scenario\.collisions"),
    ("initial-word", "fig5-atc", ['cav.initial="recorded"'], r"vehicles\[cav\]\.initial"),
    ("initial-speed-negative", "fig5-atc", ["cav.initial={speed=-1.0}"], r"initial\.speed"),
    ("initial-speed-above-lane", "fig5-atc", ["network.speed=30", "cav.initial={speed=35.0}"], r"initial\.speed"),
    ("initial-headway-zero", "fig5-atc", ["cav.initial={headway=0.0}"], r"initial\.headway"),
    ("initial-headway-and-position", "fig5-atc", ["cav.initial={headway=5.0, position=3.0}"], r"initial"),
    ("initial-empty", "fig5-atc", ["cav.initial={}"], r"initial"),
    ("initial-unknown-key", "fig5-atc", ["cav.initial={pace=3.0}"], r"initial.*pace"),
    ("initial-recording-no-replay", "fig5-atc", ['cav.initial="recording"'], r"initial = 'recording'"),
    ("initial-headway-of-lead", "fig5-atc", ["lead.initial={headway=10.0}"], r"vehicles\[lead\]\.initial\.headway"),
    ("initial-position-huge", "fig5-atc", ["chv.initial={position=1e9}"], r"initial\.position"),
    ("initial-positions-overlap", "fig5-atc", ["cav.initial={position=0.0}", "chv.initial={position=2.0}"],
     r"vehicles\[chv\].*overlap"),
    ("initial-and-perturbation", "fig5-atc", ['perturbation.vehicle="cav"', "cav.initial={speed=10.0}"],
     r"perturbation\.vehicle"),
    ("history-unknown", "fig5-atc", ['cav.history="none"'], r"vehicles\[cav\]\.history"),
    ("history-default-unknown", "fig5-atc", ['automated.history="later"'], r"automated\.history"),
    ("history-recording-no-replay", "fig5-atc", ['cav.history="recording"'], r"history = 'recording'"),
    ("history-on-lead", "fig5-atc", ['lead.history="hold"'], r"vehicles\[lead\]\.history"),
    ("power-limit-zero", "fig5-atc", ["cav.power_limit=0"], r"power_limit"),
    ("power-limit-word", "fig5-atc", ['human.power_limit="fast"'], r"power_limit"),
    ("power-limit-on-lead", "fig5-atc", ["lead.power_limit=10"], r"vehicles\[lead\]\.power_limit"),
    ("resistance-word", "fig5-atc", ['cav.resistance="yes"'], r"resistance"),
    ("resistance-on-lead", "fig5-atc", ["lead.resistance=true"], r"vehicles\[lead\]\.resistance"),
    ("gamma-negative", "fig5-atc", ["cav.gamma=-0.1"], r"gamma"),
    ("gamma-on-ovm", "fig5-atc", ["hv.gamma=0.2"], r"vehicles\[hv1\].*gamma"),
    ("headway-to-human", "fig5-atc", ['hv.headway_to={vehicle="chv", offset=90.0}'], r"vehicles\[hv1\]\.headway_to"),
    ("headway-to-no-offset", "fig5-atc", ['cav.headway_to={vehicle="chv"}'], r"headway_to"),
    ("headway-to-ghost", "fig5-atc", ['cav.headway_to={vehicle="ghost", offset=90.0}'], r"headway_to.*ghost"),
    ("headway-to-itself", "fig5-atc", ['cav.headway_to={vehicle="cav", offset=90.0}'], r"headway_to"),
    ("headway-to-offset-huge", "fig5-atc", ['cav.headway_to={vehicle="chv", offset=1e9}'], r"headway_to\.offset"),
    ("headway-to-overlap", "fig5-atc", ['cav.headway_to={vehicle="chv", offset=5.0}'], r"vehicles\[cav\]\.headway_to"),
    ("headway-to-default", "fig5-atc", ['automated.headway_to={vehicle="chv", offset=90.0}'], r"automated\.headway_to"),
    ("speeds-from-length", "fig5-atc", ['cav.speeds_from=["hv1", "hv2"]'], r"speeds_from"),
    ("speeds-from-ghost", "fig5-atc", ['cav.speeds_from=["ghost"]'], r"speeds_from.*ghost"),
    ("speeds-from-human", "fig5-atc", ['hv.speeds_from=["lead"]'], r"vehicles\[hv1\]\.speeds_from"),
    ("speeds-from-twice", "ccc", ['av.speeds_from=["lead", "lead", "lead"]'], r"speeds_from"),
    # replay tables (the demo's recordings)
    ("replay-unknown-key", "realdata-demo", ["cav.replay.stop=3"], r"replay: unknown key 'stop'"),
    ("replay-time-column", "realdata-demo", ['cav.replay.time="clock"'], r"vehicles\[cav\]\.replay\.time"),
    ("replay-speed-column", "realdata-demo", ['cav.replay.speed="nope"'], r"vehicles\[cav\]\.replay\.speed"),
    ("replay-position-empty", "realdata-demo", ['cav.replay.position=""'], r"replay\.position"),
    ("replay-start-early", "realdata-demo", ["cav.replay.start=100"], r"replay\.start"),
    ("replay-end-before-start", "realdata-demo", ["lead.replay.end=3604"], r"replay\.end"),
    ("replay-end-short", "realdata-demo", ["lead.replay.end=3640"], r"vehicles\[lead\]\.replay.*covers 35 s"),
    ("replay-until-negative", "realdata-demo", ["cav.replay.until=-1"], r"replay\.until"),
    ("replay-until-on-lead", "realdata-demo", ["lead.replay.until=5"], r"vehicles\[lead\]\.replay\.until"),
    ("replay-file-empty", "realdata-demo", ['cav.replay.file=""'], r"replay\.file"),
    ("replayed-initial-speed", "realdata-demo", ["cav.initial={speed=20.0}"], r"vehicles\[cav\]\.initial\.speed"),
    # history = "law" reads the recorded states from sigma (0.6 s = 60 steps) before the law starts: 0.2 s are not
    ("law-history-too-short", "realdata-demo", ["cav.replay.start=3600.2", "lead.replay.start=3600.2",
                                                "hv.replay.start=3600.2", "cav.replay.until=0", 'cav.history="law"'],
     r"vehicles\[cav\]\.history = 'law': needs 0\.6 s of 'cav''s recording before replay\.start.* has 0\.2 s"),
    # "recording" with a delay between steps reads a_rec(t) from t = (f - 1) dt: one row before the start
    ("recorded-history-too-short", "realdata-demo", ["cav.replay.start=3600", "lead.replay.start=3600",
                                                     "hv.replay.start=3600", "cav.replay.until=0", "cav.sigma=0.605"],
     r"vehicles\[cav\]\.history = 'recording'.*from t = -0\.005 s \(0\.005 s before replay\.start"),
    ("law-history-unreplayed", "fig5-atc", ['cav.history="law"'], r"vehicles\[cav\]\.history = 'law'.*replay"),
    ("history-unknown-word", "realdata-demo", ['cav.history="measured"'], r"vehicles\[cav\]\.history.*'law'"),
    ("replay-acceleration-column", "realdata-demo", ['cav.replay.acceleration="imu"'],
     r"vehicles\[cav\]\.replay\.acceleration = 'imu'"),
    ("recording-too-short", "realdata-demo", ["duration=70"], r"covers .*: must reach duration = 70 s"),
    ("initial-as-default", "realdata-demo", ['human.initial="recording"'], r"human\.initial"),
]


@pytest.mark.parametrize("case, scenario, sets, pattern", SET_CASES, ids=[c[0] for c in SET_CASES])
def test_bad_real_data_keys_are_refused(workdir, case, scenario, sets, pattern):
    args = [scenario, "--out", "out", "--no-plots"]
    for item in sets:
        args += ["--set", item]
    assert_refused("run", args, pattern, workdir)


def test_a_straight_road_without_a_lead_or_virtual_headway_is_refused(workdir):
    path = workdir / "inputs" / "nolead.toml"
    path.parent.mkdir()
    path.write_text('[[vehicles]]\nid = "a"\nrole = "AV"\n[[vehicles]]\nid = "b"\nrole = "HV"\n')
    assert_refused("run", [str(path), "--out", "out"], r"vehicles: .*lead.*headway_to", workdir)


# ----------------------------------------------------------------------------------------------------------
# compare and identify
@pytest.fixture(scope="module")
def demo_run(tmp_path_factory) -> Path:
    """A run folder of the worked example (array engine)."""
    top = tmp_path_factory.mktemp("demo")
    proc = subprocess.run([sys.executable, str(ROOT / "run_scenario.py"), "realdata-demo", "--engine", "array",
                           "--no-plots", "--out", str(top)], capture_output=True, text=True, timeout=harness.HANG)
    assert proc.returncode == 0, proc.stderr
    return top / "realdata-demo"


@pytest.fixture
def cmpdir(workdir: Path, demo_run: Path) -> Path:
    shutil.copytree(demo_run, workdir / "run")
    shutil.copy(DEMO_CSV, workdir / "rec.csv")
    (workdir / "empty").mkdir()
    (workdir / "broken").mkdir()
    (workdir / "broken" / "trajectories.csv").write_bytes(b"\x00\xff garbage\n1,2\n")
    (workdir / "garbage.csv").write_bytes(b"\x89PNG\r\n\x00\x00")
    # issue 20 section 3: a corrupt trajectories.csv, a corrupt summary.json, energy coefficients that are not
    (workdir / "corrupt").mkdir()
    (workdir / "corrupt" / "trajectories.csv").write_text("time,id\n1,2,3\nx\n")
    text = (demo_run / "trajectories.csv").read_text().splitlines()
    for name, lines in (("ragged", text[:50] + ["0.5,cav,AV,1.0"] + text[50:60]),
                        ("notnumber", text[:40] + [text[40].replace(",cav,", ",cav,").split(",", 1)[0] + ",cav,AV,abc"
                                                    + "," * (text[0].count(",") - 3)] + text[41:60])):
        (workdir / name).mkdir()
        (workdir / name / "trajectories.csv").write_text("\n".join(lines) + "\n")
    for name, summary in (("badsummary", '{"settings": {"energy": '), ("badenergy", '{"settings": {"energy": "x"}}'),
                          ("nosettings", "[1, 2]")):
        shutil.copytree(demo_run, workdir / name)
        (workdir / name / "summary.json").write_text(summary)
    return workdir


COLUMNS = ["--time", "time_s", "--speed", "cav_speed_mps", "--position", "cav_position_m", "--start", "3605"]
COMPARE_CASES = [
    ("run-dir-missing", ["nowhere", "rec.csv", "--vehicle", "cav"], r"RUN_DIR"),
    ("run-dir-is-file", ["a_file", "rec.csv", "--vehicle", "cav"], r"RUN_DIR"),
    ("run-dir-empty", ["empty", "rec.csv", "--vehicle", "cav"], r"RUN_DIR .*trajectories"),
    ("run-dir-broken", ["broken", "rec.csv", "--vehicle", "cav"], r"trajectories\.csv"),
    ("vehicle-unknown", ["run", "rec.csv", "--vehicle", "ghost", *COLUMNS], r"--vehicle 'ghost'"),
    ("vehicle-missing", ["run", "rec.csv", *COLUMNS], r"--vehicle"),
    ("recording-missing", ["run", "nope.csv", "--vehicle", "cav", *COLUMNS], r"RECORDING = 'nope\.csv'"),
    ("recording-garbage", ["run", "garbage.csv", "--vehicle", "cav"], r"RECORDING"),
    ("time-column", ["run", "rec.csv", "--vehicle", "cav", "--time", "clock"], r"--time = 'clock'"),
    ("speed-column", ["run", "rec.csv", "--vehicle", "cav", "--time", "time_s", "--speed", "v"], r"--speed = 'v'"),
    ("start-early", ["run", "rec.csv", "--vehicle", "cav", *COLUMNS[:-1], "10"], r"--start"),
    ("window-reversed", ["run", "rec.csv", "--vehicle", "cav", *COLUMNS, "--window", "10", "5"], r"--window"),
    ("window-after-run", ["run", "rec.csv", "--vehicle", "cav", *COLUMNS, "--window", "100", "200"], r"--window"),
    ("out-is-file", ["run", "rec.csv", "--vehicle", "cav", *COLUMNS, "--out", "a_file"], r"--out"),
    ("out-empty", ["run", "rec.csv", "--vehicle", "cav", *COLUMNS, "--out", ""], r"--out: '': must name a folder"),
    # issue 20 section 3: readers of a run folder name the file and the line
    ("trajectories-corrupt", ["corrupt", "rec.csv", "--vehicle", "cav", *COLUMNS],
     r"corrupt/trajectories\.csv': line 1: missing columns position, speed, accel, headway"),
    ("trajectories-ragged", ["ragged", "rec.csv", "--vehicle", "cav", *COLUMNS],
     r"ragged/trajectories\.csv': line 51: 4 fields, the header has 10"),
    ("trajectories-not-a-number", ["notnumber", "rec.csv", "--vehicle", "cav", *COLUMNS],
     r"notnumber/trajectories\.csv': line 41: position = 'abc': not a number"),
    ("summary-corrupt", ["badsummary", "rec.csv", "--vehicle", "cav", *COLUMNS],
     r"badsummary/summary\.json': cannot read"),
    ("summary-energy-not-a-table", ["badenergy", "rec.csv", "--vehicle", "cav", *COLUMNS],
     r"badenergy/summary\.json': settings\.energy = \"x\": must be a table"),
    ("summary-not-a-table", ["nosettings", "rec.csv", "--vehicle", "cav", *COLUMNS],
     r"nosettings/summary\.json': has no settings table"),
    ("headway-column", ["run", "rec.csv", "--vehicle", "cav", *COLUMNS, "--headway", "gap"], r"--headway = 'gap'"),
    ("acceleration-column", ["run", "rec.csv", "--vehicle", "cav", *COLUMNS, "--acceleration", "imu"],
     r"--acceleration = 'imu'"),
    ("derivative-unknown", ["run", "rec.csv", "--vehicle", "cav", *COLUMNS, "--derivative", "spline"],
     r"--derivative 'spline'"),
    ("savgol-window-even", ["run", "rec.csv", "--vehicle", "cav", *COLUMNS, "--derivative", "savgol",
                            "--savgol-window", "10"], r"--savgol-window 10: must be an odd number"),
    ("savgol-order-too-high", ["run", "rec.csv", "--vehicle", "cav", *COLUMNS, "--derivative", "savgol",
                               "--savgol-window", "5", "--savgol-order", "5"], r"--savgol-order 5"),
]


@pytest.mark.parametrize("case, args, pattern", COMPARE_CASES, ids=[c[0] for c in COMPARE_CASES])
def test_bad_compare_input_is_refused(cmpdir, case, args, pattern):
    assert_refused("compare", args, pattern, cmpdir)


FIT = ["--recording", str(DEMO_CSV), "--time", "time_s", "--speed", "cav_speed_mps", "--start", "3605"]
IDENTIFY_CASES = [
    ("scenario-unknown", ["nope", "--vehicle", "cav", "--fit", "alpha", *FIT], r"nope"),
    ("vehicle-unknown", ["realdata-demo", "--vehicle", "ghost", "--fit", "alpha", *FIT], r"--vehicle 'ghost'"),
    ("vehicle-lead", ["realdata-demo", "--vehicle", "lead", "--fit", "alpha", *FIT], r"--vehicle 'lead'"),
    ("vehicle-replayed", ["realdata-demo", "--vehicle", "hv", "--fit", "alpha", *FIT], r"--vehicle 'hv'.*until"),
    ("fit-unknown", ["realdata-demo", "--vehicle", "cav", "--fit", "alpha,grip", *FIT], r"--fit 'grip'"),
    ("fit-twice", ["realdata-demo", "--vehicle", "cav", "--fit", "alpha,alpha", *FIT], r"--fit"),
    ("fit-unset", ["fig5-atc", "--vehicle", "cav", "--fit", "power_limit", *FIT], r"--fit 'power_limit'"),
    ("engine-unknown", ["realdata-demo", "--vehicle", "cav", "--fit", "alpha", "--engine", "warp", *FIT], r"--engine"),
    ("window-reversed", ["realdata-demo", "--vehicle", "cav", "--fit", "alpha", "--window", "5", "1", *FIT],
     r"--window"),
    ("recording-missing", ["realdata-demo", "--vehicle", "cav", "--fit", "alpha", "--recording", "nope.csv"],
     r"--recording = 'nope\.csv'"),
    ("speed-column", ["realdata-demo", "--vehicle", "cav", "--fit", "alpha", *FIT[:4], "--speed", "v"],
     r"--speed = 'v'"),
    ("set-bad", ["realdata-demo", "--vehicle", "cav", "--fit", "alpha", "--set", "cav.alpha=-1", *FIT], r"alpha"),
    ("time-column", ["realdata-demo", "--vehicle", "cav", "--fit", "alpha", "--recording", str(DEMO_CSV),
                     "--time", "clock"], r"--time = 'clock'"),
    ("start-late", ["realdata-demo", "--vehicle", "cav", "--fit", "alpha", *FIT[:-1], "9999"], r"--start"),
    # only what the law uses: the demo's ACC has a linear range policy, which has no kappa
    ("fit-unused-kappa", ["realdata-demo", "--vehicle", "cav", "--fit", "alpha,kappa", *FIT],
     r"--fit 'kappa': not a number vehicles\[cav\] \(acc, shape linear\) uses"),
    ("fit-index-out-of-range", ["ccc", "--vehicle", "cav", "--fit", "betas[7]", *FIT], r"--fit 'betas\[7\]'"),
    ("fit-list-whole", ["ccc", "--vehicle", "cav", "--fit", "betas", *FIT], r"--fit 'betas'.*name an entry, betas\[0\]"),
]


def test_an_interrupted_fit_says_so_and_writes_nothing(workdir):
    # the signal comes once the fit is under way (more CPU used than three start-ups: harness.working)
    res = harness.interrupt("identify", ["realdata-demo", "--vehicle", "cav", "--fit", "alpha,beta", *FIT], workdir,
                            signal.SIGINT)
    harness.assert_one_line(res, r"interrupted: nothing written", code=130)
    assert sorted(p.name for p in workdir.iterdir()) == ["a_file", "out"]


@pytest.mark.parametrize("case, args, pattern", IDENTIFY_CASES, ids=[c[0] for c in IDENTIFY_CASES])
def test_bad_identify_input_is_refused(workdir, case, args, pattern):
    assert_refused("identify", args, pattern, workdir)


def test_the_analysis_refuses_acceleration_feedback_out_of_range(workdir):
    # gamma is linearised (tests/test_analysis_gamma.py); 1 s and above is a neutral-unstable loop
    text = (ROOT / "sumo_vring" / "presets" / "fig5-atc.toml").read_text().replace("law = \"atc\"",
                                                                                   "law = \"atc\"\ngamma = 1.5")
    assert "gamma = 1.5" in text
    path = workdir / "gamma.toml"
    path.write_text(text)
    assert_refused("analysis", ["point", "--scenario", str(path), "--omega", "0.5"],
                   r"ATC\.gamma = 1\.5: must be in \[0, 1\] s", workdir)


# ----------------------------------------------------------------------------------------------------------
# issue 20 section 3: recordings as Excel writes them, and large ones
def test_a_recording_with_a_byte_order_mark_is_read_as_without(cmpdir):
    (cmpdir / "bom.csv").write_bytes(b"\xef\xbb\xbf" + DEMO_CSV.read_bytes())
    plain = harness.run("compare", "run", "rec.csv", "--vehicle", "cav", *COLUMNS, "--out", "f1", cwd=cmpdir)
    bom = harness.run("compare", "run", "bom.csv", "--vehicle", "cav", *COLUMNS, "--out", "f2", cwd=cmpdir)
    assert plain.returncode == bom.returncode == 0, bom.stderr
    assert bom.stdout == plain.stdout
    # in a replay table too (the header's first name is 'time_s', not '\ufefftime_s')
    (cmpdir / "bom.csv").write_bytes(b"\xef\xbb\xbf" + b"time,speed\n0,20\n100,20\n")
    res = harness.run("run", "fig1c", "--out", "out2", "--no-plots", "--set", "duration=10", "--set",
                      f'lead.replay="{cmpdir / "bom.csv"}"', cwd=cmpdir)
    assert res.returncode == 0, res.stderr


def test_a_large_replay_csv_is_read_with_a_bounded_footprint(tmp_path):
    """3e6 rows (about 60 MB) with an unused column: read into float arrays, not Python rows. Measured: the
    reader's peak is about twice the file (numpy's loadtxt holds the columns it reads); it was 25 times."""
    import numpy as np
    path = tmp_path / "big.csv"
    n = 3_000_000
    t = np.round(np.arange(n) * 0.01, 2)
    speed, note = np.round(20.0 + np.sin(t), 3), np.zeros(n, dtype=np.int64)
    with path.open("wb") as fh:
        fh.write(b"time,speed,note\n")
        try:   # pyarrow (the parquet extra) writes the 3e6 rows in 0.8 s of CPU, np.savetxt in 5.5 s
            import pyarrow as pa
            import pyarrow.csv as pacsv
            pacsv.write_csv(pa.table({"time": t, "speed": speed, "note": note}), fh,
                            pacsv.WriteOptions(include_header=False))
        except ImportError:
            np.savetxt(fh, np.column_stack([t, speed, note]), fmt="%.2f,%.3f,%d")
    size = path.stat().st_size
    assert size > 50e6
    code = ("import resource, sys\n"
            "from sumo_vring.model.replay import load_recording\n"
            "base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
            f"rec = load_recording({str(path)!r})\n"
            "peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
            "print(rec.time.size, (peak - base) * 1024)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=1800, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    rows, grown = map(float, proc.stdout.split())
    assert rows == n
    assert grown < 3.0 * size, (grown / 1e6, size / 1e6)   # the old reader: ~25 x the file
