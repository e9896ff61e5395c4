"""tractor_fem: modal analysis and Galerkin-in-time finite elements for the vibration of
vehicle suspensions, starting from the farm-tractor model of Shamshiri & Wan Ismail (2014).

The pipeline, one module per step:

1. ``model``      -- :class:`SuspensionModel` (mass, damping, stiffness matrices)
2. ``modal``      -- :func:`modal_analysis` (frequencies, modes, modal damping)
3. ``galerkin``   -- :func:`solve_modal`, :func:`solve_modal_batch` (Rust core),
   ``whole_domain`` -- the paper's polynomial Galerkin (Table 1)
4. ``response``   -- :func:`free_response` (back to physical coordinates)
5. outputs: ``stability``, ``plots``, ``cli``
"""

from __future__ import annotations

from importlib import import_module
from typing import Any

from .errors import (
    CoarseMeshWarning,
    ConfigError,
    DecouplingWarning,
    IllConditionedWarning,
    SingularSystemError,
    SolutionOverflowError,
    TractorFemError,
    TractorFemWarning,
)
from .galerkin import BatchSolution, ModalSolution, element_matrix, solve_modal, solve_modal_batch
from .linalg import TridiagonalSolution, solve_tridiagonal

__version__ = "0.1.0"

# Names provided by later pipeline modules, imported on first use so that `import tractor_fem`
# stays cheap (matplotlib is only loaded for plots).
_LAZY = {
    "SuspensionModel": "model",
    "ModalAnalysis": "modal",
    "modal_analysis": "modal",
    "WholeDomainSolution": "whole_domain",
    "solve_whole_domain": "whole_domain",
    "FreeResponse": "response",
    "free_response": "response",
    "StabilityResult": "stability",
    "stability": "stability",
}

__all__ = [
    "BatchSolution",
    "CoarseMeshWarning",
    "ConfigError",
    "DecouplingWarning",
    "IllConditionedWarning",
    "ModalSolution",
    "SingularSystemError",
    "SolutionOverflowError",
    "TractorFemError",
    "TractorFemWarning",
    "TridiagonalSolution",
    "element_matrix",
    "solve_modal",
    "solve_modal_batch",
    "solve_tridiagonal",
    *_LAZY,
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        module = import_module(f".{_LAZY[name]}", __name__)
        value = getattr(module, name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'tractor_fem' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
