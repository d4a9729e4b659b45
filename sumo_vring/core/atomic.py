"""Atomic file output: write beside the target under a temporary name, then rename into place.

An error or Ctrl-C therefore never leaves a half-written file behind (standard library only, so the
analysis package can use it without importing the simulation side).
"""

from __future__ import annotations

import contextlib
import io
import os
import tempfile
from pathlib import Path
from typing import Callable, Iterator


def current_umask() -> int:
    """The process umask (read without changing it)."""
    mask = os.umask(0)
    os.umask(mask)
    return mask


#: the random characters tempfile.mkstemp puts between prefix and suffix
RANDOM_CHARS = 8


def name_max(folder: Path) -> int:
    """The longest file name ``folder``'s file system takes [bytes] (255 where it does not say)."""
    try:
        return os.pathconf(folder, "PC_NAME_MAX")
    except (OSError, ValueError):
        return 255


def hidden_prefix(folder: Path, stem: str, suffix: str = "") -> str:
    """``.<stem>.``, the stem shortened so that prefix, tempfile's random characters and ``suffix`` fit in one
    file name of ``folder``."""
    room = name_max(folder) - len(os.fsencode(suffix)) - 2 - RANDOM_CHARS
    while stem and len(os.fsencode(stem)) > room:
        stem = stem[:-1]
    return f".{stem}."


def temporary_beside(path: Path) -> Path:
    """A new empty file beside ``path``, hidden, with its suffix (so savefig / np.savez pick the same format):
    ``.<stem>.<random><suffix>``, readable only by its owner until :func:`publish_mode`. The stem is shortened
    where the whole would exceed the folder's longest file name (a ``path`` whose own name fits must not fail
    on its temporary one)."""
    fd, tmp = tempfile.mkstemp(prefix=hidden_prefix(path.parent, path.stem, path.suffix), suffix=path.suffix,
                               dir=path.parent)
    os.close(fd)
    return Path(tmp)


def publish_mode(tmp: str | Path) -> None:
    """Give a temporary file the mode a plain ``open`` would have given it (0666 less the umask)."""
    os.chmod(tmp, 0o666 & ~current_umask())


@contextlib.contextmanager
def replacing(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (:func:`temporary_beside`); on success it replaces ``path``, on
    any error it is removed."""
    path = Path(path)
    tmp = temporary_beside(path)
    try:
        yield tmp
        publish_mode(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write(path: str | Path, write: Callable[[io.TextIOBase], None]) -> Path:
    """Write a text file through ``write(handle)``, atomically (see :func:`replacing`)."""
    with replacing(path) as tmp, open(tmp, "w", newline="") as handle:
        write(handle)
    return Path(path)
