"""Streaming a sweep's rows to files: Parquet row groups (``pyarrow.parquet.ParquetWriter``)
and/or CSV appended in blocks, in grid order, so that memory holds one block of rows and the
chunks in flight, not the table.

The files are written under hidden temporary names next to their targets and renamed into place
by :meth:`TableStream.finish`; after Ctrl-C they are renamed to ``STEM.partial.EXT`` instead
(whole row groups: the rows finished so far); on any other failure they are removed.

The columns and their types are fixed before the first block is written, by the rows up to the
first successful case in grid order (or the first ``hold_rows`` rows, when none of them
succeeds): the grid keys (types inferred from all the grid's values, as the in-memory table
infers them), the metric columns of that successful row (integer columns as float64, so that a
failed row can hold NaN), ``error``, ``warning``. So a sweep whose first cases fail still gets
its metric columns, and the columns do not depend on the order the chunks finish in. A later row with a metric column
that is not in the table, or a value that does not fit its column's type, becomes an error of
that case.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .._atomic import file_mode
from .cases import Grid, iter_cases

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = ["FORMATS", "TableStream", "parameter_dtypes", "partial_path", "stream_paths"]

#: File formats a sweep streams to, by suffix.
FORMATS = (".parquet", ".csv")

Entry = tuple[int, Mapping[str, Any], dict[str, Any]]


def stream_paths(to: Any) -> tuple[Path, ...]:
    """``to=`` of :func:`stream_sweep`: one path or several (``.parquet`` and/or ``.csv``)."""
    items = [to] if isinstance(to, (str, os.PathLike)) else to
    if isinstance(items, (bytes, Mapping)) or not isinstance(items, Sequence) or not items:
        raise TypeError(f"to: expected a path or a list of paths (.parquet, .csv), got {type(to).__name__}")
    paths = []
    for i, item in enumerate(items):
        if not isinstance(item, (str, os.PathLike)):
            raise TypeError(f"to[{i}]: expected a path, got {type(item).__name__}")
        path = Path(item)
        if path.suffix not in FORMATS:
            raise ValueError(f"to[{i}]: {str(path)!r}: a streamed table is written as {' or '.join(FORMATS)} (by the suffix)")
        if path.is_dir():
            raise IsADirectoryError(21, "is a folder, not an output file", str(path))
        nearest = next((a for a in path.parents if a.exists()), None)  # the folder it would be made in
        if nearest is not None and not nearest.is_dir():
            raise ValueError(f"to[{i}]: {str(path)!r}: {str(nearest)!r} is a file, not a folder")
        paths.append(path)
    if len({p.resolve() for p in paths}) != len(paths):
        raise ValueError("to: the same file named twice")
    return tuple(paths)


def partial_path(path: Path) -> Path:
    """``STEM.partial.EXT`` next to ``path``: where an interrupted stream leaves its rows."""
    return path.with_name(f"{path.stem}.partial{path.suffix}")


def parameter_dtypes(keys: Sequence[str], grid: Grid, defaults: Mapping[str, Any] | None = None) -> dict[str, tuple[Any, Any]]:
    """The dtype and the Arrow field of each grid key's column as the whole table would have
    them (a value a case of a list of cases does not set is its ``defaults`` value, as in the
    table; ``None`` without one)."""
    import pandas as pd
    import pyarrow as pa

    out: dict[str, tuple[Any, Any]] = {}
    for k in keys:
        if isinstance(grid, Mapping):
            values: list[Any] = [case[k] for case in _distinct(grid, k)]
        else:
            values = [case.get(k, (defaults or {}).get(k)) for case in iter_cases(grid)]
        column = pd.DataFrame.from_records([{k: v} for v in values], columns=[k])
        out[k] = (column[k].dtype, pa.Schema.from_pandas(column, preserve_index=False).field(k))
    return out


def _distinct(grid: Mapping[str, Any], key: str) -> list[dict[str, Any]]:
    return list(iter_cases({key: grid[key]}))


class TableStream:
    """The writers of one streamed sweep (see the module docs). :meth:`add` takes the finished
    chunks in any order and writes them in grid order."""

    def __init__(
        self, paths: Sequence[Path], keys: Sequence[str], dtypes: Mapping[str, Any], rows_per_group: int, hold_rows: int
    ) -> None:
        self.paths = tuple(paths)
        self.keys = tuple(keys)
        self.dtypes = dict(dtypes)
        self.rows_per_group = rows_per_group
        self.hold_rows = max(hold_rows, rows_per_group)
        self.columns: tuple[str, ...] | None = None  # metric columns, once fixed
        self.schema: Any = None
        self.n_rows = self.n_failed = self.n_warned = self.row_groups = 0
        self.first_warning: tuple[int, str] | None = None
        self._tmp: dict[Path, Path] = {}
        self._parquet: Any = None
        self._csv: Any = None
        self._held: dict[int, list[Entry]] = {}  # chunks finished ahead of their turn, by first index
        self._next = 0  # the next case index in grid order
        self._buffer: list[Entry] = []
        self._succeeded = False

    # ------------------------------------------------------------------ files
    def open(self) -> None:
        """Create the temporary files (so that a folder that cannot be written fails now)."""
        for path in self.paths:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
            os.fchmod(fd, file_mode())
            os.close(fd)
            self._tmp[path] = Path(name)

    def _close_writers(self) -> None:
        if self._parquet is not None:
            self._parquet.close()
            self._parquet = None
        if self._csv is not None:
            self._csv.close()
            self._csv = None

    def finish(self, interrupted: bool) -> tuple[Path, ...]:
        """Write what is left (after Ctrl-C also the chunks finished out of turn), close the
        files and rename them into place (``STEM.partial.EXT`` when ``interrupted``)."""
        if interrupted:
            for first in sorted(self._held):
                self._buffer.extend(self._held.pop(first))
        self._flush(final=True)
        if self.n_rows == 0:  # no row at all: still a table with its columns
            self._write([])
        self._close_writers()
        out = []
        for path, tmp in self._tmp.items():
            target = partial_path(path) if interrupted else path
            os.replace(tmp, target)
            out.append(target)
        self._tmp.clear()
        return tuple(out)

    def abort(self) -> None:
        """Close and remove the temporary files (a failure other than Ctrl-C)."""
        try:
            self._close_writers()
        finally:
            for tmp in self._tmp.values():
                tmp.unlink(missing_ok=True)
            self._tmp.clear()

    # ------------------------------------------------------------------ rows
    def add(self, chunk: Sequence[tuple[int, Mapping[str, Any]]], results: Sequence[tuple[int, dict[str, Any], Any]]) -> None:
        """One finished chunk (its cases ``(index, params)`` and their ``(index, row, _)``)."""
        params = dict(chunk)
        entries = [(i, params[i], row) for i, row, _ in results]
        entries.sort(key=lambda e: e[0])
        first = chunk[0][0]
        self._held[first] = entries
        while self._next in self._held:
            block = self._held.pop(self._next)
            self._next += len(block)
            self._buffer.extend(block)
        self._flush(final=False)

    def _flush(self, final: bool) -> None:
        if not self._succeeded:
            self._succeeded = any(row.get("error") == "" for _, _, row in self._buffer)
        if self.columns is None:
            if not self._succeeded and not final and len(self._buffer) < self.hold_rows:
                return  # wait for a successful row to fix the metric columns
            self._fix_schema()
        while len(self._buffer) >= self.rows_per_group or (final and self._buffer):
            block, self._buffer = self._buffer[: self.rows_per_group], self._buffer[self.rows_per_group :]
            self._write(block)

    def _fix_schema(self) -> None:
        """Columns and types from the rows up to the first successful one in grid order (the
        grid keys' from the whole grid): the same whatever order the chunks finished in."""
        import pyarrow as pa

        from .results import table_frame

        ok = [i for i, (_, _, row) in enumerate(self._buffer) if row.get("error") == ""]
        frame = table_frame(self.keys, self._buffer[: ok[0] + 1] if ok else self._buffer[: self.hold_rows])
        self.columns = tuple(c for c in frame.columns if c not in self.keys and c not in ("error", "warning"))
        frame = self._conform(frame)
        schema = pa.Schema.from_pandas(frame, preserve_index=True)
        for k, (_, fld) in self.dtypes.items():
            schema = schema.set(schema.get_field_index(k), fld)
        self.schema = schema

    def _write(self, block: list[Entry]) -> None:
        from .results import table_frame

        assert self.columns is not None
        block = [self._fit_columns(e) for e in block]
        frame = self._conform(table_frame(self.keys, block, self.columns))
        self._append(frame)
        self.n_rows += len(frame)
        errors = frame["error"].to_numpy()
        warns = frame["warning"].to_numpy()
        self.n_failed += int(np.count_nonzero(errors != ""))
        warned = np.flatnonzero(warns != "")
        self.n_warned += warned.size
        if self.first_warning is None and warned.size:
            self.first_warning = (int(frame.index[warned[0]]), str(warns[warned[0]]))

    def _fit_columns(self, entry: Entry) -> Entry:
        index, params, row = entry
        assert self.columns is not None
        extra = [k for k in row if k not in self.columns and k not in ("error", "warning")]
        if not extra:
            return entry
        return (
            index,
            params,
            {"error": self._column_error(f"metric column(s) {extra} not in the table"), "warning": row["warning"]},
        )

    @staticmethod
    def _column_error(what: str) -> str:
        return f"ValueError: {what} (a streamed table's columns and types are fixed by its first rows)"

    def _conform(self, frame: pd.DataFrame) -> pd.DataFrame:
        """Grid-key columns to the whole grid's dtypes; integer metric columns as float64; once
        the types are fixed, metric values that do not fit a float64 column fail their case."""
        import pandas as pd

        for k, (dtype, _) in self.dtypes.items():
            if frame[k].dtype != dtype:
                frame[k] = frame[k].astype(dtype)
        assert self.columns is not None
        for c in self.columns:
            col = frame[c]
            if self.schema is None:
                if pd.api.types.is_integer_dtype(col.dtype):
                    frame[c] = col.astype(np.float64)
                continue
            if self.schema.field(c).type != _float64() or col.dtype == np.float64:
                continue
            if pd.api.types.is_numeric_dtype(col.dtype) and not pd.api.types.is_bool_dtype(col.dtype):
                frame[c] = col.astype(np.float64)
                continue
            numbers = pd.to_numeric(col, errors="coerce")
            bad = (numbers.isna() & col.notna()).to_numpy()
            for i in frame.index[bad]:
                got = type(col.loc[i]).__name__
                frame.loc[i, "error"] = self._column_error(f"metric column {c!r}: got {got}, the column holds float64")
            frame[c] = numbers.astype(np.float64)
            frame.loc[bad, list(self.columns)] = np.nan
        return frame

    def _append(self, frame: pd.DataFrame) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        for path, tmp in self._tmp.items():
            if path.suffix == ".parquet":
                table = pa.Table.from_pandas(frame, schema=self.schema, preserve_index=True)
                if self._parquet is None:
                    self._parquet = pq.ParquetWriter(tmp, self.schema)
                self._parquet.write_table(table, row_group_size=max(len(frame), 1))
            else:
                header = self._csv is None
                if self._csv is None:
                    self._csv = open(tmp, "w", encoding="utf-8", newline="")  # noqa: SIM115 (closed in finish/abort)
                frame.to_csv(self._csv, index=True, na_rep="NaN", header=header)
        self.row_groups += 1 if len(frame) else 0


def _float64() -> Any:
    import pyarrow as pa

    return pa.float64()
