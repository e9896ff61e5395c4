"""Step 4 of the pipeline: the physical response (paper sections 2.6-2.7 and 6), free or forced.

The physical conditions are projected onto the modes (``eta = Phi^T M x``), every decoupled
modal equation ``eta_i'' + B_i eta_i' + w_i^2 eta_i = phi_hat_i^T F(t)`` is solved on the same
time elements in one batch call to the Rust core, and the modes are superposed back
(``x = Phi eta``, likewise velocity and acceleration).

The decoupling drops the off-diagonal part of the generalized damping ``B_n``; the result keeps
the modal analysis, whose ``coupling_ratio`` says how much was dropped, and ``decoupling_error``
says how far that can move the motion over the run's horizon
(:meth:`~tractor_fem.ModalAnalysis.decoupling_error`); above :data:`DECOUPLING_WARNING_LEVEL`
the call issues a :class:`~tractor_fem.DecouplingWarning`.

Forced response (:func:`forced_response`): ``M x'' + B x' + K x = F(t) + K R z(t) + B R z'(t)``
with physical forces ``F`` (``load=``) and ground displacements ``z`` under the contacts
(``ground=``) acting through the model's ground springs and dampers (or ``G_k z + G_b z'``
with the springs and dampers of each input given directly). ``R`` (``n_dof x
n_inputs``) is the influence matrix: column ``j`` is the displacement of every coordinate when
input ``j`` is moved by 1 m statically (``R = 1`` for one input under a chain model, for which
``K 1`` and ``B 1`` are exactly the ground-attachment stiffness and damping). Displacements are
absolute (from the static equilibrium on level ground), so a constant ground offset ``z`` has
the static equilibrium ``x = R z``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Unpack

import numpy as np
from numpy.typing import NDArray

from . import _core, coupled
from ._pieces import in_pieces
from ._validation import (
    all_finite,
    as_coordinates,
    as_count,
    as_index_pairs,
    as_real_array,
    check_finite_result,
    check_memory,
    one_condition,
    one_of,
)
from .diagnostics import FAR_SENSITIVITY, fastest_coupled_rate, fastest_rate, slowest_decay
from .errors import (
    DecouplingWarning,
    IllConditionedWarning,
    SingularSystemError,
    SolutionOverflowError,
    caller_stacklevel,
    warn_at_caller,
)
from .galerkin import (
    BatchSolution,
    FiniteGaussPointLoad,
    GaussPointLoad,
    InputLoad,
    evaluate_load,
    gauss_times,
    input_kinks,
    kink_free_gauss_values,
    node_times,
    require_finite_values,
    solve_modal_batch,
    three_point_derivative,
    unit_gauss_rule,
)
from .modal import ModalAnalysis, modal_analysis, superpose
from .model import SuspensionModel
from .problem import SolverKnobs, SolverOptions, resolve_mesh, resolve_options
from .road import GroundInput, Road

__all__ = [
    "DECOUPLING_WARNING_LEVEL",
    "FreeResponse",
    "Response",
    "decoupling_check",
    "decoupling_warning_head",
    "forced_response",
    "free_response",
    "response_from_batch",
]

#: A modal decoupling whose :meth:`~tractor_fem.ModalAnalysis.decoupling_error` over the run's
#: horizon exceeds this (1 % of the motion) issues a :class:`~tractor_fem.DecouplingWarning`.
DECOUPLING_WARNING_LEVEL = 0.01

_Array = NDArray[np.float64]
_EPS = float(np.finfo(float).eps)


@dataclass(frozen=True)
class Response:
    """Response of every coordinate at the nodes ``t`` (s).

    ``x`` (m), ``v`` (m/s), ``a`` (m/s^2) have shape ``(n_t, n_dof)``; ``eta``, ``eta_dot``,
    ``eta_ddot`` the modal coordinates, shape ``(n_t, n_modes)``: the modal solve's own on the
    modal decouplings; on ``decoupling="coupled"`` the projections ``Phi^T M x`` (likewise of
    ``v``, ``a``), formed when first read, so that a caller of the physical response alone does
    not pay for three more arrays. ``solvers[i]`` names the
    algorithm the core used for mode ``i``; ``modal_damping`` the B_i actually used (zero when
    ``damped=False``).

    Forced runs (:func:`forced_response`) also carry their inputs at the nodes: ``load`` (N,
    ``(n_t, n_dof)``), ``ground`` (m) and ``ground_velocity`` (m/s), ``(n_t, n_inputs)``, the
    ``influence`` matrix ``R`` (``(n_dof, n_inputs)``), and the deflections users check
    against travel limits: ``suspension_deflection[:, k] = x[:, i] - x[:, j]`` for the pairs
    ``suspension_pairs[k] = (i, j)``, and ``tyre_deflection[:, k] = x[:, c] - z_j`` for the
    contacts ``contacts[k] = (c, j)`` (coordinate ``c`` tied to the ground of input ``j``:
    an entry of ``K R`` or ``B R`` above rounding, :meth:`~tractor_fem.SuspensionModel.contacts`);
    a negative tyre deflection is a compression. All ``None`` for free vibration.

    ``decoupling_error``: how far the decoupling can move the motion over the horizon
    ``t[-1] - t[0]`` (:meth:`~tractor_fem.ModalAnalysis.decoupling_error`, 0.0 for
    ``"coupled"`` and for ``damped=False``); ``None`` where it was not measured (the cases of a
    sweep).
    """

    t: np.ndarray
    x: np.ndarray
    v: np.ndarray | None
    a: np.ndarray | None
    modal: ModalAnalysis
    modal_damping: np.ndarray
    decoupling: str
    damped: bool
    problem: str
    solvers: tuple[str, ...]
    scaled_residuals: tuple[float, ...]
    condition_estimates: tuple[float, ...]
    load: np.ndarray | None = None
    ground: np.ndarray | None = None
    ground_velocity: np.ndarray | None = None
    influence: np.ndarray | None = None
    suspension_deflection: np.ndarray | None = None
    suspension_pairs: tuple[tuple[int, int], ...] = ()
    tyre_deflection: np.ndarray | None = None
    contacts: tuple[tuple[int, int], ...] = ()
    decoupling_error: float | None = None
    # The modal coordinates as given, or None: then projected from x, v, a on first read.
    _eta: np.ndarray | None = dataclasses.field(default=None, repr=False, compare=False)
    _eta_dot: np.ndarray | None = dataclasses.field(default=None, repr=False, compare=False)
    _eta_ddot: np.ndarray | None = dataclasses.field(default=None, repr=False, compare=False)

    @property
    def eta(self) -> np.ndarray:
        """Modal displacements, shape ``(n_t, n_modes)``."""
        out = self._modal_coordinates("_eta", self.x)
        assert out is not None
        return out

    @property
    def eta_dot(self) -> np.ndarray | None:
        """Modal velocities, shape ``(n_t, n_modes)``; ``None`` where ``v`` is."""
        return self._modal_coordinates("_eta_dot", self.v)

    @property
    def eta_ddot(self) -> np.ndarray | None:
        """Modal accelerations, shape ``(n_t, n_modes)``; ``None`` where ``a`` is."""
        return self._modal_coordinates("_eta_ddot", self.a)

    def _modal_coordinates(self, name: str, physical: np.ndarray | None) -> np.ndarray | None:
        value: np.ndarray | None = getattr(self, name)
        if value is None and physical is not None:
            value = self.modal.to_modal(physical)
            object.__setattr__(self, name, value)
        return value

    def deflection(self, i: int, j: int) -> np.ndarray:
        """``x[:, i] - x[:, j]`` (m): the relative displacement of two coordinates."""
        return np.asarray(self.x[:, i] - self.x[:, j])


#: The name of the result before forced responses existed.
FreeResponse = Response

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
    order: int = 1,
    output_every: int = 1,
    options: SolverOptions | None = None,
    **overrides: Unpack[SolverKnobs],
) -> Response:
    """Free vibration of ``model`` by modal decoupling and Galerkin time elements:
    :func:`forced_response` without load or ground input.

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
        physical equations without decoupling (:func:`tractor_fem.solve_coupled`, every order
        and mesh): ``eta`` is then the projection ``Phi^T M x`` of the coupled response,
        ``modal`` the Rayleigh analysis, ``modal_damping`` NaN and ``solvers`` the one coupled
        solver.
    damped : bool
        ``False`` drops the damping (the paper's undamped case, Fig. 2-3).
    order : {1, 2, 3}
        Degree of the time elements (see :func:`tractor_fem.solve_modal`): nodal error
        O(h^2), O(h^4), O(h^6).
    output_every : int
        Return every ``output_every``-th node (``t[0]``, ``t[k]``, ``t[2k]``, ... and always
        the last): the elements set the accuracy, the outputs the size of the result. The
        modal decouplings superpose only those nodes; ``"coupled"`` keeps them from its solve.
    options : SolverOptions, optional
        The solver knobs, also accepted as keywords (they win), e.g. ``derivatives=`` (as in
        :func:`tractor_fem.solve_modal`; ``"flux"``: coupled only, and ``"auto"`` there is
        ``"central"`` for order 1, else ``"flux"``) and ``threads=`` (the batch solve of the
        modes; every core by default). The modal decouplings hand them to
        :func:`tractor_fem.solve_modal_batch`, ``"coupled"`` to :func:`tractor_fem.solve_coupled`,
        which check them (``backend="numpy"``, for one, is a single modal solve's only).
    """
    return forced_response(
        model,
        t_span,
        n_elements,
        boundary=boundary,
        initial=initial,
        decoupling=decoupling,
        damped=damped,
        nodes=nodes,
        order=order,
        output_every=output_every,
        options=options,
        **overrides,
    )


def output_nodes(output_every: Any, n_nodes: int) -> slice | NDArray[np.intp]:
    """The node selection of ``output_every``: nodes ``0, k, 2k, ...`` and the last one (a slice
    where that is all of them, else an index array)."""
    if isinstance(output_every, (bool, np.bool_)) or not isinstance(output_every, (int, np.integer)):
        raise TypeError(f"output_every: expected a positive int, got {type(output_every).__name__}")
    k = int(output_every)
    if k < 1:
        raise ValueError(f"output_every: must be >= 1, got {k}")
    k = min(k, max(n_nodes - 1, 1))  # a step past the last node keeps the first and the last
    if (n_nodes - 1) % k == 0:
        return slice(None, None, k)
    return np.append(np.arange(0, n_nodes, k), n_nodes - 1)


def _kept(arr: _Array, keep: slice | NDArray[np.intp]) -> _Array:
    """``arr`` itself where ``keep`` (:func:`output_nodes`) keeps every node, else a compact copy
    of the kept rows (a strided view would keep the whole array alive)."""
    return arr if isinstance(keep, slice) and keep.step == 1 else np.ascontiguousarray(arr[keep])


def forced_response(
    model: SuspensionModel,
    t_span: Sequence[float] | None = None,
    n_elements: int | None = None,
    *,
    initial: Sequence[Any] | None = None,
    boundary: Sequence[Any] | None = None,
    load: Any = None,
    ground: Any = None,
    decoupling: str = "rayleigh",
    order: int = 1,
    nodes: Any = None,
    damped: bool = True,
    suspension: Sequence[tuple[int, int]] | None = None,
    output_every: int = 1,
    options: SolverOptions | None = None,
    **overrides: Unpack[SolverKnobs],
) -> Response:
    """Response of ``model`` to forces and ground input, by modal decoupling and Galerkin time
    elements: ``M x'' + B x' + K x = F(t) + K R z(t) + B R z'(t)`` (module docs).

    Parameters
    ----------
    model, t_span, n_elements, boundary, initial, decoupling, damped, nodes, order, output_every, options
        As in :func:`free_response` (``damped=False`` drops ``B``, so also the ground damping
        term ``B R z'``, or ``G_b z'`` where the ground dampers are given). The conditions are physical (m, m/s), in the absolute
        coordinates: with a ground offset ``z`` the static equilibrium is ``x = R z``, so a run
        that starts at rest on a raised ground needs ``initial=(R z(t1), R z'(t1))``.
    load : array_like or callable, optional
        Forces on the coordinates (N): nodal values of shape ``(n_nodes, n_dof)`` (linear in
        time between the nodes: the consistent load vector of each element), or a callable
        ``f(t) -> (len(t), n_dof)``, evaluated at the ``order + 1`` Gauss points of every
        element (exact for loads of polynomial degree ``<= order + 1`` per element) and at the
        nodes (for the acceleration). A callable that also has ``kinks(t1, t2)`` (the times in
        ``(t1, t2)`` where the force jumps or bends, as :meth:`~tractor_fem.road.Road.kinks`
        gives a road's) is integrated exactly over the elements that hold one, as a ground
        input with kinks is (below).
    ground : GroundInput, array_like, callable or (influence_matrix, inputs), optional
        Ground displacement ``z(t)`` (m) under the contacts. One input acts on every coordinate
        with ``R = 1`` (the ground of a chain model). An input is a :class:`GroundInput`
        (``displacement(t)``, ``velocity(t)``: both evaluated at the Gauss points, exact
        velocity), an array of nodal values (``z`` linear between nodes, ``z'`` the exact
        derivative of that interpolant, constant in each element: the load is exact for the
        interpolant, whose error is O(h^2 max|z''|); at the nodes, for the acceleration and the
        reported ``ground_velocity``, ``z'`` is the second-order three-point derivative), or a
        callable ``z(t)``, sampled at the nodes and treated as nodal values (give a
        :class:`GroundInput` for an exact velocity). Several inputs: the tuple ``(R, inputs)``
        with ``R`` of shape ``(n_dof, n_inputs)`` and one input per column (e.g. front and
        rear axle, the rear delayed by wheelbase / speed): the load ``K R z + B R z'``. Or
        ``(G_k, G_b, inputs)``, the ground springs (N/m) and dampers (N s/m) of each input
        directly, both ``(n_dof, n_inputs)``: the load ``G_k z + G_b z'``, for contacts whose
        damping is not proportional to their stiffness (no one ``R`` gives both); the
        ``influence`` reported is then the static ``K^-1 G_k``.
    suspension : sequence of (i, j), optional
        Coordinate pairs of ``suspension_deflection`` (``x_i - x_j``); by default the model's
        :attr:`~tractor_fem.SuspensionModel.links`, every pair joined by a spring or a damper
        (``(0, 1), (1, 2), ...`` for a chain), as :func:`~tractor_fem.frequency_response` reads them.

    With ``decoupling="coupled"`` the same right-hand side (at the nodes and at the Gauss
    points) is the block load vector of the coupled solve (:func:`tractor_fem.solve_coupled`):
    no decoupling error, any ``order`` and ``nodes``.

    A ground input with kinks inside the mesh (a :class:`~tractor_fem.road.Road` over a bump,
    ramp, pothole or step: :meth:`~tractor_fem.road.Road.kinks`) is integrated exactly over
    each element that holds one, which keeps the elements' order of convergence at the nodes.
    Linear elements then recover their velocities from the element equations where
    ``derivatives="auto"``: the coupled solve's ``"flux"`` (where the elements resolve every
    root of the model), and on the modal path the flux of each mode the elements resolve at the
    nodes near the kinks (:meth:`_Forcing.flux_at_kinks`); three-point differences err by O(h)
    beside a kink (7 % of max |v| on four elements across a 10 ms bump).
    """
    if not isinstance(model, SuspensionModel):
        raise TypeError(f"model: expected a SuspensionModel, got {type(model).__name__}")
    decoupling = one_of("decoupling", decoupling, ("rayleigh", "diagonal", "coupled"))
    if not isinstance(damped, (bool, np.bool_)):
        raise TypeError(f"damped: expected a bool, got {type(damped).__name__}")
    name, pair = one_condition(boundary, initial)
    output_nodes(output_every, 2)  # checked before any work
    forced = load is not None or ground is not None
    physical = model if damped else model.undamped()
    if decoupling == "coupled":
        forcing = _forcing(physical, bool(damped), t_span, n_elements, nodes, order, load, ground, suspension) if forced else None
        return _coupled_response(
            model, physical, bool(damped), t_span, n_elements, boundary, initial, nodes, order, forcing, output_every,
            options, overrides,
        )  # fmt: skip
    modal = modal_analysis(model, decoupling=decoupling)
    n = model.n_dof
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
    forcing = _forcing(physical, bool(damped), t_span, n_elements, nodes, order, load, ground, suspension) if forced else None
    # the batch's warnings name its systems (0-based); here they are the model's modes 1..n
    opts = resolve_options(options, overrides)
    batch = solve_modal_batch(
        omega2=modal.omega2,
        damping=damping,
        t_span=t_span,
        n_elements=n_elements,
        nodes=nodes,
        order=order,
        load=None if forcing is None else forcing.modal_load(modal),
        boundary=(eta_a, eta_b) if name == "boundary" else None,
        initial=(eta_a, eta_b) if name == "initial" else None,
        options=dataclasses.replace(opts, warn=False),
    )
    if opts.warn:
        for rec in batch.records:
            warn_at_caller(rec.message if rec.system is None else f"mode {rec.system + 1}: {rec.message}", rec.category)
    if forcing is not None and any(isinstance(e, (ValueError, SolutionOverflowError)) for e in batch.errors):
        # the core refuses non-finite inputs of the load, or overflows on a load beyond float64:
        # name the ground input instead
        forcing.check_deferred()
    batch.raise_first_error(label="mode", first=1)
    if forcing is not None and order == 1 and opts.derivatives == "auto":
        forcing.flux_at_kinks(batch, modal, damping, initial=name == "initial")
    keep = output_nodes(output_every, batch.eta.shape[1])
    resp = response_from_batch(
        modal, batch, slice(None), modal_damping=damping, decoupling=decoupling, damped=damped, output=keep,
        t=None if forcing is None else forcing.t,
    )  # fmt: skip
    object.__setattr__(resp, "decoupling_error", decoupling_check(modal, bool(damped), float(resp.t[-1] - resp.t[0])))
    if name == "boundary" and forcing is None and not any(issubclass(r.category, IllConditionedWarning) for r in batch.records):
        _check_rounding_modes(modal, damping, float(resp.t[-1] - resp.t[0]), (eta_a, eta_b), resp, opts.warn)
    if forcing is None:
        return resp
    return forcing.attach(resp, keep)


def _check_rounding_modes(
    modal: ModalAnalysis, damping: _Array, horizon: float, data: tuple[_Array, _Array], resp: Response, warn: bool
) -> None:
    """A free modal two-point answer whose modes of rounding-level data carry an amplified
    rounding: the projection ``Phi^T M x`` of the boundary values leaves about ``n eps`` of
    their size in every mode, and a mode whose two values are no more than that (a decaying
    mode of a free-free chain's rigid motion: 1e-16) has its two-point problem amplify them by
    up to ``e^(decay T)``. Each mode's own check judges that mode against its own data and
    passes; the rigid motion came back 290 times off at 10 s with no warning. What those modes
    add to x is that rounding alone: measured against the rest of the answer it is refused at
    its size or above (:class:`SingularSystemError`) and warned of above ``1e6 eps``
    (:class:`IllConditionedWarning`), as the far-value checks are."""
    eta_a, eta_b = (np.abs(np.asarray(d, dtype=np.float64)) for d in data)
    n = eta_a.size
    scale = float(max(np.max(eta_a), np.max(eta_b)))
    with np.errstate(over="ignore"):
        grows = np.array(
            [
                math.exp(min(slowest_decay(1.0, float(b), float(w2)) * horizon, 709.0))
                for b, w2 in zip(damping, modal.omega2, strict=True)
            ]
        )
    rounding = (np.maximum(eta_a, eta_b) <= 64.0 * n * _EPS * scale) & (np.maximum(eta_a, eta_b) > 0.0)
    suspect = np.flatnonzero(rounding & (grows > FAR_SENSITIVITY))
    if not suspect.size or scale == 0.0:
        return
    added = resp.eta[:, suspect] @ modal.phi_hat[:, suspect].T
    rest = float(np.max(np.abs(resp.x - added)))
    size = float(np.max(np.abs(added)))
    ratio = size / rest if rest > 0.0 else math.inf
    modes = ", ".join(str(int(i) + 1) for i in suspect)
    what = (
        f"two-point problem ill conditioned for the modal decoupling (continuous problem): the boundary values reach "
        f"mode(s) {modes} only as the rounding of their projection Phi^T M x, which the two-point problem amplifies by up to "
        f"{float(np.max(grows[suspect])):.3g} (e^(decay T)); it makes {ratio:.2g} of the rest of the answer's size"
    )
    if ratio >= 1.0:
        raise SingularSystemError(
            f"{what}: no digit of the answer is assured; decoupling='coupled' or a shorter horizon avoids it"
        )
    if ratio > FAR_SENSITIVITY * _EPS and warn:
        warn_at_caller(f"{what}; decoupling='coupled' or a shorter horizon avoids it", IllConditionedWarning)


#: Largest ``|s| h`` of a mode's root at which :meth:`_Forcing.flux_at_kinks` recovers its
#: velocities by the flux (the element's amplification of that root is still positive).
_FLUX_RESOLVED = 1.0
#: Elements on each side of a kink whose nodes :meth:`_Forcing.flux_at_kinks` recovers by the
#: flux: the fast part of the response to a sharp event lasts beyond its edges (on the paper's
#: Rayleigh modes, a 10 ms bump on 6,000 elements over 3 s: v within 6.4e-5 of max |v| with 4,
#: 4.8e-5 with 16, 1.6e-5 with 64 and with every node; 2.4e-3 with the three-point values).
_FLUX_WINDOW = 64


def _near_kinks(t: _Array, kinks: _Array) -> NDArray[np.intp]:
    """The nodes (indices into the node times ``t``, sorted) within :data:`_FLUX_WINDOW`
    elements of a kink (of the element that holds it, or starts at it)."""
    n = t.size - 1
    held = np.unique(np.clip(np.searchsorted(t, kinks, side="right") - 1, 0, n - 1))
    if held.size == 0:
        return np.zeros(0, dtype=np.intp)
    # windows that overlap are one run of nodes
    starts = np.concatenate([[True], np.diff(held) > 2 * _FLUX_WINDOW + 1])
    first, last = held[starts], held[np.concatenate([starts[1:], [True]])]
    lo = np.maximum(first - _FLUX_WINDOW, 0)
    hi = np.minimum(last + _FLUX_WINDOW + 1, n)
    out: NDArray[np.intp] = np.concatenate([np.arange(a, b + 1) for a, b in zip(lo, hi, strict=True)])
    return out


@dataclass(frozen=True)
class _Forcing:
    """The physical right-hand side ``F + K R z + B R z'`` of a forced run at the nodes ``t``
    (``nodal_given``, ``(n + 1, n_dof)``) and at the ``q`` Gauss points of every element
    (``gauss``, ``(n q, n_dof)``, element-major; ``None`` for nodal values of the load alone),
    with the inputs as reported. A ground input without ``load=`` keeps its inputs instead:
    ``nodal_given`` and ``gauss`` are None, the Gauss-point load is
    ``sum_j inputs_gauss[j] weights[j]`` (``w`` arrays of ``n q`` values, ``weights`` of shape
    ``(w, n_dof)``) and the nodal one the same sum over the rows of ``inputs_nodal``. Both cores
    read the inputs themselves, at the Gauss points in their marches and at the nodes for the
    accelerations: the modal batch with the weights ``weights phi_hat`` of each mode, the coupled
    solve with ``weights``."""

    t: _Array
    nodal_given: _Array | None
    gauss: _Array | None
    q: int
    load: _Array | None
    ground: _Array | None
    ground_velocity: _Array | None
    influence: _Array | None
    pairs: tuple[tuple[int, int], ...]
    contacts: tuple[tuple[int, int], ...]
    inputs_gauss: list[_Array] | None = None
    weights: _Array | None = None
    deferred: tuple[tuple[str, _Array], ...] = ()
    inputs_nodal: _Array | None = None
    names: tuple[str, ...] = ()
    kinks: _Array = dataclasses.field(default_factory=lambda: np.zeros(0))

    @property
    def n_elements(self) -> int:
        return self.t.size - 1

    def nodal(self) -> _Array:
        """The force at the nodes, ``(n + 1, n_dof)``: the one given, or (a ground input
        alone) ``G_k z + G_b z'`` formed from the nodal inputs now, in one superposition."""
        if self.nodal_given is not None:
            return self.nodal_given
        assert self.inputs_nodal is not None and self.weights is not None
        return superpose(self.inputs_nodal.T, self.weights)[0]

    def flux_at_kinks(self, batch: BatchSolution, modal: ModalAnalysis, damping: _Array, initial: bool) -> None:
        """Under a ground input or load with kinks inside the mesh (:attr:`kinks`), linear
        elements' velocities and accelerations of every mode at the nodes within
        :data:`_FLUX_WINDOW` elements of a kink (:func:`_near_kinks`), from the element equations
        (their flux), in place of the three-point ones in ``batch``. Across a kink the
        acceleration jumps, and a three-point difference errs by O(h) at the nodes beside it (7 %
        of max |v| for a 10 ms bump on four elements); inside a short event and in the fast
        response that follows it, its O(h^2), about ``(pi h / tau)^2 / 6`` of the velocity for
        content of duration ``tau``, is large (0.1 at ``tau = 4 h``). The flux, from the
        element's exact load moments, is O(h^2) with the load's own constant. With ``y`` linear
        on ``[a, b]`` (``h = b - a``), ``y'' + c y' + k y = f`` tested with each hat function:

        ``y'(a) = (y_b - y_a) / h + c (y_b - y_a) / 2 + k h (y_a / 3 + y_b / 6) - int f N_a``,
        ``y'(b) = (y_b - y_a) / h - c (y_b - y_a) / 2 - k h (y_a / 6 + y_b / 3) + int f N_b``;

        the two elements at a node give the same value (the node's discrete equation), which is
        what the coupled solve's ``derivatives="flux"`` computes; each node takes it from the
        element after it, the last node from the one before. A mode keeps its three-point values
        at a node whose element has ``|s| h > _FLUX_RESOLVED`` for a root ``s`` of the mode: there
        the nodes carry the unresolved root's alternating error, which one element's difference,
        weighted by ``c`` and ``k``, would amplify (the stiff overdamped Rayleigh modes of
        ``tractor_chain``: ``c h`` up to 22). The acceleration is the equation's at the node with
        the new velocity. ``initial``: the velocity at ``t[0]`` is the given one, and kept."""
        if self.kinks.size == 0 or batch.eta_dot is None or batch.eta_ddot is None:
            return
        c = np.asarray(damping, dtype=np.float64)
        k = modal.omega2
        t = self.t
        n = self.n_elements
        q = self.q
        nodes = _near_kinks(t, self.kinks)
        if initial:
            nodes = nodes[nodes > 0]
        if nodes.size == 0:
            return
        # each node's element: the one after it, the last node's the one before
        elem = np.minimum(nodes, n - 1)
        ends = nodes == n  # the nodes at the end of their element (the last)
        h = t[elem + 1] - t[elem]
        s, w = unit_gauss_rule(q)
        rule = np.where(ends[:, None], (w * s)[None, :], (w * (1.0 - s))[None, :])  # (nodes, q)
        phi = modal.phi_hat
        if self.gauss is not None:
            assert self.nodal_given is not None  # a given load: both forms
            f_gauss = self.gauss.reshape(n, q, -1)[elem] @ phi  # (nodes, q, modes)
            f_nodes = self.nodal_given[nodes] @ phi
        else:
            assert self.inputs_gauss is not None and self.weights is not None and self.inputs_nodal is not None
            weights = self.weights @ phi  # (inputs, modes)
            planes = np.stack([u.reshape(n, q)[elem] for u in self.inputs_gauss], axis=-1)  # (nodes, q, inputs)
            f_gauss = planes @ weights
            f_nodes = self.inputs_nodal[:, nodes].T @ weights
        moment = h[:, None] * np.einsum("jk,jkm->jm", rule, f_gauss)  # (nodes, modes)
        sign = np.where(ends, -1.0, 1.0)
        third, sixth = np.where(ends, 1.0 / 6.0, 1.0 / 3.0), np.where(ends, 1.0 / 3.0, 1.0 / 6.0)
        for m in range(modal.n_modes):
            ok = fastest_rate(1.0, float(c[m]), float(k[m])) * h <= _FLUX_RESOLVED
            if not np.any(ok):
                continue
            y_a, y_b = batch.eta[m, elem], batch.eta[m, elem + 1]
            dy = y_b - y_a
            v = dy / h + sign * (c[m] * dy / 2.0 + k[m] * h * (third * y_a + sixth * y_b) - moment[:, m])
            a = f_nodes[:, m] - c[m] * v - k[m] * batch.eta[m, nodes]
            batch.eta_dot[m, nodes[ok]] = v[ok]
            batch.eta_ddot[m, nodes[ok]] = a[ok]

    def check_deferred(self) -> None:
        """The one-line error of the first input whose finiteness was left to the solve (see
        :func:`_check_deferred`), or of a ground load ``G_k z + G_b z'`` that overflows though its
        inputs are finite (a ground input alone reaches the solve as its inputs: the load is
        formed there)."""
        _check_deferred(self.deferred)
        if self.inputs_nodal is not None and self.weights is not None:
            finite = superpose(self.inputs_nodal.T, self.weights)[1]
            if finite and self.inputs_gauss is not None:
                finite = superpose(np.stack(self.inputs_gauss, axis=1), self.weights)[1]
            if not finite:
                raise ValueError(_ground_overflow(self.names))

    def modal_load(self, modal: ModalAnalysis) -> Any:
        """``phi_hat^T F`` per mode, in the form :func:`solve_modal_batch` takes."""
        phi_hat = modal.phi_hat
        n = self.n_elements
        if self.nodal_given is None and self.inputs_nodal is not None and self.inputs_gauss is not None:
            # a ground input alone: every mode's load is formed by the core from its inputs (at
            # the Gauss points and at the nodes) where it reads it, with the weights G phi_hat
            assert self.weights is not None
            weights = np.ascontiguousarray((self.weights @ phi_hat).T)
            return InputLoad(weights=weights, gauss=self.inputs_gauss, nodal_inputs=list(self.inputs_nodal))
        modal_nodes, nodes_finite = superpose(self.nodal(), phi_hat)
        modal_nodes = np.ascontiguousarray(modal_nodes.T)
        if self.gauss is not None:
            by_mode, finite = superpose(self.gauss, phi_hat)
            by_mode = np.ascontiguousarray(by_mode.T)
        else:
            return modal_nodes
        modal_gauss = by_mode.reshape(modal.n_modes, n, self.q)
        # the superpositions said whether they are finite: not scanned again before the core
        kind = FiniteGaussPointLoad if finite and nodes_finite else GaussPointLoad
        return kind(gauss=modal_gauss, nodal=modal_nodes)

    def coupled_load(self) -> Any:
        """The block load, in the form :func:`tractor_fem.solve_coupled` takes: a ground input
        alone as its inputs, at the Gauss points and at the nodes, with their weights (the core
        forms the force where it reads it)."""
        if self.inputs_gauss is not None and self.weights is not None and self.inputs_nodal is not None:
            return InputLoad(weights=self.weights.T, gauss=self.inputs_gauss, nodal_inputs=list(self.inputs_nodal))
        nodal = self.nodal()
        if self.gauss is None:
            return nodal
        n, d = nodal.shape[0] - 1, nodal.shape[1]
        return GaussPointLoad(gauss=self.gauss.reshape(n, self.q, d), nodal=nodal)

    def attach(self, resp: Response, keep: slice | NDArray[np.intp]) -> Response:
        """``resp`` with the inputs and deflections at its output nodes ``keep``."""
        x = resp.x
        inputs = (self.load, self.ground, self.ground_velocity)
        load, ground, ground_velocity = (None if a is None else _kept(a, keep) for a in inputs)
        susp, tyre = _deflections(x, self.pairs, ground, self.contacts)
        return dataclasses.replace(
            resp,
            load=load,
            ground=ground,
            ground_velocity=ground_velocity,
            influence=self.influence,
            suspension_deflection=susp,
            suspension_pairs=self.pairs,
            tyre_deflection=tyre,
            contacts=self.contacts,
        )


def _deflections(
    x: _Array, pairs: tuple[tuple[int, int], ...], ground: _Array | None, contacts: tuple[tuple[int, int], ...]
) -> tuple[_Array | None, _Array | None]:
    """``x[:, i] - x[:, j]`` for each pair and ``x[:, c] - ground[:, j]`` for each contact
    (None where there are none): in one parallel pass in the core when ``x`` and the rows of
    ``ground`` are contiguous (every output node kept), else column by column."""
    contacts = contacts if ground is not None else ()
    if not pairs and not contacts:
        return None, None
    rows = np.zeros((0, x.shape[0])) if ground is None else ground.T
    if x.flags.c_contiguous and rows.flags.c_contiguous:
        susp, tyre = _core.deflections(x=x, pairs=list(pairs), inputs=rows, contacts=list(contacts))
    else:
        susp, tyre = np.empty((x.shape[0], len(pairs))), np.empty((x.shape[0], len(contacts)))
        for k, (i, j) in enumerate(pairs):
            np.subtract(x[:, i], x[:, j], out=susp[:, k])
        for k, (c, j) in enumerate(contacts):
            np.subtract(x[:, c], rows[j], out=tyre[:, k])
    return (susp if pairs else None), (tyre if contacts else None)


def _at_gauss(values: _Array, s: _Array) -> _Array:
    """The piecewise-linear interpolant of nodal ``values`` ``(n + 1, k)`` at the points ``s``
    (fractions of each element), element-major: ``(n * len(s), k)``."""
    a, b = values[:-1, None, :], values[1:, None, :]
    return np.asarray((a + s[None, :, None] * (b - a)).reshape(-1, values.shape[1]))


def _ground_overflow(names: Sequence[str]) -> str:
    return (
        f"{', '.join(names)}: the ground load G_k z + G_b z' is beyond float64 (the inputs are finite, their products "
        "with the ground springs and dampers are not)"
    )


def _check_deferred(deferred: tuple[tuple[str, _Array], ...]) -> None:
    """Raise the one-line error of the first of ``deferred`` (name, values a callable returned)
    that is not finite. Values at the Gauss points are many (``order + 1`` per element); the
    solve reads them anyway, and a non-finite one makes its load non-finite, which it reports:
    so their own check runs only then, to name the input."""
    for name, values in deferred:
        require_finite_values(name, values)


def _ground_input(
    name: str, value: Any, t: _Array, tg: _Array, q: int, copy: bool
) -> tuple[_Array, _Array, tuple[_Array, ...], tuple[_Array, _Array] | None]:
    """One ground input at the nodes: ``(z, z', returned, gauss)``. ``returned`` are the arrays a
    callable returned (they may be a buffer its next call fills again: with ``copy`` each is
    copied as soon as it is returned). ``gauss``: ``(z, z')`` at the Gauss points formed from the
    nodal values (``z`` linear between the nodes, ``z'`` its slope), None for a
    :class:`GroundInput`, which is evaluated there (:func:`_gauss_inputs`)."""
    if isinstance(value, Road):
        # at the user's call, however deep in the package it is (ride_day's chunks)
        value.check_spacing(t, name=name, stacklevel=caller_stacklevel())
        value.check_mesh(t, name, order=q - 1, stacklevel=caller_stacklevel())
    if isinstance(value, GroundInput):
        z = evaluate_load(f"{name}.displacement", value.displacement, t, (t.size,), check_finite=False)
        z = z.copy() if copy else z
        zd = evaluate_load(f"{name}.velocity", value.velocity, t, (t.size,), check_finite=False)
        zd = zd.copy() if copy else zd
        return z, zd, (z, zd), None
    if hasattr(value, "displacement") or hasattr(value, "velocity"):
        raise TypeError(f"{name}: expected a ground input with displacement(t) and velocity(t), got {type(value).__name__}")
    returned: tuple[_Array, ...] = ()
    if callable(value):
        z = evaluate_load(name, value, t, (t.size,), check_finite=False)
        z = z.copy() if copy else z
        returned = (z,)
    else:
        z = as_real_array(name, value, "a GroundInput, an array of nodal values or a callable")
        if z.shape != t.shape:
            raise ValueError(f"{name}: expected {t.size} nodal values (one per node), got shape {z.shape}")
        if not all_finite(z):
            raise ValueError(f"{name}: entry {int(np.flatnonzero(~np.isfinite(z))[0])} is not finite")
    s = (tg.reshape(-1, q)[0] - t[0]) / (t[1] - t[0])
    with np.errstate(over="ignore", invalid="ignore"):  # a velocity beyond float64 is refused after the copy
        slope, zd = three_point_derivative(z, t)
        zg = _at_gauss(z[:, None], s)[:, 0]
    return z, zd, returned, (zg, np.repeat(slope, q))


def _overlap(arrays: Sequence[_Array]) -> bool:
    """Whether any two of ``arrays`` may share memory (bounds only: cheap)."""
    return any(np.may_share_memory(a, b) for i, a in enumerate(arrays) for b in arrays[i + 1 :])


def _ground_inputs(
    names: Sequence[str], inputs: Sequence[Any], t: _Array, tg: _Array, q: int
) -> tuple[_Array, list[_Array], list[_Array], list[tuple[str, _Array]], _Array]:
    """Every ground input at the nodes, ``[z_1 .. z_m, z'_1 .. z'_m]`` as the rows of one copy
    (checked finite in that pass), and at the Gauss points (``z`` and ``z'`` of each input), with
    the Gauss-point values whose finiteness is left to the solve (named: :func:`_check_deferred`)
    and the kinks of the inputs inside the mesh (integrated exactly there).
    A callable that returned a buffer it fills again on a later call (two results sharing
    memory) is evaluated once more, each result copied before the next call."""
    evaluated = []
    for nm, inp in zip(names, inputs, strict=True):  # a loop, not a comprehension: the Road's stacklevel
        evaluated.append(_ground_input(nm, inp, t, tg, q, False))
    if _overlap([a for e in evaluated for a in e[2]]):
        evaluated = []
        for nm, inp in zip(names, inputs, strict=True):
            evaluated.append(_ground_input(nm, inp, t, tg, q, True))
    zz_rows, finite = _core.stack_rows(inputs=[np.ascontiguousarray(e[k], dtype=np.float64) for k in (0, 1) for e in evaluated])
    if not finite:
        for nm, inp, (z, zd, _, _) in zip(names, inputs, evaluated, strict=True):
            if isinstance(inp, GroundInput):
                require_finite_values(f"{nm}.displacement", z)
                require_finite_values(f"{nm}.velocity", zd)
            else:
                require_finite_values(nm, z)
                if not all_finite(zd):  # finite values whose three-point differences are not
                    raise ValueError(f"{nm}: the velocity from its nodal values (three-point differences) is not finite")

    def at_gauss(copy: bool) -> tuple[list[tuple[_Array, _Array]], list[_Array]]:
        out, kinked = [], []
        for nm, inp, e in zip(names, inputs, evaluated, strict=True):
            if e[3] is not None:
                out.append(e[3])
                continue
            kinks = input_kinks(nm, inp, t)  # first: its call may refill what the others return
            zg = evaluate_load(f"{nm}.displacement", inp.displacement, tg, (tg.size,), check_finite=False)
            # the values are changed in place: a copy, unless a Road's (fresh arrays)
            zg = zg.copy() if copy or (kinks.size and not isinstance(inp, Road)) else zg
            if kinks.size:
                kinked.append(kinks)
                kink_free_gauss_values(f"{nm}.displacement", inp.displacement, t, kinks, q - 1, zg)
            zdg = evaluate_load(f"{nm}.velocity", inp.velocity, tg, (tg.size,), check_finite=False)
            zdg = zdg.copy() if copy or (kinks.size and not isinstance(inp, Road)) else zdg
            if kinks.size:
                kink_free_gauss_values(f"{nm}.velocity", inp.velocity, t, kinks, q - 1, zdg)
            out.append((zg, zdg))
        return out, kinked

    gauss, kinked = at_gauss(False)
    if _overlap([a for e, g in zip(evaluated, gauss, strict=True) if e[3] is None for a in g]):
        gauss, kinked = at_gauss(True)
    deferred = [
        item
        for nm, e, (zg, zdg) in zip(names, evaluated, gauss, strict=True)
        if e[3] is None
        for item in ((f"{nm}.displacement", zg), (f"{nm}.velocity", zdg))
    ]
    return zz_rows, [g[0] for g in gauss], [g[1] for g in gauss], deferred, np.concatenate(kinked) if kinked else np.zeros(0)


def _forcing(
    model: SuspensionModel,
    damped: bool,
    t_span: Any,
    n_elements: Any,
    nodes: Any,
    order: Any,
    load: Any,
    ground: Any,
    suspension: Any,
) -> _Forcing:
    d = model.n_dof
    t1, t2, n, node_arr = resolve_mesh(t_span, n_elements, nodes, True)
    order = as_count("order", order)  # as the solve checks it (build_problem)
    if order not in (1, 2, 3):
        raise ValueError(f"order: must be 1, 2 or 3, got {order}")
    q = order + 1
    form = None if ground is None else _ground_form(model, ground)
    # Before any of them is made: the node and Gauss-point times, the values of a callable
    # load there (and its copy), each ground input's displacement and velocity there and the
    # copy of the nodal ones.
    m_in = 0 if form is None else form[1].shape[1]
    per_node = 1 + (0 if load is None else 2 * d) + 4 * m_in
    per_gauss = 1 + (0 if load is None else 2 * d) + 2 * m_in
    check_memory(
        f"n_elements={n}: the load and ground input at the nodes and Gauss points", per_node * (n + 1) + per_gauss * n * q
    )
    t = node_times(t1, t2, n, node_arr)
    tg = gauss_times(t, int(order)).reshape(-1)
    s = unit_gauss_rule(q)[0]

    f_nodes: _Array | None = None
    f_gauss: _Array | None = None
    load_nodes: _Array | None = None
    kinks: list[_Array] = []
    if load is not None:
        if callable(load):
            # copies: the result keeps the load, which must not be an array the callable holds
            load_nodes = evaluate_load("load", load, t, (t.size, d)).copy()
            f_gauss = evaluate_load("load", load, tg, (tg.size, d)).copy()
            load_kinks = input_kinks("load", load, t)
            if load_kinks.size:
                kink_free_gauss_values("load", load, t, load_kinks, order, f_gauss, check_finite=True)
                kinks.append(load_kinks)
        else:
            arr = as_real_array("load", load, f"an array of shape ({n + 1}, {d}) or a callable")
            if arr.shape != (n + 1, d):
                raise ValueError(f"load: expected shape ({n + 1}, {d}) (nodes, coordinates), got {arr.shape}")
            if not all_finite(arr):
                i, j = (int(k) for k in np.argwhere(~np.isfinite(arr))[0])
                raise ValueError(f"load: entry ({i}, {j}) is not finite")
            load_nodes = np.array(arr, dtype=np.float64, order="C")  # a copy: the result must not change with the caller's
        f_nodes = load_nodes.copy()

    influence: _Array | None = None
    z_nodes: _Array | None = None
    zd_nodes: _Array | None = None
    contacts: tuple[tuple[int, int], ...] = ()
    inputs_gauss: list[_Array] | None = None
    input_weights: _Array | None = None
    inputs_nodal: _Array | None = None
    deferred: list[tuple[str, _Array]] = []
    if form is not None:
        influence, kr, br, inputs, names, scale = form
        if not damped:  # ground dampers given directly (G_b) go with the model's
            br = np.zeros_like(br)
        # [z, z'] as rows of one copy (an input's values may be the caller's own array): the
        # reported inputs are views of it, and G_k z + G_b z' one superposition with
        # [G_k, G_b]^T that reads it in place. The Gauss-point inputs stay one array each, in
        # the order of the weights' rows.
        zz_rows, zgs, zdgs, gauss_deferred, ground_kinks = _ground_inputs(names, inputs, t, tg, q)
        kinks.append(ground_kinks)
        deferred += gauss_deferred
        planes = [np.ascontiguousarray(a) for a in zgs + zdgs]
        z_nodes, zd_nodes = zz_rows[:m_in].T, zz_rows[m_in:].T
        weights = np.vstack([kr.T, br.T])
        if load is None:
            # the ground alone: its inputs and weights stand for the load, at the Gauss
            # points and at the nodes (formed only where a solve needs it: _Forcing.nodal)
            inputs_gauss, input_weights, inputs_nodal = planes, weights, zz_rows
        else:
            assert f_nodes is not None
            g_nodes, nodes_sum_finite = superpose(zz_rows.T, weights)
            f_nodes = f_nodes + g_nodes
            g_gauss, finite = superpose(np.stack(planes, axis=1), weights)
            if not finite:
                _check_deferred(tuple(deferred))
            if not (finite and nodes_sum_finite):
                raise ValueError(_ground_overflow(names))
            if f_gauss is None:  # the load as nodal values: linear within each element
                assert load_nodes is not None
                f_gauss = _at_gauss(load_nodes, s) + g_gauss
            else:
                f_gauss += g_gauss
        contacts = model.contacts(kr, br, scale)
    return _Forcing(
        t=t,
        nodal_given=f_nodes,
        gauss=f_gauss,
        q=q,
        load=load_nodes,
        ground=z_nodes,
        ground_velocity=zd_nodes,
        influence=influence,
        pairs=model.links if suspension is None else as_index_pairs("suspension", suspension, d),
        contacts=contacts,
        inputs_gauss=inputs_gauss,
        weights=input_weights,
        deferred=tuple(deferred),
        names=tuple(names) if form is not None else (),
        inputs_nodal=inputs_nodal,
        kinks=np.unique(np.concatenate(kinks)) if kinks else np.zeros(0),
    )


def _matrix_of(name: str, value: Any, d: int) -> _Array:
    """A finite ``(d, n_inputs)`` matrix, or a one-line error naming ``name``."""
    out = np.array(as_real_array(name, value, f"a ({d}, n_inputs) matrix of numbers"))
    if out.ndim != 2 or out.shape[0] != d or out.shape[1] == 0:
        raise ValueError(f"{name} must have shape ({d}, n_inputs), got {out.shape}")
    if not all_finite(out):
        raise ValueError(f"{name} must be finite")
    return out


def _is_matrix(value: Any) -> bool:
    """Whether ``value`` reads as a 2-D array (a ragged or odd object does not)."""
    try:
        return bool(np.ndim(value) == 2)
    except (TypeError, ValueError):
        return False


def _ground_form(model: SuspensionModel, ground: Any) -> tuple[_Array | None, _Array, _Array, list[Any], list[str], float]:
    """``(R, G_k, G_b, inputs, names, scale)`` of a ``ground=`` argument: the load is ``G_k z + G_b z'``;
    ``scale`` the rounding scale of the ground maps for :meth:`SuspensionModel.contacts` (the largest
    entry of a given ``R``: ``K R`` rounds at it; 1 where the maps are not such a product).

    One input: ``R = 1``; ``(R, inputs)``: ``G_k = K R``, ``G_b = B R``; ``(G_k, G_b, inputs)``:
    the ground springs (N/m) and dampers (N s/m) of each input given directly (what several
    contacts need when the damping is not proportional to the stiffness, so that no one ``R``
    gives both), with ``R = K^-1 G_k`` the static influence (None for a singular ``K``)."""
    d = model.n_dof
    if isinstance(ground, tuple) and len(ground) > 3 and _is_matrix(ground[0]):
        raise TypeError(
            "ground: a tuple is (influence_matrix, inputs) or (ground_stiffness, ground_damping, inputs), "
            f"got {len(ground)} items"
        )
    if isinstance(ground, GroundInput) or not isinstance(ground, tuple) or len(ground) not in (2, 3):
        ones = np.ones((d, 1))
        return ones, model.stiffness @ ones, model.damping @ ones, [ground], ["ground"], 1.0
    form = "(influence_matrix, inputs)" if len(ground) == 2 else "(ground_stiffness, ground_damping, inputs)"
    *matrices, raw = ground
    if isinstance(matrices[0], GroundInput) or callable(matrices[0]):
        # (front, rear) is not a form of its own: the inputs go after their matrices
        raise TypeError(
            f"ground: a tuple is {form}, got a {type(matrices[0]).__name__} first; several inputs go after the "
            "matrix that says where each acts, e.g. (R, [front, rear])"
        )
    try:
        inputs = list(raw)
    except TypeError:
        raise TypeError(f"ground: {form}: inputs must be a sequence, one per column") from None
    names = [f"ground[{len(ground) - 1}][{j}]" for j in range(len(inputs))]
    influence: _Array | None
    scale = 1.0
    if len(ground) == 2:
        influence = _matrix_of("ground: influence_matrix", matrices[0], d)
        kr, br = model.stiffness @ influence, model.damping @ influence
        scale = float(np.max(np.abs(influence), initial=0.0))
    else:
        kr = _matrix_of("ground: ground_stiffness", matrices[0], d)
        br = _matrix_of("ground: ground_damping", matrices[1], d)
        if br.shape != kr.shape:
            raise ValueError(f"ground: ground_damping must have the shape of ground_stiffness {kr.shape}, got {br.shape}")
        try:
            influence = np.linalg.solve(model.stiffness, kr)
        except np.linalg.LinAlgError:
            influence = None
    if len(inputs) != kr.shape[1]:
        raise ValueError(f"ground: {kr.shape[1]} influence columns but {len(inputs)} inputs")
    return influence, kr, br, inputs, names, scale


def decoupling_warning_head(decoupling: str, subject: str) -> str:
    """The opening of a :class:`DecouplingWarning` about ``subject`` (``"this model"``): what the
    decoupling changes. The diagonal of ``B_n`` drops only the coupling; the paper's Rayleigh
    quotient also misstates each mode's own damping unless the masses are 1 kg (a one-mass model
    warns for that alone)."""
    if decoupling == "rayleigh":
        return (
            f"decoupling='rayleigh' (the paper's Rayleigh quotient: it drops the damping coupling, and gives each mode's "
            f"own damping right only for 1 kg masses) departs from the exact equations for {subject}"
        )
    return f"decoupling={decoupling!r} drops damping coupling that is not small for {subject}"


def decoupling_check(modal: ModalAnalysis, damped: bool, horizon: float) -> float:
    """The decoupling error of a modal run over ``horizon`` (0 undamped: nothing is dropped),
    with a :class:`DecouplingWarning` above :data:`DECOUPLING_WARNING_LEVEL` (not for a piece of
    a longer run, :func:`~tractor_fem._pieces.pieces`, whose caller judges its whole horizon)."""
    if not damped:
        return 0.0
    gap = modal.decoupling_error(horizon)
    if gap > DECOUPLING_WARNING_LEVEL and not in_pieces():  # a piece of a longer run: its caller judges
        warn_at_caller(
            f"{decoupling_warning_head(modal.decoupling, 'this model')}: over the "
            f"{horizon:.6g} s horizon the decoupled equations can move the motion by {100.0 * gap:.3g} % of its size "
            f"(energy norm, worst start; Response.decoupling_error). decoupling='coupled' solves the exact equations",
            DecouplingWarning,
        )
    return gap


def response_from_batch(
    modal: ModalAnalysis,
    batch: BatchSolution,
    rows: slice,
    *,
    modal_damping: Any,
    decoupling: str,
    damped: bool,
    output: slice | NDArray[np.intp] = slice(None),
    t: _Array | None = None,
) -> Response:
    """Superpose the rows ``rows`` of a batch solve (the modes of one model, in order) into the
    :class:`Response` of that model at the nodes ``output`` (all by default; see
    :func:`output_nodes`); as :func:`free_response` does after its own batch call. ``t``: the
    batch's node times where the caller has them (else the batch forms them).

    Used by :func:`tractor_fem.sweep.sweep`, which solves the modes of many models in one batch.
    The caller checks ``batch.errors[rows]`` first.
    """
    eta = batch.eta[rows][:, output].T
    eta_dot = None if batch.eta_dot is None else batch.eta_dot[rows][:, output].T
    eta_ddot = None if batch.eta_ddot is None else batch.eta_ddot[rows][:, output].T
    reports = batch.reports[rows]
    # One pass per array in the core, which also says whether the array is finite; only an array
    # that is not is scanned again, for the error message.
    x, x_ok = superpose(eta, modal.phi_hat.T)
    v, v_ok = (None, True) if eta_dot is None else superpose(eta_dot, modal.phi_hat.T)
    a, a_ok = (None, True) if eta_ddot is None else superpose(eta_ddot, modal.phi_hat.T)
    overflowed = {name: arr for name, arr, ok in (("x", x, x_ok), ("v", v, v_ok), ("a", a, a_ok)) if not ok}
    check_finite_result("the physical response Phi eta", **overflowed)
    return Response(
        t=(batch.t if t is None else t)[output],
        x=x,
        v=v,
        a=a,
        _eta=eta,
        _eta_dot=eta_dot,
        _eta_ddot=eta_ddot,
        modal=modal,
        modal_damping=np.asarray(modal_damping, dtype=float),
        decoupling=decoupling,
        damped=bool(damped),
        problem=batch.problem,
        solvers=tuple("" if r is None else r.solver for r in reports),
        scaled_residuals=tuple(np.nan if r is None else r.scaled_residual for r in reports),
        condition_estimates=tuple(np.nan if r is None else r.condition_estimate for r in reports),
    )


def _roots_resolved(model: SuspensionModel, t: _Array) -> bool:
    """Whether every element of the node times ``t`` has ``|s| h <= _FLUX_RESOLVED`` for every
    root ``s`` of ``model``: where the coupled solve's flux velocities of linear elements are
    taken under kinks (see :meth:`_Forcing.flux_at_kinks`, the same bound per mode)."""
    top = fastest_coupled_rate(model.mass, model.damping, model.stiffness)
    return bool(np.isfinite(top) and top * float(np.max(np.diff(t))) <= _FLUX_RESOLVED)


def _coupled_response(
    model: SuspensionModel,
    physical: SuspensionModel,
    damped: bool,
    t_span: Any,
    n_elements: Any,
    boundary: Any,
    initial: Any,
    nodes: Any,
    order: int,
    forcing: _Forcing | None,
    output_every: int,
    options: SolverOptions | None,
    overrides: SolverKnobs,
) -> Response:
    """``model`` solved as ``physical`` (itself, or undamped: ``damped``) on the coupled path.
    Linear elements under a ground input with kinks in the mesh recover their velocities by the
    flux where ``derivatives="auto"`` (see :meth:`_Forcing.flux_at_kinks`)."""
    if forcing is not None and forcing.kinks.size and order == 1:
        opts = resolve_options(options, overrides)
        if opts.derivatives == "auto" and _roots_resolved(physical, forcing.t):
            options, overrides = dataclasses.replace(opts, derivatives="flux"), {}
    try:
        sol = coupled.solve_coupled(
            physical,
            t_span=t_span,
            n_elements=n_elements,
            nodes=nodes,
            boundary=boundary,
            initial=initial,
            load=None if forcing is None else forcing.coupled_load(),
            order=order,
            options=options,
            **overrides,
        )
    except (ValueError, SolutionOverflowError):
        # the core refuses non-finite inputs of the load, or overflows on a load beyond float64:
        # name the ground input instead
        if forcing is not None:
            forcing.check_deferred()
        raise
    modal = modal_analysis(model, decoupling="rayleigh")
    keep = output_nodes(output_every, sol.x.shape[0])
    # the forcing's node times are the solve's own: not formed twice
    t, x = _kept(sol.t if forcing is None else forcing.t, keep), _kept(sol.x, keep)
    v = None if sol.v is None else _kept(sol.v, keep)
    a = None if sol.a is None else _kept(sol.a, keep)
    resp = Response(
        t=t,
        x=x,
        v=v,
        a=a,
        modal=modal,
        modal_damping=np.full(modal.n_modes, np.nan),
        decoupling="coupled",
        damped=damped,
        problem=sol.problem,
        solvers=(sol.solver,),
        scaled_residuals=(sol.scaled_residual,),
        condition_estimates=(float("nan"),),
        decoupling_error=0.0,
    )
    return resp if forcing is None else forcing.attach(resp, keep)
