"""A ride report from a TOML file: a working day of a model on a road, as Markdown with figures
and the numbers as CSV (:func:`run_ride`; on the command line ``tractor-fem ride CONFIG.toml
[--out DIR] [--force]`` through :func:`tractor_fem.cli.ride_main`), and heat maps of ride sweeps
(:func:`plot_ride_heatmap`).

The configuration (every key in ``examples/ride_day.toml``)::

    [model]   preset = "paper" | "quarter_car" | "tractor_chain", or m1..b2, or
              mass/damping/stiffness; coordinate = output coordinate (default the last)
    [seat]    optional: on = coordinate under the seat; natural_frequency (Hz), damping_ratio,
              body_mass (kg), seated_fraction, seat_mass (kg) -- or mass, stiffness, damping
    [road]    class = "A".."H" or g0 (m^3), seed, length (m, a periodic profile; default
              ride.default_road_length of the model and speed), or
              profile = "file.csv" (distance m, height m); speed (m/s)
    [ride]    duration (s), exposure_time (s), weighting, elements_per_second, chunk_seconds,
              warmup (s; default ride.default_warmup of the model), decoupling = "coupled" (default,
              exact) | "rayleigh" | "diagonal" (approximations)
    [limits]  a8_action, a8_limit (m/s^2), vdv_action, vdv_limit (m/s^1.75)

Every problem of the file is a :class:`~tractor_fem.errors.ConfigError` ``FILE: key: message``
raised before anything is computed or written. The report's files (:data:`REPORT_FILES`) are
written into a hidden folder inside ``out_dir`` and renamed into place together at the end: all
of them or none. Only those files are replaced; anything else in ``out_dir`` is left alone.
"""

from __future__ import annotations

import csv
import math
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ._atomic import StagedOutputs, probe_folder
from .comfort import (
    DIRECTIVE_FACTORS,
    MAX_EXPOSURE_TIME,
    ExposureLimits,
    digital_error,
    digital_rate_advice,
    weighting,
    weighting_names,
)
from .config import ConfigReader, profile_message, read_toml, solve_error_key
from .errors import ConfigError, ExcitationWarning, ShortRoadWarning
from .frequency import frequency_response
from .model import TWO_DOF_PARAMETERS, SuspensionModel
from .ride import (
    PeriodicGround,
    RideDay,
    RideEstimate,
    RideSweep,
    default_road_length,
    default_warmup,
    ride_day,
    ride_estimate,
    ride_time,
    unstable_rate,
)
from .road import G0_ROUGHEST, ISO8608_CLASSES, ROUGHER_THAN_ANY, Road, rough_g0_text
from .seat import SeatParameters, add_seat

__all__ = ["REPORT_FILES", "RideConfig", "RideReport", "load_ride_config", "plot_ride_heatmap", "run_ride"]

_PRESETS = {
    "paper": SuspensionModel.paper,
    "quarter_car": SuspensionModel.quarter_car,
    "tractor_chain": SuspensionModel.tractor_chain,
}
#: Below this many degrees of freedom of the record's mean square (``2 B_s T``; statistical error
#: of a_w above 22 %) the report says the record is too short to measure a_w.
SHORT_RECORD_DOF = 10.0

_TOP = {"model", "seat", "road", "ride", "limits"}
_MODEL_KEYS = {"preset", "coordinate", "mass", "damping", "stiffness", *TWO_DOF_PARAMETERS}
_SEAT_TYPICAL = ("natural_frequency", "damping_ratio", "body_mass", "seated_fraction", "seat_mass")
_SEAT_KEYS = {"on", "mass", "stiffness", "damping", *_SEAT_TYPICAL}
_ROAD_KEYS = {"class", "g0", "seed", "length", "profile", "speed"}
_RIDE_KEYS = {"duration", "exposure_time", "weighting", "elements_per_second", "chunk_seconds", "warmup", "decoupling"}
_LIMIT_KEYS = {"a8_action", "a8_limit", "vdv_action", "vdv_limit"}
_8H = 8.0 * 3600.0
#: The files of a ride report, in the order they are written.
REPORT_FILES = (
    "road_psd.png",
    "transmissibility.png",
    "weighted_spectrum.png",
    "running_rms.png",
    "metrics.csv",
    "running_rms.csv",
    "weighted_spectrum.csv",
    "report.md",
)


@dataclass(frozen=True)
class RideConfig:
    """A ride configuration read by :func:`load_ride_config` (units as in the module docstring)."""

    path: Path
    model: SuspensionModel
    coordinate: int
    floor: int | None
    seat: SeatParameters | None
    road_class: str | None
    g0: float | None
    seed: int
    length: float | None
    profile: Path | None
    speed: float
    duration: float
    exposure_time: float
    weighting: str
    elements_per_second: float
    chunk_seconds: float
    warmup: float
    decoupling: str
    limits: ExposureLimits


@dataclass(frozen=True)
class RideReport:
    """What :func:`run_ride` wrote: ``out_dir`` and the file names in it; the day and estimate."""

    out_dir: Path
    files: tuple[str, ...]
    day: RideDay
    estimate: RideEstimate | None


def _integer(r: ConfigReader, value: Any, key: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise r.fail(key, f"expected an integer, got {type(value).__name__} {value!r}")
    return value


def _read_model(r: ConfigReader, t: dict[str, Any]) -> tuple[SuspensionModel, int | None]:
    coordinate = None if "coordinate" not in t else _integer(r, t["coordinate"], "model.coordinate")
    return r.model({k: v for k, v in t.items() if k != "coordinate"}, _PRESETS), coordinate


def _read_seat(r: ConfigReader, t: dict[str, Any], n: int) -> tuple[SeatParameters, int]:
    if "on" not in t:
        raise r.fail("seat.on", "missing (the coordinate the seat stands on)")
    on = _integer(r, t["on"], "seat.on")
    if not 0 <= on < n:
        raise r.fail("seat.on", f"must be in [0, {n - 1}], got {on}")
    direct = {"mass", "stiffness", "damping"} & set(t)
    typical = set(_SEAT_TYPICAL) & set(t)
    if direct and typical:
        raise r.fail("seat", "give either mass/stiffness/damping or the typical-seat parameters, not both")
    try:
        if direct:
            for k in ("mass", "stiffness", "damping"):
                if k not in t:
                    raise r.fail(f"seat.{k}", "missing")
            vals = {k: r.number(t[k], f"seat.{k}", nonnegative=True) for k in ("mass", "stiffness", "damping")}
            return SeatParameters(vals["mass"], vals["stiffness"], vals["damping"]), on
        kw = {k: r.number(t[k], f"seat.{k}") for k in _SEAT_TYPICAL if k in t}
        return SeatParameters.typical(**kw), on
    except ConfigError:
        raise
    except (ValueError, TypeError) as exc:
        msg = str(exc)
        key, _, rest = msg.partition(": ")
        raise r.fail(f"seat.{key}" if key in _SEAT_KEYS | set(_SEAT_TYPICAL) else "seat", rest or msg) from None


def load_ride_config(path: str | Path) -> RideConfig:
    """Read and check a ride configuration (raises :class:`ConfigError`)."""
    p = Path(path)
    r, data = read_toml(p)
    for k in data:
        if k not in _TOP:
            raise r.fail(k, f"unknown table (allowed: {', '.join(sorted(_TOP))})")
    mt = r.table(data, "model", _MODEL_KEYS)
    model, coordinate = _read_model(r, mt)
    n = model.n_dof
    if coordinate is not None and not 0 <= coordinate < n:
        raise r.fail("model.coordinate", f"must be in [0, {n - 1}], got {coordinate}")
    st = r.table(data, "seat", _SEAT_KEYS, required=False)
    seat, floor = (None, None)
    if st:
        seat, on = _read_seat(r, st, n)
        model = add_seat(model, on, seat)
        floor = on
        if coordinate is not None:
            raise r.fail("model.coordinate", "with a seat the output is the seat; leave coordinate out")
        coordinate = model.n_dof - 1
    elif coordinate is None:
        coordinate = n - 1
    rt = r.table(data, "road", _ROAD_KEYS)
    if "speed" not in rt:
        raise r.fail("road.speed", "missing (m/s)")
    speed = r.number(rt["speed"], "road.speed", positive=True)
    given = [k for k in ("class", "g0", "profile") if k in rt]
    if "profile" in rt and len(given) > 1:
        raise r.fail("road.profile", "a measured profile takes no class or g0")
    if "class" in rt and "g0" in rt:
        raise r.fail("road.class", "give either class or g0, not both")
    if not given:
        raise r.fail("road", "give class, g0 or profile")
    road_class = None
    if "class" in rt:
        road_class = r.choice(rt["class"], "road.class", tuple(ISO8608_CLASSES))
    g0 = r.number(rt["g0"], "road.g0", positive=True) if "g0" in rt else None
    if g0 is not None and g0 >= G0_ROUGHEST:
        warnings.warn(f"{r.path}: road.g0: {rough_g0_text(g0)}", ExcitationWarning, stacklevel=2)
    profile = None
    if "profile" in rt:
        profile = r.data_file(rt["profile"], "road.profile")
        for k in ("seed", "length"):
            if k in rt:
                raise r.fail(f"road.{k}", "only for a generated road (class or g0)")
    seed = _integer(r, rt.get("seed", 0), "road.seed")
    if seed < 0:  # before: the generator's "seed: expected a non-negative integer", without the file and key
        raise r.fail("road.seed", f"must be >= 0, got {seed}")
    length = r.number(rt["length"], "road.length", positive=True) if "length" in rt else None
    if length is not None and length < 1.0 / 0.011:
        raise r.fail("road.length", f"must be at least the longest ISO 8608 wavelength 1/0.011 = {1 / 0.011:.4g} m, got {length}")
    dt = r.table(data, "ride", _RIDE_KEYS)
    if "duration" not in dt:
        raise r.fail("ride.duration", "missing (s)")
    duration = r.number(dt["duration"], "ride.duration", positive=True)
    if duration < 1.0:
        raise r.fail("ride.duration", f"{duration:g} s is shorter than the running r.m.s. integration time 1 s")
    r.checked(ride_time, "ride.duration", duration)
    exposure = r.number(dt.get("exposure_time", _8H), "ride.exposure_time", positive=True)
    if exposure > MAX_EXPOSURE_TIME:
        raise r.fail("ride.exposure_time", f"a daily exposure is at most 24 h = {MAX_EXPOSURE_TIME:g} s, got {exposure:g} s")
    wname = dt.get("weighting", "Wk")
    if not isinstance(wname, str) or wname not in DIRECTIVE_FACTORS:
        others = [n for n in weighting_names() if n not in DIRECTIVE_FACTORS]
        raise r.fail(
            "ride.weighting",
            f"expected one of {', '.join(DIRECTIVE_FACTORS)} (the weightings of the Directive's daily exposure; "
            f"{', '.join(others)} have none), got {wname!r}",
        )
    fs = r.number(dt.get("elements_per_second", 1000.0), "ride.elements_per_second", positive=True)
    w = weighting(wname)
    if fs <= 2 * w.f2:
        raise r.fail(
            "ride.elements_per_second", f"{fs:g} Hz is at or below twice the upper band limit f2 = {w.f2:g} Hz of {wname}"
        )
    err = digital_error(w, fs)
    if err > 0.05:
        raise r.fail(
            "ride.elements_per_second",
            f"{fs:g} elements/s makes the digital {wname} deviate by {100 * err:.3g} % from the analog weighting (limit 5 %); "
            + digital_rate_advice(w, fs, 0.05),
        )
    chunk = r.number(dt.get("chunk_seconds", 60.0), "ride.chunk_seconds", positive=True)
    decoupling = r.choice(dt.get("decoupling", "coupled"), "ride.decoupling", ("coupled", "rayleigh", "diagonal"))
    if "warmup" in dt:
        warmup = r.checked(ride_time, "ride.warmup", r.number(dt["warmup"], "ride.warmup", nonnegative=True))
    else:  # until the start transient of the model as solved has decayed to 1 %, whole elements
        warmup = math.ceil(default_warmup(model, decoupling=decoupling) * fs - 1e-9) / fs
    for name, value in (("duration", duration), ("warmup", warmup)):
        if abs(value * fs - round(value * fs)) > 1e-6 * max(1.0, value * fs):
            raise r.fail(f"ride.{name}", f"must be a whole number of elements at {fs:g} elements/s, got {value}")
    unstable = unstable_rate(model, fs, 1, round((warmup + duration) * fs))
    if unstable is not None:
        raise r.fail("ride.elements_per_second", unstable)
    lt = r.table(data, "limits", _LIMIT_KEYS, required=False)
    lim_kw = {k: r.number(v, f"limits.{k}", positive=True) for k, v in lt.items()}
    try:
        limits = ExposureLimits(**lim_kw)
    except ValueError as exc:
        # an action value above its limit value names the key the file set (either may be the default)
        keys, _, rest = str(exc).partition(": ")
        named = [k for k in keys.split(", ") if k in lt] or keys.split(", ")
        raise r.fail(f"limits.{named[0]}", rest) from None
    return RideConfig(
        path=p,
        model=model,
        coordinate=coordinate,
        floor=floor,
        seat=seat,
        road_class=road_class,
        g0=g0,
        seed=seed,
        length=length,
        profile=profile,
        speed=speed,
        duration=duration,
        exposure_time=exposure,
        weighting=wname,
        elements_per_second=fs,
        chunk_seconds=chunk,
        warmup=warmup,
        decoupling=decoupling,
        limits=limits,
    )


def _road(cfg: RideConfig) -> tuple[Road, Any]:
    """The road and the ground input driven over the day (a generated road repeats periodically)."""
    if cfg.profile is not None:
        try:
            road = Road.from_file(cfg.profile, speed=cfg.speed)
        except ValueError as exc:
            raise ConfigError(f"{cfg.path}: road.profile: {profile_message(cfg.profile, exc)}") from None
        t_end = road.duration_covered
        if t_end < cfg.warmup + cfg.duration:
            raise ConfigError(
                f"{cfg.path}: ride.duration: the profile is driven over in {t_end:.6g} s at {cfg.speed:g} m/s, "
                f"shorter than warmup + duration = {cfg.warmup + cfg.duration:g} s"
            )
        return road, road
    length = cfg.length if cfg.length is not None else default_road_length(cfg.model, cfg.speed, decoupling=cfg.decoupling)
    if cfg.g0 is not None:
        road = Road.iso8608(g0=cfg.g0, speed=cfg.speed, length=length, seed=cfg.seed)
    else:
        road = Road.iso8608(cfg.road_class, speed=cfg.speed, length=length, seed=cfg.seed)
    return road, PeriodicGround.of(road)


# ---- figures -----------------------------------------------------------------------------


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def plot_running_rms(day: RideDay, path: str | Path, *, exposure_time: float, limits: ExposureLimits | None = None) -> Path:
    """The 1 s running r.m.s. (m/s^2) against time (s) with the a_w levels that reach the A(8)
    action and limit values over ``exposure_time`` s (``value sqrt(8 h / T) / k``, with the axis
    factor k of the day's exposure), and the day's a_w."""
    lim = ExposureLimits() if limits is None else limits
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(day.running_rms_t, day.running_rms, lw=0.8, label="running r.m.s. (1 s)")
    scale = math.sqrt(_8H / exposure_time) / day.exposure.axis_factor
    ax.axhline(day.metrics.a_w, color="k", lw=1.0, label=f"a_w = {day.metrics.a_w:.3g} m/s²")
    ax.axhline(
        lim.a8_action * scale,
        color="tab:orange",
        ls="--",
        label=f"action: A(8) = {lim.a8_action:g} over {exposure_time / 3600:.3g} h",
    )
    ax.axhline(
        lim.a8_limit * scale, color="tab:red", ls="--", label=f"limit: A(8) = {lim.a8_limit:g} over {exposure_time / 3600:.3g} h"
    )
    ax.set_xlabel("t (s)")
    ax.set_ylabel("weighted acceleration (m/s²)")
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(alpha=0.3)
    return _save(fig, plt, path)


def plot_weighted_spectrum(day: RideDay, estimate: RideEstimate | None, path: str | Path) -> Path:
    """The PSD of the weighted acceleration ((m/s^2)^2/Hz) against frequency (Hz): the Welch
    estimate of the day and, for a random road, the frequency-domain ``|W|^2 |H_a|^2 S_z``."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4))
    keep = (day.spectrum_f > 0) & (day.spectrum > 0)  # a level road's spectrum is 0: nothing on log axes
    ax.set_xscale("log")
    ax.set_yscale("log")
    if np.any(keep):
        ax.loglog(day.spectrum_f[keep], day.spectrum[keep], lw=0.8, label="time domain (Welch)")
    if estimate is not None and np.any(estimate.weighted_psd > 0):
        shown = estimate.weighted_psd > 0
        ax.loglog(estimate.frequency[shown], estimate.weighted_psd[shown], lw=1.2, label="frequency domain")
    tops = [float(np.max(day.spectrum))] if day.spectrum.size else []
    if estimate is not None and estimate.weighted_psd.size:
        tops.append(float(np.max(estimate.weighted_psd)))
    if tops and max(tops) > 0:
        ax.set_ylim(bottom=1e-8 * max(tops))  # eight decades below the peak
    ax.set_xlabel("f (Hz)")
    ax.set_ylabel("weighted PSD ((m/s²)²/Hz)")
    ax.set_xlim(0.05, 100.0)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, "the weighted acceleration is 0", transform=ax.transAxes, ha="center")
    ax.grid(alpha=0.3, which="both")
    return _save(fig, plt, path)


def plot_ride_heatmap(sweep: RideSweep, x: str, y: str, path: str | Path, *, metric: str = "a8", **fixed: Any) -> Path:
    """A heat map of ``metric`` over the swept parameters ``x`` and ``y``; the other columns are
    fixed by ``fixed`` (e.g. ``speed=3.0``), which must leave one value per cell."""
    table = sweep.table
    for name in (x, y, metric, *fixed):
        if name not in table.columns:
            raise ValueError(f"{name}: no column of that name; columns are {', '.join(map(str, table.columns))}")
    sel = table
    for k, v in fixed.items():
        sel = sel[sel[k] == v]
    pivot = sel.pivot_table(index=y, columns=x, values=metric, aggfunc="count")
    if sel.empty or (pivot.to_numpy() > 1).any():
        raise ValueError(f"fixed: {sorted(fixed)} do not leave one case per ({x}, {y}) cell")
    grid = sel.pivot(index=y, columns=x, values=metric)
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 4.5))
    im = ax.imshow(grid.to_numpy(dtype=float), origin="lower", aspect="auto", cmap="viridis")
    ax.set_xticks(range(len(grid.columns)), [f"{v:g}" for v in grid.columns])
    ax.set_yticks(range(len(grid.index)), [f"{v:g}" for v in grid.index])
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    fig.colorbar(im, ax=ax, label=metric)
    title = ", ".join(f"{k} = {v}" for k, v in fixed.items())
    if title:
        ax.set_title(title, fontsize=9)
    return _save(fig, plt, path)


def _save(fig: Any, plt: Any, path: str | Path) -> Path:
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    tmp = out.with_name(out.name + ".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(out)
    return out


# ---- the report ----------------------------------------------------------------------------


def _write_csv(path: Path, header: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)


def _hours(seconds: float) -> str:
    return "inf" if math.isinf(seconds) else f"{seconds / 3600:.3g} h"


def run_ride(config_path: str | Path, out_dir: str | Path, force: bool = False) -> RideReport:
    """Read ``config_path``, drive the day and write the report into ``out_dir``: ``report.md``,
    ``metrics.csv`` (quantity, value, unit), ``running_rms.csv``, ``weighted_spectrum.csv`` and
    the figures ``road_psd.png``, ``transmissibility.png``, ``weighted_spectrum.png``,
    ``running_rms.png`` (:data:`REPORT_FILES`). When one of them exists, nothing is computed
    unless ``force=True``; then they are replaced. Other files in ``out_dir`` are kept."""
    cfg = load_ride_config(config_path)
    out = Path(out_dir)
    if not force:
        for name in REPORT_FILES:
            if (out / name).exists():
                raise FileExistsError(f"out_dir: {str(out / name)!r} exists; pass force=True (--force) to replace it")
    return write_ride(cfg, out)


def write_ride(cfg: RideConfig, out: Path) -> RideReport:
    """The day of ``cfg`` and its report, written into ``out`` over the files of an older one
    (the caller decides whether they may be replaced). ``out`` is checked to be a folder that
    can be written before anything is computed."""
    probe_folder(out)
    with warnings.catch_warnings():
        # a G_d(n0) rougher than any road was warned about when read, naming the file and key
        warnings.filterwarnings("ignore", message=f".*{ROUGHER_THAN_ANY}", category=ExcitationWarning)
        road, estimate, day = _drive(cfg)
        with StagedOutputs(out, "ride") as staged:
            _write_report(staged.path, cfg, road, day, estimate)
            written = staged.commit()
    return RideReport(out_dir=out, files=tuple(p.name for p in written), day=day, estimate=estimate)


def _drive(cfg: RideConfig) -> tuple[Road, RideEstimate | None, RideDay]:
    """The road of ``cfg``, the spectral estimate (generated roads) and the day in the time
    domain; a refusal of the model's matrices or of the road's input by the solves opens with
    the config's key (``model``, ``road`` or ``road.profile``)."""
    try:
        road, ground = _road(cfg)
    except MemoryError as exc:  # a generated road too long to hold (checked before it is made)
        raise ConfigError(f"{cfg.path}: {'road' if cfg.length is None else 'road.length'}: {exc}") from None
    try:
        return _solve(cfg, road, ground)
    except ValueError as exc:
        key = solve_error_key(exc, "road.profile" if cfg.profile is not None else "road")
        if key is None:
            raise
        raise ConfigError(f"{cfg.path}: {key}: {exc}") from None


def _solve(cfg: RideConfig, road: Road, ground: Any) -> tuple[Road, RideEstimate | None, RideDay]:
    """The spectral estimate (generated roads) and the day of :func:`_drive`."""
    estimate = None
    if cfg.profile is None:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            estimate = ride_estimate(
                cfg.model,
                road,
                coordinate=cfg.coordinate,
                floor=cfg.floor,
                weighting=cfg.weighting,
                exposure_time=cfg.exposure_time,
                limits=cfg.limits,
                decoupling=cfg.decoupling,
            )
        for w in caught:  # shown again under the caller's filters; a short road names its key
            text = str(w.message)
            if issubclass(w.category, ShortRoadWarning):
                text = f"{cfg.path}: {'road' if cfg.length is None else 'road.length'}: {text.removeprefix('road: ')}"
            warnings.warn(text, w.category, stacklevel=2)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        day = ride_day(
            cfg.model,
            ground,
            cfg.duration,
            coordinate=cfg.coordinate,
            floor=cfg.floor,
            weighting=cfg.weighting,
            exposure_time=cfg.exposure_time,
            elements_per_second=cfg.elements_per_second,
            chunk_seconds=cfg.chunk_seconds,
            warmup=cfg.warmup,
            decoupling=cfg.decoupling,
            limits=cfg.limits,
            _road_estimate=estimate,  # its warnings were given above: the day's road check is this estimate
        )
    for w in caught:
        warnings.warn(str(w.message), w.category, stacklevel=2)
    return road, estimate, day


def _write_report(path: Callable[[str], Path], cfg: RideConfig, road: Road, day: RideDay, est: RideEstimate | None) -> None:
    """Write the files of :data:`REPORT_FILES` at ``path(name)``."""
    from .plots_frequency import plot_road_psd, plot_transmissibility

    m, e = day.metrics, day.exposure
    plot_road_psd(road, path("road_psd.png"), road_class=cfg.road_class)
    f = np.geomspace(0.1, 50.0, 600)
    outputs: list[Any] = [("a", cfg.coordinate)] + ([("a", cfg.floor)] if cfg.floor is not None else [])
    plot_transmissibility(frequency_response(cfg.model, f, outputs=outputs), path("transmissibility.png"))
    plot_weighted_spectrum(day, est, path("weighted_spectrum.png"))
    plot_running_rms(day, path("running_rms.png"), exposure_time=cfg.exposure_time, limits=cfg.limits)
    rows: list[tuple[str, Any, str]] = [
        ("a_w", m.a_w, "m/s^2"),
        ("vdv", m.vdv, "m/s^1.75"),
        ("mtvv", m.mtvv, "m/s^2"),
        ("peak", m.peak, "m/s^2"),
        ("crest_factor", m.crest_factor, "1"),
        ("mtvv_ratio", m.mtvv_ratio, "1"),
        ("vdv_ratio", m.vdv_ratio, "1"),
        ("basic_method_sufficient", m.basic_method_sufficient, ""),
        ("measured_duration", m.duration, "s"),
        ("exposure_time", cfg.exposure_time, "s"),
        ("axis_factor", e.axis_factor, "1"),
        ("a8", e.a8, "m/s^2"),
        ("vdv_day", e.vdv_day, "m/s^1.75"),
        ("time_to_a8_action", e.time_to_a8_action, "s"),
        ("time_to_a8_limit", e.time_to_a8_limit, "s"),
        ("verdict", e.verdict, ""),
        ("seat", "" if day.seat is None else day.seat, "%"),
        *((f"travel_peak_{i}_{j}", p, "m") for (i, j), p in zip(day.travel_pairs, day.travel_peak, strict=True)),
        ("n_elements", day.n_elements, "1"),
        ("elapsed", day.elapsed, "s"),
    ]
    if est is not None:
        rows += [
            ("a_w_frequency_domain", est.a_w, "m/s^2"),
            ("a8_frequency_domain", est.a8, "m/s^2"),
            ("statistical_error_a_w", est.statistical_error(cfg.duration), "1"),
            ("degrees_of_freedom", est.degrees_of_freedom(cfg.duration), "1"),
            ("quadrature_error", est.quadrature_error, "1"),
        ]
    _write_csv(path("metrics.csv"), ("quantity", "value", "unit"), rows)
    _write_csv(
        path("running_rms.csv"),
        ("t_s", "running_rms_m_s2"),
        list(zip(day.running_rms_t.tolist(), day.running_rms.tolist(), strict=True)),
    )
    _write_csv(
        path("weighted_spectrum.csv"),
        ("f_Hz", "psd_m2_s4_Hz"),
        list(zip(day.spectrum_f.tolist(), day.spectrum.tolist(), strict=True)),
    )
    road_text = (
        f"measured profile `{cfg.profile.name}`"
        if cfg.profile is not None
        else f"ISO 8608 {'class ' + cfg.road_class if cfg.road_class else f'G_d(n0) = {cfg.g0:g} m^3'} (seed {cfg.seed})"
    )
    lines = [
        f"# Ride report: {cfg.path.name}",
        "",
        f"Model of {cfg.model.n_dof} coordinates, output coordinate {cfg.coordinate}"
        + (
            f" (a seat of {cfg.seat.mass:g} kg, {cfg.seat.natural_frequency:.3g} Hz, damping ratio {cfg.seat.damping_ratio:.3g}"
            f" on coordinate {cfg.floor})"
            if cfg.seat is not None and cfg.floor is not None
            else ""
        )
        + f"; {road_text} at {cfg.speed:g} m/s; {cfg.duration:g} s measured after {cfg.warmup:g} s warm-up, "
        f"{cfg.elements_per_second:g} elements/s ({day.n_elements} elements in {day.n_chunks} chunks, {day.elapsed:.3g} s), "
        f"weighting {cfg.weighting}, decoupling {cfg.decoupling}.",
        "",
        "| quantity | value |",
        "|---|---|",
        f"| a_w | {m.a_w:.4g} m/s² |",
        f"| VDV (measured) | {m.vdv:.4g} m/s^1.75 |",
        f"| MTVV | {m.mtvv:.4g} m/s² |",
        f"| crest factor | {m.crest_factor:.3g} |",
        f"| basic method sufficient | {'yes' if m.basic_method_sufficient else 'no'} |",
        f"| A(8) for {cfg.exposure_time / 3600:.3g} h (axis factor k = {e.axis_factor:g}) | {e.a8:.4g} m/s² |",
        f"| daily VDV | {e.vdv_day:.4g} m/s^1.75 |",
        f"| exposure to the A(8) action value {cfg.limits.a8_action:g} | {_hours(e.time_to_a8_action)} |",
        f"| exposure to the A(8) limit value {cfg.limits.a8_limit:g} | {_hours(e.time_to_a8_limit)} |",
        f"| verdict | {e.verdict} |",
    ]
    if day.seat is not None:
        lines.append(f"| SEAT | {day.seat:.4g} % |")
    for (i, j), p in zip(day.travel_pairs, day.travel_peak, strict=True):
        lines.append(f"| peak travel x{i} - x{j} | {1000 * p:.4g} mm |")
    if est is not None:
        nu = est.degrees_of_freedom(cfg.duration)
        short = ""
        if nu < SHORT_RECORD_DOF:
            short = (
                f"; the record's mean square has {nu:.2g} degrees of freedom, too few to measure a_w: about "
                f"{math.ceil(est.record_for(200.0))} s give 5 %"
            )
        lines.append(
            f"| a_w, frequency domain | {est.a_w:.4g} m/s² (statistical error of the record {100 * est.statistical_error(cfg.duration):.2g} %{short}) |"  # noqa: E501
        )
    lines += [
        "",
        "![road PSD](road_psd.png)",
        "",
        "![transmissibility](transmissibility.png)",
        "",
        "![weighted acceleration spectrum](weighted_spectrum.png)",
        "",
        "![running r.m.s.](running_rms.png)",
        "",
        "Numbers: `metrics.csv`, `running_rms.csv`, `weighted_spectrum.csv`.",
        "",
    ]
    path("report.md").write_text("\n".join(lines), encoding="utf-8")
