"""Argument checks shared by the public functions, SciPy style: normalise, then refuse with a
message that names the argument."""

from __future__ import annotations

import numbers
import os
from typing import Any

import numpy as np

__all__ = [
    "as_float",
    "as_count",
    "as_span",
    "as_pair",
    "as_vector",
    "as_coordinates",
    "check_finite_result",
    "check_memory",
    "one_of",
]


def as_float(name: str, value: Any, *, positive: bool = False, nonnegative: bool = False) -> float:
    """A finite Python float; bools are refused."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Real, np.floating, np.integer)):
        raise TypeError(f"{name}: expected a real number, got {type(value).__name__}")
    x = float(value)
    if not np.isfinite(x):
        raise ValueError(f"{name}: must be finite, got {x}")
    if positive and not x > 0.0:
        raise ValueError(f"{name}: must be > 0, got {x}")
    if nonnegative and x < 0.0:
        raise ValueError(f"{name}: must be >= 0, got {x}")
    return x


def as_count(name: str, value: Any, *, minimum: int = 1) -> int:
    """A Python int >= minimum; bools, floats (even integral ones) and strings are refused."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Integral, np.integer)):
        raise TypeError(f"{name}: expected an integer, got {type(value).__name__} {value!r}")
    n = int(value)
    if n < minimum:
        raise ValueError(f"{name}: must be >= {minimum}, got {n}")
    return n


def as_span(name: str, value: Any) -> tuple[float, float]:
    """``(t1, t2)`` with t1 < t2, both finite."""
    try:
        t1, t2 = value
    except (TypeError, ValueError):
        raise TypeError(f"{name}: expected a pair (t1, t2), got {value!r}") from None
    t1 = as_float(f"{name}[0]", t1)
    t2 = as_float(f"{name}[1]", t2)
    if not t2 > t1:
        raise ValueError(f"{name}: must satisfy t1 < t2, got ({t1}, {t2})")
    return t1, t2


def as_pair(name: str, value: Any) -> tuple[float, float]:
    try:
        a, b = value
    except (TypeError, ValueError):
        raise TypeError(f"{name}: expected a pair of numbers, got {value!r}") from None
    return as_float(f"{name}[0]", a), as_float(f"{name}[1]", b)


def as_vector(name: str, value: Any, *, length: int | None = None, check_finite: bool = True) -> np.ndarray:
    """A C-contiguous float64 1-D array (a copy only where the input is not one already)."""
    if isinstance(value, (str, bytes)):
        raise TypeError(f"{name}: expected an array of numbers, got {type(value).__name__}")
    arr = np.asarray(value)
    if arr.dtype == bool or not (np.issubdtype(arr.dtype, np.number)):
        raise TypeError(f"{name}: expected real numbers, got dtype {arr.dtype}")
    if np.iscomplexobj(arr):
        raise TypeError(f"{name}: expected real numbers, got complex")
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    if arr.ndim != 1:
        raise ValueError(f"{name}: expected a 1-D array, got shape {arr.shape}")
    if length is not None and arr.shape[0] != length:
        raise ValueError(f"{name}: expected length {length}, got {arr.shape[0]}")
    if check_finite and not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise ValueError(f"{name}: entry {bad} is not finite ({arr[bad]})")
    return arr


def as_coordinates(name: str, value: Any, n: int) -> np.ndarray:
    """A float64 vector of ``n`` finite values, one per coordinate (a copy: never the caller's
    array). Strings, bools and complex numbers are refused rather than cast."""
    if isinstance(value, (str, bytes)):
        raise TypeError(f"{name}: expected {n} numbers (one per coordinate), got {type(value).__name__}")
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nested sequences
        raise ValueError(f"{name}: expected {n} values (one per coordinate), got {value!r} ({exc})") from None
    if arr.dtype == bool or not np.issubdtype(arr.dtype, np.number):
        raise TypeError(f"{name}: expected real numbers, got dtype {arr.dtype}")
    if np.iscomplexobj(arr):
        raise TypeError(f"{name}: expected real numbers, got complex")
    arr = np.array(arr, dtype=np.float64, order="C", copy=True)
    if arr.shape != (n,):
        raise ValueError(f"{name}: expected {n} values (one per coordinate), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: values must be finite")
    return arr


def check_finite_result(what: str, **arrays: Any) -> None:
    """Raise :class:`~tractor_fem.SolutionOverflowError` when a computed array (``None`` is
    skipped) holds inf or NaN: a result that float64 cannot represent is never returned."""
    from .errors import SolutionOverflowError

    for name, arr in arrays.items():
        if arr is not None and not np.all(np.isfinite(arr)):
            raise SolutionOverflowError(
                f"{what}: {name} is not representable in float64 (it exceeds 1.8e308); scale the problem down"
            )


def one_of(name: str, value: Any, choices: tuple[str, ...]) -> str:
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name}: expected one of {', '.join(map(repr, choices))}, got {value!r}")
    return value


def _available_bytes() -> int | None:
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def check_memory(what: str, n_floats: int) -> None:
    """Raise MemoryError *before* allocating ``n_floats`` float64 that cannot fit. (Linux
    over-commits: a too large request would otherwise end in the OOM killer, not an error.)"""
    need = 8 * int(n_floats)
    avail = _available_bytes()
    if avail is not None and need > avail:
        raise MemoryError(
            f"{what} needs {need / 2**30:.1f} GiB but only {avail / 2**30:.1f} GiB of memory is available"
        )
