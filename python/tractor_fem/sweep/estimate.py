"""What a sweep will cost, before it runs: the memory of its table (:func:`sweep` holds every
row), the memory of a streamed run (:func:`stream_sweep` holds the chunks in flight and one block
of rows), and its time, extrapolated from a timed first chunk."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ROW_BYTES", "ROW_BYTES_PER_COLUMN", "SweepEstimate", "case_bytes", "estimate_bytes"]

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


def case_bytes(n_nodes: int, n_modes: int, n_dof: int) -> int:
    """Arrays one case of a chunk holds while it is solved and reduced (bytes): its modal
    solution, rates and accelerations (3 per mode), the physical x, v, a (3 per coordinate) and
    the contiguous copies of x and a the metrics read (2 per coordinate), float64 per node."""
    return 8 * n_nodes * (3 * n_modes + 5 * n_dof)


@dataclass(frozen=True)
class SweepEstimate:
    """The cost of a sweep, before it runs.

    ``table_bytes``: the rows :func:`sweep` holds (the histories too, when kept);
    ``stream_bytes``: the peak of :func:`stream_sweep` (``window`` chunks of ``chunk_size``
    cases in flight, and the rows waiting to be written: at most ``hold_rows`` plus the chunks
    finished out of turn); both in bytes, from :func:`estimate_bytes` and :func:`case_bytes`.
    ``seconds``: the wall time, ``None`` when not measured; ``basis`` says what it was
    extrapolated from.
    """

    n_cases: int
    n_columns: int
    chunk_size: int
    workers: int
    window: int
    table_bytes: int
    stream_bytes: int
    seconds: float | None
    basis: str

    def text(self) -> str:
        """One line for a log or the command line."""
        t = "time not measured" if self.seconds is None else f"about {_duration(self.seconds)} ({self.basis})"
        return (
            f"{self.n_cases} cases, {self.n_columns} columns: table {_size(self.table_bytes)} in memory, "
            f"{_size(self.stream_bytes)} streamed; {t}"
        )


def _size(n: float) -> str:
    for unit, scale in (("GiB", 2**30), ("MiB", 2**20), ("kiB", 2**10)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{int(n)} B"


def _duration(s: float) -> str:
    if s >= 3600:
        return f"{s / 3600:.1f} h"
    if s >= 60:
        return f"{s / 60:.1f} min"
    return f"{s:.2g} s"
