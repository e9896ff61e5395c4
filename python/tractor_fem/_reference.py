"""The NumPy reference backend: the textbook assembly of paper Eq. 8-9 (vectorised) solved by
LAPACK's banded LU through :func:`scipy.linalg.solve_banded`.

It forms the diagonal ``2 m/h - 2 k h/3`` explicitly, as every straightforward implementation
does, and so loses ``k`` to rounding once ``k h^2 / m`` nears the rounding unit: its error stops
falling at about ``eps * m / (k h^2)`` relative. It is here to be compared against, not to be
fast or exact at 10^7 elements.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_banded

__all__ = ["solve_reference"]


def element_terms(m: float, c: float, k: float, h: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Entries of the element matrix (Eq. 8) for every element length in ``h``."""
    k11 = m / h + c / 2.0 - k * h / 3.0
    k12 = -m / h - c / 2.0 - k * h / 6.0
    k21 = -m / h + c / 2.0 - k * h / 6.0
    k22 = m / h - c / 2.0 - k * h / 3.0
    return k11, k12, k21, k22


def consistent_load(t: np.ndarray, load: np.ndarray | None) -> np.ndarray:
    n = t.size
    f = np.zeros(n)
    if load is None:
        return f
    h = np.diff(t)
    # -integral(F N_i): each element adds -h (2 F_i + F_j)/6 to its first node, -h (F_i + 2 F_j)/6 to its second.
    f[:-1] -= h * (2.0 * load[:-1] + load[1:]) / 6.0
    f[1:] -= h * (load[:-1] + 2.0 * load[1:]) / 6.0
    return f


def solve_reference(
    m: float, c: float, k: float, t: np.ndarray, kind: str, a: float, b: float, load: np.ndarray | None
) -> np.ndarray:
    """Nodal values on the mesh ``t`` for ``kind`` 'boundary' (a = eta(t1), b = eta(t2)) or
    'initial' (a = eta(t1), b = eta'(t1))."""
    n = t.size - 1
    h = np.diff(t)
    k11, k12, k21, k22 = element_terms(m, c, k, h)
    diag = np.zeros(n + 1)
    diag[:-1] += k11
    diag[1:] += k22
    upper = k12  # entry (i, i+1) for i = 0..n-1
    lower = k21  # entry (i+1, i)
    f = consistent_load(t, load)
    if kind == "boundary":
        ab = np.zeros((3, n + 1))
        ab[0, 1:] = upper
        ab[1] = diag
        ab[2, :-1] = lower
        rhs = f.copy()
        # Dirichlet rows at both ends.
        ab[0, 1] = 0.0
        ab[1, 0] = 1.0
        rhs[0] = a
        ab[1, n] = 1.0
        ab[2, n - 1] = 0.0
        rhs[n] = b
        out: np.ndarray = solve_banded((1, 1), ab, rhs, check_finite=False)
        return out
    # Initial value problem: equation 0 is eta_0 = a, equation i + 1 is element row i (row 0
    # carries -m eta'(t1) in its boundary term); unknowns eta_0..eta_n: lower banded (2, 0).
    ab = np.zeros((3, n + 1))
    rhs = np.empty(n + 1)
    ab[0, 0] = 1.0
    rhs[0] = a
    # Equation j (1..n) is element row j-1: columns j-2, j-1, j.
    ab[0, 1:] = upper  # coefficient of eta_j in equation j
    ab[1, :-1] = diag[:-1]  # coefficient of eta_{j-1} in equation j
    ab[2, :-2] = lower[:-1]  # coefficient of eta_{j-2} in equation j (rows >= 1 only)
    rhs[1:] = f[:-1]
    rhs[1] -= m * b
    res: np.ndarray = solve_banded((2, 0), ab, rhs, check_finite=False)
    return res
