"""Cases of a sweep: the grid expanded into parameter dicts, the keys checked against the base
model, and each case built into the modal problem it poses."""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from .._sweep_names import check_aliases, check_parameter, parse_parameter, two_dof_parameters, vector_slot
from .._validation import as_coordinates, as_count, as_float, as_span, one_of
from ..modal import ModalAnalysis, modal_analysis
from ..model import SuspensionModel
from ..problem import SolverOptions
from .metrics import MetricSpec, plain_value

__all__ = [
    "Base",
    "Case",
    "base_values",
    "build_case",
    "check_keys",
    "check_parameter",
    "count_cases",
    "expand_grid",
    "grid_keys",
    "iter_cases",
    "max_elements",
    "take_grid",
    "two_dof_parameters",
]

Grid = Mapping[str, Any] | Sequence[Mapping[str, Any]]
FloatArray = npt.NDArray[np.float64]


def check_keys(keys: Sequence[str], model: SuspensionModel, problem: str) -> None:
    """Every key a parameter of this sweep, and no two keys setting the same quantity."""
    for k in keys:
        check_parameter(k, model, problem)
    check_aliases(list(keys))


def _values(grid: Mapping[str, Any], key: str) -> Sequence[Any]:
    v: Any = grid[key]
    if isinstance(v, (str, bytes, Mapping)) or not isinstance(v, Iterable):
        raise TypeError(f"grid[{key!r}]: expected a sequence of values, got {type(v).__name__}")
    out: Sequence[Any] = v if isinstance(v, Sequence) else list(v)
    if not len(out):
        raise ValueError(f"grid[{key!r}]: no values")
    return out


def take_grid(grid: Grid) -> Grid:
    """``grid`` with each value of a dict read once into a sequence (checked by
    :func:`_values`), the form every later pass reads: a generator or iterator of values is spent
    by its first reading, and each pass over the grid (counting, keys, cases, column types) would
    otherwise see it empty. A list of dicts is returned as it is."""
    if isinstance(grid, Mapping):
        return {k: _values(grid, k) for k in grid}
    return grid


def count_cases(grid: Grid) -> int:
    """The number of cases of ``grid`` without expanding it."""
    if isinstance(grid, Mapping):
        return math.prod(len(_values(grid, k)) for k in grid)
    if isinstance(grid, (str, bytes)) or not isinstance(grid, Sequence):
        raise TypeError(f"grid: expected a dict of name -> values or a list of dicts, got {type(grid).__name__}")
    return len(grid)


def _check_list(grid: Grid) -> Sequence[Mapping[str, Any]]:
    if isinstance(grid, (str, bytes)) or not isinstance(grid, Sequence):
        raise TypeError(f"grid: expected a dict of name -> values or a list of dicts, got {type(grid).__name__}")
    return grid


def grid_keys(grid: Grid) -> tuple[str, ...]:
    """The grid keys: a dict's keys, or every key of a list of dicts in order of first appearance
    (each entry checked to be a dict)."""
    if isinstance(grid, Mapping):
        for k in grid:
            _values(grid, k)
        return tuple(grid)
    seen: dict[str, None] = {}
    for i, case in enumerate(_check_list(grid)):
        if not isinstance(case, Mapping):
            raise TypeError(f"grid[{i}]: expected a dict of name -> value, got {type(case).__name__}")
        seen.update(dict.fromkeys(case))
    return tuple(seen)


def _is_real(x: Any) -> bool:
    """An int or a float (NumPy's are Python's by then, :func:`plain_value`): what a table's
    column holds; a bool, a Fraction or a Decimal is not."""
    return isinstance(x, (int, float)) and not isinstance(x, bool)


#: The grid keys whose values are not numbers, with the type their values take.
_NOT_NUMBERS: dict[str, tuple[type, ...]] = {"decoupling": (str,), "damped": (bool, np.bool_)}


def _grid_value(key: str, where: str, value: Any) -> Any:
    """``value`` of grid key ``key`` for the table (:func:`plain_value`): a str for
    ``decoupling``, a bool for ``damped``, else a real number or a sequence of them (``x0``,
    ``t_span``). A value of another type is refused here, naming its place (``where``), before
    any case runs: as a case it would fail alone, but the table's column could not hold it.
    Values out of range (a negative mass, an unknown decoupling) are the case's own failure, in
    its error column."""
    out = plain_value(value)
    if key in _NOT_NUMBERS:
        if isinstance(out, _NOT_NUMBERS[key]):
            return out
        expected = "a str" if key == "decoupling" else "a bool"
    elif _is_real(out) or (isinstance(out, tuple) and out and all(_is_real(x) for x in out)):
        return out
    else:
        expected = "a real number or a sequence of them"
    shown = f"{type(value).__name__} {value!r}"
    raise TypeError(f"{where}: expected {expected}, got {shown[:80]}")


def iter_cases(grid: Grid) -> Iterator[dict[str, Any]]:
    """The cases one at a time (nothing is held but the grid's own values): a dict's Cartesian
    product in ``itertools.product`` order of its keys (the last key varies fastest), or a list
    of dicts taken as it is. Every value is checked by :func:`_grid_value` before the first case
    is given."""
    if isinstance(grid, Mapping):
        keys = tuple(grid)
        values = [[_grid_value(k, f"grid[{k!r}][{i}]", x) for i, x in enumerate(_values(grid, k))] for k in keys]
        return (dict(zip(keys, combo, strict=True)) for combo in itertools.product(*values))
    cases = _check_list(grid)
    for i, case in enumerate(cases):
        for k, v in case.items():
            _grid_value(k, f"grid[{i}][{k!r}]", v)
    return ({k: plain_value(v) for k, v in case.items()} for case in cases)


def expand_grid(grid: Grid) -> tuple[tuple[str, ...], list[dict[str, Any]]]:
    """The grid keys and the list of cases (see :func:`grid_keys` and :func:`iter_cases`)."""
    grid = take_grid(grid)
    keys = grid_keys(grid)
    return keys, list(iter_cases(grid))


def max_elements(grid: Grid, n_elements: int) -> int:
    """The largest integer ``n_elements`` of any case (the base value where the grid sets none)."""
    found = [n_elements]
    if isinstance(grid, Mapping):
        values: Iterable[Any] = _values(grid, "n_elements") if "n_elements" in grid else ()
    else:
        values = (case.get("n_elements") for case in _check_list(grid))
    found += [int(v) for v in values if isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))]
    return max(found)


@dataclass(frozen=True)
class Base:
    """Everything a worker needs besides the cases (pickled once per chunk)."""

    model: SuspensionModel
    parameters: tuple[str, ...]
    t_span: tuple[float, float]
    n_elements: int
    problem: Literal["boundary", "initial"]
    first: FloatArray
    second: FloatArray
    decoupling: str
    damped: bool
    metrics: tuple[MetricSpec, ...]
    settling_band: float
    keep_histories: bool
    solver: SolverOptions
    #: Check each damped case's decoupling error (:func:`case_decoupling_error`): unless the base
    #: run is damped and its model warned (it has said it for the sweep). An undamped base never
    #: warns, so the cases that the grid makes damped are checked.
    check_decoupling: bool = False


@dataclass(frozen=True)
class Case:
    """One case as modal equations: the model, its modes and the modal conditions."""

    model: SuspensionModel
    modal: ModalAnalysis
    t_span: tuple[float, float]
    n_elements: int
    problem: str
    eta_a: FloatArray
    eta_b: FloatArray
    modal_damping: FloatArray
    decoupling: str
    damped: bool


def base_values(base: Base, keys: Sequence[str]) -> dict[str, Any]:
    """The base scenario's value of each grid key (checked by :func:`check_keys`), as the table
    holds a value (:func:`_grid_value`): what a case of a list of dicts that does not set the key
    runs with (:func:`build_case` leaves that quantity as the base has it), so its column shows
    that rather than a blank."""
    out: dict[str, Any] = {}
    for k in keys:
        par = parse_parameter(k)
        value: Any
        if par.kind == "two_dof":
            value = two_dof_parameters(base.model, k)[k]
        elif par.kind == "matrix":
            value = float(getattr(base.model, par.target)[par.index])
        elif par.kind == "vector":
            vec = (base.first, base.second)[vector_slot(par.target)]
            value = float(vec[par.index[0]]) if par.index else tuple(float(x) for x in vec)
        elif k == "t_span":
            value = tuple(base.t_span)
        elif k == "t_end":
            value = base.t_span[1]
        else:  # n_elements, decoupling, damped
            value = getattr(base, k)
        out[k] = value
    return out


def build_case(base: Base, params: Mapping[str, Any]) -> Case:
    """The base scenario with ``params`` applied (keys checked by :func:`check_keys`)."""
    model = base.model
    parsed = {k: parse_parameter(k) for k in params}
    two = {k: v for k, v in params.items() if parsed[k].kind == "two_dof"}
    if two:
        p = two_dof_parameters(model, next(iter(two)))
        p.update({k: as_float(k, v) for k, v in two.items()})
        model = SuspensionModel.two_dof(**p)
    entries = [(parsed[k], v) for k, v in params.items() if parsed[k].kind == "matrix"]
    if entries:
        mats = {"mass": model.mass.copy(), "damping": model.damping.copy(), "stiffness": model.stiffness.copy()}
        for par, v in entries:
            i, j = par.index
            mats[par.target][i, j] = mats[par.target][j, i] = as_float(par.name, v)
        model = SuspensionModel(**mats, allow_indefinite=model.allow_indefinite)
    t_span = base.t_span
    if "t_span" in params:
        t_span = as_span("t_span", params["t_span"])
    if "t_end" in params:
        t_span = as_span("t_end", (t_span[0], as_float("t_end", params["t_end"])))
    n = as_count("n_elements", params.get("n_elements", base.n_elements))
    decoupling = one_of("decoupling", params.get("decoupling", base.decoupling), ("rayleigh", "diagonal"))
    damped = params.get("damped", base.damped)
    if not isinstance(damped, (bool, np.bool_)):
        raise TypeError(f"damped: expected a bool, got {type(damped).__name__}")
    vecs = [base.first.copy(), base.second.copy()]
    for k, v in params.items():
        par = parsed[k]
        if par.kind == "vector":
            slot = vector_slot(par.target)
            if par.index:
                vecs[slot][par.index[0]] = as_float(k, v)
            else:
                vecs[slot] = as_coordinates(k, v, model.n_dof)
    modal = modal_analysis(model, decoupling=decoupling)
    damping = modal.modal_damping if damped else np.zeros(modal.n_modes)
    return Case(
        model=model,
        modal=modal,
        t_span=t_span,
        n_elements=n,
        problem=base.problem,
        eta_a=modal.to_modal(vecs[0]),
        eta_b=modal.to_modal(vecs[1]),
        modal_damping=np.asarray(damping, dtype=float),
        decoupling=decoupling,
        damped=bool(damped),
    )


def case_decoupling_error(case: Case, level: float) -> float | None:
    """The decoupling error (:meth:`ModalAnalysis.decoupling_error`) of a damped case over its
    horizon where it is above ``level``, else None. Where every mode has ``omega >= 1 / T`` and
    both damping matrices are positive semidefinite, both transitions are contractions in the
    energy norm, so the error is at most ``T ||B_n - B_dec||_2`` (the difference of the
    transitions is the integral of ``exp(A (t - s)) (A - A_dec) exp(A_dec s)``); a case under
    ``level`` by that bound needs no more (an SVD of ``n x n``, against the error's few hundred
    matrix exponentials)."""
    modal = case.modal
    horizon = case.t_span[1] - case.t_span[0]
    exact = np.asarray(modal.generalized_damping, dtype=np.float64)
    dropped = exact - np.diag(np.asarray(modal.modal_damping, dtype=np.float64))
    psd = bool(np.all(np.linalg.eigvalsh(exact) >= 0.0) and np.all(np.asarray(modal.modal_damping) >= 0.0))
    stiff = bool(np.all(np.asarray(modal.omega) >= 1.0 / horizon))
    if psd and stiff and horizon * float(np.linalg.norm(dropped, 2)) <= level:
        return None
    gap = modal.decoupling_error(horizon)
    return gap if gap > level else None
