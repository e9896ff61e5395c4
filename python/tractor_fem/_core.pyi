# Type stubs of the private Rust extension; the public API is in tractor_fem/__init__.py.
from typing import Any

import numpy as np
import numpy.typing as npt

_F = npt.NDArray[np.float64]

def solve_modal(
    mass: float,
    damping: float,
    stiffness: float,
    t0: float,
    t1: float,
    n_elements: int,
    nodes: _F | None,
    kind: str,
    a: float,
    b: float,
    load: _F | None,
    method: str,
    pivoting: str,
    derivatives: str,
    residual: bool,
    threads: int | None = None,
    order: int = 1,
    load_gauss: _F | None = None,
) -> tuple[tuple[_F, _F | None, _F | None], dict[str, Any]]: ...
def solve_modal_batch(
    mass: _F,
    damping: _F,
    stiffness: _F,
    kind: str,
    a: _F,
    b: _F,
    t0: float,
    t1: float,
    n_elements: int,
    nodes: _F | None,
    loads: _F | None,
    method: str,
    pivoting: str,
    derivatives: str,
    residual: bool,
    threads: int | None,
    order: int = 1,
    load_gauss: _F | None = None,
) -> tuple[tuple[_F, _F | None, _F | None], list[dict[str, Any] | BaseException]]: ...
def solve_tridiagonal(lower: _F, diag: _F, upper: _F, rhs: _F, method: str) -> tuple[_F, str, float]: ...
def element_matrix(mass: float, damping: float, stiffness: float, h: float) -> list[list[float]]: ...
def solve_coupled(
    mass: _F,
    damping: _F,
    stiffness: _F,
    dof: int,
    t0: float,
    t1: float,
    n_elements: int,
    kind: str,
    first: _F,
    second: _F,
    method: str,
    residual: bool,
) -> tuple[_F, dict[str, Any]]: ...
def solve_coupled_batch(
    mass: _F,
    damping: _F,
    stiffness: _F,
    dof: int,
    t0: float,
    t1: float,
    n_elements: int,
    kind: str,
    firsts: _F,
    seconds: _F,
    method: str,
    residual: bool,
    threads: int | None,
) -> tuple[_F, list[dict[str, Any] | BaseException]]: ...
