"""Output locations: checked before anything is computed, written only inside the folder the user named.

* :func:`check_identifier`: a name that becomes a file or folder name is an identifier
  (``[A-Za-z0-9][A-Za-z0-9._-]*``, at most 100 characters), never a path.
* :func:`check_out`: ``--out`` must be (or be creatable as) a writable folder, and none of the entries that
  will be written into it may exist as the wrong kind (a file where a run folder goes, ...). Nothing is
  created: a refused ``--out`` leaves the disk as it was.
* :class:`OutputRoot`: creates ``--out`` (and missing parents) on first use and removes what it created if
  the command ends without writing anything into it (bad input, Ctrl-C), so no empty ``--out`` is left.
* :func:`run_folder`: a run folder ``OUT/<name>`` is built under a temporary name inside ``OUT`` and swapped
  into place at the end; an old folder of the same name is moved aside first and then deleted. Several
  processes writing the same ``OUT/<name>`` at once never fail: the last one to finish wins.

Every path this module deletes or replaces is ``OUT/<identifier>`` or a temporary entry it created inside
``OUT`` (``.<name>.tmp-*``, ``.<name>.old-*``).
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import shutil
import tempfile
from pathlib import Path
from typing import Iterable, Iterator

from sumo_vring.core.atomic import current_umask
from sumo_vring.core.errors import OutputError

IDENTIFIER = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]*")
IDENTIFIER_MAX = 100
#: how often a run folder swap is retried when another process swaps the same folder at the same time
SWAP_ATTEMPTS = 100


def is_identifier(value: object) -> bool:
    return isinstance(value, str) and len(value) <= IDENTIFIER_MAX and IDENTIFIER.fullmatch(value) is not None


def check_identifier(where: str, value: object, error: type[ValueError] = OutputError) -> str:
    """``value`` if it is an identifier (see the module docstring), else ``error`` naming ``where``."""
    if not is_identifier(value):
        raise error(f"{where} = {value!r}: must be an identifier [A-Za-z0-9][A-Za-z0-9._-]* of at most "
                    f"{IDENTIFIER_MAX} characters (a name, not a path)")
    return str(value)


def folder_arg(text: str) -> Path:
    """argparse ``type`` of an output folder flag: a non-empty path (``Path("")`` would be the current folder)."""
    if not text.strip():
        import argparse
        raise argparse.ArgumentTypeError("'': must name a folder")
    return Path(text)


def _nearest_existing(path: Path) -> Path:
    probe = path
    while not probe.exists() and not probe.is_symlink():
        if probe.parent == probe:
            break
        probe = probe.parent
    return probe


def check_out(out: str | Path, *, folders: Iterable[str] = (), files: Iterable[str] = (),
              flag: str = "--out") -> Path:
    """Check that ``out`` can receive the sub-folders ``folders`` and files ``files``; create nothing.

    Raises :class:`OutputError` (one line) when ``out`` is an existing file, lies under a file, is not
    writable, or when an entry that must be a folder (a file) exists as a file (a folder), or when the
    system cannot even look at it (a name too long)."""
    if str(out).strip() == "":           # Path("") would silently be the current folder
        raise OutputError(f"{flag} '': must name a folder")
    try:
        return _check_out(Path(out), folders, files, flag)
    except OSError as exc:
        what = f"{str(exc.filename)!r} " if exc.filename and str(exc.filename) != str(out) else ""
        raise OutputError(f"{flag} {str(out)!r}: {what}cannot be used ({exc.strerror or exc})") from None


def _check_out(out: Path, folders: Iterable[str], files: Iterable[str], flag: str) -> Path:
    if out.exists() and not out.is_dir():
        raise OutputError(f"{flag} {str(out)!r}: is an existing file, not a folder")
    probe = _nearest_existing(out.absolute())
    if not probe.is_dir():
        raise OutputError(f"{flag} {str(out)!r}: {str(probe)!r} is a file, so no folder can be made under it")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise OutputError(f"{flag} {str(out)!r}: {str(probe)!r} is not writable")
    if out.is_dir():
        for name in folders:
            entry = out / name
            if (entry.exists() or entry.is_symlink()) and (entry.is_symlink() or not entry.is_dir()):
                raise OutputError(f"{flag} {str(out)!r}: {str(entry)!r} exists and is not a folder: a run "
                                  f"folder must go there")
            if entry.is_dir() and not os.access(entry, os.W_OK | os.X_OK):
                raise OutputError(f"{flag} {str(out)!r}: {str(entry)!r} is not writable")
        for name in files:
            entry = out / name
            if entry.is_dir() or entry.is_symlink():
                raise OutputError(f"{flag} {str(out)!r}: {str(entry)!r} exists and is not a regular file")
    return out


@contextlib.contextmanager
def folder_lock(folder: str | Path) -> Iterator[None]:
    """Hold an exclusive lock on ``folder`` itself (flock on its descriptor; no lock file is left): the
    renames that publish a set of files happen under it, so two processes writing the same set never
    interleave and the last complete set wins."""
    import fcntl
    fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)   # releases the lock


def check_space(out: str | Path, needed: float, what: str, hint: str, flag: str = "--out") -> None:
    """OutputError unless the file system of ``out`` has ``needed`` bytes free (``what`` needs them)."""
    probe = _nearest_existing(Path(out).absolute())
    free = shutil.disk_usage(probe if probe.is_dir() else probe.parent).free
    if needed > free:
        raise OutputError(f"{flag} {str(out)!r}: {what} need about {needed / 1e9:.3g} GB, only {free / 1e9:.3g} GB "
                          f"are free there: {hint}")


class OutputRoot:
    """The ``--out`` folder of one command (see the module docstring).

    ``with OutputRoot(out) as root: root.ensure()`` creates it when first needed; on leaving, the folders it
    created are removed again if they are still empty."""

    def __init__(self, out: str | Path, flag: str = "--out"):
        self.path = Path(out)
        self.flag = flag
        self._created: list[Path] = []

    def ensure(self) -> Path:
        if not self.path.is_dir():
            missing = []
            probe = self.path.absolute()
            while not probe.exists():
                missing.append(probe)
                probe = probe.parent
            for folder in reversed(missing):
                try:
                    folder.mkdir()
                    self._created.append(folder)
                except FileExistsError:   # another process made it meanwhile
                    pass
                except OSError as exc:    # e.g. under /proc: not foreseeable by check_out
                    raise OutputError(f"{self.flag} {str(self.path)!r}: cannot be written: cannot write there "
                                      f"({exc.strerror})") from None
        return self.path

    def __enter__(self) -> "OutputRoot":
        return self

    def __exit__(self, *exc) -> None:
        for folder in reversed(self._created):
            with contextlib.suppress(OSError):   # not empty (something was written): keep it
                folder.rmdir()
        self._created.clear()


@contextlib.contextmanager
def file_folder(out: Path, flag: str = "--out") -> Iterator[Path]:
    """The folder of the output file ``out``, made now (removed again on leaving when nothing was written into
    it) and proven able to take a file: a temporary file is made and removed there, so a folder where even root
    cannot create one (/proc, /sys) or a name too long is one line (OutputError) before any work is done."""
    from sumo_vring.core.atomic import name_max, temporary_beside
    from sumo_vring.core.cli_common import signals_deferred
    with OutputRoot(out.parent, flag) as root:
        try:
            root.ensure()
            if len(os.fsencode(out.name)) > name_max(out.parent):
                raise OSError(errno.ENAMETOOLONG, os.strerror(errno.ENAMETOOLONG), str(out))
            with signals_deferred():   # a Ctrl-C here must not leave the probe behind
                os.unlink(temporary_beside(out))
        except OSError as exc:
            raise unwritable(out, exc, flag) from None
        yield out.parent


def unwritable(out: Path, exc: OSError, flag: str = "--out") -> OutputError:
    """The one line of an output file ``out`` whose folder cannot take it (``exc``: what the system said)."""
    return OutputError(f"{flag} {str(out)!r}: cannot write in the folder {str(out.parent)!r} "
                       f"({exc.strerror or exc})")


def _swap_into_place(tmp: Path, final: Path) -> None:
    """Replace ``final`` (a folder or nothing) by the folder ``tmp``, both inside one parent."""
    parent = final.parent
    for _ in range(SWAP_ATTEMPTS):
        old = None
        if final.is_dir() and not final.is_symlink():
            old = Path(tempfile.mkdtemp(prefix=f".{final.name}.old-", dir=parent))
            try:
                os.replace(final, old)        # replaces the empty placeholder atomically
            except FileNotFoundError:        # another process moved it first
                old.rmdir()
                old = None
        try:
            os.rename(tmp, final)
        except OSError as exc:
            if exc.errno not in (errno.ENOTEMPTY, errno.EEXIST):
                raise
            continue                          # another process put its folder there meanwhile: again
        finally:
            if old is not None:
                shutil.rmtree(old, ignore_errors=True)
        return
    raise OutputError(f"{str(final)!r}: could not be replaced: other processes keep writing it")


@contextlib.contextmanager
def run_folder(root: OutputRoot, name: str) -> Iterator[Path]:
    """Yield a temporary folder inside ``root``; on success it becomes ``root/<name>`` (see the module
    docstring), on any error or interruption it is removed and ``root/<name>`` stays as it was."""
    check_identifier("run folder name", name)
    parent = root.ensure()
    final = parent / name
    if final.is_symlink() or (final.exists() and not final.is_dir()):
        raise OutputError(f"{str(final)!r} exists and is not a folder: a run folder must go there")
    tmp = Path(tempfile.mkdtemp(prefix=f".{name}.tmp-", dir=parent))
    try:
        yield tmp
        os.chmod(tmp, 0o777 & ~current_umask())
        _swap_into_place(tmp, final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
