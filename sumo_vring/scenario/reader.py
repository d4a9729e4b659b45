"""The one scenario front door: a preset name or a TOML path, read once, as ``(raw, base, kind)``.

A name that is a file (or ends in ``.toml``) is read from disk; another name is looked up among the closed
presets (``sumo_vring/presets``) and the open ones (``sumo_vring/open/presets``), each folder listed once. The
kind is ``"open"`` when the table has a ``[sumo]`` section (docs/open-world.md), else ``"closed"``. Parsing is
:func:`sumo_vring.scenario.load.read_raw`'s, so both kinds get the same TOML checks.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any, Iterable, Literal, Mapping

from sumo_vring.core.errors import ScenarioError
from sumo_vring.scenario.load import preset_names, read_raw

Kind = Literal["closed", "open"]
#: the open presets live apart from the closed ones (whose loader reads every TOML of sumo_vring/presets)
OPEN_PRESETS = "sumo_vring.open.presets"


def is_open(raw: Mapping[str, Any]) -> bool:
    """A scenario with a ``[sumo]`` table is an open scenario."""
    return "sumo" in raw


def open_preset_names() -> list[str]:
    """Names of the shipped open presets."""
    return sorted(p.name[:-5] for p in resources.files(OPEN_PRESETS).iterdir() if p.name.endswith(".toml"))


def read_scenario(name_or_path: str | Path, want: Kind | None = None) -> tuple[dict[str, Any], Path | None, Kind]:
    """The raw table of a preset or TOML file, the folder its relative paths resolve against (None for a
    closed preset), and its kind. ``want`` only words the error for an unknown name."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        raw, base = read_raw(path)
    else:
        name = str(name_or_path)
        closed, opened = preset_names(), open_preset_names()
        if name in closed:
            raw, base = read_raw(name)
        elif name in opened:
            item = resources.files(OPEN_PRESETS).joinpath(f"{name}.toml")
            raw, base = read_raw(Path(str(item)))
        elif want == "open":
            raise ScenarioError(f"unknown open scenario {name!r}: must be a TOML file or one of {', '.join(opened)}")
        else:
            raise ScenarioError(f"unknown scenario {name!r}: must be a TOML file or one of {', '.join(closed)} "
                                f"(open: {', '.join(opened)})")
    return raw, base, ("open" if is_open(raw) else "closed")


def closed_from_raw(raw: dict[str, Any], base: Path | None, overrides: Iterable[str] = ()):
    """Override and validate a closed scenario already read by :func:`read_scenario` (``raw`` is changed):
    :func:`sumo_vring.scenario.load.load_scenario` without the reading."""
    from sumo_vring.scenario.load import apply_override
    from sumo_vring.scenario.model import Scenario
    for item in overrides:
        apply_override(raw, item)
    return Scenario.from_dict(raw, base_dir=base)
