"""CLI: ``python -m sumo_vring.analysis {chart,point,preset} ...`` (bad input: one stderr line, exit 2).

  chart  --controller acc --plane beta,alpha --N 0 1 2 3 4 [--scenario FILE] --out DIR
  point  --controller atc --alpha 0.4 --beta 0.5 --beta-b 0.2 --N 10 [--omega W ...]  -> JSON on stdout
  preset fig7|fig8 --out DIR
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from sumo_vring.analysis.errors import AnalysisError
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


def cmd_point(args) -> int:
    from sumo_vring.analysis.stability import analyse_chain, analyse_point
    omegas = [_number("--omega", w) for w in args.omega]
    wmin = _number("--omega-min", args.omega_min)
    wmax = _number("--omega-max", args.omega_max)
    for w in omegas:
        if w <= 0:
            raise AnalysisError(f"--omega = {w!r}: must be > 0 rad/s")
    if args.scenario and args.controller is None:
        from sumo_vring.analysis.scenario_link import load, scenario_chain
        res = analyse_chain(scenario_chain(load(args.scenario)), omegas, wmax, wmin)
    else:
        controller = check_controller(args.controller or "atc")
        (n,) = _ns([args.N])
        res = analyse_point(controller, _params(args), n, omegas, wmax, wmin)
    d = json.loads(res.to_json())
    print(json.dumps({k: d[k] for k in ("max_gain", "omega_peak", "gain", "rightmost_root", "plant_stable",
                                        "string_stable", "low_frequency_index")}))
    return 0


def _chart_set(panels, params: ChainParams, size: int, out: Path, stem: str, omega_max: float) -> list[str]:
    from sumo_vring.analysis import plots
    from sumo_vring.analysis.boundaries import boundaries
    from sumo_vring.analysis.charts import classify
    from sumo_vring.analysis.presets import PLANES
    out.mkdir(parents=True, exist_ok=True)
    rows, files = [], []
    for row in panels:
        drawn = []
        for controller, plane, n, fixed in row:
            p = params.with_(**dict(fixed))
            xlim, ylim = PLANES[plane[0]], PLANES[plane[1]]
            grid = classify(controller, plane, np.linspace(*xlim, size), np.linspace(*ylim, size), n, p, omega_max)
            tag = f"{stem}_{controller}_{plane[0]}-{plane[1]}_N{n}"
            grid.to_npz(out / f"{tag}.npz")
            grid.to_csv(out / f"{tag}.csv")
            files += [str(out / f"{tag}.npz"), str(out / f"{tag}.csv")]
            drawn.append((grid, boundaries(controller, plane, p, n, xlim, ylim, omega_max)))
        rows.append(drawn)
    files += plots.save(plots.chart_figure(rows), out / stem)
    return files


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
    size = int(args.size)
    if size < 2:
        raise AnalysisError(f"--size = {size}: must be >= 2")
    stem = "chart"
    files = _chart_set([[(controller, plane, n, ()) for n in ns]], params, size, Path(args.out), stem, wmax)
    print("\n".join(files))
    return 0


def cmd_preset(args) -> int:
    from sumo_vring.analysis.presets import GRID, PRESETS
    if args.name not in PRESETS:
        raise AnalysisError(f"preset = {args.name!r}: must be one of {', '.join(PRESETS)}")
    pre = PRESETS[args.name]
    panels = [[(pn.controller, pn.plane, pn.n, pn.fixed) for pn in row] for row in pre.rows]
    files = _chart_set(panels, _params(args), int(args.size or GRID), Path(args.out), pre.name, OMEGA_MAX)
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
