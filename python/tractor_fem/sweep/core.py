"""The orchestration of a sweep: check everything, split the cases into chunks, run them, and
either collect the rows into a table (:func:`sweep`) or stream them to files
(:func:`stream_sweep`); :func:`estimate_sweep` gives the cost before either runs."""

from __future__ import annotations

import itertools
import math
import os
import signal
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from .._sweep_names import metric_columns
from .._validation import as_coordinates, as_count, as_span, check_memory, one_condition
from ..errors import DecouplingWarning, warn_at_caller
from ..modal import modal_analysis
from ..model import SuspensionModel
from ..problem import SolverOptions
from ..response import DECOUPLING_WARNING_LEVEL, decoupling_warning_head
from .capture import capture_warnings, routing
from .cases import Base, Grid, base_values, check_keys, count_cases, grid_keys, iter_cases, max_elements, take_grid
from .chunk import ChunkResult, run_chunk
from .estimate import ROW_BYTES, ROW_BYTES_PER_COLUMN, SweepEstimate, case_bytes, estimate_bytes
from .metrics import MetricSpec, metric_specs
from .options import SweepExecution, SweepOptions, as_execution, as_sweep_options, batch_options
from .results import Finished, StreamedSweep, SweepInterrupted, SweepResult, SweepWarning, assemble, summary
from .runners import Chunk, DaskRunner, LocalRunner, Runner, make_runner
from .stream import TableStream, parameter_dtypes, stream_paths

__all__ = [
    "CHUNK_BYTES",
    "MAX_CHUNK",
    "ROW_BYTES",
    "ROW_BYTES_PER_COLUMN",
    "estimate_bytes",
    "estimate_sweep",
    "stream_sweep",
    "sweep",
]

#: Upper bound of the modal-solution arrays (bytes) one chunk may hold at once (default chunking).
CHUNK_BYTES = 256 * 2**20
#: Upper bound of the cases in one chunk (default chunking, small meshes).
MAX_CHUNK = 256
#: A streamed sweep's first block waits for a successful row for at most this many row groups.
HOLD_GROUPS = 4
#: Cases :func:`estimate_sweep` times (the first ones of the grid).
PROBE_CASES = 16
#: The hint of the in-memory refusal.
STREAM_HINT = "stream the rows to a file instead (tractor_fem.stream_sweep, or tractor-fem sweep --stream)"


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


@dataclass(frozen=True)
class _Plan:
    """A checked sweep, not yet run."""

    grid: Grid
    keys: tuple[str, ...]
    base: Base
    n_cases: int
    n_columns: int
    history_floats: int
    case_bytes: int
    chunk_size: int
    runner: Runner
    run: SweepExecution
    #: The base value of each grid key, shown in the table where a case of a list of dicts does
    #: not set the key (:func:`base_values`); empty for a dict grid, whose cases set every key.
    defaults: dict[str, Any]

    @property
    def window(self) -> int:
        """Chunks in flight in a streamed sweep: 2 per local thread, 16 tasks on an executor (or
        2 per thread of a Dask cluster, if more)."""
        if isinstance(self.runner, LocalRunner):
            return 2 * self.runner.workers
        return max(16, 2 * _cluster_threads(self.runner))

    def chunks(self) -> Iterator[Chunk]:
        """The cases in chunks of ``chunk_size``, made as they are taken."""
        cases = enumerate(iter_cases(self.grid))
        while block := list(itertools.islice(cases, self.chunk_size)):
            yield block

    def shown(self, chunk: Chunk) -> Chunk:
        """``chunk`` with the parameters its table rows show (:attr:`defaults` filled in)."""
        if not self.defaults:
            return chunk
        return [(index, {**self.defaults, **params}) for index, params in chunk]


def _cluster_threads(runner: Runner) -> int:
    if isinstance(runner, DaskRunner):
        try:
            return int(sum(runner.executor.nthreads().values()))
        except Exception:  # not a live client: the executor's own parallelism is not known
            return 1
    return 1


def _prepare(
    grid: Grid,
    model: SuspensionModel | None,
    t_span: Sequence[float],
    n_elements: int,
    boundary: Sequence[Any] | None,
    initial: Sequence[Any] | None,
    metrics: Any,
    options: SweepOptions | SolverOptions | None,
    execution: SweepExecution | None,
) -> _Plan:
    """Every check that can be made before the first case, in the order :func:`sweep` documents."""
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
    grid = take_grid(grid)
    n_cases = count_cases(grid)
    keys = grid_keys(grid)
    check_keys(keys, model, problem)
    specs = metric_specs(metrics, keys)
    n_columns = len(keys) + _expected_columns(specs, model.n_dof) + 2
    history = (n + 1) * (7 * model.n_dof) if run.keep_histories else 0
    solver = batch_options(opts.solver)
    assert solver.threads is not None
    runner = make_runner(run.executor, workers=max(1, (os.cpu_count() or 1) // solver.threads))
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
        solver=solver,
        # an undamped base run has no decoupling error to warn of, but the grid may turn damping
        # on: its damped cases are checked one by one then (chunk.run_chunk checks case.damped)
        check_decoupling=bool(opts.check_decoupling)
        and not (bool(opts.damped) and _warn_base_decoupling(model, opts.decoupling, t2 - t1)),
    )
    n_nodes = max_elements(grid, n) + 1
    if run.chunk_size is None:
        chunk_size = _default_chunk(n_cases, n_nodes, model.n_dof, runner)
    else:
        chunk_size = as_count("chunk_size", run.chunk_size)
    return _Plan(
        grid=grid,
        keys=keys,
        base=base,
        n_cases=n_cases,
        n_columns=n_columns,
        history_floats=history,
        case_bytes=case_bytes(n_nodes, model.n_dof, model.n_dof),
        chunk_size=chunk_size,
        runner=runner,
        run=run,
        defaults={} if isinstance(grid, Mapping) else base_values(base, keys),
    )


def _warn_base_decoupling(model: SuspensionModel, decoupling: str, horizon: float) -> bool:
    """One :class:`DecouplingWarning` per sweep where the base model's decoupling error
    (:meth:`ModalAnalysis.decoupling_error` over the base horizon) is above the level of a single
    run: the cases vary the model, but start from it. True if it warned; if not, each case is
    checked (its warning column)."""
    gap = modal_analysis(model, decoupling=decoupling).decoupling_error(horizon)
    if not gap > DECOUPLING_WARNING_LEVEL:
        return False
    other = "diagonal" if decoupling == "rayleigh" else "rayleigh"
    other_gap = modal_analysis(model, decoupling=other).decoupling_error(horizon)
    hint = (
        f"decoupling={other!r} moves it by {100.0 * other_gap:.3g} %"
        if other_gap < gap
        else "tractor_fem.forced_response(..., decoupling='coupled') solves a case exactly"
    )
    warn_at_caller(
        f"{decoupling_warning_head(decoupling, 'the base model')}: over the {horizon:.6g} s "
        f"horizon the decoupled equations can move its motion by {100.0 * gap:.3g} % of its size "
        f"(ModalAnalysis.decoupling_error); {hint}",
        DecouplingWarning,
    )
    return True


def _check_chunks(plan: _Plan) -> None:
    """:func:`sweep`: MemoryError naming ``execution.chunk_size`` when the chunks solved at once
    cannot fit (each holds :func:`case_bytes` a case of the largest mesh while it is solved and
    reduced): a local pool solves one chunk per thread, an executor at least one. Refused only
    where one case a chunk would fit: otherwise the mesh, not the chunk size, is what is too
    large, and the cases of that mesh fail by themselves (their error column). Not on Dask,
    whose workers have memory of their own, nor for a grid of element counts (the chunk's
    meshes are solved one batch at a time). The default chunk is sized to fit already."""
    if plan.run.chunk_size is None or isinstance(plan.runner, DaskRunner) or "n_elements" in plan.keys:
        # a grid of meshes: a chunk solves each mesh as its own batch, so its cases are not all
        # of the largest mesh (a convergence study with one case at 2e7 elements was refused)
        return
    per_chunk = min(plan.chunk_size, plan.n_cases)
    at_once = min(plan.runner.workers, math.ceil(plan.n_cases / plan.chunk_size))
    chunks = f"{at_once} chunk{'s' if at_once > 1 else ''} of {per_chunk} cases"
    what = f"{chunks} solved at once ({plan.case_bytes / 2**20:.1f} MiB a case)"
    try:
        check_memory(what, at_once * per_chunk * plan.case_bytes // 8)
    except MemoryError as exc:
        try:
            check_memory("one case a chunk", min(plan.runner.workers, plan.n_cases) * plan.case_bytes // 8)
        except MemoryError:
            return
        hint = "use a smaller chunk_size, or None to size the chunks from the mesh"
        raise MemoryError(f"execution.chunk_size: {exc}; {hint}") from None


def _stream_bytes(plan: _Plan) -> int:
    in_flight = plan.window * plan.chunk_size
    waiting = (HOLD_GROUPS + 1) * plan.run.rows_per_group + in_flight
    return in_flight * plan.case_bytes + estimate_bytes(waiting, plan.n_columns)


@contextmanager
def _deferred_interrupt() -> Iterator[None]:
    """Ctrl-C inside the block is raised at its end (a block of rows goes to every file or to
    none); outside the main thread a no-op."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
    if caught:
        raise KeyboardInterrupt


def _drive(plan: _Plan, consume: Callable[[Chunk, ChunkResult], None], window: int | None) -> str:
    """Run every chunk, handing each finished one to ``consume``; ``"complete"`` or, after
    Ctrl-C (the finished chunks handed over too), ``"interrupted"``."""
    bar = _progress_bar(plan.n_cases, bool(plan.run.progress))
    status = "complete"
    runner = plan.runner
    try:
        with routing():
            try:
                for chunk, results in runner.run(plan.base, plan.chunks(), window):
                    consume(chunk, results)
                    if bar is not None:
                        bar.update(len(results))
            except KeyboardInterrupt:
                status = "interrupted"
                for chunk, results in runner.interrupt():
                    consume(chunk, results)
            finally:
                runner.close()
    finally:
        if bar is not None:
            bar.close()
    return status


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
        key varies fastest; each key's values any iterable, read once); a list of dicts gives
        the cases explicitly, and a case that does not set a key runs with the base scenario's
        value, which its column shows. Names are listed in the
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
        cannot fit in the available memory; the message gives the figures (and points to
        :func:`stream_sweep`, which writes the rows to a file as they finish). Likewise, naming
        ``execution.chunk_size``, when a given chunk size makes the chunks solved at once (one
        per local thread) too large, where chunks of one case would fit.
    SweepInterrupted
        On Ctrl-C; its ``result`` holds the finished cases.
    """
    start = time.perf_counter()
    plan = _prepare(grid, model, t_span, n_elements, boundary, initial, metrics, options, execution)
    # The rows of the whole grid must fit too (refused before the grid is even expanded).
    need = estimate_bytes(plan.n_cases, plan.n_columns, plan.history_floats)
    try:
        check_memory(
            f"sweep of {plan.n_cases} cases ({need / max(plan.n_cases, 1) / 1e3:.1f} kB a case for the table)", need // 8
        )
    except MemoryError as exc:
        raise MemoryError(f"{exc}; {STREAM_HINT}") from exc
    _check_chunks(plan)
    done: dict[int, Finished] = {}

    def collect(chunk: Chunk, results: ChunkResult) -> None:
        params = dict(plan.shown(chunk))
        for index, row, hist in results:
            done[index] = (params[index], row, hist)

    status = _drive(plan, collect, window=None)
    result = assemble(
        plan.keys,
        plan.n_cases,
        done,
        wall=time.perf_counter() - start,
        status=status,
        chunk_size=plan.chunk_size,
        runner=plan.runner.name,
        keep_histories=bool(plan.run.keep_histories),
    )
    warned = result.table[result.table["warning"] != ""]
    if len(warned):
        warnings.warn(
            summary(len(warned), len(result.table), int(warned.index[0]), warned["warning"].iloc[0]), SweepWarning, stacklevel=2
        )
    if status == "interrupted":
        raise SweepInterrupted(result)
    return result


def stream_sweep(
    grid: Grid,
    to: str | os.PathLike[str] | Sequence[str | os.PathLike[str]],
    *,
    model: SuspensionModel | None = None,
    t_span: Sequence[float],
    n_elements: int,
    boundary: Sequence[Any] | None = None,
    initial: Sequence[Any] | None = None,
    metrics: Any = None,
    options: SweepOptions | SolverOptions | None = None,
    execution: SweepExecution | None = None,
) -> StreamedSweep:
    """:func:`sweep`, with the rows written to the file(s) ``to`` as they finish instead of
    held: memory holds the chunks in flight and one block of ``execution.rows_per_group`` rows,
    whatever the size of the grid (the cases are generated as they are taken).

    ``to`` is a path or a list of paths, ``.parquet`` (one row group per block, through
    ``pyarrow.parquet.ParquetWriter``) and/or ``.csv`` (appended per block; read it back as
    :meth:`SweepResult.to_csv` says). The rows are written in grid order, as :func:`sweep`'s
    table would hold them (the same values, bit for bit); the columns and their types are fixed
    by the first block (see :mod:`tractor_fem.sweep.stream`: integer metric columns are
    float64). Each file is written under a temporary name and renamed into place at the end;
    after Ctrl-C it is renamed to ``STEM.partial.EXT`` (whole row groups: the finished rows) and
    :class:`SweepInterrupted` is raised with the :class:`StreamedSweep` of those files. The
    histories cannot be kept (``execution.keep_histories`` is refused).

    Returns
    -------
    StreamedSweep
        The paths and the counts; the rows stay in the files (:meth:`StreamedSweep.read_table`).

    Raises
    ------
    MemoryError
        Before any case runs, when even the chunks in flight cannot fit.
    SweepInterrupted
        On Ctrl-C.
    """
    start = time.perf_counter()
    paths = stream_paths(to)
    plan = _prepare(grid, model, t_span, n_elements, boundary, initial, metrics, options, execution)
    if plan.run.keep_histories:
        raise ValueError("execution.keep_histories: a streamed sweep keeps no histories (they grow with the grid); use sweep()")
    if any(p.suffix == ".parquet" for p in paths):
        try:
            import pyarrow.parquet  # noqa: F401
        except ImportError:  # pragma: no cover (pyarrow is in the sweep extra)
            raise ImportError("stream_sweep: Parquet needs pyarrow (pip install 'tractor_fem[sweep]')") from None
    need = _stream_bytes(plan)
    check_memory(f"streamed sweep ({plan.window} chunks of {plan.chunk_size} cases in flight)", need // 8)
    rows = plan.run.rows_per_group
    stream = TableStream(paths, plan.keys, parameter_dtypes(plan.keys, plan.grid, plan.defaults), rows, HOLD_GROUPS * rows)
    try:
        stream.open()

        def write(chunk: Chunk, results: ChunkResult) -> None:
            with _deferred_interrupt():
                stream.add(plan.shown(chunk), results)

        status = _drive(plan, write, window=plan.window)
        written = stream.finish(interrupted=status == "interrupted")
    except BaseException:
        stream.abort()
        raise
    result = StreamedSweep(
        paths=written,
        parameters=plan.keys,
        columns=stream.columns or (),
        n_cases=plan.n_cases,
        n_rows=stream.n_rows,
        n_failed=stream.n_failed,
        n_warned=stream.n_warned,
        row_groups=stream.row_groups,
        wall_time=time.perf_counter() - start,
        status=status,
        chunk_size=plan.chunk_size,
        runner=plan.runner.name,
    )
    if stream.first_warning is not None:
        warnings.warn(summary(stream.n_warned, stream.n_rows, *stream.first_warning), SweepWarning, stacklevel=2)
    if status == "interrupted":
        raise SweepInterrupted(result)
    return result


def estimate_sweep(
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
) -> SweepEstimate:
    """The memory and time a sweep of these arguments would take (:class:`SweepEstimate`),
    with every check :func:`sweep` makes up front. The time is measured: the first chunk (in
    grid order, at most ``chunk_size`` and ``PROBE_CASES`` cases) is solved and reduced once in
    this thread (in one batch call, as a sweep does), and its
    time per case is scaled by ``n_cases / workers`` (local threads, or the threads of a Dask
    cluster; 1 for another executor). Later chunks with larger meshes take longer than that."""
    plan = _prepare(grid, model, t_span, n_elements, boundary, initial, metrics, options, execution)
    table = estimate_bytes(plan.n_cases, plan.n_columns, plan.history_floats)
    first = list(itertools.islice(next(plan.chunks(), []), PROBE_CASES))
    seconds: float | None = None
    basis = "no case to time"
    if first:
        with capture_warnings():  # the probe's warnings belong to the sweep, not to the estimate
            t0 = time.perf_counter()
            run_chunk(plan.base, first)
            per_case = (time.perf_counter() - t0) / len(first)
        workers = plan.runner.workers if isinstance(plan.runner, LocalRunner) else _cluster_threads(plan.runner)
        seconds = per_case * plan.n_cases / workers
        basis = f"the first {len(first)} cases timed: {1e3 * per_case:.3g} ms a case, x {plan.n_cases} cases / {workers} workers"
    else:
        workers = plan.runner.workers
    return SweepEstimate(
        n_cases=plan.n_cases,
        n_columns=plan.n_columns,
        chunk_size=plan.chunk_size,
        workers=workers,
        window=plan.window,
        table_bytes=table,
        stream_bytes=_stream_bytes(plan),
        seconds=seconds,
        basis=basis,
    )
