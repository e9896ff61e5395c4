"""Where the chunks of a sweep run: this process's thread pool, a ``concurrent.futures``
executor, or a Dask cluster. Each runner submits chunks and yields ``(chunk, results)`` as they
finish; a chunk whose task fails is retried once, case by case."""

from __future__ import annotations

import concurrent.futures
from collections.abc import Callable, Iterable, Iterator, Sequence
from typing import Any

from .cases import Base
from .chunk import ChunkResult, describe, run_chunk

__all__ = ["DaskRunner", "ExecutorRunner", "LocalRunner", "Runner", "make_runner"]

Chunk = Sequence[tuple[int, dict[str, Any]]]


class Runner:
    """Submits chunks and yields ``(chunk, results)`` as they finish (the base of the three)."""

    #: Chunks in flight at once (sizes the default chunk).
    workers = 1

    def __init__(self) -> None:
        self.futures: dict[Any, Chunk] = {}
        self.collected: set[Any] = set()

    @property
    def name(self) -> str:
        raise NotImplementedError

    def submit(self, base: Base, chunk: Chunk) -> Any:
        raise NotImplementedError

    def start(self) -> None:
        """Called before the first submit."""

    def as_completed(self, futures: list[Any]) -> Iterable[Any]:
        return concurrent.futures.as_completed(futures)

    def finished(self, future: Any) -> bool:
        return bool(future.done() and not future.cancelled())

    def cancel(self, pending: list[Any]) -> None:
        for f in pending:
            f.cancel()

    def close(self) -> None:
        """Release what :meth:`start` took (idempotent)."""

    def run(self, base: Base, chunks: list[Chunk]) -> Iterator[tuple[Chunk, ChunkResult]]:
        self.start()
        for chunk in chunks:
            self.futures[self.submit(base, chunk)] = chunk
        for fut in self.as_completed(list(self.futures)):
            chunk = self.futures[fut]
            try:
                result = fut.result()
            except Exception as exc:
                result = self._retry(base, chunk, exc)
            self.collected.add(fut)
            yield chunk, result
        self.close()

    def _retry(self, base: Base, chunk: Chunk, exc: BaseException) -> ChunkResult:
        """A failed chunk task: once more, one task per case, one after the other (a case that
        kills its worker then takes no innocent task down with it)."""
        out: ChunkResult = []
        for index, params in chunk:
            try:
                out.extend(self.submit(base, [(index, params)]).result())
            except Exception as exc2:  # failed again, or a broken executor takes no more work
                row = {"error": f"task failed twice ({describe(exc)}; retry: {describe(exc2)})", "warning": ""}
                out.append((index, row, None))
        return out

    def interrupt(self) -> Iterator[tuple[Chunk, ChunkResult]]:
        """After Ctrl-C: cancel what has not started, let what runs finish (locally), and yield
        the results of every finished chunk not yet collected."""
        pending = [f for f in self.futures if f not in self.collected]
        self.cancel(pending)
        for f in pending:
            if self.finished(f):
                try:
                    result = f.result()
                except BaseException:
                    continue
                self.collected.add(f)
                yield self.futures[f], result


class LocalRunner(Runner):
    """A thread pool of ``workers`` threads in this process (nothing pickled or copied)."""

    def __init__(self, workers: int) -> None:
        super().__init__()
        self.workers = workers
        self.pool: concurrent.futures.ThreadPoolExecutor | None = None

    @property
    def name(self) -> str:
        return f"local:{self.workers} threads"

    def start(self) -> None:
        self.pool = concurrent.futures.ThreadPoolExecutor(max_workers=self.workers, thread_name_prefix="tractor-fem-sweep")

    def submit(self, base: Base, chunk: Chunk) -> Any:
        if self.pool is None:
            raise RuntimeError("LocalRunner: not started")
        return self.pool.submit(run_chunk, base, chunk)

    def cancel(self, pending: list[Any]) -> None:
        super().cancel(pending)
        self.close()  # waits for the running chunks

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)
            self.pool = None


class ExecutorRunner(Runner):
    """Any ``concurrent.futures.Executor`` (or object with a compatible ``submit``)."""

    def __init__(self, executor: Any) -> None:
        super().__init__()
        self.executor = executor

    @property
    def name(self) -> str:
        return f"executor:{type(self.executor).__name__}"

    def submit(self, base: Base, chunk: Chunk) -> Any:
        return self.executor.submit(run_chunk, base, chunk)


class DaskRunner(ExecutorRunner):
    """A ``dask.distributed.Client``: one task per chunk."""

    @property
    def name(self) -> str:
        return f"dask:{type(self.executor).__name__}"

    def submit(self, base: Base, chunk: Chunk) -> Any:
        return self.executor.submit(run_chunk, base, chunk, pure=False)

    def as_completed(self, futures: list[Any]) -> Iterable[Any]:
        from distributed import as_completed

        completed: Callable[[list[Any]], Iterable[Any]] = as_completed
        return completed(futures)

    def finished(self, future: Any) -> bool:
        return bool(future.status == "finished")

    def cancel(self, pending: list[Any]) -> None:
        self.executor.cancel([f for f in pending if f.status != "finished"])


def _is_dask_client(executor: Any) -> bool:
    return (
        not isinstance(executor, concurrent.futures.Executor)
        and callable(getattr(executor, "submit", None))
        and callable(getattr(executor, "gather", None))
        and type(executor).__module__.split(".")[0] == "distributed"
    )


def make_runner(executor: Any, workers: int) -> Runner:
    """The runner for ``executor`` (``None``: a local pool of ``workers`` threads)."""
    if executor is None:
        return LocalRunner(workers)
    if _is_dask_client(executor):
        return DaskRunner(executor)
    if isinstance(executor, concurrent.futures.Executor) or callable(getattr(executor, "submit", None)):
        return ExecutorRunner(executor)
    raise TypeError(
        f"executor: expected a concurrent.futures.Executor or a dask.distributed.Client, got {type(executor).__name__}"
    )
