"""Solves that are pieces of one longer problem.

A working day is solved in chunks (:func:`tractor_fem.ride.ride_day`); each chunk is a solve of
its own, whose checks judge its own horizon. The verdicts that depend on the horizon (the phase
error a mesh accumulates over it, a modal decoupling's departure within it, whether a contact
reaches a road's bump within it) are wrong for the whole problem, and would change with the
length of the chunks. Inside :func:`pieces` those checks leave them to the caller, which judges
them once for the whole problem. The flag is a context variable: it holds in the thread (or
task) that set it alone, so the cases of a threaded sweep do not see each other's.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar

__all__ = ["in_pieces", "pieces"]

_PIECES: ContextVar[bool] = ContextVar("tractor_fem_pieces", default=False)


@contextmanager
def pieces() -> Iterator[None]:
    """The solves inside are pieces of one problem whose horizon the caller judges."""
    token = _PIECES.set(True)
    try:
        yield
    finally:
        _PIECES.reset(token)


def in_pieces() -> bool:
    """Whether the current solve is a piece of a longer problem (:func:`pieces`)."""
    return _PIECES.get()
