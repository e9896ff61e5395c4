"""Step 3 of the pipeline: Galerkin's method over linear time elements (paper section 5, Eq. 8-9)
for modal equations ``mass eta'' + damping eta' + omega2 eta = F(t)``.

The assembly and solve run in the Rust core (``backend="rust"``); ``backend="numpy"`` is the
textbook reference (vectorised NumPy assembly + LAPACK banded LU). Velocity and acceleration:

========================  ===========================================  ===========
``derivatives=``          velocity / acceleration                      error order
========================  ===========================================  ===========
``"central"`` (default)   3-point differences (one-sided at the ends,  O(h^2)
                          exact eta'(t1) for initial value problems) /
                          from the equation, (F - c eta' - k eta) / m
``"forward"``             the paper's forward differences of eta and   O(h)
                          of eta'
``"flux"``                the element equations' boundary terms solved O(h^(2p))
                          for eta' / from the equation
``"none"``                not computed (saves two arrays)              --
========================  ===========================================  ===========

``derivatives="auto"`` (the default) is ``"central"`` for linear elements and ``"flux"`` for
``order=2`` and ``3``, whose nodal values converge as O(h^4) and O(h^6): elements of degree p
with their interior nodes condensed statically, so the global system stays tridiagonal on the
element end nodes and the same solvers apply.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Unpack

import numpy as np
import numpy.typing as npt

from . import _core, diagnostics
from ._reference import solve_reference
from ._validation import all_finite, as_float, as_vector, check_memory
from .errors import (
    CoarseMeshWarning,
    IllConditionedWarning,
    SingularSystemError,
    TractorFemError,
    TractorFemWarning,
    warn_at_caller,
)
from .problem import SolverKnobs, SolverOptions, build_problem

__all__ = [
    "BatchSolution",
    "BatchWarning",
    "GaussPointLoad",
    "ModalReport",
    "ModalSolution",
    "element_matrix",
    "gauss_times",
    "solve_modal",
    "solve_modal_batch",
    "three_point_derivative",
]

FloatArray = npt.NDArray[np.float64]

#: Condition estimates above this raise an :class:`IllConditionedWarning`.
ILL_CONDITIONED = 1e6
#: ``omega * h`` above this raises a :class:`CoarseMeshWarning`.
COARSE_MESH = 1.0


@dataclass(frozen=True)
class ModalReport:
    """Diagnostics of one modal solve: the ``solver`` that ran (``"thomas"``, ``"pivoted"``,
    ``"shooting"``, ``"marching"`` or ``"lapack_gbsv"``), ``scaled_residual`` ``||b - A x|| /
    (||A|| ||x|| eps)`` (NaN if not computed), ``condition_estimate`` of the two-point problem
    (NaN for initial values), the row ``interchanges`` and smallest ``min_pivot_ratio`` of the
    elimination, whether it ran from ``t2`` (``eliminated_from_end``), and the ``warnings``
    about this system (without any ``"system i: "`` prefix)."""

    solver: str
    scaled_residual: float
    condition_estimate: float
    interchanges: int = 0
    min_pivot_ratio: float = math.inf
    eliminated_from_end: bool = False
    warnings: tuple[str, ...] = ()

    @classmethod
    def from_core(cls, r: _core.ModalReport, notes: Sequence[str] = ()) -> ModalReport:
        return cls(
            solver=r.solver,
            scaled_residual=r.scaled_residual,
            condition_estimate=r.condition_estimate,
            interchanges=r.interchanges,
            min_pivot_ratio=r.min_pivot_ratio,
            eliminated_from_end=r.eliminated_from_end,
            warnings=tuple(notes),
        )


@dataclass(frozen=True, kw_only=True)
class _NodeTimes:
    """The time mesh of a solution (``t_span``, explicit ``nodes`` or None for a uniform mesh),
    whose node times ``t`` are formed on first access and kept."""

    t_span: tuple[float, float] = (0.0, 1.0)
    nodes: FloatArray | None = field(default=None, repr=False)
    _t: FloatArray | None = field(default=None, init=False, repr=False, compare=False)

    def _n_nodes(self) -> int:
        raise NotImplementedError

    @property
    def t(self) -> FloatArray:
        """Node times (s), one per node."""
        if self._t is None:
            object.__setattr__(self, "_t", node_times(*self.t_span, self._n_nodes() - 1, self.nodes))
        assert self._t is not None
        return self._t


@dataclass(frozen=True)
class ModalSolution(_NodeTimes):
    """Nodal solution of one modal equation.

    ``eta_dot`` and ``eta_ddot`` are ``None`` when ``derivatives="none"``. ``solver`` is
    ``"thomas"``, ``"pivoted"`` (row interchanges were needed), ``"shooting"`` (segmented
    marching), ``"marching"`` (initial value problem) or ``"lapack_gbsv"`` (NumPy backend). ``scaled_residual`` is
    ``||b - A x|| / (||A|| ||x|| eps)``; ``condition_estimate`` estimates how much the
    two-point problem amplifies relative errors (NaN for initial value problems). The node
    times ``t`` are formed on first access (a solve that only needs ``eta`` never pays for them).
    """

    eta: FloatArray
    eta_dot: FloatArray | None
    eta_ddot: FloatArray | None
    problem: str
    backend: str
    solver: str
    derivatives: str
    scaled_residual: float
    condition_estimate: float
    interchanges: int = 0
    min_pivot_ratio: float = math.inf
    eliminated_from_end: bool = False
    warnings: tuple[str, ...] = field(default_factory=tuple)

    def _n_nodes(self) -> int:
        return int(self.eta.size)

    @property
    def n_elements(self) -> int:
        return int(self.eta.size - 1)


@dataclass(frozen=True)
class BatchWarning:
    """One warning of a batch call: ``system`` (the index of the system it is about, ``None``
    for the whole call), the warning ``category`` and the ``message`` (no ``"system i: "``
    prefix)."""

    system: int | None
    category: type[Warning]
    message: str


@dataclass(frozen=True)
class BatchSolution(_NodeTimes):
    """Many modal equations on one mesh: arrays of shape ``(n_systems, n_nodes)``.

    ``errors[i]`` is ``None`` where system ``i`` was solved and the exception otherwise (its
    rows are then NaN); ``reports[i]`` is the :class:`ModalReport` of each solved system
    (``None`` where ``errors[i]`` is set), its ``warnings`` those about system ``i``.
    ``warnings`` holds every message of the call, those about one system prefixed
    ``"system i: "``; ``records`` the same warnings typed (:class:`BatchWarning`, in the order
    issued, failed systems included), for callers that route them without reading the text.
    The node times ``t`` are formed on first access (a caller that has them never pays twice).
    """

    eta: FloatArray
    eta_dot: FloatArray | None
    eta_ddot: FloatArray | None
    problem: str
    reports: tuple[ModalReport | None, ...]
    errors: tuple[BaseException | None, ...]
    warnings: tuple[str, ...] = ()
    records: tuple[BatchWarning, ...] = ()

    def _n_nodes(self) -> int:
        return int(self.eta.shape[1])

    @property
    def ok(self) -> npt.NDArray[np.bool_]:
        return np.array([e is None for e in self.errors], dtype=bool)

    def raise_first_error(self, label: str = "system", first: int = 0) -> None:
        """Raise the first system's error, prefixed ``"{label} {i + first}: "`` (``free_response``
        names modes from 1)."""
        for i, e in enumerate(self.errors):
            if e is not None:
                raise type(e)(f"{label} {i + first}: {e}") from e


def element_matrix(mass: float, damping: float, omega2: float, h: float, order: int = 1) -> FloatArray:
    """The 2x2 element matrix of paper Eq. 8 (with Eq. 8's damping sign, not Table 2's); for
    ``order`` 2 or 3 with the element's interior nodes condensed, as the solver's rows take it."""
    m = as_float("mass", mass, positive=True)
    c = as_float("damping", damping)
    k = as_float("omega2", omega2)
    h = as_float("h", h, positive=True)
    return np.array(_core.element_matrix(mass=m, damping=c, omega2=k, h=h, order=order))


def node_times(t1: float, t2: float, n: int, nodes: FloatArray | None = None) -> FloatArray:
    """Node times of the mesh: ``nodes`` if given, else ``n`` equal elements on ``[t1, t2]``
    (the same formula as the Rust core's uniform mesh)."""
    if nodes is not None:
        return nodes
    # t1 + (t2 - t1) * (i / n) in one parallel pass of the core (the last node exactly t2).
    return _core.node_times(t1=float(t1), t2=float(t2), n_elements=int(n))


def _mesh_warning(rate: float, h_max: float, label: str) -> str | None:
    if rate * h_max > COARSE_MESH:
        return (
            f"{label}mesh too coarse for the mode: fastest rate * h = {rate * h_max:.3g} > {COARSE_MESH} "
            f"(rate {rate:.4g} 1/s, h {h_max:.3g} s); use more elements"
        )
    return None


def _condition_warning(cond: float, m: float, c: float, k: float, t1: float, t2: float, label: str) -> str | None:
    if not cond > ILL_CONDITIONED:
        return None
    wd2 = k / m - (c / (2.0 * m)) ** 2
    hint = ""
    if wd2 > 0:
        hint = f"; omega_d*(t2-t1)/pi = {math.sqrt(wd2) * (t2 - t1) / math.pi:.9g} is close to an integer"
    return f"{label}two-point problem nearly singular: condition estimate {cond:.3g}{hint}"


def _singular_message(err: BaseException, m: float, c: float, k: float, t1: float, t2: float) -> str:
    wd2 = k / m - (c / (2.0 * m)) ** 2
    extra = ""
    if wd2 > 0:
        extra = (
            f" (omega_d*(t2-t1)/pi = {math.sqrt(wd2) * (t2 - t1) / math.pi:.12g}: the horizon is a multiple of "
            "half the damped period, so the boundary values do not determine the solution)"
        )
    return f"{err}{extra}"


# --- load forms: nodal values, or values at the Gauss points of every element -------------


@dataclass(frozen=True)
class GaussPointLoad:
    """A load given at the ``order + 1`` Gauss-Legendre points of every element
    (:func:`gauss_times`), integrated exactly by that rule against the element's basis
    (interior-node moments of ``order`` 2 and 3 included), exact for polynomial loads of degree
    ``<= order + 1``. ``gauss`` has shape ``(n_elements, order + 1)`` (one system) or
    ``(n_systems, n_elements, order + 1)`` (a batch); ``nodal`` holds the load at the nodes,
    used only in the acceleration recovered from the equation (required unless
    ``derivatives="none"``)."""

    gauss: np.ndarray
    nodal: np.ndarray | None = None


@dataclass(frozen=True)
class FiniteGaussPointLoad(GaussPointLoad):
    """A :class:`GaussPointLoad` whose values the caller has already found finite (the modal
    loads of ``forced_response``, from superpositions that report it): not scanned again before
    the core. The core names a non-finite value all the same: it scans the values first where
    its solve would not read them all, else when the solve fails (an initial value problem reads
    every value, and one that is not finite makes the solution so)."""


@dataclass(frozen=True)
class InputLoad:
    """A load given as ``w`` inputs per point through a fixed matrix, ``f(t) = weights @ u(t)``:
    ``weights`` of shape ``(n_dof, w)`` (:func:`~tractor_fem.solve_coupled`; for
    :func:`solve_modal_batch`, ``(n_systems, w)``: one row per system), ``gauss`` the inputs at the Gauss points of every
    element (:func:`~tractor_fem.galerkin.gauss_times`), shape ``(n_elements, order + 1, w)``,
    or as a sequence of ``w`` arrays, one per input, each of ``n_elements * (order + 1)``
    values (element-major; read in place, never put side by side), and for the accelerations
    (required unless ``derivatives="none"``) either ``nodal``, the load itself at the nodes,
    ``(n_nodes, n_dof)``, or ``nodal_inputs``, the inputs at the nodes as a sequence of ``w``
    arrays of ``n_nodes`` values each (the core forms ``weights @ u`` there). A ground input
    ``u = (z, z')`` with weights ``[K r, B r]`` is one: the core forms the load inside its march
    and its recovery, so the ``n_dof`` values per point are never stored."""

    weights: np.ndarray
    gauss: np.ndarray | Sequence[np.ndarray]
    nodal: np.ndarray | None = None
    nodal_inputs: Sequence[np.ndarray] | None = None


def input_values(name: str, value: Any) -> FloatArray:
    """A field of an :class:`InputLoad` as a float64 array (read in place when it is one), or a
    one-line ``TypeError`` naming ``name`` for values that are not real numbers (bool, complex,
    strings, objects)."""
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name}: expected real numbers") from None
    if arr.dtype == bool or not np.issubdtype(arr.dtype, np.number) or np.iscomplexobj(arr):
        raise TypeError(f"{name}: expected real numbers, got dtype {arr.dtype}")
    return np.asarray(arr, dtype=np.float64)


def nodal_input_rows(load: InputLoad, n: int, w: int) -> list[FloatArray]:
    """An :class:`InputLoad`'s inputs at the nodes, one flat array per input (read in place when
    contiguous float64). Their finiteness is the core's when it forms the accelerations: a
    non-finite input makes its node's accelerations so, and the core then names it ("load:
    input j at node k is not finite"); :func:`~tractor_fem.solve_coupled` and :func:`solve_modal_batch` check them
    themselves otherwise."""
    if load.nodal is not None:
        raise ValueError("load: InputLoad takes nodal or nodal_inputs, not both")
    given = load.nodal_inputs
    if isinstance(given, (np.ndarray, str, bytes)) or not isinstance(given, Sequence):
        raise TypeError(f"load: InputLoad.nodal_inputs must be a sequence of {w} arrays (one per input)")
    if len(given) != w:
        raise ValueError(f"load: InputLoad.nodal_inputs: {w} inputs (weights columns) but {len(given)} arrays")
    rows = []
    for j, u in enumerate(given):
        arr = input_values(f"load: InputLoad.nodal_inputs[{j}]", u)
        if arr.shape != (n + 1,):
            raise ValueError(f"load: InputLoad.nodal_inputs[{j}]: {n + 1} values expected (one per node), got shape {arr.shape}")
        rows.append(np.ascontiguousarray(arr, dtype=np.float64))
    return rows


def gauss_input_planes(load: InputLoad, n: int, order: int, w: int) -> list[FloatArray]:
    """An :class:`InputLoad`'s ``gauss`` given as a sequence of ``w`` arrays, one flat array per
    input (read in place when contiguous float64), each of ``n * (order + 1)`` values. Their
    finiteness is the core's: scanned in parallel (an initial value problem's only when its
    solution is not finite), "load: input j at Gauss point k of element e is not finite"."""
    assert isinstance(load.gauss, (list, tuple))
    out = [np.ascontiguousarray(input_values(f"load: InputLoad.gauss[{j}]", p)).reshape(-1) for j, p in enumerate(load.gauss)]
    if len(out) != w:
        raise ValueError(f"load: InputLoad.gauss: {w} inputs (weights columns) but {len(out)} arrays")
    for j, p in enumerate(out):
        if p.size != n * (order + 1):
            raise ValueError(f"load: InputLoad.gauss[{j}]: {n * (order + 1)} values expected (order={order}), got {p.size}")
    return out


def unit_gauss_rule(points: int) -> tuple[FloatArray, FloatArray]:
    """The ``points``-point Gauss-Legendre rule on [0, 1]: fractions of an element, weights
    summing to 1."""
    s, w = np.polynomial.legendre.leggauss(points)
    return np.ascontiguousarray(0.5 * (s + 1.0)), 0.5 * w


def gauss_times(t: np.ndarray, order: int) -> np.ndarray:
    """Times (s) of the ``order + 1`` Gauss-Legendre points in every element of the node times
    ``t``, shape ``(len(t) - 1, order + 1)`` (element-major, increasing): the points at which
    the Gauss-point load form is given."""
    fractions, _ = unit_gauss_rule(order + 1)
    t = np.ascontiguousarray(t, dtype=np.float64).reshape(-1)
    # t[:-1] + h * c for every fraction c, in one parallel pass of the core.
    out = _core.gauss_times(t=t, fractions=fractions)
    return out.reshape(max(t.size - 1, 0), fractions.size)


#: Gauss points per smooth piece of an element that holds a kink of its input
#: (:func:`kink_free_gauss_values`): exact for the piece's polynomials up to degree 19 times the
#: element's of degree 3, and for a half sine over a whole piece to about 1e-9.
KINK_POINTS = 10


def kink_free_gauss_values(
    name: str,
    f: Callable[[np.ndarray], Any],
    t: FloatArray,
    kinks: FloatArray,
    order: int,
    values: FloatArray,
    *,
    check_finite: bool = False,
) -> None:
    """Replace, in ``values`` (``f`` at the ``order + 1`` Gauss points of every element of the
    node times ``t``, element-major, as :func:`gauss_times` puts them: one value per point, or a
    row of ``values.shape[1]`` as a load's ``f(t) -> (len(t), n_dof)``), those of each element
    with a kink of ``f`` inside (a time of ``kinks`` where ``f`` or a derivative jumps: a bump's
    edge, where the ground velocity does) by the values whose Gauss rule gives the element's
    exact moments of ``f`` against every polynomial of degree ``order``: ``g_k = int l_k f / w_k``,
    ``l_k`` the Lagrange polynomials on the Gauss points and ``w_k`` their weights, each integral
    taken piece by piece between the kinks with :data:`KINK_POINTS` Gauss points. The element's
    load vector is then that of ``f`` itself, so the nodal values keep their order of
    convergence (the Gauss rule across a jump in ``f`` errs by O(h) in one element, and so did
    the nodes, at any order). ``f`` is evaluated once more, at every piece's points; its errors
    name ``name`` (and with ``check_finite`` so does a non-finite value). Kinks on a node or
    outside ``t`` change nothing."""
    n = t.size - 1
    q = order + 1
    k = np.asarray(kinks, dtype=np.float64).reshape(-1)
    e = np.searchsorted(t, k, side="right") - 1
    inside = (e >= 0) & (e < n)
    k, e = k[inside], e[inside]
    inside = (k > t[e]) & (k < t[e + 1])
    k, e = k[inside], e[inside]
    if k.size == 0:
        return
    elems = np.unique(e)
    h = t[elems + 1] - t[elems]
    # The pieces of each element: its ends and its kinks, as fractions of the element, sorted.
    slot = np.searchsorted(elems, e)
    owner = np.concatenate([np.arange(elems.size), np.arange(elems.size), slot])
    cut = np.concatenate([np.zeros(elems.size), np.ones(elems.size), np.clip((k - t[e]) / h[slot], 0.0, 1.0)])
    by = np.lexsort((cut, owner))
    owner, cut = owner[by], cut[by]
    same = owner[1:] == owner[:-1]
    piece_of, lo, hi = owner[:-1][same], cut[:-1][same], cut[1:][same]
    s, w = unit_gauss_rule(q)
    xs, xw = unit_gauss_rule(KINK_POINTS)
    u = lo[:, None] + (hi - lo)[:, None] * xs[None, :]  # (pieces, KINK_POINTS), fractions of the element
    times = (t[elems][piece_of][:, None] + h[piece_of][:, None] * u).reshape(-1)
    cols = values.size // (n * q)
    shape = (times.size,) if values.ndim == 1 else (times.size, cols)
    fu = evaluate_load(name, f, times, shape, check_finite=check_finite).reshape(*u.shape, cols)
    # l_k(u) on the Gauss points s
    basis = np.ones((q, *u.shape))
    for i in range(q):
        for j in range(q):
            if j != i:
                basis[i] *= (u - s[j]) / (s[i] - s[j])
    moments = np.zeros((elems.size, q, cols))
    np.add.at(moments, piece_of, ((hi - lo)[:, None, None] * np.einsum("kpm,m,pmc->pkc", basis, xw, fu)))
    values.reshape(n, q, cols)[elems] = moments / w[None, :, None]


def _called(name: str, f: Callable[..., Any], args: tuple[Any, ...], expected: str) -> tuple[Any, np.ndarray]:
    """``f(*args)`` and it as an array, or the one-line error naming ``name``: ``ValueError``
    with the callable's own exception (chained), ``TypeError`` ``expected`` when its result is
    no array."""
    try:
        out = f(*args)
    except Exception as exc:
        raise ValueError(f"{name}: the callable raised {type(exc).__name__}: {exc}") from exc
    try:
        return out, np.asarray(out)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name}: {expected}, got {type(out).__name__}") from exc


def input_kinks(name: str, value: Any, t: FloatArray) -> FloatArray:
    """The times inside the mesh ``t`` (strictly between its ends) where the input ``value`` (a
    ground input or a load callable) says it has a kink: its optional ``kinks(t1, t2)`` (see
    :class:`~tractor_fem.road.GroundInput`), as a float64 copy; none without one. Its errors
    name ``name.kinks``."""
    kinks = getattr(value, "kinks", None)
    if kinks is None:
        return np.zeros(0)
    if not callable(kinks):
        raise TypeError(f"{name}.kinks: expected a method kinks(t1, t2) -> times (s), got {type(kinks).__name__}")
    expected = "expected a 1-D sequence of times in s"
    raw, arr = _called(f"{name}.kinks", kinks, (float(t[0]), float(t[-1])), expected)
    if arr.dtype.kind not in "iuf" or arr.ndim > 1:  # None, strings, bools, complex numbers, a table
        what = type(raw).__name__ if arr.dtype.kind == "O" else f"dtype {arr.dtype}, shape {arr.shape}"
        raise TypeError(f"{name}.kinks: {expected}, got {what}")
    # a copy: the times are read after the input's next calls, which may refill what they view
    out = np.array(arr, dtype=np.float64).reshape(-1)
    if not all_finite(out):
        raise ValueError(f"{name}.kinks: entry {int(np.flatnonzero(~np.isfinite(out))[0])} is not finite")
    inside: FloatArray = out[(out > t[0]) & (out < t[-1])]
    return inside


def evaluate_load(
    name: str, f: Callable[[np.ndarray], Any], t: np.ndarray, shape: tuple[int, ...], *, check_finite: bool = True
) -> np.ndarray:
    """``f(t)`` as a float64 array of ``shape``, finite (or, with ``check_finite=False``, left to
    the caller's :func:`require_finite_values`), or a one-line error naming ``name`` (the
    callable's own exception chained)."""
    times = t.view()
    times.flags.writeable = False  # the package's own mesh: a callable that writes to it is refused
    _, raw = _called(name, f, (times,), "the callable must return real numbers")
    # bools, strings and complex numbers are refused rather than cast (a complex value would
    # lose its imaginary part); Python objects only if each is a real number
    numeric = (np.issubdtype(raw.dtype, np.number) and not np.issubdtype(raw.dtype, np.timedelta64)) or raw.dtype == object
    if raw.dtype == bool or not numeric or np.iscomplexobj(raw):
        raise TypeError(f"{name}: the callable must return real numbers, got dtype {raw.dtype}")
    try:
        arr = np.asarray(raw, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name}: the callable must return real numbers, got dtype {raw.dtype}") from exc
    if arr.shape != shape:
        raise ValueError(f"{name}: the callable returned shape {arr.shape} for {t.size} times, expected {shape}")
    if check_finite:
        require_finite_values(name, arr)
    return arr


def require_finite_values(name: str, arr: np.ndarray) -> None:
    """The one-line error of :func:`evaluate_load` when the values ``arr`` a callable returned
    are not all finite."""
    if not all_finite(arr):
        i = int(np.flatnonzero(~np.isfinite(arr.reshape(-1)))[0])
        raise ValueError(f"{name}: the callable returned a non-finite value (flat entry {i})")


def _gauss_form(name: str, load: GaussPointLoad, count: int | None, n: int, order: int) -> tuple[np.ndarray | None, np.ndarray]:
    """Flat nodal and Gauss arrays of a :class:`GaussPointLoad` for ``count`` systems (None: one).
    Their finiteness is checked here, before any work, unless the caller has
    (:class:`FiniteGaussPointLoad`); the core names a non-finite value too (its own check runs
    only where the solve would not show one)."""
    q = order + 1
    lead = () if count is None else (count,)
    g = np.asarray(load.gauss, dtype=np.float64)
    if g.shape != (*lead, n, q):
        raise ValueError(f"{name}: Gauss-point values of shape {(*lead, n, q)} expected (order={order}), got {g.shape}")
    nodal = None
    if load.nodal is not None:
        nodal = np.asarray(load.nodal, dtype=np.float64)
        if nodal.shape != (*lead, n + 1):
            raise ValueError(f"{name}: nodal values of shape {(*lead, n + 1)} expected, got {nodal.shape}")
        nodal = np.ascontiguousarray(nodal).reshape(-1)
    flat = np.ascontiguousarray(g).reshape(-1)
    if not isinstance(load, FiniteGaussPointLoad):
        for arr in (nodal, flat):
            if arr is not None and not all_finite(arr):
                raise ValueError(f"{name}: entry {int(np.flatnonzero(~np.isfinite(arr))[0])} (flat) is not finite")
    return nodal, flat


def _load_forms(
    name: str, load: Any, t1: float, t2: float, n: int, nodes: np.ndarray | None, order: int, count: int | None
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The (nodal, Gauss) flat arrays handed to the core for ``load`` (array, callable or
    :class:`GaussPointLoad`); ``count`` systems, or one when ``None``."""
    if load is None:
        return None, None
    if isinstance(load, GaussPointLoad):
        return _gauss_form(name, load, count, n, order)
    if callable(load):
        width = () if count is None else (count,)
        # before any is made: the node and Gauss-point times, and the values there
        per_time = 1 + (1 if count is None else count)
        check_memory(f"{name}: n_elements={n}, the callable's times and values", per_time * ((n + 1) + n * (order + 1)))
        t = node_times(t1, t2, n, nodes)
        tg = gauss_times(t, order).reshape(-1)
        kinks = input_kinks(name, load, t)  # first: its call may refill what the others return
        # copies as they are returned: a callable may refill one buffer on every call
        nodal = np.array(evaluate_load(name, load, t, (t.size, *width)))
        gauss = np.array(evaluate_load(name, load, tg, (tg.size, *width)))
        if kinks.size:
            kink_free_gauss_values(name, load, t, kinks, order, gauss, check_finite=True)
        if count is not None:
            nodal, gauss = nodal.T, gauss.T
        return np.ascontiguousarray(nodal).reshape(-1), np.ascontiguousarray(gauss).reshape(-1)
    if count is None:
        return as_vector(name, load, length=n + 1), None
    la = np.asarray(load, dtype=float)
    if la.shape != (count, n + 1):
        raise ValueError(f"{name}: expected shape ({count}, {n + 1}), got {la.shape}")
    return as_vector(name, la.reshape(-1)), None


def solve_modal(
    *,
    omega2: float,
    damping: float = 0.0,
    mass: float = 1.0,
    t_span: Sequence[float] | None = None,
    n_elements: int | None = None,
    nodes: Any = None,
    boundary: Sequence[float] | None = None,
    initial: Sequence[float] | None = None,
    load: Any = None,
    order: int = 1,
    options: SolverOptions | None = None,
    **overrides: Unpack[SolverKnobs],
) -> ModalSolution:
    """Solve ``mass eta'' + damping eta' + omega2 eta = load(t)`` on linear time elements.

    Parameters
    ----------
    omega2 : float
        Modal stiffness per unit modal mass, ``omega^2`` in (rad/s)^2 for unit ``mass``.
    damping : float
        Modal damping ``B_i`` (1/s for unit mass). Negative values are accepted (unstable mode).
    mass : float
        Modal mass (1 for mass-normalised modes, as in the paper).
    t_span : (t1, t2)
        Time window in s. Not needed when ``nodes`` is given.
    n_elements : int
        Number of equal time elements (``nodes`` gives a non-uniform mesh instead).
    nodes : array_like, optional
        Strictly increasing node times (non-uniform mesh).
    boundary : (eta(t1), eta(t2)), optional
        The paper's two-point boundary value problem.
    initial : (eta(t1), eta'(t1)), optional
        The initial value problem. Exactly one of ``boundary`` and ``initial``.
    load : array_like, callable or GaussPointLoad, optional
        Modal force ``F(t)``: its values at the nodes (linear between them: the consistent load
        vector of the piecewise-linear interpolant), or a callable ``f(t) -> array`` evaluated
        at the ``order + 1`` Gauss points of every element (:func:`gauss_times`; exact for
        polynomial loads of degree ``<= order + 1``) and at the nodes (for the acceleration), or
        a :class:`GaussPointLoad`. Zero by default (free vibration). Rust backend for the last
        two. A callable that also has ``kinks(t1, t2)`` (the times where it jumps or bends) is
        integrated exactly over the elements that hold one (:func:`kink_free_gauss_values`).
    order : {1, 2, 3}
        Polynomial degree of the time elements: 1 is the paper's; 2 and 3 converge at the nodes
        as O(h^4) and O(h^6) (Rust backend only).
    options : SolverOptions, optional
        The solver knobs; any of its fields may also be given as a keyword (it wins):

        ``backend`` {"rust", "numpy"}: the Rust core, or the NumPy/LAPACK reference (exact
        only at moderate element counts). ``method`` {"auto", "elimination", "shooting"}:
        two-point problems; ``"auto"`` marches segment by segment (multiple shooting, the
        segments in parallel) in the time direction in which the modes decay, for
        ``omega2 >= 0``; Thomas back substitution loses digits near the zeros of an oscillatory
        mode's pinned solution. Negative ``omega2`` (a growing and a decaying solution) is
        eliminated (Thomas / pivoted), also when ``"shooting"`` is asked for, since marching a
        growing mode is unstable. The result's ``solver`` says what ran. ``pivoting`` {"auto",
        "never"}: row interchanges where (threshold) partial pivoting asks for them, or plain
        Thomas. ``derivatives`` {"auto", "central", "forward", "flux", "none"}: how ``eta_dot``
        and ``eta_ddot`` are recovered (see the module docs). ``check_residual``: compute
        ``scaled_residual`` (one extra pass). ``threads``: threads for the independent segments
        (all available cores by default, capped at them; 1 = the calling thread); the result
        does not depend on it. ``warn``: issue the warnings (they are in ``warnings`` either way).

    Raises
    ------
    SingularSystemError
        The two-point problem is singular (undamped, horizon a multiple of half the period).
    SolutionOverflowError
        The solution does not fit in float64.
    MemoryError
        The arrays cannot fit in the available memory (raised before allocating).
    """
    m = as_float("mass", mass, positive=True)
    c = as_float("damping", damping)
    k = as_float("omega2", omega2)
    p = build_problem(
        "modal", t_span=t_span, n_elements=n_elements, nodes=nodes, boundary=boundary, initial=initial,
        options=options, overrides=overrides, order=order,
    )  # fmt: skip
    n, kind, a, b = p.n_elements, p.kind, float(p.first), float(p.second)
    load_arr, load_gauss = _load_forms("load", load, p.t1, p.t2, n, p.nodes, p.order, None)
    if load_gauss is not None and p.backend != "rust":
        raise ValueError("load: a callable or Gauss-point load needs backend='rust'")
    n_arrays = 1 + (2 if p.derivatives != "none" else 0) + (1 if p.nodes is None else 0) + (2 if kind == "boundary" else 0)
    if p.backend == "numpy":
        n_arrays += 8
    check_memory(f"n_elements={n}", n_arrays * (n + 1))
    p.report_notes()

    notes: list[str] = list(p.notes)
    msg = _mesh_warning(diagnostics.fastest_rate(m, c, k), p.h_max / p.order, "")
    if msg:
        notes.append(msg)
        if p.warn:
            warn_at_caller(msg, CoarseMeshWarning)
    notes += diagnostics.check_modal(
        m, c, k, p.t1, p.t2, n, p.h_max, p.order, kind, warn=p.warn, lengths=p.lengths
    )  # continuous problem, phase drift

    if p.backend == "numpy":
        t = node_times(p.t1, p.t2, n, p.nodes)
        eta = solve_reference(m, c, k, t, kind, a, b, load_arr)
        eta_dot, eta_ddot = _derivatives_numpy(t, eta, m, c, k, load_arr, p.derivatives, b if kind == "initial" else None)
        residual = _reference_residual(m, c, k, t, kind, a, b, load_arr, eta) if p.check_residual else math.nan
        report = ModalReport(solver="lapack_gbsv", scaled_residual=residual, condition_estimate=math.nan)
    else:
        assert isinstance(p.conditions, _core.Conditions) and isinstance(p.core_options, _core.Options)
        try:
            eta, eta_dot, eta_ddot, core_report = _core.solve_modal(
                mass=m, damping=c, omega2=k, mesh=p.mesh, conditions=p.conditions, load=load_arr, order=p.order,
                options=p.core_options, load_gauss=load_gauss,
            )  # fmt: skip
        except SingularSystemError as err:
            raise SingularSystemError(_singular_message(err, m, c, k, p.t1, p.t2)) from None
        report = ModalReport.from_core(core_report)
    msg = _condition_warning(report.condition_estimate, m, c, k, p.t1, p.t2, "")
    if kind == "boundary" and msg is None:
        far = diagnostics.modal_far_sensitivity(m, c, k, p.t2 - p.t1, eta)
        refused = diagnostics.far_refusal(far)
        if refused is not None:
            raise refused
        msg = diagnostics.far_message(far)
    if msg:
        notes.append(msg)
        if p.warn:
            warn_at_caller(msg, IllConditionedWarning)
    return ModalSolution(
        eta=eta,
        eta_dot=eta_dot,
        eta_ddot=eta_ddot,
        problem=kind,
        backend=p.backend,
        solver=report.solver,
        derivatives=p.derivatives,
        scaled_residual=report.scaled_residual,
        condition_estimate=report.condition_estimate,
        interchanges=report.interchanges,
        min_pivot_ratio=report.min_pivot_ratio,
        eliminated_from_end=report.eliminated_from_end,
        warnings=tuple(notes),
        t_span=(p.t1, p.t2),
        nodes=p.nodes,
    )


def three_point_derivative(values: FloatArray, t: FloatArray) -> tuple[FloatArray, FloatArray]:
    """``(slopes, derivative)`` of nodal ``values`` at the node times ``t`` (s): the slope of
    each element of the piecewise-linear interpolant, and the three-point (second-order)
    derivative at the nodes, one-sided at the ends (the slope itself on a single element)."""
    h = np.diff(t)
    slope = np.diff(values) / h
    v = np.empty_like(values)
    if slope.size == 1:
        v[:] = slope[0]
    else:
        hl, hr = h[:-1], h[1:]
        v[1:-1] = (hr * slope[:-1] + hl * slope[1:]) / (hl + hr)
        v[0] = slope[0] - h[0] * (slope[1] - slope[0]) / (h[0] + h[1])
        v[-1] = slope[-1] + h[-1] * (slope[-1] - slope[-2]) / (h[-2] + h[-1])
    return slope, v


def _derivatives_numpy(
    t: FloatArray,
    eta: FloatArray,
    m: float,
    c: float,
    k: float,
    load: FloatArray | None,
    kind: str,
    rate: float | None,
) -> tuple[FloatArray | None, FloatArray | None]:
    if kind == "none":
        return None, None
    if kind == "forward":
        h = np.diff(t)
        v = np.empty_like(eta)
        slope = np.diff(eta) / h
        v[:-1] = slope
        v[-1] = slope[-1]
        acc = np.empty_like(eta)
        acc[:-1] = np.diff(v) / h
        if eta.size > 2:
            acc[-2] = acc[-3]
        acc[-1] = acc[-2]
        return v, acc
    _, v = three_point_derivative(eta, t)
    if rate is not None:
        v[0] = rate
    f: float | FloatArray = 0.0 if load is None else load
    return v, (f - c * v - k * eta) / m


def _reference_residual(
    m: float,
    c: float,
    k: float,
    t: FloatArray,
    kind: str,
    a: float,
    b: float,
    load: FloatArray | None,
    eta: FloatArray,
) -> float:
    """Scaled residual of the standard-form system the reference backend solved."""
    from ._reference import consistent_load, element_terms

    h = np.diff(t)
    k11, k12, k21, k22 = element_terms(m, c, k, h)
    diag = np.zeros(eta.size)
    diag[:-1] += k11
    diag[1:] += k22
    f = consistent_load(t, load)
    ax = diag * eta
    ax[:-1] += k12 * eta[1:]
    ax[1:] += k21 * eta[:-1]
    row_norm = np.abs(diag)
    row_norm[:-1] += np.abs(k12)
    row_norm[1:] += np.abs(k21)
    if kind == "boundary":
        res = (f - ax)[1:-1]
        rows = row_norm[1:-1]
    else:
        res = (f - ax)[:-1]
        res[0] -= m * b
        rows = row_norm[:-1]
    xn = float(np.max(np.abs(eta)))
    r = float(np.max(np.abs(res))) if res.size else 0.0
    if r == 0.0:
        return 0.0
    return r / (max(1.0, float(np.max(rows))) * xn * np.finfo(float).eps)


def _per_system(name: str, value: Any, count: int) -> FloatArray:
    """One value per system: a scalar is repeated, an array must have ``count`` entries."""
    arr = as_vector(name, np.atleast_1d(value), check_finite=False)
    if arr.size == 1:
        return np.full(count, arr[0])
    if arr.size != count:
        raise ValueError(f"{name}: expected one value or {count} (one per system, like omega2), got {arr.size}")
    return arr.copy()


def _modal_input_load(
    load: InputLoad, n: int, order: int, count: int, accelerations: bool
) -> tuple[list[FloatArray], list[FloatArray] | None, FloatArray]:
    """The Gauss-point inputs (one flat array per input), the inputs at the nodes (for the
    accelerations) and the flat ``(count, w)`` weights of an :class:`InputLoad` handed to
    :func:`solve_modal_batch`: the core forms each system's load where it reads it."""
    w = input_values("load: InputLoad.weights", load.weights)
    if w.ndim != 2 or w.shape[0] != count or w.shape[1] == 0:
        raise ValueError(f"load: InputLoad.weights must have shape ({count}, n_inputs) (one row per system), got {w.shape}")
    if not all_finite(w):
        raise ValueError("load: InputLoad.weights must be finite")
    width = w.shape[1]
    if isinstance(load.gauss, (list, tuple)):
        planes = gauss_input_planes(load, n, order, width)
    else:
        gv = input_values("load: InputLoad.gauss", load.gauss)
        if gv.shape != (n, order + 1, width):
            raise ValueError(f"load: InputLoad.gauss of shape {(n, order + 1, width)} expected (order={order}), got {gv.shape}")
        planes = [np.ascontiguousarray(gv[:, :, j]).reshape(-1) for j in range(width)]
    if load.nodal is not None:
        raise ValueError("load: solve_modal_batch takes the inputs at the nodes (InputLoad.nodal_inputs), not nodal")
    if load.nodal_inputs is None:
        if accelerations:
            raise ValueError(
                "load: the accelerations need the inputs at the nodes (InputLoad.nodal_inputs), or derivatives='none'"
            )
        return planes, None, np.ascontiguousarray(w).reshape(-1)
    return planes, nodal_input_rows(load, n, width), np.ascontiguousarray(w).reshape(-1)


def solve_modal_batch(
    *,
    omega2: Any,
    damping: Any = 0.0,
    mass: Any = 1.0,
    t_span: Sequence[float] | None = None,
    n_elements: int | None = None,
    nodes: Any = None,
    boundary: Any = None,
    initial: Any = None,
    boundary_rows: Any = None,
    initial_rows: Any = None,
    load: Any = None,
    order: int = 1,
    options: SolverOptions | None = None,
    **overrides: Unpack[SolverKnobs],
) -> BatchSolution:
    """Solve many modal equations on one mesh in one call (Rust, in parallel, GIL released).

    ``omega2`` is an array of one value per system; ``damping`` and ``mass`` one value per
    system or a scalar for all. The conditions, exactly one of:

    - ``boundary=(start_values, end_values)`` or ``initial=(values, rates)``: a *tuple* of two
      entries, each a scalar (the same for every system) or one value per system;
    - ``boundary_rows=`` or ``initial_rows=``: an array of shape ``(n_systems, 2)``, one row
      ``(first, second)`` per system.

    A NumPy array, or (with two systems) a list, passed as ``boundary=``/``initial=`` could be
    either form and is refused. ``load``, if given, has shape ``(n_systems, n_nodes)``. The
    solver knobs are those of :func:`solve_modal` (``backend="rust"`` only); ``threads=None``
    uses every available core, ``threads=1`` the calling thread only. A system that fails
    (singular, overflow) does not stop the others: its rows are NaN and its exception is in
    ``errors``. ``load`` may also be a callable ``f(t) -> (len(t), n_systems)``, evaluated at
    the Gauss points of every element and at the nodes (as in :func:`solve_modal`), or a
    :class:`GaussPointLoad` with ``gauss`` of shape ``(n_systems, n_elements, order + 1)``,
    or an :class:`InputLoad` (``weights`` of shape ``(n_systems, w)``, ``gauss`` and
    ``nodal_inputs``: ``w`` inputs shared by every system, e.g. a ground input's ``z`` and
    ``z'`` for every mode of a model): the core forms each system's load from them where it
    reads it, so no load of its own is ever stored.
    """
    k = as_vector("omega2", np.atleast_1d(omega2))
    count = k.size
    c = as_vector("damping", _per_system("damping", damping, count))
    m = as_vector("mass", _per_system("mass", mass, count))
    if np.any(m <= 0):
        raise ValueError(f"mass: must be > 0, got {m[m <= 0][0]}")
    p = build_problem(
        "modal_batch", t_span=t_span, n_elements=n_elements, nodes=nodes, boundary=boundary, initial=initial,
        boundary_rows=boundary_rows, initial_rows=initial_rows, options=options, overrides=overrides, count=count,
        order=order,
    )  # fmt: skip
    n = p.n_elements
    inputs: tuple[list[FloatArray], list[FloatArray] | None, FloatArray] | None = None
    if isinstance(load, InputLoad):
        inputs = _modal_input_load(load, n, p.order, count, p.derivatives != "none")
        load_flat, load_gauss = None, None
    else:
        load_flat, load_gauss = _load_forms("load", load, p.t1, p.t2, n, p.nodes, p.order, count)
    n_out = 1 + (2 if p.derivatives != "none" else 0)
    check_memory(f"{count} systems x {n + 1} nodes", (n_out + 2) * count * (n + 1))
    p.report_notes()

    all_notes: list[str] = list(p.notes)
    records: list[BatchWarning] = [BatchWarning(None, TractorFemWarning, text) for text in p.notes]
    per_system: list[list[str]] = [[] for _ in range(count)]

    def note(i: int, msg: str, category: type[Warning]) -> None:
        per_system[i].append(msg)
        all_notes.append(f"system {i}: {msg}")
        records.append(BatchWarning(i, category, msg))
        if p.warn:
            warn_at_caller(f"system {i}: {msg}", category)

    for i in range(count):
        msg = _mesh_warning(diagnostics.fastest_rate(m[i], c[i], k[i]), p.h_max / p.order, "")
        if msg:
            note(i, msg, CoarseMeshWarning)
    singular: list[TractorFemError | None] = []  # continuous problem, phase drift, unstable elements
    for i, (err, found) in enumerate(diagnostics.check_modal_batch(m, c, k, p.t1, p.t2, n, p.h_max, p.order, p.kind, p.lengths)):
        for category, text in found:
            note(i, text, category)
        singular.append(err)
    assert isinstance(p.conditions, _core.ArrayConditions) and isinstance(p.core_options, _core.Options)
    eta, v, acc, results = _core.solve_modal_batch(
        mass=m, damping=c, omega2=k, mesh=p.mesh, conditions=p.conditions, load=load_flat, order=p.order,
        options=p.core_options, load_gauss=load_gauss,
        load_inputs_gauss=None if inputs is None else inputs[0],
        load_inputs_nodal=None if inputs is None else inputs[1],
        load_weights=None if inputs is None else inputs[2],
    )  # fmt: skip
    shape = (count, n + 1)
    reports: list[ModalReport | None] = []
    errors: list[BaseException | None] = []
    for i, r in enumerate(results):
        if isinstance(r, BaseException) or singular[i] is not None:
            if isinstance(r, SingularSystemError):
                r = SingularSystemError(_singular_message(r, m[i], c[i], k[i], p.t1, p.t2))
            refused = singular[i]  # diagnostics: a singular continuous problem is refused
            reports.append(None)
            errors.append(refused if refused is not None else r if isinstance(r, BaseException) else None)
        else:
            msg = _condition_warning(r.condition_estimate, m[i], c[i], k[i], p.t1, p.t2, "")
            if p.kind == "boundary" and msg is None:
                row = eta.reshape(shape)[i]
                far = diagnostics.modal_far_sensitivity(m[i], c[i], k[i], p.t2 - p.t1, row)
                refused_far = diagnostics.far_refusal(far)
                if refused_far is not None:
                    reports.append(None)
                    errors.append(refused_far)
                    continue
                msg = diagnostics.far_message(far)
            if msg:
                note(i, msg, IllConditionedWarning)
            reports.append(ModalReport.from_core(r, per_system[i]))
            errors.append(None)
    for arr in (x for x in (eta, v, acc) if x is not None):  # diagnostics: rows of refused systems are NaN
        arr.reshape(shape)[np.array([e is not None for e in errors], dtype=bool)] = np.nan
    return BatchSolution(
        t_span=(p.t1, p.t2),
        nodes=p.nodes,
        eta=eta.reshape(shape),
        eta_dot=None if v is None else v.reshape(shape),
        eta_ddot=None if acc is None else acc.reshape(shape),
        problem=p.kind,
        reports=tuple(reports),
        errors=tuple(errors),
        warnings=tuple(all_notes),
        records=tuple(records),
    )
