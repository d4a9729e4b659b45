"""Whether sumo-gui can open its window: checked before a ``--gui`` run starts (sumo-gui would otherwise fail
to open the display and TraCI would start it again and again, a minute of "Retrying" lines)."""

from __future__ import annotations

import os
import re
import socket

from sumo_vring.core.errors import ScenarioError

#: seconds to wait for an X server to accept a connection
CONNECT_TIMEOUT = 2.0


def unreachable_display() -> str | None:
    """Why sumo-gui could not open a window here (None: it can, or the display is of a form not checked): no
    ``DISPLAY`` (nor ``WAYLAND_DISPLAY``), or no X server accepting a connection at ``DISPLAY`` (``:N`` or
    ``unix:N``: its socket /tmp/.X11-unix/XN, or Linux's abstract one of that name; ``host:N``: TCP port
    6000 + N)."""
    display = os.environ.get("DISPLAY", "")
    if not display:
        return None if os.environ.get("WAYLAND_DISPLAY") else "no display (DISPLAY is not set)"
    m = re.fullmatch(r"(?P<host>[^:/]*):(?P<num>\d+)(\.\d+)?", display)
    if m is None:
        return None
    host, num = m["host"], int(m["num"])
    if host in ("", "unix"):
        targets = [(socket.AF_UNIX, f"/tmp/.X11-unix/X{num}"), (socket.AF_UNIX, f"\0/tmp/.X11-unix/X{num}")]
    else:
        targets = [(socket.AF_INET, (host, 6000 + num))]
    for family, address in targets:
        try:
            with socket.socket(family, socket.SOCK_STREAM) as s:
                s.settimeout(CONNECT_TIMEOUT)
                s.connect(address)
            return None
        except (OSError, UnicodeError):
            continue
    return f"no X server answers at DISPLAY = {display!r}"


def check_display() -> None:
    """``--gui`` without a window to open: one line (ScenarioError) before anything runs."""
    why = unreachable_display()
    if why is not None:
        raise ScenarioError(f"--gui: {why}: run headless without --gui, or under xvfb-run")
