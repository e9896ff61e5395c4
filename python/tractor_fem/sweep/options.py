"""The option groups of :func:`~tractor_fem.sweep`: how each case is solved and reduced
(:class:`SweepOptions`, with the solver knobs in :class:`SolverOptions`) and how the sweep is run
(:class:`SweepExecution`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .._validation import as_count, as_float, one_of

__all__ = ["SolverOptions", "SweepExecution", "SweepOptions"]


@dataclass(frozen=True)
class SolverOptions:
    """The knobs of each batch solve. (Provisional: to be replaced by the package-wide
    ``tractor_fem.SolverOptions`` with the same field names.)

    ``derivatives``: ``"central"`` or ``"forward"`` recovery of the rates; ``check_residual``:
    compute the scaled residual of every modal solve; ``threads``: threads of each batch call
    (``None``: 1, the local pool or the executor providing the parallelism)."""

    derivatives: str = "central"
    check_residual: bool = True
    threads: int | None = None

    def __post_init__(self) -> None:
        one_of("derivatives", self.derivatives, ("central", "forward"))
        _check_bool("check_residual", self.check_residual)
        if self.threads is not None:
            as_count("threads", self.threads)


@dataclass(frozen=True)
class SweepOptions:
    """How each case is reduced to modal equations and metrics: ``decoupling`` and ``damped`` as
    in :func:`~tractor_fem.free_response` (base values; the grid may vary them),
    ``settling_band`` the band of the ``settling_time`` metric as a fraction of each
    coordinate's peak |x|, in (0, 1); ``solver`` the :class:`SolverOptions`."""

    decoupling: str = "rayleigh"
    damped: bool = True
    settling_band: float = 0.02
    solver: SolverOptions = field(default_factory=SolverOptions)

    def __post_init__(self) -> None:
        one_of("decoupling", self.decoupling, ("rayleigh", "diagonal"))
        _check_bool("damped", self.damped)
        band = as_float("settling_band", self.settling_band)
        if not 0.0 < band < 1.0:
            raise ValueError(f"settling_band: must be in (0, 1), got {band}")
        if not isinstance(self.solver, SolverOptions):
            raise TypeError(f"solver: expected SolverOptions, got {type(self.solver).__name__}")


@dataclass(frozen=True)
class SweepExecution:
    """How the sweep is run.

    ``executor``: ``None`` (a local thread pool), a ``concurrent.futures.Executor`` or a
    ``dask.distributed.Client``; ``progress``: a tqdm bar on a terminal; ``chunk_size``: cases
    per batch call / task (``None``: chosen from the mesh); ``keep_histories``: keep every
    case's :class:`~tractor_fem.FreeResponse` (memory grows with the grid)."""

    executor: Any = None
    progress: bool = True
    chunk_size: int | None = None
    keep_histories: bool = False

    def __post_init__(self) -> None:
        _check_bool("progress", self.progress)
        _check_bool("keep_histories", self.keep_histories)
        if self.chunk_size is not None:
            as_count("chunk_size", self.chunk_size)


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
