"""What every command-line entry point shares: one-line errors, exit codes and interruption.

Exit codes: 0 ok; 1 some run collided or went unstable (the others still ran); 2 bad input (one line on
stderr naming the field, flag or file, nothing written); 130 Ctrl-C (SIGINT); 143 SIGTERM. On an
interruption the command prints one line saying what was kept, and leaves no temporary file behind.

Interruptions are handled at every moment of an entry point's life (:mod:`sumo_vring.core.interrupts`): inside
:func:`run_command` the first SIGINT / SIGTERM interrupts the work and later ones are ignored so that the
clean-up finishes; before and after it, see :func:`sumo_vring.core.interrupts.guard_start`.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import threading
from typing import Callable, Iterator

from sumo_vring.core.errors import InputError, Terminated
from sumo_vring.core.interrupts import HELD_SIGNALS, interrupted_once, interrupts_once, leave_command, life

EXIT_OK, EXIT_RUN_FAILED, EXIT_BAD_INPUT = 0, 1, 2
EXIT_SIGINT, EXIT_SIGTERM = 128 + signal.SIGINT, 128 + signal.SIGTERM


class OneLineParser(argparse.ArgumentParser):
    """argparse with its usage errors as one line and exit 2."""

    def error(self, message: str):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def _interrupted(prog: str, kept: Callable[[], str], exc: KeyboardInterrupt) -> int:
    """The one line of an interruption and its exit code (a further signal meanwhile is ignored)."""
    interrupted_once()
    print(f"{prog}: interrupted: {kept()}", file=sys.stderr)
    life["said"] = True
    return EXIT_SIGTERM if isinstance(exc, Terminated) else EXIT_SIGINT


def run_command(prog: str, body: Callable[[], int], *, kept: Callable[[], str] = lambda: "nothing written") -> int:
    """Run a command's ``body`` and turn bad input and interruptions into one line and an exit code.

    ``kept()`` says, after an interruption, what stays on disk (e.g. "3 finished runs kept in out"). Inside,
    the first SIGINT / SIGTERM interrupts ``body`` and later ones are ignored until the line is printed (a
    caller in the same process, e.g. a test, gets its own handlers back afterwards)."""
    life["phase"] = "run"
    try:
        with interrupts_once():
            try:
                return body()
            except KeyboardInterrupt as exc:
                return _interrupted(prog, kept, exc)
    except KeyboardInterrupt as exc:   # in the instant between the body's end and the handlers' return
        return _interrupted(prog, kept, exc)
    except InputError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except BrokenPipeError:   # the reader went away (e.g. `| head`): stop quietly, as a shell tool does
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 128 + signal.SIGPIPE
    except MemoryError:
        print(f"{prog}: error: out of memory: make the run smaller (fewer vehicles, steps or grid points)",
              file=sys.stderr)
        return EXIT_RUN_FAILED
    finally:
        leave_command()


pending_signals: list[int] = []      # what signals_deferred() received (forked workers inherit a copy)


@contextlib.contextmanager
def signals_deferred(*, deliver: bool = True) -> Iterator[None]:
    """SIGINT and SIGTERM received inside are acted on only when leaving (main thread only).

    For steps that must not be cut in the middle: renames that belong together, and the forks of pool
    workers (a KeyboardInterrupt raised inside Python's at-fork handlers is printed and lost, and one
    raised between two forks leaves a worker the pool does not know). The handlers are replaced by one that
    only records the signal (blocking the signal would not do: numpy's BLAS threads would still take it).
    On leaving, the recorded signal's previous handler is called (``deliver=False``: it is dropped)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {signum: signal.getsignal(signum) for signum in HELD_SIGNALS}

    def record(signum, frame) -> None:
        if not pending_signals:
            pending_signals.append(signum)

    for signum in HELD_SIGNALS:
        signal.signal(signum, record)
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, signal.SIG_DFL if handler is None else handler)   # None: set outside Python
        received = pending_signals.pop() if pending_signals else None
        if received is not None and deliver:
            handler = previous[received]
            if callable(handler):
                handler(received, None)              # raises KeyboardInterrupt / Terminated
            elif handler == signal.SIG_DFL:
                os.kill(os.getpid(), received)
