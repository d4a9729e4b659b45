"""Where SUMO's executables are: the eclipse-sumo wheel's ``SUMO_HOME``, else ``$SUMO_HOME``, else ``PATH``
(one lookup for ``sumo``, ``sumo-gui`` and ``netconvert``)."""

from __future__ import annotations

import os
import shutil

from sumo_vring.core.errors import NetconvertError


def tool_path(name: str) -> str | None:
    """Path of SUMO's executable ``name`` (e.g. ``"netconvert"``), or None if it is not installed."""
    homes = []
    try:
        import sumo  # the eclipse-sumo wheel

        homes.append(sumo.SUMO_HOME)
    except ImportError:
        pass
    if os.environ.get("SUMO_HOME"):
        homes.append(os.environ["SUMO_HOME"])
    for home in homes:
        path = os.path.join(home, "bin", name)
        if os.access(path, os.X_OK):
            return path
    return shutil.which(name)


def sumo_binary(gui: bool = False) -> str:
    """Path of ``sumo`` / ``sumo-gui``; RuntimeError if neither the wheel nor SUMO_HOME has it."""
    name = "sumo-gui" if gui else "sumo"
    path = tool_path(name)
    if path is None:
        raise RuntimeError(f"{name} not found: install eclipse-sumo or set SUMO_HOME")
    return path


def netconvert_binary() -> str:
    """Path of ``netconvert``; :class:`NetconvertError` if it is not installed."""
    path = tool_path("netconvert")
    if path is None:
        raise NetconvertError("netconvert not found: install eclipse-sumo or set SUMO_HOME")
    return path
