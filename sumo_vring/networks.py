"""``python -m sumo_vring.networks``: build a single-lane ring or straight road with netconvert
(:mod:`sumo_vring.model.networks`). Bad arguments are one line, exit 2; a netconvert failure exit 1.

``--out NAME.net.xml`` is checked before netconvert runs: its folder, which also receives the sources
NAME.nod.xml and NAME.edg.xml, must be (or be creatable as) a folder where files can be made, and none of the
three may exist as anything but a regular file. A folder the command makes is removed again if nothing is
written into it."""

from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Iterator, Sequence
from pathlib import Path

from sumo_vring.core.cli_common import OneLineParser, run_command
from sumo_vring.core.errors import NetconvertError, NetworkError
from sumo_vring.core.outputs import check_out, file_folder
from sumo_vring.model.networks import (CIRCUMFERENCE_RANGE, LENGTH_RANGE, build_ring, build_straight, net_stem,
                                       ring_geometry, straight_geometry)

PROG = "python -m sumo_vring.networks"
NET, SOURCES = ".net.xml", (".nod.xml", ".edg.xml")


def net_path(text: str) -> Path:
    """``--out``: a file name ending in .net.xml (:func:`~sumo_vring.model.networks.net_stem`; argparse's
    ``type``: an empty name is refused as given, not as Path's ".")."""
    try:
        net_stem(Path(text))
    except NetworkError:
        raise argparse.ArgumentTypeError(f"must be a file name ending in {NET}, got {text!r}") from None
    return Path(text)


def parser() -> OneLineParser:
    p = OneLineParser(prog=PROG, description="Build a single-lane ring or straight SUMO network with netconvert.")
    sub = p.add_subparsers(dest="kind", required=True, parser_class=OneLineParser)
    ring = sub.add_parser("ring", help="single-lane ring with a given driven lap length")
    ring.add_argument("--circumference", type=float, required=True,
                      help=f"driven lap length [m], in [{CIRCUMFERENCE_RANGE[0]:g}, {CIRCUMFERENCE_RANGE[1]:g}]")
    ring.add_argument("--n-edges", type=int, default=4, help="number of arc edges (default 4)")
    ring.add_argument("--tol", type=float, default=1e-3, help="lap length tolerance [m] (default 1e-3)")
    straight = sub.add_parser("straight", help="single-lane straight road")
    straight.add_argument("--length", type=float, required=True,
                          help=f"road length [m], in [{LENGTH_RANGE[0]:g}, {LENGTH_RANGE[1]:g}]")
    for s in (ring, straight):
        s.add_argument("--speed", type=float, default=50.0, help="lane speed limit [m/s] (default 50)")
        s.add_argument("--out", type=net_path, required=True, help="output FILE.net.xml")
    return p


@contextlib.contextmanager
def _out_folder(out: Path) -> Iterator[None]:
    """Check ``--out`` (a name ending in .net.xml, :func:`net_path`) and make its folder (see the module
    docstring); OutputError, one line, nothing left."""
    stem = net_stem(out)
    check_out(out.parent, files=[stem + suffix for suffix in (*SOURCES, NET)])
    with file_folder(out):
        yield


def _body(argv: Sequence[str] | None) -> int:
    args = parser().parse_args(argv)
    try:
        with _out_folder(args.out):
            return _build(args)
    except NetworkError as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    except NetconvertError as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 1


def _build(args) -> int:
    """Build the network ``args`` ask for and print what it is."""
    if args.kind == "ring":
        out = build_ring(args.circumference, args.out, n_edges=args.n_edges, speed=args.speed, tol=args.tol)
        g = ring_geometry(out)
        print(f"{out}: ring of {len(g.edges)} edges, lap length {g.lap_length:.6f} m")
    else:
        out = build_straight(args.length, args.out, speed=args.speed)
        print(f"{out}: straight road, length {straight_geometry(out).length:.6f} m")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``python -m sumo_vring.networks``; returns the exit status."""
    return run_command(PROG, lambda: _body(argv))


if __name__ == "__main__":
    sys.exit(main())
