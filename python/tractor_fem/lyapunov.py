"""Output step: stability of ``M x'' + B x' + K x = 0`` (paper section 7).

Two checks, independent of each other:

1. The spectrum of the state matrix ``A = [[0, I], [-M^-1 K, -M^-1 B]]`` (state ``X = (x, x')``)
   and, when it is exponentially stable, the Lyapunov matrix ``P`` of ``A^T P + P A = -I``.
2. The paper's energy function with a cross term,

       V = 1/2 x'^T M x' + 1/2 x^T K x + eps x^T M x' = 1/2 X^T P_eps X,
       P_eps = [[K, eps M], [eps M, M]].

   Along solutions ``M x'' = -B x' - K x``, so

       V' = x'^T M x'' + x^T K x' + eps x'^T M x' + eps x^T M x''
          = -x'^T B x' + eps x'^T M x' - eps x^T B x' - eps x^T K x
          = -X^T W(eps) X,     W(eps) = [[eps K, eps B / 2], [eps B / 2, B - eps M]].

   ``V`` is positive definite iff (Schur complement on the M block) ``K - eps^2 M > 0``, i.e.
   ``eps < w_1`` (the lowest undamped frequency, rad/s). For eps > 0, ``W`` is positive
   definite iff ``K > 0`` and (Schur complement on the eps K block)
   ``B - eps (M + B K^-1 B / 4) > 0``, i.e. ``eps < lambda_min(B, M + B K^-1 B / 4)``. Both
   sets are intervals ``(0, .)``, so the admissible set is the open interval
   ``(0, eps_max)``, ``eps_max = min(w_1, lambda_min(B, M + B K^-1 B / 4))``; it is empty
   (``None``) unless K and B are positive definite (undamped, rigid-body and negatively damped
   models). ``eps_max`` is computed from these closed forms and confirmed by bisection on
   ``eigvalsh`` of ``P_eps`` and ``W(eps)``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from ._capture import capture_warnings
from ._validation import as_float
from .errors import IllConditionedWarning
from .modal import check_rates, state_matrix
from .model import SuspensionModel

__all__ = ["StabilityResult", "energy_matrices", "stability"]

#: Real parts within ``RTOL * |lambda|`` of zero (or within the eigenvalue's rounding
#: uncertainty, see ``_uncertainties``, whichever is larger) count as on the imaginary axis.
RTOL = 1e-9
#: Rounding uncertainty of an eigenvalue: ``CLUSTER * eps * ||A|| * condition``.
CLUSTER = 10.0
_VERDICTS = ("exponentially stable", "marginally stable", "unstable")


@dataclass(frozen=True)
class StabilityResult:
    """Stability of a :class:`SuspensionModel`.

    Attributes
    ----------
    state_matrix : (2n, 2n) 1/s and 1/s^2 blocks
        ``A = [[0, I], [-M^-1 K, -M^-1 B]]``.
    eigenvalues : (2n,) complex, 1/s
        Eigenvalues of A, sorted by decreasing real part.
    max_real_part : float, 1/s
        Largest real part (the slowest decay rate if negative).
    tolerance : float, 1/s
        The on-axis tolerance of the eigenvalue with the largest real part: real parts with
        ``|Re| <= max(RTOL |lambda|, rounding uncertainty of lambda)`` count as zero (each
        eigenvalue its own, from its condition number in the balanced state matrix, so the
        stiff modes do not swamp the soft ones).
    verdict : str
        ``"exponentially stable"`` (all ``Re < -tolerance``), ``"marginally stable"`` (none
        above, some on the axis, all of those semisimple) or ``"unstable"`` (a real part above
        the tolerance, or a defective eigenvalue on the axis such as the rigid-body mode of an
        undamped free-free model, whose position drifts linearly). Where rounding leaves the sign
        open, with no real part above the tolerance and each on the axis within its rounding
        uncertainty of it (not only within ``RTOL |lambda|``), the paper's energy function decides
        when it proves decay: ``P_eps`` and ``W(eps)`` positive definite by more than their own rounding
        (``n eps`` after scaling each to a unit diagonal); then the verdict is "exponentially stable" (``V' <= -2 (lambda_min(W) /
        lambda_max(P)) V``). A model whose slow eigenvalues sink below the state matrix's
        rounding, ``eps ||A||`` (1e-20 kg on 1 N/m and 1 N s/m), is so judged by its energy;
        its ``eigenvalues``, ``max_real_part`` and ``tolerance`` stay those computed, on the axis
        within rounding.
    defective_on_axis : bool
        An eigenvalue on the imaginary axis has fewer eigenvectors than its multiplicity.
    lyapunov : (2n, 2n) or None
        ``P`` with ``A^T P + P A = -I`` (only when the eigenvalues show exponential stability).
    lyapunov_positive_definite : bool or None
        Whether ``P`` is positive definite (``None`` without P).
    eps_range : (float, float) or None
        Open interval ``(0, eps_max)`` (1/s) of cross-term weights for which V and -V' are
        positive definite; ``None`` when empty.
    eps : float or None
        The weight evaluated (the one given, else ``eps_max / 2``; ``None`` when the range is
        empty and none was given).
    energy_positive_definite, energy_decay_ok : bool
        ``P_eps > 0`` (V positive definite) and ``W(eps) > 0`` (V' negative definite) at ``eps``,
        by more than rounding after scaling each to a unit diagonal (False without eps).
    energy_min_eigenvalue, decay_min_eigenvalue : float
        Smallest eigenvalues of ``P_eps`` and ``W(eps)`` at ``eps`` (nan without eps), unscaled:
        within ``eps ||.||`` of the truth, so a tiny one may carry the wrong sign where the
        booleans above still tell.
    """

    state_matrix: np.ndarray
    eigenvalues: np.ndarray
    max_real_part: float
    tolerance: float
    verdict: str
    defective_on_axis: bool
    lyapunov: np.ndarray | None
    lyapunov_positive_definite: bool | None
    eps_range: tuple[float, float] | None
    eps: float | None
    energy_positive_definite: bool
    energy_decay_ok: bool
    energy_min_eigenvalue: float
    decay_min_eigenvalue: float

    @property
    def is_exponentially_stable(self) -> bool:
        return self.verdict == "exponentially stable"


def energy_matrices(model: SuspensionModel, eps: float) -> tuple[np.ndarray, np.ndarray]:
    """``(P_eps, W(eps))`` with ``V = 1/2 X^T P_eps X`` and ``V' = -X^T W(eps) X`` (module
    docstring); ``eps`` in 1/s."""
    if not isinstance(model, SuspensionModel):
        raise TypeError(f"model: expected a SuspensionModel, got {type(model).__name__}")
    e = as_float("eps", eps)
    m, b, k = model.mass, model.damping, model.stiffness
    with np.errstate(over="ignore", invalid="ignore"):
        p = np.block([[k, e * m], [e * m, m]])
        w = np.block([[e * k, 0.5 * e * b], [0.5 * e * b, b - e * m]])
    if not (np.all(np.isfinite(p)) and np.all(np.isfinite(w))):
        raise ValueError(f"eps: {e:g} 1/s puts the energy matrices P_eps, W(eps) beyond float64 for this model")
    return p, w


def _uncertainties(a: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Eigenvalues of ``a`` and how far rounding can move each: ``CLUSTER * eps * ||A|| * s_i``
    with ``s_i = ||y_i|| ||x_i|| / |y_i^H x_i|`` the eigenvalue's condition number (left and
    right eigenvectors), both of the balanced matrix ``D^-1 A D`` (same eigenvalues). A Jordan pair
    split by rounding has ``s ~ 1/separation``, so its two
    computed eigenvalues lie within their uncertainties of each other; well separated
    eigenvalues of a stiff model have small ones however large ``||A||`` is. The first-order
    figure is capped at ``sqrt(CLUSTER eps) ||A||``, the reach of a Jordan pair. Third: the
    absolute floor ``CLUSTER * eps * ||D^-1 A D||``."""
    with np.errstate(invalid="ignore"):  # SciPy casts its unused permutation output, NaN for extreme scalings
        balanced, _ = scipy.linalg.matrix_balance(a, permute=False)  # a diagonal similarity: the norm that rounding sees
    if np.all(np.isfinite(balanced)):
        a = balanced
    lam, left, right = scipy.linalg.eig(a, left=True, right=True)
    dots = np.abs(np.einsum("ij,ij->j", left.conj(), right))
    norms = np.linalg.norm(left, axis=0) * np.linalg.norm(right, axis=0)
    with np.errstate(divide="ignore"):
        cond = np.where(dots > 0, norms / np.maximum(dots, np.finfo(float).tiny), np.inf)
    scale = max(float(np.linalg.norm(a, 2)), np.finfo(float).tiny)
    eps = np.finfo(float).eps
    # First order in eps for simple eigenvalues; a Jordan pair moves by ~ sqrt(eps) ||A|| at most.
    unc = np.minimum(CLUSTER * eps * scale * cond, np.sqrt(CLUSTER * eps) * scale)
    return lam, unc, CLUSTER * eps * scale


def _defective_on_axis(a: np.ndarray, lam: np.ndarray, unc: np.ndarray, on_axis: np.ndarray) -> bool:
    """Whether some cluster of eigenvalues on the imaginary axis lacks eigenvectors. Two
    eigenvalues belong to one cluster when they are closer than the sum of their rounding
    uncertainties (scale-aware: each eigenvalue's own condition, not ``||A||``)."""
    idx = list(np.flatnonzero(on_axis))
    if len(idx) < 2:
        return False
    n2 = a.shape[0]
    eps_a = 100.0 * np.finfo(float).eps * max(float(np.linalg.norm(a, 2)), np.finfo(float).tiny)
    while idx:
        i = idx.pop(0)
        group = [i] + [j for j in idx if abs(lam[j] - lam[i]) <= unc[i] + unc[j]]
        idx = [j for j in idx if j not in group]
        if len(group) < 2:
            continue
        centre = complex(np.mean(lam[group]))
        spread = max(abs(lam[j] - centre) for j in group)
        sv = np.linalg.svd(a - centre * np.eye(n2), compute_uv=False)
        geometric = int(np.sum(sv <= 10.0 * max(spread, eps_a)))
        if geometric < len(group):
            return True
    return False


def _eps_max(model: SuspensionModel) -> float | None:
    m, b, k = model.mass, model.damping, model.stiffness
    lam_k = scipy.linalg.eigh(k, m, eigvals_only=True)
    w1 = float(np.sqrt(lam_k[0])) if lam_k[0] > 0 else 0.0
    try:
        np.linalg.cholesky(k)
    except np.linalg.LinAlgError:
        return None
    try:
        with np.errstate(over="ignore", invalid="ignore"):
            c = m + 0.25 * b @ np.linalg.solve(k, b)
    except np.linalg.LinAlgError:  # K singular to rounding though its Cholesky passed: no V of this form
        return None
    if not np.all(np.isfinite(c)):
        raise ValueError("model: M + B K^-1 B / 4 is beyond float64 (damping b far above sqrt(k m)): express it in other units")
    c = 0.5 * c + 0.5 * c.T  # no overflow near the float64 range
    lam_w = float(scipy.linalg.eigh(b, c, eigvals_only=True)[0])
    eps_max = min(w1, lam_w)
    if not eps_max > 0.0:
        return None
    return _bisect_eps_max(model, eps_max)


def _both_pd(model: SuspensionModel, eps: float) -> bool:
    try:
        p, w = energy_matrices(model, eps)
    except ValueError:  # beyond float64 at this weight: not a usable one
        return False
    return _clearly_positive_definite(p) and _clearly_positive_definite(w)


def _clearly_positive_definite(s: np.ndarray) -> bool:
    """Whether the symmetric ``s`` is positive definite by more than rounding: its diagonal
    positive, and the smallest eigenvalue of ``D s D``, ``D = diag(s_ii)^(-1/2)`` (unit diagonal,
    the same inertia), above ``n eps ||D s D||``. The scaling keeps a positive definite matrix of
    widely spread scales (a 1e-300 kg mass beside 1 N/m) from being judged by its largest entries."""
    d = np.diag(s)
    if not np.all(d > 0.0):
        return False
    r = 1.0 / np.sqrt(d)
    unit = s * r[:, None] * r[None, :]
    unit = 0.5 * unit + 0.5 * unit.T
    return bool(np.linalg.eigvalsh(unit)[0] > s.shape[0] * np.finfo(float).eps * float(np.linalg.norm(unit, 2)))


def _bisect_eps_max(model: SuspensionModel, guess: float) -> float | None:
    """Refine the closed-form ``eps_max`` against ``eigvalsh`` (a bracket around the guess)."""
    lo, hi = 0.5 * guess, 2.0 * guess
    while not _both_pd(model, lo):
        lo *= 0.5
        if lo < 1e-12 * guess:
            return None
    while _both_pd(model, hi):  # not expected: the closed form is an upper bound
        hi *= 2.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if _both_pd(model, mid):
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-13 * hi:
            break
    return lo


def stability(model: SuspensionModel, *, eps: float | None = None) -> StabilityResult:
    """Stability of ``model`` from the spectrum of the state matrix, the Lyapunov equation and
    the paper's energy function with cross term weight ``eps`` (1/s; default ``eps_max / 2``).
    See the module docstring for ``W(eps)``.
    """
    if not isinstance(model, SuspensionModel):
        raise TypeError(f"model: expected a SuspensionModel, got {type(model).__name__}")
    if eps is not None:
        eps = as_float("eps", eps, positive=True)
    check_rates(model)
    a = state_matrix(model)
    lam, unc, floor = _uncertainties(a)
    order = np.argsort(-lam.real, kind="stable")
    lam, unc = lam[order], unc[order]
    tols = np.maximum(np.maximum(RTOL * np.abs(lam), unc), max(floor, np.finfo(float).tiny))
    tol = float(tols[0])
    max_re = float(lam.real[0])
    on_axis = np.abs(lam.real) <= tols
    defective = _defective_on_axis(a, lam, unc, on_axis)

    eps_max = _eps_max(model)
    eps_range = None if eps_max is None else (0.0, eps_max)
    if eps is None and eps_max is not None:
        eps = 0.5 * eps_max
    proven = False
    if eps is not None:
        p_e, w_e = energy_matrices(model, eps)
        e_min = float(np.linalg.eigvalsh(p_e)[0])
        d_min = float(np.linalg.eigvalsh(w_e)[0])
        energy_pd, decay_pd = _clearly_positive_definite(p_e), _clearly_positive_definite(w_e)
        proven = energy_pd and decay_pd
    else:
        e_min = d_min = float("nan")
        energy_pd = decay_pd = False

    resolved = bool(np.all(lam.real < -tols))
    # The energy function decides only where rounding leaves the sign open: every eigenvalue on
    # the axis lies within its rounding uncertainty of it (not merely within RTOL |lambda|, which
    # counts a damping ratio below 1e-9 as none, and stays so).
    rounding = np.maximum(unc, max(floor, np.finfo(float).tiny))
    undecided = bool(np.all(np.abs(lam.real[on_axis]) <= rounding[on_axis]))
    by_energy = proven and not resolved and undecided
    if bool(np.any(lam.real > tols)):
        verdict = "unstable"
    elif resolved or by_energy:
        verdict = "exponentially stable"
        defective = False  # a proof of decay leaves no eigenvalue on the axis
    elif defective:
        verdict = "unstable"
    else:
        verdict = "marginally stable"

    p_lyap = None
    p_pd = None
    if resolved:  # not where only the energy function shows it: P of A would carry rounding only
        # LAPACK trsyl on a stiff model's ||A||; captured in this thread alone (a sweep's cases
        # may run in threads)
        with capture_warnings() as caught:
            p_lyap = scipy.linalg.solve_continuous_lyapunov(a.T, -np.eye(a.shape[0]))
        for text in caught:
            warnings.warn(f"Lyapunov matrix P may be inaccurate: {text}", IllConditionedWarning, stacklevel=2)
        p_lyap = 0.5 * p_lyap + 0.5 * p_lyap.T
        p_pd = bool(np.linalg.eigvalsh(p_lyap)[0] > 0.0)
        p_lyap.setflags(write=False)

    a.setflags(write=False)
    lam.setflags(write=False)
    return StabilityResult(
        state_matrix=a,
        eigenvalues=lam,
        max_real_part=max_re,
        tolerance=tol,
        verdict=verdict,
        defective_on_axis=defective,
        lyapunov=p_lyap,
        lyapunov_positive_definite=p_pd,
        eps_range=eps_range,
        eps=eps,
        energy_positive_definite=energy_pd,
        energy_decay_ok=decay_pd,
        energy_min_eigenvalue=e_min,
        decay_min_eigenvalue=d_min,
    )
