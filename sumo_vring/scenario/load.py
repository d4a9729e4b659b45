"""Loading scenarios: presets and TOML files, ``--set KEY=VALUE`` overrides."""

from __future__ import annotations

import dataclasses
import tomllib
from importlib import resources
from pathlib import Path
from typing import Any, Iterable

from sumo_vring.core.errors import ScenarioError
from sumo_vring.scenario.model import Scenario
from sumo_vring.scenario.parts import PRESET_PACKAGE, TABLE_KEYS, TOP_KEYS, LeadProfile


#: tables of a vehicle entry that ``<vehicle id>.<table>.<key>`` sets one key of
SUBTABLES = ("link", "replay", "initial", "headway_to")
#: deepest nesting of tables and arrays a scenario may have (the deepest documented key has 4 levels, e.g.
#: ``vehicles[i].replay.file`` or ``lead.accel[i][j]``): deeper input is refused before anything recurses on it
NESTING_MAX = 16
#: the UTF-8 byte-order mark some editors (Excel's "CSV UTF-8", Notepad) write at the start of a file
BOM = "\ufeff"


def nesting_depth(value: Any) -> int:
    """Levels of tables and arrays in a parsed TOML value (0 for a scalar), walked without recursion."""
    depth, level = 0, [(value, 0)]
    while level:
        item, d = level.pop()
        if isinstance(item, (dict, list)):
            depth = max(depth, d + 1)
            if depth > NESTING_MAX:
                return depth
            level.extend((child, d + 1) for child in (item.values() if isinstance(item, dict) else item))
    return depth


def parse_toml(text: str, where: str) -> dict[str, Any]:
    """Parse TOML text (a leading byte-order mark is dropped); ``where`` names the file or ``--set`` in the
    one-line error for invalid TOML or nesting deeper than :data:`NESTING_MAX` levels."""
    try:
        raw = tomllib.loads(text.removeprefix(BOM))
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{where}: invalid TOML: {exc}") from None
    except RecursionError:   # tomllib recurses once per nested array or inline table
        raw = None
    return _shallow(raw, where)


def _shallow(raw: dict[str, Any] | None, where: str) -> dict[str, Any]:
    """``raw`` if it nests at most :data:`NESTING_MAX` levels (None: too deep for the parser itself)."""
    if raw is None or nesting_depth(raw) > NESTING_MAX:
        raise ScenarioError(f"{where}: tables and arrays nested more than {NESTING_MAX} levels deep (no scenario "
                            f"key nests deeper than 4)")
    return raw


def preset_names() -> list[str]:
    """Names of the shipped presets (TOML files in sumo_vring/presets)."""
    return sorted(p.name[:-5] for p in resources.files(PRESET_PACKAGE).iterdir() if p.name.endswith(".toml"))


def read_raw(name_or_path: str | Path) -> tuple[dict[str, Any], Path | None]:
    """The raw dict of a preset name or a TOML path, and the directory relative paths resolve against."""
    path = Path(name_or_path)
    if path.suffix == ".toml" or path.exists():
        if not path.is_file():
            raise ScenarioError(f"scenario file {str(path)!r} does not exist")
        try:
            text, base = path.read_text(encoding="utf-8"), path.resolve().parent
        except (OSError, UnicodeDecodeError) as exc:
            raise ScenarioError(f"scenario file {str(path)!r}: cannot be read as UTF-8 TOML: {exc}") from None
    else:
        names = preset_names()
        if str(name_or_path) not in names:
            raise ScenarioError(f"unknown scenario {str(name_or_path)!r}: must be a TOML file or one of "
                                f"{', '.join(names)}")
        text, base = resources.files(PRESET_PACKAGE).joinpath(f"{name_or_path}.toml").read_text(), None
    raw = parse_toml(text, f"scenario {str(name_or_path)!r}")
    raw.setdefault("name", path.stem if base is not None and path.suffix == ".toml" else str(name_or_path))
    return raw, base


def load_scenario(name_or_path: str | Path, overrides: Iterable[str] = ()) -> Scenario:
    """Load a preset or a TOML file, apply ``KEY=VALUE`` overrides, validate."""
    raw, base = read_raw(name_or_path)
    for item in overrides:
        apply_override(raw, item)
    return Scenario.from_dict(raw, base_dir=base)


def parse_value(text: str, where: str = "--set") -> Any:
    """A --set value as TOML (numbers, booleans, arrays, quoted strings), else the bare string; nesting
    deeper than :data:`NESTING_MAX` is refused naming ``where``."""
    try:
        raw = tomllib.loads(f"v = {text}")
    except tomllib.TOMLDecodeError:
        return text
    except RecursionError:
        raw = None
    return _shallow(raw, where)["v"]


def apply_override(raw: dict[str, Any], item: str) -> None:
    """Apply one ``KEY=VALUE``: KEY is a top-level key, ``table.key`` or ``<vehicle id>.<parameter>``.

    ``lead.accel``, ``lead.sine_amplitude`` and ``lead.sine_omega`` set the [lead] table; another
    ``lead.<key>`` (e.g. ``lead.replay``) sets the vehicle whose id is "lead". ``<vehicle id>.<table>.<key>``
    sets one key of the vehicle's ``link``, ``replay``, ``initial`` or ``headway_to`` table."""
    if "=" not in item:
        raise ScenarioError(f"--set {item!r}: must be KEY=VALUE")
    key, text = (part.strip() for part in item.split("=", 1))
    set_path(raw, key, parse_value(text, f"--set {key}"))


def set_path(raw: dict[str, Any], key: str, value: Any) -> None:
    """Set a dotted key (see :func:`apply_override`) in the raw scenario dict."""
    parts = key.split(".")
    head = parts[0]
    if len(parts) == 1 and head in TOP_KEYS and head not in TABLE_KEYS + ("vehicles",):
        raw[head] = value
        return
    entries = [e for e in raw.get("vehicles", []) if e.get("id") == head]
    lead_keys = [f.name for f in dataclasses.fields(LeadProfile)]
    lead_vehicle_key = head == "lead" and entries and parts[-1] not in lead_keys   # e.g. lead.replay
    if len(parts) == 2 and head in TABLE_KEYS and not lead_vehicle_key:
        raw.setdefault(head, {})[parts[1]] = value
        return
    if len(parts) == 2 and entries:
        entries[0][parts[1]] = value
        return
    if len(parts) == 3 and entries and parts[1] in SUBTABLES:
        table = entries[0].setdefault(parts[1], {})
        if isinstance(table, str) and parts[1] == "replay":   # replay = "x.csv" is replay = { file = "x.csv" }
            table = entries[0]["replay"] = {"file": table}
        if isinstance(table, dict):
            table[parts[2]] = value
            return
    ids = [str(e.get("id")) for e in raw.get("vehicles", [])]
    raise ScenarioError(f"unknown key {key!r}: must be one of {', '.join(k for k in TOP_KEYS if k not in TABLE_KEYS + ('vehicles',))}, "
                        f"<table>.<key> with table in {', '.join(TABLE_KEYS)}, or <vehicle id>.<parameter> "
                        f"with id in {', '.join(ids)}")
