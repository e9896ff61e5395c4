# Type stubs of the private Rust extension (rust/src/py/); checked against the built module by
# `python -m mypy.stubtest tractor_fem._core`. The public API is in tractor_fem/__init__.py.
from typing import ClassVar, TypeAlias, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "ArrayConditions",
    "ConditionKind",
    "Conditions",
    "CoupledMethod",
    "CoupledOptions",
    "CoupledReport",
    "Derivatives",
    "Mesh",
    "Method",
    "ModalReport",
    "Options",
    "Pivoting",
    "TridiagonalMethod",
    "all_finite",
    "deflections",
    "element_matrix",
    "gauss_times",
    "node_times",
    "solve_coupled",
    "solve_coupled_batch",
    "solve_modal",
    "solve_modal_batch",
    "solve_tridiagonal",
    "stack_rows",
    "superpose",
    "superpose_planes",
]

_F: TypeAlias = npt.NDArray[np.float64]

@final
class ConditionKind:
    BOUNDARY: ClassVar[ConditionKind]
    INITIAL: ClassVar[ConditionKind]
    def __eq__(self, value: object, /) -> bool: ...
    def __ne__(self, value: object, /) -> bool: ...

@final
class Method:
    AUTO: ClassVar[Method]
    ELIMINATION: ClassVar[Method]
    SHOOTING: ClassVar[Method]
    def __eq__(self, value: object, /) -> bool: ...
    def __ne__(self, value: object, /) -> bool: ...

@final
class Pivoting:
    AUTO: ClassVar[Pivoting]
    NEVER: ClassVar[Pivoting]
    def __eq__(self, value: object, /) -> bool: ...
    def __ne__(self, value: object, /) -> bool: ...

@final
class Derivatives:
    NONE: ClassVar[Derivatives]
    FORWARD: ClassVar[Derivatives]
    CENTRAL: ClassVar[Derivatives]
    FLUX: ClassVar[Derivatives]
    def __eq__(self, value: object, /) -> bool: ...
    def __ne__(self, value: object, /) -> bool: ...

@final
class CoupledMethod:
    AUTO: ClassVar[CoupledMethod]
    SHOOTING: ClassVar[CoupledMethod]
    BLOCK_THOMAS: ClassVar[CoupledMethod]
    SPARSE_LU: ClassVar[CoupledMethod]
    def __eq__(self, value: object, /) -> bool: ...
    def __ne__(self, value: object, /) -> bool: ...

@final
class TridiagonalMethod:
    AUTO: ClassVar[TridiagonalMethod]
    THOMAS: ClassVar[TridiagonalMethod]
    PIVOTED: ClassVar[TridiagonalMethod]
    def __eq__(self, value: object, /) -> bool: ...
    def __ne__(self, value: object, /) -> bool: ...

@final
class Mesh:
    def __new__(cls, *, t1: float, t2: float, n_elements: int, nodes: _F | None = None) -> Mesh: ...
    @property
    def t1(self) -> float: ...
    @property
    def t2(self) -> float: ...
    @property
    def n_elements(self) -> int: ...
    @property
    def nodes(self) -> _F | None: ...

@final
class Conditions:
    def __new__(cls, *, kind: ConditionKind, first: float, second: float) -> Conditions: ...
    @property
    def kind(self) -> ConditionKind: ...
    @property
    def first(self) -> float: ...
    @property
    def second(self) -> float: ...

@final
class ArrayConditions:
    def __new__(cls, *, kind: ConditionKind, first: _F, second: _F) -> ArrayConditions: ...
    def __len__(self) -> int: ...
    @property
    def kind(self) -> ConditionKind: ...
    @property
    def first(self) -> _F: ...
    @property
    def second(self) -> _F: ...

@final
class Options:
    def __new__(
        cls, *, method: Method, pivoting: Pivoting, derivatives: Derivatives, check_residual: bool, threads: int | None
    ) -> Options: ...
    @property
    def method(self) -> Method: ...
    @property
    def pivoting(self) -> Pivoting: ...
    @property
    def derivatives(self) -> Derivatives: ...
    @property
    def check_residual(self) -> bool: ...
    @property
    def threads(self) -> int | None: ...

@final
class CoupledOptions:
    def __new__(cls, *, method: CoupledMethod, check_residual: bool, threads: int | None) -> CoupledOptions: ...
    @property
    def method(self) -> CoupledMethod: ...
    @property
    def check_residual(self) -> bool: ...
    @property
    def threads(self) -> int | None: ...

@final
class ModalReport:
    @property
    def solver(self) -> str: ...
    @property
    def scaled_residual(self) -> float: ...
    @property
    def condition_estimate(self) -> float: ...
    @property
    def interchanges(self) -> int: ...
    @property
    def min_pivot_ratio(self) -> float: ...
    @property
    def eliminated_from_end(self) -> bool: ...

@final
class CoupledReport:
    @property
    def solver(self) -> str: ...
    @property
    def fell_back(self) -> bool: ...
    @property
    def segments(self) -> int: ...
    @property
    def min_pivot_ratio(self) -> float: ...
    @property
    def scaled_residual(self) -> float: ...
    @property
    def condition_estimate(self) -> float: ...

def solve_modal(
    *,
    mass: float,
    damping: float,
    omega2: float,
    mesh: Mesh,
    conditions: Conditions,
    load: _F | None,
    order: int,
    options: Options,
    load_gauss: _F | None = None,
) -> tuple[_F, _F | None, _F | None, ModalReport]: ...
def solve_modal_batch(
    *,
    mass: _F,
    damping: _F,
    omega2: _F,
    mesh: Mesh,
    conditions: ArrayConditions,
    load: _F | None,
    order: int,
    options: Options,
    load_gauss: _F | None = None,
    load_inputs_gauss: list[_F] | None = None,
    load_inputs_nodal: list[_F] | None = None,
    load_weights: _F | None = None,
) -> tuple[_F, _F | None, _F | None, list[ModalReport | BaseException]]: ...
def solve_coupled(
    *,
    mass: npt.NDArray[np.float64],
    damping: npt.NDArray[np.float64],
    stiffness: npt.NDArray[np.float64],
    mesh: Mesh,
    conditions: ArrayConditions,
    options: CoupledOptions,
    order: int = 1,
    load: _F | None = None,
    load_kind: str = "nodal",
    rates: str = "none",
    force: _F | None = None,
    load_map: _F | None = None,
    load_inputs: list[_F] | None = None,
    force_inputs: list[_F] | None = None,
) -> tuple[_F, CoupledReport, _F | None, _F | None]: ...
def solve_coupled_batch(
    *,
    mass: npt.NDArray[np.float64],
    damping: npt.NDArray[np.float64],
    stiffness: npt.NDArray[np.float64],
    mesh: Mesh,
    conditions: ArrayConditions,
    options: CoupledOptions,
) -> tuple[_F, list[CoupledReport | BaseException]]: ...
def solve_tridiagonal(*, lower: _F, diag: _F, upper: _F, rhs: _F, method: TridiagonalMethod) -> tuple[_F, str, float]: ...
def element_matrix(*, mass: float, damping: float, omega2: float, h: float, order: int = 1) -> list[list[float]]: ...
def superpose(*, a: _F, w: _F, a_transposed: bool) -> tuple[_F, bool]: ...
def superpose_planes(*, planes: list[_F], w: _F) -> tuple[_F, bool]: ...
def node_times(*, t1: float, t2: float, n_elements: int) -> _F: ...
def gauss_times(*, t: _F, fractions: _F) -> _F: ...
def all_finite(*, a: _F) -> bool: ...
def stack_rows(*, inputs: list[_F]) -> tuple[_F, bool]: ...
def deflections(*, x: _F, pairs: list[tuple[int, int]], inputs: _F, contacts: list[tuple[int, int]]) -> tuple[_F, _F]: ...
