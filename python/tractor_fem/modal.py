"""Step 2 of the pipeline: modal analysis (paper section 2, Table 3).

The undamped generalized eigenproblem ``K X = w^2 M X`` is solved with
:func:`scipy.linalg.eigh`; the damping is then projected on the mass-normalized modes and
decoupled (``"rayleigh"``, the paper's quotient, or ``"diagonal"``, the diagonal of
``B_n = Phi^T B Phi``). Neither decoupling is exact for non-proportional damping; the dropped
coupling is measured by :attr:`ModalAnalysis.coupling_ratio` and
:attr:`ModalAnalysis.commutation_residual` (zero exactly when B M^-1 K = K M^-1 B, the
Caughey-O'Kelly condition for classical damping).
"""

from __future__ import annotations

import functools
import math
import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from . import _core
from ._validation import frobenius, one_of
from .model import SuspensionModel

__all__ = [
    "PAPER_TABLE3",
    "ModalAnalysis",
    "complex_modes",
    "modal_analysis",
    "state_matrix",
    "state_matrix_of",
    "superpose",
    "superpose_planes",
    "table3",
]

_DECOUPLINGS = ("rayleigh", "diagonal")

#: A first entry below this fraction of the largest entry counts as zero when scaling X.
_ZERO_ENTRY_RTOL = 1e-8

#: Table 3 of the paper (section 3 of the spec), used only as the reference column.
PAPER_TABLE3: dict[str, float] = {
    "w1": 2.7340,
    "w2": 7.4840,
    "X1[0]": 1.0,
    "X1[1]": 1.2890,
    "X2[0]": 1.0,
    "X2[1]": -1.4645,
    "phi1[0]": 0.7753,
    "phi1[1]": 1.0,
    "phi2[0]": 1.0,
    "phi2[1]": -1.4645,
    "M1": 480.46,
    "M2": 907.54,
    "K1": 3593.4,
    "K2": 50834.0,
    "phihat1[0]": 0.0354,
    "phihat1[1]": 0.0456,
    "phihat2[0]": 0.0332,
    "phihat2[1]": -0.0486,
    "Bn[0,0]": 0.0034,
    "Bn[0,1]": -0.0156,
    "Bn[1,0]": -0.0156,
    "Bn[1,1]": 0.1349,
    "w1^2": 7.4789,
    "w2^2": 56.0126,
    "B1": 1.0061,
    "B2": 38.9460,
    "zeta1": 0.1839,
    "zeta2": 2.6019,
}


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.float64)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class ModalAnalysis:
    """Modes of a :class:`SuspensionModel`, in ascending frequency (index i = mode i+1).

    Attributes
    ----------
    omega : (n,) rad/s
        Undamped natural frequencies ``w_i`` (the paper's Table 3 column "Hz" holds these).
        Rigid-body modes give exactly 0.0. A genuinely negative ``omega2`` (indefinite K,
        ``allow_indefinite=True``) gives ``omega = nan``.
    omega2 : (n,) rad^2/s^2
        ``w_i^2`` (eigenvalues of ``K X = w^2 M X``; round-off-sized values set to 0.0).
    X : (n, n)
        Amplitude vectors (columns are modes), first entry 1 (or, where the first entry is zero,
        the largest-magnitude entry 1).
    phi : (n, n)
        Normal modes ``X_i / max(X_i)`` with the algebraic maximum, as in the paper (mode 2
        stays ``[1, -1.4645]``); the maximum is >= 1, so the scaling is deterministic.
    modal_mass, modal_stiffness : (n,) kg, N/m
        ``M_i = phi_i^T M phi_i`` and ``K_i = phi_i^T K phi_i``.
    phi_hat : (n, n) kg^-1/2
        Mass-normalized modes ``phi_i / sqrt(M_i)`` (columns), ``phi_hat^T M phi_hat = I``.
    generalized_damping : (n, n) 1/s
        ``B_n = phi_hat^T B phi_hat`` (full: not diagonal for non-proportional damping).
    modal_damping : (n,) 1/s
        Decoupled ``B_i`` of ``eta_i'' + B_i eta_i' + w_i^2 eta_i = 0``: ``"rayleigh"`` is
        ``phi_hat_i^T B phi_hat_i / (phi_hat_i^T phi_hat_i)`` (the paper), ``"diagonal"`` is
        ``(B_n)_ii``.
    zeta : (n,) dimensionless
        ``B_i / (2 w_i)`` with IEEE division: for a rigid mode (w_i = 0) it is ``inf`` when
        ``B_i > 0`` and ``nan`` when ``B_i = 0`` (no critical damping exists).
    coupling_ratio : float
        ``max |offdiag(B_n)| / max |diag(B_n)|``; 0 for B = 0 (and for one degree of freedom).
    commutation_residual : float
        ``||B M^-1 K - K M^-1 B||_F / (||B M^-1 K||_F + tiny)``; 0 for proportional damping.
    complex_eigenvalues : (2n,) complex, 1/s
        Eigenvalues of the state matrix ``[[0, I], [-M^-1 K, -M^-1 B]]`` (exact for any damping,
        no decoupling), sorted by modulus then imaginary part.
    exact_frequency, damped_frequency : (n,) rad/s
        Per complex mode: ``|lambda|`` (the undamped natural frequency of that mode) and
        ``|Im lambda|`` (the damped one, 0 for an overdamped mode), in ascending
        ``exact_frequency``.
    exact_zeta : (n,)
        ``-Re lambda / |lambda|`` for a conjugate pair. Overdamped modes give two real
        eigenvalues; they are paired by the undamped mode their eigenvectors lie along (the rest
        as the Duffin split of an overdamped system pairs them: :func:`_real_pairs`) and the
        pair ``l1, l2`` gives ``omega_n = sqrt(l1 l2)``, ``zeta = -(l1 + l2) / (2 omega_n) >= 1``
        (a rigid mode, ``omega_n = 0``: ``inf`` where damped, ``nan`` where not). For proportional
        damping these equal ``omega`` and ``B_i / (2 omega_i)`` of the decoupled analysis; for
        non-proportional damping they are the exact values that ``zeta`` approximates.
    """

    model: SuspensionModel
    decoupling: str
    omega: np.ndarray
    omega2: np.ndarray
    X: np.ndarray
    phi: np.ndarray
    modal_mass: np.ndarray
    modal_stiffness: np.ndarray
    phi_hat: np.ndarray
    generalized_damping: np.ndarray
    modal_damping: np.ndarray
    zeta: np.ndarray
    coupling_ratio: float
    commutation_residual: float
    complex_eigenvalues: np.ndarray | None = None
    exact_frequency: np.ndarray | None = None
    damped_frequency: np.ndarray | None = None
    exact_zeta: np.ndarray | None = None

    @property
    def damped_frequency_hz(self) -> np.ndarray | None:
        """``damped_frequency / (2 pi)`` in Hz."""
        return None if self.damped_frequency is None else self.damped_frequency / (2.0 * np.pi)

    @property
    def n_modes(self) -> int:
        return int(self.omega.size)

    @property
    def frequency_hz(self) -> np.ndarray:
        """Natural frequencies ``w_i / (2 pi)`` in Hz."""
        out: np.ndarray = self.omega / (2.0 * np.pi)
        return out

    @property
    def rayleigh_damping(self) -> np.ndarray:
        """The paper's ``B_i = phi_hat_i^T B phi_hat_i / (phi_hat_i^T phi_hat_i)`` (1/s)."""
        return _rayleigh(self.phi_hat, self.model.damping)

    @property
    def diagonal_damping(self) -> np.ndarray:
        """``diag(B_n)`` (1/s)."""
        return np.diag(self.generalized_damping).copy()

    def to_modal(self, x: Any) -> np.ndarray:
        """Modal coordinates ``eta = Phi^T M x`` of a displacement (m): a vector of length n_dof or
        an array of shape ``(n_t, n_dof)`` (one state a row); the result has the same layout."""
        arr = self._coords("x", x)
        if arr.ndim == 1:
            out: np.ndarray = self.phi_hat.T @ (self.model.mass @ arr)
            return out
        return superpose(arr, self.model.mass @ self.phi_hat)[0]

    def to_physical(self, eta: Any) -> np.ndarray:
        """Physical coordinates ``x = Phi eta`` (superposition of the modes): a vector of length
        n_modes or an array of shape ``(n_t, n_modes)``."""
        arr = self._coords("eta", eta)
        if arr.ndim == 1:
            out: np.ndarray = self.phi_hat @ arr
            return out
        return superpose(arr, self.phi_hat.T)[0]

    def table3(self) -> list[tuple[str, float, float, str]]:
        """See :func:`table3`."""
        return table3(self)

    def decoupling_error(self, horizon: float) -> float:
        """How far this decoupling can move the free motion within ``horizon`` seconds: the
        largest relative change of the state, over every initial state and every time in
        ``[0, horizon]``, from the exact equations (the full ``B_n``) to the decoupled ones (the
        diagonal ``modal_damping``)::

            max_t || exp(A t) - exp(A_dec t) ||_2

        in the energy norm ``||q||^2 = sum_i w_i^2 eta_i^2 + eta_i'^2`` (the modes are
        mass-normalized, so this is twice the physical energy; ``max(w_i, 1 / horizon)`` stands
        in for ``w_i`` of a rigid mode). Both transitions are contractions in that norm, so the
        value lies in ``[0, 2]``: 0 where nothing is dropped (proportional damping and
        ``"diagonal"``, or ``B = 0``), about 1 where the decoupled motion has nothing to do with
        the exact one. A response to inputs superposes such free motions, so its relative change
        is of the same order. NaN for an unstable model (a negative ``omega2``).

        The maximum is sought at equal steps (at least 512, and 8 per period of the fastest
        oscillation, at most 2048) and geometric ones from a tenth of the fastest time scale,
        over the horizon or until both motions have decayed to 1e-4 of their start, then refined
        around the largest; the value is cached per model and horizon.
        """
        if isinstance(horizon, (bool, np.bool_)) or not isinstance(horizon, (numbers.Real, np.floating, np.integer)):
            raise TypeError(f"horizon: expected a time in s, got {type(horizon).__name__} {horizon!r}")
        try:
            t_max = float(horizon)
        except OverflowError:  # an integer past float64
            t_max = math.inf
        if not (math.isfinite(t_max) and t_max > 0.0):
            raise ValueError(f"horizon: expected a finite time > 0 s, got {horizon!r}")
        exact = np.asarray(self.generalized_damping)
        decoupled = np.diag(self.modal_damping)
        if np.array_equal(exact, decoupled):
            return 0.0
        if not (np.all(np.isfinite(self.omega)) and np.all(np.isfinite(exact)) and np.all(np.isfinite(decoupled))):
            return float("nan")
        n = self.n_modes
        return _cached_gap(np.asarray(self.omega).tobytes(), exact.tobytes(), decoupled.tobytes(), n, t_max)

    def _coords(self, name: str, value: Any) -> np.ndarray:
        if isinstance(value, (str, bytes)):
            raise TypeError(f"{name}: expected an array of numbers, got {type(value).__name__}")
        arr = np.asarray(value)
        if arr.dtype == bool or not np.issubdtype(arr.dtype, np.number) or np.iscomplexobj(arr):
            raise TypeError(f"{name}: expected real numbers, got dtype {arr.dtype}")
        arr = np.asarray(arr, dtype=np.float64)
        n = self.n_modes
        if arr.ndim not in (1, 2) or arr.shape[-1] != n:
            raise ValueError(f"{name}: expected shape ({n},) or (n_t, {n}), got {arr.shape}")
        return arr


def superpose(history: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, bool]:
    """``history @ weights`` for a long history of shape ``(n_t, q)`` (one state a row) and a small
    ``(q, p)`` matrix, as a C-contiguous ``(n_t, p)`` array, and whether all of it is finite.

    One pass over memory in the core, parallel over blocks of rows; a general matrix product is
    the wrong tool for an inner dimension of two or three (its threads cost more than the
    arithmetic). A history that is the transpose of a C-contiguous array (the rows of a batch
    solve, ``eta[rows].T``) is read in place; any other layout is copied to C order first.
    """
    a = np.asarray(history, dtype=np.float64)
    w = np.ascontiguousarray(weights, dtype=np.float64)
    if a.ndim != 2 or w.ndim != 2 or a.shape[1] != w.shape[0]:
        raise ValueError(f"superpose: shapes {a.shape} and {w.shape} do not chain")
    if a.T.flags.c_contiguous:
        out, finite = _core.superpose(a=a.T, w=w, a_transposed=True)
    else:
        out, finite = _core.superpose(a=np.ascontiguousarray(a), w=w, a_transposed=False)
    return out, bool(finite)


def superpose_planes(planes: list[np.ndarray], weights: np.ndarray) -> tuple[np.ndarray, bool]:
    """``sum_k planes[k] weights[k, :]`` of separate histories of equal length (each read in
    place, never stacked) and a small ``(len(planes), p)`` matrix, transposed: a C-contiguous
    ``(p, n)`` array, one row per column of ``weights``, and whether all of it is finite. The
    same sums as :func:`superpose` of the planes side by side, in the same order."""
    flat = [np.ascontiguousarray(a, dtype=np.float64).reshape(-1) for a in planes]
    out, finite = _core.superpose_planes(planes=flat, w=np.ascontiguousarray(weights, dtype=np.float64))
    return out, bool(finite)


#: Sample times of :meth:`ModalAnalysis.decoupling_error`: equal steps (at least this many, and
#: at least this many per period of the fastest eigenvalue, at most the cap) and geometric ones.
_GAP_STEPS, _GAP_PER_PERIOD, _GAP_STEPS_CAP, _GAP_GEOMETRIC = 512, 8, 2048, 64
#: Where both free motions have decayed to this fraction of their start, the gap is not sought further.
_GAP_DECAYED = 1e-4
#: Above this condition number of an eigenvector matrix the transitions are taken by expm instead.
_GAP_EIG_COND = 1e4
#: Samples whose 2-norm is taken (SVD) at a time, in falling order of their Frobenius norm.
_GAP_BATCH = 32


def _modal_state_matrix(omega: np.ndarray, b: np.ndarray, s: np.ndarray) -> np.ndarray:
    """The state matrix of ``eta'' + b eta' + w^2 eta = 0`` in ``q = [s eta, eta']``."""
    n = omega.size
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.diag(s)
    a[n:, :n] = -np.diag(omega**2 / s)
    a[n:, n:] = -b
    return a


@functools.lru_cache(maxsize=64)
def _cached_gap(omega: bytes, exact: bytes, decoupled: bytes, n: int, horizon: float) -> float:
    """:func:`_transition_gap` of the arrays given by their bytes: a run repeated on one model
    (other starts, other inputs) measures its decoupling once."""
    return _transition_gap(
        np.frombuffer(omega, dtype=np.float64),
        np.frombuffer(exact, dtype=np.float64).reshape(n, n),
        np.frombuffer(decoupled, dtype=np.float64).reshape(n, n),
        horizon,
    )


def _powers(a: np.ndarray, start: float, step: float, count: int) -> np.ndarray:
    """``expm(a (start + k step))`` for ``k = 0 .. count-1``: two exponentials and products."""
    out = np.empty((count, *a.shape))
    out[0] = scipy.linalg.expm(a * start)
    one = scipy.linalg.expm(a * step)
    for k in range(1, count):
        out[k] = out[k - 1] @ one
    return out


def _squarings(a: np.ndarray, smallest: float, count: int) -> np.ndarray:
    """``expm(a smallest 2^k)`` for ``k = count .. 0`` (largest first): one exponential, squared."""
    out = np.empty((count + 1, *a.shape))
    out[count] = scipy.linalg.expm(a * smallest)
    for k in range(count - 1, -1, -1):
        out[k] = out[k + 1] @ out[k + 1]
    return out


def _transition_gap(omega: np.ndarray, exact: np.ndarray, decoupled: np.ndarray, horizon: float) -> float:
    """``max_t ||exp(A t) - exp(A_dec t)||_2`` of :meth:`ModalAnalysis.decoupling_error`.

    Both transitions are ``V diag(exp(l t)) V^-1``, so the difference at every sample time is
    one matrix product (the rank-one terms ``v_a w_a^T`` weighted by ``+-exp(l_a t)``). Its
    2-norm is taken exactly (SVD) at every sample that could hold the largest (its Frobenius
    norm, an upper bound, above the largest found), then on a finer grid around the largest. Eigenvector matrices with
    a condition number over 1e4 (a mode near critical damping) would lose digits in that form;
    then equally spaced samples are powers of one step's matrix exponential and the geometric
    ones repeated squarings (ratio sqrt 2). NaN where a motion grows (an eigenvalue with a
    positive real part).
    """
    s = np.maximum(omega, 1.0 / horizon)
    mats = [_modal_state_matrix(omega, b, s) for b in (exact, decoupled)]
    pairs = [np.linalg.eig(a) for a in mats]
    lam = np.concatenate([p[0] for p in pairs])
    if float(np.max(lam.real)) > 64.0 * np.finfo(float).eps * max(float(np.max(np.abs(lam))), 1.0 / horizon):
        return float("nan")  # a growing motion (damping not positive semi-definite): no relative bound
    slowest = float(np.min(-lam.real))
    t_end = horizon if not slowest > 0.0 else min(horizon, math.log(1.0 / _GAP_DECAYED) / slowest)
    # equal steps resolve the fastest oscillation, geometric ones the fastest decay
    fastest = float(np.max(np.abs(lam)))
    oscillation = float(np.max(np.abs(lam.imag)))
    t_first = min(t_end, 0.1 / fastest) if fastest > 0.0 else t_end
    steps = int(min(_GAP_STEPS_CAP, max(_GAP_STEPS, math.ceil(_GAP_PER_PERIOD * oscillation * t_end / (2.0 * math.pi)))))
    t_equal = np.linspace(0.0, t_end, steps + 1)[1:]
    dim = mats[0].shape[0]
    if max(np.linalg.cond(p[1]) for p in pairs) > _GAP_EIG_COND:

        def gap_at(times: np.ndarray) -> np.ndarray:
            """Equally spaced ``times``: one exponential for the first and one for the step."""
            step = (times[-1] - times[0]) / max(times.size - 1, 1)
            out: np.ndarray = _powers(mats[0], times[0], step, times.size) - _powers(mats[1], times[0], step, times.size)
            return out

        # the geometric samples as two chains of squarings, t_end / 2^k and t_end / (sqrt 2 2^k)
        halvings = max(math.ceil(math.log2(t_end / t_first)), 0) if t_first < t_end else 0
        ks = np.arange(halvings + 1)
        t_geometric = np.concatenate([t_end * 0.5**ks, t_end * 0.5 ** (ks + 0.5)])
        geometric = np.concatenate(
            [
                _squarings(mats[0], t_end * 0.5**e, halvings) - _squarings(mats[1], t_end * 0.5**e, halvings)
                for e in (halvings, halvings + 0.5)
            ]
        )
        t = np.concatenate([t_equal, t_geometric])
        gaps = np.concatenate([gap_at(t_equal), geometric])
    else:
        # row a of `terms`: v_a w_a^T flattened, the exact terms first; the decoupled ones with -1
        terms = np.concatenate(
            [
                (vec.T[:, :, None] * np.linalg.inv(vec)[:, None, :]).reshape(dim, dim * dim) * sign
                for (_, vec), sign in zip(pairs, (1.0, -1.0), strict=True)
            ]
        )

        def gap_at(times: np.ndarray) -> np.ndarray:
            out: np.ndarray = (np.exp(np.outer(times, lam)) @ terms).real.reshape(times.size, dim, dim)
            return out

        t = np.concatenate([t_equal, np.geomspace(t_first, t_end, _GAP_GEOMETRIC)])
        gaps = gap_at(t)
    order = np.argsort(t, kind="stable")
    t, gaps = t[order], gaps[order]
    # the largest 2-norm over the samples, exactly: the Frobenius norm bounds each from above, so
    # the samples are taken (SVD) in falling order of it until it falls below the largest found
    upper = np.linalg.norm(gaps, axis=(1, 2))
    best, largest = 0, -1.0
    ranked = np.argsort(upper)[::-1]
    for lo in range(0, ranked.size, _GAP_BATCH):
        batch = ranked[lo : lo + _GAP_BATCH]
        if not upper[batch[0]] > largest:
            break
        norms = np.linalg.norm(gaps[batch], 2, axis=(1, 2))
        k = int(np.argmax(norms))
        if norms[k] > largest:
            best, largest = int(batch[k]), float(norms[k])
    lo_t, hi_t = t[max(best - 1, 0)], t[min(best + 1, t.size - 1)]
    fine = np.linalg.norm(gap_at(np.linspace(lo_t, hi_t, 17)), 2, axis=(1, 2))
    return float(max(largest, np.max(fine)))


def _rayleigh(phi_hat: np.ndarray, b: np.ndarray) -> np.ndarray:
    num = np.einsum("ji,jk,ki->i", phi_hat, b, phi_hat)
    den = np.einsum("ji,ji->i", phi_hat, phi_hat)
    out: np.ndarray = num / den
    return out


def modal_analysis(model: SuspensionModel, decoupling: str = "rayleigh") -> ModalAnalysis:
    """Modal analysis of ``model`` (paper section 2).

    Parameters
    ----------
    model : SuspensionModel
    decoupling : {"rayleigh", "diagonal"}
        How the modal damping ``B_i`` is taken from the (non-diagonal) ``B_n``.

    Returns
    -------
    ModalAnalysis
    """
    if not isinstance(model, SuspensionModel):
        raise TypeError(f"model: expected a SuspensionModel, got {type(model).__name__}")
    decoupling = one_of("decoupling", decoupling, _DECOUPLINGS)
    m, b, k = model.mass, model.damping, model.stiffness
    n = model.n_dof
    check_rates(model)

    lam, vec = scipy.linalg.eigh(k, m)  # ascending; vec^T M vec = I
    # Round-off-sized eigenvalues are rigid-body modes: exactly zero, never NaN.
    scale_k = _norm2(k)  # finite: check_rates
    m_min = float(np.linalg.eigvalsh(m)[0])
    tol = 64.0 * n * np.finfo(float).eps * scale_k / m_min
    lam = np.where(np.abs(lam) <= tol, 0.0, lam)
    omega2 = lam
    omega = np.full(n, np.nan)
    nonneg = omega2 >= 0.0
    omega[nonneg] = np.sqrt(omega2[nonneg])

    # Amplitude vectors: first entry 1 (largest-magnitude entry where the first is ~0).
    X = np.empty_like(vec)
    for i in range(n):
        v = vec[:, i]
        big = float(np.max(np.abs(v)))
        pivot = v[0] if abs(v[0]) > _ZERO_ENTRY_RTOL * big else v[int(np.argmax(np.abs(v)))]
        X[:, i] = v / pivot
    # Normal modes: divide by the algebraic maximum (>= 1 because some entry equals 1).
    phi = X / np.max(X, axis=0)

    modal_mass = np.einsum("ji,jk,ki->i", phi, m, phi)
    modal_stiffness = np.einsum("ji,jk,ki->i", phi, k, phi)
    phi_hat = phi / np.sqrt(modal_mass)
    b_n = phi_hat.T @ b @ phi_hat
    b_n = 0.5 * b_n + 0.5 * b_n.T  # no overflow near the float64 range

    modal_damping = _rayleigh(phi_hat, b) if decoupling == "rayleigh" else np.diag(b_n).copy()
    # Round-off-sized modal damping is none: exactly zero, as round-off-sized eigenvalues are (a
    # free-free chain's B 1 = 0 came out -8.3e-15 by Rayleigh and 6.4e-33 by diagonal: its rigid
    # mode's zeta -inf or inf, by rounding, where no damping gives nan).
    tol_b = 64.0 * n * np.finfo(float).eps * _norm2(b) / m_min
    modal_damping = np.where(np.abs(modal_damping) <= tol_b, 0.0, modal_damping)
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = modal_damping / (2.0 * omega)

    diag_max = float(np.max(np.abs(np.diag(b_n))))
    off = b_n - np.diag(np.diag(b_n))
    off_max = float(np.max(np.abs(off))) if n > 1 else 0.0
    if off_max == 0.0:
        coupling = 0.0
    elif diag_max == 0.0:
        coupling = float("inf")
    else:
        coupling = off_max / diag_max

    minv_k = np.linalg.solve(m, k)
    minv_b = np.linalg.solve(m, b)
    bmk = b @ minv_k
    commutation = frobenius(bmk - k @ minv_b) / (frobenius(bmk) + np.finfo(float).tiny)

    eig, w_exact, w_damped, z_exact = complex_modes(model)
    return ModalAnalysis(
        model=model,
        decoupling=decoupling,
        omega=_readonly(omega),
        omega2=_readonly(omega2),
        X=_readonly(X),
        phi=_readonly(phi),
        modal_mass=_readonly(modal_mass),
        modal_stiffness=_readonly(modal_stiffness),
        phi_hat=_readonly(phi_hat),
        generalized_damping=_readonly(b_n),
        modal_damping=_readonly(modal_damping),
        zeta=_readonly(zeta),
        coupling_ratio=coupling,
        commutation_residual=commutation,
        complex_eigenvalues=_readonly_complex(eig),
        exact_frequency=_readonly(w_exact),
        damped_frequency=_readonly(w_damped),
        exact_zeta=_readonly(z_exact),
    )


def _readonly_complex(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a, dtype=np.complex128)
    a.setflags(write=False)
    return a


def check_rates(model: SuspensionModel) -> None:
    """ValueError naming the model where ``M^-1 K`` or ``M^-1 B`` (its squared frequencies and
    its damping rates) is beyond float64: a mass of 1e-200 kg on a 1e200 N/m spring. Each entry
    is finite on its own, so the model was accepted; every analysis of it would overflow."""
    with np.errstate(over="ignore", invalid="ignore"):
        rates = state_matrix(model)
    if not np.all(np.isfinite(rates)):
        raise ValueError(
            "model: M^-1 K or M^-1 B is beyond float64 (the squared frequencies k/m and the damping rates b/m of "
            "this model): express it in other units"
        )
    for what, matrix, unit in (("stiffness", model.stiffness, "N/m"), ("damping", model.damping, "N s/m")):
        if not math.isfinite(_norm2(matrix)):  # each k / m (b / m) within float64, but not the norm
            raise ValueError(
                f"model: the norm of the {what} matrix (largest entry {float(np.max(np.abs(matrix))):.3g} {unit}) "
                "is beyond float64, and so is the rounding its modes are judged by: express it in other units"
            )


def _norm2(a: NDArray[np.float64]) -> float:
    """The spectral norm of ``a``, scaled by its largest entry (inf only where the norm is)."""
    big = float(np.max(np.abs(a)))
    with np.errstate(over="ignore"):
        return big * float(np.linalg.norm(a / big, 2)) if big > 0.0 else 0.0


def state_matrix(model: SuspensionModel) -> np.ndarray:
    """The first-order form ``[[0, I], [-M^-1 K, -M^-1 B]]`` of ``M x'' + B x' + K x = 0``
    (state ``(x, x')``)."""
    return state_matrix_of(model.mass, model.damping, model.stiffness)


def state_matrix_of(
    mass: NDArray[np.float64], damping: NDArray[np.float64], stiffness: NDArray[np.float64]
) -> NDArray[np.float64]:
    """:func:`state_matrix` of the matrices ``M``, ``B``, ``K`` (each ``n x n``) themselves."""
    n = mass.shape[0]
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -np.linalg.solve(mass, stiffness)
    a[n:, n:] = -np.linalg.solve(mass, damping)
    return a


def complex_modes(model: SuspensionModel) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Exact (state-space) modes: ``(eigenvalues, omega_n, omega_d, zeta)``; see
    :class:`ModalAnalysis` (``complex_eigenvalues``, ``exact_frequency``, ``damped_frequency``,
    ``exact_zeta``)."""
    lam, vec = scipy.linalg.eig(state_matrix(model))
    scale = max(float(np.max(np.abs(lam))), np.finfo(float).tiny)
    tol = 1e3 * np.finfo(float).eps * scale
    lam = np.where(np.abs(lam.imag) <= tol, lam.real + 0j, lam)
    order = np.lexsort((lam.imag, np.abs(lam)))
    lam, vec = lam[order], vec[:, order]
    pairs = lam[lam.imag > 0]
    w_n = list(np.abs(pairs))
    w_d = list(np.abs(pairs.imag))
    zeta = list(-pairs.real / np.abs(pairs))
    paired, single = _real_pairs(model, lam, vec)
    for l1, l2 in paired:
        wn = float(np.sqrt(abs(l1 * l2)))
        w_n.append(wn)
        w_d.append(0.0)
        if wn > 0:
            zeta.append(float(-(l1 + l2) / (2.0 * wn)))
        else:  # a rigid mode: damped (a root -B_i) or not
            zeta.append(float("inf") if l1 + l2 != 0.0 else float("nan"))
    for r in single:  # cannot happen for real M, B, K; kept total
        w_n.append(abs(r))
        w_d.append(0.0)
        zeta.append(float("nan"))
    w_n_arr, w_d_arr, z_arr = (np.asarray(v, dtype=float) for v in (w_n, w_d, zeta))
    idx = np.argsort(w_n_arr, kind="stable")
    return lam, w_n_arr[idx], w_d_arr[idx], z_arr[idx]


def _real_pairs(model: SuspensionModel, lam: np.ndarray, vec: np.ndarray) -> tuple[list[tuple[float, float]], list[float]]:
    """The real eigenvalues of the state matrix, paired into modes: two whose eigenvectors'
    displacements lie mostly along the same undamped mode (``Phi^T M x``, the largest
    component) make that mode's pair, exactly the roots of ``l^2 + B_i l + w_i^2`` under
    proportional damping. The rest (non-proportional damping can put one, or three, on a mode)
    are paired as Duffin's split of an overdamped system pairs them: the i-th smallest modulus
    with the i-th of the larger half (that split alone mispaired two overdamped modes of
    (1 rad/s, zeta 2) and (2 rad/s, zeta 1.2), and a rigid mode with an overdamped one). Roots
    of a rigid mode within ``sqrt(eps)`` of the largest root are 0 (its double root splits by
    that much). A single root left over (not for real M, B, K) is returned on its own."""
    n = model.n_dof
    real = np.flatnonzero(lam.imag == 0)
    if real.size == 0:
        return [], []
    values = lam.real[real].copy()
    big = max(float(np.max(np.abs(lam))), np.finfo(float).tiny)
    w2, modes = scipy.linalg.eigh(model.stiffness, model.mass)
    parts = modes.T @ model.mass @ vec[:n, real].real
    owner = np.argmax(np.abs(parts), axis=0)
    # a rigid mode's roots within sqrt(eps) of 0 are 0 (its double root splits by that much);
    # an overdamped mode's slow root w^2 / B may be that small and is kept (zeta 5000: 2e-4 1/s)
    m_min = float(np.linalg.eigvalsh(model.mass)[0])
    rigid = np.abs(w2) <= 64.0 * n * np.finfo(float).eps * _norm2(model.stiffness) / m_min
    values[rigid[owner] & (np.abs(values) <= np.sqrt(np.finfo(float).eps) * big)] = 0.0
    out: list[tuple[float, float]] = []
    left: list[float] = []
    for mode in range(n):
        mine = np.flatnonzero(owner == mode)
        if mine.size == 2:
            out.append((float(values[mine[0]]), float(values[mine[1]])))
        else:
            left.extend(float(values[i]) for i in mine)
    rest = np.array(sorted(left, key=abs))
    half = rest.size // 2
    out.extend((float(rest[i]), float(rest[rest.size - half + i])) for i in range(half))
    return out, [float(rest[half])] if rest.size % 2 else []


def table3(analysis: ModalAnalysis) -> list[tuple[str, float, float, str]]:
    """The quantities of the paper's Table 3 for a two-degree-of-freedom analysis, as rows
    ``(name, our_value, paper_value, unit)``.

    Our values are computed from ``analysis``; only the third column is the paper's (hard-coded
    in :data:`PAPER_TABLE3`). ``w1, w2`` are in rad/s (the paper labels them Hz). ``B1, B2`` and
    ``zeta1, zeta2`` are always the paper's Rayleigh quotients, whatever ``analysis.decoupling``.
    """
    if not isinstance(analysis, ModalAnalysis):
        raise TypeError(f"analysis: expected a ModalAnalysis, got {type(analysis).__name__}")
    if analysis.n_modes != 2:
        raise ValueError(f"analysis: Table 3 is for a 2-DOF model, got {analysis.n_modes} modes")
    a = analysis
    b_r = a.rayleigh_damping
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta_r = b_r / (2.0 * a.omega)
    ours: list[tuple[str, float, str]] = [
        ("w1", a.omega[0], "rad/s"),
        ("w2", a.omega[1], "rad/s"),
        ("X1[0]", a.X[0, 0], "-"),
        ("X1[1]", a.X[1, 0], "-"),
        ("X2[0]", a.X[0, 1], "-"),
        ("X2[1]", a.X[1, 1], "-"),
        ("phi1[0]", a.phi[0, 0], "-"),
        ("phi1[1]", a.phi[1, 0], "-"),
        ("phi2[0]", a.phi[0, 1], "-"),
        ("phi2[1]", a.phi[1, 1], "-"),
        ("M1", a.modal_mass[0], "kg"),
        ("M2", a.modal_mass[1], "kg"),
        ("K1", a.modal_stiffness[0], "N/m"),
        ("K2", a.modal_stiffness[1], "N/m"),
        ("phihat1[0]", a.phi_hat[0, 0], "kg^-1/2"),
        ("phihat1[1]", a.phi_hat[1, 0], "kg^-1/2"),
        ("phihat2[0]", a.phi_hat[0, 1], "kg^-1/2"),
        ("phihat2[1]", a.phi_hat[1, 1], "kg^-1/2"),
        ("Bn[0,0]", a.generalized_damping[0, 0], "1/s"),
        ("Bn[0,1]", a.generalized_damping[0, 1], "1/s"),
        ("Bn[1,0]", a.generalized_damping[1, 0], "1/s"),
        ("Bn[1,1]", a.generalized_damping[1, 1], "1/s"),
        ("w1^2", a.omega2[0], "rad^2/s^2"),
        ("w2^2", a.omega2[1], "rad^2/s^2"),
        ("B1", b_r[0], "1/s"),
        ("B2", b_r[1], "1/s"),
        ("zeta1", zeta_r[0], "-"),
        ("zeta2", zeta_r[1], "-"),
    ]
    return [(name, float(value), PAPER_TABLE3[name], unit) for name, value, unit in ours]
