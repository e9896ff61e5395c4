"""The option groups of :func:`~tractor_fem.sweep`: how each case is solved and reduced
(:class:`SweepOptions`, with the solver knobs in the package's
:class:`~tractor_fem.SolverOptions`) and how the sweep is run (:class:`SweepExecution`)."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._validation import as_count, as_float, one_of
from ..problem import SolverOptions, build_problem

__all__ = ["SweepExecution", "SweepOptions", "batch_options"]

#: ``SolverOptions.derivatives`` a sweep accepts (its metrics need the velocities and accelerations).
SWEEP_DERIVATIVES = ("auto", "central", "forward")


@dataclass(frozen=True)
class SweepOptions:
    """How each case is reduced to modal equations and metrics: ``decoupling`` and ``damped`` as
    in :func:`~tractor_fem.free_response` (base values; the grid may vary them),
    ``settling_band`` the band of the ``settling_time`` metric as a fraction of each
    coordinate's peak |x|, in (0, 1); ``solver`` the :class:`~tractor_fem.SolverOptions` of
    every batch solve. In a sweep, ``solver.derivatives`` is ``"auto"`` (= ``"central"``),
    ``"central"`` or ``"forward"``; ``solver.threads=None`` means 1 thread per batch call (the
    local pool or the executor provides the parallelism); ``solver.warn`` is not used (a case's
    warnings go to its ``warning`` column and one summary warning is issued).
    ``check_decoupling``: where the base model's decoupling error is under the level of a
    :class:`~tractor_fem.DecouplingWarning`, or the base run is undamped (``damped=False``: no
    error to warn of, but the grid may make cases damped), each damped case's own is checked (its
    warning column); a case that a cheap bound (``T ||B_n - B_dec||_2``) cannot clear costs one
    :meth:`~tractor_fem.ModalAnalysis.decoupling_error`, a few ms: False skips it."""

    decoupling: str = "rayleigh"
    damped: bool = True
    settling_band: float = 0.02
    solver: SolverOptions = field(default_factory=SolverOptions)
    check_decoupling: bool = True

    def __post_init__(self) -> None:
        one_of("decoupling", self.decoupling, ("rayleigh", "diagonal"))
        _check_bool("damped", self.damped)
        _check_bool("check_decoupling", self.check_decoupling)
        band = as_float("settling_band", self.settling_band)
        if not 0.0 < band < 1.0:
            raise ValueError(f"settling_band: must be in (0, 1), got {band}")
        if not isinstance(self.solver, SolverOptions):
            raise TypeError(f"solver: expected SolverOptions, got {type(self.solver).__name__}")
        one_of("solver.derivatives", self.solver.derivatives, SWEEP_DERIVATIVES)
        # every other knob checked now, by the function the solves use (not at the first case)
        build_problem("modal_batch", t_span=(0.0, 1.0), n_elements=1, initial=(0.0, 0.0), options=batch_options(self.solver))


@dataclass(frozen=True)
class SweepExecution:
    """How the sweep is run.

    ``executor``: ``None`` (a local thread pool), a ``concurrent.futures.Executor`` or a
    ``dask.distributed.Client``; ``progress``: a tqdm bar on a terminal; ``chunk_size``: cases
    per batch call / task (``None``: chosen from the mesh); ``keep_histories``: keep every
    case's :class:`~tractor_fem.FreeResponse` (memory grows with the grid; not with
    :func:`~tractor_fem.stream_sweep`); ``rows_per_group``: rows per Parquet row group / CSV
    append of :func:`~tractor_fem.stream_sweep` (the block of rows it holds before writing)."""

    executor: Any = None
    progress: bool = True
    chunk_size: int | None = None
    keep_histories: bool = False
    rows_per_group: int = 4096

    def __post_init__(self) -> None:
        _check_bool("progress", self.progress)
        _check_bool("keep_histories", self.keep_histories)
        if self.chunk_size is not None:
            as_count("chunk_size", self.chunk_size)
        as_count("rows_per_group", self.rows_per_group)


def as_sweep_options(options: Any) -> SweepOptions:
    """``options=`` of :func:`sweep`: ``None``, a :class:`SweepOptions`, or a
    :class:`SolverOptions` alone (the other fields at their defaults)."""
    if options is None:
        return SweepOptions()
    if isinstance(options, SweepOptions):
        return options
    if isinstance(options, SolverOptions):
        return SweepOptions(solver=options)
    raise TypeError(f"options: expected SweepOptions or SolverOptions, got {type(options).__name__}")


def as_execution(execution: Any) -> SweepExecution:
    if execution is None:
        return SweepExecution()
    if not isinstance(execution, SweepExecution):
        raise TypeError(f"execution: expected SweepExecution, got {type(execution).__name__}")
    return execution


def _check_bool(name: str, flag: object) -> None:
    if not isinstance(flag, (bool, np.bool_)):
        raise TypeError(f"{name}: expected a bool, got {type(flag).__name__}")


def batch_options(solver: SolverOptions) -> SolverOptions:
    """The options of a sweep's batch calls: ``threads=None`` as 1, and ``warn=False`` (the
    warnings come back typed in the batch result and are routed to the cases)."""
    threads = 1 if solver.threads is None else solver.threads
    return dataclasses.replace(solver, threads=threads, warn=False)
