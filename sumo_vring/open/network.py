"""The shipped open-world network: ``networks/highway-onramp/`` (plain XML nodes, edges, connections) built into
``highway-onramp.net.xml`` with netconvert.

    python -m sumo_vring.open.network [--check]

rebuilds the shipped net from its sources (``--check``: exit 1 if the shipped file differs from a fresh build).
A 3-lane, 4 km main road (``up`` 2500 m, ``acc`` 300 m with the on-ramp's acceleration lane, ``down`` 1200 m)
and a 1-lane, 500 m on-ramp (``ramp``) joining at x = 2500 m.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

from sumo_vring.core.atomic import replacing
from sumo_vring.core.errors import NetconvertError
from sumo_vring.core.sumo_home import netconvert_binary
from sumo_vring.model.networks import NETCONVERT_OPTIONS

HIGHWAY_DIR = Path(__file__).resolve().parents[2] / "networks" / "highway-onramp"
STEM = "highway-onramp"


def build(source_dir: Path, out: Path) -> Path:
    """netconvert STEM.nod.xml + STEM.edg.xml + STEM.con.xml of ``source_dir`` -> ``out`` (atomic)."""
    src = Path(source_dir).resolve()
    with tempfile.TemporaryDirectory() as tmp:
        target = Path(tmp) / f"{STEM}.net.xml"
        cmd = [netconvert_binary(), "-n", str(src / f"{STEM}.nod.xml"), "-e", str(src / f"{STEM}.edg.xml"),
               "-x", str(src / f"{STEM}.con.xml"), "-o", str(target), *NETCONVERT_OPTIONS]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            raise NetconvertError(f"netconvert failed (exit {proc.returncode}): {proc.stderr.strip()[-300:]}")
        data = _without_paths(target.read_text())
    with replacing(out) as tmp_out:
        Path(tmp_out).write_text(data)
    return out


def _without_paths(text: str) -> str:
    """Drop netconvert's <configuration> block (it names absolute temporary paths)."""
    start, end = text.find("<!--"), text.find("-->")
    return text[:start] + text[end + 3:].lstrip("\n") if 0 <= start < end else text


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    shipped = HIGHWAY_DIR / f"{STEM}.net.xml"
    if argv == ["--check"]:
        with tempfile.TemporaryDirectory() as tmp:
            fresh = build(HIGHWAY_DIR, Path(tmp) / f"{STEM}.net.xml").read_text()
        same = shipped.is_file() and shipped.read_text() == fresh
        print(f"{shipped}: {'up to date' if same else 'stale: run python -m sumo_vring.open.network'}")
        return 0 if same else 1
    build(HIGHWAY_DIR, shipped)
    print(f"wrote {shipped}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
