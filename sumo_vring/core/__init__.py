"""The project's plumbing, below everything else: error types, one-line errors and exit codes, interrupts,
output-folder safety and atomic writes. Imports nothing of the model or of SUMO."""
