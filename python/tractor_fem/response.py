"""Step 4 of the pipeline: the physical response (paper sections 2.6-2.7 and 6).

The physical conditions are projected onto the modes (``eta = Phi^T M x``), every decoupled
modal equation ``eta_i'' + B_i eta_i' + w_i^2 eta_i = 0`` is solved on the same time elements in
one batch call to the Rust core, and the modes are superposed back (``x = Phi eta``, likewise
velocity and acceleration).

The decoupling drops the off-diagonal part of the generalized damping ``B_n``; the result keeps
the modal analysis, whose ``coupling_ratio`` says how much was dropped.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ._validation import as_coordinates, check_finite_result, one_of
from .galerkin import BatchSolution, solve_modal_batch
from .modal import ModalAnalysis, modal_analysis
from .model import SuspensionModel

__all__ = ["FreeResponse", "free_response", "response_from_batch"]


@dataclass(frozen=True)
class FreeResponse:
    """Response of every coordinate at the nodes ``t`` (s).

    ``x`` (m), ``v`` (m/s), ``a`` (m/s^2) have shape ``(n_t, n_dof)``; ``eta``, ``eta_dot``,
    ``eta_ddot`` the modal coordinates, shape ``(n_t, n_modes)``. ``solvers[i]`` names the
    algorithm the core used for mode ``i``; ``modal_damping`` the B_i actually used (zero when
    ``damped=False``).
    """

    t: np.ndarray
    x: np.ndarray
    v: np.ndarray | None
    a: np.ndarray | None
    eta: np.ndarray
    eta_dot: np.ndarray | None
    eta_ddot: np.ndarray | None
    modal: ModalAnalysis
    modal_damping: np.ndarray
    decoupling: str
    damped: bool
    problem: str
    solvers: tuple[str, ...]
    scaled_residuals: tuple[float, ...]
    condition_estimates: tuple[float, ...]


_vector = as_coordinates


def free_response(
    model: SuspensionModel,
    t_span: Sequence[float] | None = None,
    n_elements: int | None = None,
    *,
    boundary: Sequence[Any] | None = None,
    initial: Sequence[Any] | None = None,
    decoupling: str = "rayleigh",
    damped: bool = True,
    nodes: Any = None,
    derivatives: str = "auto",
    threads: int | None = None,
    order: int = 1,
) -> FreeResponse:
    """Free vibration of ``model`` by modal decoupling and Galerkin time elements.

    Parameters
    ----------
    model : SuspensionModel
    t_span : (t1, t2)
        Time window (s).
    n_elements : int
        Equal linear time elements (or give ``nodes``).
    boundary : (x_a, x_b), optional
        Displacements (m) of every coordinate at t1 and at t2: the paper's two-point problem.
    initial : (x0, v0), optional
        Displacements (m) and velocities (m/s) at t1. Exactly one of the two.
    decoupling : {"rayleigh", "diagonal", "coupled"}
        The paper's Rayleigh quotient, or the diagonal of ``B_n``; ``"coupled"`` solves the
        physical equations without decoupling (:func:`tractor_fem.solve_coupled`, uniform mesh
        only): ``eta`` is then the projection ``Phi^T M x`` of the exact coupled response,
        ``modal`` the Rayleigh analysis, ``modal_damping`` NaN and ``solvers`` the one coupled
        solver.
    damped : bool
        ``False`` drops the damping (the paper's undamped case, Fig. 2-3).
    derivatives : {"central", "forward", "none"}
        As in :func:`tractor_fem.solve_modal`.
    threads : int, optional
        Threads for the batch solve (all cores by default).
    order : {1, 2, 3}
        Degree of the time elements (see :func:`tractor_fem.solve_modal`); modal decouplings only.
    """
    if not isinstance(model, SuspensionModel):
        raise TypeError(f"model: expected a SuspensionModel, got {type(model).__name__}")
    decoupling = one_of("decoupling", decoupling, ("rayleigh", "diagonal", "coupled"))
    if not isinstance(damped, (bool, np.bool_)):
        raise TypeError(f"damped: expected a bool, got {type(damped).__name__}")
    if (boundary is None) == (initial is None):
        raise ValueError("exactly one of boundary=(x_a, x_b) and initial=(x0, v0) must be given")
    if decoupling == "coupled":
        if order != 1:
            raise ValueError("order: decoupling='coupled' has linear elements only (order=1)")
        kind = "central" if derivatives == "auto" else derivatives
        return _coupled_response(model, t_span, n_elements, boundary, initial, damped, nodes, kind)
    modal = modal_analysis(model, decoupling=decoupling)
    n = model.n_dof
    name, pair = ("boundary", boundary) if boundary is not None else ("initial", initial)
    try:
        first, second = pair
    except (TypeError, ValueError):
        raise TypeError(f"{name}: expected a pair of vectors") from None
    first = _vector(f"{name}[0]", first, n)
    second = _vector(f"{name}[1]", second, n)
    with np.errstate(over="ignore", invalid="ignore"):
        eta_a = modal.to_modal(first)
        eta_b = modal.to_modal(second)
    check_finite_result(f"the modal projection Phi^T M x of {name}", **{f"{name}[0]": eta_a, f"{name}[1]": eta_b})
    damping = modal.modal_damping if damped else np.zeros(modal.n_modes)
    batch = solve_modal_batch(
        omega2=modal.omega2,
        damping=damping,
        t_span=t_span,
        n_elements=n_elements,
        nodes=nodes,
        derivatives=derivatives,
        threads=threads,
        order=order,
        **{name: (eta_a, eta_b)},
    )
    batch.raise_first_error()
    return response_from_batch(
        modal, batch, slice(None), modal_damping=damping, decoupling=decoupling, damped=damped
    )


def response_from_batch(
    modal: ModalAnalysis,
    batch: BatchSolution,
    rows: slice,
    *,
    modal_damping: Any,
    decoupling: str,
    damped: bool,
) -> FreeResponse:
    """Superpose the rows ``rows`` of a batch solve (the modes of one model, in order) into the
    :class:`FreeResponse` of that model; as :func:`free_response` does after its own batch call.

    Used by :func:`tractor_fem.sweep.sweep`, which solves the modes of many models in one batch.
    The caller checks ``batch.errors[rows]`` first.
    """
    eta = batch.eta[rows].T
    eta_dot = None if batch.eta_dot is None else batch.eta_dot[rows].T
    eta_ddot = None if batch.eta_ddot is None else batch.eta_ddot[rows].T
    reports = batch.reports[rows]
    with np.errstate(over="ignore", invalid="ignore"):
        x = modal.to_physical(eta)
        v = None if eta_dot is None else modal.to_physical(eta_dot)
        a = None if eta_ddot is None else modal.to_physical(eta_ddot)
    check_finite_result("the physical response Phi eta", x=x, v=v, a=a)
    return FreeResponse(
        t=batch.t,
        x=x,
        v=v,
        a=a,
        eta=eta,
        eta_dot=eta_dot,
        eta_ddot=eta_ddot,
        modal=modal,
        modal_damping=np.asarray(modal_damping, dtype=float),
        decoupling=decoupling,
        damped=bool(damped),
        problem=batch.problem,
        solvers=tuple("" if r is None else r.solver for r in reports),
        scaled_residuals=tuple(np.nan if r is None else r.scaled_residual for r in reports),
        condition_estimates=tuple(np.nan if r is None else r.condition_estimate for r in reports),
    )


def _coupled_response(model, t_span, n_elements, boundary, initial, damped, nodes, derivatives) -> FreeResponse:
    from .coupled import solve_coupled

    if nodes is not None:
        raise ValueError("nodes: decoupling='coupled' supports uniform meshes only (give t_span and n_elements)")
    physical = model if damped else model.undamped()
    sol = solve_coupled(physical, t_span=t_span, n_elements=n_elements, boundary=boundary, initial=initial, derivatives=derivatives)
    modal = modal_analysis(model, decoupling="rayleigh")
    return FreeResponse(
        t=sol.t,
        x=sol.x,
        v=sol.v,
        a=sol.a,
        eta=modal.to_modal(sol.x),
        eta_dot=None if sol.v is None else modal.to_modal(sol.v),
        eta_ddot=None if sol.a is None else modal.to_modal(sol.a),
        modal=modal,
        modal_damping=np.full(modal.n_modes, np.nan),
        decoupling="coupled",
        damped=bool(damped),
        problem=sol.problem,
        solvers=(sol.solver,),
        scaled_residuals=(sol.scaled_residual,),
        condition_estimates=(float("nan"),),
    )
