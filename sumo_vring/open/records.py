"""SUMO's own safety records of an open run, per vType: collisions, emergency stops, emergency brakings.

The totals are SUMO's statistics output (``--statistic-output``: ``<safety collisions= emergencyStops=
emergencyBraking=>``); the split per vType comes from SUMO's collision output (``colliderType``) and from the
warnings in its log (``Vehicle 'x' performs emergency braking ...``, ``... emergency stop ...``), each vehicle
mapped to the vType it had in the run. With warnings off (``--no-warnings true`` in ``[sumo] args``) the log
holds no warnings, and the split of stops and brakings is null.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any, Mapping, Sequence

BRAKING = re.compile(r"Vehicle '([^']+)' performs emergency braking")
STOP = re.compile(r"Vehicle '([^']+)' performs emergency stop")
KINDS = ("collisions", "emergency_stops", "emergency_braking")


def option_value(cmd: Sequence[str], *names: str) -> str | None:
    """The value of the last of ``--name`` in a SUMO command line (None when not given)."""
    out = None
    for i, token in enumerate(cmd[:-1]):
        if token.lstrip("-") in names:
            out = cmd[i + 1]
    return out


def _statistics(path: Path) -> dict[str, int] | None:
    try:
        safety = ET.parse(path).getroot().find("safety")
    except (OSError, ET.ParseError):
        return None
    if safety is None:
        return None
    return {"collisions": int(safety.get("collisions", 0)), "emergency_stops": int(safety.get("emergencyStops", 0)),
            "emergency_braking": int(safety.get("emergencyBraking", 0))}


def safety_records(folder: Path, cmd: Sequence[str], vtypes: Mapping[str, str]) -> dict[str, Any] | None:
    """SUMO's safety counts of a run whose outputs are in ``folder`` (see the module docstring); None when
    SUMO wrote no statistics there."""
    stats_file = option_value(cmd, "statistic-output", "statistics-output")
    if stats_file is None or not Path(stats_file).is_file():
        return None
    totals = _statistics(Path(stats_file))
    if totals is None:
        return None
    by_type: dict[str, dict[str, int | None]] = {}

    def add(vtype: str, kind: str) -> None:
        row = by_type.setdefault(vtype, {k: 0 for k in KINDS})
        row[kind] = (row[kind] or 0) + 1

    coll_file = option_value(cmd, "collision-output")
    if coll_file is not None and Path(coll_file).is_file():
        for _, el in ET.iterparse(coll_file):
            if el.tag == "collision":
                add(el.get("colliderType") or vtypes.get(el.get("collider", ""), ""), "collisions")
    log = option_value(cmd, "log", "error-log", "l")
    warnings_off = (option_value(cmd, "no-warnings", "W") or "false").lower() in ("true", "1", "yes", "on")
    if log is not None and Path(log).is_file() and not warnings_off:
        with open(log, encoding="utf-8", errors="replace") as handle:
            for line in handle:
                for pattern, kind in ((BRAKING, "emergency_braking"), (STOP, "emergency_stops")):
                    m = pattern.search(line)
                    if m:
                        add(vtypes.get(m.group(1), ""), kind)
    else:
        for row in by_type.values():
            row["emergency_stops"] = row["emergency_braking"] = None
    log_name = Path(log).name if log is not None else None
    return {**totals, "by_type": dict(sorted(by_type.items())), "log": log_name}


def safety_line(name: str, records: Mapping[str, Any] | None) -> str | None:
    """One line when SUMO reported any collision, emergency stop or emergency braking (None otherwise)."""
    if not records or not any(records[k] for k in KINDS):
        return None
    parts = ", ".join(f"{records[k]} {k.replace('_', ' ')}" for k in KINDS)
    where = f" (per vType in summary.json sumo_safety; SUMO's messages in {records['log']})" if records["log"] \
        else " (per vType in summary.json sumo_safety)"
    return f"{name}: SUMO reported {parts}{where}"
