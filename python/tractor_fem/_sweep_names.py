"""The names a sweep understands: the parameters a case may vary (their grammar, canonical
forms and aliases) and the built-in metrics with the columns they produce.

A leaf module (it imports only :mod:`.model`), shared by :mod:`.sweep` and :mod:`.config`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .model import TWO_DOF_PARAMETERS, SuspensionModel

__all__ = [
    "BUILTIN_METRICS",
    "MODE_METRICS",
    "RESERVED_COLUMNS",
    "Parameter",
    "check_aliases",
    "check_parameter",
    "metric_columns",
    "parse_parameter",
    "two_dof_parameters",
]

#: Names of the built-in metrics, in their default order.
BUILTIN_METRICS = ("frequency_hz", "damping_ratio", "decay_rate", "peak_x", "peak_a", "rms_a", "settling_time")
#: Built-in metrics with one column per mode (the others but ``decay_rate``: one per coordinate).
MODE_METRICS = ("frequency_hz", "damping_ratio")
#: Column names of a sweep table that no metric may take: the index and the status columns.
RESERVED_COLUMNS = ("case", "error", "warning")

_MATRIX = re.compile(r"^(mass|damping|stiffness)\[\s*(\d+)\s*,\s*(\d+)\s*\]$")
_VECTOR = re.compile(r"^(x0|v0|xa|xb)(?:\[\s*(\d+)\s*\])?$")
_OTHER = ("t_end", "t_span", "n_elements", "decoupling", "damped")
_VECTOR_KIND: dict[str, tuple[Literal["boundary", "initial"], int]] = {
    "x0": ("initial", 0),
    "v0": ("initial", 1),
    "xa": ("boundary", 0),
    "xb": ("boundary", 1),
}
#: The matrix each two-DOF parameter is built into.
_TWO_DOF_MATRIX = {"m1": "mass", "m2": "mass", "k1": "stiffness", "k2": "stiffness", "b1": "damping", "b2": "damping"}

ALLOWED = (
    "m1, m2, k1, k2, b1, b2, mass[i,j], damping[i,j], stiffness[i,j], t_end, t_span, n_elements, "
    "x0[i], v0[i] (initial), xa[i], xb[i] (boundary), decoupling, damped"
)


@dataclass(frozen=True)
class Parameter:
    """A parsed grid key. ``kind`` is ``"two_dof"``, ``"matrix"``, ``"vector"`` or ``"other"``;
    ``target`` the quantity it sets (``"stiffness"``, ``"x0"``, ``"t_end"``, ...); ``index`` the
    entry, ``(i, j)`` with ``i <= j`` for a matrix (it sets both), ``(i,)`` for a vector entry,
    ``()`` for the whole quantity; ``problem`` the problem kind a vector applies to."""

    name: str
    kind: Literal["two_dof", "matrix", "vector", "other"]
    target: str
    index: tuple[int, ...] = ()
    problem: Literal["boundary", "initial"] | None = None

    @property
    def canonical(self) -> str:
        """One spelling per quantity set: ``stiffness[0,1]`` for ``stiffness[ 1 , 0 ]``."""
        if self.kind == "matrix":
            return f"{self.target}[{self.index[0]},{self.index[1]}]"
        if self.kind == "vector" and self.index:
            return f"{self.target}[{self.index[0]}]"
        return self.target


def parse_parameter(name: str) -> Parameter:
    """Parse a grid key; ValueError (``grid: NAME: ...``) for a name that is no parameter."""
    if not isinstance(name, str):
        raise TypeError(f"grid: parameter names must be strings, got {name!r}")
    if name in TWO_DOF_PARAMETERS:
        return Parameter(name, "two_dof", name)
    if name in _OTHER:
        return Parameter(name, "other", name)
    m = _MATRIX.match(name)
    if m:
        i, j = sorted((int(m.group(2)), int(m.group(3))))
        return Parameter(name, "matrix", m.group(1), (i, j))
    m = _VECTOR.match(name)
    if m:
        problem, _ = _VECTOR_KIND[m.group(1)]
        index = () if m.group(2) is None else (int(m.group(2)),)
        return Parameter(name, "vector", m.group(1), index, problem)
    raise ValueError(f"grid: {name!r}: unknown parameter (allowed: {ALLOWED})")


def check_parameter(name: str, model: SuspensionModel, problem: str) -> Parameter:
    """The parsed key ``name``; ValueError unless it is a parameter a sweep of ``model`` (a
    ``problem`` = ``"boundary"`` or ``"initial"`` problem) can vary."""
    p = parse_parameter(name)
    if p.kind == "two_dof":
        two_dof_parameters(model, name)
    elif p.kind == "matrix" and max(p.index) >= model.n_dof:
        raise ValueError(f"grid: {name}: index out of range for a {model.n_dof}-DOF model")
    elif p.kind == "vector":
        if p.problem != problem:
            raise ValueError(f"grid: {name}: applies to the {p.problem} problem, but the sweep solves the {problem} problem")
        if p.index and p.index[0] >= model.n_dof:
            raise ValueError(f"grid: {name}: index out of range for a {model.n_dof}-DOF model")
    return p


def two_dof_parameters(model: SuspensionModel, name: str) -> dict[str, float]:
    """m1..b2 of a model with the layout of :meth:`SuspensionModel.two_dof`."""
    m, b, k = model.mass, model.damping, model.stiffness
    if model.n_dof == 2:
        raw = {"m1": m[0, 0], "m2": m[1, 1], "k1": -k[0, 1], "k2": k[0, 0] + k[0, 1], "b1": -b[0, 1], "b2": b[0, 0] + b[0, 1]}
        p = {n: float(v) for n, v in raw.items()}
        layout = (
            (m, np.diag([p["m1"], p["m2"]])),
            (b, np.array([[p["b1"] + p["b2"], -p["b1"]], [-p["b1"], p["b1"]]])),
            (k, np.array([[p["k1"] + p["k2"], -p["k1"]], [-p["k1"], p["k1"]]])),
        )
        if all(np.allclose(x, y, rtol=1e-12, atol=1e-12 * float(np.abs(x).max())) for x, y in layout):
            return p
    raise ValueError(
        f"grid: {name}: the base model does not have the two_dof layout; vary matrix entries such as 'stiffness[0,1]' instead"
    )


def vector_slot(target: str) -> int:
    """0 for the first vector of the condition pair (``x0``, ``xa``), 1 for the second."""
    return _VECTOR_KIND[target][1]


def _overlap(a: Parameter, b: Parameter) -> bool:
    """Whether two parsed keys set (part of) the same quantity."""
    if a.canonical == b.canonical:
        return True
    kinds = {a.kind, b.kind}
    if kinds == {"vector"}:
        return a.target == b.target and (not a.index or not b.index)
    if kinds == {"other"}:
        return {a.target, b.target} == {"t_span", "t_end"}
    if kinds == {"two_dof", "matrix"}:
        two, mat = (a, b) if a.kind == "two_dof" else (b, a)
        return _TWO_DOF_MATRIX[two.target] == mat.target
    return False


def check_aliases(names: tuple[str, ...] | list[str]) -> None:
    """ValueError naming both keys when two grid keys set the same quantity (``stiffness[0,1]``
    and ``stiffness[1,0]``, ``mass[0,0]`` and ``mass[ 0 , 0 ]``, ``x0`` and ``x0[0]``, ``t_span``
    and ``t_end``, ``k1`` and ``stiffness[0,0]``): the table would show one value while the case
    used the other."""
    parsed = [parse_parameter(n) for n in names]
    for i, a in enumerate(parsed):
        for b in parsed[i + 1 :]:
            if _overlap(a, b):
                raise ValueError(f"grid: {a.name!r} and {b.name!r} set the same quantity; give only one of them")


def metric_columns(name: str, n_dof: int) -> tuple[str, ...]:
    """The table columns of the built-in metric ``name`` for a model of ``n_dof`` coordinates
    (as many modes)."""
    if name == "decay_rate":
        return ("decay_rate",)
    return tuple(f"{name}_{i + 1}" for i in range(n_dof))
