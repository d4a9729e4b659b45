"""``python -m sumo_vring.design SCENARIO``: the command line (see :mod:`sumo_vring.design`)."""

from __future__ import annotations

import argparse
import math
import shlex
from pathlib import Path
from typing import Any, Sequence

from controllers import registry
from sumo_vring.core.atomic import atomic_write
from sumo_vring.core.cli_common import OneLineParser, run_command
from sumo_vring.core.errors import DesignError
from sumo_vring.core.outputs import check_out, file_folder, unwritable
from sumo_vring.design import model, search
from sumo_vring.scenario.open import Connected

PROG = "sumo_vring.design"
#: the share of CAVs designed for when neither --penetration nor the scenario's roles.cav says
DEFAULT_PENETRATION = 0.1
#: keys of the CAV's [[types]] entry the design keeps as the scenario has them
KEPT_KEYS = ("vtype", "ids", "role", "safety", "lane_change", "history", "a_min", "a_max")
#: the pick rule of the term on the CAV ahead (sumo_vring/open/partners.py)
AHEAD_PICK = "cav-ahead"
#: the pick rule of the term on the next CAV behind (sumo_vring/open/partners.py)
RING_PICK = "cav"


def build_parser() -> argparse.ArgumentParser:
    p = OneLineParser(prog=f"python -m {PROG}",
                      description="Choose the CAV's range policy, gains and connected vehicle from the linearised "
                                  "human model of an open scenario: the largest string-stability margin of the "
                                  "mixed traffic at the speeds that occur, without removing capacity.")
    p.add_argument("scenario", help="open preset name (e.g. highway-onramp) or TOML file with a [sumo] table")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", dest="overrides",
                   help="an override of the scenario, as run_scenario.py's (repeatable)")
    p.add_argument("--penetration", type=float, default=None, metavar="P",
                   help="CAV share designed for, in (0, 1) (default: the scenario's roles.cav, or "
                        f"{DEFAULT_PENETRATION} if that is 0)")
    p.add_argument("--speeds", default=None, metavar="V1,V2,.. | LO:HI:STEP",
                   help="speeds to linearise at [m/s] (default: measured by a run of the scenario at 0 %% CAVs)")
    p.add_argument("--probe", type=float, default=None, metavar="S",
                   help="seconds of that run (default: the scenario's duration)")
    p.add_argument("--human-fit", default=None, metavar="FIT.json",
                   help="the humans' parameters from python -m sumo_vring.identify (its printed JSON, saved)")
    p.add_argument("--behind", default=None, metavar="N1,N2,..",
                   help="candidate positions of the connected vehicle behind (default 1,2,3,5,8,10,15,20 and M, "
                        "each <= M)")
    p.add_argument("--ahead", default=None, metavar="B1,B2,..",
                   help="candidate gains beta_A [1/s] on the CAV ahead, in [0, "
                        f"{search.BOUNDS[4][1]:g}] (default 0: the CAV reads no CAV ahead; the measured grid: "
                        f"--ahead {','.join(f'{b:g}' for b in search.BETA_AS)})")
    p.add_argument("--ring-cav", default=None, metavar="B1,B2,..",
                   help="candidate gains beta_R [1/s] on the next CAV behind (pick = \"cav\": the CAVs and the "
                        f"humans between them one virtual ring), in [0, {search.BOUNDS[5][1]:g}] (default 0: none; "
                        f"e.g. --ring-cav {','.join(f'{b:g}' for b in search.BETA_RS)})")
    p.add_argument("--no-refine", action="store_true", help="stop at the best grid design (no local refinement)")
    p.add_argument("--out", default=None, metavar="FILE.toml", help="also write the [[types]] table to this file")
    return p


def _penetration(args, sc) -> tuple[float, str]:
    if args.penetration is not None:
        p = args.penetration
        if not math.isfinite(p) or not 0.0 < p < 1.0:
            raise DesignError(f"--penetration {p:g}: must be in (0, 1) (the CAV share designed for)")
        return p, "--penetration"
    if sc.roles is not None and sc.roles.cav > 0.0:
        return sc.roles.cav, "the scenario's roles.cav"
    why = "the scenario gives no [roles]" if sc.roles is None else "the scenario's roles.cav is 0"
    return DEFAULT_PENETRATION, f"default ({why}; --penetration to change)"


def _cav_delay(cav) -> float:
    """The CAV's delay sigma [s]: its law's (the vehicle's, not a design choice), or, for a scenario without a
    CAV type, ATC's default (the paper's)."""
    law = cav.law if cav is not None else registry.build("atc", {}, {})
    return float(getattr(law, "sigma", getattr(law, "delay", 0.6)))


def _behinds(text: str | None, m: int) -> tuple[int, ...] | None:
    if text is None:
        return None
    try:
        values = tuple(sorted({int(x) for x in text.split(",")}))
    except ValueError:
        raise DesignError(f"--behind {text}: must be integers N1,N2,.. in [1, {m}]") from None
    if not values or any(not 1 <= n <= m for n in values):
        raise DesignError(f"--behind {text}: each must be in [1, {m}] (M = {m} humans follow each CAV)")
    return values


def _gains(text: str | None, flag: str, hi: float, what: str) -> tuple[float, ...] | None:
    """A grid of gains B1,B2,.. in [0, hi] 1/s (DesignError naming the flag and the range)."""
    if text is None:
        return None
    try:
        values = tuple(sorted({float(x) for x in text.split(",")}))
    except ValueError:
        values = ()
    if not values or any(not (math.isfinite(b) and 0.0 <= b <= hi) for b in values):
        raise DesignError(f"{flag} {text}: must be gains B1,B2,.. in [0, {hi:g}] 1/s (0: no {what} term)")
    return values


def _aheads(text: str | None) -> tuple[float, ...] | None:
    return _gains(text, "--ahead", search.BOUNDS[4][1], "CAV-ahead")


def _rings(text: str | None) -> tuple[float, ...] | None:
    return _gains(text, "--ring-cav", search.BOUNDS[5][1], "next-CAV-behind")


def _check_out(path: str | None) -> Path | None:
    if path is None:
        return None
    if not path.strip() or not path.endswith(".toml"):
        raise DesignError(f"--out {path!r}: must name a .toml file")
    out = Path(path)
    check_out(out.parent if str(out.parent) else ".")
    try:
        if out.exists() and not out.is_file():
            raise DesignError(f"--out {path!r}: exists and is not a regular file")
    except OSError as exc:                 # e.g. a name too long
        raise unwritable(out, exc) from None
    return out


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(type(v).__name__)


def types_entry(sc, d: search.Design) -> dict[str, Any]:
    """The CAV's [[types]] entry: the scenario's (vtype, role, safety, ...) with the designed law."""
    cav = sc.cav_type()
    raw = next((t for t in sc.source.get("types", []) if isinstance(t, dict) and cav is not None
                and t.get("vtype") == cav.vtype), {}) if cav is not None else {}
    entry: dict[str, Any] = {k: raw[k] for k in KEPT_KEYS if k in raw}
    entry.setdefault("vtype", cav.vtype if cav is not None else "cav")
    entry.setdefault("role", "CAV")
    c = d.candidate
    entry.update(law=c.law_name, alpha=c.alpha, beta=c.beta)
    if c.law_name == "atc":
        g = c.gains_connected
        entry["beta_b"] = g[0] if len(g) == 1 else list(g)
    entry.update(gamma=c.gamma, sigma=d.sigma, shape=c.shape, h_st=c.h_st, h_go=c.h_go, v_max=c.v_max)
    if c.law_name == "atc":
        # the term behind as before (connected.behind = N, the default pick); the CAV ahead: pick "cav-ahead",
        # the 1st CAV ahead (the period model's previous CAV); the next CAV behind: pick "cav", the 1st CAV
        # behind (the next period's CAV); in the order of beta_b
        terms = [(c.behind, Connected.pick)] * c.reads_behind + [(1, AHEAD_PICK)] * c.reads_ahead + \
            [(1, RING_PICK)] * c.reads_ring
        if len(terms) > 1:
            conn = {"behind": [n for n, _ in terms], "pick": [pick for _, pick in terms]}
        elif terms[0][1] != Connected.pick:
            conn = {"behind": 1, "pick": terms[0][1]}
        else:
            conn = {"behind": c.behind}
        rng = cav.connected.range if cav is not None else math.inf
        if math.isfinite(rng):
            conn["range"] = rng
        entry["connected"] = conn
    return entry


def types_toml(entry: dict[str, Any], objective: str) -> str:
    lines = [f"# {line}" for line in objective.splitlines()]
    lines.append("[[types]]")
    lines += [f"{k} = {_toml_value(v)}" for k, v in entry.items()]
    return "\n".join(lines) + "\n"


def set_flags(entry: dict[str, Any], sc=None) -> str:
    """The entry as ``--set`` flags on the scenario. --set cannot remove a key, so an ACC design on a scenario
    whose CAV reads a vehicle behind (an ATC entry) is given as that ATC with beta_B = 0: the same law (T_B = 0
    in eq. ATC_TF_general, eq. ATC_H2TTF becomes eq. ACC_H2TTF)."""
    vt = entry["vtype"]
    cav = sc.cav_type() if sc is not None else None
    if entry["law"] == "acc" and cav is not None and cav.law is not None and cav.law.n_connected:
        entry = {**entry, "law": "atc", "beta_b": 0.0}
    def flag(key: str, value: Any) -> str:        # a list (beta_b, behind, pick) quoted for the shell
        text = f"{vt}.{key}={_toml_value(value)}"
        return f"--set {shlex.quote(text) if isinstance(value, (list, tuple)) else text}"

    flags = [flag(k, v) for k, v in entry.items()
             if k not in ("vtype", "ids", "role", "connected") and k not in KEPT_KEYS]
    if "connected" in entry:
        conn = entry["connected"]
        flags.append(flag("connected.behind", conn["behind"]))
        if "pick" in conn:
            flags.append(flag("connected.pick", conn["pick"]))
        elif cav is not None and cav.connected.pick != Connected.pick:     # --set cannot remove it: reset
            flags.append(flag("connected.pick", Connected.pick))
    return " ".join(flags)


def objective_text(m: int, p: float, speeds_how: str, humans: Sequence[model.Human], ahead: bool = False,
                   ring: bool = False) -> str:
    """The objective as the command prints it; ``ahead``: the space has gains on the CAV ahead (--ahead);
    ``ring``: on the next CAV behind (--ring-cav)."""
    period = ("G = T_F T_H^M / (1 - T_B T_H^N); with a gain beta_A on the CAV ahead, "
              "G = (T_F T_H^M + T_A) / (1 - T_B T_H^N)" if ahead else "G = T_F T_H^M / (1 - T_B T_H^N)")
    if ring:
        period += ("; with a gain beta_R on the next CAV behind, G is the root of smaller modulus of "
                   "T_R G^2 - (1 - T_B T_H^N) G + (T_F T_H^M + T_A) = 0 (a wave's factor per period upstream; the "
                   "platoon of such periods plant stable where the two roots never meet on the axis)")
    return (f"objective: the margin m(v*) = 1 - sup |G(i omega)|, omega in [{search.OMEGA_MIN:g}, "
            f"{search.OMEGA_MAX:.3g}] rad/s, at each speed v* and human vType; maximise first the number of speeds "
            f"with m > 0 (string stable), then minimise the growth per period g = mean over the speeds of "
            f"ln sup |G| (the worst vType; each speed an equal share of the driving time): a wave crossing K "
            f"periods grows at most by exp(K g);\n"
            f"  G = head-to-tail of one period of the traffic at CAV share {p:g}: the CAV and the M = {m} humans "
            f"behind it ({period});\n"
            f"  subject to plant stability at every speed, h_CAV(v) <= h_H(v) at every v (capacity) and the CAV's own "
            f"response to the vehicle ahead no larger than a human's (sup |V_0 / V_L| <= sup |T_H|);\n"
            f"  humans: {', '.join(f'{h.vtype} ({h.source})' for h in humans)}; speeds: {speeds_how}")


def _humans_gains(d: search.Design, base: dict) -> list[list[float]]:
    """sup |T_H|^(M+1) as [speeds, human vTypes], in the design's order."""
    n = len({r.vtype for r in d.results})
    flat = [base[(r.speed, r.vtype)] for r in d.results]
    return [flat[i:i + n] for i in range(0, len(flat), n)]


def report(d: search.Design, base: dict, speeds_how: str) -> str:
    c = d.candidate
    lines = [f"design: {c.law_name} shape={c.shape} h_st={c.h_st:g} h_go={c.h_go:g} v_max={c.v_max:g} "
             f"alpha={c.alpha:g} beta={c.beta:g} beta_b={c.beta_b:g} gamma={c.gamma:g} sigma={d.sigma:g} "
             f"connected.behind={c.behind}"
             + (f" beta_a={c.beta_a:g} (the CAV ahead, pick = {AHEAD_PICK!r})" if c.reads_ahead else "")
             + (f" beta_r={c.beta_r:g} (the next CAV behind, pick = {RING_PICK!r})" if c.reads_ring else ""),
             f"string stable at {d.stable_count} of {len(d.results)} speeds"
             f"{'' if d.string_stable else ' (NOT at every speed)'}; worst margin {d.margin:+.4f} (at v* = "
             f"{d.worst.speed:g} m/s, {d.worst.vtype}); "
             f"plant stable: {d.plant_stable}; capacity slack min(h_H - h_CAV) = {d.capacity_slack:.3f} m",
             f"growth per period g = {d.growth:+.4f} (a wave crossing 10 periods: x {math.exp(10 * d.growth):.3g}); "
             f"humans only: {search.growth(_humans_gains(d, base)):+.4f} "
             f"(x {math.exp(10 * search.growth(_humans_gains(d, base))):.3g})",
             f"the CAV's own response max sup |V_0 / V_L| = {max(r.own_gain for r in d.results):.4f} "
             f"(bound at every speed: a human's sup |T_H|, here {min(r.own_bound for r in d.results):.4f} to "
             f"{max(r.own_bound for r in d.results):.4f})",
             "| v* [m/s] | human vType | head-to-tail sup|G| | omega_peak [rad/s] | (ln G)''(0) [s^2] | "
             "rightmost Re s [1/s] | humans only sup|T_H|^(M+1) |",
             "|---|---|---|---|---|---|---|"]
    for r in d.results:
        lines.append(f"| {r.speed:g} | {r.vtype} | {r.gain:.4f} | {r.omega_peak:.3f} | {r.low_frequency:.3g} | "
                     f"{r.rightmost:.4f} | {base[(r.speed, r.vtype)]:.4f} |")
    return "\n".join(lines)


def _body(args: argparse.Namespace) -> int:
    out = _check_out(args.out)
    if out is None:
        return _design(args, out)
    with file_folder(out):   # made and proven writable before the design runs
        return _design(args, out)


def _design(args: argparse.Namespace, out: Path | None) -> int:
    """The design and its report; ``out``: checked by :func:`_check_out`, its folder made by ``file_folder``."""
    if args.probe is not None and (not math.isfinite(args.probe) or args.probe <= 0):
        raise DesignError(f"--probe {args.probe:g}: must be > 0 s (the length of the run that measures speeds)")
    sc = model.load(args.scenario, args.overrides)
    fit = model.read_fit(args.human_fit) if args.human_fit else None
    humans = model.humans(sc, fit, Path(args.human_fit).name if args.human_fit else "")
    cav = sc.cav_type()
    if cav is not None and cav.law is None:
        raise DesignError(f"types[{cav.vtype}]: the CAV's law = 'sumo' has no delay sigma to keep: give it a law "
                          f"(atc, acc), or leave the CAV type out to design one with ATC's default delay")
    sigma = _cav_delay(cav)
    v_max = max(h.v_max for h in humans)
    p, p_how = _penetration(args, sc)
    m = model.followers(p)
    behinds = _behinds(args.behind, m)
    aheads = _aheads(args.ahead)
    rings = _rings(args.ring_cav)
    if args.probe is not None and args.speeds is not None:
        raise DesignError("--probe: only without --speeds (the probe run measures the speeds)")
    if args.probe is not None and args.probe > sc.duration:
        raise DesignError(f"--probe {args.probe:g}: must be in (0, {sc.duration:g}] s (the scenario's duration)")
    if args.speeds is not None:
        speeds, how = model.parse_speeds(args.speeds, v_max), f"--speeds {args.speeds}"
    else:
        speeds, how = model.probe_speeds(sc, args.probe or sc.duration, v_max)
    objective = objective_text(m, p, how, humans, ahead=any(b > 0 for b in aheads or ()),
                               ring=any(b > 0 for b in rings or ())) + f"\n  CAV share {p:g}: {p_how}"
    if cav is None:
        objective += f"\n  CAV delay sigma {sigma:g} s: ATC's default (the scenario has no CAV type)"
    d = search.design(humans, speeds, sigma, m, v_max, behinds, do_refine=not args.no_refine, aheads=aheads,
                      rings=rings)
    base = search.baseline(humans, speeds, m)
    entry = types_entry(sc, d)
    text = types_toml(entry, objective)
    print(objective)
    print(report(d, base, how))
    print()
    print(text, end="")
    if cav is not None:
        print(f"# or: {set_flags(entry, sc)}")
    else:   # --set cannot add a type: the table goes into the scenario, with the CAVs' share
        print(f"# add it to the scenario's [[types]], with [roles] cav = {p:g} (or one vType's share: "
              f"cav = {{ VTYPE = {p:g} }}); a vType {entry['vtype']!r} not in SUMO's files is derived from the humans'")
    if out is not None:
        try:                                            # its folder made and checked before the design
            atomic_write(out, lambda fh: fh.write(text))
        except OSError as exc:                          # e.g. the folder removed while the design ran
            raise DesignError(f"--out {str(out)!r}: cannot be written: {exc.strerror or exc}; nothing written") \
                from None
        print(f"-> {out}")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Exit 0 done, 2 bad input (one line, nothing written)."""
    args = build_parser().parse_args(argv)
    return run_command(PROG, lambda: _body(args))
