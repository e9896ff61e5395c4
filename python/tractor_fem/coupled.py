"""The coupled physical equations without modal decoupling, and the decoupling error.

:func:`solve_coupled` discretises ``M x'' + B x' + K x = 0`` by the same linear Galerkin time
elements as the modal equations: each scalar coefficient of the element matrix becomes a
``d x d`` block, and the block-tridiagonal system is solved in the Rust core
(``rust/src/coupled.rs``): marching for initial value problems, segmented marching (multiple
shooting) for two-point problems by default, block Thomas or faer's sparse LU on request. Its
nodal error is ``O((omega h)^2)`` like the scalar core's, with no decoupling error at all.

The decoupling error (:func:`tractor_fem.compare_decoupling`) is measured in
:mod:`tractor_fem.decoupling`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from . import _core
from ._validation import as_coordinates, as_count, as_span, check_finite_result, check_memory, one_of
from .galerkin import node_times
from .model import SuspensionModel

__all__ = [
    "CoupledBatchSolution",
    "CoupledSolution",
    "solve_coupled",
    "solve_coupled_batch",
]

_METHODS = ("auto", "shooting", "block_thomas", "sparse_lu")
_DERIVATIVES = ("central", "forward", "none")


@dataclass(frozen=True)
class CoupledSolution:
    """Nodal response of the coupled model: ``x``, ``v``, ``a`` of shape ``(n_t, n_dof)`` (m,
    m/s, m/s^2; ``v``/``a`` are ``None`` for ``derivatives="none"``). ``solver`` is
    ``"marching"``, ``"shooting"``, ``"block_thomas"`` or ``"sparse_lu"``; ``fell_back`` says
    block Thomas was asked for but unsafe; ``scaled_residual`` is the standard-form residual
    ``||b - A x|| / (||A|| ||x|| eps)`` of a two-point problem (NaN for initial values)."""

    t: np.ndarray
    x: np.ndarray
    v: np.ndarray | None
    a: np.ndarray | None
    problem: str
    solver: str
    fell_back: bool
    segments: int
    min_pivot_ratio: float
    scaled_residual: float


def _pair(name: str, value: Any, n: int) -> tuple[np.ndarray, np.ndarray]:
    try:
        first, second = value
    except (TypeError, ValueError):
        raise TypeError(f"{name}: expected a pair of vectors") from None
    return as_coordinates(f"{name}[0]", first, n), as_coordinates(f"{name}[1]", second, n)


def _derivatives(model: SuspensionModel, t: np.ndarray, x: np.ndarray, kind: str, rate: np.ndarray | None):
    if kind == "none":
        return None, None
    if kind == "forward":
        v = np.empty_like(x)
        v[:-1] = np.diff(x, axis=0) / np.diff(t)[:, None]
        v[-1] = v[-2]
        a = np.empty_like(x)
        a[:-1] = np.diff(v, axis=0) / np.diff(t)[:, None]
        a[-1] = a[-2]
        return v, a
    edge = 2 if t.size >= 3 else 1
    v = np.gradient(x, t, axis=0, edge_order=edge)
    if rate is not None:
        v[0] = rate
    # Acceleration from the equation itself: a = -M^-1 (B v + K x).
    a = -np.linalg.solve(model.mass, (v @ model.damping + x @ model.stiffness).T).T
    return v, a


def solve_coupled(
    model: SuspensionModel,
    t_span: Sequence[float],
    n_elements: int,
    *,
    boundary: Sequence[Any] | None = None,
    initial: Sequence[Any] | None = None,
    method: str = "auto",
    derivatives: str = "central",
    residual: bool = True,
) -> CoupledSolution:
    """Solve ``M x'' + B x' + K x = 0`` on ``n_elements`` equal linear time elements.

    Parameters
    ----------
    model : SuspensionModel
    t_span : (t1, t2) s
    n_elements : int
    boundary : (x_a, x_b), optional
        Displacements (m) at t1 and t2. Or
    initial : (x0, v0), optional
        Displacements (m) and velocities (m/s) at t1.
    method : {"auto", "shooting", "block_thomas", "sparse_lu"}
        Two-point solver; "auto" is segmented marching (accurate at any ``n``). The two
        standard-form solvers round ``D = 2M/h - 2Kh/3`` and carry a relative floor of about
        ``eps / (omega h)^2``: for moderate ``n`` and cross-checks.
    derivatives : {"central", "forward", "none"}
        Velocity by second-order differences (exact ``v0`` for initial values), acceleration
        from the equation; or the paper's forward differences.
    """
    if not isinstance(model, SuspensionModel):
        raise TypeError(f"model: expected a SuspensionModel, got {type(model).__name__}")
    method = one_of("method", method, _METHODS)
    derivatives = one_of("derivatives", derivatives, _DERIVATIVES)
    t1, t2 = as_span("t_span", t_span)
    n = as_count("n_elements", n_elements)
    if (boundary is None) == (initial is None):
        raise ValueError("exactly one of boundary=(x_a, x_b) and initial=(x0, v0) must be given")
    kind, pair = ("boundary", boundary) if boundary is not None else ("initial", initial)
    d = model.n_dof
    first, second = _pair(kind, pair, d)
    check_memory("the coupled solve", (n + 1) * d * (4 if derivatives != "none" else 1))
    flat = lambda a: np.ascontiguousarray(a, dtype=np.float64).ravel()  # noqa: E731
    x, rep = _core.solve_coupled(
        flat(model.mass),
        flat(model.damping),
        flat(model.stiffness),
        d,
        t1,
        t2,
        n,
        kind,
        first,
        second,
        method,
        bool(residual),
    )
    x = x.reshape(n + 1, d)
    t = node_times(t1, t2, n)
    with np.errstate(over="ignore", invalid="ignore"):
        v, a = _derivatives(model, t, x, derivatives, second if kind == "initial" else None)
    check_finite_result("the coupled solve", v=v, a=a)
    return CoupledSolution(
        t=t,
        x=x,
        v=v,
        a=a,
        problem=kind,
        solver=str(rep["solver"]),
        fell_back=bool(rep["fell_back"]),
        segments=int(rep["segments"]),
        min_pivot_ratio=float(rep["min_pivot_ratio"]),
        scaled_residual=float(rep["scaled_residual"]),
    )


@dataclass(frozen=True)
class CoupledBatchSolution:
    """Many condition sets for one coupled model: ``x`` of shape ``(count, n_t, n_dof)`` (m).
    ``errors[i]`` is ``None`` where set ``i`` was solved (else the exception; its block is NaN),
    ``reports[i]`` its diagnostics."""

    t: np.ndarray
    x: np.ndarray
    problem: str
    reports: tuple[dict[str, Any] | None, ...]
    errors: tuple[BaseException | None, ...]


def solve_coupled_batch(
    model: SuspensionModel,
    t_span: Sequence[float],
    n_elements: int,
    *,
    boundary: Sequence[Any] | None = None,
    initial: Sequence[Any] | None = None,
    method: str = "auto",
    residual: bool = True,
    threads: int | None = None,
) -> CoupledBatchSolution:
    """:func:`solve_coupled` for many condition sets of one model at once (Rust, in parallel,
    GIL released): ``boundary=(X_a, X_b)`` or ``initial=(X0, V0)`` with arrays of shape
    ``(count, n_dof)``. Displacements only (no velocities). A set that fails does not stop the
    others."""
    if not isinstance(model, SuspensionModel):
        raise TypeError(f"model: expected a SuspensionModel, got {type(model).__name__}")
    method = one_of("method", method, _METHODS)
    t1, t2 = as_span("t_span", t_span)
    n = as_count("n_elements", n_elements)
    if threads is not None:
        threads = as_count("threads", threads)
    if (boundary is None) == (initial is None):
        raise ValueError("exactly one of boundary=(X_a, X_b) and initial=(X0, V0) must be given")
    kind, pair = ("boundary", boundary) if boundary is not None else ("initial", initial)
    d = model.n_dof
    try:
        first, second = pair
    except (TypeError, ValueError):
        raise TypeError(f"{kind}: expected a pair of arrays of shape (count, {d})") from None
    rows = []
    for name, value in ((f"{kind}[0]", first), (f"{kind}[1]", second)):
        arr = np.asarray(value)
        if arr.ndim != 2 or arr.shape[1] != d:
            raise ValueError(f"{name}: expected shape (count, {d}), got {arr.shape}")
        rows.append(np.concatenate([as_coordinates(f"{name}[{i}]", r, d) for i, r in enumerate(arr)]) if len(arr) else np.zeros(0))
    count = rows[0].size // d
    if rows[1].size != rows[0].size:
        raise ValueError(f"{kind}: both arrays need the same number of rows, got {count} and {rows[1].size // d}")
    check_memory("the coupled batch", count * (n + 1) * d)
    flat = lambda a: np.ascontiguousarray(a, dtype=np.float64).ravel()  # noqa: E731
    x, results = _core.solve_coupled_batch(
        flat(model.mass), flat(model.damping), flat(model.stiffness), d, t1, t2, n, kind,
        rows[0], rows[1], method, bool(residual), threads,
    )
    reports = tuple(None if isinstance(r, BaseException) else r for r in results)
    errors = tuple(r if isinstance(r, BaseException) else None for r in results)
    t = node_times(t1, t2, n)
    return CoupledBatchSolution(t=t, x=x.reshape(count, n + 1, d), problem=kind, reports=reports, errors=errors)
