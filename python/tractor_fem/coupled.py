"""The coupled physical equations without modal decoupling, and the decoupling error.

:func:`solve_coupled` discretises ``M x'' + B x' + K x = f(t)`` by the same Galerkin time
elements (degree 1, 2 or 3, uniform or explicit ``nodes``) as the modal equations: each scalar
coefficient of the element matrix becomes a ``d x d`` block, the bubbles of degree 2 and 3 are
condensed statically, and the block-tridiagonal system is solved in the Rust core
(``rust/src/coupled/``): marching for initial value problems, segmented marching (multiple
shooting) for two-point problems by default, block Thomas or faer's sparse LU on request. Its
nodal error is ``O((omega h)^(2p))`` like the scalar core's, with no decoupling error at all.

The decoupling error (:func:`tractor_fem.compare_decoupling`) is measured in
:mod:`tractor_fem.decoupling`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Unpack

import numpy as np
import numpy.typing as npt

from . import _core, diagnostics
from ._validation import all_finite, check_finite_result, check_memory
from .errors import IllConditionedWarning, warn_at_caller
from .galerkin import (
    GaussPointLoad,
    evaluate_load,
    gauss_input_planes,
    gauss_times,
    input_kinks,
    input_values,
    kink_free_gauss_values,
    nodal_input_rows,
    node_times,
)
from .galerkin import InputLoad as InputLoad
from .modal import check_rates
from .model import SuspensionModel
from .problem import SolverKnobs, SolverOptions, build_problem

__all__ = [
    "CoupledBatchSolution",
    "CoupledReport",
    "CoupledSolution",
    "solve_coupled",
    "solve_coupled_batch",
]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class CoupledReport:
    """Diagnostics of one coupled solve: the ``solver`` that ran (``"marching"``,
    ``"shooting"``, ``"block_thomas"`` or ``"sparse_lu"``), ``fell_back`` (block Thomas was
    asked for but unsafe), shooting ``segments``, ``min_pivot_ratio``, the standard-form
    ``scaled_residual`` (NaN for initial values or when not computed), the ``warnings`` and
    the shooting's ``condition_estimate`` (``||A|| ||A^-1||`` of its reduced system, NaN for
    the other solvers)."""

    solver: str
    fell_back: bool
    segments: int
    min_pivot_ratio: float
    scaled_residual: float
    warnings: tuple[str, ...] = ()
    condition_estimate: float = float("nan")

    @classmethod
    def from_core(cls, r: _core.CoupledReport, notes: Sequence[str] = ()) -> CoupledReport:
        ill = diagnostics.coupled_condition_message(r.condition_estimate)
        return cls(
            solver=r.solver,
            fell_back=r.fell_back,
            segments=r.segments,
            min_pivot_ratio=r.min_pivot_ratio,
            scaled_residual=r.scaled_residual,
            warnings=(*notes, *(() if ill is None else (ill,))),
            condition_estimate=r.condition_estimate,
        )


@dataclass(frozen=True)
class CoupledSolution:
    """Nodal response of the coupled model: ``x``, ``v``, ``a`` of shape ``(n_t, n_dof)`` (m,
    m/s, m/s^2; ``v``/``a`` are ``None`` for ``derivatives="none"``). ``solver`` is
    ``"marching"``, ``"shooting"``, ``"block_thomas"`` or ``"sparse_lu"``; ``fell_back`` says
    block Thomas was asked for but unsafe; ``scaled_residual`` is the standard-form residual
    ``||b - A x|| / (||A|| ||x|| eps)`` of a two-point problem (NaN for initial values);
    ``condition_estimate`` that of the shooting's reduced system (see :class:`CoupledReport`;
    above ``diagnostics.COUPLED_ILL_CONDITIONED`` it comes with an IllConditionedWarning).
    The node times ``t`` are formed on first access where the solve did not need them."""

    x: FloatArray
    v: FloatArray | None
    a: FloatArray | None
    problem: str
    solver: str
    fell_back: bool
    segments: int
    min_pivot_ratio: float
    scaled_residual: float
    warnings: tuple[str, ...] = ()
    order: int = 1
    condition_estimate: float = float("nan")
    t_span: tuple[float, float] = (0.0, 1.0)
    nodes: FloatArray | None = field(default=None, repr=False)
    _t: FloatArray | None = field(default=None, repr=False, compare=False)

    @property
    def t(self) -> FloatArray:
        """Node times (s), shape ``(n_t,)``."""
        if self._t is None:
            object.__setattr__(self, "_t", node_times(*self.t_span, self.x.shape[0] - 1, self.nodes))
        assert self._t is not None
        return self._t


def _forward_differences(t: FloatArray, x: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``derivatives="forward"``: ``v_i = (x_(i+1) - x_i) / h_i``, ``a_i = (v_(i+1) - v_i) / h_i``,
    the last velocity the one before it, and the last two accelerations the last difference that
    reads two true velocities (``a_(n-1)`` would be 0: ``v_n`` is a copy), as the modal path
    does. In place: no temporaries of the size of ``x``."""
    dt = np.diff(t)[:, None]
    v = np.empty_like(x)
    np.subtract(x[1:], x[:-1], out=v[:-1])
    np.divide(v[:-1], dt, out=v[:-1])
    v[-1] = v[-2]
    a = np.empty_like(x)
    np.subtract(v[1:], v[:-1], out=a[:-1])
    np.divide(a[:-1], dt, out=a[:-1])
    if x.shape[0] > 2:
        a[-2] = a[-3]
    a[-1] = a[-2]
    return v, a


def _matrices(model: SuspensionModel) -> tuple[FloatArray, FloatArray, FloatArray]:
    return tuple(np.ascontiguousarray(a, dtype=np.float64) for a in (model.mass, model.damping, model.stiffness))  # type: ignore[return-value]


def _nodal_force(value: Any, n: int, d: int) -> FloatArray | None:
    if value is None:
        return None
    out = np.asarray(value, dtype=np.float64)
    if out.shape != (n + 1, d):
        raise ValueError(f"load: nodal values of shape {(n + 1, d)} expected, got {out.shape}")
    if not all_finite(out):
        raise ValueError("load: the nodal values are not all finite")
    return np.ascontiguousarray(out).reshape(-1)


def _input_load(
    load: InputLoad, n: int, order: int, d: int
) -> tuple[FloatArray | list[FloatArray], FloatArray | list[FloatArray] | None, FloatArray]:
    """The flat inputs (or one flat array per input), nodal force (or one array of inputs at
    the nodes per input) and flat ``(d, w)`` map of an :class:`InputLoad`."""
    w = input_values("load: InputLoad.weights", load.weights)
    if w.ndim != 2 or w.shape[0] != d or w.shape[1] == 0:
        raise ValueError(f"load: InputLoad.weights must have shape ({d}, n_inputs), got {w.shape}")
    if not all_finite(w):
        raise ValueError("load: InputLoad.weights must be finite")
    force = _nodal_force(load.nodal, n, d) if load.nodal_inputs is None else nodal_input_rows(load, n, w.shape[1])
    if isinstance(load.gauss, (list, tuple)):
        return gauss_input_planes(load, n, order, w.shape[1]), force, np.ascontiguousarray(w).reshape(-1)
    g = input_values("load: InputLoad.gauss", load.gauss)
    if g.shape != (n, order + 1, w.shape[1]):
        raise ValueError(f"load: InputLoad.gauss of shape {(n, order + 1, w.shape[1])} expected (order={order}), got {g.shape}")
    if not all_finite(g):
        e, k, j = (int(i) for i in np.argwhere(~np.isfinite(g))[0])
        raise ValueError(f"load: input {j} at Gauss point {k} of element {e} is not finite")
    return np.ascontiguousarray(g).reshape(-1), force, np.ascontiguousarray(w).reshape(-1)


def _coupled_load(
    load: Any, n: int, times: Callable[[], FloatArray], order: int, d: int
) -> tuple[FloatArray | list[FloatArray] | None, FloatArray | list[FloatArray] | None, str, FloatArray | None]:
    """The flat load handed to the core (or one flat array per input), the nodal force for the
    accelerations (or one array of inputs at the nodes per input), the load kind
    ("nodal" or "gauss") and the flat load map (None, or that of an :class:`InputLoad`) of
    ``load`` (None, ``(n + 1, d)`` nodal values, a callable, a
    :class:`~tractor_fem.galerkin.GaussPointLoad` of shape ``(n, order + 1, d)`` or an
    :class:`InputLoad`) on ``n`` elements whose node times ``times()`` gives (formed only for
    a callable, or for an error message)."""
    if load is None:
        return None, None, "nodal", None
    if isinstance(load, InputLoad):
        values, force, weights = _input_load(load, n, order, d)
        return values, force, "gauss", weights
    if isinstance(load, GaussPointLoad):
        q = order + 1
        g = np.asarray(load.gauss, dtype=np.float64)
        if g.shape != (n, q, d):
            raise ValueError(f"load: Gauss-point values of shape {(n, q, d)} expected (order={order}), got {g.shape}")
        if not all_finite(g):
            e, k, j = (int(i) for i in np.argwhere(~np.isfinite(g))[0])
            raise ValueError(f"load: Gauss-point value {k} of element {e}, coordinate {j} is not finite")
        return np.ascontiguousarray(g).reshape(-1), _nodal_force(load.nodal, n, d), "gauss", None
    if callable(load):
        t = times()
        tg = gauss_times(t, order).reshape(-1)
        kinks = input_kinks("load", load, t)  # first: its call may refill what the others return
        # copies as they are returned: a callable may refill one buffer on every call
        gauss = np.array(evaluate_load("load", load, tg, (tg.size, d)))
        nodal = np.array(evaluate_load("load", load, t, (t.size, d)))
        if kinks.size:
            kink_free_gauss_values("load", load, t, kinks, order, gauss, check_finite=True)
        return np.ascontiguousarray(gauss).reshape(-1), np.ascontiguousarray(nodal).reshape(-1), "gauss", None
    if isinstance(load, (str, bytes)):
        raise TypeError(f"load: expected an array of shape ({n + 1}, {d}) or a callable, got {type(load).__name__}")
    arr = np.asarray(load)
    if arr.dtype == bool or not np.issubdtype(arr.dtype, np.number) or np.iscomplexobj(arr):
        raise TypeError(f"load: expected real numbers or a callable f(t) -> (len(t), {d}), got dtype {arr.dtype}")
    if arr.shape != (n + 1, d):
        raise ValueError(f"load: expected shape ({n + 1}, {d}) (nodes x coordinates), got {arr.shape}")
    out = np.ascontiguousarray(arr, dtype=np.float64)
    if not all_finite(out):
        i, j = np.argwhere(~np.isfinite(out))[0]
        ti = float(times()[i])
        raise ValueError(f"load: value at t = {ti:.6g} s, coordinate {j} is not finite ({out[i, j]})")
    return out.reshape(-1), None, "nodal", None


def _check_model(model: object) -> SuspensionModel:
    if not isinstance(model, SuspensionModel):
        raise TypeError(f"model: expected a SuspensionModel, got {type(model).__name__}")
    check_rates(model)
    return model


def solve_coupled(
    model: SuspensionModel,
    *,
    t_span: Sequence[float] | None = None,
    n_elements: int | None = None,
    boundary: Sequence[Any] | None = None,
    initial: Sequence[Any] | None = None,
    load: Any = None,
    order: int = 1,
    nodes: Any = None,
    options: SolverOptions | None = None,
    **overrides: Unpack[SolverKnobs],
) -> CoupledSolution:
    """Solve ``M x'' + B x' + K x = f(t)`` on Galerkin time elements of degree ``order``.

    Parameters
    ----------
    model : SuspensionModel
    t_span : (t1, t2) s
    n_elements : int
    boundary : (x_a, x_b), optional
        Displacements (m) at t1 and t2. Or
    initial : (x0, v0), optional
        Displacements (m) and velocities (m/s) at t1.
    load : array of shape (n_nodes, n_dof), callable, GaussPointLoad or InputLoad, optional
        Forces on the coordinates (N): nodal values (piecewise linear in time), or
        ``f(t) -> (len(t), n_dof)``, evaluated at the ``order + 1`` Gauss-Legendre points of
        every element (:func:`tractor_fem.galerkin.gauss_times`) and at the nodes (for the
        accelerations; a callable with ``kinks(t1, t2)`` is integrated exactly over the elements
        that hold one, :func:`tractor_fem.galerkin.kink_free_gauss_values`), or those values given directly as a
        :class:`~tractor_fem.galerkin.GaussPointLoad` (``gauss`` of shape
        ``(n_elements, order + 1, n_dof)``, ``nodal`` ``(n_nodes, n_dof)``, needed for the
        accelerations), or as an :class:`InputLoad` (inputs through a fixed matrix, e.g. a
        ground input: the load at the Gauss points is formed in the core's march). Zero by
        default (free vibration).
    order : {1, 2, 3}
        Degree of the time elements; the nodal error is O(h^2), O(h^4), O(h^6).
    nodes : array_like, optional
        Strictly increasing node times (s) of a non-uniform mesh (instead of t_span, n_elements).
    options : SolverOptions, optional
        The solver knobs, also accepted as keywords. ``method`` {"auto", "shooting",
        "block_thomas", "sparse_lu"}: two-point solver; "auto" is segmented marching (accurate
        at any ``n``). The two standard-form solvers round ``D = 2M/h - 2Kh/3`` and carry a
        relative floor of about ``eps / (omega h)^2``: for moderate ``n`` and cross-checks.
        ``derivatives`` {"auto", "central", "flux", "forward", "none"}: velocity by
        second-order differences (exact ``v0`` for initial values, "central") or from the
        element equations ("flux", superconvergent for order 2 and 3); "auto" is "central" for
        order 1, else "flux"; acceleration ``M^-1 (f - B v - K x)``; or the paper's forward
        differences. ``check_residual``: compute
        ``scaled_residual``.
    """
    model = _check_model(model)
    d = model.n_dof
    p = build_problem(
        "coupled", t_span=t_span, n_elements=n_elements, nodes=nodes, boundary=boundary, initial=initial,
        options=options, overrides=overrides, dof=d, order=order,
    )  # fmt: skip
    n = p.n_elements
    # Refused before anything of size n is allocated: x, v, a and the recovery's copy, and
    # the load at the nodes and the Gauss points.
    load_floats = 0 if load is None else (n + 1) * d + (n * (p.order + 1) * d if callable(load) else 0)
    if isinstance(load, (GaussPointLoad, InputLoad)):
        load_floats = 0  # given: the core reads it in place
    check_memory("the coupled solve", (n + 1) * d * (4 if p.derivatives != "none" else 1) + load_floats)
    # The node times, formed where the solve itself needs them (a load callable, forward
    # differences); else on first access of the solution's ``t``.
    formed: list[FloatArray] = []

    def times() -> FloatArray:
        if not formed:
            formed.append(node_times(p.t1, p.t2, n, p.nodes))
        return formed[0]

    load_values, force, load_kind, load_map = _coupled_load(load, n, times, p.order, d)
    rates = p.derivatives if p.derivatives in ("central", "flux") else "none"
    if isinstance(force, list) and rates == "none":
        # the core forms no accelerations here, so it never reads (or names) these
        for j, u in enumerate(force):
            if not all_finite(u):
                raise ValueError(f"load: input {j} at node {int(np.flatnonzero(~np.isfinite(u))[0])} is not finite")
    if load_kind == "gauss" and force is None and p.derivatives != "none":
        raise ValueError(
            "load: the accelerations need the load at the nodes (GaussPointLoad.nodal, InputLoad.nodal or "
            "InputLoad.nodal_inputs), or derivatives='none'"
        )
    p.report_notes()
    diagnostics.check_coupled(
        model.mass,
        model.damping,
        model.stiffness,
        p.t1,
        p.t2,
        n,
        p.kind,
        order=p.order,
        warn=p.warn,
        lengths=p.lengths,
    )  # continuous problem, phase drift
    mass, damping, stiffness = _matrices(model)
    assert isinstance(p.conditions, _core.ArrayConditions) and isinstance(p.core_options, _core.CoupledOptions)
    flat, rep, v_flat, a_flat = _core.solve_coupled(
        mass=mass,
        damping=damping,
        stiffness=stiffness,
        mesh=p.mesh,
        conditions=p.conditions,
        options=p.core_options,
        order=p.order,
        load=None if isinstance(load_values, list) else load_values,
        load_inputs=load_values if isinstance(load_values, list) else None,
        load_kind=load_kind,
        rates=rates,
        force=None if isinstance(force, list) else force,
        force_inputs=force if isinstance(force, list) else None,
        load_map=load_map,
    )
    x = flat.reshape(n + 1, d)
    v: FloatArray | None = None
    a: FloatArray | None = None
    if v_flat is not None and a_flat is not None:
        v, a = v_flat.reshape(n + 1, d), a_flat.reshape(n + 1, d)
    elif p.derivatives == "forward":
        with np.errstate(over="ignore", invalid="ignore"):
            v, a = _forward_differences(times(), x)
        check_finite_result("the coupled solve", v=v, a=a)  # the core checks its own rates
    ill = diagnostics.coupled_condition_message(rep.condition_estimate)
    if ill is None and p.kind == "boundary":
        far = diagnostics.coupled_far_sensitivity(model.mass, model.damping, model.stiffness, p.t2 - p.t1, x)
        refused = diagnostics.far_refusal(far, "coupled ")
        if refused is not None:
            raise refused
        ill = diagnostics.far_message(far)
    if ill is not None:
        p.notes.append(ill)
        if p.warn:
            warn_at_caller(ill, IllConditionedWarning)
    return CoupledSolution(
        _t=formed[0] if formed else None,
        t_span=(p.t1, p.t2),
        nodes=p.nodes,
        x=x,
        v=v,
        a=a,
        problem=p.kind,
        solver=rep.solver,
        fell_back=rep.fell_back,
        segments=rep.segments,
        min_pivot_ratio=rep.min_pivot_ratio,
        scaled_residual=rep.scaled_residual,
        warnings=tuple(p.notes),
        order=p.order,
        condition_estimate=rep.condition_estimate,
    )


@dataclass(frozen=True)
class CoupledBatchSolution:
    """Many condition sets for one coupled model: ``x`` of shape ``(count, n_t, n_dof)`` (m).
    ``errors[i]`` is ``None`` where set ``i`` was solved (else the exception; its block is NaN),
    ``reports[i]`` its :class:`CoupledReport` (``None`` where ``errors[i]`` is set);
    ``warnings`` the messages of the whole call."""

    t: FloatArray
    x: FloatArray
    problem: str
    reports: tuple[CoupledReport | None, ...]
    errors: tuple[BaseException | None, ...]
    warnings: tuple[str, ...] = ()


def solve_coupled_batch(
    model: SuspensionModel,
    *,
    t_span: Sequence[float],
    n_elements: int,
    boundary: Sequence[Any] | None = None,
    initial: Sequence[Any] | None = None,
    options: SolverOptions | None = None,
    **overrides: Unpack[SolverKnobs],
) -> CoupledBatchSolution:
    """:func:`solve_coupled` for many condition sets of one model at once (Rust, in parallel,
    GIL released): ``boundary=(X_a, X_b)`` or ``initial=(X0, V0)`` with arrays of shape
    ``(count, n_dof)``. Displacements only (no velocities: ``derivatives`` is not used). A set
    that fails does not stop the others."""
    model = _check_model(model)
    d = model.n_dof
    p = build_problem(
        "coupled_batch", t_span=t_span, n_elements=n_elements, boundary=boundary, initial=initial, options=options,
        overrides=overrides, dof=d,
    )  # fmt: skip
    n = p.n_elements
    count = int(p.first.shape[0])
    check_memory("the coupled batch", count * (n + 1) * d)
    p.report_notes()
    diagnostics.check_coupled(
        model.mass, model.damping, model.stiffness, p.t1, p.t2, n, p.kind
    )  # continuous problem, phase drift
    mass, damping, stiffness = _matrices(model)
    assert isinstance(p.conditions, _core.ArrayConditions) and isinstance(p.core_options, _core.CoupledOptions)
    x, results = _core.solve_coupled_batch(
        mass=mass,
        damping=damping,
        stiffness=stiffness,
        mesh=p.mesh,
        conditions=p.conditions,
        options=p.core_options,
    )
    reports = tuple(None if isinstance(r, BaseException) else CoupledReport.from_core(r) for r in results)
    errors = tuple(r if isinstance(r, BaseException) else None for r in results)
    worst = max((r.condition_estimate for r in reports if r is not None and r.condition_estimate > 0), default=float("nan"))
    ill = diagnostics.coupled_condition_message(worst)
    if ill is not None:
        p.notes.append(f"worst of {count} sets: {ill}")
        if p.warn:
            warn_at_caller(p.notes[-1], IllConditionedWarning)
    t = node_times(p.t1, p.t2, n)
    return CoupledBatchSolution(
        t=t,
        x=x.reshape(count, n + 1, d),
        problem=p.kind,
        reports=reports,
        errors=errors,
        warnings=tuple(p.notes),
    )
