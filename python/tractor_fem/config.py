"""Scenario files for ``tractor-fem run``: a TOML file with a model, a scenario and outputs.

Every problem is reported as :class:`~tractor_fem.errors.ConfigError` with the message
``FILE: key: what is wrong``. See ``examples/paper_scenario.toml`` for a complete file, and
``examples/field_run.toml`` for the optional ``[excitation]`` table of a run (a road, a measured
profile, a bump or a load table; :func:`tractor_fem.forced_response`).
"""

from __future__ import annotations

import math
import tomllib
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

from ._sweep_names import BUILTIN_METRICS, Parameter, check_aliases, check_parameter, metric_columns
from ._validation import as_count, as_float, one_condition, one_of
from .errors import ConfigError, ExcitationWarning
from .modal import check_rates
from .model import TWO_DOF_PARAMETERS, SuspensionModel
from .problem import MOST_ELEMENTS, too_many_elements
from .road import ISO8608_BAND, ISO8608_CLASSES, Road, contact_inputs

_T = TypeVar("_T")

#: Largest configuration file read (bytes): a bigger one (or an endless one such as /dev/zero)
#: is refused before it is parsed.
MAX_CONFIG_BYTES = 8 * 2**20
#: Deepest nesting of arrays and tables accepted in a configuration file.
MAX_NESTING = 16

__all__ = ["Excitation", "Scenario", "SweepConfig", "load_scenario", "load_sweep"]

_TOP = {"model", "scenario", "output"}
_RUN_TOP = _TOP | {"excitation"}
_MODEL_KEYS = {"preset", "mass", "damping", "stiffness", *TWO_DOF_PARAMETERS}
_SCENARIO_KEYS = {"t_span", "n_elements", "boundary", "initial", "decoupling", "damped", "derivatives", "order"}
_OUTPUT_KEYS = {"format", "plots", "stem", "every"}
#: The forms of ``[excitation]`` (exactly one) and the keys each takes beside it.
_CONTACT_KEYS = {"wheelbase", "contacts"}
_EXCITATION_FORMS = {
    "road": {"speed", "seed", "length", *_CONTACT_KEYS},
    "profile": {"speed", *_CONTACT_KEYS},
    "bump": {"speed", *_CONTACT_KEYS},
    "load": set(),
}
_EXCITATION_KEYS = set(_EXCITATION_FORMS).union(*_EXCITATION_FORMS.values())
_BUMP_KEYS = {"height", "length", "at"}


@dataclass(frozen=True, eq=False)  # arrays inside
class Excitation:
    """The ``[excitation]`` table of a run: ``kind`` is the form given (``"road"``,
    ``"profile"``, ``"bump"`` or ``"load"``); ``ground`` the :class:`~tractor_fem.road.Road`
    under the model's (front) contact for the first three; for ``"load"`` the table's
    ``load_times`` (s, strictly increasing) and ``load_values`` (N, one column per coordinate).

    One contact: ``ground`` is the single input of :func:`~tractor_fem.forced_response`
    (``R = 1``). Two contacts (``wheelbase`` and ``contacts``): ``ground_springs`` and
    ``ground_dampers`` are ``G_k``, ``G_b`` of shape ``(n_dof, 2)`` (the ground load is
    ``G_k z + G_b z'``, for any damping), ``influence`` the static ``R = K^-1 G_k``, ``inputs``
    the front road and the rear one ``wheelbase`` m behind it; ``contacts`` the two coordinates
    (0-based) on their ground springs."""

    kind: str
    source: str
    ground: Road | None = None
    load_times: np.ndarray | None = None
    load_values: np.ndarray | None = None
    influence: np.ndarray | None = None
    ground_springs: np.ndarray | None = None
    ground_dampers: np.ndarray | None = None
    inputs: tuple[Road, ...] = ()
    contacts: tuple[int, ...] = ()
    wheelbase: float | None = None

    @property
    def ground_input(self) -> Any:
        """The ``ground=`` argument of :func:`~tractor_fem.forced_response`: the road, or
        ``(ground_springs, ground_dampers, inputs)`` with two contacts; None for a load table."""
        if self.ground_springs is not None and self.ground_dampers is not None:
            return (self.ground_springs, self.ground_dampers, list(self.inputs))
        return self.ground

    def load_input(self, t: npt.NDArray[np.float64]) -> Any:
        """The ``load=`` argument of :func:`~tractor_fem.forced_response` on the node times
        ``t``: the table's rows, when they are those times (nodal values, linear between them);
        else the table as a load that is linear between its rows, whose rows are its kinks (so
        each element integrates it exactly, however many rows it holds: a 1 ms pulse within 5 ms
        elements was read at the nodes only, and lost). None for a ground input."""
        if self.load_times is None or self.load_values is None:
            return None
        if np.array_equal(self.load_times, t):
            return self.load_values
        return TableLoad(self.load_times, self.load_values)


class TableLoad:
    """A load table as a callable ``f(t) -> (len(t), n_dof)``, linear between its rows at
    ``times`` (s, increasing), with ``kinks(t1, t2)``, the row times inside ``(t1, t2)``."""

    def __init__(self, times: npt.NDArray[np.float64], values: npt.NDArray[np.float64]) -> None:
        self.times, self.values = times, values

    def __call__(self, t: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        return np.column_stack([np.interp(t, self.times, self.values[:, j]) for j in range(self.values.shape[1])])

    def kinks(self, t1: float, t2: float) -> npt.NDArray[np.float64]:
        lo, hi = np.searchsorted(self.times, t1, side="right"), np.searchsorted(self.times, t2, side="left")
        return self.times[lo:hi]


@dataclass(frozen=True)
class Scenario:
    """A scenario file: the model, the problem (exactly one of ``boundary`` and ``initial``, each
    a pair of vectors: displacements in m / velocities in m/s), the options of
    :func:`~tractor_fem.free_response` (``order``: the element degree, 1, 2 or 3) and the outputs
    (``output_every``: every k-th node is written, ``[output] every``)."""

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
    excitation: Excitation | None = None
    order: int = 1
    output_every: int = 1


class ConfigReader:
    def __init__(self, path: Path) -> None:
        self.path = path

    def fail(self, key: str, message: str) -> ConfigError:
        return ConfigError(f"{self.path}: {key}: {message}")

    def checked(self, check: Callable[..., _T], key: str, value: Any, *args: Any, **kwargs: Any) -> _T:
        """``check(key, value, ...)`` of ``_validation``, its error as a :class:`ConfigError`
        (the message already starts with ``key:``)."""
        try:
            return check(key, value, *args, **kwargs)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"{self.path}: {exc}") from exc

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
        return self.checked(as_float, key, value, positive=positive, nonnegative=nonnegative)

    def count(self, value: Any, key: str) -> int:
        return self.checked(as_count, key, value)

    def vector(self, value: Any, key: str, length: int | None = None) -> npt.NDArray[np.float64]:
        if not isinstance(value, list):
            raise self.fail(key, f"expected an array of numbers, got {type(value).__name__}")
        out = np.array([self.number(v, f"{key}[{i}]") for i, v in enumerate(value)], dtype=float)
        if length is not None and out.size != length:
            raise self.fail(key, f"expected {length} values, got {out.size}")
        return out

    def matrix(self, value: Any, key: str) -> npt.NDArray[np.float64]:
        if not isinstance(value, list) or not value:
            raise self.fail(key, "expected a non-empty array of rows")
        rows = [self.vector(r, f"{key}[{i}]") for i, r in enumerate(value)]
        if any(r.size != len(rows) for r in rows):
            raise self.fail(key, "expected a square matrix")
        return np.array(rows)

    def data_file(self, value: Any, key: str) -> Path:
        """A data file named by ``key``, relative to the configuration file's folder."""
        if not isinstance(value, str) or not value:
            raise self.fail(key, f"expected a file name, got {value!r}")
        path = (self.path.parent / value).resolve()
        if not path.is_file():
            raise self.fail(key, f"no such file {str(path)!r}")
        return path

    def choice(self, value: Any, key: str, choices: tuple[str, ...]) -> str:
        return self.checked(one_of, key, value, choices)

    def boolean(self, value: Any, key: str) -> bool:
        if not isinstance(value, bool):
            raise self.fail(key, f"expected true or false, got {value!r}")
        return value

    def model(self, table: dict[str, Any], presets: Mapping[str, Callable[[], SuspensionModel]]) -> SuspensionModel:
        """The ``[model]`` table: ``preset`` (a name of ``presets``), the two-DOF parameters
        ``m1..b2``, or the ``mass``/``damping``/``stiffness`` matrices; other keys are the caller's."""
        keys = set(table)
        if "preset" in keys:
            if keys != {"preset"}:
                raise self.fail("model", "give either preset or parameters, not both")
            return presets[self.choice(table["preset"], "model.preset", tuple(presets))]()
        two = keys & set(TWO_DOF_PARAMETERS)
        mats = keys & {"mass", "damping", "stiffness"}
        if two and mats:
            raise self.fail("model", "give either m1..b2 or the mass/damping/stiffness matrices, not both")
        try:
            if two:
                missing = [k for k in TWO_DOF_PARAMETERS if k not in table]
                if missing:
                    raise self.fail(f"model.{missing[0]}", "missing")
                # masses > 0, springs and dampers >= 0 (as two_dof checks them), each named by its key
                vals = {
                    k: self.number(table[k], f"model.{k}", positive=k.startswith("m"), nonnegative=not k.startswith("m"))
                    for k in TWO_DOF_PARAMETERS
                }
                model = SuspensionModel.two_dof(**vals)
                check_rates(model)
                return model
            if mats:
                for k in ("mass", "damping", "stiffness"):
                    if k not in table:
                        raise self.fail(f"model.{k}", "missing")
                model = SuspensionModel(
                    mass=self.matrix(table["mass"], "model.mass"),
                    damping=self.matrix(table["damping"], "model.damping"),
                    stiffness=self.matrix(table["stiffness"], "model.stiffness"),
                )
                check_rates(model)  # each entry finite, k / m beyond float64: refused here, by the file
                return model
        except ConfigError:
            raise
        except (ValueError, TypeError) as exc:
            raise self.fail("model", str(exc).removeprefix("model: ")) from None
        names = " or ".join(f'"{name}"' for name in presets)
        raise self.fail("model", f"empty: give preset = {names}, m1..b2, or mass/damping/stiffness")


def read_toml(path: Path) -> tuple[ConfigReader, dict[str, Any]]:
    r = ConfigReader(path)
    try:
        with open(path, "rb") as fh:
            text = fh.read(MAX_CONFIG_BYTES + 1)
    except FileNotFoundError:
        raise ConfigError(f"{path}: file: does not exist") from None
    except OSError as exc:
        raise ConfigError(f"{path}: file: cannot be read ({exc.strerror or exc})") from None
    if len(text) > MAX_CONFIG_BYTES:
        raise r.fail("file", f"larger than {MAX_CONFIG_BYTES // 2**20} MiB; not a configuration file")
    try:
        data = tomllib.loads(text.decode("utf-8"))
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: file: not UTF-8 text") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: toml: {exc}") from None
    except RecursionError:
        raise r.fail("toml", f"arrays or tables nested too deeply (at most {MAX_NESTING} levels)") from None
    except ValueError as exc:  # e.g. an integer of more than 4300 digits
        raise r.fail("toml", " ".join(str(exc).split(":")[0].split())) from None
    _check_nesting(r, data, "", 0)
    return r, data


def _check_nesting(r: ConfigReader, value: Any, key: str, depth: int) -> None:
    if depth > MAX_NESTING:
        raise r.fail(key or "toml", f"nested more than {MAX_NESTING} levels deep")
    if isinstance(value, dict):
        for k, v in value.items():
            _check_nesting(r, v, f"{key}.{k}" if key else str(k), depth + 1)
    elif isinstance(value, list):
        for i, v in enumerate(value):
            _check_nesting(r, v, f"{key}[{i}]", depth + 1)


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a scenario file."""
    path = Path(path)
    r, data = read_toml(path)
    return _scenario(r, data, _RUN_TOP)


def _scenario(r: ConfigReader, data: dict[str, Any], top: set[str]) -> Scenario:
    for k in data:
        if k not in top:
            raise r.fail(k, f"unknown table (allowed: {', '.join(sorted(top))})")
    model = r.model(r.table(data, "model", _MODEL_KEYS), {"paper": SuspensionModel.paper})
    sc = r.table(data, "scenario", _SCENARIO_KEYS)
    out = r.table(data, "output", _OUTPUT_KEYS, required=False)

    if "t_span" not in sc:
        raise r.fail("scenario.t_span", "missing")
    span = r.vector(sc["t_span"], "scenario.t_span", 2)
    if not span[1] > span[0]:
        raise r.fail("scenario.t_span", f"must satisfy t1 < t2, got [{float(span[0])}, {float(span[1])}]")
    if not math.isfinite(float(span[1]) - float(span[0])):
        raise r.fail("scenario.t_span", f"the horizon t2 - t1 of [{float(span[0])}, {float(span[1])}] is beyond float64")
    if "n_elements" not in sc:
        raise r.fail("scenario.n_elements", "missing")
    n = r.count(sc["n_elements"], "scenario.n_elements")
    if n > MOST_ELEMENTS:
        raise r.fail("scenario.n_elements", too_many_elements(n))
    nd = model.n_dof
    boundary = initial = None
    try:
        kind, _ = one_condition(sc.get("boundary"), sc.get("initial"))
    except ValueError:
        raise r.fail("scenario", "give exactly one of boundary and initial") from None
    if kind == "boundary":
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
        derivatives=r.choice(sc.get("derivatives", "auto"), "scenario.derivatives", ("auto", "central", "forward", "none")),
        output_format=r.choice(out.get("format", "csv"), "output.format", ("csv", "npz")),
        plots=r.boolean(out.get("plots", True), "output.plots"),
        stem=_stem(r, out.get("stem", "response")),
        excitation=_excitation(r, data, model, (float(span[0]), float(span[1]))) if "excitation" in data else None,
        order=_order(r, sc.get("order", 1)),
        output_every=r.count(out.get("every", 1), "output.every"),
    )


def _order(r: ConfigReader, value: Any) -> int:
    """``scenario.order``: the polynomial degree of the time elements, 1, 2 or 3."""
    order = r.count(value, "scenario.order")
    if order not in (1, 2, 3):
        raise r.fail("scenario.order", f"expected an element degree 1, 2 or 3, got {order}")
    return order


def _excitation(r: ConfigReader, data: dict[str, Any], model: SuspensionModel, t_span: tuple[float, float]) -> Excitation:
    """The ``[excitation]`` table: exactly one of ``road`` (ISO 8608 class, with ``speed``,
    ``seed``, ``length``), ``profile`` (a CSV/NPY file of distance m, height m, with
    ``speed``), ``bump`` (``{height, length, at}`` m, with ``speed``) and ``load`` (a CSV file:
    time s, then one force column per coordinate, N).

    The ground forms take two contacts with ``wheelbase`` (m, > 0) and ``contacts = [front,
    rear]`` (0-based coordinates on the ground springs): the rear contact drives the same
    profile ``wheelbase`` m behind the front one. A road or a profile then starts under the rear
    contact (the front one ``wheelbase`` m further along) and must reach as far as the front
    contact drives; a bump starts where it does with one contact, the rear contact meets it
    ``wheelbase / speed`` s after the front one."""
    n_dof = model.n_dof
    ex = r.table(data, "excitation", _EXCITATION_KEYS)
    forms = [k for k in _EXCITATION_FORMS if k in ex]
    if len(forms) != 1:
        given = f"got {' and '.join(forms)}" if forms else "got none"
        raise r.fail("excitation", f"give exactly one of road, profile, bump and load ({given})")
    kind = forms[0]
    for k in ex:
        if k != kind and k not in _EXCITATION_FORMS[kind]:
            others = ", ".join(sorted(_EXCITATION_FORMS[kind]))
            raise r.fail(
                f"excitation.{k}", f"not used with {kind} ({'it takes ' + others if others else 'it takes no other key'})"
            )
    if kind == "load":
        path = r.data_file(ex["load"], "excitation.load")
        times, values = _load_table(r, path, n_dof, t_span)
        return Excitation(kind, str(path), load_times=times, load_values=values)
    if "speed" not in ex:
        raise r.fail("excitation.speed", "missing (forward speed, m/s)")
    speed = r.number(ex["speed"], "excitation.speed", positive=True)
    paired = sorted(_CONTACT_KEYS & set(ex))
    wheelbase: float | None = None
    contacts: tuple[int, ...] = ()
    influence = springs = dampers = None
    if len(paired) == 1:
        other = (_CONTACT_KEYS - set(paired)).pop()
        raise r.fail(f"excitation.{paired[0]}", f"needs {other} too (two contacts: wheelbase = m, contacts = [front, rear])")
    if paired:
        wheelbase = r.number(ex["wheelbase"], "excitation.wheelbase", positive=True)
        contacts = _contacts(r, ex["contacts"], n_dof)
        springs, dampers, influence = _contact_ground(r, model, contacts)
    shift = 0.0 if wheelbase is None else wheelbase
    key = f"excitation.{kind}"
    try:
        if kind == "road":
            letter = ex["road"]
            if not isinstance(letter, str) or letter not in ISO8608_CLASSES:
                raise r.fail(key, f"expected an ISO 8608 class A-H, got {letter!r}")
            seed = r.checked(as_count, "excitation.seed", ex.get("seed", 0), minimum=0)
            shortest = 1.0 / ISO8608_BAND[0]
            # by default the road the contacts drive over, from under the rear one at t1
            length = max(_DEFAULT_MIN_LENGTH, shift + speed * (t_span[1] - t_span[0]))
            start = shift - speed * t_span[0]
            if "length" in ex:
                start = shift  # a profile of that length from s = 0 at t = 0, as a file's
                key = "excitation.length"
                length = r.number(ex["length"], key, positive=True)
                if length < shortest:
                    raise r.fail(
                        key,
                        f"must be at least the longest ISO 8608 wavelength {shortest:.4g} m, got {length:g}",
                    )
            road = Road.iso8608(letter, speed=speed, length=length, seed=seed, start=start)
            source = f"ISO 8608 class {letter}, seed {seed}, {length:g} m at {speed:g} m/s"
        elif kind == "profile":
            path = r.data_file(ex["profile"], key)
            road = Road.from_file(path, speed=speed)
            if wheelbase is not None:
                road = Road(road.profile, road.speed, start=road.start + wheelbase)
            source = f"profile {path.name} at {speed:g} m/s"
        else:
            bump = ex["bump"]
            if not isinstance(bump, dict) or set(bump) != _BUMP_KEYS:
                raise r.fail(key, "expected a table {height = m, length = m, at = m}")
            vals = {k: r.number(bump[k], f"{key}.{k}") for k in sorted(_BUMP_KEYS)}
            road = Road.bump(vals["at"], vals["length"], vals["height"], speed=speed)
            source = f"half-sine bump {vals['height']:g} m high, {vals['length']:g} m long at {vals['at']:g} m, {speed:g} m/s"
        if wheelbase is None:
            inputs = [road]
            road.check_covers(t_span)
        else:
            inputs = contact_inputs(road, (0.0, wheelbase))
            for which, c, ground in zip(("front", "rear"), contacts, inputs, strict=True):
                try:
                    ground.check_covers(t_span)
                except ValueError as exc:
                    raise ValueError(f"the {which} contact (coordinate {c}): {str(exc).removeprefix('t: ')}") from None
        if kind == "bump":
            names = (
                ["the contact"]
                if wheelbase is None
                else [f"the {w} contact (coordinate {c})" for w, c in zip(("front", "rear"), contacts, strict=True)]
            )
            _check_bump_met(r, key, vals["at"], vals["length"], inputs, names, t_span)
    except ConfigError:
        raise
    except MemoryError as exc:  # the input is sized by the file (length, or speed x horizon; a profile)
        if kind == "road" and "length" not in ex:
            driven = f"the road driven over the {t_span[1] - t_span[0]:g} s of scenario.t_span at this speed"
            raise r.fail("excitation.speed", f"{driven}: {exc}") from None
        raise r.fail("excitation.length" if kind == "road" else key, str(exc)) from None
    except (ValueError, TypeError) as exc:
        msg = profile_message(path, exc) if kind == "profile" else str(exc)
        for prefix in ("path: ", "t: ", f"{key.rpartition('.')[2]}: "):
            msg = msg.removeprefix(prefix)
        raise r.fail(key, msg) from None
    if wheelbase is None:
        return Excitation(kind, source, ground=road)
    source += f"; wheelbase {wheelbase:g} m"
    return Excitation(
        kind,
        source,
        ground=road,
        influence=influence,
        ground_springs=springs,
        ground_dampers=dampers,
        inputs=tuple(inputs),
        contacts=contacts,
        wheelbase=wheelbase,
    )


def _contacts(r: ConfigReader, value: Any, n_dof: int) -> tuple[int, int]:
    """``excitation.contacts``: two distinct 0-based coordinates, the front and the rear contact."""
    key = "excitation.contacts"
    if not isinstance(value, list) or len(value) != 2:
        raise r.fail(key, f"expected two coordinates [front, rear] (0-based), got {value!r}")
    out = []
    for i, v in enumerate(value):
        c = r.checked(as_count, f"{key}[{i}]", v, minimum=0)
        if c >= n_dof:
            raise r.fail(f"{key}[{i}]", f"coordinate {c} is out of range: the model has coordinates 0 to {n_dof - 1}")
        out.append(c)
    if out[0] == out[1]:
        raise r.fail(key, f"the front and the rear contact are the same coordinate {out[0]}")
    return out[0], out[1]


def _contact_ground(
    r: ConfigReader, model: SuspensionModel, contacts: tuple[int, int]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """``(G_k, G_b, R)`` of two contacts on a chain model, whose ground springs and dampers are
    ``K 1`` and ``B 1`` (as with one contact, ``R = 1``): column ``k`` of ``G_k`` (``G_b``) is the
    ground spring (damper) of contact ``c_k``, ``(K 1)[c_k] e_(c_k)``, so that the ground load is
    ``G_k z + G_b z'`` whatever the damping; ``R = K^-1 G_k`` is the static influence (column
    ``k``: the displacement when only the ground under contact ``k`` rises by 1 m; ``R 1 = 1``)."""
    key = "excitation.contacts"
    k, b = model.stiffness, model.damping
    n = model.n_dof
    ones = np.ones(n)
    kg, bg = k @ ones, b @ ones
    # the tolerances forced_response uses to tell the contacts of an influence matrix
    scale_k = float(np.max(np.abs(k).sum(axis=1)))
    scale_b = float(np.max(np.abs(b).sum(axis=1)))
    for i, c in enumerate(contacts):
        if not abs(kg[c]) > 1e-12 * scale_k:
            on = [j for j in range(n) if abs(kg[j]) > 1e-12 * scale_k]
            raise r.fail(
                f"{key}[{i}]", f"coordinate {c} has no ground spring (K 1 is 0 there; the ground springs are on {on or 'none'})"
            )
    for j in range(n):
        if j not in contacts and (abs(kg[j]) > 1e-12 * scale_k or abs(bg[j]) > 1e-12 * scale_b):
            raise r.fail(key, f"coordinate {j} is on the ground too (K 1 or B 1 is not 0 there) but not one of the contacts")
    springs, dampers = np.zeros((n, 2)), np.zeros((n, 2))
    for i, c in enumerate(contacts):
        springs[c, i], dampers[c, i] = kg[c], bg[c]
    try:
        influence = np.linalg.solve(k, springs)
    except np.linalg.LinAlgError:
        raise r.fail(key, "the model's stiffness matrix is singular: no static influence of the contacts") from None
    return springs, dampers, np.ascontiguousarray(influence)


def _check_bump_met(
    r: ConfigReader, key: str, at: float, length: float, inputs: list[Road], names: list[str], t_span: tuple[float, float]
) -> None:
    """A bump that no contact meets within ``t_span`` is refused (the run would be the free
    response); one that only some contacts meet is an :class:`ExcitationWarning` naming the others."""
    t1, t2 = t_span
    missed = []
    for name, ground in zip(names, inputs, strict=True):
        p1, p2 = (float(p) for p in ground.position([t1, t2]))
        if p2 <= at:
            when = ground.speed.time_at(at - (ground.start - ground.offset))
            missed.append(f"{name} reaches it at t = {when:.6g} s, after t2 = {t2:g} s")
        elif p1 >= at + length:
            missed.append(f"{name} has passed it before t1 = {t1:g} s")
    where = f"the bump at {at:g} to {at + length:g} m"
    if len(missed) == len(inputs):
        raise r.fail(key, f"no contact meets {where} within t_span: {'; '.join(missed)}; move the bump or the horizon")
    for m in missed:
        warnings.warn(f"{r.path}: {key}: {where}: {m}: it sees level ground throughout", ExcitationWarning, stacklevel=2)


#: Shortest ISO 8608 road generated by default (m): the distance driven, but at least this.
_DEFAULT_MIN_LENGTH = 100.0


def _csv_numbers(path: Path) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """A CSV table of numbers and the file's line number (1-based) of each of its rows. ``#``
    starts a comment anywhere; blank lines are skipped; the first line that is not a comment or
    blank is a header if it does not read as numbers (the rule of :meth:`Road.from_file`).
    ValueError ``line N, column J: ...`` (both 1-based) for a cell that is not a number or a
    row of another width than the first."""
    raw = path.read_bytes()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:  # a header or comment in a legacy encoding: numbers are ASCII
        text = raw.decode("latin-1")
    rows: list[list[float]] = []
    lines: list[int] = []
    header_possible = True
    for number, line in enumerate(text.splitlines(), start=1):
        cells = line.partition("#")[0].strip()
        if not cells:
            continue
        values = []
        for j, cell in enumerate(cells.split(","), start=1):
            try:
                values.append(_number(cell.strip()))
            except ValueError:
                if header_possible:
                    break
                raise ValueError(f"line {number}, column {j}: {cell.strip()!r} is not a number") from None
        else:
            if rows and len(values) != len(rows[0]):
                raise ValueError(f"line {number}: expected {len(rows[0])} columns like the lines above, got {len(values)}")
            rows.append(values)
            lines.append(number)
        header_possible = False
    return np.array(rows, dtype=np.float64).reshape(len(rows), -1 if rows else 0), np.array(lines, dtype=np.int64)


def _number(cell: str) -> float:
    """A CSV cell as numpy reads it: :class:`float` without the digit separator ``_``."""
    if "_" in cell:
        raise ValueError(cell)
    return float(cell)


#: The first word of a solve's ``ValueError`` (the argument it names) -> the part of a config
#: that gave that argument: the model's matrices, or the excitation (its ground input or load).
_SOLVE_ARGUMENTS = {"mass": "model", "damping": "model", "stiffness": "model", "model": "model"}
_INPUT_ARGUMENTS = ("ground", "load")


def solve_error_key(exc: Exception, excitation: str | None) -> str | None:
    """The config key to open a solve's refusal ``exc`` with, from the argument its message
    names (``"mass: a coordinate is too light ..."``: ``model``; ``"ground: ..."``: the
    ``excitation`` key, e.g. ``excitation.profile``), or None where it names neither."""
    name = str(exc).split(":", 1)[0].split("[", 1)[0].split(".", 1)[0].strip()
    if name in _SOLVE_ARGUMENTS:
        return _SOLVE_ARGUMENTS[name]
    if name in _INPUT_ARGUMENTS and excitation is not None:
        return excitation
    return None


def profile_message(path: Path, exc: Exception) -> str:
    """The message of a profile file that :meth:`Road.from_file` refused, as a config key's
    error gives it (``tractor-fem run`` and ``ride`` alike): the place of a CSV's bad cell as the
    file's line, without the ``path:`` argument name of the call."""
    msg = str(exc)
    if "not a table of numbers" in msg:
        msg = _profile_line(path, msg)
    return msg.removeprefix("path: ")


def _profile_line(path: Path, message: str) -> str:
    """``message`` of a CSV profile that :meth:`Road.from_file` could not read, with the place
    given as the file's line (numpy counts the data rows from 0, after comments and header)."""
    if path.suffix.lower() == ".npy":
        return message
    try:
        _csv_numbers(path)
    except ValueError as exc:
        return f"{path}: not a table of numbers ({exc})"
    except OSError:
        pass
    return message


def _load_table(
    r: ConfigReader, path: Path, n_dof: int, t_span: tuple[float, float]
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """A load table: CSV (``#`` comments and one header line allowed; places are the file's
    lines) or NPY (places are the array's rows, from 0), columns time (s) and one force (N) per
    coordinate, rows strictly increasing in time and covering ``t_span``."""
    key = "excitation.load"
    try:
        if path.suffix.lower() == ".npy":
            data = np.load(path, allow_pickle=False)
            lines = None
        else:
            data, lines = _csv_numbers(path)
    except (ValueError, OSError) as exc:
        raise r.fail(key, f"{path}: not a table of numbers ({str(exc).splitlines()[0]})") from None
    except MemoryError as exc:
        raise r.fail(key, f"{path}: too large to read ({exc or 'out of memory'})") from None

    def place(i: int) -> str:
        return f"row {i}" if lines is None else f"line {int(lines[i])}"

    data = np.asarray(data)
    if data.dtype.kind not in "fiu":
        raise r.fail(key, f"{path}: expected real numbers, got an array of {data.dtype}")
    data = data.astype(np.float64)
    if data.ndim != 2 or data.shape[0] < 2 or data.shape[1] != n_dof + 1:
        raise r.fail(
            key, f"{path}: expected at least 2 rows of {n_dof + 1} columns (time s, {n_dof} forces N), got shape {data.shape}"
        )
    if not np.all(np.isfinite(data)):
        i, j = (int(k) for k in np.argwhere(~np.isfinite(data))[0])
        where = f"row {i}, column {j}" if lines is None else f"line {int(lines[i])}, column {j + 1}"
        raise r.fail(key, f"{path}: {where} is not finite")
    with np.errstate(over="ignore"):  # a step beyond float64 is refused by name below
        steps = np.diff(data, axis=0)
    if not np.all(np.isfinite(steps)):  # the straight line between two rows is not in float64
        i, j = (int(k) for k in np.argwhere(~np.isfinite(steps))[0])
        what = "time" if j == 0 else f"force in column {j + 1}"
        raise r.fail(key, f"{path}: {place(i + 1)}: the step of the {what} from the row before is beyond float64")
    times = np.ascontiguousarray(data[:, 0])
    gaps = steps[:, 0]
    if not np.all(gaps > 0.0):
        i = int(np.flatnonzero(~(gaps > 0.0))[0]) + 1
        raise r.fail(key, f"{path}: times must be strictly increasing ({place(i)}: {times[i]:g} s after {times[i - 1]:g} s)")
    if times[0] > t_span[0] or times[-1] < t_span[1]:
        raise r.fail(
            key,
            f"{path}: the table covers t = {times[0]:g} to {times[-1]:g} s, the scenario needs {t_span[0]:g} to {t_span[1]:g} s",
        )
    return times, np.ascontiguousarray(data[:, 1:])


def _stem(r: ConfigReader, value: Any) -> str:
    if (
        not isinstance(value, str)
        or not value
        or "/" in value
        or "\\" in value
        or value.startswith(".")
        or not value.isprintable()  # control characters (a NUL, a newline) and other unprintable ones
    ):
        raise r.fail("output.stem", f"expected a plain file name stem, got {value!r}")
    size = len(value.encode("utf-8", "surrogateescape"))
    if size > _STEM_BYTES:
        raise r.fail(
            "output.stem",
            f"{size} bytes long: the file names made from it (with '_physical.png', '.partial.parquet', a sweep's "
            f"metric) must stay within the 255 bytes a file name may have; keep it to {_STEM_BYTES} bytes",
        )
    return value


#: Longest ``output.stem`` (bytes): the longest name a run makes from it adds its suffix, within the
#: 255 bytes of a file name on the usual file systems.
_STEM_BYTES = 200


# ----------------------------------------------------------------------------- sweeps

_SWEEP_TOP = {"model", "scenario", "sweep", "output"}
_SWEEP_OPTIONS = {"cases", "metrics", "chunk_size", "settling_band"}
_SWEEP_OUTPUT_KEYS = {"stem", "plots"}


@dataclass(frozen=True)
class SweepConfig:
    """A sweep file: the base :class:`Scenario`, the grid (a dict of name -> values or a list of
    case dicts) and the options of :func:`tractor_fem.sweep`."""

    scenario: Scenario
    grid: dict[str, list[Any]] | list[dict[str, Any]]
    metrics: tuple[str, ...] | None
    chunk_size: int | None
    settling_band: float
    stem: str
    plots: tuple[str, ...]


#: The decouplings a sweep solves (its cases are modal equations, solved in batches).
_SWEEP_DECOUPLINGS = ("rayleigh", "diagonal")


def _sweep_value(r: ConfigReader, par: Parameter, value: Any, key: str, base: Scenario) -> Any:
    """A value of the grid key ``par``, checked as far as it can be without solving: its type,
    a choice, a count, the length of a vector, a horizon after ``t1``. (A value of the right
    kind that the model refuses, such as a negative mass, fails its case in the table.)"""
    if par.kind in ("two_dof", "matrix") or (par.kind == "vector" and par.index):
        return r.number(value, key)
    if par.kind == "vector":
        return tuple(float(v) for v in r.vector(value, key, base.model.n_dof))
    if par.target == "n_elements":
        n = r.count(value, key)
        if n > MOST_ELEMENTS:
            raise r.fail(key, too_many_elements(n))
        return n
    if par.target == "decoupling":
        return r.choice(value, key, _SWEEP_DECOUPLINGS)
    if par.target == "damped":
        return r.boolean(value, key)
    t1 = base.t_span[0]
    if par.target == "t_end":
        t2 = r.number(value, key)
        if not t2 > t1:
            raise r.fail(key, f"must be after t1 = {t1:g} s of scenario.t_span, got {t2:g}")
        return t2
    span = r.vector(value, key, 2)
    if not (span[1] > span[0] and np.isfinite(span[1] - span[0])):
        raise r.fail(key, f"must satisfy t1 < t2 with a finite horizon, got [{float(span[0])}, {float(span[1])}]")
    return (float(span[0]), float(span[1]))


def load_sweep(path: str | Path) -> SweepConfig:
    """Read and validate a sweep file for ``tractor-fem sweep``: the ``[model]`` and
    ``[scenario]`` tables of a scenario file (the base case), a ``[sweep]`` table and an optional
    ``[output]`` table; see ``examples/sweep_small.toml``.

    ``[sweep]`` holds either one array of values per parameter (the Cartesian product, in the
    file's order; the last key varies fastest) or ``cases = [{...}, ...]``, and optionally
    ``metrics = [...]`` (names of built-in metrics), ``chunk_size`` and ``settling_band``.
    ``[output]`` may give ``stem`` (default ``"sweep"``) and ``plots``: metric columns to plot
    against the grid (a line for one grid key, a heatmap for two).
    """
    path = Path(path)
    r, data = read_toml(path)
    for k in data:
        if k not in _SWEEP_TOP:
            raise r.fail(k, f"unknown table (allowed: {', '.join(sorted(_SWEEP_TOP))})")
    if "sweep" not in data:
        raise r.fail("sweep", "missing table")
    sw = data["sweep"]
    if not isinstance(sw, dict):
        raise r.fail("sweep", f"expected a table, got {type(sw).__name__}")
    out = r.table(data, "output", _SWEEP_OUTPUT_KEYS, required=False)
    if isinstance(data.get("scenario"), dict) and "order" in data["scenario"]:
        raise r.fail("scenario.order", "not used by sweeps (their cases are solved with linear elements)")
    sc = _scenario(r, {k: v for k, v in data.items() if k in ("model", "scenario")}, _TOP)
    if sc.derivatives == "none":
        raise r.fail(
            "scenario.derivatives",
            "'none' is not used by sweeps (their metrics read velocities and accelerations): give 'auto', 'central' or 'forward'",
        )
    if sc.decoupling not in _SWEEP_DECOUPLINGS:
        raise r.fail(
            "scenario.decoupling",
            f"expected one of {', '.join(map(repr, _SWEEP_DECOUPLINGS))} in a sweep (its cases are solved as modal "
            f"equations; tractor-fem run solves the coupled system), got {sc.decoupling!r}",
        )
    problem = "boundary" if sc.boundary is not None else "initial"

    def param(name: str, key: str) -> Parameter:
        try:
            return check_parameter(name, sc.model, problem)
        except (ValueError, TypeError) as exc:
            raise r.fail(key, str(exc).removeprefix(f"grid: {name}: ").removeprefix(f"grid: {name!r}: ")) from None

    grid: Any
    keys = [k for k in sw if k not in _SWEEP_OPTIONS]
    if "cases" in sw:
        if keys:
            raise r.fail(f"sweep.{keys[0]}", "give either cases = [...] or one array per parameter, not both")
        cases = sw["cases"]
        if not isinstance(cases, list) or not cases:
            raise r.fail("sweep.cases", "expected a non-empty array of tables")
        grid = []
        for i, case in enumerate(cases):
            if not isinstance(case, dict) or not case:
                raise r.fail(f"sweep.cases[{i}]", "expected a non-empty table of parameter = value")
            grid.append(
                {k: _sweep_value(r, param(k, f"sweep.cases[{i}].{k}"), v, f"sweep.cases[{i}].{k}", sc) for k, v in case.items()}
            )
    else:
        if not keys:
            raise r.fail("sweep", "no parameters: give one array of values per parameter, or cases = [...]")
        grid = {}
        for k in keys:
            par = param(k, f"sweep.{k}")
            values = sw[k]
            if not isinstance(values, list) or not values:
                raise r.fail(f"sweep.{k}", f"expected a non-empty array of values, got {values!r}")
            grid[k] = [_sweep_value(r, par, v, f"sweep.{k}[{i}]", sc) for i, v in enumerate(values)]
    all_keys = list(grid) if isinstance(grid, dict) else list(dict.fromkeys(k for c in grid for k in c))
    try:
        check_aliases(all_keys)
    except ValueError as exc:
        raise r.fail("sweep", str(exc).removeprefix("grid: ")) from None
    metrics = None
    if "metrics" in sw:
        m = sw["metrics"]
        if not isinstance(m, list) or not m:
            raise r.fail("sweep.metrics", "expected a non-empty array of metric names")
        metrics = tuple(r.choice(v, f"sweep.metrics[{i}]", BUILTIN_METRICS) for i, v in enumerate(m))
        for i, v in enumerate(metrics):
            if v in metrics[:i]:
                raise r.fail(f"sweep.metrics[{i}]", f"{v!r} is listed twice")
    chunk = None if sw.get("chunk_size") is None else r.count(sw["chunk_size"], "sweep.chunk_size")
    band = r.number(sw.get("settling_band", 0.02), "sweep.settling_band", positive=True)
    if not band < 1.0:
        raise r.fail("sweep.settling_band", f"must be < 1, got {band}")
    plots = out.get("plots", [])
    if not isinstance(plots, list) or not all(isinstance(p, str) and p for p in plots):
        raise r.fail("output.plots", "expected an array of metric column names")
    n_keys = len(all_keys)
    if plots and n_keys not in (1, 2):
        raise r.fail("output.plots", f"plots need a sweep over 1 or 2 parameters, this one has {n_keys}")
    if plots:  # each parameter is an axis of the plot: it must take numbers
        for k in all_keys:
            values = grid[k] if isinstance(grid, dict) else [c[k] for c in grid if k in c]
            bad = next((v for v in values if isinstance(v, bool) or not isinstance(v, (int, float))), None)
            if bad is not None:
                raise r.fail("output.plots", f"a plot needs numbers on its axes, but the sweep gives {k} the value {bad!r}")
    # Every plotted column must be one the metrics compute: refused now, not after the sweep.
    columns = [c for name in (metrics or BUILTIN_METRICS) for c in metric_columns(name, sc.model.n_dof)]
    for i, p in enumerate(plots):
        if p not in columns:
            raise r.fail(f"output.plots[{i}]", f"{p!r} is not a metric column of this sweep (columns: {', '.join(columns)})")
    return SweepConfig(
        scenario=sc,
        grid=grid,
        metrics=metrics,
        chunk_size=chunk,
        settling_band=band,
        stem=_stem(r, out.get("stem", "sweep")),
        plots=tuple(plots),
    )
