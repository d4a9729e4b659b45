"""Files of the analysis CLI: the output folder is checked before anything is computed, and a command's
files are written as one set, all or none.

Every file of the set is written under a temporary name beside its target (:func:`sumo_vring.core.atomic.replacing`)
and all are renamed into place at the end, with SIGINT/SIGTERM deferred (:func:`sumo_vring.core.cli_common.signals_deferred`) and the folder locked for
those few renames; an error or an
interruption before that removes every temporary file, and the output folder too if this command created it
and it is still empty (:class:`sumo_vring.core.outputs.OutputRoot`).
"""

from __future__ import annotations

import contextlib
from pathlib import Path
from typing import Callable, Mapping

from sumo_vring.core.atomic import replacing
from sumo_vring.core.cli_common import signals_deferred
from sumo_vring.core.errors import OutputError
from sumo_vring.core.outputs import OutputRoot, check_out, folder_lock

class FileSet:
    """The files ``names`` in the folder ``out`` (checked at once, see :func:`check_out`; nothing created)."""

    def __init__(self, out: str | Path, names: list[str], flag: str = "--out"):
        self.out = check_out(out, files=names, flag=flag)
        self.flag = flag
        self.names = list(names)
        self.written: list[str] = []

    def kept(self) -> str:
        """What an interruption leaves on disk (for :func:`sumo_vring.core.cli_common.run_command`)."""
        if self.written:
            return f"all {len(self.written)} files had been written to {self.out}"
        return "nothing written"

    def write(self, writers: Mapping[str, Callable[[Path], None]]) -> list[str]:
        """Call ``writers[name](temporary path)`` for every file, then rename them all; returns the paths."""
        if set(writers) != set(self.names):
            raise ValueError(f"file set: writers for {sorted(writers)}, files {sorted(self.names)}")
        try:
            return self._write(writers)
        except OSError as exc:     # what check_out cannot foresee (a full disk, a read-only mount, ...)
            where = f" ({exc.filename})" if exc.filename else ""
            raise OutputError(f"{self.flag} {str(self.out)!r}: cannot be written: {exc.strerror or exc}{where}; "
                              f"nothing written") from None

    def _write(self, writers) -> list[str]:
        with OutputRoot(self.out, self.flag) as root:
            root.ensure()
            with contextlib.ExitStack() as stack:
                tmps = {name: stack.enter_context(replacing(self.out / name)) for name in self.names}
                for name in self.names:
                    writers[name](tmps[name])
                with signals_deferred(), folder_lock(self.out):   # concurrent writers: last complete set wins
                    stack.close()          # every replacing() renames its file into place
                    self.written = [str(self.out / name) for name in self.names]
        return self.written
