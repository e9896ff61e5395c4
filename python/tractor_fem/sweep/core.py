"""The orchestration of :func:`sweep`: check everything, split the cases into chunks, run them,
collect the rows and assemble the result."""

from __future__ import annotations

import math
import os
import sys
import time
import warnings
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from .._sweep_names import metric_columns
from .._validation import as_coordinates, as_count, as_span, check_memory, one_condition
from ..model import SuspensionModel
from .capture import routing
from .cases import Base, Grid, check_keys, count_cases, expand_grid
from .chunk import ChunkResult
from .metrics import MetricSpec, metric_specs
from .options import SolverOptions, SweepExecution, SweepOptions, as_execution, as_sweep_options
from .results import Row, SweepInterrupted, SweepResult, SweepWarning, assemble
from .runners import Chunk, LocalRunner, Runner, make_runner

__all__ = ["CHUNK_BYTES", "MAX_CHUNK", "estimate_bytes", "sweep"]

#: Upper bound of the modal-solution arrays (bytes) one chunk may hold at once (default chunking).
CHUNK_BYTES = 256 * 2**20
#: Upper bound of the cases in one chunk (default chunking, small meshes).
MAX_CHUNK = 256
#: Bytes a finished row costs while the sweep runs (its dict of Python floats, the grid's case
#: dict, the table's share), per column and per row: an upper bound of tracemalloc's peak per case
#: of a 2-DOF sweep with 17 columns (3.7 kB a case at 400 cases, 2.8 kB at 1,600, against 4.1 kB
#: estimated; tests/test_sweep.py::test_row_memory_estimate_is_an_upper_bound checks it).
ROW_BYTES_PER_COLUMN = 160
ROW_BYTES = 1200


def estimate_bytes(n_cases: int, n_columns: int, history_floats: int = 0) -> int:
    """Memory the finished rows of a sweep take (bytes): ``n_cases`` rows of ``n_columns``
    columns, plus ``history_floats`` float64 per case when the histories are kept."""
    return n_cases * (ROW_BYTES + ROW_BYTES_PER_COLUMN * n_columns + 8 * history_floats)


def _default_chunk(n_cases: int, n_nodes: int, n_modes: int, runner: Runner) -> int:
    per_case = 8 * n_nodes * n_modes * 3  # eta, eta_dot, eta_ddot of every mode
    local = isinstance(runner, LocalRunner)
    workers = runner.workers if local else 1
    size = max(1, min(MAX_CHUNK, CHUNK_BYTES // max(per_case * workers, 1)))
    # enough chunks to keep the workers busy (locally, 4 per thread; on an executor, 16 tasks)
    return min(size, max(1, math.ceil(n_cases / (4 * workers if local else 16))))


def _progress_bar(total: int, enabled: bool) -> Any:
    if not enabled or not sys.stderr.isatty():
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:  # pragma: no cover (tqdm is in the sweep extra)
        return None
    # delay: the bar appears only when the sweep takes longer than a moment.
    return tqdm(total=total, unit="case", desc="sweep", delay=1.0, file=sys.stderr, dynamic_ncols=True)


def _expected_columns(specs: tuple[MetricSpec, ...], n_dof: int) -> int:
    return sum(len(metric_columns(m, n_dof)) if isinstance(m, str) else 1 for _, m in specs)


def sweep(
    grid: Grid,
    *,
    model: SuspensionModel | None = None,
    t_span: Sequence[float],
    n_elements: int,
    boundary: Sequence[Any] | None = None,
    initial: Sequence[Any] | None = None,
    metrics: Any = None,
    options: SweepOptions | SolverOptions | None = None,
    execution: SweepExecution | None = None,
) -> SweepResult:
    """Solve every case of ``grid`` and tabulate its metrics.

    Parameters
    ----------
    grid : dict of name -> values, or list of dicts
        A dict is expanded into its Cartesian product (``itertools.product`` order: the last
        key varies fastest); a list of dicts gives the cases explicitly. Names are listed in the
        package docs (``m1``, ``k1``, ``stiffness[0,1]``, ``t_end``, ``n_elements``, ``x0[0]``,
        ...); two names for one quantity (``stiffness[0,1]`` and ``stiffness[1,0]``, ``x0`` and
        ``x0[0]``, ``t_span`` and ``t_end``, ``k1`` and ``stiffness[0,0]``) are refused.
    model : SuspensionModel, optional
        The base model that the cases vary (default: :meth:`SuspensionModel.paper`).
    t_span, n_elements, boundary, initial
        The base scenario, as in :func:`~tractor_fem.free_response`.
    metrics : names and/or callables, or dict name -> callable, optional
        Default: every built-in metric (see the package docs). A metric may not be named like a
        grid key or ``case``/``error``/``warning``.
    options : SweepOptions or SolverOptions, optional
        Decoupling, damping, the settling band and the solver knobs (:class:`SweepOptions`;
        a :class:`SolverOptions` alone sets only the solver knobs).
    execution : SweepExecution, optional
        Executor, progress bar, chunk size, histories (:class:`SweepExecution`). With no executor
        the chunks run in this process on a pool of ``os.cpu_count() // threads`` threads, one
        chunk per thread at a time: the Rust batch solve and the NumPy superposition and metrics
        both release the GIL, so threads overlap the two, and unlike a process pool nothing is
        pickled or copied. An executor (a Dask client: anything with ``submit``/``gather`` from
        ``distributed``) gets one task per chunk. Results are identical and in grid order
        whatever runs them. The default chunk holds as many cases as fit in ``CHUNK_BYTES`` of
        modal solutions over the chunks in flight (at most ``MAX_CHUNK``, and small enough for
        4 chunks per local thread, or 16 tasks on an executor).

    Returns
    -------
    SweepResult

    Raises
    ------
    MemoryError
        Before any case runs, when the rows of the whole grid (and the histories, if kept)
        cannot fit in the available memory; the message gives the figures.
    SweepInterrupted
        On Ctrl-C; its ``result`` holds the finished cases.
    """
    start = time.perf_counter()
    try:
        import pandas  # noqa: F401  (checked here, used by the result)
    except ImportError:  # pragma: no cover (pandas is in the sweep extra)
        raise ImportError("sweep: needs pandas (pip install 'tractor_fem[sweep]')") from None

    opts = as_sweep_options(options)
    run = as_execution(execution)
    model = SuspensionModel.paper() if model is None else model
    if not isinstance(model, SuspensionModel):
        raise TypeError(f"model: expected a SuspensionModel, got {type(model).__name__}")
    t1, t2 = as_span("t_span", t_span)
    n = as_count("n_elements", n_elements)
    problem, pair = one_condition(boundary, initial)
    try:
        first, second = pair
    except (TypeError, ValueError):
        raise TypeError(f"{problem}: expected a pair of vectors") from None
    first = as_coordinates(f"{problem}[0]", first, model.n_dof)
    second = as_coordinates(f"{problem}[1]", second, model.n_dof)
    # One case of the base scenario must fit (batch rows and the physical response): otherwise
    # every case would fail the same way; refuse before starting.
    check_memory(f"n_elements={n} (one case)", 8 * model.n_dof * (n + 1))
    n_cases = count_cases(grid)
    keys = tuple(grid) if isinstance(grid, Mapping) else expand_grid(grid)[0]
    check_keys(keys, model, problem)
    specs = metric_specs(metrics, keys)
    # The rows of the whole grid must fit too (refused before the grid is even expanded).
    n_columns = len(keys) + _expected_columns(specs, model.n_dof) + 2
    history = (n + 1) * (7 * model.n_dof) if run.keep_histories else 0
    need = estimate_bytes(n_cases, n_columns, history)
    check_memory(f"sweep of {n_cases} cases ({need / max(n_cases, 1) / 1e3:.1f} kB a case for the table)", need // 8)
    keys, cases = expand_grid(grid)
    solver = opts.solver
    threads = 1 if solver.threads is None else as_count("threads", solver.threads)
    runner = make_runner(run.executor, workers=max(1, (os.cpu_count() or 1) // threads))
    base = Base(
        model=model,
        parameters=keys,
        t_span=(t1, t2),
        n_elements=n,
        problem=problem,
        first=first,
        second=second,
        decoupling=opts.decoupling,
        damped=bool(opts.damped),
        metrics=specs,
        settling_band=float(opts.settling_band),
        keep_histories=bool(run.keep_histories),
        derivatives=solver.derivatives,
        check_residual=bool(solver.check_residual),
        threads=threads,
    )
    if run.chunk_size is None:
        n_max = max([n] + [int(c["n_elements"]) for c in cases if isinstance(c.get("n_elements"), (int, np.integer))])
        chunk_size = _default_chunk(len(cases), n_max + 1, model.n_dof, runner)
    else:
        chunk_size = as_count("chunk_size", run.chunk_size)
    indexed = list(enumerate(cases))
    chunks: list[Chunk] = [indexed[i : i + chunk_size] for i in range(0, len(indexed), chunk_size)]

    done: dict[int, Row] = {}
    bar = _progress_bar(len(cases), bool(run.progress))
    status = "complete"

    def collect(results: ChunkResult) -> None:
        for index, row, hist in results:
            done[index] = (row, hist)
        if bar is not None:
            bar.update(len(results))

    try:
        with routing():
            try:
                for _, results in runner.run(base, chunks):
                    collect(results)
            except KeyboardInterrupt:
                status = "interrupted"
                for _, results in runner.interrupt():
                    collect(results)
            finally:
                runner.close()
    finally:
        if bar is not None:
            bar.close()

    result = assemble(
        keys,
        cases,
        done,
        wall=time.perf_counter() - start,
        status=status,
        chunk_size=chunk_size,
        runner=runner.name,
        keep_histories=bool(run.keep_histories),
    )
    warned = result.table[result.table["warning"] != ""]
    if len(warned):
        first_case = warned.index[0]
        warnings.warn(
            f"{len(warned)} of {len(result.table)} cases raised warnings (case {first_case}: {warned['warning'].iloc[0]}); "
            "see the table's 'warning' column",
            SweepWarning,
            stacklevel=2,
        )
    if status == "interrupted":
        raise SweepInterrupted(result)
    return result
