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

from .coupled import (
    CoupledBatchSolution,
    CoupledSolution,
    DecouplingComparison,
    compare_decoupling,
    solve_coupled,
    solve_coupled_batch,
)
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
from .lyapunov import StabilityResult, stability
from .modal import ModalAnalysis, modal_analysis

# Import order follows the pipeline (each module imports only earlier steps and leaf modules).
from .model import SuspensionModel
from .response import FreeResponse, free_response
from .sweep import SweepExecution, SweepInterrupted, SweepOptions, SweepResult, SweepWarning, sweep
from .whole_domain import WholeDomainSolution, solve_whole_domain

from ._version import __version__ as __version__

__all__ = [
    # 1. model
    "SuspensionModel",
    # 2. modal analysis
    "ModalAnalysis",
    "modal_analysis",
    # 3. time integration of the modal (and coupled) equations
    "BatchSolution",
    "CoupledBatchSolution",
    "CoupledSolution",
    "ModalSolution",
    "TridiagonalSolution",
    "WholeDomainSolution",
    "element_matrix",
    "solve_coupled",
    "solve_coupled_batch",
    "solve_modal",
    "solve_modal_batch",
    "solve_tridiagonal",
    "solve_whole_domain",
    # 4. response in physical coordinates
    "DecouplingComparison",
    "FreeResponse",
    "compare_decoupling",
    "free_response",
    # 5. outputs: stability
    "StabilityResult",
    "stability",
    # 6. sweeps
    "SweepExecution",
    "SweepInterrupted",
    "SweepOptions",
    "SweepResult",
    "SweepWarning",
    "sweep",
    # errors and warnings
    "CoarseMeshWarning",
    "ConfigError",
    "DecouplingWarning",
    "IllConditionedWarning",
    "SingularSystemError",
    "SolutionOverflowError",
    "TractorFemError",
    "TractorFemWarning",
]
