"""The analysis package's error, :class:`sumo_vring.core.errors.AnalysisError` (defined there with every other
error type): bad input to the stability analysis, one line naming the field or flag and the allowed values;
the CLI prints it and exits 2."""

from sumo_vring.core.errors import AnalysisError

__all__ = ["AnalysisError"]
