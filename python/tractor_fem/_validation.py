"""Argument checks shared by the public functions, SciPy style: normalise, then refuse with a
message that names the argument."""

from __future__ import annotations

import numbers
import operator
import os
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from . import _core

__all__ = [
    "as_coordinates",
    "as_count",
    "as_float",
    "as_index_pairs",
    "as_pair",
    "as_real_array",
    "as_span",
    "as_symmetric_matrix",
    "as_vector",
    "check_finite_result",
    "check_memory",
    "frobenius",
    "one_condition",
    "one_of",
]

#: Relative tolerance (of the Frobenius norm) of the symmetry check of :func:`as_symmetric_matrix`.
SYMMETRY_RTOL = 1e-12


def as_float(name: str, value: Any, *, positive: bool = False, nonnegative: bool = False) -> float:
    """A finite Python float; bools and time deltas (``numpy.timedelta64``, an integer subtype:
    its unit would be dropped) are refused."""
    if isinstance(value, (bool, np.bool_, np.timedelta64)) or not isinstance(value, (numbers.Real, np.floating, np.integer)):
        raise TypeError(f"{name}: expected a real number, got {type(value).__name__}")
    try:
        x = float(value)
    except OverflowError:  # an integer beyond the float64 range (e.g. 400 digits)
        raise ValueError(f"{name}: must be finite, got an integer of {len(str(value).lstrip('-'))} digits") from None
    if not np.isfinite(x):
        raise ValueError(f"{name}: must be finite, got {x}")
    if positive and not x > 0.0:
        raise ValueError(f"{name}: must be > 0, got {x}")
    if nonnegative and x < 0.0:
        raise ValueError(f"{name}: must be >= 0, got {x}")
    return x


def as_count(name: str, value: Any, *, minimum: int = 1) -> int:
    """A Python int >= minimum; bools, floats (even integral ones) and strings are refused."""
    if isinstance(value, (bool, np.bool_, np.timedelta64)) or not isinstance(value, (numbers.Integral, np.integer)):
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
    if not np.isfinite(t2 - t1):
        raise ValueError(f"{name}: the horizon t2 - t1 of ({t1}, {t2}) is beyond float64")
    return t1, t2


def as_pair(name: str, value: Any) -> tuple[float, float]:
    try:
        a, b = value
    except (TypeError, ValueError):
        raise TypeError(f"{name}: expected a pair of numbers, got {value!r}") from None
    return as_float(f"{name}[0]", a), as_float(f"{name}[1]", b)


def as_index_pairs(name: str, value: Any, n: int) -> tuple[tuple[int, int], ...]:
    """``value`` as pairs ``(i, j)`` of two different coordinates in ``0..n-1`` (integers only:
    a float index is refused, not truncated)."""
    try:
        items = list(value)
    except TypeError:
        raise TypeError(f"{name}: expected a sequence of coordinate pairs (i, j), got {value!r}") from None
    out = []
    for k, p in enumerate(items):
        try:
            i, j = (operator.index(v) for v in p)
            if any(isinstance(v, (bool, np.bool_)) for v in p):
                raise TypeError
        except (TypeError, ValueError):
            raise TypeError(f"{name}[{k}]: expected a pair of integer coordinate indices, got {p!r}") from None
        if not (0 <= i < n and 0 <= j < n) or i == j:
            raise ValueError(f"{name}[{k}]: ({i}, {j}) must be two different coordinates in 0..{n - 1}")
        out.append((i, j))
    return tuple(out)


def _real_array(name: str, value: Any, expected: str, ragged: str | None) -> np.ndarray:
    """``np.asarray(value)`` of real numbers: strings, bools and complex numbers are refused
    rather than cast. ``expected`` words the refusal of a string (``"{name}: expected
    {expected}, got str"``), ``ragged`` that of a ragged nested sequence (``None``: NumPy's own
    error)."""
    if isinstance(value, (str, bytes)):
        raise TypeError(f"{name}: expected {expected}, got {type(value).__name__}")
    if ragged is None:
        arr = np.asarray(value)
    else:
        try:
            arr = np.asarray(value)
        except (TypeError, ValueError):
            shown = " ".join(repr(value).split())  # one line, however NumPy prints its arrays
            shown = shown if len(shown) <= 60 else f"{shown[:57]}..."
            raise ValueError(f"{name}: expected {ragged}, got a ragged nested sequence {shown}") from None
    if arr.dtype == bool or not np.issubdtype(arr.dtype, np.number) or np.issubdtype(arr.dtype, np.timedelta64):
        raise TypeError(f"{name}: expected real numbers, got dtype {arr.dtype}")
    if np.iscomplexobj(arr):
        raise TypeError(f"{name}: expected real numbers, got complex")
    return arr


def as_real_array(name: str, value: Any, expected: str) -> npt.NDArray[np.float64]:
    """``value`` as a float64 array of any shape (the caller's own where it is one already).
    Strings, bools, complex numbers and ragged sequences are refused with ``"{name}: expected
    {expected}, ..."`` rather than cast."""
    return np.asarray(_real_array(name, value, expected, expected), dtype=np.float64)


def as_vector(name: str, value: Any, *, length: int | None = None, check_finite: bool = True) -> npt.NDArray[np.float64]:
    """A C-contiguous float64 1-D array (a copy only where the input is not one already)."""
    arr = np.ascontiguousarray(_real_array(name, value, "an array of numbers", "a 1-D array of numbers"), dtype=np.float64)
    if arr.ndim != 1:
        raise ValueError(f"{name}: expected a 1-D array, got shape {arr.shape}")
    if length is not None and arr.shape[0] != length:
        raise ValueError(f"{name}: expected length {length}, got {arr.shape[0]}")
    if check_finite and not np.all(np.isfinite(arr)):
        bad = int(np.flatnonzero(~np.isfinite(arr))[0])
        raise ValueError(f"{name}: entry {bad} is not finite ({arr[bad]})")
    return arr


def as_coordinates(name: str, value: Any, n: int) -> npt.NDArray[np.float64]:
    """A float64 vector of ``n`` finite values, one per coordinate (a copy: never the caller's
    array). Strings, bools and complex numbers are refused rather than cast."""
    arr = _real_array(name, value, f"{n} numbers (one per coordinate)", f"{n} values (one per coordinate)")
    arr = np.array(arr, dtype=np.float64, order="C", copy=True)
    if arr.shape != (n,):
        raise ValueError(f"{name}: expected {n} values (one per coordinate), got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: values must be finite")
    return arr


def all_finite(arr: npt.NDArray[np.float64]) -> bool:
    """Whether every value of the float array ``arr`` is finite. A contiguous float64 array is
    read once in the core, in parallel; any other is summed (a NaN or an infinity makes the sum
    non-finite, so a finite sum settles it, and only a non-finite sum, which finite values may
    also give by overflow, is checked value by value)."""
    if arr.dtype == np.float64 and (arr.flags.c_contiguous or arr.flags.f_contiguous):
        return _core.all_finite(a=arr)
    with np.errstate(over="ignore", invalid="ignore"):
        total = np.add.reduce(arr, axis=None)
    return bool(np.isfinite(total)) or bool(np.all(np.isfinite(arr)))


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
    """``value`` if it is one of the strings ``choices``; ValueError naming ``name`` otherwise."""
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name}: expected one of {', '.join(map(repr, choices))}, got {value!r}")
    return value


def one_condition(
    boundary: Any, initial: Any, forms: tuple[str, str] = ("(x_a, x_b)", "(x0, v0)")
) -> tuple[Literal["boundary", "initial"], Any]:
    """``("boundary", boundary)`` or ``("initial", initial)``: exactly one of the two must be
    given (not ``None``). ``forms`` only words the error: ``"exactly one of boundary=FORM0 and
    initial=FORM1 must be given"``."""
    if (boundary is None) == (initial is None):
        raise ValueError(f"exactly one of boundary={forms[0]} and initial={forms[1]} must be given")
    if boundary is not None:
        return "boundary", boundary
    return "initial", initial


def frobenius(a: npt.NDArray[np.float64]) -> float:
    """``||a||_F`` of a finite array, scaled by its largest magnitude first, so that entries near
    the float64 range (masses of 1e300 kg, or 1e-300) neither overflow nor underflow the squares."""
    big = float(np.max(np.abs(a))) if a.size else 0.0
    return 0.0 if big == 0.0 else big * float(np.linalg.norm(a / big))


def as_symmetric_matrix(name: str, value: Any) -> npt.NDArray[np.float64]:
    """A read-only float64 C-contiguous copy of a square, finite, real, symmetric matrix
    (symmetric to ``SYMMETRY_RTOL`` of its Frobenius norm, then symmetrized exactly). A scalar
    is the 1x1 matrix."""
    arr = _real_array(name, value, "a square matrix of numbers", "a square matrix")
    if arr.ndim == 0:
        arr = arr.reshape(1, 1)
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1] or arr.shape[0] == 0:
        raise ValueError(f"{name}: expected a non-empty square matrix, got shape {arr.shape}")
    out: npt.NDArray[np.float64] = np.array(arr, dtype=np.float64, order="C", copy=True)
    if not np.all(np.isfinite(out)):
        i, j = (int(k) for k in np.argwhere(~np.isfinite(out))[0])
        raise ValueError(f"{name}: entry ({i}, {j}) is not finite ({out[i, j]})")
    scale = frobenius(out)
    asym = frobenius(out - out.T)
    if asym > SYMMETRY_RTOL * scale:
        raise ValueError(f"{name}: must be symmetric (||A - A^T||_F / ||A||_F = {asym / scale:.3g})")
    out = 0.5 * out + 0.5 * out.T  # exactly symmetric from here on (no overflow near the float64 range)
    out.setflags(write=False)
    return out


def _mem_available() -> int | None:
    """``MemAvailable`` of ``/proc/meminfo`` (bytes), else the free physical pages."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def _address_space_left() -> int | None:
    """``RLIMIT_AS`` minus the address space already mapped (``VmSize``), bytes; None if unlimited."""
    try:
        import resource
    except ImportError:  # not on POSIX
        return None
    try:
        soft, _hard = resource.getrlimit(resource.RLIMIT_AS)
    except (OSError, ValueError):
        return None
    if soft == resource.RLIM_INFINITY or soft < 0:
        return None
    used = 0
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("VmSize:"):
                    used = int(line.split()[1]) * 1024
                    break
    except (OSError, ValueError, IndexError):
        pass
    return max(0, int(soft) - used)


def _cgroup_left() -> int | None:
    """The cgroup's memory limit minus its usage (v2 ``memory.max``/``memory.current``, v1
    ``memory.limit_in_bytes``/``memory.usage_in_bytes``), bytes; None if unlimited or unknown."""
    for limit_file, usage_file in (
        ("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
        (
            "/sys/fs/cgroup/memory/memory.limit_in_bytes",
            "/sys/fs/cgroup/memory/memory.usage_in_bytes",
        ),
    ):
        try:
            with open(limit_file, encoding="ascii") as fh:
                text = fh.read().strip()
        except OSError:
            continue
        if text == "max":
            return None
        try:
            limit = int(text)
        except ValueError:
            return None
        if limit >= 1 << 60:  # v1 reports "unlimited" as a huge number
            return None
        usage = 0
        try:
            with open(usage_file, encoding="ascii") as fh:
                usage = int(fh.read().strip())
        except (OSError, ValueError):
            pass
        return max(0, limit - usage)
    return None


def _available_bytes() -> tuple[int, str] | None:
    """The smallest of the memory this process can still get: ``MemAvailable``, what is left of
    its ``RLIMIT_AS`` and of its cgroup's ``memory.max``; with the name of that limit."""
    found = [
        (v, name)
        for v, name in (
            (_mem_available(), "MemAvailable"),
            (_address_space_left(), "RLIMIT_AS"),
            (_cgroup_left(), "cgroup memory.max"),
        )
        if v is not None
    ]
    return min(found) if found else None


def count_text(n: int) -> str:
    """An integer as it is up to 20 digits, else by its leading digits and exponent
    (``"about 1.00e+400"``): a count past float64 cannot be formatted as a float."""
    digits = str(n)
    return digits if len(digits) <= 20 else f"about {digits[0]}.{digits[1:3]}e+{len(digits) - 1}"


def _gib(n_bytes: int) -> str:
    """``n_bytes`` in GiB, to one decimal; a count past float64 (10^400 elements) by its digits."""
    return f"{n_bytes / 2**30:.1f}" if n_bytes < 2**1000 else count_text(n_bytes // 2**30)


def check_memory(what: str, n_floats: int) -> None:
    """Raise MemoryError *before* allocating ``n_floats`` float64 that cannot fit in the smallest
    of ``MemAvailable``, the process's ``RLIMIT_AS`` and its cgroup's ``memory.max``. (Linux
    over-commits: a too large request would otherwise end in the OOM killer, not an error.)"""
    need = 8 * int(n_floats)
    avail = _available_bytes()
    if avail is not None and need > avail[0]:
        raise MemoryError(
            f"{what} needs {_gib(need)} GiB but only {avail[0] / 2**30:.1f} GiB of memory is available ({avail[1]})"
        )
