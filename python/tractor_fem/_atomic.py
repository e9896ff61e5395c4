"""Atomic writes that respect the umask: a file, or several files of one run, appear complete or
not at all.

Temporary files live next to their target (a rename within one file system is atomic) under a
hidden name; they get the mode an ordinary ``open`` would give (``0o666 & ~umask``), not the
``0o600`` of :func:`tempfile.mkstemp`, and they are removed on any exception, ``KeyboardInterrupt``
and ``SystemExit`` included (the command line turns SIGTERM into ``SystemExit``).
"""

from __future__ import annotations

import os
import shutil
import tempfile
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

__all__ = ["StagedOutputs", "atomic_write", "file_mode", "umask"]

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


def atomic_write(path: str | os.PathLike[str], write: Callable[[Path], Any]) -> Path:
    """Call ``write(tmp)`` on a temporary path in the folder of ``path`` (created if missing),
    then rename it to ``path``: an interrupted or failed write never leaves a truncated file,
    and the temporary file is removed. Returns ``path`` as a :class:`~pathlib.Path`."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    tmp = Path(name)
    try:
        os.fchmod(fd, file_mode())
        os.close(fd)
        write(tmp)
        os.replace(tmp, target)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
    return target


class StagedOutputs:
    """All the output files of one run, written into a hidden folder inside ``folder`` and
    renamed into place together by :meth:`commit` (so a failure while writing any of them leaves
    the previous outputs as they were). Leaving the ``with`` block removes the hidden folder and
    whatever is still in it.

    ``path(name)`` is where to write the output ``name``; ``commit()`` moves every staged file
    to ``folder / name`` and returns the final paths in the order they were staged.
    """

    def __init__(self, folder: str | os.PathLike[str], stem: str) -> None:
        self.folder = Path(folder)
        self.stem = stem
        self._staging: Path | None = None
        self._names: list[str] = []

    def __enter__(self) -> StagedOutputs:
        self.folder.mkdir(parents=True, exist_ok=True)
        self._staging = Path(tempfile.mkdtemp(dir=self.folder, prefix=f".{self.stem}.", suffix=".tmp"))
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


@contextmanager
def staged(folder: str | os.PathLike[str], stem: str) -> Iterator[StagedOutputs]:
    """``with staged(folder, stem) as out: ...``: a :class:`StagedOutputs` that is discarded on
    leaving the block (call ``out.commit()`` inside it to keep the files)."""
    with StagedOutputs(folder, stem) as out:
        yield out
