"""Exceptions of the analysis package.

:class:`AnalysisError` is an :class:`sumo_vring.errors.InputError` (hence a ValueError): bad input to the
stability analysis, one line naming the field or flag and the allowed values; the CLI prints it and exits 2.
"""

from sumo_vring.errors import InputError


class AnalysisError(InputError):
    """Bad input to the stability analysis: the message names the field and the allowed values."""
