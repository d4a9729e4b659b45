"""Hostile input to ``python -m sumo_vring.analysis`` (issue 8, sections 2-6): every case is one line on
stderr naming the flag or field, exit 2, no traceback, and the whole work folder byte-identical after (a
refused --out / --plot is not even created). Then SIGINT / SIGTERM on a running chart: one line, exit
130 / 143, no temporary file, no partial file set, no new empty output folder, an old chart left as it was.

Tests run as root, for whom a chmod'ed read-only folder is still writable: the unwritable locations are a
path under a file (in the work folder, and /proc/version/x) and /proc, where not even root can make a folder.
"""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest
from harness import EXIT_FOR, HANG, assert_one_line, assert_refused, interrupt, leftovers, run, snapshot

CHART_FILES = {"chart_acc_beta-alpha_N0.npz", "chart_acc_beta-alpha_N0.csv", "chart.png", "chart.pdf"}


@pytest.fixture
def workdir(tmp_path: Path) -> Path:
    """tmp/old (a finished small chart), tmp/a_file, tmp/outside (must never change), tmp/garbage.toml."""
    (tmp_path / "a_file").write_text("not a folder\n")
    (tmp_path / "outside" / "data").mkdir(parents=True)
    (tmp_path / "outside" / "data" / "precious.csv").write_text("a,b\n1,2\n")
    (tmp_path / "garbage.toml").write_bytes(bytes(range(256)) * 4)
    (tmp_path / "big.toml").write_text(
        'name = "big"\nduration = 10.0\n[network]\nkind = "straight"\nlength = 100000.0\n'
        '[[vehicles]]\nid = "lead"\nrole = "lead"\n[[vehicles]]\nid = "hv"\nrole = "HV"\ncount = 150\n')
    (tmp_path / "ring-gamma1.toml").write_text(
        'name = "ring-gamma1"\nduration = 10.0\nv_star = 20.0\n[network]\nkind = "ring"\nlength = "auto"\n'
        '[[vehicles]]\nid = "av"\nrole = "AV"\nlaw = "acc"\ngamma = 1.0\ncount = 4\n')
    (tmp_path / "old").mkdir()
    for name in CHART_FILES:
        (tmp_path / "old" / name).write_text(f"an earlier {name}\n")
    return tmp_path


OUT = ["--out", "new"]
# (id, args, pattern naming the flag / field / file)
CASES = [
    # section 5: a parameter the controller does not have
    ("acc-beta-b", ["point", "--controller", "acc", "--beta-b", "0.2"], r"--beta-b: controller 'acc' has no parameter beta_b"),
    ("tc-alpha", ["point", "--controller", "tc", "--alpha", "0.3"], r"--alpha: controller 'tc' has no parameter alpha"),
    ("cc-alpha", ["point", "--controller", "cc", "--alpha", "0.3"], r"--alpha: controller 'cc' has no parameter alpha"),
    ("cc-beta-b", ["point", "--controller", "cc", "--beta-b", "0.1"], r"--beta-b: controller 'cc'"),
    ("cc-kappa", ["point", "--controller", "cc", "--kappa", "0.5"], r"--kappa: controller 'cc'"),
    ("human-beta", ["point", "--controller", "human", "--beta", "0.5"], r"--beta: controller 'human' has no parameter beta"),
    ("human-beta-b", ["point", "--controller", "human", "--beta-b", "0.1"], r"--beta-b: controller 'human'"),
    ("human-sigma", ["point", "--controller", "human", "--sigma", "0.5"], r"--sigma: controller 'human'"),
    ("chart-acc-beta-b", ["chart", "--controller", "acc", "--beta-b", "0.1", *OUT], r"--beta-b: controller 'acc'"),
    ("chart-axis-given", ["chart", "--plane", "beta,alpha", "--alpha", "0.2", *OUT], r"--alpha: alpha is an axis of the chart"),
    ("chart-plane-not-acc", ["chart", "--controller", "acc", "--plane", "beta,beta_b", *OUT], r"beta_b.*controller 'acc' has no such"),
    ("chart-plane-twice", ["chart", "--plane", "beta,beta", *OUT], r"--plane = 'beta,beta': must be two different"),
    ("chart-plane-one", ["chart", "--plane", "beta", *OUT], r"--plane = 'beta'"),
    ("preset-unused-param", ["preset", "fig7", "--beta-b", "0.3", *OUT], r"--beta-b: applies to no panel of preset fig7"),
    ("preset-unknown", ["preset", "fig9", *OUT], r"preset = 'fig9': must be one of fig7, fig8"),
    ("unknown-controller", ["point", "--controller", "nope"], r"controller = 'nope': must be one of acc, atc"),
    ("unknown-flag", ["point", "--bogus", "1"], r"unrecognized arguments: --bogus"),
    # issue 12: chart windows, rings, registered laws
    ("x-without-y", ["chart", "--x", "beta=0:1:0.1", *OUT], r"--x, --y: give both"),
    ("x-malformed", ["chart", "--x", "beta=0:1", "--y", "alpha=0:1:0.1", *OUT], r"--x = 'beta=0:1': must be NAME=LO:HI:STEP"),
    ("x-unknown", ["chart", "--x", "nope=0:1:0.1", "--y", "alpha=0:1:0.1", *OUT], r"--x = 'nope=0:1:0.1': unknown parameter"),
    ("x-out-of-bounds", ["chart", "--x", "beta=-20:1:0.1", "--y", "alpha=0:1:0.1", *OUT], r"--x = .*beta must lie in \[-10, 10\]"),
    ("x-too-fine", ["chart", "--x", "beta=0:2:0.0001", "--y", "alpha=0:1:0.1", *OUT], r"--x = .*20001 points; must be 2 to 1001"),
    ("x-reversed", ["chart", "--x", "beta=1:0:0.1", "--y", "alpha=0:1:0.1", *OUT], r"--x = .*LO < HI"),
    ("y-nan-step", ["chart", "--x", "beta=0:1:0.1", "--y", "alpha=0:1:nan", *OUT], r"--y = .*finite"),
    ("x-with-plane", ["chart", "--x", "beta=0:1:0.1", "--y", "alpha=0:1:0.1", "--plane", "beta,alpha", *OUT], r"--plane: not with --x/--y"),
    ("x-not-of-law", ["chart", "--controller", "ccc", "--x", "beta_b=0:1:0.1", "--y", "alpha=0:1:0.1", *OUT], r"plane parameter 'beta_b': controller 'ccc'"),
    ("ccc-beta-b", ["point", "--controller", "ccc", "--beta-b", "0.1"], r"--beta-b: controller 'ccc' has no parameter beta_b"),
    ("ring-straight-scenario", ["chart", "--scenario", "fig1c", "--ring", *OUT], r"--ring: the scenario is on a straight road"),
    ("scenario-with-N", ["chart", "--scenario", "fig1c", "--N", "3", *OUT], r"--N: with --scenario only the scenario's own N = 10"),
    # issue 9: acceleration feedback gamma (only ACC, ATC, CCC; [0, 1] s as in the simulation)
    ("gamma-negative", ["point", "--controller", "acc", "--gamma", "-0.1"], r"--gamma = '-0\.1': must be a finite number in \[0, 1\] s"),
    ("gamma-huge", ["point", "--controller", "atc", "--gamma", "1.5"], r"--gamma = '1\.5'.*\[0, 1\] s"),
    ("gamma-nan", ["chart", "--gamma", "nan", *OUT], r"--gamma = 'nan'"),
    ("tc-gamma", ["point", "--controller", "tc", "--gamma", "0.2"], r"--gamma: controller 'tc' has no parameter gamma"),
    ("human-gamma", ["point", "--controller", "human", "--gamma", "0.2"], r"--gamma: controller 'human'"),
    ("idm-gamma", ["point", "--controller", "idm", "--gamma", "0.2"], r"--gamma: controller 'idm' has no parameter gamma"),
    ("pi-gamma", ["point", "--controller", "pi_saturation", "--gamma", "0.2"], r"--gamma: controller 'pi_saturation'"),
    ("gamma-ring-neutral-unstable", ["point", "--scenario", "ring-gamma1.toml"], r"neutral part is not stable"),
    ("scenario-gamma-on-ovm-ring", ["point", "--scenario", "ring-human", "--gamma", "0.2"], r"'gamma' applies to AV/CAV"),
    # section 5: delays and other numbers out of range, NaN, inf
    ("tau-negative", ["point", "--tau", "-1"], r"--tau = '-1': must be a finite number in \[0, 5\] s"),
    ("sigma-negative", ["point", "--sigma", "-0.1"], r"--sigma = '-0.1': must be a finite number in \[0, 5\] s"),
    ("tau-huge", ["point", "--controller", "human", "--tau", "1e9"], r"--tau = '1e9'.*\[0, 5\] s"),
    ("alpha-nan", ["point", "--alpha", "nan"], r"--alpha = 'nan': must be a finite number in \[-10, 10\] 1/s"),
    ("beta-inf", ["point", "--beta", "inf"], r"--beta = 'inf'"),
    ("beta-b-huge", ["point", "--beta-b=-1e308"], r"--beta-b = '-1e308'"),
    ("alpha-h-text", ["point", "--alpha-h", "fast"], r"--alpha-h = 'fast': must be a number"),
    ("kappa-negative", ["point", "--kappa", "-0.1"], r"--kappa = '-0.1'.*\[0, 10\] 1/s"),
    ("kappa-h-chart-nan", ["chart", "--kappa-h", "nan", *OUT], r"--kappa-h = 'nan'"),
    ("omega-zero", ["point", "--omega", "0"], r"--omega = '0'.*\(0, 100\] rad/s"),
    ("omega-nan", ["point", "--omega", "0.5", "nan"], r"--omega = 'nan'"),
    ("omega-max-huge", ["point", "--omega-max", "1e9"], r"--omega-max = '1e9'"),
    ("omega-range", ["point", "--omega-min", "3", "--omega-max", "1"], r"omega range \[3\.0, 1\.0\]"),
    ("chart-omega-max-zero", ["chart", "--omega-max", "0", *OUT], r"--omega-max = '0'"),
    # section 3: sizes
    ("N-huge", ["point", "--N", "100000"], r"--N = '100000': must be an integer in \[0, 100\]"),
    ("N-fraction", ["point", "--N", "2.5"], r"--N = '2\.5'"),
    ("N-negative", ["point", "--N", "-2"], r"--N = '-2'"),
    ("N-inf", ["point", "--N", "inf"], r"--N = 'inf'"),
    ("chart-N-huge", ["chart", "--N", "0", "100000", *OUT], r"--N = '100000'"),
    ("chart-N-many", ["chart", "--N", *map(str, range(21)), *OUT], r"--N: 21 values; at most 20"),
    ("chart-N-twice", ["chart", "--N", "1", "1", *OUT], r"--N = 1: given twice"),
    ("size-huge", ["chart", "--size", "1000000", *OUT], r"--size = '1000000': must be an integer in \[2, 1001\]"),
    ("size-one", ["chart", "--size", "1", *OUT], r"--size = '1'"),
    ("size-fraction", ["chart", "--size", "10.5", *OUT], r"--size = '10\.5'"),
    ("preset-size-huge", ["preset", "fig8", "--size", "5000", *OUT], r"--size = '5000'"),
    ("omega-count", ["point", "--omega", *(["0.5"] * 1001)], r"--omega: 1001 values; at most 1000"),
    ("scenario-too-big", ["point", "--scenario", "big.toml"], r"--scenario big\.toml: 150 vehicles to analyse; at most 101"),
    # scenarios
    ("scenario-missing", ["point", "--scenario", "nosuch.toml"], r"--scenario nosuch\.toml"),
    ("scenario-garbage", ["point", "--scenario", "garbage.toml"], r"--scenario garbage\.toml"),
    ("scenario-param-absent", ["point", "--scenario", "ring-human", "--beta", "0.5"], r"'beta' applies to AV/CAV"),
    ("scenario-chart-missing", ["chart", "--scenario", "nosuch.toml", *OUT], r"--scenario nosuch\.toml"),
    # section 2: output locations, checked before computing
    ("out-is-file", ["chart", "--out", "a_file"], r"--out 'a_file': is an existing file"),
    ("out-under-file", ["chart", "--out", "a_file/sub"], r"--out 'a_file/sub': .*a_file' is a file"),
    ("out-under-proc-file", ["chart", "--out", "/proc/version/x"], r"--out '/proc/version/x'"),
    ("out-entry-is-folder", ["chart", "--out", "old_dirs"], r"--out 'old_dirs': .*chart\.png' exists and is not a regular file"),
    ("plot-is-file", ["point", "--plot", "a_file"], r"--plot 'a_file': is an existing file"),
    ("plot-under-file", ["point", "--plot", "a_file/figs"], r"--plot 'a_file/figs'"),
    ("preset-out-is-file", ["preset", "fig7", "--out", "a_file"], r"--out 'a_file'"),
    ("bad-input-with-new-out", ["chart", "--size", "0", "--out", "deep/er/new"], r"--size = '0'"),
]


@pytest.mark.parametrize("args,pattern", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_refused(workdir, args, pattern):
    (workdir / "old_dirs" / "chart.png").mkdir(parents=True)        # a folder where a chart file must go
    assert_refused("analysis", args, pattern, workdir)
    assert not leftovers(workdir)


def test_unwritable_plot_folder_is_one_line_and_nothing_written(workdir):
    # /proc passes the writability check (root) but mkdir fails: found only when writing, still one line
    before = snapshot(workdir)
    result = run("analysis", "point", "--controller", "acc", "--plot", "/proc/analysis-figs", cwd=workdir)
    assert_one_line(result, r"--plot '/proc/analysis-figs': cannot be written")
    assert snapshot(workdir) == before and not Path("/proc/analysis-figs").exists()


def test_a_chart_writes_exactly_its_file_set(workdir):
    result = run("analysis", "chart", "--size", "5", "--out", "new/chart", cwd=workdir)
    assert result.returncode == 0 and result.stderr == "", result.stderr
    assert {p.name for p in (workdir / "new" / "chart").iterdir()} == CHART_FILES
    assert sorted(result.stdout.split()) == sorted(str(Path("new/chart") / n) for n in CHART_FILES)
    assert not leftovers(workdir)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("out", ["new/chart", "old"])
def test_interrupted_chart_leaves_nothing(workdir, sig, out):
    # a 401 x 401 chart of three panels takes well over ten CPU seconds; the signal comes once the CLI has used
    # more CPU than three start-ups (it is computing: harness.working), and it stops then (no hang)
    before = snapshot(workdir)
    result = interrupt("analysis", ["chart", "--size", "401", "--N", "0", "1", "2", "--out", out], workdir, sig)
    assert_one_line(result, r"^python -m sumo_vring\.analysis: interrupted: nothing written$", EXIT_FOR[sig])
    assert result.stdout == ""
    assert snapshot(workdir) == before                       # no new folder, no temp file, old chart intact
    assert not leftovers(workdir)
    assert not (workdir / "new").exists()


def test_signal_while_writing_is_all_or_nothing(workdir):
    # in-process: a SIGTERM raised while the third file of the set is being written leaves no file at all
    from sumo_vring.analysis import output
    from sumo_vring.core.errors import Terminated

    files = output.FileSet(workdir / "set", ["a.txt", "b.txt", "c.txt", "d.txt"])

    def boom(tmp):
        raise Terminated()

    with pytest.raises(Terminated):
        files.write({"a.txt": lambda t: Path(t).write_text("a"), "b.txt": lambda t: Path(t).write_text("b"),
                     "c.txt": boom, "d.txt": lambda t: Path(t).write_text("d")})
    assert not (workdir / "set").exists() and files.kept() == "nothing written"
    written = files.write({n: (lambda t, n=n: Path(t).write_text(n)) for n in files.names})
    assert sorted(os.listdir(workdir / "set")) == files.names and len(written) == 4
    assert files.kept() == f"all 4 files had been written to {workdir / 'set'}"


def test_concurrent_charts_into_one_out_never_mix(tmp_path):
    """Two chart commands of different resolution into the same --out at once: both succeed, and the files
    left are one complete set (the csv and the npz of the same run)."""
    import subprocess

    import numpy as np
    from harness import command
    for _ in range(3):
        procs = [subprocess.Popen(command("analysis", "chart", "--controller", "acc", "--N", "1", "--size", str(size),
                                          "--out", "out"), cwd=tmp_path, stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True) for size in (21, 31)]
        results = [p.communicate(timeout=HANG) + (p.returncode,) for p in procs]
        assert all(code == 0 for *_, code in results), results
        npz = np.load(tmp_path / "out/chart_acc_beta-alpha_N1.npz")
        rows = (tmp_path / "out/chart_acc_beta-alpha_N1.csv").read_text().strip().splitlines()
        assert len(rows) - 1 == npz["classes"].size        # one row per pixel: the same run's csv and npz
        assert not [p.name for p in (tmp_path / "out").iterdir() if p.name.startswith(".")]
