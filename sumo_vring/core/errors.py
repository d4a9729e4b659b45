"""Every error type the package raises, in one module that everything imports (a module raising one
imports it from here, never from another module).

The bad-input errors are :class:`InputError` (a :class:`ValueError`) whose message is one line naming the
field (or file, or flag) and the allowed values; the command-line entry points print it and exit 2 (see
:mod:`sumo_vring.core.cli_common`). Besides them: :class:`NetworkError` and :class:`NetconvertError` of the network
builders, and :class:`Terminated` (SIGTERM raised like Ctrl-C). Not here: ``engines.sumo.SumoDivergence``, an
internal signal between the SUMO engine and its caller that never leaves the run.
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


class AnalysisError(InputError):
    """Bad input to the stability analysis: the message names the field and the allowed values."""


class StudyError(InputError):
    """Bad study input (a flag, the scenario, the road, the --out folder's record): one line, exit 2."""


class NetworkError(ValueError):
    """An argument of a network builder is out of range, or a network file is not of the expected form."""


class NetconvertError(RuntimeError):
    """netconvert failed; the message holds the end of its error output."""


class DesignError(InputError):
    """Bad input of ``python -m sumo_vring.design`` (a flag, the scenario's human model, a fit file)."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C so that every ``finally`` and ``except KeyboardInterrupt`` runs."""

    signum = 15
