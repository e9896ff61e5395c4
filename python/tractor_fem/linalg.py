"""General tridiagonal solves in the Rust core (Thomas, or partial pivoting as LAPACK dgtsv)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _core
from ._validation import as_vector, one_of

__all__ = ["TridiagonalSolution", "solve_tridiagonal"]


@dataclass(frozen=True)
class TridiagonalSolution:
    x: np.ndarray
    method: str
    scaled_residual: float


def solve_tridiagonal(lower, diag, upper, rhs, *, method: str = "auto") -> TridiagonalSolution:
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
    method = one_of("method", method, ("auto", "thomas", "pivoted"))
    x, used, res = _core.solve_tridiagonal(lo, d, up, b, method)
    return TridiagonalSolution(x=x, method=used, scaled_residual=float(res))
