"""Per-thread capture of warnings, for any code that a sweep's threads can reach (its cases, the
ride estimate and the day's road check, the decouplings compared, the stability check). A leaf
module: it imports nothing of the package, so that the modules below the sweeps can use it;
``sweep.capture`` gives the same names.

``warnings.catch_warnings`` is not thread-safe (it saves and restores the process-wide filters
and ``showwarning``: entered in two threads at once it loses warnings or leaves a patched
``showwarning`` behind). Here one router, shared by the whole process and guarded by a lock, is
installed while at least one capture is open: a warning raised in a thread that is capturing goes
to that thread's list; any other warning is shown, ignored or raised as the filters would have
decided (the router's own entry, first, lets every warning through to it). When the last capture
closes, ``showwarning`` and the filters are put back (only the router's own filter entry is
removed, so changes other code made in the meantime are kept).
"""

from __future__ import annotations

import os
import sys
import threading
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, TextIO

__all__ = ["capture_records", "capture_warnings", "routing"]


def _filters_mutated() -> None:
    """Tell the warnings machinery that the filter list changed (what ``filterwarnings`` does)."""
    getattr(warnings, "_filters_mutated", lambda: None)()


def _matches(pattern: Any, value: str) -> bool:
    """A filter's message or module field against ``value``, as the warnings machinery takes it:
    None matches anything, a plain string (the interpreter's own entries) only itself, else a
    compiled pattern's ``match``."""
    if pattern is None:
        return True
    if isinstance(pattern, str):
        return pattern == value
    return bool(pattern.match(value))


#: The router's own filter entry, one object: found by identity, also where a
#: ``warnings.catch_warnings`` block restored it after the router was removed.
_ENTRY = ("always", None, Warning, None, 0)


_MODULES: dict[str, str] = {}  # file -> the name of the loaded module of that file, once found


def _module_of(filename: str) -> str:
    """The name of the loaded module whose file is ``filename`` (what a filter's module pattern
    is matched against), else the file name without ``.py``, as ``warnings.warn_explicit`` takes
    it when it is given no module. Only a name found is kept: a file whose module is loaded
    later is looked up again."""
    name = _MODULES.get(filename)
    if name is not None:
        return name
    path = os.path.abspath(filename) if filename else ""
    for key, mod in list(sys.modules.items()):
        f = getattr(mod, "__file__", None)
        if f and os.path.abspath(f) == path:
            _MODULES[filename] = key
            return key
    return filename[:-3] if filename.lower().endswith(".py") else (filename or "<unknown>")


class _Router:
    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._open = 0  # captures open in this process (guarded by the lock)
        self._local = threading.local()
        self._saved: Any = None
        self._shown: set[tuple[Any, ...]] = set()  # what the "once"-like actions have shown

    def _route(
        self,
        message: Warning | str,
        category: type[Warning],
        filename: str,
        lineno: int,
        file: TextIO | None = None,
        line: str | None = None,
    ) -> None:
        notes: list[Any] | None = getattr(self._local, "notes", None)
        if notes is not None:
            notes.append((str(message), category) if getattr(self._local, "records", False) else str(message))
            return
        if not self._passes(message, category, filename, lineno):
            return
        # None: the router was removed, but a catch_warnings block that saved it while it was
        # installed put it back; the stock path then
        saved: Any = self._saved if self._saved is not None else getattr(warnings, "_showwarning_orig", None)
        impl = getattr(warnings, "_showwarnmsg_impl", None)
        if saved is getattr(warnings, "_showwarning_orig", None) and impl is not None:
            # the stock showwarning: go through the stock path (which catch_warnings(record=True)
            # redirects to its list)
            impl(warnings.WarningMessage(message, category, filename, lineno, file, line))
        else:
            saved(message, category, filename, lineno, file, line)

    def _passes(self, message: Warning | str, category: type[Warning], filename: str, lineno: int) -> bool:
        """Whether a warning of a thread that is not capturing is shown, as the filters that the
        router's own entry stands before would decide: the first entry that matches, else the
        default action. ``"error"`` raises it (out of the ``warnings.warn`` that gave it);
        ``"default"``, ``"module"`` and ``"once"`` show it once per location, module or text
        while the router is installed. The module a filter names is matched against the module
        whose file gave the warning."""
        text = str(message)
        module = _module_of(filename)
        action: str = getattr(warnings, "defaultaction", "default")
        for entry in list(warnings.filters):  # a copy: another thread may remove the router's entry
            if entry is _ENTRY:
                continue
            act, msg, cat, mod, ln = entry
            if _matches(msg, text) and issubclass(category, cat) and _matches(mod, module) and (ln == 0 or lineno == ln):
                action = act
                break
        if action == "ignore":
            return False
        if action == "error":
            raise message if isinstance(message, Warning) else category(message)
        keys = {"default": (text, category, filename, lineno), "module": (text, category, module), "once": (text, category)}
        key = keys.get(action)
        if key is None:
            return True
        with self._lock:
            if key in self._shown:
                return False
            self._shown.add(key)
        return True

    def _install(self) -> None:
        self._saved = warnings.showwarning
        warnings.showwarning = self._route
        # Every case sees its own warnings, repeats included. Inserted directly (filterwarnings
        # would first remove an equal entry that belongs to someone else) and removed by identity.
        stale = [i for i, entry in enumerate(warnings.filters) if entry is _ENTRY]
        for i in reversed(stale):  # left by a catch_warnings block that outlived a capture
            del warnings.filters[i]  # type: ignore[attr-defined]
        warnings.filters.insert(0, _ENTRY)  # type: ignore[attr-defined]
        _filters_mutated()

    def _uninstall(self) -> None:
        if warnings.showwarning == self._route:
            warnings.showwarning = self._saved
        for i, entry in enumerate(warnings.filters):
            if entry is _ENTRY:
                del warnings.filters[i]  # type: ignore[attr-defined]
                _filters_mutated()
                break
        self._saved = None
        self._shown = set()

    @contextmanager
    def capture(self, records: bool = False) -> Iterator[list[Any]]:
        with self._lock:
            if self._open == 0:
                self._install()
            self._open += 1
        saved = getattr(self._local, "notes", None), getattr(self._local, "records", False)
        notes: list[Any] = []
        self._local.notes, self._local.records = notes, records
        try:
            yield notes
        finally:
            self._local.notes, self._local.records = saved
            with self._lock:
                self._open -= 1
                if self._open == 0:
                    self._uninstall()

    @contextmanager
    def held(self) -> Iterator[None]:
        """Keep the router installed (without capturing in this thread) for a whole sweep, so
        that it is not installed and removed once per case."""
        with self._lock:
            if self._open == 0:
                self._install()
            self._open += 1
        try:
            yield
        finally:
            with self._lock:
                self._open -= 1
                if self._open == 0:
                    self._uninstall()


_ROUTER = _Router()


def capture_warnings() -> Any:
    """``with capture_warnings() as notes:``: the messages of the warnings this thread raises in
    the block, as strings (not shown). Thread-safe; other threads' warnings are not taken."""
    return _ROUTER.capture()


def capture_records() -> Any:
    """``with capture_records() as caught:``: as :func:`capture_warnings`, each warning as its
    ``(message, category)``, for code that gives some of them again (a thread-safe
    ``warnings.catch_warnings(record=True)``)."""
    return _ROUTER.capture(records=True)


def routing() -> Any:
    """``with routing():`` keeps the router installed for the block (see the module docs)."""
    return _ROUTER.held()
