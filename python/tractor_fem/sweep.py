"""Parameter sweeps: many variants of a model, solved in batches, reduced to a table of metrics.

:func:`sweep` expands a grid of parameter values into cases, solves the modal equations of a
chunk of cases with *one* :func:`~tractor_fem.solve_modal_batch` call (one call per mesh and
problem kind within the chunk), superposes each case with
:func:`~tractor_fem.response.response_from_batch`, computes the metrics and drops the arrays, so
memory is bounded by the chunk, not by the sweep (unless ``keep_histories=True``).

Parameters a case may vary
--------------------------
============================  ===============================================================
``m1 m2 k1 k2 b1 b2``         the two-degree-of-freedom model is rebuilt with
                              :meth:`SuspensionModel.two_dof` from the base model's parameters
                              (the base must have that layout)
``mass[i,j]`` ...             an entry of ``mass``, ``damping`` or ``stiffness``, set at (i, j)
                              and (j, i): any base model
``t_end`` / ``t_span``        the horizon ``(t1, t_end)`` or the whole pair (s)
``n_elements``                the number of time elements
``x0[i]`` ``v0[i]``           initial displacement (m) / velocity (m/s) of coordinate i
                              (``x0``, ``v0``: the whole vector); initial value problems
``xa[i]`` ``xb[i]``           displacement at t1 / t2 (m); two-point problems
``decoupling``, ``damped``    as in :func:`~tractor_fem.free_response`
============================  ===============================================================

Built-in metrics (``metrics=`` names; columns are numbered from 1, modes ascending)
-----------------------------------------------------------------------------------
``frequency_hz``    ``frequency_hz_i``: undamped natural frequency of mode i (Hz)
``damping_ratio``   ``damping_ratio_i``: ``B_i / (2 w_i)`` with the modal damping actually used
                    (0 when ``damped=False``)
``decay_rate``      ``decay_rate``: the slowest decay rate of the decoupled modal equations,
                    ``min_i -Re(lambda_i)`` with ``lambda^2 + B_i lambda + w_i^2 = 0`` (1/s).
                    Taken from the modal damping, not fitted to the response: it is exact for the
                    equations that are solved, and does not depend on the horizon or the mesh.
``peak_x``          ``peak_x_j``: ``max_t |x_j(t)|`` (m)
``peak_a``          ``peak_a_j``: ``max_t |a_j(t)|`` (m/s^2)
``rms_a``           ``rms_a_j``: ``sqrt(1/(t2-t1) int a_j^2 dt)`` by the trapezoidal rule (m/s^2)
``settling_time``   ``settling_time_j``: time from t1 after which ``|x_j|`` stays inside the band
                    ``settling_band * max_t |x_j|`` (default 2 % of the peak, which for a free
                    decay is the initial peak) until t2 (s); NaN when the last node is still
                    outside the band (not settled within the horizon), 0 when ``x_j`` is 0
                    throughout. (A two-point problem pins ``x(t2)``, so it always settles.)
==================  ==========================================================================

A user metric is a callable ``f(response) -> float | dict`` (``response`` a
:class:`~tractor_fem.FreeResponse`): a float becomes the column ``f.__name__`` (or the key, when
metrics are given as a dict ``{name: f}``), a dict one column per key.

Failures and interruptions
--------------------------
A case that fails (a bad value such as a negative mass, a singular two-point problem, a metric
that raises) gets its message in the ``error`` column (``"ExceptionType: message"``); the others
finish. A chunk whose task fails on an executor (a lost worker, a crash) is retried once, case by
case; a case that fails again gets the task's error. Warnings of a case (a coarse mesh, a nearly
singular problem) go in its ``warning`` column, and one summary warning is issued at the end.
Ctrl-C raises :class:`SweepInterrupted`, a ``KeyboardInterrupt`` whose ``result`` holds the
finished rows (``status="interrupted"``).
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import itertools
import math
import os
import re
import sys
import threading
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Iterable, Mapping, Sequence

import numpy as np

from ._validation import as_count, as_float, as_span, check_memory, one_of
from .galerkin import solve_modal_batch
from .errors import TractorFemWarning
from .modal import ModalAnalysis, modal_analysis
from .model import SuspensionModel
from .response import FreeResponse, _vector, response_from_batch

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

__all__ = ["sweep", "SweepResult", "SweepInterrupted", "SweepWarning", "BUILTIN_METRICS", "expand_grid", "check_parameter"]

#: Names of the built-in metrics, in their default order.
BUILTIN_METRICS = ("frequency_hz", "damping_ratio", "decay_rate", "peak_x", "peak_a", "rms_a", "settling_time")

#: Upper bound of the modal-solution arrays (bytes) one chunk may hold at once (default chunking).
CHUNK_BYTES = 256 * 2**20
#: Upper bound of the cases in one chunk (default chunking, small meshes).
MAX_CHUNK = 256

_TWO_DOF = ("m1", "m2", "k1", "k2", "b1", "b2")
_MATRIX = re.compile(r"^(mass|damping|stiffness)\[\s*(\d+)\s*,\s*(\d+)\s*\]$")
_VECTOR = re.compile(r"^(x0|v0|xa|xb)(?:\[\s*(\d+)\s*\])?$")
_OTHER = ("t_end", "t_span", "n_elements", "decoupling", "damped")
_VECTOR_KIND = {"x0": ("initial", 0), "v0": ("initial", 1), "xa": ("boundary", 0), "xb": ("boundary", 1)}


class SweepWarning(TractorFemWarning):
    """Some cases of a sweep raised warnings; they are in the table's ``warning`` column."""


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`sweep`; ``result`` is the :class:`SweepResult` of the finished cases."""

    def __init__(self, result: "SweepResult"):
        super().__init__(f"sweep interrupted: {len(result.table)} of {result.n_cases} cases finished")
        self.result = result


# ----------------------------------------------------------------------------- the result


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

    table: "pd.DataFrame"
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
        return int((self.table["error"] != "").sum())

    def to_csv(self, path: str | os.PathLike) -> Path:
        """Write the table as CSV (index ``case`` first; a missing number is ``NaN``, no error the
        empty string) through a temporary file and a rename. Read it back with
        ``pandas.read_csv(path, index_col="case", keep_default_na=False, na_values=["NaN"])``."""
        return _atomic(path, lambda tmp: self.table.to_csv(tmp, index=True, na_rep="NaN"))

    def to_parquet(self, path: str | os.PathLike) -> Path:
        """Write the table as Parquet (pyarrow) through a temporary file and a rename."""
        return _atomic(path, lambda tmp: self.table.to_parquet(tmp, engine="pyarrow", index=True))

    def plot_line(self, metric: str, param: str, path: str | os.PathLike, *, title: str | None = None) -> Path:
        """``metric`` against ``param`` as a PNG; one line per combination of the other grid
        keys that vary (failed cases are left out)."""
        plt = _pyplot()
        tab = self._ok_rows(metric, param)
        others = [p for p in self.parameters if p != param and tab[p].nunique(dropna=False) > 1]
        fig, ax = plt.subplots(figsize=(6.5, 4.2), constrained_layout=True)
        groups = tab.groupby(others, sort=False) if others else [((), tab)]
        for key, sub in groups:
            sub = sub.sort_values(param)
            key = key if isinstance(key, tuple) else (key,)
            label = ", ".join(f"{k}={v:g}" if isinstance(v, (int, float)) else f"{k}={v}" for k, v in zip(others, key))
            ax.plot(sub[param], sub[metric], marker="o", ms=3, lw=1.2, label=label or None)
        ax.set_xlabel(param)
        ax.set_ylabel(metric)
        ax.grid(True, alpha=0.3)
        if others:
            ax.legend(fontsize=7)
        ax.set_title(title or f"{metric} against {param}")
        return _save(fig, plt, path)

    def plot_heatmap(self, metric: str, x: str, y: str, path: str | os.PathLike, *, title: str | None = None) -> Path:
        """``metric`` over the two grid keys ``x`` and ``y`` as a PNG heatmap (cells in the order
        of the sorted values, so uneven grids are shown as even cells); blank where a case failed.
        Where other keys vary too, each cell is their mean."""
        plt = _pyplot()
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
        return _save(fig, plt, path)

    def _ok_rows(self, metric: str, *params: str) -> "pd.DataFrame":
        for name, kind in [(metric, "metric")] + [(p, "param") for p in params]:
            if name not in self.table.columns or (kind == "param" and name not in self.parameters):
                what = "a metric column" if kind == "metric" else "a grid key"
                raise ValueError(f"{kind}: {name!r} is not {what} of this sweep")
        return self.table[self.table["error"] == ""]


def _pyplot():
    from .plots import _figure

    return _figure()


def _atomic(path, write) -> Path:
    """Write through a temporary file and a rename (``cli._atomic_write``), then give the file
    the usual permissions (the temporary file is created 0600)."""
    from .cli import _atomic_write

    path = Path(path)
    _atomic_write(path, write)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, 0o666 & ~umask)
    return path


def _save(fig, plt, path) -> Path:
    try:
        return _atomic(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    finally:
        plt.close(fig)


# ----------------------------------------------------------------------------- cases


def check_parameter(name: str, model: SuspensionModel, problem: str) -> None:
    """Raise ``ValueError`` unless ``name`` is a parameter a sweep of ``model`` can vary."""
    if not isinstance(name, str):
        raise TypeError(f"grid: parameter names must be strings, got {name!r}")
    if name in _TWO_DOF:
        _two_dof_parameters(model, name)
        return
    if name in _OTHER:
        return
    m = _MATRIX.match(name)
    if m:
        i, j = int(m.group(2)), int(m.group(3))
        if max(i, j) >= model.n_dof:
            raise ValueError(f"grid: {name}: index out of range for a {model.n_dof}-DOF model")
        return
    m = _VECTOR.match(name)
    if m:
        kind, _ = _VECTOR_KIND[m.group(1)]
        if kind != problem:
            raise ValueError(f"grid: {name}: applies to the {kind} problem, but the sweep solves the {problem} problem")
        if m.group(2) is not None and int(m.group(2)) >= model.n_dof:
            raise ValueError(f"grid: {name}: index out of range for a {model.n_dof}-DOF model")
        return
    raise ValueError(
        f"grid: {name!r}: unknown parameter (allowed: m1, m2, k1, k2, b1, b2, mass[i,j], damping[i,j], "
        "stiffness[i,j], t_end, t_span, n_elements, x0[i], v0[i] (initial), xa[i], xb[i] (boundary), decoupling, damped)"
    )


def _two_dof_parameters(model: SuspensionModel, name: str) -> dict[str, float]:
    """m1..b2 of a model with the layout of :meth:`SuspensionModel.two_dof`."""
    m, b, k = model.mass, model.damping, model.stiffness
    if model.n_dof == 2:
        p = {"m1": m[0, 0], "m2": m[1, 1], "k1": -k[0, 1], "k2": k[0, 0] + k[0, 1], "b1": -b[0, 1], "b2": b[0, 0] + b[0, 1]}
        p = {n: float(v) for n, v in p.items()}
        layout = (
            (m, np.diag([p["m1"], p["m2"]])),
            (b, np.array([[p["b1"] + p["b2"], -p["b1"]], [-p["b1"], p["b1"]]])),
            (k, np.array([[p["k1"] + p["k2"], -p["k1"]], [-p["k1"], p["k1"]]])),
        )
        if all(np.allclose(x, y, rtol=1e-12, atol=1e-12 * float(np.abs(x).max())) for x, y in layout):
            return p
    raise ValueError(
        f"grid: {name}: the base model does not have the two_dof layout; vary matrix entries such as 'stiffness[0,1]' instead"
    )


def expand_grid(grid: Mapping[str, Any] | Sequence[Mapping[str, Any]]) -> tuple[tuple[str, ...], list[dict[str, Any]]]:
    """The grid keys and the cases: a dict's Cartesian product in ``itertools.product`` order
    of its keys (the last key varies fastest), or a list of dicts taken as it is."""
    if isinstance(grid, Mapping):
        keys = tuple(grid)
        values = []
        for k in keys:
            v = grid[k]
            if isinstance(v, (str, bytes, Mapping)) or not isinstance(v, Iterable):
                raise TypeError(f"grid[{k!r}]: expected a sequence of values, got {type(v).__name__}")
            v = [_plain(x) for x in v]
            if not v:
                raise ValueError(f"grid[{k!r}]: no values")
            values.append(v)
        return keys, [dict(zip(keys, combo)) for combo in itertools.product(*values)]
    if isinstance(grid, (str, bytes)) or not isinstance(grid, Sequence):
        raise TypeError(f"grid: expected a dict of name -> values or a list of dicts, got {type(grid).__name__}")
    keys: dict[str, None] = {}
    cases = []
    for i, case in enumerate(grid):
        if not isinstance(case, Mapping):
            raise TypeError(f"grid[{i}]: expected a dict of name -> value, got {type(case).__name__}")
        keys.update(dict.fromkeys(case))
        cases.append({k: _plain(v) for k, v in case.items()})
    return tuple(keys), cases


def _plain(value: Any) -> Any:
    """numpy scalars as Python scalars, pairs as tuples (for the table)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple, np.ndarray)):
        return tuple(_plain(v) for v in value)
    return value


@dataclass(frozen=True)
class _Case:
    model: SuspensionModel
    modal: ModalAnalysis
    t_span: tuple[float, float]
    n_elements: int
    problem: str
    eta_a: np.ndarray
    eta_b: np.ndarray
    modal_damping: np.ndarray
    decoupling: str
    damped: bool


@dataclass(frozen=True)
class _Base:
    """Everything a worker needs besides the cases (pickled once per chunk)."""

    model: SuspensionModel
    t_span: tuple[float, float]
    n_elements: int
    problem: str
    first: np.ndarray
    second: np.ndarray
    decoupling: str
    damped: bool
    metrics: tuple[tuple[str, Any], ...]
    settling_band: float
    keep_histories: bool
    derivatives: str
    check_residual: bool
    threads: int | None


def _build_case(base: _Base, params: Mapping[str, Any]) -> _Case:
    model = base.model
    two = {k: v for k, v in params.items() if k in _TWO_DOF}
    if two:
        p = _two_dof_parameters(model, next(iter(two)))
        p.update({k: as_float(k, v) for k, v in two.items()})
        model = SuspensionModel.two_dof(**p)
    entries = [(k, v) for k, v in params.items() if _MATRIX.match(k)]
    if entries:
        mats = {"mass": model.mass.copy(), "damping": model.damping.copy(), "stiffness": model.stiffness.copy()}
        for k, v in entries:
            m = _MATRIX.match(k)
            i, j = int(m.group(2)), int(m.group(3))
            mats[m.group(1)][i, j] = mats[m.group(1)][j, i] = as_float(k, v)
        model = SuspensionModel(**mats, allow_indefinite=model.allow_indefinite)
    t_span = base.t_span
    if "t_span" in params:
        t_span = as_span("t_span", params["t_span"])
    if "t_end" in params:
        t_span = as_span("t_end", (t_span[0], as_float("t_end", params["t_end"])))
    n = as_count("n_elements", params.get("n_elements", base.n_elements))
    decoupling = one_of("decoupling", params.get("decoupling", base.decoupling), ("rayleigh", "diagonal"))
    damped = params.get("damped", base.damped)
    if not isinstance(damped, (bool, np.bool_)):
        raise TypeError(f"damped: expected a bool, got {type(damped).__name__}")
    vecs = [base.first.copy(), base.second.copy()]
    for k, v in params.items():
        m = _VECTOR.match(k)
        if m:
            _, which = _VECTOR_KIND[m.group(1)]
            if m.group(2) is None:
                vecs[which] = _vector(k, v, model.n_dof)
            else:
                vecs[which][int(m.group(2))] = as_float(k, v)
    modal = modal_analysis(model, decoupling=decoupling)
    damping = modal.modal_damping if damped else np.zeros(modal.n_modes)
    return _Case(
        model=model,
        modal=modal,
        t_span=t_span,
        n_elements=n,
        problem=base.problem,
        eta_a=modal.to_modal(vecs[0]),
        eta_b=modal.to_modal(vecs[1]),
        modal_damping=np.asarray(damping, dtype=float),
        decoupling=decoupling,
        damped=bool(damped),
    )


# ----------------------------------------------------------------------------- metrics


def _per(prefix: str, values: Iterable[float]) -> dict[str, float]:
    return {f"{prefix}_{i + 1}": float(v) for i, v in enumerate(values)}


def _decay_rates(omega2: np.ndarray, damping: np.ndarray) -> np.ndarray:
    """``-max Re(lambda)`` of ``lambda^2 + B lambda + w^2 = 0`` per mode (1/s)."""
    disc = damping * damping - 4.0 * omega2
    root = np.sqrt(np.maximum(disc, 0.0))
    return np.where(disc > 0.0, 0.5 * (damping - root), 0.5 * damping)


def _settling(t: np.ndarray, rows: np.ndarray, band: float) -> dict[str, float]:
    out = {}
    for j, xj in enumerate(rows):
        peak = max(float(xj.max()), -float(xj.min()))
        outside = np.abs(xj) > band * peak
        last = xj.size - 1 - int(np.argmax(outside[::-1]))  # the last node outside the band
        if peak == 0.0 or not outside[last]:
            value = 0.0
        elif last == xj.size - 1:
            value = math.nan
        else:
            value = float(t[last + 1] - t[0])
        out[f"settling_time_{j + 1}"] = value
    return out


def _peaks(rows: np.ndarray) -> np.ndarray:
    return np.maximum(rows.max(axis=1), -rows.min(axis=1))


def _rms(t: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Trapezoidal RMS over the equal elements of a sweep's mesh."""
    sq = np.einsum("ij,ij->i", rows, rows)
    if t.size > 1:
        sq = sq - 0.5 * (rows[:, 0] ** 2 + rows[:, -1] ** 2)
    return np.sqrt(sq / (t.size - 1))


class _Rows:
    """``x`` and ``a`` of a response as contiguous rows (one coordinate a row), made once per
    case: reductions over a contiguous row are several times faster than down a column."""

    def __init__(self, r: FreeResponse):
        self.r = r
        self._cache: dict[str, np.ndarray] = {}

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self._cache:
            self._cache[name] = np.ascontiguousarray(getattr(self.r, name).T)
        return self._cache[name]


def _builtin(name: str, r: FreeResponse, rows: _Rows, band: float) -> dict[str, float]:
    if name == "frequency_hz":
        return _per("frequency_hz", r.modal.frequency_hz)
    if name == "damping_ratio":
        with np.errstate(divide="ignore", invalid="ignore"):
            return _per("damping_ratio", r.modal_damping / (2.0 * r.modal.omega))
    if name == "decay_rate":
        return {"decay_rate": float(np.min(_decay_rates(r.modal.omega2, r.modal_damping)))}
    if name == "peak_x":
        return _per("peak_x", _peaks(rows["x"]))
    if name == "peak_a":
        return _per("peak_a", _peaks(rows["a"]))
    if name == "rms_a":
        return _per("rms_a", _rms(r.t, rows["a"]))
    if name == "settling_time":
        return _settling(r.t, rows["x"], band)
    raise AssertionError(name)  # pragma: no cover (names are checked up front)


def _metric_specs(metrics: Any) -> tuple[tuple[str, Any], ...]:
    if metrics is None:
        return tuple((n, n) for n in BUILTIN_METRICS)
    if isinstance(metrics, (str, bytes)) or callable(metrics):
        metrics = [metrics]
    items = list(metrics.items()) if isinstance(metrics, Mapping) else [(None, m) for m in metrics]
    specs = []
    for name, m in items:
        if isinstance(m, str):
            if m not in BUILTIN_METRICS:
                raise ValueError(f"metrics: unknown metric {m!r} (built-in: {', '.join(BUILTIN_METRICS)}; or pass a callable)")
            specs.append((name or m, m))
        elif callable(m):
            specs.append((name or getattr(m, "__name__", "metric"), m))
        else:
            raise TypeError(f"metrics: expected names of built-in metrics or callables, got {type(m).__name__}")
    names = [n for n, _ in specs]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ValueError(f"metrics: duplicate name(s) {sorted(dup)}; pass a dict {{name: callable}}")
    return tuple(specs)


def _evaluate(base: _Base, r: FreeResponse) -> dict[str, Any]:
    row: dict[str, Any] = {}
    rows = _Rows(r)
    for name, m in base.metrics:
        if isinstance(m, str):
            row.update(_builtin(m, r, rows, base.settling_band))
            continue
        try:
            value = m(r)
        except Exception as exc:
            raise type(exc)(f"metric {name}: {exc}") from exc
        if isinstance(value, Mapping):
            row.update({str(k): _plain(v) for k, v in value.items()})
        else:
            row[name] = _plain(value)
    return row


# ----------------------------------------------------------------------------- one chunk


_THREAD = threading.local()
_ROUTING = 0  # > 0 while a sweep in this process routes warnings to the thread that raised them


@contextlib.contextmanager
def _capture():
    """Collect, as message strings, the warnings this thread raises in the block. While
    :func:`_route_warnings` is active they are routed per thread (thread-safe); otherwise
    ``warnings.catch_warnings`` records them (a worker process running one task at a time)."""
    notes: list[str] = []
    if _ROUTING > 0:
        saved = getattr(_THREAD, "notes", None)
        _THREAD.notes = notes
        try:
            yield notes
        finally:
            _THREAD.notes = saved
        return
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            yield notes
        finally:
            notes.extend(str(w.message) for w in caught)


@contextlib.contextmanager
def _route_warnings():
    """For the duration of a sweep: a warning raised inside :func:`_capture` goes to that
    thread's list, any other one to the usual ``showwarning``. (``catch_warnings`` itself is not
    thread-safe: entered in several threads at once it loses or leaks warnings.)"""
    global _ROUTING
    with warnings.catch_warnings():
        original = warnings.showwarning

        def route(message, category, filename, lineno, file=None, line=None):
            notes = getattr(_THREAD, "notes", None)
            if notes is None:
                original(message, category, filename, lineno, file, line)
            else:
                notes.append(str(message))

        warnings.simplefilter("always")
        warnings.showwarning = route
        _ROUTING += 1
        try:
            yield
        finally:
            _ROUTING -= 1


def _message(exc: BaseException) -> str:
    return f"{type(exc).__name__}: {exc}"


def _run_chunk(base: _Base, chunk: Sequence[tuple[int, dict[str, Any]]]) -> list[tuple[int, dict[str, Any], Any]]:
    """Solve and reduce the cases ``chunk`` (pairs ``(index, params)``): one batch call per mesh
    and problem kind. Returns ``(index, row, history)`` per case; never raises for a bad case."""
    results: dict[int, tuple[dict[str, Any], Any]] = {}
    notes: dict[int, list[str]] = {}
    groups: dict[tuple, list[tuple[int, _Case]]] = {}
    for index, params in chunk:
        with _capture() as caught:
            try:
                case = _build_case(base, params)
            except Exception as exc:
                results[index] = ({"error": _message(exc)}, None)
                continue
        notes[index] = caught
        groups.setdefault((case.t_span, case.n_elements, case.problem), []).append((index, case))

    for (t_span, n, problem), members in groups.items():
        offsets = np.cumsum([0] + [c.modal.n_modes for _, c in members])
        cond = (np.concatenate([c.eta_a for _, c in members]), np.concatenate([c.eta_b for _, c in members]))
        with _capture() as caught:
            try:
                batch = solve_modal_batch(
                    omega2=np.concatenate([c.modal.omega2 for _, c in members]),
                    damping=np.concatenate([c.modal_damping for _, c in members]),
                    t_span=t_span,
                    n_elements=n,
                    derivatives=base.derivatives,
                    check_residual=base.check_residual,
                    threads=base.threads,
                    **{problem: cond},
                )
            except Exception as exc:  # the whole call failed (e.g. MemoryError): every case of the group
                for index, _ in members:
                    results[index] = ({"error": _message(exc)}, None)
                continue
        for text in caught:  # "system i: ..." -> the case that owns system i
            m = re.match(r"system (\d+): ", text)
            if m:
                pos = int(np.searchsorted(offsets, int(m.group(1)), side="right")) - 1
                notes[members[pos][0]].append(f"mode {int(m.group(1)) - offsets[pos] + 1}: {text[m.end():]}")
            else:
                for index, _ in members:
                    notes[index].append(text)
        for pos, (index, case) in enumerate(members):
            rows = slice(int(offsets[pos]), int(offsets[pos + 1]))
            errs = [(i, e) for i, e in enumerate(batch.errors[rows]) if e is not None]
            if errs:
                i, e = errs[0]
                results[index] = ({"error": f"mode {i + 1}: {_message(e)}"}, None)
                continue
            resp = response_from_batch(
                case.modal, batch, rows, modal_damping=case.modal_damping, decoupling=case.decoupling, damped=case.damped
            )
            try:
                row = _evaluate(base, resp)
            except Exception as exc:
                results[index] = ({"error": _message(exc)}, None)
                continue
            row["error"] = ""
            results[index] = (row, resp if base.keep_histories else None)
        del batch
    out = []
    for index, _ in chunk:
        row, hist = results[index]
        row["warning"] = "; ".join(notes.get(index, []))
        out.append((index, row, hist))
    return out


# ----------------------------------------------------------------------------- runners


def _is_dask_client(executor: Any) -> bool:
    return (
        not isinstance(executor, concurrent.futures.Executor)
        and callable(getattr(executor, "submit", None))
        and callable(getattr(executor, "gather", None))
        and type(executor).__module__.split(".")[0] == "distributed"
    )


class _Runner:
    """Submits chunks and yields ``(chunk, results)`` as they finish."""

    def __init__(self, executor: Any, workers: int = 1):
        self.executor = executor
        self.pool = None
        if executor is None:
            self.kind = "local"
            self.workers = workers
        elif _is_dask_client(executor):
            self.kind = "dask"
        elif isinstance(executor, concurrent.futures.Executor) or callable(getattr(executor, "submit", None)):
            self.kind = "executor"
        else:
            raise TypeError(f"executor: expected a concurrent.futures.Executor or a dask.distributed.Client, got {type(executor).__name__}")
        self.futures: dict[Any, Any] = {}
        self.collected: set[Any] = set()

    @property
    def name(self) -> str:
        if self.kind == "local":
            return f"local:{self.workers} threads"
        return f"{self.kind}:{type(self.executor).__name__}"

    def submit(self, base: _Base, chunk):
        if self.kind == "dask":
            return self.executor.submit(_run_chunk, base, chunk, pure=False)
        if self.kind == "local":
            return self.pool.submit(_run_chunk, base, chunk)
        return self.executor.submit(_run_chunk, base, chunk)

    def run(self, base: _Base, chunks: list):
        if self.kind == "local":
            self.pool = concurrent.futures.ThreadPoolExecutor(max_workers=self.workers, thread_name_prefix="tractor-fem-sweep")
        for chunk in chunks:
            self.futures[self.submit(base, chunk)] = chunk
        if self.kind == "dask":
            from distributed import as_completed
        else:
            as_completed = concurrent.futures.as_completed
        for fut in as_completed(list(self.futures)):
            chunk = self.futures[fut]
            try:
                result = fut.result()
            except Exception as exc:
                result = self._retry(base, chunk, exc)
            self.collected.add(fut)
            yield chunk, result
        self.close()

    def _retry(self, base: _Base, chunk, exc: BaseException):
        """A failed chunk task: once more, one task per case, one after the other (a case that
        kills its worker then takes no innocent task down with it)."""
        out = []
        for index, params in chunk:
            try:
                out.extend(self.submit(base, [(index, params)]).result())
            except Exception as exc2:  # failed again, or a broken executor takes no more work
                row = {"error": f"task failed twice ({_message(exc)}; retry: {_message(exc2)})", "warning": ""}
                out.append((index, row, None))
        return out

    def interrupt(self):
        """After Ctrl-C: cancel what has not started, let what runs finish (locally), and yield
        the results of every finished chunk not yet collected."""
        pending = [f for f in self.futures if f not in self.collected]
        if self.kind == "dask":
            self.executor.cancel([f for f in pending if f.status != "finished"])
        else:
            for f in pending:
                f.cancel()
            if self.kind == "local":
                self.close()
        for f in pending:
            done = f.status == "finished" if self.kind == "dask" else (f.done() and not f.cancelled())
            if done:
                try:
                    result = f.result()
                except BaseException:
                    continue
                self.collected.add(f)
                yield self.futures[f], result

    def close(self) -> None:
        if self.pool is not None:
            self.pool.shutdown(wait=True, cancel_futures=True)
            self.pool = None


def _default_chunk(n_cases: int, n_nodes: int, n_modes: int, runner: _Runner) -> int:
    per_case = 8 * n_nodes * n_modes * 3  # eta, eta_dot, eta_ddot of every mode
    workers = runner.workers if runner.kind == "local" else 1
    size = max(1, min(MAX_CHUNK, CHUNK_BYTES // max(per_case * workers, 1)))
    # enough chunks to keep the workers busy (locally, 4 per thread; on an executor, 16 tasks)
    return min(size, max(1, math.ceil(n_cases / (4 * workers if runner.kind == "local" else 16))))


def _progress_bar(total: int, enabled: bool):
    if not enabled or not sys.stderr.isatty():
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:  # pragma: no cover (tqdm is in the sweep extra)
        return None
    # delay: the bar appears only when the sweep takes longer than a moment.
    return tqdm(total=total, unit="case", desc="sweep", delay=1.0, file=sys.stderr, dynamic_ncols=True)


# ----------------------------------------------------------------------------- sweep()


def sweep(
    grid: Mapping[str, Any] | Sequence[Mapping[str, Any]],
    *,
    model: SuspensionModel | None = None,
    t_span: Sequence[float],
    n_elements: int,
    boundary: Sequence[Any] | None = None,
    initial: Sequence[Any] | None = None,
    metrics: Any = None,
    executor: Any = None,
    progress: bool = True,
    chunk_size: int | None = None,
    keep_histories: bool = False,
    decoupling: str = "rayleigh",
    damped: bool = True,
    settling_band: float = 0.02,
    derivatives: str = "central",
    check_residual: bool = True,
    threads: int | None = None,
) -> SweepResult:
    """Solve every case of ``grid`` and tabulate its metrics.

    Parameters
    ----------
    grid : dict of name -> values, or list of dicts
        A dict is expanded into its Cartesian product (``itertools.product`` order: the last
        key varies fastest); a list of dicts gives the cases explicitly. Names are listed in the
        module docs (``m1``, ``k1``, ``stiffness[0,1]``, ``t_end``, ``n_elements``, ``x0[0]``, ...).
    model : SuspensionModel, optional
        The base model that the cases vary (default: :meth:`SuspensionModel.paper`).
    t_span, n_elements, boundary, initial, decoupling, damped, derivatives
        The base scenario, as in :func:`~tractor_fem.free_response`.
    metrics : names and/or callables, or dict name -> callable, optional
        Default: every built-in metric (see the module docs).
    executor : concurrent.futures.Executor or dask.distributed.Client, optional
        ``None`` runs in this process on a pool of ``os.cpu_count() // threads`` threads, one chunk
        per thread at a time: the Rust batch solve and the NumPy superposition and metrics both
        release the GIL, so threads overlap the two (a single batch call on every core leaves
        the cores idle while the metrics run: about 2x slower at 1e5 elements, see
        docs/sweeps.md), and unlike a process pool nothing is pickled or copied. An executor (a
        Dask client: anything with ``submit``/``gather`` from ``distributed``) gets one task per
        chunk. Results are identical and in grid order whatever runs them.
    progress : bool
        A tqdm bar on stderr, shown only on a terminal and once the sweep has run for 1 s.
    chunk_size : int, optional
        Cases per batch call / task. Default: as many as fit in ``CHUNK_BYTES`` of modal
        solutions over the chunks in flight (at most ``MAX_CHUNK``, and small enough for 4
        chunks per local thread, or 16 tasks on an executor).
    keep_histories : bool
        Keep every case's :class:`~tractor_fem.FreeResponse` in ``result.histories`` (memory
        grows with the sweep; by default only the metrics are kept).
    settling_band : float
        Band of the ``settling_time`` metric, a fraction of each coordinate's peak |x|.
    check_residual : bool
        Compute the scaled residual of every modal solve (as :func:`free_response` does).
    threads : int, optional
        Threads of each batch call (default 1: the local pool or the executor provides the
        parallelism).

    Returns
    -------
    SweepResult

    Raises
    ------
    SweepInterrupted
        On Ctrl-C; its ``result`` holds the finished cases.
    """
    start = time.perf_counter()
    try:
        import pandas as pd
    except ImportError:  # pragma: no cover (pandas is in the sweep extra)
        raise ImportError("sweep: needs pandas (pip install 'tractor_fem[sweep]')") from None

    model = SuspensionModel.paper() if model is None else model
    if not isinstance(model, SuspensionModel):
        raise TypeError(f"model: expected a SuspensionModel, got {type(model).__name__}")
    t1, t2 = as_span("t_span", t_span)
    n = as_count("n_elements", n_elements)
    if (boundary is None) == (initial is None):
        raise ValueError("exactly one of boundary=(x_a, x_b) and initial=(x0, v0) must be given")
    problem, pair = ("boundary", boundary) if boundary is not None else ("initial", initial)
    try:
        first, second = pair
    except (TypeError, ValueError):
        raise TypeError(f"{problem}: expected a pair of vectors") from None
    first = _vector(f"{problem}[0]", first, model.n_dof)
    second = _vector(f"{problem}[1]", second, model.n_dof)
    # One case of the base scenario must fit (batch rows and the physical response): otherwise
    # every case would fail the same way; refuse before starting.
    check_memory(f"n_elements={n} (one case)", 8 * model.n_dof * (n + 1))
    decoupling = one_of("decoupling", decoupling, ("rayleigh", "diagonal"))
    derivatives = one_of("derivatives", derivatives, ("central", "forward"))
    band = as_float("settling_band", settling_band)
    if not 0.0 < band < 1.0:
        raise ValueError(f"settling_band: must be in (0, 1), got {band}")
    for name, flag in (("damped", damped), ("progress", progress), ("keep_histories", keep_histories), ("check_residual", check_residual)):
        if not isinstance(flag, (bool, np.bool_)):
            raise TypeError(f"{name}: expected a bool, got {type(flag).__name__}")
    specs = _metric_specs(metrics)
    keys, cases = expand_grid(grid)
    for k in keys:
        check_parameter(k, model, problem)
    threads = 1 if threads is None else as_count("threads", threads)
    runner = _Runner(executor, workers=max(1, (os.cpu_count() or 1) // threads))
    base = _Base(
        model=model, t_span=(t1, t2), n_elements=n, problem=problem, first=first, second=second,
        decoupling=decoupling, damped=bool(damped), metrics=specs, settling_band=band,
        keep_histories=bool(keep_histories), derivatives=derivatives, check_residual=bool(check_residual),
        threads=threads,
    )
    if chunk_size is None:
        n_max = max([n] + [int(c["n_elements"]) for c in cases if isinstance(c.get("n_elements"), (int, np.integer))])
        chunk_size = _default_chunk(len(cases), n_max + 1, model.n_dof, runner)
    else:
        chunk_size = as_count("chunk_size", chunk_size)
    indexed = list(enumerate(cases))
    chunks = [indexed[i : i + chunk_size] for i in range(0, len(indexed), chunk_size)]

    done: dict[int, tuple[dict[str, Any], Any]] = {}
    bar = _progress_bar(len(cases), bool(progress))
    status = "complete"

    def collect(results) -> None:
        for index, row, hist in results:
            done[index] = (row, hist)
        if bar is not None:
            bar.update(len(results))

    try:
        with _route_warnings():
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

    result = _assemble(pd, keys, cases, done, specs, time.perf_counter() - start, status, chunk_size, runner, bool(keep_histories))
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


def _assemble(pd, keys, cases, done, specs, wall, status, chunk_size, runner, keep) -> SweepResult:
    order = sorted(done)
    metric_cols: dict[str, None] = {}
    for i in order:
        metric_cols.update(dict.fromkeys(k for k in done[i][0] if k not in ("error", "warning")))
    records = []
    for i in order:
        row = {k: cases[i].get(k) for k in keys}
        row.update(done[i][0])
        records.append(row)
    columns = list(keys) + [c for c in metric_cols if c not in keys] + ["error", "warning"]
    table = pd.DataFrame.from_records(records, columns=columns, index=pd.Index(order, name="case", dtype="int64"))
    for c in metric_cols:
        if c in table and table[c].dtype == object:
            try:
                table[c] = pd.to_numeric(table[c])
            except (TypeError, ValueError):
                pass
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
        runner=runner.name,
        histories=tuple(done[i][1] for i in order) if keep else None,
    )


