"""What every command-line entry point shares: one-line errors, exit codes and interruption.

Exit codes: 0 ok; 1 some run collided or went unstable (the others still ran); 2 bad input (one line on
stderr naming the field, flag or file, nothing written); 130 Ctrl-C (SIGINT); 143 SIGTERM. On an
interruption the command prints one line saying what was kept, and leaves no temporary file behind.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
from typing import Callable, Iterator

from sumo_vring.errors import InputError, Terminated

EXIT_OK, EXIT_RUN_FAILED, EXIT_BAD_INPUT = 0, 1, 2
EXIT_SIGINT, EXIT_SIGTERM = 128 + signal.SIGINT, 128 + signal.SIGTERM


class OneLineParser(argparse.ArgumentParser):
    """argparse with its usage errors as one line and exit 2."""

    def error(self, message: str):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}\n")


def _raise_terminated(signum, frame) -> None:
    raise Terminated()


@contextlib.contextmanager
def sigterm_as_interrupt() -> Iterator[None]:
    """While inside, SIGTERM raises :class:`Terminated` (a KeyboardInterrupt) like Ctrl-C does."""
    try:
        previous = signal.signal(signal.SIGTERM, _raise_terminated)
    except ValueError:   # not the main thread: leave signals alone
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def run_command(prog: str, body: Callable[[], int], *, kept: Callable[[], str] = lambda: "nothing written") -> int:
    """Run a command's ``body`` and turn bad input and interruptions into one line and an exit code.

    ``kept()`` says, after an interruption, what stays on disk (e.g. "3 finished runs kept in out")."""
    try:
        with sigterm_as_interrupt():
            return body()
    except InputError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt as exc:
        # a second signal while cleaning up must not print a traceback either
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        print(f"{prog}: interrupted: {kept()}", file=sys.stderr)
        return EXIT_SIGTERM if isinstance(exc, Terminated) else EXIT_SIGINT
    except MemoryError:
        print(f"{prog}: error: out of memory: make the run smaller (fewer vehicles, steps or grid points)",
              file=sys.stderr)
        return EXIT_RUN_FAILED
