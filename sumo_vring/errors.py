"""Every error the package raises for bad input, in one module that everything imports.

Each is a :class:`ValueError` whose message is one line naming the field (or file, or flag) and the allowed
values; the command-line entry points print it and exit 2 (see :mod:`sumo_vring.cli_common`).
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad input of any kind: one line, exit 2, nothing written."""


class ScenarioError(InputError):
    """Invalid scenario: the message names the field and the allowed values, in one line."""


class SweepError(InputError):
    """Invalid sweep: the message says which grid axis, point or file and why, in one line."""


class OutputError(InputError):
    """An output location that cannot be used (a file where a folder must go, read-only, ...)."""


class DataError(InputError):
    """A run folder, recording or fit request that cannot be used (compare, identify): one line naming it."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so that every ``finally`` and ``except KeyboardInterrupt`` runs."""

    signum = 15
