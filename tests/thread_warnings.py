"""Callers held inside the package's warning handling while another thread raises its own
warnings: the check that the handling is per thread (``warnings.catch_warnings``, process-wide,
takes other threads' warnings while it is open, or drops them, and leaves the state of the last
thread to close it behind)."""

from __future__ import annotations

import threading
import warnings
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

from tractor_fem.sweep.capture import capture_warnings

TIMEOUT = 60.0


@dataclass
class Overlap:
    """What :func:`overlapping` saw: each caller's return value (in caller order), the other
    thread's captured messages, the ``(message, category)`` of every warning shown to the process
    (sorted), whether the warnings state is the one the threads found, and the exceptions the
    callers raised (a caller that raised has None among the results)."""

    results: list[Any]
    others: list[str]
    shown: list[tuple[str, type[Warning]]]
    restored: bool
    errors: list[BaseException]


class Hold:
    """``hold.here()``, called by a stand-in for what the code under test wraps, keeps each caller
    there until every caller is there and the other thread has raised its warnings and closed its
    capture; ``hold.caller`` is the index of the caller in the calling thread."""

    def __init__(self, n_callers: int) -> None:
        self.n_callers = n_callers
        self.opened = threading.Event()
        self.barrier = threading.Barrier(n_callers + 1, timeout=TIMEOUT)
        self.release = threading.Event()
        self.local = threading.local()

    @property
    def caller(self) -> int:
        index: int = self.local.index
        return index

    def here(self) -> None:
        self.barrier.wait()
        if not self.release.wait(TIMEOUT):
            raise TimeoutError("the other thread did not finish")


def overlapping(hold: Hold, call: Callable[[int], Any], notes: list[tuple[str, type[Warning]]]) -> Overlap:
    """Run ``call(i)`` in ``hold.n_callers`` threads while one more thread, inside
    ``capture_warnings()`` (opened before any call starts), raises ``notes`` once every caller is
    held inside, and closes its capture before they go on. Under a ``catch_warnings(record=True)``
    of this thread, opened before and closed after all of them."""
    before = warnings.showwarning

    def other() -> list[str]:
        try:
            with capture_warnings() as got:
                hold.opened.set()
                hold.barrier.wait()  # every caller is inside the code under test
                for text, category in notes:
                    warnings.warn(text, category, stacklevel=1)
        finally:
            hold.release.set()
        return list(got)

    def caller(i: int) -> Any:
        hold.local.index = i
        if not hold.opened.wait(TIMEOUT):
            raise TimeoutError("the other thread did not start")
        return call(i)

    with warnings.catch_warnings(record=True) as shown:
        warnings.simplefilter("always")
        filters, inner = list(warnings.filters), warnings.showwarning
        with ThreadPoolExecutor(max_workers=hold.n_callers + 1) as pool:
            theirs = pool.submit(other)
            mine = [pool.submit(caller, i) for i in range(hold.n_callers)]
            errors = [e for e in (f.exception() for f in mine) if e is not None]
            results = [None if f.exception() else f.result() for f in mine]
            others = theirs.result()
        restored = warnings.filters == filters and warnings.showwarning is inner
    assert warnings.showwarning is before
    seen = sorted(((str(w.message), w.category) for w in shown), key=lambda r: (r[0], r[1].__name__))
    return Overlap(results=results, others=others, shown=seen, restored=restored, errors=errors)
