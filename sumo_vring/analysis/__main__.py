"""CLI: ``python -m sumo_vring.analysis {chart,point,preset} ...``

  chart  --controller acc --plane beta,alpha --N 0 1 2 3 4 [--scenario FILE] [--size 201] --out DIR
  point  --controller atc --alpha 0.4 --beta 0.5 --beta-b 0.2 --N 10 [--omega W ...] [--plot DIR]  -> JSON
  preset fig7|fig8 --out DIR [--size 201]

Exit codes (:mod:`sumo_vring.cli_common`): 0 ok; 2 bad input: one line on stderr naming the flag and the
allowed values, checked before anything is computed, nothing written; 130 Ctrl-C, 143 SIGTERM: one line,
nothing written (a command's files are renamed into place together at the very end, see
:mod:`sumo_vring.analysis.output`).

Input checked (bounds in :mod:`sumo_vring.analysis.params`): every number finite and within its bound; a
parameter flag the controller does not have (``--beta-b`` with ACC, ``--alpha`` with TC/CC, ``--beta`` with
a human ego, ``--gamma`` (acceleration feedback [s], in [0, 1] as in controllers/validate.py) with anything but
ACC, ATC, CCC ...) or that is an axis of the chart is an error; a ring whose neutral part is not stable
(every vehicle gamma = 1) is refused by ``point``; N in [0, 100]; at most 20 values of N per
chart; --size in [2, 1001]; frequencies in (0, 100] rad/s; at most 1000 --omega values; a --scenario of at
most 101 vehicles besides the lead; --out / --plot must be (or be creatable as) a writable folder.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from sumo_vring.analysis.errors import AnalysisError
from sumo_vring.analysis.params import (BOUNDS, CONTROLLERS, N_MAX, N_VALUES_MAX, OMEGA_BOUND, OMEGA_MAX,
                                        OMEGAS_MAX, PARAM_NAMES, SIZE_MAX, USES, Bound, ChainParams,
                                        check_controller, check_n, check_uses, check_value)
from sumo_vring.cli_common import run_command

PROG = "python -m sumo_vring.analysis"
_FREQ = Bound(0.0, OMEGA_BOUND, lo_open=True, unit="rad/s")
_FREQ_MIN = Bound(0.0, OMEGA_BOUND, unit="rad/s")


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2 (through run_command)
        sub = self.prog[len(PROG):].strip()
        raise AnalysisError(f"{sub + ': ' if sub else ''}{message}")


def flag(name: str) -> str:
    return f"--{name.replace('_', '-')}"


def _given(args) -> dict[str, str]:
    """The chain parameters given on the command line (name -> text)."""
    return {name: getattr(args, name) for name in PARAM_NAMES if getattr(args, name, None) is not None}


def _values(args) -> dict[str, float]:
    """The given chain parameters, each checked against its bound."""
    return {name: check_value(flag(name), text, BOUNDS[name]) for name, text in _given(args).items()}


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


def _scenario(path: str):
    from sumo_vring.analysis.scenario_link import load
    if not path.strip():
        raise AnalysisError(f"--scenario {path!r}: must name a preset or a scenario file")
    sc = load(path)
    count = sum(1 for v in sc.vehicles if v.role != "lead")
    if count > N_MAX + 1:
        raise AnalysisError(f"--scenario {path}: {count} vehicles to analyse; at most {N_MAX + 1} (besides the lead)")
    return sc


def _is_law(controller: str) -> bool:
    """A registered law that is not one of the paper's closed-form controllers (linearised: ccc, ctc, idm ...)."""
    from controllers import registry
    return controller not in CONTROLLERS and controller in registry.laws()


def _check_controller(name) -> str:
    from controllers import registry
    if name in CONTROLLERS or name in registry.laws():
        return name
    names = list(CONTROLLERS) + [n for n in registry.laws() if n not in CONTROLLERS]
    raise AnalysisError(f"--controller = {name!r}: must be one of {', '.join(names)}")


def _uses(controller: str) -> tuple[str, ...]:
    if not _is_law(controller):
        return USES[controller]
    from controllers import registry
    from sumo_vring.analysis.laws import HUMAN_PARAMS, law_params
    return law_params(registry.get(controller).cls()) + tuple(HUMAN_PARAMS)


def _law_values(controller: str, args, plane=()) -> dict[str, float]:
    values = _values(args)
    uses = _uses(controller)
    for name in values:
        if name not in uses:
            raise AnalysisError(f"{flag(name)}: controller {controller!r} has no parameter {name}; "
                                f"it has {', '.join(uses)}")
        if name in plane:
            raise AnalysisError(f"{flag(name)}: {name} is an axis of the chart; give only the other parameters")
    return values


def _axis(text: str, flag_name: str):
    """--x / --y NAME=LO:HI:STEP -> (name, values); at most SIZE_MAX points, LO < HI, STEP > 0."""
    import numpy as np
    try:
        name, rng = text.split("=", 1)
        lo, hi, step = (float(v) for v in rng.split(":"))
    except ValueError:
        raise AnalysisError(f"{flag_name} = {text!r}: must be NAME=LO:HI:STEP, e.g. beta=-1:2:0.01") from None
    name = name.strip()
    if name not in BOUNDS:
        raise AnalysisError(f"{flag_name} = {text!r}: unknown parameter {name!r}; one of {', '.join(PARAM_NAMES)}")
    b = BOUNDS[name]
    if not all(np.isfinite(v) for v in (lo, hi, step)) or not (lo < hi and step > 0):
        raise AnalysisError(f"{flag_name} = {text!r}: needs finite LO < HI and STEP > 0")
    if not (b.holds(lo) and b.holds(hi)):
        raise AnalysisError(f"{flag_name} = {text!r}: {name} must lie in {b.text()}")
    count = int(np.floor((hi - lo) / step + 1e-9)) + 1
    if not 2 <= count <= SIZE_MAX:
        raise AnalysisError(f"{flag_name} = {text!r}: {count} points; must be 2 to {SIZE_MAX}")
    return name, lo + step * np.arange(count)


def _chart_params(controller: str, args, base: ChainParams, plane=()) -> ChainParams:
    """``base`` with the given parameters, which must be ones the controller has and not chart axes."""
    values = _values(args)
    check_uses(controller, values, flag)
    for name in values:
        if name in plane:
            raise AnalysisError(f"{flag(name)}: {name} is an axis of the chart (--plane {','.join(plane)}); "
                                f"give only the other parameters")
    return base.with_(**values)


# ---- point ------------------------------------------------------------------------------------------------

def cmd_point(args):
    from sumo_vring.analysis.stability import (analyse_chain, analyse_point, chain_curves, check_omega_range,
                                               point_curves)
    if len(args.omega) > OMEGAS_MAX:
        raise AnalysisError(f"--omega: {len(args.omega)} values; at most {OMEGAS_MAX}")
    omegas = [check_value("--omega", w, _FREQ) for w in args.omega]
    wmin = check_value("--omega-min", args.omega_min, _FREQ_MIN)
    wmax = check_value("--omega-max", args.omega_max, _FREQ)
    check_omega_range(wmin, wmax)
    files = None
    if args.plot is not None:
        from sumo_vring.analysis.output import FileSet
        from sumo_vring.analysis.plots import FORMATS
        names = [f"{stem}.{ext}" for stem in ("roots", "gain") for ext in FORMATS]
        files = FileSet(args.plot, names, "--plot")
    if args.scenario is not None and args.controller is None:
        from sumo_vring.analysis.scenario_link import scenario_chain
        sc = _scenario(args.scenario)
        chain = scenario_chain(sc, _values(args))
        if chain.ring and files is not None:     # no G: roots only
            files = type(files)(files.out, [nm for nm in files.names if nm.startswith("roots.")], "--plot")
        compute = lambda: analyse_chain(chain, omegas, wmax, wmin)
        curves = lambda: chain_curves(chain, wmin, wmax)
        title = Path(args.scenario).stem
        ego = None
    elif _is_law(_check_controller(args.controller or "atc")) or args.ring:
        from sumo_vring.analysis.laws import law_chain
        from sumo_vring.analysis.stability import analyse_ego_chain, ego_chain_curves
        controller = args.controller or "atc"
        if args.scenario is not None:
            raise AnalysisError("--scenario: with --controller only for acc, atc, tc, cc, human (their chart "
                                "parameters); give --scenario alone to analyse its own laws")
        n = _n(args.N)
        if controller in CONTROLLERS:
            from sumo_vring.analysis.closed_forms import ego_chain
            p = _chart_params(controller, args, ChainParams())
            chain = ego_chain(controller, p, n, bool(args.ring))
        else:
            chain = law_chain(controller, n, _law_values(controller, args), bool(args.ring))
        if chain.ring and files is not None:
            files = type(files)(files.out, [nm for nm in files.names if nm.startswith("roots.")], "--plot")
        compute = lambda: analyse_ego_chain(chain, omegas, wmax, wmin)
        curves = lambda: ego_chain_curves(chain, wmin, wmax)
        title = f"{controller.upper()}, N = {n}{' (ring)' if chain.ring else ''}"
        ego = chain.ego
    else:
        controller = check_controller(args.controller or "atc")
        n = _n(args.N)
        base = ChainParams()
        if args.scenario is not None:
            from sumo_vring.analysis.scenario_link import scenario_params
            _, base, _ = scenario_params(_scenario(args.scenario))
        p = _chart_params(controller, args, base)
        compute = lambda: analyse_point(controller, p, n, omegas, wmax, wmin)
        curves = lambda: point_curves(controller, p, n, wmin, wmax)
        title = f"{controller.upper()}, N = {n}"
        from sumo_vring.analysis.closed_forms import ego_link
        ego = ego_link(controller, p)
    return files, compute, curves, title, ego, omegas


def run_point(args, state) -> int:
    files, compute, curves, title, ego, omegas = cmd_point(args)
    state["files"] = files
    res = compute()
    if files is not None:
        from sumo_vring.analysis import plots
        figs = plots.point_figures(curves(), title)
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
    """|T_0m(i omega)| of the ego for m = 1..M (nearest vehicle ahead first) at each --omega; None with
    --scenario (a chain of several laws: see G); non-finite values null."""
    if ego is None:
        return None
    import numpy as np
    from sumo_vring.analysis.transfer import predecessor_tfs
    w = np.asarray(omegas, dtype=float)
    return [[float(x) if np.isfinite(x) else None for x in np.abs(t)] for t in predecessor_tfs(ego, 1j * w)]


# ---- chart and preset -------------------------------------------------------------------------------------

def _tag(stem: str, pn) -> str:
    return f"{stem}_{pn.controller}_{pn.plane[0]}-{pn.plane[1]}_N{pn.n}"


def _compute_panels(panels, params_for, size: int, omega_max: float):
    """Classify every panel; returns rows of (panel, grid, curves)."""
    import numpy as np
    from sumo_vring.analysis.boundaries import boundaries
    from sumo_vring.analysis.charts import classify
    rows = []
    for row in panels:
        drawn = []
        for pn in row:
            p = params_for(pn)
            xlim, ylim = pn.limits()
            grid = classify(pn.controller, pn.plane, np.linspace(*xlim, size), np.linspace(*ylim, size), pn.n, p,
                            omega_max)
            drawn.append((pn, grid, boundaries(pn.controller, pn.plane, p, pn.n, xlim, ylim, omega_max)))
        rows.append(drawn)
    return rows


def _grid_writers(rows, stem: str) -> dict:
    out = {}
    for row in rows:
        for pn, grid, _ in row:
            out[f"{_tag(stem, pn)}.npz"] = grid.write_npz
            out[f"{_tag(stem, pn)}.csv"] = grid.write_csv
    return out


def _figure_writers(fig, stem: str) -> dict:
    from sumo_vring.analysis import plots
    return {f"{stem}.{ext}": (lambda tmp: plots.write_figure(fig, tmp)) for ext in plots.FORMATS}


def _write(files, writers, figures) -> list[str]:
    from sumo_vring.analysis import plots
    try:
        return files.write(writers)
    finally:
        for fig in figures:
            plots.close(fig)


def cmd_chart(args, state) -> int:
    import numpy as np
    from sumo_vring.analysis.output import FileSet
    from sumo_vring.analysis.presets import PLANES, Panel
    controller, base, sc = args.controller, ChainParams(), None
    if args.scenario is not None:
        if controller is not None:
            raise AnalysisError("--controller: not with --scenario (a scenario chart uses the scenario's laws)")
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
        controller = _check_controller(controller or "acc")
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
    uses = _uses(controller)
    if len(plane) != 2 or plane[0] == plane[1]:
        raise AnalysisError(f"--{'x/--y' if args.x else 'plane'} = {','.join(plane)!r}: must be two different "
                            f"parameter names 'x,y' of {', '.join(uses)}")
    for name in plane:
        if name not in uses:
            raise AnalysisError(f"--{'x/--y' if args.x else 'plane'} {','.join(plane)}: plane parameter {name!r}: "
                                f"controller {controller!r} has no such parameter; allowed: {', '.join(uses)}")
    if args.x is None:
        xs, ys = (np.linspace(*PLANES[name], size) for name in plane)
    generic = sc is not None or _is_law(controller)
    if generic:
        values = _law_values(controller, args, plane)
    else:
        params = _chart_params(controller, args, base, plane)
    ring = bool(args.ring) or (sc is not None and probe.ring)
    wmax = check_value("--omega-max", args.omega_max, _FREQ)
    panels = [Panel(controller, plane, n) for n in ns]
    from sumo_vring.analysis.plots import FORMATS
    names = [f"{_tag('chart', pn)}.{ext}" for pn in panels for ext in ("npz", "csv")]
    files = FileSet(args.out, names + [f"chart.{ext}" for ext in FORMATS])
    state["files"] = files
    from sumo_vring.analysis.boundaries import boundaries
    from sumo_vring.analysis.charts import classify, classify_chain
    shape = (ys.size, xs.size)
    grid_values = {plane[0]: np.broadcast_to(xs[None, :], shape), plane[1]: np.broadcast_to(ys[:, None], shape)}
    row = []
    for pn in panels:
        if sc is not None:
            from sumo_vring.analysis.scenario_link import scenario_ego_chain
            chain = scenario_ego_chain(sc, {**values, **grid_values})[1]
            row.append((pn, classify_chain(chain, controller, plane, xs, ys, wmax), []))
        elif generic:
            from sumo_vring.analysis.laws import law_chain
            chain = law_chain(controller, pn.n, {**values, **grid_values}, ring)
            row.append((pn, classify_chain(chain, controller, plane, xs, ys, wmax), []))
        else:
            grid = classify(controller, plane, xs, ys, pn.n, params, wmax, ring=ring)
            curves = [] if ring else boundaries(controller, plane, params, pn.n, (xs[0], xs[-1]),
                                                (ys[0], ys[-1]), wmax)
            row.append((pn, grid, curves))
    rows = [row]
    from sumo_vring.analysis import plots
    fig = plots.chart_figure([[(g, c) for _, g, c in row] for row in rows])
    written = _write(files, {**_grid_writers(rows, "chart"), **_figure_writers(fig, "chart")}, [fig])
    print("\n".join(written))
    return 0


def _preset_params(pre, args) -> dict:
    """Panel -> parameters: a given parameter applies to every panel whose controller has it and where it is
    neither an axis nor fixed by the preset; one that applies to no panel is an error."""
    values = _values(args)
    for name in values:
        if not any(name in USES[pn.controller] and name not in pn.plane and name not in dict(pn.fixed)
                   for row in pre.rows for pn in row):
            raise AnalysisError(f"{flag(name)}: applies to no panel of preset {pre.name} (each panel's "
                                f"controller lacks it, has it as an axis or fixes it)")
    return values


def _preset_points(pre, params: ChainParams):
    """The preset's marked points (on its first panel): (report, [(ChartPoint, PointCurves)])."""
    from sumo_vring.analysis.stability import analyse_point, point_curves
    pn = pre.rows[0][0]
    report, drawn = {}, []
    for pt in pre.points:
        p = params.with_(**dict(pn.fixed), **{pn.plane[0]: pt.x, pn.plane[1]: pt.y})
        res = analyse_point(pn.controller, p, pn.n)
        if res.regime != pt.regime:   # only with parameters changed on the command line
            print(f"warning: point {pt.letter} is {res.regime!r}, not {pt.regime!r} as in the paper",
                  file=sys.stderr)
        d = res.to_dict()
        report[pt.letter] = {pn.plane[0]: pt.x, pn.plane[1]: pt.y, "regime": res.regime, "expected": pt.regime,
                             **{k: d[k] for k in ("max_gain", "omega_peak", "rightmost_root", "plant_stable",
                                                  "string_stable", "low_frequency_index")}}
        drawn.append((pt, point_curves(pn.controller, p, pn.n)))
    return report, drawn


def cmd_preset(args, state) -> int:
    from sumo_vring.analysis import plots
    from sumo_vring.analysis.output import FileSet
    from sumo_vring.analysis.presets import GRID, PRESETS
    if args.name not in PRESETS:
        raise AnalysisError(f"preset = {args.name!r}: must be one of {', '.join(PRESETS)}")
    pre = PRESETS[args.name]
    size = _size(args.size) if args.size is not None else GRID
    values = _preset_params(pre, args)

    def params_for(pn) -> ChainParams:
        mine = {k: v for k, v in values.items() if k in USES[pn.controller] and k not in pn.plane}
        return ChainParams().with_(**mine).with_(**dict(pn.fixed))

    names = [f"{_tag(pre.name, pn)}.{ext}" for row in pre.rows for pn in row for ext in ("npz", "csv")]
    names += [f"{pre.name}.{ext}" for ext in plots.FORMATS]
    if pre.points:
        names.append(f"{pre.name}_points.json")
    files = FileSet(args.out, names)
    state["files"] = files
    rows = _compute_panels(pre.rows, params_for, size, OMEGA_MAX)
    writers = _grid_writers(rows, pre.name)
    if pre.points:
        report, drawn = _preset_points(pre, params_for(pre.rows[0][0]))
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

def _add_params(ap: argparse.ArgumentParser) -> None:
    for name in PARAM_NAMES:
        ap.add_argument(flag(name), dest=name, default=None, metavar="X",
                        help=f"{name} in {BOUNDS[name].text()} (default: Appendix table)")


LIMITS_HELP = (f"Limits: N in [0, {N_MAX}]; gains in {BOUNDS['alpha'].text()}, delays in {BOUNDS['tau'].text()}, "
               f"kappa, kappa_h in {BOUNDS['kappa'].text()}; gamma (acceleration feedback of acc, atc, ccc) in "
               f"{BOUNDS['gamma'].text()}; frequencies in {_FREQ.text()}. "
               f"Bad input: one line, exit 2, nothing written. Ctrl-C: exit 130, SIGTERM: 143, nothing written.")


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog=PROG, description=__doc__.splitlines()[0], epilog=LIMITS_HELP)
    sub = ap.add_subparsers(dest="cmd", required=True, parser_class=_Parser)
    uses = "; ".join(f"{c}: {', '.join(USES[c])}" for c in CONTROLLERS)
    ch = sub.add_parser("chart", help="classification grid + PNG/PDF for each N", epilog=LIMITS_HELP)
    ch.add_argument("--controller", default=None, help=f"one of {', '.join(CONTROLLERS)} (default acc); "
                                                        f"parameters each has: {uses}")
    ch.add_argument("--plane", default=None, help="the two axes 'x,y' (default beta,alpha)")
    ch.add_argument("--x", default=None, metavar="NAME=LO:HI:STEP",
                    help="x axis and its window, e.g. beta=-1:2:0.01 (with --y; instead of --plane/--size; "
                         f"2 to {SIZE_MAX} points, within the parameter's bounds)")
    ch.add_argument("--y", default=None, metavar="NAME=LO:HI:STEP", help="y axis, e.g. alpha=0:1.5:0.01")
    ch.add_argument("--ring", action="store_true",
                    help="the ego and its N followers on a ring (classes 0 ring unstable, 2 ring stable)")
    ch.add_argument("--N", nargs="+", default=None, help=f"humans behind the ego, in [0, {N_MAX}], "
                                                          f"at most {N_VALUES_MAX} values (default 0)")
    ch.add_argument("--scenario", default=None, help="chart parameters from a scenario (preset name or TOML)")
    ch.add_argument("--out", required=True, metavar="DIR", help="folder of the chart files (created if needed)")
    ch.add_argument("--size", default=None, help=f"points per axis, in [2, {SIZE_MAX}] (default 201)")
    ch.add_argument("--omega-max", dest="omega_max", default=repr(OMEGA_MAX), metavar="W",
                    help=f"string stability on (0, W] rad/s, W in {_FREQ.text()} (default 2 pi)")
    _add_params(ch)
    pt = sub.add_parser("point", help="JSON stability report of one parameter point", epilog=LIMITS_HELP)
    pt.add_argument("--controller", default=None, help=f"one of {', '.join(CONTROLLERS)} (default atc); "
                                                        f"parameters each has: {uses}")
    pt.add_argument("--N", default="0", help=f"humans behind the ego, in [0, {N_MAX}] (default 0)")
    pt.add_argument("--omega", nargs="*", default=[], metavar="W",
                    help=f"report |G(i W)| at these frequencies [rad/s], at most {OMEGAS_MAX}")
    pt.add_argument("--omega-min", dest="omega_min", default="0", metavar="W")
    pt.add_argument("--omega-max", dest="omega_max", default=repr(OMEGA_MAX), metavar="W",
                    help=f"string stability on (omega_min, omega_max] rad/s, within {_FREQ_MIN.text()}")
    pt.add_argument("--scenario", default=None,
                    help=f"analyse a scenario's own chain (preset name or TOML; at most {N_MAX + 1} vehicles)")
    pt.add_argument("--ring", action="store_true", help="the ego and its N followers on a ring (no G: roots only)")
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
        return args.func(args, state)

    def kept() -> str:
        return state["files"].kept() if state["files"] is not None else "nothing written"

    return run_command(PROG, body, kept=kept)


if __name__ == "__main__":
    sys.exit(main())
