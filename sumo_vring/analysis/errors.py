"""Exceptions of the analysis package (subclass ValueError; only the CLI turns them into exit code 2)."""


class AnalysisError(ValueError):
    """Bad input to the stability analysis: the message names the field and the allowed values."""
