"""CLI: ``python -m sumo_vring.analysis {chart,point,preset} ...`` (bad input: one stderr line, exit 2).

  chart  --controller acc --plane beta,alpha --N 0 1 2 3 4 [--scenario FILE] --out DIR
  point  --controller atc --alpha 0.4 --beta 0.5 --beta-b 0.2 --N 10 [--omega W ...] [--plot DIR]  -> JSON
  preset fig7|fig8 --out DIR
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from sumo_vring.analysis.errors import AnalysisError
from sumo_vring.atomic import atomic_write
from sumo_vring.analysis.params import CONTROLLERS, OMEGA_MAX, PARAM_NAMES, ChainParams, check_controller, check_n

EXIT_BAD_INPUT = 2


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2
        raise AnalysisError(f"{self.prog}: {message}")


def _number(field: str, text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise AnalysisError(f"{field} = {text!r}: must be a number") from None
    if not np.isfinite(v):
        raise AnalysisError(f"{field} = {text!r}: must be finite")
    return v


def _params(args) -> ChainParams:
    p = ChainParams()
    if getattr(args, "scenario", None):
        from sumo_vring.analysis.scenario_link import load, scenario_params
        _, p, _ = scenario_params(load(args.scenario))
    for name in PARAM_NAMES:
        val = getattr(args, name, None)
        if val is not None:
            p = p.with_(**{name: _number(f"--{name.replace('_', '-')}", val)})
    return p


def _add_params(ap: argparse.ArgumentParser) -> None:
    for name in PARAM_NAMES:
        ap.add_argument(f"--{name.replace('_', '-')}", dest=name, default=None,
                        help=f"{name} (default: Appendix table)")


def _ns(values: list[str]) -> list[int]:
    out = []
    for v in values:
        try:
            f = float(v)
        except ValueError:
            raise AnalysisError(f"N = {v!r}: must be a non-negative integer") from None
        out.append(check_n(f if f != int(f) else int(f)))
    return out


def _size(text) -> int:
    v = _number("--size", str(text))
    if v != int(v) or v < 2:
        raise AnalysisError(f"--size = {text!r}: must be an integer >= 2")
    return int(v)


def _overrides(args) -> dict[str, float]:
    """The chart parameters given on the command line (name -> value)."""
    return {name: _number(f"--{name.replace('_', '-')}", getattr(args, name)) for name in PARAM_NAMES
            if getattr(args, name, None) is not None}


def _plot_dir(text: str) -> Path:
    out = Path(text)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise AnalysisError(f"--plot {text}: cannot create the directory ({exc.strerror})") from None
    return out


def cmd_point(args) -> int:
    from sumo_vring.analysis.stability import analyse_chain, analyse_point, chain_curves, point_curves
    omegas = [_number("--omega", w) for w in args.omega]
    wmin = _number("--omega-min", args.omega_min)
    wmax = _number("--omega-max", args.omega_max)
    for w in omegas:
        if w <= 0:
            raise AnalysisError(f"--omega = {w!r}: must be > 0 rad/s")
    plot_dir = _plot_dir(args.plot) if args.plot else None
    if args.scenario and args.controller is None:
        from sumo_vring.analysis.scenario_link import load, scenario_chain
        chain = scenario_chain(load(args.scenario), _overrides(args))
        res = analyse_chain(chain, omegas, wmax, wmin)
        curves = lambda: chain_curves(chain, wmin, wmax)
        title = Path(args.scenario).stem
    else:
        controller = check_controller(args.controller or "atc")
        (n,) = _ns([args.N])
        p = _params(args)
        res = analyse_point(controller, p, n, omegas, wmax, wmin)
        curves = lambda: point_curves(controller, p, n, wmin, wmax)
        title = f"{controller.upper()}, N = {n}"
    if plot_dir is not None:
        from sumo_vring.analysis import plots
        plots.point_figures(curves(), plot_dir, title)
    d = json.loads(res.to_json())
    print(json.dumps({k: d[k] for k in ("max_gain", "omega_peak", "gain", "rightmost_root", "plant_stable",
                                        "string_stable", "low_frequency_index")}))
    return 0


def _chart_set(panels, params: ChainParams, size: int, out: Path, stem: str, omega_max: float):
    """Classify every panel (rows of presets.Panel); write npz/csv per panel; returns (files, rows of
    (grid, curves))."""
    from sumo_vring.analysis.boundaries import boundaries
    from sumo_vring.analysis.charts import classify
    out.mkdir(parents=True, exist_ok=True)
    rows, files = [], []
    for row in panels:
        drawn = []
        for pn in row:
            p = params.with_(**dict(pn.fixed))
            xlim, ylim = pn.limits()
            grid = classify(pn.controller, pn.plane, np.linspace(*xlim, size), np.linspace(*ylim, size), pn.n, p,
                            omega_max)
            tag = f"{stem}_{pn.controller}_{pn.plane[0]}-{pn.plane[1]}_N{pn.n}"
            grid.to_npz(out / f"{tag}.npz")
            grid.to_csv(out / f"{tag}.csv")
            files += [str(out / f"{tag}.npz"), str(out / f"{tag}.csv")]
            drawn.append((grid, boundaries(pn.controller, pn.plane, p, pn.n, xlim, ylim, omega_max)))
        rows.append(drawn)
    return files, rows


def cmd_chart(args) -> int:
    from sumo_vring.analysis.params import check_param
    controller = args.controller
    params = _params(args)
    if args.scenario:
        from sumo_vring.analysis.scenario_link import load, scenario_params
        sc_controller, _, sc_n = scenario_params(load(args.scenario))
        controller = controller or sc_controller
        ns = _ns(args.N) if args.N else [sc_n]
    else:
        ns = _ns(args.N or ["0"])
    controller = check_controller(controller or "acc")
    plane = tuple(s.strip() for s in args.plane.split(","))
    if len(plane) != 2:
        raise AnalysisError(f"--plane = {args.plane!r}: must be two parameter names 'x,y'")
    for name in plane:
        check_param(controller, name)
    wmax = _number("--omega-max", args.omega_max)
    if wmax <= 0:
        raise AnalysisError(f"--omega-max = {wmax!r}: must be > 0 rad/s")
    size = _size(args.size)
    from sumo_vring.analysis import plots
    from sumo_vring.analysis.presets import Panel
    out = Path(args.out)
    files, rows = _chart_set([[Panel(controller, plane, n) for n in ns]], params, size, out, "chart", wmax)
    files += plots.save(plots.chart_figure(rows), out / "chart")
    print("\n".join(files))
    return 0


def _preset_points(pre, params: ChainParams, out: Path):
    """Analyse the preset's marked points (on its first panel); writes ``<name>_points.json``.
    Returns (files, [(ChartPoint, PointCurves)])."""
    from sumo_vring.analysis.stability import analyse_point, point_curves
    pn = pre.rows[0][0]
    report, drawn = {}, []
    for pt in pre.points:
        p = params.with_(**dict(pn.fixed), **{pn.plane[0]: pt.x, pn.plane[1]: pt.y})
        res = analyse_point(pn.controller, p, pn.n)
        if res.regime != pt.regime:   # only with parameters changed on the command line
            print(f"warning: point {pt.letter} is {res.regime!r}, not {pt.regime!r} as in the paper",
                  file=sys.stderr)
        d = json.loads(res.to_json())
        report[pt.letter] = {pn.plane[0]: pt.x, pn.plane[1]: pt.y, "regime": res.regime, "expected": pt.regime,
                             **{k: d[k] for k in ("max_gain", "omega_peak", "rightmost_root", "plant_stable",
                                                  "string_stable", "low_frequency_index")}}
        drawn.append((pt, point_curves(pn.controller, p, pn.n)))
    path = out / f"{pre.name}_points.json"
    atomic_write(path, lambda fh: fh.write(json.dumps(report, indent=1) + "\n"))
    return [str(path)], drawn


def cmd_preset(args) -> int:
    from sumo_vring.analysis import plots
    from sumo_vring.analysis.presets import GRID, PRESETS
    if args.name not in PRESETS:
        raise AnalysisError(f"preset = {args.name!r}: must be one of {', '.join(PRESETS)}")
    pre = PRESETS[args.name]
    size = _size(args.size) if args.size is not None else GRID
    out = Path(args.out)
    params = _params(args)
    files, rows = _chart_set(pre.rows, params, size, out, pre.name, OMEGA_MAX)
    if pre.points:
        more, drawn = _preset_points(pre, params, out)
        files += more + plots.save(plots.fig7_figure(*rows[0][0], drawn), out / pre.name)
    else:
        files += plots.save(plots.chart_figure(rows), out / pre.name)
    print("\n".join(files))
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="python -m sumo_vring.analysis", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True, parser_class=_Parser)
    ch = sub.add_parser("chart", help="classification grid + PNG/PDF for each N")
    ch.add_argument("--controller", choices=None, default=None, help=f"one of {', '.join(CONTROLLERS)}")
    ch.add_argument("--plane", default="beta,alpha")
    ch.add_argument("--N", nargs="+", default=None)
    ch.add_argument("--scenario", default=None)
    ch.add_argument("--out", required=True)
    ch.add_argument("--size", default=201)
    ch.add_argument("--omega-max", dest="omega_max", default=str(OMEGA_MAX))
    _add_params(ch)
    ch.set_defaults(func=cmd_chart)
    pt = sub.add_parser("point", help="JSON stability report of one parameter point")
    pt.add_argument("--controller", default=None, help=f"one of {', '.join(CONTROLLERS)}")
    pt.add_argument("--N", default="0")
    pt.add_argument("--omega", nargs="*", default=[])
    pt.add_argument("--omega-min", dest="omega_min", default="0")
    pt.add_argument("--omega-max", dest="omega_max", default=str(OMEGA_MAX))
    pt.add_argument("--scenario", default=None)
    pt.add_argument("--plot", default=None, metavar="DIR",
                    help="also write DIR/roots.png|pdf (rightmost roots) and DIR/gain.png|pdf (|G(i w)|)")
    _add_params(pt)
    pt.set_defaults(func=cmd_point)
    pr = sub.add_parser("preset", help="regenerate a paper figure")
    pr.add_argument("name")
    pr.add_argument("--out", required=True)
    pr.add_argument("--size", default=None)
    _add_params(pr)
    pr.set_defaults(func=cmd_preset)
    return ap


def main(argv: list[str] | None = None) -> int:
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except AnalysisError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
