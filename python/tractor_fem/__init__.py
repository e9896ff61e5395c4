"""tractor_fem: modal analysis and Galerkin-in-time finite elements for the vibration of
vehicle suspensions, starting from the farm-tractor model of Shamshiri & Wan Ismail (2014).

The pipeline, one module per step:

1. ``model``      -- :class:`SuspensionModel` (mass, damping, stiffness matrices)
2. ``modal``      -- :func:`modal_analysis` (frequencies, modes, modal damping)
3. ``galerkin``   -- :func:`solve_modal`, :func:`solve_modal_batch` (Rust core),
   ``whole_domain`` -- the paper's polynomial Galerkin (Table 1)
4. ``response``   -- :func:`free_response` (back to physical coordinates)
5. outputs: ``lyapunov`` (:func:`stability`), ``plots``, ``config``, ``cli``;
   ``sweep`` -- :func:`sweep` (parameter studies, locally or on a Dask cluster)
"""

from __future__ import annotations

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
from .coupled import CoupledBatchSolution, CoupledSolution, solve_coupled, solve_coupled_batch
from .decoupling import DecouplingComparison, compare_decoupling
from .galerkin import BatchSolution, ModalSolution, element_matrix, solve_modal, solve_modal_batch
from .linalg import TridiagonalSolution, solve_tridiagonal

from .lyapunov import StabilityResult, stability
from .modal import ModalAnalysis, modal_analysis
from .model import SuspensionModel
from .response import FreeResponse, GroundInput, Response, forced_response, free_response
from .whole_domain import WholeDomainSolution, solve_whole_domain
from .sweep import SweepInterrupted, SweepResult, SweepWarning, sweep

__version__ = "0.1.0"

__all__ = [
    "BatchSolution",
    "CoarseMeshWarning",
    "ConfigError",
    "CoupledSolution",
    "DecouplingComparison",
    "compare_decoupling",
    "solve_coupled",
    "solve_coupled_batch",
    "CoupledBatchSolution",
    "DecouplingWarning",
    "FreeResponse",
    "GroundInput",
    "Response",
    "forced_response",
    "IllConditionedWarning",
    "ModalAnalysis",
    "ModalSolution",
    "SingularSystemError",
    "SolutionOverflowError",
    "StabilityResult",
    "SweepInterrupted",
    "SweepResult",
    "SweepWarning",
    "SuspensionModel",
    "TractorFemError",
    "TractorFemWarning",
    "TridiagonalSolution",
    "WholeDomainSolution",
    "element_matrix",
    "free_response",
    "modal_analysis",
    "solve_modal",
    "solve_modal_batch",
    "solve_tridiagonal",
    "solve_whole_domain",
    "stability",
    "sweep",
]
