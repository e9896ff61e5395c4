"""The typed description of a solve that crosses into the Rust core, built here once.

:class:`SolverOptions` holds the solver knobs shared by :func:`~tractor_fem.solve_modal`,
:func:`~tractor_fem.solve_modal_batch`, :func:`~tractor_fem.solve_coupled` and
:func:`~tractor_fem.solve_coupled_batch`; each of them also takes the knobs as keywords
(:class:`SolverKnobs`). :func:`build_problem` validates every argument of a solve (mesh,
conditions, options) in one place and returns a :class:`Problem` holding the ``tractor_fem._core``
objects (``Mesh``, ``Conditions``/``ArrayConditions``, ``Options``/``CoupledOptions``), with
every option string already turned into a core enum: nothing is validated twice.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal, TypedDict

import numpy as np
import numpy.typing as npt

from . import _core
from ._validation import as_coordinates, as_count, as_float, as_span, as_vector, count_text
from .errors import TractorFemWarning, warn_at_caller

__all__ = [
    "Lengths",
    "Problem",
    "SolverKnobs",
    "SolverOptions",
    "available_cores",
    "build_problem",
    "choice",
]

FloatArray = npt.NDArray[np.float64]

#: ``threads=`` above this is refused outright (it would exhaust the process table).
MAX_THREADS = 10_000

_MODAL_METHODS = {
    "auto": _core.Method.AUTO,
    "elimination": _core.Method.ELIMINATION,
    "shooting": _core.Method.SHOOTING,
}
_COUPLED_METHODS = {
    "auto": _core.CoupledMethod.AUTO,
    "shooting": _core.CoupledMethod.SHOOTING,
    "block_thomas": _core.CoupledMethod.BLOCK_THOMAS,
    "sparse_lu": _core.CoupledMethod.SPARSE_LU,
}
_PIVOTING = {"auto": _core.Pivoting.AUTO, "never": _core.Pivoting.NEVER}
_DERIVATIVES = {
    "none": _core.Derivatives.NONE,
    "forward": _core.Derivatives.FORWARD,
    "central": _core.Derivatives.CENTRAL,
    "flux": _core.Derivatives.FLUX,
}
_COUPLED_DERIVATIVES = ("central", "flux", "forward", "none")
_BACKENDS = ("rust", "numpy")
_KINDS = {
    "boundary": _core.ConditionKind.BOUNDARY,
    "initial": _core.ConditionKind.INITIAL,
}


class SolverKnobs(TypedDict, total=False):
    """The fields of :class:`SolverOptions`, as keyword arguments of the solve functions."""

    method: str
    pivoting: str
    derivatives: str
    check_residual: bool
    threads: int | None
    backend: str
    warn: bool


@dataclass(frozen=True)
class SolverOptions:
    """Solver knobs of the modal and coupled solves.

    ``method``: two-point algorithm (modal: ``"auto"``, ``"elimination"``, ``"shooting"``;
    coupled: ``"auto"``, ``"shooting"``, ``"block_thomas"``, ``"sparse_lu"``). ``pivoting``:
    ``"auto"`` or ``"never"`` (modal elimination). ``derivatives``: ``"auto"``, ``"central"``,
    ``"forward"``, ``"flux"`` (modal) or ``"none"``. ``check_residual``: compute the scaled
    residual. ``threads``: worker threads (``None``: every available core; capped at them).
    ``backend``: ``"rust"`` or ``"numpy"`` (modal single solves). ``warn=False``: no
    ``warnings.warn`` call (the messages are still in the result's ``warnings`` fields; for
    callers in threads, since ``warnings.catch_warnings`` is not thread-safe).
    """

    method: str = "auto"
    pivoting: str = "auto"
    derivatives: str = "auto"
    check_residual: bool = True
    threads: int | None = None
    backend: str = "rust"
    warn: bool = True


_FIELDS = tuple(f.name for f in dataclasses.fields(SolverOptions))


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def choice(name: str, value: object, choices: Mapping[str, Any]) -> Any:
    """``choices[value]``, or a ValueError naming ``name`` and the accepted strings."""
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name}: expected one of {', '.join(map(repr, choices))}, got {value!r}")
    return choices[value]


def _flag(name: str, value: object) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name}: expected True or False, got {type(value).__name__} {value!r}")
    return bool(value)


def _threads(value: object, notes: list[str]) -> int | None:
    """``None`` or a thread count in ``1..available_cores()``; above that, capped with a note."""
    if value is None:
        return None
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"threads: expected an integer or None, got {type(value).__name__} {value!r}")
    n = int(value)
    if n < 1:
        raise ValueError(f"threads: must be >= 1, got {n}")
    if n > MAX_THREADS:
        raise ValueError(f"threads: {n} is not a sensible thread count (at most {MAX_THREADS}; None uses every core)")
    cores = available_cores()
    if n > cores:
        notes.append(f"threads: {n} requested but only {cores} cores are available; using {cores}")
        return cores
    return n


def check_threads(value: object) -> None:
    """Refuse a ``threads=`` that a solve would refuse, for callers that check their arguments
    before any work (its cap to the available cores is the solve's note)."""
    _threads(value, [])


def resolve_options(options: SolverOptions | None, overrides: Mapping[str, object]) -> SolverOptions:
    """``options`` (default :class:`SolverOptions`) with the keyword ``overrides`` applied; an
    unknown keyword is a TypeError naming it."""
    if options is None:
        options = SolverOptions()
    elif not isinstance(options, SolverOptions):
        raise TypeError(f"options: expected a SolverOptions, got {type(options).__name__}")
    unknown = [k for k in overrides if k not in _FIELDS]
    if unknown:
        raise TypeError(f"unexpected keyword argument {unknown[0]!r} (solver options are {', '.join(_FIELDS)})")
    return dataclasses.replace(options, **overrides) if overrides else options  # type: ignore[arg-type]


Shape = Literal["modal", "modal_batch", "coupled", "coupled_batch"]


class Lengths:
    """The element lengths of explicit ``nodes``, sorted once on first use: the mesh that
    :func:`~tractor_fem.diagnostics.mesh_growth` reads for every mode of a problem
    (:attr:`Problem.lengths`)."""

    def __init__(self, nodes: FloatArray, longest: float | None = None) -> None:
        """``longest``: the longest length (s) where the caller has it (a problem's ``h_max``)."""
        self._nodes = nodes
        self._sorted: FloatArray | None = None
        if longest is None:
            longest = float(np.max(np.diff(nodes))) if nodes.size > 1 else 0.0
        self.longest = longest

    def above(self, h: float) -> FloatArray:
        """The lengths longer than ``h`` (s), ascending."""
        if self._sorted is None:
            self._sorted = np.sort(np.diff(self._nodes))
        return self._sorted[np.searchsorted(self._sorted, h, side="right") :]


@dataclass(frozen=True)
class Problem:
    """A validated solve: the core objects plus what the Python layer needs around them.

    ``first``/``second`` are the two condition values (floats for one modal equation, else
    arrays: per system, per coordinate, or ``(count, dof)``). ``derivatives`` is resolved
    (never ``"auto"``). ``notes`` holds the messages of adjustments made (the threads cap).
    """

    shape: Shape
    t1: float
    t2: float
    n_elements: int
    nodes: FloatArray | None
    h_max: float
    kind: str
    first: Any
    second: Any
    count: int
    order: int
    backend: str
    derivatives: str
    check_residual: bool
    threads: int | None
    warn: bool
    conditions: _core.Conditions | _core.ArrayConditions
    core_options: _core.Options | _core.CoupledOptions
    notes: list[str] = field(default_factory=list)

    @property
    def lengths(self) -> Lengths | None:
        """The element lengths of explicit ``nodes`` (None for equal elements)."""
        return None if self.nodes is None else Lengths(self.nodes, self.h_max)

    @property
    def mesh(self) -> _core.Mesh:
        """The core's mesh (built on use, after the caller's memory check: the core refuses
        element counts it cannot index, which would otherwise pre-empt that check's MemoryError)."""
        return _core.Mesh(t1=self.t1, t2=self.t2, n_elements=self.n_elements, nodes=self.nodes)

    def report_notes(self) -> None:
        """Warn (``warn=True``) about the adjustments made while building the problem, at the
        caller's line."""
        if self.warn:
            for note in self.notes:
                warn_at_caller(note, TractorFemWarning)


#: Elements of explicit ``nodes`` this many float64 spacings of their times long or shorter are
#: refused, as the uniform mesh refuses them (:func:`resolve_mesh`).
_UNRESOLVED_SPACINGS = 4.0
#: More elements than a 64-bit index reaches are refused before any arithmetic with the count.
MOST_ELEMENTS = 2**63 - 2


def too_many_elements(n: int) -> str:
    """The refusal of ``n > MOST_ELEMENTS`` elements; a count past float64 by its digits."""
    return f"{count_text(n)} elements are more than any array can index (at most {MOST_ELEMENTS})"


#: Elements shorter than this many spacings of their times are reported (:func:`near_duplicates`).
_NEAR_DUPLICATE_SPACINGS = 2.0**20


def _spacings(t: FloatArray, dt: FloatArray) -> FloatArray:
    """Length of each element in float64 spacings (``eps * max(|t_i|, |t_i+1|)``) of its times."""
    scale = np.maximum(np.abs(t[:-1]), np.abs(t[1:]))
    with np.errstate(divide="ignore"):
        return np.asarray(dt / (np.finfo(float).eps * scale))


def near_duplicates(t: FloatArray) -> str | None:
    """The note on explicit ``nodes`` whose shortest element is only a few float64 spacings of
    its times long (nearly the same time twice, as merging two grids with ``np.unique`` leaves
    them): the solution next to it carries rounding errors up to about ``eps |t| / h``
    relative, far above the discretisation error. None when every element is longer."""
    spacings = _spacings(t, np.diff(t))
    i = int(np.argmin(spacings))
    if not spacings[i] < _NEAR_DUPLICATE_SPACINGS:
        return None
    h = float(t[i + 1] - t[i])
    return (
        f"nodes: element {i} ({t[i]!r} to {t[i + 1]!r} s) is {h:.3g} s long, {spacings[i]:.3g} float64 spacings of its "
        f"times: the solution near it may carry rounding errors up to about {1.0 / spacings[i]:.1g} relative; "
        "merge nearly equal nodes"
    )


def resolve_mesh(t_span: Any, n_elements: Any, nodes: Any, resolve: bool) -> tuple[float, float, int, FloatArray | None]:
    if nodes is not None:
        t = as_vector("nodes", nodes)
        if t.size < 2:
            raise ValueError(f"nodes: need at least 2 node times, got {t.size}")
        dt = np.diff(t)
        if not np.all(dt > 0):
            i = int(np.flatnonzero(~(dt > 0))[0])
            raise ValueError(f"nodes: must be strictly increasing (entries {i} and {i + 1})")
        spacings = _spacings(t, dt)
        if not np.all(spacings > _UNRESOLVED_SPACINGS):
            i = int(np.flatnonzero(~(spacings > _UNRESOLVED_SPACINGS))[0])
            raise ValueError(
                f"nodes: entries {i} and {i + 1} ({t[i]!r}, {t[i + 1]!r}) are {spacings[i]:.3g} float64 spacings apart: "
                "an element that short cannot be resolved; merge them"
            )
        if t_span is not None:
            t1, t2 = as_span("t_span", t_span)
            if (t1, t2) != (t[0], t[-1]):
                raise ValueError(f"t_span: {t_span!r} does not match nodes[0], nodes[-1] = ({t[0]}, {t[-1]})")
        if n_elements is not None and as_count("n_elements", n_elements) != t.size - 1:
            raise ValueError(f"n_elements: {n_elements} does not match len(nodes) - 1 = {t.size - 1}")
        return float(t[0]), float(t[-1]), t.size - 1, t
    if t_span is None:
        raise ValueError("t_span: required (or give nodes=)")
    if n_elements is None:
        raise ValueError("n_elements: required (or give nodes=)")
    t1, t2 = as_span("t_span", t_span)
    n = as_count("n_elements", n_elements)
    if n > MOST_ELEMENTS:
        raise ValueError(f"n_elements: {too_many_elements(n)}")
    h = (t2 - t1) / n
    # (the coupled solves leave this to the core's mesh check, after their memory check)
    if resolve and not h > 4.0 * np.finfo(float).eps * max(abs(t1), abs(t2)):
        raise ValueError(f"n_elements: {n} elements cannot be resolved in float64 on ({t1}, {t2})")
    return t1, t2, n, None


def _which(boundary: Any, initial: Any, rows: Mapping[str, Any], labels: tuple[str, str]) -> tuple[str, Any, bool]:
    given = [(k, v, False) for k, v in (("boundary", boundary), ("initial", initial)) if v is not None]
    given += [(k.removesuffix("_rows"), v, True) for k, v in rows.items() if v is not None]
    if len(given) != 1:
        names = ", ".join([labels[0], labels[1], *(f"{k}=" for k in rows)])
        raise ValueError(f"exactly one of {names} must be given")
    return given[0]


def _pair(name: str, value: Any) -> tuple[Any, Any]:
    try:
        first, second = value
    except (TypeError, ValueError):
        raise TypeError(f"{name}: expected a pair, got {value!r}") from None
    return first, second


def _per_system_pair(name: str, value: Any, count: int) -> tuple[FloatArray, FloatArray]:
    """``(start_values, end_values)`` (or ``(values, rates)``): each a scalar or ``count`` values.
    A NumPy array, or (for two systems) a list, could be per-system rows: refused."""
    rows_hint = f"per-system rows of shape (n_systems, 2) go to {name}_rows="
    if isinstance(value, np.ndarray):
        raise TypeError(
            f"{name}: expected a tuple (first_values, second_values), got an array of shape {value.shape}; {rows_hint}"
        )
    if count == 2 and not isinstance(value, tuple):
        raise TypeError(
            f"{name}: with two systems a {type(value).__name__} could be a pair or two per-system rows; "
            f"pass a tuple (first_values, second_values), or {rows_hint}"
        )
    first, second = _pair(name, value)
    out = []
    for i, part in enumerate((first, second)):
        arr = as_vector(f"{name}[{i}]", np.atleast_1d(part))
        if arr.size == 1 and count != 1:
            arr = np.full(count, arr[0])
        if arr.size != count:
            raise ValueError(f"{name}[{i}]: expected one value or {count} (one per system), got {arr.size}; {rows_hint}")
        out.append(np.ascontiguousarray(arr))
    return out[0], out[1]


def _rows(name: str, value: Any, count: int) -> tuple[FloatArray, FloatArray]:
    arr = np.asarray(value)
    if arr.shape != (count, 2):
        raise ValueError(f"{name}: expected shape ({count}, 2) (one row per system), got {arr.shape}")
    arr = as_vector(name, arr.reshape(-1)).reshape(count, 2)
    return np.ascontiguousarray(arr[:, 0]), np.ascontiguousarray(arr[:, 1])


def build_problem(
    shape: Shape,
    *,
    t_span: Any,
    n_elements: Any,
    nodes: Any = None,
    boundary: Any = None,
    initial: Any = None,
    boundary_rows: Any = None,
    initial_rows: Any = None,
    options: SolverOptions | None = None,
    overrides: Mapping[str, object] | None = None,
    count: int = 1,
    dof: int = 1,
    order: Any = 1,
) -> Problem:
    """Validate the mesh, conditions and options of one solve and build its core objects.

    ``shape`` says what the conditions are: one modal equation (two numbers), a modal batch of
    ``count`` systems, a coupled model of ``dof`` coordinates, or a coupled batch.
    """
    opts = resolve_options(options, overrides or {})
    notes: list[str] = []
    warn = _flag("warn", opts.warn)
    check_residual = _flag("check_residual", opts.check_residual)
    threads = _threads(opts.threads, notes)
    choice("backend", opts.backend, dict.fromkeys(_BACKENDS))
    backend = str(opts.backend)
    if shape != "modal" and backend != "rust":
        raise ValueError(f"backend: {shape.replace('_', ' ')} solves run in the Rust core only (backend='rust')")
    order_n = as_count("order", order)
    if order_n not in (1, 2, 3):
        raise ValueError(f"order: must be 1, 2 or 3, got {order_n}")
    if order_n > 1 and backend != "rust":
        raise ValueError(f"order: the {backend} backend has linear elements only (order=1)")

    t1, t2, n, node_arr = resolve_mesh(t_span, n_elements, nodes, resolve=not shape.startswith("coupled"))
    close = None if node_arr is None else near_duplicates(node_arr)
    if close is not None:
        notes.append(close)
    if shape == "coupled_batch" and node_arr is not None:
        raise ValueError("nodes: the coupled batch solver needs a uniform mesh (give t_span and n_elements)")
    if shape == "coupled_batch" and order_n != 1:
        raise ValueError(f"order: the coupled batch solver has linear elements only (order=1), got {order_n}")
    h_max = (t2 - t1) / n if node_arr is None else float(np.max(np.diff(node_arr)))

    rows = {"boundary_rows": boundary_rows, "initial_rows": initial_rows} if shape == "modal_batch" else {}
    coupled = shape.startswith("coupled")
    labels = (
        ("boundary=(x_a, x_b)", "initial=(x0, v0)") if coupled else ("boundary=(eta(t1), eta(t2))", "initial=(eta(t1), eta'(t1))")
    )
    kind, value, as_rows = _which(boundary, initial, rows, labels)
    conditions: _core.Conditions | _core.ArrayConditions
    first: Any
    second: Any
    if shape == "modal":
        a, b = _pair(kind, value)
        first, second = as_float(f"{kind}[0]", a), as_float(f"{kind}[1]", b)
        conditions = _core.Conditions(kind=_KINDS[kind], first=first, second=second)
    elif shape == "modal_batch":
        first, second = _rows(f"{kind}_rows", value, count) if as_rows else _per_system_pair(kind, value, count)
        conditions = _core.ArrayConditions(kind=_KINDS[kind], first=first, second=second)
    elif shape == "coupled":
        a, b = _pair(kind, value)
        first, second = (
            as_coordinates(f"{kind}[0]", a, dof),
            as_coordinates(f"{kind}[1]", b, dof),
        )
        conditions = _core.ArrayConditions(kind=_KINDS[kind], first=first, second=second)
    else:
        a, b = _pair(kind, value)
        blocks = []
        for i, part in enumerate((a, b)):
            arr = np.asarray(part)
            if arr.ndim != 2 or arr.shape[1] != dof:
                raise ValueError(f"{kind}[{i}]: expected shape (count, {dof}), got {arr.shape}")
            blocks.append(
                np.concatenate([as_coordinates(f"{kind}[{i}][{j}]", r, dof) for j, r in enumerate(arr)])
                if len(arr)
                else np.zeros(0)
            )
        if blocks[0].size != blocks[1].size:
            raise ValueError(
                f"{kind}: both arrays need the same number of rows, got {blocks[0].size // dof} and {blocks[1].size // dof}"
            )
        count = blocks[0].size // dof
        first, second = blocks[0].reshape(count, dof), blocks[1].reshape(count, dof)
        conditions = _core.ArrayConditions(kind=_KINDS[kind], first=blocks[0], second=blocks[1])

    core_options: _core.Options | _core.CoupledOptions
    if coupled:
        method = choice("method", opts.method, _COUPLED_METHODS)
        derivatives = opts.derivatives if opts.derivatives != "auto" else ("central" if order_n == 1 else "flux")
        choice("derivatives", derivatives, dict.fromkeys(_COUPLED_DERIVATIVES))
        choice("pivoting", opts.pivoting, _PIVOTING)
        core_options = _core.CoupledOptions(method=method, check_residual=check_residual, threads=threads)
    else:
        method = choice("method", opts.method, _MODAL_METHODS)
        pivoting = choice("pivoting", opts.pivoting, _PIVOTING)
        derivatives = opts.derivatives if opts.derivatives != "auto" else ("central" if order_n == 1 else "flux")
        core_derivatives = choice("derivatives", derivatives, _DERIVATIVES)
        core_options = _core.Options(
            method=method,
            pivoting=pivoting,
            derivatives=core_derivatives,
            check_residual=check_residual,
            threads=threads,
        )
    return Problem(
        shape=shape,
        t1=t1,
        t2=t2,
        n_elements=n,
        nodes=node_arr,
        h_max=h_max,
        kind=kind,
        first=first,
        second=second,
        count=count,
        order=order_n,
        backend=backend,
        derivatives=str(derivatives),
        check_residual=check_residual,
        threads=threads,
        warn=warn,
        conditions=conditions,
        core_options=core_options,
        notes=notes,
    )
