"""The outcome of a sweep: :class:`SweepResult` (the table, its files and plots),
:class:`StreamedSweep` (a sweep whose rows went to files), the interruption and the summary
warning, and the assembly of a table from finished rows (the whole table, or one chunk of a
streamed one: the same code, so the same columns and values)."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .._atomic import atomic_write
from .._figures import pyplot, save_png
from ..errors import TractorFemWarning
from ..response import FreeResponse

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = ["Finished", "StreamedSweep", "SweepInterrupted", "SweepResult", "SweepWarning", "assemble", "summary", "table_frame"]

#: One finished case: its parameters, its row (metric columns, ``error``, ``warning``) and its
#: history or None.
Finished = tuple[Mapping[str, Any], dict[str, Any], FreeResponse | None]


class SweepWarning(TractorFemWarning):
    """Some cases of a sweep raised warnings; they are in the table's ``warning`` column."""


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`sweep` or :func:`stream_sweep`; ``result`` is the
    :class:`SweepResult` of the finished cases (or the :class:`StreamedSweep` whose partial
    files hold them)."""

    def __init__(self, result: SweepResult | StreamedSweep) -> None:
        super().__init__(f"sweep interrupted: {result.n_rows} of {result.n_cases} cases finished")
        self.result = result


def summary(n_warned: int, n_rows: int, case: int, text: str) -> str:
    """The text of the one :class:`SweepWarning` a sweep issues."""
    return f"{n_warned} of {n_rows} cases raised warnings (case {case}: {text}); see the table's 'warning' column"


@dataclass(frozen=True, eq=False)
class SweepResult:
    """The outcome of :func:`sweep`.

    ``table`` has one row per case in grid order (index ``case``, the position in the grid): a
    column per grid key, a column per metric, ``error`` (``""`` where the case succeeded) and
    ``warning`` (``""`` where it raised none). ``histories[i]`` is the full
    :class:`~tractor_fem.FreeResponse` of row i (``None`` where it failed) when the sweep was run
    with ``keep_histories=True``, else ``None``. ``status`` is ``"complete"`` or
    ``"interrupted"`` (then the table holds the finished cases only). ``wall_time`` in s.
    """

    table: pd.DataFrame
    parameters: tuple[str, ...]
    metrics: tuple[str, ...]
    n_cases: int
    wall_time: float
    status: str = "complete"
    chunk_size: int = 1
    runner: str = "local"
    histories: tuple[FreeResponse | None, ...] | None = None

    @property
    def n_failed(self) -> int:
        """Number of rows with an error."""
        return int((self.table["error"] != "").sum())

    @property
    def n_rows(self) -> int:
        """Number of rows (finished cases)."""
        return len(self.table)

    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write the table as CSV (index ``case`` first; a missing number is ``NaN``, no error the
        empty string) through a temporary file and a rename. Read it back with
        ``pandas.read_csv(path, index_col="case", keep_default_na=False, na_values=["NaN"])``."""
        return atomic_write(path, lambda tmp: self.table.to_csv(tmp, index=True, na_rep="NaN"))

    def to_parquet(self, path: str | os.PathLike[str]) -> Path:
        """Write the table as Parquet (pyarrow) through a temporary file and a rename."""
        return atomic_write(path, lambda tmp: self.table.to_parquet(tmp, engine="pyarrow", index=True))

    def plot_line(self, metric: str, param: str, path: str | os.PathLike[str], *, title: str | None = None) -> Path:
        """``metric`` against ``param`` as a PNG; one line per combination of the other grid
        keys that vary (failed cases are left out)."""
        plt = pyplot()
        tab = self._ok_rows(metric, param)
        others = [p for p in self.parameters if p != param and tab[p].nunique(dropna=False) > 1]
        fig, ax = plt.subplots(figsize=(6.5, 4.2), constrained_layout=True)
        groups: Any = tab.groupby(others, sort=False) if others else [((), tab)]
        for key, sub in groups:
            sub = sub.sort_values(param)
            values = key if isinstance(key, tuple) else (key,)
            label = ", ".join(
                f"{k}={v:g}" if isinstance(v, (int, float)) else f"{k}={v}" for k, v in zip(others, values, strict=True)
            )
            ax.plot(sub[param], sub[metric], marker="o", ms=3, lw=1.2, label=label or None)
        ax.set_xlabel(param)
        ax.set_ylabel(metric)
        ax.grid(True, alpha=0.3)
        if others:
            ax.legend(fontsize=7)
        ax.set_title(title or f"{metric} against {param}")
        return save_png(fig, path)

    def plot_heatmap(self, metric: str, x: str, y: str, path: str | os.PathLike[str], *, title: str | None = None) -> Path:
        """``metric`` over the two grid keys ``x`` and ``y`` as a PNG heatmap (cells in the order
        of the sorted values, so uneven grids are shown as even cells); blank where a case failed.
        Where other keys vary too, each cell is their mean."""
        plt = pyplot()
        tab = self._ok_rows(metric, x, y)
        grid = tab.pivot_table(index=y, columns=x, values=metric, aggfunc="mean", dropna=False).sort_index().sort_index(axis=1)
        fig, ax = plt.subplots(figsize=(6.5, 5.0), constrained_layout=True)
        im = ax.imshow(grid.to_numpy(dtype=float), origin="lower", aspect="auto", cmap="viridis")
        ax.set_xticks(range(grid.shape[1]), [f"{v:g}" for v in grid.columns], rotation=45, fontsize=7)
        ax.set_yticks(range(grid.shape[0]), [f"{v:g}" for v in grid.index], fontsize=7)
        ax.set_xlabel(x)
        ax.set_ylabel(y)
        fig.colorbar(im, ax=ax, label=metric)
        ax.set_title(title or f"{metric} over {x} and {y}")
        return save_png(fig, path)

    def _ok_rows(self, metric: str, *params: str) -> pd.DataFrame:
        for name, kind in [(metric, "metric"), *((p, "param") for p in params)]:
            if name not in self.table.columns or (kind == "param" and name not in self.parameters):
                what = "a metric column" if kind == "metric" else "a grid key"
                raise ValueError(f"{kind}: {name!r} is not {what} of this sweep")
        return self.table[self.table["error"] == ""]


@dataclass(frozen=True)
class StreamedSweep:
    """The outcome of :func:`stream_sweep`: the rows are in the files ``paths`` (Parquet, one
    row group per ``rows_per_group`` rows, and/or CSV), not in memory.

    ``columns`` are the table's metric columns (fixed by the first rows written), ``n_rows``
    the rows written (grid order; ``n_failed`` of them with an error, ``n_warned`` with a
    warning), ``row_groups`` the row groups (appends) per file. ``status`` is ``"complete"``
    or ``"interrupted"`` (then ``paths`` are the ``STEM.partial.EXT`` files holding the rows
    finished so far). ``wall_time`` in s. :meth:`read_table` loads the whole table (memory
    grows with the grid again).
    """

    paths: tuple[Path, ...]
    parameters: tuple[str, ...]
    columns: tuple[str, ...]
    n_cases: int
    n_rows: int
    n_failed: int
    n_warned: int
    row_groups: int
    wall_time: float
    status: str = "complete"
    chunk_size: int = 1
    runner: str = "local"

    def read_table(self) -> pd.DataFrame:
        """The table of the first file, as :attr:`SweepResult.table` would hold it."""
        import pandas as pd

        path = self.paths[0]
        if path.suffix == ".parquet":
            return pd.read_parquet(path)
        return pd.read_csv(path, index_col="case", keep_default_na=False, na_values=["NaN"])


def table_frame(
    keys: Sequence[str],
    entries: Sequence[tuple[int, Mapping[str, Any], Mapping[str, Any]]],
    metric_cols: Sequence[str] | None = None,
) -> pd.DataFrame:
    """The table of the finished cases ``entries`` (``(index, params, row)`` in grid order): a
    column per grid key, per metric (``metric_cols``; ``None``: every metric column of the rows,
    in order of first appearance), ``error`` and ``warning``; index ``case``."""
    import pandas as pd

    if metric_cols is None:
        seen: dict[str, None] = {}
        for _, _, row in entries:
            seen.update(dict.fromkeys(k for k in row if k not in ("error", "warning")))
        metric_cols = list(seen)
    records = []
    for _, params, row in entries:
        rec = {k: params.get(k) for k in keys}
        rec.update(row)
        records.append(rec)
    columns = [*keys, *(c for c in metric_cols if c not in keys), "error", "warning"]
    index = pd.Index([i for i, _, _ in entries], name="case", dtype="int64")
    table = pd.DataFrame.from_records(records, columns=columns, index=index)
    for c in metric_cols:
        if c in table and table[c].dtype == object:
            with contextlib.suppress(TypeError, ValueError):
                table[c] = pd.to_numeric(table[c])
    table["error"] = table["error"].fillna("").astype(str)
    table["warning"] = table["warning"].fillna("").astype(str)
    return table


def assemble(
    keys: tuple[str, ...],
    n_cases: int,
    done: Mapping[int, Finished],
    *,
    wall: float,
    status: str,
    chunk_size: int,
    runner: str,
    keep_histories: bool,
) -> SweepResult:
    """The :class:`SweepResult` of the finished cases ``done`` (case index -> finished), in grid order."""
    order = sorted(done)
    table = table_frame(keys, [(i, done[i][0], done[i][1]) for i in order])
    return SweepResult(
        table=table,
        parameters=tuple(keys),
        metrics=tuple(c for c in table.columns if c not in keys and c not in ("error", "warning")),
        n_cases=n_cases,
        wall_time=wall,
        status=status,
        chunk_size=chunk_size,
        runner=runner,
        histories=tuple(done[i][2] for i in order) if keep_histories else None,
    )
