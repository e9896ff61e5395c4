"""Metrics of a sweep: the built-in ones (see :mod:`tractor_fem.sweep`), the checks of the
``metrics=`` argument, and the evaluation of every metric on one response."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from typing import Any

import numpy as np
import numpy.typing as npt

from .._sweep_names import BUILTIN_METRICS, RESERVED_COLUMNS
from ..response import FreeResponse

__all__ = ["MetricError", "MetricSpec", "evaluate", "metric_specs", "plain_value"]

FloatArray = npt.NDArray[np.float64]
#: ``(column name, built-in metric name or callable)``.
MetricSpec = tuple[str, str | Callable[[FreeResponse], Any]]


class MetricError(Exception):
    """A user metric raised ``__cause__`` (kept as it is, with its traceback); ``metric`` names it.
    Shown as ``"OriginalType: metric NAME: original message"``."""

    def __init__(self, metric: str, cause: BaseException) -> None:
        super().__init__(f"metric {metric}: {cause}")
        self.metric = metric
        self.__cause__ = cause

    def describe(self) -> str:
        cause = self.__cause__
        return f"{type(cause).__name__}: {self}"


def plain_value(value: Any) -> Any:
    """numpy scalars as Python scalars, sequences as tuples (for the table)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple, np.ndarray)):
        return tuple(plain_value(v) for v in value)
    return value


def _per(prefix: str, values: Iterable[float]) -> dict[str, float]:
    return {f"{prefix}_{i + 1}": float(v) for i, v in enumerate(values)}


def _decay_rates(omega2: FloatArray, damping: FloatArray) -> FloatArray:
    """``-max Re(lambda)`` of ``lambda^2 + B lambda + w^2 = 0`` per mode (1/s)."""
    disc = damping * damping - 4.0 * omega2
    root = np.sqrt(np.maximum(disc, 0.0))
    out: FloatArray = np.where(disc > 0.0, 0.5 * (damping - root), 0.5 * damping)
    return out


def _mode_bounds(omega2: FloatArray, damping: FloatArray, eta: FloatArray, rate: FloatArray) -> FloatArray:
    """Per mode, a bound of ``|eta_i(s)|`` for every ``s >= t`` of ``eta'' + B_i eta' + w_i^2 eta
    = 0`` from its state ``eta_i(t)``, ``eta_i'(t)``. With ``w_i^2 > 0`` and ``B_i >= 0`` the
    mode's energy ``(eta'^2 + w_i^2 eta^2) / 2`` cannot grow (its rate is ``-B_i eta'^2``), so
    ``|eta_i| <= sqrt(eta_i^2 + (eta_i' / w_i)^2)`` from then on, whatever the damping regime. A
    rigid-body mode (``w_i^2 = 0``) moves on by at most ``|eta_i'| / B_i``; any other mode that is
    not at rest may grow without bound (inf)."""
    out: FloatArray = np.full(eta.shape, np.inf)
    for i, (w2, b, e, d) in enumerate(zip(omega2, damping, eta, rate, strict=True)):
        if e == 0.0 and d == 0.0:
            out[i] = 0.0
        elif w2 > 0.0 and b >= 0.0:
            out[i] = math.hypot(e, d / math.sqrt(w2))
        elif w2 == 0.0 and d == 0.0:
            out[i] = abs(e)
        elif w2 == 0.0 and b > 0.0:
            out[i] = abs(e) + abs(d) / b
    return out


def _future_bounds(r: FreeResponse) -> FloatArray:
    """Per coordinate, a bound of ``|x_j(s)|`` for every ``s >= t2`` had the free motion gone on
    past the horizon: ``sum_i |phi_hat[j, i]| * bound_i`` (:func:`_mode_bounds` at the last node,
    for the decoupled modal equations the response solves). inf without the modal rates."""
    rates = r.eta_dot
    if rates is None:
        return np.full(r.x.shape[1], np.inf)
    modes = _mode_bounds(
        np.asarray(r.modal.omega2, dtype=np.float64),
        np.asarray(r.modal_damping, dtype=np.float64),
        np.asarray(r.eta[-1], dtype=np.float64),
        np.asarray(rates[-1], dtype=np.float64),
    )
    with np.errstate(invalid="ignore"):  # 0 * inf: a mode that does not move the coordinate
        terms = np.abs(np.asarray(r.modal.phi_hat, dtype=np.float64)) * modes
    out: FloatArray = np.where(np.abs(r.modal.phi_hat) == 0.0, 0.0, terms).sum(axis=1)
    return out


def _settling(t: FloatArray, rows: FloatArray, band: float, future: FloatArray) -> dict[str, float]:
    """``settling_time_j``: the time from ``t[0]`` to the node after the last one where ``|x_j|``
    is outside ``band * peak_j``, reported only where ``future[j]`` (:func:`_future_bounds`: a
    bound of ``|x_j|`` after ``t2``) is inside the band too. The nodes alone cannot tell a motion
    that has settled from one that is crossing zero at the end of the horizon (or is pinned there,
    in a two-point problem); the bound can: it is made of each mode's energy (displacement and
    rate), which a zero crossing does not hide. The motion then stays in the band from the
    reported time on, past the horizon as well. NaN where it is not shown to (conservative: the
    bound adds the modes' amplitudes); 0 where ``x_j`` is 0 throughout."""
    out = {}
    for j, xj in enumerate(rows):
        peak = max(float(xj.max()), -float(xj.min()))
        outside = np.abs(xj) > band * peak
        last = xj.size - 1 - int(np.argmax(outside[::-1]))  # the last node outside the band
        if peak == 0.0 or not outside[last]:
            value = 0.0
        elif last == xj.size - 1 or not future[j] <= band * peak:
            value = math.nan
        else:
            value = float(t[last + 1] - t[0])
        out[f"settling_time_{j + 1}"] = value
    return out


def _peaks(rows: FloatArray) -> FloatArray:
    out: FloatArray = np.maximum(rows.max(axis=1), -rows.min(axis=1))
    return out


def _rms(t: FloatArray, rows: FloatArray) -> FloatArray:
    """Trapezoidal RMS over the equal elements of a sweep's mesh."""
    sq = np.einsum("ij,ij->i", rows, rows)
    if t.size > 1:
        sq = sq - 0.5 * (rows[:, 0] ** 2 + rows[:, -1] ** 2)
    out: FloatArray = np.sqrt(sq / (t.size - 1))
    return out


class _Rows:
    """``x`` and ``a`` of a response as contiguous rows (one coordinate a row), made once per
    case: reductions over a contiguous row are several times faster than down a column."""

    def __init__(self, r: FreeResponse) -> None:
        self.r = r
        self._cache: dict[str, FloatArray] = {}

    def __getitem__(self, name: str) -> FloatArray:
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
        return _settling(r.t, rows["x"], band, _future_bounds(r))
    raise AssertionError(name)  # pragma: no cover (names are checked up front)


def metric_specs(metrics: Any, parameters: Iterable[str] = ()) -> tuple[MetricSpec, ...]:
    """The checked ``metrics=`` argument (``None``: every built-in metric). Refuses unknown
    names, duplicates, and a metric named like a grid parameter or a reserved column
    (``case``, ``error``, ``warning``): its column would overwrite or hide the other."""
    if metrics is None:
        metrics = list(BUILTIN_METRICS)
    if isinstance(metrics, (str, bytes)) or callable(metrics):
        metrics = [metrics]
    items = list(metrics.items()) if isinstance(metrics, Mapping) else [(None, m) for m in metrics]
    specs: list[MetricSpec] = []
    for name, m in items:
        if isinstance(m, str):
            if m not in BUILTIN_METRICS:
                raise ValueError(f"metrics: unknown metric {m!r} (built-in: {', '.join(BUILTIN_METRICS)}; or pass a callable)")
            specs.append((m if name is None else str(name), m))
        elif callable(m):
            specs.append((str(getattr(m, "__name__", "metric")) if name is None else str(name), m))
        else:
            raise TypeError(f"metrics: expected names of built-in metrics or callables, got {type(m).__name__}")
    names = [n for n, _ in specs]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ValueError(f"metrics: duplicate name(s) {sorted(dup)}; pass a dict {{name: callable}}")
    params = set(parameters)
    for n in names:
        if n in RESERVED_COLUMNS:
            raise ValueError(
                f"metrics: {n!r} is a reserved column of the sweep table ({', '.join(RESERVED_COLUMNS)}); rename the metric"
            )
        if n in params:
            raise ValueError(f"metrics: metric {n!r} has the name of the grid parameter {n!r}; rename the metric")
    return tuple(specs)


def evaluate(metrics: tuple[MetricSpec, ...], band: float, r: FreeResponse, parameters: Iterable[str]) -> dict[str, Any]:
    """The metric columns of one response. A user metric that raises raises
    :class:`MetricError` (the original exception chained); one that returns a column already
    taken (a grid parameter, a reserved column, another metric's column) raises ValueError."""
    row: dict[str, Any] = {}
    rows = _Rows(r)
    params = set(parameters)
    taken = params | set(RESERVED_COLUMNS)
    for name, m in metrics:
        if isinstance(m, str):
            values = _builtin(m, r, rows, band)
        else:
            try:
                value = m(r)
            except Exception as exc:
                raise MetricError(name, exc) from exc
            values = (
                {str(k): plain_value(v) for k, v in value.items()} if isinstance(value, Mapping) else {name: plain_value(value)}
            )
        for col in values:
            if col in taken or col in row:
                what = (
                    "a grid parameter"
                    if col in params
                    else "a reserved column"
                    if col in RESERVED_COLUMNS
                    else "another metric's column"
                )
                raise ValueError(f"metric {name}: column {col!r} is {what}; rename it")
        row.update(values)
    return row
