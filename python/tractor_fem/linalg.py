"""General tridiagonal solves in the Rust core (Thomas, or partial pivoting as LAPACK dgtsv)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _core
from ._validation import as_vector
from .problem import choice

__all__ = ["TridiagonalSolution", "solve_tridiagonal"]


@dataclass(frozen=True)
class TridiagonalSolution:
    """The solution ``x``, the ``method`` that ran (``"thomas"`` or ``"pivoted"``) and the
    scaled residual ``||b - A x|| / (||A|| ||x|| eps)``."""

    x: npt.NDArray[np.float64]
    method: str
    scaled_residual: float


_METHODS = {
    "auto": _core.TridiagonalMethod.AUTO,
    "thomas": _core.TridiagonalMethod.THOMAS,
    "pivoted": _core.TridiagonalMethod.PIVOTED,
}


def solve_tridiagonal(lower: Any, diag: Any, upper: Any, rhs: Any, *, method: str = "auto") -> TridiagonalSolution:
    """Solve ``lower[i] x[i-1] + diag[i] x[i] + upper[i] x[i+1] = rhs[i]``.

    All four arrays have length n (``lower[0]`` and ``upper[-1]`` are ignored). ``method="auto"``
    uses Thomas for diagonally dominant matrices and partial pivoting otherwise.
    """
    d = as_vector("diag", diag)
    n = d.size
    if n == 0:
        raise ValueError("diag: must not be empty")
    lo = as_vector("lower", lower, length=n)
    up = as_vector("upper", upper, length=n)
    b = as_vector("rhs", rhs, length=n)
    x, used, res = _core.solve_tridiagonal(lower=lo, diag=d, upper=up, rhs=b, method=choice("method", method, _METHODS))
    return TridiagonalSolution(x=x, method=used, scaled_residual=float(res))
