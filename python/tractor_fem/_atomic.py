"""Atomic writes that respect the umask: a file, or several files of one run, appear complete or
not at all.

Temporary files live next to their target (a rename within one file system is atomic) under a
hidden name; they get the mode an ordinary ``open`` would give (``0o666 & ~umask``), not the
``0o600`` of :func:`tempfile.mkstemp`, and they are removed on any exception, ``KeyboardInterrupt``
and ``SystemExit`` included (the command line turns SIGTERM into ``SystemExit``).

Folders are made as :func:`os.mkdir` makes them (``0o777 & ~umask``); the folders a run makes
for its outputs are removed again when it leaves them empty (it failed or was interrupted).
An error about a temporary name is reported under the name the caller gave.
"""

from __future__ import annotations

import errno
import os
import shutil
import tempfile
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

__all__ = ["StagedOutputs", "atomic_write", "file_mode", "make_folder", "probe_folder", "remove_empty", "umask"]

_UMASK_LOCK = threading.Lock()


def umask() -> int:
    """The process umask, read without changing it where the system allows (Linux
    ``/proc/self/status``); elsewhere set and restored under a lock."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    with _UMASK_LOCK:  # pragma: no cover (systems without /proc)
        mask = os.umask(0o022)
        os.umask(mask)
    return mask  # pragma: no cover


def file_mode() -> int:
    """The mode of a new regular file: ``0o666 & ~umask``."""
    return 0o666 & ~umask()


def _renamed(exc: OSError, path: Path, what: str = "") -> OSError:
    """``exc`` (same class and errno) naming ``path`` instead of a temporary name; ``what``
    words the failure before the system's reason (kept plain for a permission error)."""
    reason = exc.strerror or str(exc)
    if what and not isinstance(exc, PermissionError):
        reason = f"{what} ({reason})"
    return type(exc)(exc.errno or errno.EIO, reason, str(path))


def make_folder(folder: str | os.PathLike[str]) -> list[Path]:
    """Make ``folder`` and its missing parents; return the folders made, deepest first (for
    :func:`remove_empty`). An :class:`OSError` names ``folder``: ``NotADirectoryError`` when
    it or a parent is a file, else the reason the system gives."""
    target = Path(folder)
    missing = []
    p = target
    while not os.path.lexists(p) and p != p.parent:
        missing.append(p)
        p = p.parent
    if os.path.lexists(p) and not p.is_dir():
        raise NotADirectoryError(errno.ENOTDIR, f"cannot be the output folder: {p} is not a folder", str(target))
    made: list[Path] = []
    for q in reversed(missing):
        try:
            q.mkdir()
        except FileExistsError:
            if q.is_dir():  # made meanwhile by someone else: theirs, not removed
                continue
            remove_empty(made[::-1])
            raise NotADirectoryError(errno.ENOTDIR, f"cannot be the output folder: {q} is not a folder", str(target)) from None
        except OSError as exc:
            remove_empty(made[::-1])
            raise _renamed(exc, target, "cannot create the folder") from None
        made.append(q)
    return made[::-1]


def remove_empty(folders: list[Path]) -> None:
    """Remove ``folders`` (deepest first) while they are empty; stop at the first that is not."""
    for f in folders:
        try:
            os.rmdir(f)
        except OSError:
            return


def probe_folder(folder: str | os.PathLike[str]) -> None:
    """Check, before a long computation, that outputs can be written into ``folder``: make it
    (and its parents) and a hidden folder in it, then remove all of these again. Raises the
    :class:`OSError` of :func:`make_folder`, or one naming ``folder`` that cannot be written."""
    target = Path(folder)
    made = make_folder(target)
    try:
        os.rmdir(tempfile.mkdtemp(dir=target, prefix=".probe.", suffix=".tmp"))
    except OSError as exc:
        raise _renamed(exc, target, "cannot write into the folder") from None
    finally:
        remove_empty(made)


def atomic_write(path: str | os.PathLike[str], write: Callable[[Path], Any]) -> Path:
    """Call ``write(tmp)`` on a temporary path in the folder of ``path`` (created if missing),
    then rename it to ``path``: an interrupted or failed write never leaves a truncated file,
    and the temporary file is removed. Returns ``path`` as a :class:`~pathlib.Path`."""
    target = Path(path)
    made = make_folder(target.parent)
    try:
        fd, name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    except OSError as exc:
        remove_empty(made)
        raise _renamed(exc, target, "cannot write") from None
    tmp = Path(name)
    try:
        os.fchmod(fd, file_mode())
        os.close(fd)
        write(tmp)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        remove_empty(made)
        raise
    return target


class StagedOutputs:
    """All the output files of one run, written into a hidden folder inside ``folder`` and
    renamed into place together by :meth:`commit` (so a failure while writing any of them leaves
    the previous outputs as they were). Leaving the ``with`` block removes the hidden folder and
    whatever is still in it, and the folders made for ``folder`` if they are left empty.

    ``path(name)`` is where to write the output ``name``; ``commit()`` moves every staged file
    to ``folder / name`` and returns the final paths in the order they were staged.
    """

    def __init__(self, folder: str | os.PathLike[str], stem: str) -> None:
        self.folder = Path(folder)
        self.stem = stem
        self._staging: Path | None = None
        self._names: list[str] = []
        self._made: list[Path] = []

    def __enter__(self) -> StagedOutputs:
        self._made = make_folder(self.folder)
        try:
            self._staging = Path(tempfile.mkdtemp(dir=self.folder, prefix=f".{self.stem}.", suffix=".tmp"))
        except OSError as exc:
            self.discard()
            raise _renamed(exc, self.folder, "cannot write into the folder") from None
        return self

    def __exit__(self, *exc: object) -> None:
        self.discard()

    @property
    def staging(self) -> Path:
        if self._staging is None:
            raise RuntimeError("StagedOutputs: use it in a with block")
        return self._staging

    def path(self, name: str) -> Path:
        if name in self._names:
            raise ValueError(f"output {name!r} staged twice")
        self._names.append(name)
        return self.staging / name

    def commit(self) -> list[Path]:
        mode = file_mode()
        for name in self._names:  # refuse before the first rename what would stop a later one
            if (self.folder / name).is_dir():
                raise IsADirectoryError(21, "is a folder, not an output file", str(self.folder / name))
        out = []
        for name in self._names:
            src = self.staging / name
            if not src.exists():
                continue
            os.chmod(src, mode)
            dst = self.folder / name
            os.replace(src, dst)
            out.append(dst)
        return out

    def discard(self) -> None:
        if self._staging is not None:
            shutil.rmtree(self._staging, ignore_errors=True)
            self._staging = None
        remove_empty(self._made)
        self._made = []


@contextmanager
def staged(folder: str | os.PathLike[str], stem: str) -> Iterator[StagedOutputs]:
    """``with staged(folder, stem) as out: ...``: a :class:`StagedOutputs` that is discarded on
    leaving the block (call ``out.commit()`` inside it to keep the files)."""
    with StagedOutputs(folder, stem) as out:
        yield out
