"""Ctrl-C and SIGTERM at every moment of an entry point's life: one line and exit 130 / 143, never a traceback.

An entry point lives in three phases:

* start-up, from its first line (:func:`guard_start`, called before the heavy imports) until
  :func:`sumo_vring.core.cli_common.run_command` starts: nothing is written yet, so a signal prints one line and
  exits at once (``os._exit``: a SystemExit raised inside an import can be swallowed by a library's
  ``except BaseException``, and the command would then run on);
* the command (:func:`interrupts_once`): the first signal raises KeyboardInterrupt (SIGTERM:
  :class:`~sumo_vring.core.errors.Terminated`), and later ones are ignored so that the clean-up of the first one
  (temporary folders, workers) is not cut short; ``run_command`` prints the line saying what was kept;
* shut-down, after the command returned: the outputs are complete; a signal prints one line (unless the
  command already printed its interruption) and, once the other exit handlers have run, sets the exit code
  (an entry point may then end at once with :func:`exit_now`, without the interpreter's tear-down).

This module imports only small standard modules (sumo_vring.core.errors only when a signal comes), so that
:func:`guard_start` is in place a few milliseconds after the process starts.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import signal
import sys
import threading
from typing import Iterator, NoReturn

HELD_SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: the entry point as the handlers see it: its name, its phase ("start", "run", "done"), the signal received
#: outside the command, and whether the one line of an interruption was printed
life: dict = {"prog": "", "phase": "start", "received": [], "said": False}
_interrupting: list[int] = []     # the signal that interrupted the running command (later ones are ignored)


def guard_start(prog: str) -> None:
    """Call first thing in an entry point: from here on a signal outside the command is one line and exit
    128 + signal (main thread only; a plain import of the package never calls it)."""
    if threading.current_thread() is not threading.main_thread():
        return
    life.update(prog=prog, phase="start", received=[], said=False)
    for signum in HELD_SIGNALS:
        signal.signal(signum, _outside_command)
    atexit.register(_exit_code)   # registered first, so it runs last


def guard_module_start() -> None:
    """:func:`guard_start` for ``python -m sumo_vring.<module>``: called by the package's face, which Python
    imports before the module while ``sys.argv[0]`` is still "-m"."""
    argv = list(getattr(sys, "orig_argv", []))
    if sys.argv[:1] == ["-m"] and "-m" in argv[:-1]:
        guard_start(f"python -m {argv[argv.index('-m') + 1]}")


def _outside_command(signum, frame) -> None:
    """A signal before the command started (stop now: nothing is written) or after it ended (let the
    shut-down finish; :func:`_exit_code` then exits with the signal's code)."""
    if life["received"] or (life["phase"] != "start" and life["said"]):
        return                      # the first signal's line and exit code stand
    life["received"].append(signum)
    if life["phase"] == "start":   # nothing written yet: end now (an exception could be swallowed by an import)
        _say(f"{life['prog']}: interrupted while starting: nothing written")
        os._exit(128 + signum)
    _say(f"{life['prog']}: interrupted while exiting: every output was already complete")


def _say(line: str) -> None:
    life["said"] = True
    with contextlib.suppress(Exception):   # no usable stderr: the exit code still says it
        os.write(sys.stderr.fileno(), (line + "\n").encode())


def _exit_code() -> None:
    """The last exit handler (temporary folders removed, workers joined before it): a signal received after
    the command ended sets the exit code. From here on signals are ignored: the interpreter's own shut-down
    would otherwise put the default handlers back, and a Ctrl-C in its last milliseconds would kill the
    process by the signal after its line was printed (an ignored signal stays ignored through it)."""
    for signum in HELD_SIGNALS:
        signal.signal(signum, signal.SIG_IGN)
    if life["phase"] == "done" and life["received"]:
        with contextlib.suppress(Exception):
            sys.stdout.flush()
            sys.stderr.flush()
        os._exit(128 + life["received"][0])


def exit_now(code: int | None) -> NoReturn:
    """End an entry point with ``code`` once every exit handler has run (temporary folders removed, workers
    joined, a signal's exit code set by :func:`_exit_code`, which runs last), skipping only the interpreter's
    own tear-down of every module and object (0.1-0.2 s with numpy, libsumo, numba and matplotlib loaded:
    every output is written and closed by then); with another thread still running, the ordinary exit."""
    if threading.active_count() > 1:
        sys.exit(code)
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):   # a reader that went away: the exit code still says it
            stream.flush()
    os._exit(code or 0)


def _interrupt(signum, frame) -> None:
    """The first SIGINT / SIGTERM raises KeyboardInterrupt / Terminated; later ones are ignored."""
    if _interrupting:
        return
    _interrupting.append(signum)
    from sumo_vring.core.errors import Terminated
    raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()


def interrupted_once() -> None:
    """An interruption is being handled (also one raised by other means): ignore further signals."""
    _interrupting[:] = _interrupting or [signal.SIGINT]


def leave_command() -> None:
    """The command returned: from now on a signal belongs to the shut-down."""
    life["phase"] = "done"


@contextlib.contextmanager
def interrupts_once() -> Iterator[None]:
    """While inside, SIGINT and SIGTERM interrupt once (:func:`_interrupt`); the previous handlers come back
    after (a caller in the same process, e.g. a test, keeps its own). Main thread only."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _interrupting.clear()
    previous = {signum: signal.signal(signum, _interrupt) for signum in HELD_SIGNALS}
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, signal.SIG_DFL if handler is None else handler)   # None: set outside Python


# guarded from this import on: `python -m sumo_vring.<module>` (imported by the package's face), or a script
# that sets ENTRY_POINT = "<its name>" before importing this module (run_scenario.py)
if sys.argv[:1] == ["-m"]:
    guard_module_start()
elif isinstance(getattr(sys.modules.get("__main__"), "ENTRY_POINT", None), str):
    guard_start(sys.modules["__main__"].ENTRY_POINT)
