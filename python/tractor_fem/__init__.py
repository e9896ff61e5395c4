"""tractor_fem: modal analysis and Galerkin-in-time finite elements for the vibration of
vehicle suspensions, starting from the farm-tractor model of Shamshiri & Wan Ismail (2014).

The pipeline, one module per step (``ARCHITECTURE.md`` has the whole map):

1. ``model``      -- :class:`SuspensionModel` (mass, damping, stiffness matrices); ``seat`` adds
   a suspended seat
2. ``modal``      -- :func:`modal_analysis` (frequencies, modes, modal damping)
3. ``galerkin``   -- :func:`solve_modal`, :func:`solve_modal_batch` (Rust core; ``problem`` builds
   the typed problem they hand over), ``coupled`` -- the physical equations without decoupling,
   ``whole_domain`` -- the paper's polynomial Galerkin (Table 1)
4. ``response``   -- :func:`free_response` (back to physical coordinates); inputs from ``road``;
   ``frequency`` -- :func:`frequency_response` (exact transfer functions)
5. outputs: ``lyapunov`` (:func:`stability`), ``comfort`` (ISO 2631-1), ``extremes`` (the expected
   MTVV and travel peak), ``plots``, ``config``,
   ``cli``; ``sweep`` -- :func:`sweep` (parameter studies, locally or on a Dask cluster)
"""

from __future__ import annotations

from . import comfort, extremes, ride, road, seat
from ._version import __version__ as __version__
from .comfort import (
    DailyExposure,
    ExposureLimits,
    MetricAccumulator,
    RideMetrics,
    combined_exposure,
    daily_exposure,
    ride_metrics,
    weighting,
)
from .coupled import CoupledBatchSolution, CoupledReport, CoupledSolution, solve_coupled, solve_coupled_batch
from .decoupling import DecouplingComparison, compare_decoupling
from .errors import (
    CoarseMeshWarning,
    ConfigError,
    DecouplingWarning,
    ExcitationWarning,
    IllConditionedWarning,
    ShortRoadWarning,
    SingularSystemError,
    SolutionOverflowError,
    TractorFemError,
    TractorFemWarning,
    UnstableMeshError,
)
from .frequency import FrequencyResponse, frequency_response, response_psd, steady_state
from .galerkin import BatchSolution, GaussPointLoad, ModalReport, ModalSolution, element_matrix, solve_modal, solve_modal_batch
from .linalg import TridiagonalSolution, solve_tridiagonal
from .lyapunov import StabilityResult, stability
from .modal import ModalAnalysis, modal_analysis
from .model import SuspensionModel
from .problem import SolverOptions
from .response import FreeResponse, Response, forced_response, free_response
from .road import GroundInput, Road
from .seat import SeatParameters, add_seat
from .sweep import (
    StreamedSweep,
    SweepEstimate,
    SweepExecution,
    SweepInterrupted,
    SweepOptions,
    SweepResult,
    SweepWarning,
    estimate_sweep,
    stream_sweep,
    sweep,
)
from .whole_domain import WholeDomainSolution, solve_whole_domain

__all__ = [
    # 1. model
    "SeatParameters",
    "SuspensionModel",
    "add_seat",
    "seat",
    # 2. modal analysis
    "ModalAnalysis",
    "modal_analysis",
    # 3. time integration of the modal (and coupled) equations
    "BatchSolution",
    "CoupledBatchSolution",
    "CoupledReport",
    "CoupledSolution",
    "GaussPointLoad",
    "ModalReport",
    "ModalSolution",
    "SolverOptions",
    "TridiagonalSolution",
    "WholeDomainSolution",
    "element_matrix",
    "solve_coupled",
    "solve_coupled_batch",
    "solve_modal",
    "solve_modal_batch",
    "solve_tridiagonal",
    "solve_whole_domain",
    # 4. response in physical coordinates, its inputs, and the frequency domain
    "DecouplingComparison",
    "FreeResponse",
    "FrequencyResponse",
    "GroundInput",
    "Response",
    "Road",
    "compare_decoupling",
    "forced_response",
    "free_response",
    "frequency_response",
    "response_psd",
    "road",
    "steady_state",
    # 5. outputs: stability, ride comfort and exposure
    "DailyExposure",
    "ExposureLimits",
    "MetricAccumulator",
    "RideMetrics",
    "StabilityResult",
    "combined_exposure",
    "comfort",
    "daily_exposure",
    "extremes",
    "ride",
    "ride_metrics",
    "stability",
    "weighting",
    # 6. sweeps
    "StreamedSweep",
    "SweepEstimate",
    "SweepExecution",
    "SweepInterrupted",
    "SweepOptions",
    "SweepResult",
    "SweepWarning",
    "estimate_sweep",
    "stream_sweep",
    "sweep",
    # errors and warnings
    "CoarseMeshWarning",
    "ConfigError",
    "DecouplingWarning",
    "ExcitationWarning",
    "IllConditionedWarning",
    "ShortRoadWarning",
    "SingularSystemError",
    "SolutionOverflowError",
    "TractorFemError",
    "TractorFemWarning",
    "UnstableMeshError",
]
