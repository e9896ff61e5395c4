"""Step 3 (paper's Algorithm 1, section 4, Table 1): Galerkin over the entire time domain with
polynomial trial functions, for one modal equation

    m eta'' + c eta' + k eta = 0,   t1 <= t <= t2,   eta(t1), eta(t2) given,

with ``eta(t) = sum_j a_j u_j(t)``, ``j = 0..n-1``.

Weak form
---------
With weights ``u_i`` (the trial functions) the weighted residual is

    int_{t1}^{t2} (m eta'' + c eta' + k eta) u_i dt = 0.

Integrating the ``eta''`` term by parts,

    m [eta' u_i]_{t1}^{t2} - m int eta' u_i' dt + c int eta' u_i dt + k int eta u_i dt = 0,

that is ``sum_j a_j S_ij = 0`` with

    S_ij = -m k1_ij + c k2_ij + k k3_ij + m (u_i(t2) u_j'(t2) - u_i(t1) u_j'(t1)),
    k1_ij = int u_i' u_j',   k2_ij = int u_i u_j',   k3_ij = int u_i u_j

(the README's k1, k2, k3; for monomials they are the closed forms printed there). The boundary
term carries the unknown end velocities ``eta'(t1), eta'(t2)``; it is kept, written through the
trial expansion (``eta' = sum_j a_j u_j'``), which makes each row the exact weighted residual.
``n`` unknowns meet ``n`` residual equations plus two boundary conditions, so, as the README
says, the last two equations (weights ``u_{n-2}``, ``u_{n-1}``) are replaced by

    sum_j a_j u_j(t1) = eta(t1),   sum_j a_j u_j(t2) = eta(t2).

The residual is thus orthogonal to all polynomials of degree <= n-3 and the boundary values are
exact: this is Lanczos' tau method, which converges to the exact two-point solution as n grows
(spectrally, for this analytic solution). Both bases span the same spaces, so in exact
arithmetic ``basis="monomial"`` and ``basis="legendre"`` give the same polynomial; in float64
the monomial matrix (the paper's choice, ``u_j = t^j``, here with t measured from t1, so that
a window far from 0 is not worse than one at 0) becomes hopelessly ill conditioned as n
grows (the paper's point) while the Legendre basis (``u_j = P_j(s)``, ``s`` the affine map of
``[t1, t2]`` onto ``[-1, 1]``, integrals by Gauss-Legendre quadrature exact for these degrees)
stays well conditioned.

Units: t in s, m in the unit of the modal mass (1 for mass-normalized modes), c in 1/s times m,
k (``omega2``) in rad^2/s^2 times m; eta in the unit of the boundary values.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.polynomial import legendre as npleg
from numpy.polynomial import polynomial as nppoly

from ._validation import as_count, as_float, as_pair, as_span, as_vector, check_memory, one_of
from .diagnostics import condition_message
from .errors import IllConditionedWarning, SingularSystemError

__all__ = ["WholeDomainSolution", "solve_whole_domain", "whole_domain_matrix"]

_BASES = ("monomial", "legendre")
_DEFAULT_N_EVAL = 201
#: Condition numbers above this give an :class:`IllConditionedWarning` (as in galerkin.py).
ILL_CONDITIONED = 1e6


@dataclass(frozen=True)
class WholeDomainSolution:
    """Polynomial solution of one modal equation over the whole window.

    ``coefficients`` are the ``a_j`` in the chosen ``basis`` (monomials ``(t - t1)^j`` in s^-j,
    or Legendre polynomials of the mapped time); ``condition_number`` is
    ``numpy.linalg.cond`` (2-norm) of the final system matrix (boundary rows included);
    ``eta``, ``eta_dot`` (per s), ``eta_ddot`` (per s^2) are the polynomial and its exact
    derivatives evaluated at ``t`` (s).
    """

    coefficients: np.ndarray
    condition_number: float
    basis: str
    t_span: tuple[float, float]
    t: np.ndarray
    eta: np.ndarray
    eta_dot: np.ndarray
    eta_ddot: np.ndarray

    @property
    def n_terms(self) -> int:
        return int(self.coefficients.size)

    def __call__(self, t: Any, derivative: int = 0) -> np.ndarray:
        """Evaluate the polynomial (or its ``derivative``-th derivative) at times ``t`` (s)."""
        d = as_count("derivative", derivative, minimum=0)
        tt = np.asarray(t, dtype=np.float64)
        return _evaluate(self.basis, self.coefficients, self.t_span, tt, d)


def _evaluate(basis: str, a: np.ndarray, span: tuple[float, float], t: np.ndarray, d: int) -> np.ndarray:
    t1, t2 = span
    if basis == "monomial":  # powers of t - t1: the window translated to start at 0
        out: np.ndarray = nppoly.polyval(t - t1, nppoly.polyder(a, d) if d else a)
        return out
    s = (2.0 * t - (t1 + t2)) / (t2 - t1)
    scale = (2.0 / (t2 - t1)) ** d
    values: np.ndarray = scale * npleg.legval(s, npleg.legder(a, d) if d else a)
    return values


def _monomial_parts(n: int, t1: float, t2: float) -> tuple[np.ndarray, ...]:
    """k1, k2, k3 of README section 4 and the boundary term, for u_j = t^j on [t1, t2]
    (called with the window translated to [0, t2 - t1])."""
    i = np.arange(n, dtype=np.float64)[:, None]
    j = np.arange(n, dtype=np.float64)[None, :]

    def power_integral(p: np.ndarray) -> np.ndarray:
        # (t2^p - t1^p) / p for p >= 1, 0 elsewhere (where the README's prefactor vanishes).
        safe = np.where(p >= 1, p, 1.0)
        return np.where(p >= 1, (t2**safe - t1**safe) / safe, 0.0)

    k1 = i * j * power_integral(i + j - 1)
    k2 = j * power_integral(i + j)
    k3 = power_integral(i + j + 1)
    u1 = t1 ** np.arange(n, dtype=np.float64)  # 0.0**0 == 1.0
    u2 = t2 ** np.arange(n, dtype=np.float64)
    jj = np.arange(n, dtype=np.float64)
    du1 = np.concatenate(([0.0], jj[1:] * t1 ** (jj[1:] - 1)))
    du2 = np.concatenate(([0.0], jj[1:] * t2 ** (jj[1:] - 1)))
    boundary = np.outer(u2, du2) - np.outer(u1, du1)
    return k1, k2, k3, boundary, u1, u2


def _legendre_parts(n: int, t1: float, t2: float) -> tuple[np.ndarray, ...]:
    """The same matrices for u_j = P_j(s), s = (2t - t1 - t2) / (t2 - t1), by Gauss-Legendre
    quadrature (n + 1 points integrate degree 2n + 1 exactly; the integrands have degree
    <= 2n - 2)."""
    half = 0.5 * (t2 - t1)
    s, w = npleg.leggauss(n + 1)
    w = w * half  # dt = half ds
    v = npleg.legvander(s, n - 1)  # v[q, j] = P_j(s_q)
    eye = np.eye(n)
    dv = np.stack([npleg.legval(s, npleg.legder(eye[j])) for j in range(n)], axis=1) / half
    k1 = dv.T @ (w[:, None] * dv)
    k2 = v.T @ (w[:, None] * dv)
    k3 = v.T @ (w[:, None] * v)
    jj = np.arange(n, dtype=np.float64)
    u2 = np.ones(n)
    u1 = (-1.0) ** jj
    du2 = jj * (jj + 1.0) / 2.0 / half
    du1 = -u1 * jj * (jj + 1.0) / 2.0 / half
    boundary = np.outer(u2, du2) - np.outer(u1, du1)
    return k1, k2, k3, boundary, u1, u2


def whole_domain_matrix(
    *, omega2: float, damping: float, t_span: Sequence[float], n_terms: int, mass: float = 1.0, basis: str = "monomial"
) -> np.ndarray:
    """The final ``n_terms x n_terms`` system matrix (residual rows ``0..n-3``, then the two
    boundary-condition rows); see the module docstring."""
    m = as_float("mass", mass, positive=True)
    c = as_float("damping", damping)
    k = as_float("omega2", omega2)
    t1, t2 = as_span("t_span", t_span)
    n = as_count("n_terms", n_terms, minimum=3)
    check_memory(f"n_terms={n}", 6 * n * n)
    basis = one_of("basis", basis, _BASES)
    parts = _monomial_parts if basis == "monomial" else _legendre_parts
    k1, k2, k3, bterm, u1, u2 = parts(n, 0.0, t2 - t1) if basis == "monomial" else parts(n, t1, t2)
    s: np.ndarray = -m * k1 + c * k2 + k * k3 + m * bterm
    s[-2] = u1
    s[-1] = u2
    return s


def solve_whole_domain(
    *,
    omega2: float,
    damping: float,
    t_span: Sequence[float],
    n_terms: int,
    boundary: Sequence[float],
    mass: float = 1.0,
    basis: str = "monomial",
    t_eval: Any = None,
) -> WholeDomainSolution:
    """Solve ``mass eta'' + damping eta' + omega2 eta = 0`` on ``t_span`` with
    ``eta(t1), eta(t2) = boundary`` by whole-domain polynomial Galerkin (tau) with ``n_terms``
    trial functions (``n_terms >= 3``).

    Parameters
    ----------
    omega2 : float
        Stiffness term (rad^2/s^2 for unit mass).
    damping : float
        Damping term (1/s for unit mass); negative values are allowed.
    t_span : (t1, t2)
        Time window in s.
    n_terms : int
        Number of trial functions (polynomial degree n_terms - 1).
    boundary : (eta(t1), eta(t2))
    mass : float
        Modal mass (> 0), 1 for mass-normalized modes.
    basis : {"monomial", "legendre"}
        The paper's ``t^j`` (t measured from t1) or Legendre polynomials on the mapped window.
    t_eval : array_like, optional
        Times (s) at which to evaluate; default 201 equally spaced points on ``t_span``.

    Raises
    ------
    SingularSystemError
        If the system matrix is singular (LAPACK reports an exact zero pivot) or the solution
        is not finite. An ill-conditioned but solvable system (``condition_number`` above
        ``ILL_CONDITIONED``) is returned with an :class:`IllConditionedWarning`.
    """
    a_val, b_val = as_pair("boundary", boundary)
    t1, t2 = as_span("t_span", t_span)
    basis = one_of("basis", basis, _BASES)
    s = whole_domain_matrix(omega2=omega2, damping=damping, t_span=t_span, n_terms=n_terms, mass=mass, basis=basis)
    n = s.shape[0]
    rhs = np.zeros(n)
    rhs[-2] = a_val
    rhs[-1] = b_val
    cond = float(np.linalg.cond(s))
    msg = condition_message(cond, ILL_CONDITIONED, f"whole-domain system (n_terms={n}, basis={basis!r})")
    if msg:
        warnings.warn(msg, IllConditionedWarning, stacklevel=2)
    try:
        coef = np.linalg.solve(s, rhs)
    except np.linalg.LinAlgError as exc:
        raise SingularSystemError(f"whole-domain system with n_terms={n}, basis={basis!r} is singular: {exc}") from exc
    if not np.all(np.isfinite(coef)):
        raise SingularSystemError(f"whole-domain system with n_terms={n}, basis={basis!r} gave non-finite coefficients")
    t = np.linspace(t1, t2, _DEFAULT_N_EVAL) if t_eval is None else as_vector("t_eval", t_eval)
    span = (t1, t2)
    coef.setflags(write=False)
    out = [_evaluate(basis, coef, span, t, d) for d in (0, 1, 2)]
    for arr in (t, *out):
        arr.setflags(write=False)
    return WholeDomainSolution(
        coefficients=coef,
        condition_number=cond,
        basis=basis,
        t_span=span,
        t=t,
        eta=out[0],
        eta_dot=out[1],
        eta_ddot=out[2],
    )
