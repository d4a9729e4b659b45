"""The JSON record a resumable folder keeps of what it holds (``sweep.json``, ``study.json``): read and
checked before anything is written, so that a folder of another run is refused in one line and a corrupt
file is named and left as it is."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping

from sumo_vring.core.errors import InputError


def corrupt(error: type[InputError], path: Path, why: str) -> InputError:
    """The one-line error of a corrupt file of a resumable folder (it is never touched)."""
    return error(f"{str(path)!r} is corrupt ({why}): it was left as it is; move it away or use another "
                 f"--out folder")


def differing_record(path: Path, meta: Mapping[str, Any], *, error: type[InputError], kind: str,
                     tables: tuple[str, ...] = ()) -> dict[str, Any] | None:
    """The record in ``path`` if it is not ``meta`` (None: absent or the same); ``error`` (one line) when it
    cannot be read, is not UTF-8 JSON, or is not a ``kind`` record (an object with the ``tables``)."""
    if not path.exists():
        return None
    try:
        old = json.loads(path.read_bytes().decode("utf-8"))
    except OSError as exc:
        raise error(f"{str(path)!r}: cannot be read: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise corrupt(error, path, f"not UTF-8 text at byte {exc.start}") from None
    except json.JSONDecodeError as exc:
        raise corrupt(error, path, f"invalid JSON: {exc.msg} at line {exc.lineno} column {exc.colno}") from None
    missing = next((t for t in tables if not isinstance(old, dict) or not isinstance(old.get(t), dict)), None)
    if not isinstance(old, dict) or missing is not None:
        raise corrupt(error, path, f"not a {kind} record" + (f": no {missing!r} table" if missing else ""))
    return None if old == dict(meta) else old
