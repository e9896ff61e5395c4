"""Scenario files for ``tractor-fem run``: a TOML file with a model, a scenario and outputs.

Every problem is reported as :class:`~tractor_fem.errors.ConfigError` with the message
``FILE: key: what is wrong``. See ``examples/paper_scenario.toml`` for a complete file.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConfigError
from .model import SuspensionModel

__all__ = ["Scenario", "load_scenario"]

_TOP = {"model", "scenario", "output"}
_MODEL_TWO_DOF = ("m1", "m2", "k1", "k2", "b1", "b2")
_MODEL_KEYS = {"preset", "mass", "damping", "stiffness", *_MODEL_TWO_DOF}
_SCENARIO_KEYS = {"t_span", "n_elements", "boundary", "initial", "decoupling", "damped", "derivatives"}
_OUTPUT_KEYS = {"format", "plots", "stem"}


@dataclass(frozen=True)
class Scenario:
    model: SuspensionModel
    t_span: tuple[float, float]
    n_elements: int
    boundary: tuple[np.ndarray, np.ndarray] | None
    initial: tuple[np.ndarray, np.ndarray] | None
    decoupling: str
    damped: bool
    derivatives: str
    output_format: str
    plots: bool
    stem: str


class _Reader:
    def __init__(self, path: Path):
        self.path = path

    def fail(self, key: str, message: str) -> ConfigError:
        return ConfigError(f"{self.path}: {key}: {message}")

    def table(self, data: Any, key: str, allowed: set[str], required: bool = True) -> dict[str, Any]:
        if key not in data:
            if required:
                raise self.fail(key, "missing table")
            return {}
        table = data[key]
        if not isinstance(table, dict):
            raise self.fail(key, f"expected a table, got {type(table).__name__}")
        for k in table:
            if k not in allowed:
                raise self.fail(f"{key}.{k}", f"unknown key (allowed: {', '.join(sorted(allowed))})")
        return table

    def number(self, value: Any, key: str, *, positive: bool = False, nonnegative: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(key, f"expected a number, got {type(value).__name__} {value!r}")
        x = float(value)
        if not math.isfinite(x):
            raise self.fail(key, f"must be finite, got {x}")
        if positive and not x > 0:
            raise self.fail(key, f"must be > 0, got {x}")
        if nonnegative and x < 0:
            raise self.fail(key, f"must be >= 0, got {x}")
        return x

    def vector(self, value: Any, key: str, length: int | None = None) -> np.ndarray:
        if not isinstance(value, list):
            raise self.fail(key, f"expected an array of numbers, got {type(value).__name__}")
        out = np.array([self.number(v, f"{key}[{i}]") for i, v in enumerate(value)], dtype=float)
        if length is not None and out.size != length:
            raise self.fail(key, f"expected {length} values, got {out.size}")
        return out

    def matrix(self, value: Any, key: str) -> np.ndarray:
        if not isinstance(value, list) or not value:
            raise self.fail(key, "expected a non-empty array of rows")
        rows = [self.vector(r, f"{key}[{i}]") for i, r in enumerate(value)]
        if any(r.size != len(rows) for r in rows):
            raise self.fail(key, "expected a square matrix")
        return np.array(rows)

    def choice(self, value: Any, key: str, choices: tuple[str, ...]) -> str:
        if not isinstance(value, str) or value not in choices:
            raise self.fail(key, f"expected one of {', '.join(choices)}, got {value!r}")
        return value

    def boolean(self, value: Any, key: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(key, f"expected true or false, got {value!r}")
        return value


def _model(r: _Reader, table: dict[str, Any]) -> SuspensionModel:
    keys = set(table)
    if "preset" in keys:
        if keys != {"preset"}:
            raise r.fail("model", "give either preset or parameters, not both")
        r.choice(table["preset"], "model.preset", ("paper",))
        return SuspensionModel.paper()
    two = keys & set(_MODEL_TWO_DOF)
    mats = keys & {"mass", "damping", "stiffness"}
    if two and mats:
        raise r.fail("model", "give either m1..b2 or the mass/damping/stiffness matrices, not both")
    try:
        if two:
            missing = [k for k in _MODEL_TWO_DOF if k not in table]
            if missing:
                raise r.fail(f"model.{missing[0]}", "missing")
            vals = {k: r.number(table[k], f"model.{k}", nonnegative=True) for k in _MODEL_TWO_DOF}
            return SuspensionModel.two_dof(**vals)
        if mats:
            for k in ("mass", "damping", "stiffness"):
                if k not in table:
                    raise r.fail(f"model.{k}", "missing")
            m = r.matrix(table["mass"], "model.mass")
            return SuspensionModel(
                mass=m, damping=r.matrix(table["damping"], "model.damping"), stiffness=r.matrix(table["stiffness"], "model.stiffness")
            )
    except (ValueError, TypeError) as exc:
        if isinstance(exc, ConfigError):
            raise
        raise r.fail("model", str(exc)) from None
    raise r.fail("model", "empty: give preset = \"paper\", m1..b2, or mass/damping/stiffness")


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file."""
    path = Path(path)
    r = _Reader(path)
    try:
        text = path.read_bytes()
    except FileNotFoundError:
        raise ConfigError(f"{path}: file: does not exist") from None
    except OSError as exc:
        raise ConfigError(f"{path}: file: cannot be read ({exc.strerror})") from None
    try:
        data = tomllib.loads(text.decode("utf-8"))
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: file: not UTF-8 text") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: toml: {exc}") from None
    for k in data:
        if k not in _TOP:
            raise r.fail(k, f"unknown table (allowed: {', '.join(sorted(_TOP))})")
    model = _model(r, r.table(data, "model", _MODEL_KEYS))
    sc = r.table(data, "scenario", _SCENARIO_KEYS)
    out = r.table(data, "output", _OUTPUT_KEYS, required=False)

    if "t_span" not in sc:
        raise r.fail("scenario.t_span", "missing")
    span = r.vector(sc["t_span"], "scenario.t_span", 2)
    if not span[1] > span[0]:
        raise r.fail("scenario.t_span", f"must satisfy t1 < t2, got {list(span)}")
    if "n_elements" not in sc:
        raise r.fail("scenario.n_elements", "missing")
    n = sc["n_elements"]
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise r.fail("scenario.n_elements", f"expected an integer >= 1, got {n!r}")
    nd = model.n_dof
    boundary = initial = None
    if ("boundary" in sc) == ("initial" in sc):
        raise r.fail("scenario", "give exactly one of boundary and initial")
    if "boundary" in sc:
        b = sc["boundary"]
        if not isinstance(b, dict) or set(b) != {"start", "end"}:
            raise r.fail("scenario.boundary", "expected a table with keys start and end (displacements, m)")
        boundary = (r.vector(b["start"], "scenario.boundary.start", nd), r.vector(b["end"], "scenario.boundary.end", nd))
    else:
        b = sc["initial"]
        if not isinstance(b, dict) or set(b) != {"displacement", "velocity"}:
            raise r.fail("scenario.initial", "expected a table with keys displacement (m) and velocity (m/s)")
        initial = (
            r.vector(b["displacement"], "scenario.initial.displacement", nd),
            r.vector(b["velocity"], "scenario.initial.velocity", nd),
        )
    return Scenario(
        model=model,
        t_span=(float(span[0]), float(span[1])),
        n_elements=n,
        boundary=boundary,
        initial=initial,
        decoupling=r.choice(sc.get("decoupling", "rayleigh"), "scenario.decoupling", ("rayleigh", "diagonal", "coupled")),
        damped=r.boolean(sc.get("damped", True), "scenario.damped"),
        derivatives=r.choice(sc.get("derivatives", "central"), "scenario.derivatives", ("central", "forward", "none")),
        output_format=r.choice(out.get("format", "csv"), "output.format", ("csv", "npz")),
        plots=r.boolean(out.get("plots", True), "output.plots"),
        stem=_stem(r, out.get("stem", "response")),
    )


def _stem(r: _Reader, value: Any) -> str:
    if not isinstance(value, str) or not value or "/" in value or "\\" in value or value.startswith("."):
        raise r.fail("output.stem", f"expected a plain file name stem, got {value!r}")
    return value
