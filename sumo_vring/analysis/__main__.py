"""CLI: ``python -m sumo_vring.analysis {chart,point,preset} ...``

  chart  --controller acc --plane beta,alpha --N 0 1 2 3 4 [--scenario FILE] [--size 201] --out DIR
  point  --controller atc --alpha 0.4 --beta 0.5 --beta-b 0.2 --N 10 [--omega W ...] [--plot DIR]  -> JSON
  preset fig7|fig8 --out DIR [--size 201]

One door (:func:`sumo_vring.analysis.laws.law_chain`): every registered law (and ``human``, a human driver as
the ego) is a --controller, each of its parameters a flag and a chart axis (a list gain as a whole,
``--betas 0.5,0.3``, or by index as an axis, ``--x "betas[1]=-1:1:0.01"``). ``--values paper`` (the default
for acc, atc, tc, cc, human) takes the Appendix table's chart row kappa_H = 0.7, kappa = 0.6 1/s, ``--values
law`` (the default for every other law) the laws' own gradients at v* = 20 m/s. ``--scenario`` analyses a
scenario's own chain instead (its laws, its N); flags then set every AV/CAV's (or HV/CHV's) parameter.

Exit codes (:mod:`sumo_vring.core.cli_common`): 0 ok; 2 bad input: one line on stderr naming the flag and the
allowed values, checked before anything is computed, nothing written; 130 Ctrl-C, 143 SIGTERM: one line,
nothing written (a command's files are renamed into place together at the very end, see
:mod:`sumo_vring.analysis.output`).

Input checked (bounds in :mod:`sumo_vring.analysis.params`): every number finite and within its bound; a
parameter flag the controller does not have (``--beta-b`` with ACC, ``--alpha`` with TC/CC, ``--beta`` with
a human ego, ``--gamma`` (acceleration feedback [s], in [0, 1] as in controllers/validate.py) with anything but
ACC, ATC, CCC ...) or that is an axis of the chart is an error; a ring whose neutral part is not stable
(every vehicle gamma = 1) is refused by ``point``; N in [0, 100]; at most 20 values of N per
chart; --size in [2, 1001]; frequencies in (0, 100] rad/s; at most 1000 --omega values; a --scenario of at
most 101 vehicles besides the lead, with neither --controller, --ring, --values nor an --N other than its own;
--out / --plot must be (or be creatable as) a writable folder.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from sumo_vring.analysis.errors import AnalysisError
from sumo_vring.analysis.params import (BOUNDS, N_MAX, N_VALUES_MAX, OMEGA_BOUND, OMEGA_MAX, OMEGAS_MAX, SIZE_MAX,
                                        Bound, check_n, check_value)
from sumo_vring.core.cli_common import run_command

PROG = "python -m sumo_vring.analysis"
COMMANDS = ("chart", "point", "preset")
_FREQ = Bound(0.0, OMEGA_BOUND, lo_open=True, unit="rad/s")
_FREQ_MIN = Bound(0.0, OMEGA_BOUND, unit="rad/s")
#: the paper's chart parameters first (the order of the flags in --help), then every other law's
FIRST = ("alpha", "beta", "beta_b", "sigma", "kappa", "alpha_h", "beta_h", "tau", "kappa_h", "gamma")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2 (through run_command)
        sub = self.prog[len(PROG):].strip()
        raise AnalysisError(f"{sub + ': ' if sub else ''}{message}")


def flag(name: str) -> str:
    return f"--{name.replace('_', '-')}"


def all_parameters() -> tuple[str, ...]:
    """Every parameter name of every law :func:`laws.law_chain` takes (the flags)."""
    import sumo_vring.analysis.laws as laws
    out = list(FIRST)
    for name in laws.names():
        out += [p for p in laws.parameters(name) if p not in out]
    return tuple(out)


def _number(field: str, text: str, key: str) -> float:
    from sumo_vring.analysis.laws import bound_of
    b = bound_of(key)
    if b is not None:
        return check_value(field, text, b)
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise AnalysisError(f"{field} = {text!r}: must be a number") from None
    if not math.isfinite(v):
        raise AnalysisError(f"{field} = {text!r}: must be a finite number")
    return v


def _given(args) -> dict[str, str]:
    """The parameters given on the command line (name -> text)."""
    return {name: getattr(args, name) for name in all_parameters() if getattr(args, name, None) is not None}


def _values(args) -> dict[str, object]:
    """The given parameters, each checked against its bound (a list gain: 'x,y,...', each entry)."""
    out: dict[str, object] = {}
    for name, text in _given(args).items():
        if name in ("betas", "betas_behind") or (name == "beta_b" and "," in str(text)):   # ATC_multi
            parts = [t for t in str(text).split(",")]
            out[name] = tuple(_number(f"{flag(name)}[{i}]", t.strip(), name) for i, t in enumerate(parts))
        else:
            out[name] = _number(flag(name), text, name)
    return out


def _check_has(controller: str, values, plane=()) -> None:
    from sumo_vring.analysis.laws import parameters
    uses = parameters(controller)
    for name in values:
        if name not in uses:
            raise AnalysisError(f"{flag(name)}: controller {controller!r} has no parameter {name}; "
                                f"it has {', '.join(uses)}")
        if name in plane:
            raise AnalysisError(f"{flag(name)}: {name} is an axis of the chart (--plane {','.join(plane)}); "
                                f"give only the other parameters")


def _n(text, field: str = "--N") -> int:
    try:
        v = float(text)
        return check_n(v, field)
    except (TypeError, ValueError):      # AnalysisError is a ValueError
        raise AnalysisError(f"{field} = {text!r}: must be an integer in [0, {N_MAX}]") from None


def _ns(values: list[str]) -> list[int]:
    if len(values) > N_VALUES_MAX:
        raise AnalysisError(f"--N: {len(values)} values; at most {N_VALUES_MAX} per chart")
    ns = [_n(v) for v in values]
    for n in ns:
        if ns.count(n) > 1:
            raise AnalysisError(f"--N = {n}: given twice")
    return ns


def _size(text) -> int:
    try:
        v = float(text)
    except (TypeError, ValueError):
        v = float("nan")
    if not (v == v and v == int(v) and 2 <= v <= SIZE_MAX):
        raise AnalysisError(f"--size = {text!r}: must be an integer in [2, {SIZE_MAX}]")
    return int(v)


def _controller(name) -> str:
    from sumo_vring.analysis.laws import names
    if name not in names():
        raise AnalysisError(f"--controller = {name!r}: must be one of {', '.join(names())}")
    return name


def _preset_values(controller: str, choice: str | None) -> dict[str, float]:
    """--values: 'paper' (laws.PAPER_CHART) or 'law' (none: the laws' own gradients); default by law."""
    from sumo_vring.analysis.laws import PAPER_LAWS, paper_chart
    if choice is None:
        choice = "paper" if controller in PAPER_LAWS else "law"
    return paper_chart(controller) if choice == "paper" else {}


def _scenario(path: str):
    from sumo_vring.analysis.scenario_link import load
    if not path.strip():
        raise AnalysisError(f"--scenario {path!r}: must name a preset or a scenario file")
    sc = load(path)
    count = sum(1 for v in sc.vehicles if v.role != "lead")
    if count > N_MAX + 1:
        raise AnalysisError(f"--scenario {path}: {count} vehicles to analyse; at most {N_MAX + 1} (besides the lead)")
    return sc


def _scenario_alone(args, command: str) -> None:
    """--scenario brings its own laws, network and gradients."""
    for given, name in ((args.controller, "--controller"), (args.values, "--values"),
                        (getattr(args, "cavs", None), "--cavs")):
        if given is not None:
            raise AnalysisError(f"{name}: not with --scenario (a scenario {command} uses the scenario's laws)")


def _own_n(sc, given, path: str) -> None:
    """--N with --scenario: only the scenario's own N (vehicles behind its first AV/CAV)."""
    if not given:
        return
    from sumo_vring.analysis.scenario_link import ego_index
    i = ego_index(sc)
    if i is None:
        raise AnalysisError(f"--N: not with --scenario {path} (it has no AV/CAV; its vehicles are the chain)")
    own = sum(1 for v in sc.vehicles if v.role != "lead") - 1 - i
    if given != [own]:
        raise AnalysisError(f"--N: with --scenario only the scenario's own N = {own} (vehicles behind its ego)")


def _cavs(args, ns) -> int:
    """--cavs K: K egos on the ring, each with its N humans; K (N + 1) <= N_MAX + 1 vehicles."""
    if args.cavs is None:
        return 1
    try:
        k = float(args.cavs)
    except (TypeError, ValueError):
        k = float("nan")
    if not (k == k and k == int(k) and k >= 1):
        raise AnalysisError(f"--cavs = {args.cavs!r}: must be an integer >= 1")
    if not args.ring:
        raise AnalysisError("--cavs: only with --ring (K egos evenly around a ring)")
    k = int(k)
    for n in ns:
        if k * (n + 1) > N_MAX + 1:
            raise AnalysisError(f"--cavs = {k}: with N = {n} the ring has {k * (n + 1)} vehicles; at most "
                                f"{N_MAX + 1}")
    return k


def _axis(text: str, flag_name: str):
    """--x / --y NAME=LO:HI:STEP -> (name, values); at most SIZE_MAX points, LO < HI, STEP > 0."""
    import numpy as np
    from sumo_vring.analysis.laws import bound_of, split_key
    try:
        name, rng = text.split("=", 1)
        lo, hi, step = (float(v) for v in rng.split(":"))
    except ValueError:
        raise AnalysisError(f"{flag_name} = {text!r}: must be NAME=LO:HI:STEP, e.g. beta=-1:2:0.01") from None
    name = name.strip()
    if split_key(name)[0] not in all_parameters():
        raise AnalysisError(f"{flag_name} = {text!r}: unknown parameter {name!r}; one of "
                            f"{', '.join(all_parameters())} (a list gain by index: betas[1])")
    if not all(np.isfinite(v) for v in (lo, hi, step)) or not (lo < hi and step > 0):
        raise AnalysisError(f"{flag_name} = {text!r}: needs finite LO < HI and STEP > 0")
    b = bound_of(name)
    if b is not None and not (b.holds(lo) and b.holds(hi)):
        raise AnalysisError(f"{flag_name} = {text!r}: {name} must lie in {b.text()}")
    count = int(np.floor((hi - lo) / step + 1e-9)) + 1
    if not 2 <= count <= SIZE_MAX:
        raise AnalysisError(f"{flag_name} = {text!r}: {count} points; must be 2 to {SIZE_MAX}")
    return name, lo + step * np.arange(count)


def _plot_files(args):
    if args.plot is None:
        return None
    from sumo_vring.analysis.output import FileSet
    from sumo_vring.analysis.plots import FORMATS
    return FileSet(args.plot, [f"{stem}.{ext}" for stem in ("roots", "gain") for ext in FORMATS], "--plot")


# ---- point ------------------------------------------------------------------------------------------------

def cmd_point(args):
    """(files, system, title, ego link, omegas, (omega_min, omega_max)): everything checked, nothing computed."""
    from sumo_vring.analysis.stability import check_omega_range
    if len(args.omega) > OMEGAS_MAX:
        raise AnalysisError(f"--omega: {len(args.omega)} values; at most {OMEGAS_MAX}")
    omegas = [check_value("--omega", w, _FREQ) for w in args.omega]
    wmin = check_value("--omega-min", args.omega_min, _FREQ_MIN)
    wmax = check_value("--omega-max", args.omega_max, _FREQ)
    check_omega_range(wmin, wmax)
    files = _plot_files(args)
    values = _values(args)
    if args.scenario is not None:
        from sumo_vring.analysis.scenario_link import ego_index, scenario_chain
        _scenario_alone(args, "point")
        if args.ring:
            raise AnalysisError("--ring: not with --scenario (the scenario's network says whether it is a ring)")
        sc = _scenario(args.scenario)
        _own_n(sc, None if args.N is None else [_n(args.N)], args.scenario)
        chain = scenario_chain(sc, values)
        i = ego_index(sc)
        ego = None if i is None else chain.links[i]
        title = Path(args.scenario).stem
    else:
        from sumo_vring.analysis.laws import law_chain
        controller = _controller(args.controller or "atc")
        _check_has(controller, values)
        n = _n(args.N if args.N is not None else "0")
        cavs = _cavs(args, [n])
        chain = law_chain(controller, n, {**_preset_values(controller, args.values), **values}, bool(args.ring),
                          cavs=cavs)
        ego = chain.ego
        title = f"{controller.upper()}, N = {n}{' (ring)' if chain.ring else ''}{f', {cavs} egos' if cavs > 1 else ''}"
    if chain.ring and files is not None:     # no G: roots only
        files = type(files)(files.out, [nm for nm in files.names if nm.startswith("roots.")], "--plot")
    return files, chain, title, ego, omegas, (wmin, wmax)


def run_point(args, state) -> int:
    from sumo_vring.analysis.stability import analyse, curves
    files, chain, title, ego, omegas, (wmin, wmax) = cmd_point(args)
    state["files"] = files
    res = analyse(chain, omegas, wmax, wmin)
    if files is not None:
        import sumo_vring.analysis.plots as plots
        figs = plots.point_figures(curves(chain, wmin, wmax), title)
        try:
            files.write({name: (lambda tmp, fig=figs[name.split(".")[0]]: plots.write_figure(fig, tmp))
                         for name in files.names})
        finally:
            for fig in figs.values():
                plots.close(fig)
    d = res.to_dict()
    out = {k: d[k] for k in ("max_gain", "omega_peak", "gain", "rightmost_root", "plant_stable", "string_stable",
                             "low_frequency_index")}
    out["predecessor_gain"] = _predecessor_gain(ego, omegas)
    print(json.dumps(out, allow_nan=False))
    return 0


def _predecessor_gain(ego, omegas):
    """|T_0m(i omega)| of the ego for m = 1..M (nearest vehicle ahead first) at each --omega (with --scenario:
    its first AV/CAV; None if it has none); non-finite values null."""
    if ego is None:
        return None
    import numpy as np
    from sumo_vring.analysis.transfer import predecessor_tfs
    w = np.asarray(omegas, dtype=float)
    return [[float(x) if np.isfinite(x) else None for x in np.abs(t)] for t in predecessor_tfs(ego, 1j * w)]


# ---- chart and preset -------------------------------------------------------------------------------------

def _tag(stem: str, pn) -> str:
    return f"{stem}_{pn.controller}_{pn.plane[0]}-{pn.plane[1]}_N{pn.n}"


def _panel(pn, values: dict, xs, ys, omega_max: float, ring: bool = False, curves: bool = True, cavs: int = 1):
    """(grid, boundary curves) of one panel of law pn.controller with the fixed ``values``."""
    from sumo_vring.analysis.boundaries import boundaries
    from sumo_vring.analysis.charts import classify, grid_values
    from sumo_vring.analysis.laws import PAPER_LAWS, law_chain, symbols
    chain = law_chain(pn.controller, pn.n, {**values, **grid_values(pn.plane, xs, ys)}, ring, cavs=cavs)
    grid = classify(chain, pn.plane, xs, ys, omega_max)
    drawn = []
    if curves and not ring and pn.controller in PAPER_LAWS:   # (the Appendix's curves: one ego, straight)
        drawn = boundaries(pn.controller, pn.plane, symbols(pn.controller, values), pn.n, (xs[0], xs[-1]),
                           (ys[0], ys[-1]), omega_max)
    return grid, drawn


def _grid_writers(rows, stem: str) -> dict:
    out = {}
    for row in rows:
        for pn, grid, _ in row:
            out[f"{_tag(stem, pn)}.npz"] = grid.write_npz
            out[f"{_tag(stem, pn)}.csv"] = grid.write_csv
    return out


def _figure_writers(fig, stem: str) -> dict:
    import sumo_vring.analysis.plots as plots
    return {f"{stem}.{ext}": (lambda tmp: plots.write_figure(fig, tmp)) for ext in plots.FORMATS}


def _write(files, writers, figures) -> list[str]:
    import sumo_vring.analysis.plots as plots
    try:
        return files.write(writers)
    finally:
        for fig in figures:
            plots.close(fig)


def cmd_chart(args, state) -> int:
    import numpy as np
    from sumo_vring.analysis.laws import parameters, split_key
    from sumo_vring.analysis.output import FileSet
    from sumo_vring.analysis.presets import Panel, plane_range
    sc = probe = None
    if args.scenario is not None:
        _scenario_alone(args, "chart")
        sc = _scenario(args.scenario)
        from sumo_vring.analysis.scenario_link import scenario_ego_chain
        controller, probe = scenario_ego_chain(sc)
        ns = [probe.n]
        if args.N and _ns(args.N) != ns:
            raise AnalysisError(f"--N: with --scenario only the scenario's own N = {probe.n} (vehicles behind "
                                f"its ego)")
        if args.ring and not probe.ring:
            raise AnalysisError("--ring: the scenario is on a straight road; a ring scenario charts as a ring")
    else:
        ns = _ns(args.N or ["0"])
        controller = _controller(args.controller or "acc")
    if (args.x is None) != (args.y is None):
        raise AnalysisError("--x, --y: give both (NAME=LO:HI:STEP each) or neither")
    if args.x is not None:
        if args.plane is not None or args.size is not None:
            raise AnalysisError(f"{'--plane' if args.plane is not None else '--size'}: not with --x/--y "
                                f"(they set the axes and the resolution)")
        (xn, xs), (yn, ys) = _axis(args.x, "--x"), _axis(args.y, "--y")
        plane = (xn, yn)
    else:
        plane = tuple(s.strip() for s in (args.plane or "beta,alpha").split(","))
        size = _size(args.size or "201")
    uses = parameters(controller)
    if len(plane) != 2 or plane[0] == plane[1]:
        raise AnalysisError(f"--{'x/--y' if args.x else 'plane'} = {','.join(plane)!r}: must be two different "
                            f"parameter names 'x,y' of {', '.join(uses)}")
    for name in plane:
        if split_key(name)[0] not in uses:
            raise AnalysisError(f"--{'x/--y' if args.x else 'plane'} {','.join(plane)}: plane parameter {name!r}: "
                                f"controller {controller!r} has no such parameter; allowed: {', '.join(uses)}")
    if args.x is None:
        xs, ys = (np.linspace(*plane_range(name), size) for name in plane)
    values = _values(args)
    _check_has(controller, values, plane)
    ring = bool(args.ring) or (probe is not None and probe.ring)
    cavs = 1 if sc is not None else _cavs(args, ns)
    wmax = check_value("--omega-max", args.omega_max, _FREQ)
    panels = [Panel(controller, plane, n) for n in ns]
    from sumo_vring.analysis.plots import FORMATS
    names = [f"{_tag('chart', pn)}.{ext}" for pn in panels for ext in ("npz", "csv")]
    files = FileSet(args.out, names + [f"chart.{ext}" for ext in FORMATS])
    state["files"] = files
    row = []
    if sc is not None:
        from sumo_vring.analysis.charts import classify, grid_values
        from sumo_vring.analysis.scenario_link import scenario_ego_chain
        chain = scenario_ego_chain(sc, {**values, **grid_values(plane, xs, ys)})[1]
        row.append((panels[0], classify(chain, plane, xs, ys, wmax), []))
    else:
        fixed = {**_preset_values(controller, args.values), **values}
        for pn in panels:
            row.append((pn, *_panel(pn, fixed, xs, ys, wmax, ring, cavs=cavs)))
    rows = [row]
    import sumo_vring.analysis.plots as plots
    fig = plots.chart_figure([[(g, c) for _, g, c in row] for row in rows])
    written = _write(files, {**_grid_writers(rows, "chart"), **_figure_writers(fig, "chart")}, [fig])
    print("\n".join(written))
    return 0


def _preset_params(pre, args) -> dict:
    """The given parameters: each applies to every panel whose controller has it and where it is neither an
    axis nor fixed by the preset; one that applies to no panel is an error."""
    from sumo_vring.analysis.laws import parameters
    values = _values(args)
    for name in values:
        if not any(name in parameters(pn.controller) and name not in pn.plane and name not in dict(pn.fixed)
                   for row in pre.rows for pn in row):
            raise AnalysisError(f"{flag(name)}: applies to no panel of preset {pre.name} (each panel's "
                                f"controller lacks it, has it as an axis or fixes it)")
    return values


def _mine(pn, values: dict) -> dict:
    from sumo_vring.analysis.laws import parameters
    return {k: v for k, v in values.items() if k in parameters(pn.controller) and k not in pn.plane}


def _preset_points(pre, values: dict):
    """The preset's marked points (on its first panel): (report, [(ChartPoint, PointCurves)])."""
    from sumo_vring.analysis.laws import law_chain
    from sumo_vring.analysis.stability import analyse, curves
    pn = pre.rows[0][0]
    report, drawn = {}, []
    for pt in pre.points:
        chain = law_chain(pn.controller, pn.n, {**pn.values(_mine(pn, values)), pn.plane[0]: pt.x, pn.plane[1]: pt.y})
        res = analyse(chain)
        if res.regime != pt.regime:   # only with parameters changed on the command line
            print(f"warning: point {pt.letter} is {res.regime!r}, not {pt.regime!r} as in the paper",
                  file=sys.stderr)
        d = res.to_dict()
        report[pt.letter] = {pn.plane[0]: pt.x, pn.plane[1]: pt.y, "regime": res.regime, "expected": pt.regime,
                             **{k: d[k] for k in ("max_gain", "omega_peak", "rightmost_root", "plant_stable",
                                                  "string_stable", "low_frequency_index")}}
        drawn.append((pt, curves(chain)))
    return report, drawn


def cmd_preset(args, state) -> int:
    import numpy as np
    import sumo_vring.analysis.plots as plots
    from sumo_vring.analysis.output import FileSet
    from sumo_vring.analysis.presets import GRID, PRESETS
    if args.name not in PRESETS:
        raise AnalysisError(f"preset = {args.name!r}: must be one of {', '.join(PRESETS)}")
    pre = PRESETS[args.name]
    size = _size(args.size) if args.size is not None else GRID
    values = _preset_params(pre, args)
    names = [f"{_tag(pre.name, pn)}.{ext}" for row in pre.rows for pn in row for ext in ("npz", "csv")]
    names += [f"{pre.name}.{ext}" for ext in plots.FORMATS]
    if pre.points:
        names.append(f"{pre.name}_points.json")
    files = FileSet(args.out, names)
    state["files"] = files
    rows = []
    for row in pre.rows:
        drawn = []
        for pn in row:
            xlim, ylim = pn.limits()
            grid, curves = _panel(pn, pn.values(_mine(pn, values)), np.linspace(*xlim, size),
                                  np.linspace(*ylim, size), OMEGA_MAX)
            drawn.append((pn, grid, curves))
        rows.append(drawn)
    writers = _grid_writers(rows, pre.name)
    if pre.points:
        report, drawn = _preset_points(pre, values)
        _, grid, curves = rows[0][0]
        fig = plots.fig7_figure(grid, curves, drawn)
        text = json.dumps(report, indent=1, allow_nan=False) + "\n"
        writers[f"{pre.name}_points.json"] = lambda tmp: Path(tmp).write_text(text)
    else:
        fig = plots.chart_figure([[(g, c) for _, g, c in row] for row in rows])
    written = _write(files, {**writers, **_figure_writers(fig, pre.name)}, [fig])
    print("\n".join(written))
    return 0


# ---- parser -----------------------------------------------------------------------------------------------

def _bound_text(name: str) -> str:
    b = BOUNDS.get(name)
    if name in ("betas", "betas_behind"):
        return f"a list 'x,y,...', each in {b.text()}"
    return f"in {b.text()}" if b is not None else "within the law's own bound (controllers/validate.py)"


def _add_params(ap: argparse.ArgumentParser) -> None:
    for name in all_parameters():
        ap.add_argument(flag(name), dest=name, default=None, metavar="X",
                        help=f"{name} {_bound_text(name)} (default: the law's, the Appendix table)")


def _controllers_help() -> str:
    from sumo_vring.analysis.laws import names, parameters
    return "; ".join(f"{c}: {', '.join(parameters(c))}" for c in names())


LIMITS_HELP = (f"Limits: N in [0, {N_MAX}]; gains in {BOUNDS['alpha'].text()}, delays in {BOUNDS['tau'].text()}, "
               f"kappa, kappa_h in {BOUNDS['kappa'].text()}; gamma (acceleration feedback of acc, atc, ccc) in "
               f"{BOUNDS['gamma'].text()}; frequencies in {_FREQ.text()}. "
               f"Bad input: one line, exit 2, nothing written. Ctrl-C: exit 130, SIGTERM: 143, nothing written.")
VALUES_HELP = ("'paper': the Appendix table's chart row kappa_h = 0.7, kappa = 0.6 1/s (default for acc, atc, tc, "
               "cc, human); 'law': the laws' own gradients at v* = 20 m/s (default for every other law)")


def build_parser() -> argparse.ArgumentParser:
    from sumo_vring.analysis.laws import names
    ap = _Parser(prog=PROG, description=__doc__.splitlines()[0], epilog=LIMITS_HELP)
    sub = ap.add_subparsers(dest="cmd", parser_class=_Parser, metavar="{" + ",".join(COMMANDS) + "}")
    controllers = (f"one of {', '.join(names())} (human: a human driver as the ego); the parameters each has: "
                   f"{_controllers_help()}")
    ch = sub.add_parser("chart", help="classification grid + PNG/PDF for each N", epilog=LIMITS_HELP)
    ch.add_argument("--controller", default=None, help=f"{controllers} (default acc)")
    ch.add_argument("--plane", default=None, help="the two axes 'x,y' (default beta,alpha)")
    ch.add_argument("--x", default=None, metavar="NAME=LO:HI:STEP",
                    help="x axis and its window, e.g. beta=-1:2:0.01 or betas[1]=-1:1:0.01 (with --y; instead of "
                         f"--plane/--size; 2 to {SIZE_MAX} points, within the parameter's bounds)")
    ch.add_argument("--y", default=None, metavar="NAME=LO:HI:STEP", help="y axis, e.g. alpha=0:1.5:0.01")
    ch.add_argument("--ring", action="store_true",
                    help="the ego and its N followers on a ring (classes 0 ring unstable, 2 ring stable)")
    ch.add_argument("--cavs", default=None, metavar="K",
                    help="with --ring: K egos evenly around the ring, each followed by its N humans (default 1)")
    ch.add_argument("--N", nargs="+", default=None, help=f"humans behind the ego, in [0, {N_MAX}], "
                                                          f"at most {N_VALUES_MAX} values (default 0)")
    ch.add_argument("--scenario", default=None, help="chart a scenario's own chain (preset name or TOML)")
    ch.add_argument("--values", default=None, choices=("paper", "law"), help=VALUES_HELP)
    ch.add_argument("--out", required=True, metavar="DIR", help="folder of the chart files (created if needed)")
    ch.add_argument("--size", default=None, help=f"points per axis, in [2, {SIZE_MAX}] (default 201)")
    ch.add_argument("--omega-max", dest="omega_max", default=repr(OMEGA_MAX), metavar="W",
                    help=f"string stability on (0, W] rad/s, W in {_FREQ.text()} (default 2 pi)")
    _add_params(ch)
    pt = sub.add_parser("point", help="JSON stability report of one parameter point", epilog=LIMITS_HELP)
    pt.add_argument("--controller", default=None, help=f"{controllers} (default atc)")
    pt.add_argument("--N", default=None, help=f"humans behind the ego, in [0, {N_MAX}] (default 0)")
    pt.add_argument("--omega", nargs="*", default=[], metavar="W",
                    help=f"report |G(i W)| at these frequencies [rad/s], at most {OMEGAS_MAX}")
    pt.add_argument("--omega-min", dest="omega_min", default="0", metavar="W")
    pt.add_argument("--omega-max", dest="omega_max", default=repr(OMEGA_MAX), metavar="W",
                    help=f"string stability on (omega_min, omega_max] rad/s, within {_FREQ_MIN.text()}")
    pt.add_argument("--scenario", default=None,
                    help=f"analyse a scenario's own chain (preset name or TOML; at most {N_MAX + 1} vehicles); "
                         f"parameter flags then apply to every AV/CAV (HV/CHV for alpha_h, beta_h, tau, kappa_h)")
    pt.add_argument("--values", default=None, choices=("paper", "law"), help=VALUES_HELP)
    pt.add_argument("--ring", action="store_true", help="the ego and its N followers on a ring (no G: roots only)")
    pt.add_argument("--cavs", default=None, metavar="K",
                    help="with --ring: K egos evenly around the ring, each followed by its N humans (default 1)")
    pt.add_argument("--plot", default=None, metavar="DIR",
                    help="also write DIR/roots.png|pdf (rightmost roots) and DIR/gain.png|pdf (|G(i w)|)")
    _add_params(pt)
    pr = sub.add_parser("preset", help="regenerate a paper figure (fig7, fig8)", epilog=LIMITS_HELP)
    pr.add_argument("name")
    pr.add_argument("--out", required=True, metavar="DIR")
    pr.add_argument("--size", default=None, help=f"points per axis, in [2, {SIZE_MAX}] (default 201)")
    _add_params(pr)
    ap.set_defaults(func=None)
    ch.set_defaults(func=cmd_chart)
    pt.set_defaults(func=run_point)
    pr.set_defaults(func=cmd_preset)
    return ap


def main(argv: list[str] | None = None) -> int:
    state: dict = {"files": None}

    def body() -> int:
        args = build_parser().parse_args(argv)
        if args.func is None:
            raise AnalysisError(f"a subcommand is required: {', '.join(COMMANDS)} (e.g. {PROG} point --help)")
        return args.func(args, state)

    def kept() -> str:
        return state["files"].kept() if state["files"] is not None else "nothing written"

    return run_command(PROG, body, kept=kept)


if __name__ == "__main__":
    sys.exit(main())
