"""The outcome of a sweep: :class:`SweepResult` (the table, its files and plots), the
interruption and the summary warning, and the assembly of the table from finished rows."""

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

__all__ = ["SweepInterrupted", "SweepResult", "SweepWarning", "assemble"]

#: One finished case: its row (metric columns, ``error``, ``warning``) and its history or None.
Row = tuple[dict[str, Any], FreeResponse | None]


class SweepWarning(TractorFemWarning):
    """Some cases of a sweep raised warnings; they are in the table's ``warning`` column."""


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`sweep`; ``result`` is the :class:`SweepResult` of the finished cases."""

    def __init__(self, result: SweepResult) -> None:
        super().__init__(f"sweep interrupted: {len(result.table)} of {result.n_cases} cases finished")
        self.result = result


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


def assemble(
    keys: tuple[str, ...],
    cases: Sequence[Mapping[str, Any]],
    done: Mapping[int, Row],
    *,
    wall: float,
    status: str,
    chunk_size: int,
    runner: str,
    keep_histories: bool,
) -> SweepResult:
    """The :class:`SweepResult` of the finished rows ``done`` (case index -> row), in grid order."""
    import pandas as pd

    order = sorted(done)
    metric_cols: dict[str, None] = {}
    for i in order:
        metric_cols.update(dict.fromkeys(k for k in done[i][0] if k not in ("error", "warning")))
    records = []
    for i in order:
        row = {k: cases[i].get(k) for k in keys}
        row.update(done[i][0])
        records.append(row)
    columns = [*keys, *(c for c in metric_cols if c not in keys), "error", "warning"]
    table = pd.DataFrame.from_records(records, columns=columns, index=pd.Index(order, name="case", dtype="int64"))
    for c in metric_cols:
        if c in table and table[c].dtype == object:
            with contextlib.suppress(TypeError, ValueError):
                table[c] = pd.to_numeric(table[c])
    table["error"] = table["error"].fillna("").astype(str)
    table["warning"] = table["warning"].fillna("").astype(str)
    return SweepResult(
        table=table,
        parameters=tuple(keys),
        metrics=tuple(metric_cols),
        n_cases=len(cases),
        wall_time=wall,
        status=status,
        chunk_size=chunk_size,
        runner=runner,
        histories=tuple(done[i][1] for i in order) if keep_histories else None,
    )
