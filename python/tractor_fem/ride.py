"""Ride comfort of a suspension model driven over a random road: the frequency-domain screening
estimate (:func:`ride_estimate`), a working day at full resolution in the time domain
(:func:`ride_day`) and ride sweeps over model, road, speed and seat (:func:`ride_sweep`).

Units: acceleration m/s^2, time s, frequency Hz, speed m/s, VDV m/s^1.75, displacements m.

Frequency domain (ISO 2631-1 with an ISO 8608 road at constant speed V)::

    a_w^2 = int |W(f)|^2 |H_a(f)|^2 S_z(f) df,     S_z(f) = G_d(f / V) / V

with the exact coupled transfer function ``H_a`` of the output acceleration per unit ground
displacement (:func:`~tractor_fem.frequency.response_psd`; a modal approximation on request).
The integral runs over the road band ``[n_min V, n_max V]`` (S_z = 0 outside) on a grid that
is refined until two successive grids agree (see :func:`ride_estimate`).

Time domain: :func:`ride_day` solves the forced response (exactly, ``decoupling="coupled"``, by
default; the modal approximations on request) in chunks of time, each chunk starting from the
state at the end of the previous one (the first at rest on the ground, after a default warm-up
that lets the slowest mode's start transient decay to 1 %: :func:`default_warmup`), weights the
output acceleration with the digital weighting (its state carried across chunks too) and
accumulates the metrics as it goes, so that only ``O(chunk)`` memory is used whatever the horizon.

Statistical error of a finite record (Bendat & Piersol, *Random Data*, 4th ed., 8.2.2): for a
stationary Gaussian signal with one-sided PSD ``G`` the mean square over a record of T s has the
relative standard deviation ``1 / sqrt(B_s T)``, ``B_s = (int G df)^2 / int G^2 df`` the
statistical bandwidth: the mean square is distributed as ``chi^2_nu / nu`` with ``nu = 2 B_s T``
degrees of freedom, and a_w (its square root) has the relative standard deviation
``sqrt(1 - E^2)``, ``E = sqrt(2 / nu) Gamma((nu + 1) / 2) / Gamma(nu / 2)``, which is
``1 / (2 sqrt(B_s T))`` for long records and stays below 1 for short ones. The generated ISO 8608 roads of
:func:`~tractor_fem.road.generate_iso8608` have fixed amplitudes on the lines ``k / L`` and
random phases, so their response is periodic with ``T_p = L / V``: the cross terms of the mean
square vanish over a full period and the variance becomes ``(1 / T - 1 / T_p) int G^2 df``
(zero at ``T = T_p``; :meth:`RideEstimate.statistical_error`).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._capture import capture_records, capture_warnings
from ._pieces import pieces
from ._validation import as_count, as_float, as_index_pairs, as_real_array, check_memory, one_of
from .comfort import (
    DEFAULT_DIGITAL_RTOL,
    MAX_EXPOSURE_TIME,
    DailyExposure,
    ExposureLimits,
    MetricAccumulator,
    RideMetrics,
    Weighting,
    WeightingFilter,
    as_weighting,
    check_exposure_time,
    daily_exposure,
    digital_error,
    digital_rate_advice,
    directive_factor,
)
from .diagnostics import PHASE_DRIFT, TARGET_ERROR, coupled_mode_labels, phase_drift, unstable_mode
from .errors import (
    CoarseMeshWarning,
    DecouplingWarning,
    ShortRoadWarning,
    TractorFemWarning,
    caller_stacklevel,
    warn_at_caller,
)
from .extremes import largest_magnitude, largest_running_rms, trapezoid_weights
from .frequency import highest_frequency, response_psd, track_transfer
from .galerkin import input_kinks
from .modal import check_rates, modal_analysis, state_matrix
from .model import SuspensionModel
from .problem import check_threads
from .response import decoupling_check
from .road import (
    ISO8608_BAND,
    CoarseProfileWarning,
    ConstantSpeed,
    RandomProfile,
    Road,
    as_band,
    as_ground_input,
    contact_inputs,
    g0_of,
    iso8608_variance,
)
from .seat import SeatParameters, add_seat
from .sweep.results import SweepWarning, summary

__all__ = [
    "PeriodicGround",
    "RideDay",
    "RideEstimate",
    "RideSweep",
    "chi_root_error",
    "default_road_length",
    "default_warmup",
    "resolving_length",
    "ride_day",
    "ride_estimate",
    "ride_sweep",
    "welch_segment",
]

FloatArray = NDArray[np.float64]

_8H = 8.0 * 3600.0

#: The time-domain decouplings of :func:`ride_day`: "coupled" (exact, the default) and the two
#: modal approximations.
_TIME_DECOUPLINGS = ("coupled", "rayleigh", "diagonal")
#: The default warm-up lets the slowest free motion of the solved system decay to this fraction
#: of its start amplitude ...
WARMUP_FRACTION = 0.01
#: ... but lasts at most this long (s): a system that decays more slowly (an undamped or a rigid
#: mode) is reported through ``RideDay.transient_fraction`` and a warning.
WARMUP_CAP = 3600.0
#: The longest ``duration`` and explicit ``warmup`` (s) of :func:`ride_day`: a week of driving.
#: A day's exposure needs at most 24 h of record; the limit refuses a mistyped horizon (1e12 s)
#: that would otherwise march for years.
MAX_RIDE_TIME = 7.0 * 24.0 * 3600.0
#: A generated road's lines, ``V / L`` apart, must resolve a resonance so that the ride on the
#: road departs from the ride on its class's continuous spectrum by at most this fraction of
#: the resonance's share of the mean square (:func:`resolving_length`) ...
ROAD_RTOL = 0.01
#: ... and the default road (:func:`default_road_length`) is at least this long (m) ...
MIN_ROAD_LENGTH = 200.0
#: ... and at most this long (m; 2.3e6 samples at the default spacing): a longer one is needed
#: only for a resonance narrower than about ``V / 9400`` Hz, and is warned about.
MAX_ROAD_LENGTH = 50_000.0


def _weighting_of(value: Weighting | str) -> Weighting:
    return as_weighting("weighting", value)


def _outputs(model: Any, coordinate: Any, floor: Any, weighting: Weighting | str) -> tuple[int, int | None, Weighting]:
    """The checked ``(coordinate, floor, weighting)`` of a ride on ``model`` (coordinates in
    ``[0, n_dof)``)."""
    if not isinstance(model, SuspensionModel):
        raise TypeError(f"model: expected a SuspensionModel, got {type(model).__name__}")
    check_rates(model)
    n = model.n_dof
    c = _coordinate("coordinate", coordinate, n)
    fl = None if floor is None else _coordinate("floor", floor, n)
    if fl is not None and fl == c:  # SEAT = 100 % by construction: a floor is where the seat stands
        raise ValueError(f"floor: the floor is the output coordinate itself ({c}); give the coordinate the seat stands on")
    w = _weighting_of(weighting)
    directive_factor(w.name)  # the day's exposure needs it: refused before anything is solved
    return c, fl, w


def _coordinate(name: str, value: Any, n: int) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name}: expected an integer coordinate, got {type(value).__name__}")
    c = int(value)
    if not -n <= c < n:
        raise ValueError(f"{name}: must be in [{-n}, {n - 1}] for a model of {n} coordinates, got {c}")
    return c % n


def _pairs(value: Any, model: SuspensionModel) -> tuple[tuple[int, int], ...]:
    return model.links if value is None else as_index_pairs("suspension", value, model.n_dof)


def _influence(model: SuspensionModel, influence: Any, offsets: Any, wheelbase: Any) -> tuple[Any, FloatArray]:
    """``(inputs for frequency_response, offsets (m) of the contacts)``."""
    if wheelbase is not None:
        if offsets is not None:
            raise ValueError("wheelbase: give either wheelbase or offsets, not both")
        offsets = (0.0, as_float("wheelbase", wheelbase, positive=True))
    if influence is None:
        if offsets is not None and np.asarray(offsets, dtype=np.float64).size != 1:
            given = "wheelbase" if wheelbase is not None else "offsets"  # the argument the caller gave
            raise ValueError(f"{given}: several contacts need an influence matrix (influence=, one column per contact)")
        return "ground", np.zeros(1)
    n = model.n_dof
    r = as_real_array("influence", influence, f"a real ({n}, n_contacts) matrix")
    if r.ndim == 1:
        r = r[:, None]
    if r.ndim != 2 or r.shape[0] != n or r.shape[1] == 0:
        raise ValueError(f"influence: expected a ({n}, n_contacts) matrix with at least one contact, got shape {r.shape}")
    if not np.all(np.isfinite(r)):
        raise ValueError("influence: entries must be finite")
    m = r.shape[1]
    if offsets is None:
        if m != 1:
            raise ValueError(f"offsets: {m} contacts need {m} offsets (m behind the first contact)")
        off = np.zeros(1)
    else:
        off = np.atleast_1d(as_real_array("offsets", offsets, f"{m} distances (m)"))
        if off.shape != (m,) or not np.all(np.isfinite(off)):
            raise ValueError(f"offsets: expected {m} finite distances (m), got {off.tolist()}")
    return r, off


def _road_parameters(road: Any, speed: Any, band: Any) -> tuple[float, float, float, tuple[float, float], str | None]:
    """``(G_d(n0) m^3, waviness, speed m/s, band cycles/m, class letter)`` of a road argument."""
    if isinstance(road, Road):
        rnd = road._random()
        if speed is None:
            if not isinstance(road.speed, ConstantSpeed):
                raise TypeError("speed: the road has a speed history; give a constant speed")
            speed = road.speed.value
        return rnd.g0, rnd.waviness, as_float("speed", speed, positive=True), rnd.narrowed_band(band), rnd.road_class
    g0, letter = g0_of("road", road)
    if speed is None:
        raise TypeError("speed: expected a forward speed in m/s")
    lo_hi = ISO8608_BAND if band is None else as_band("band", band)
    return g0, 2.0, as_float("speed", speed, positive=True), lo_hi, letter


def _poles(model: SuspensionModel) -> NDArray[np.complex128]:
    """Eigenvalues (rad/s) of the first-order form of ``M x'' + B x' + K x = 0``."""
    out: NDArray[np.complex128] = np.linalg.eigvals(state_matrix(model)).astype(np.complex128)
    return out


def _narrowest(poles: Sequence[complex], f_lo: float, f_hi: float) -> tuple[float, float] | None:
    """``(f_d, g)`` (Hz) of the resonance with the smallest half-power half-width ``g = -Re(p) /
    2 pi`` among the poles whose damped frequency ``f_d`` lies in ``[f_lo, f_hi]`` (where the road
    drives the model); None when no pole does."""
    best: tuple[float, float] | None = None
    for p in poles:
        if p.imag <= 0.0:
            continue
        f_d, g = p.imag / (2.0 * math.pi), -p.real / (2.0 * math.pi)
        if g < 1e-12 * f_d:  # undamped, to the rounding of the eigenvalues
            g = 0.0
        if f_lo <= f_d <= f_hi and (best is None or g < best[1]):
            best = (f_d, g)
    return best


def _length_for(speed: float, g: float, rtol: float) -> float:
    """``V ln(2 / rtol) / (2 pi g)`` (m), inf for ``g = 0``: see :func:`resolving_length`."""
    return math.inf if g <= 0.0 else speed * math.log(2.0 / rtol) / (2.0 * math.pi * g)


def resolving_length(
    model: SuspensionModel,
    speed: float,
    *,
    rtol: float = ROAD_RTOL,
    band: tuple[float, float] | None = None,
    decoupling: str | None = None,
) -> float:
    """The shortest generated road (m) whose ride at ``speed`` (m/s) is that of its class.

    A generated ISO 8608 road of length L is a sum of lines ``k / L`` cycles/m, at ``f_k = k V / L``
    Hz when driven, and its steady-state mean square is the line sum of the response, not the
    integral over the class's continuous spectrum. Near a resonance of half-power half-width
    ``g = -Re(p) / 2 pi`` (Hz) the response spectrum is a Lorentzian, whose sum over lines
    ``Delta = V / L`` apart departs from its integral by at most ``2 exp(-2 pi g / Delta)`` of it
    (Poisson summation), wherever the lines fall. So ``L = V ln(2 / rtol) / (2 pi g)`` for the
    narrowest resonance inside the band (``band``, cycles/m, default ISO 8608's, times V) keeps
    every resonance's share within ``rtol``; at least ``1 / n_min``, the longest wavelength; inf
    for an undamped resonance. ``decoupling`` "rayleigh" or "diagonal" takes the resonances of
    that modal approximation instead of the exact ones. The paper's model with the typical seat
    (a damping ratio of 0.0025 at 0.40 Hz) needs 2.6 km at 3 m/s."""
    if not isinstance(model, SuspensionModel):
        raise TypeError(f"model: expected a SuspensionModel, got {type(model).__name__}")
    check_rates(model)
    v = as_float("speed", speed, positive=True)
    rtol = as_float("rtol", rtol, positive=True)
    if rtol >= 2.0:
        raise ValueError(f"rtol: must be below 2 (a relative departure of the line sum), got {rtol:g}")
    lo, hi = as_band("band", ISO8608_BAND if band is None else band)
    narrow = _narrowest(_resonances(model, decoupling), lo * v, hi * v)
    return max(1.0 / lo, 0.0 if narrow is None else _length_for(v, narrow[1], rtol))


def default_road_length(model: SuspensionModel, speed: float, *, decoupling: str | None = None) -> float:
    """The length (m) of the road a ride sweep and a ``tractor-fem ride`` config generate when
    none is given: :func:`resolving_length` at :data:`ROAD_RTOL`, at least
    :data:`MIN_ROAD_LENGTH` and at most :data:`MAX_ROAD_LENGTH` (a longer need is warned
    about by :func:`ride_estimate` of the road)."""
    need = resolving_length(model, speed, decoupling=decoupling)
    return min(MAX_ROAD_LENGTH, max(MIN_ROAD_LENGTH, need))


def _resonances(model: SuspensionModel, decoupling: str | None) -> list[complex]:
    """The poles (rad/s) of the system a ride solves: the exact ones (None or "coupled"), else
    those of the modal equations of ``decoupling``."""
    if decoupling is None or one_of("decoupling", decoupling, _TIME_DECOUPLINGS) == "coupled":
        return [complex(p) for p in _poles(model)]
    ma = modal_analysis(model, decoupling=decoupling)
    out: list[complex] = []
    for w2, b in zip(ma.omega2, ma.modal_damping, strict=True):
        out.extend(complex(r) for r in np.roots([1.0, float(b), float(w2)]))
    return out


class _Grid:
    """Nested frequency grid on ``[f_lo, f_hi]`` (Hz): logarithmic points, points ``f_d + g
    tan(theta)`` (theta uniform) about each lightly damped resonance (a peak of half-width g maps
    to a nearly constant integrand in theta), and a uniform grid when several contacts make the
    integrand ripple with period ``period`` (Hz). :meth:`refine` adds the midpoints of every part
    in its own parameter, so the old points stay bit-identical."""

    def __init__(self, f_lo: float, f_hi: float, poles: Sequence[complex], period: float | None) -> None:
        self.f_lo, self.f_hi = f_lo, f_hi
        decades = math.log10(f_hi) - math.log10(f_lo)  # the quotient of a wide band overflows
        self.maps: list[tuple[Callable[[FloatArray], FloatArray], FloatArray]] = []
        n_log = max(2, math.ceil(16 * decades)) + 1
        self.maps.append((np.exp, np.linspace(math.log(f_lo), math.log(f_hi), n_log)))
        for p in poles:
            if p.imag <= 0.0:
                continue
            f_d = p.imag / (2.0 * math.pi)
            g = max(-p.real / (2.0 * math.pi), 1e-12 * f_d)
            if g > 0.5 * f_d:  # heavily damped: the logarithmic points resolve it
                continue
            th0, th1 = math.atan((f_lo - f_d) / g), math.atan((f_hi - f_d) / g)
            if th1 - th0 < 1e-9:
                continue

            def tan_map(th: FloatArray, f_d: float = f_d, g: float = g) -> FloatArray:
                out: FloatArray = f_d + g * np.tan(th)
                return out

            self.maps.append((tan_map, np.linspace(th0, th1, 17)))
        if period is not None:
            self.maps.append((lambda x: x, np.linspace(f_lo, f_hi, self.uniform_points(f_lo, f_hi, period))))

    @staticmethod
    def uniform_points(f_lo: float, f_hi: float, period: float) -> int:
        """Points of the uniform part: 16 per ripple period."""
        return math.ceil(16 * (f_hi - f_lo) / period) + 1

    def points(self) -> FloatArray:
        f = np.concatenate([fn(p) for fn, p in self.maps])
        out: FloatArray = np.unique(np.clip(f, self.f_lo, self.f_hi))
        return out

    def refine(self) -> None:
        self.maps = [(fn, np.sort(np.concatenate((p, 0.5 * (p[:-1] + p[1:]))))) for fn, p in self.maps]


@dataclass(frozen=True, eq=False)  # arrays inside: equal when identical
class RideEstimate:
    """Frequency-domain ride estimate for a random road at constant speed.

    ``a_w`` (m/s^2) weighted r.m.s. of the output coordinate; ``a_w_floor`` and ``seat`` (SEAT, %)
    when a floor coordinate was given; ``vdv`` (m/s^1.75) the Gaussian value ``(3 T)^(1/4) a_w``
    over ``exposure_time`` T; ``mtvv`` (m/s^2) the expected largest 1 s running r.m.s. over T
    for a Gaussian signal (:func:`~tractor_fem.extremes.largest_running_rms`: the window's mean
    square of the signal's envelope, with Rice's rate of upcrossings and the envelope's first
    passage as a diffusion, the two in series; never below ``a_w``); ``exposure`` the
    :class:`~tractor_fem.comfort.DailyExposure`.
    ``travel_pairs`` the suspension links ``(i, j)``, ``travel_rms`` (m) the r.m.s. of ``x_i -
    x_j`` and ``travel_peak`` (m) the expected largest ``|x_i - x_j|`` over T, as :func:`ride_day`
    reports it (:func:`~tractor_fem.extremes.largest_magnitude`: Rice's crossings of either sign
    and the envelope's first passage, the two in series; never below ``sigma``). Both hold a
    lightly damped mode's slow envelope, which makes the largest values of a record far from
    those of independent windows or crossings; against Monte Carlo of Gaussian records with the
    same spectra they are within 7 % where the record holds two envelope correlation times
    (``B_s T >= 2``), the travel peak down to 14 % low below (``docs/ride.md``).
    ``frequency`` (Hz) the final grid, ``weighted_psd`` ((m/s^2)^2/Hz) ``|W|^2 S_a`` on it,
    ``quadrature_error`` the relative change of the mean squares between the last two grids
    (trapezoidal rule with one Richardson step, ``I + (I - I_coarse) / 3``; the largest over the
    outputs), ``statistical_bandwidth`` B_s (Hz) of ``|W|^2 S_a``; ``decoupling`` None for the
    exact transfer functions, else the modal approximation used; ``road_period`` (s) the period
    ``L / V`` of the response to a generated road of length L given as a
    :class:`~tractor_fem.road.Road` (None for a class letter or G_d(n0): no profile, no period).

    For such a road every figure is that of the road itself, the steady-state sum over its lines
    ``f_k = k V / L`` (:meth:`~tractor_fem.road.RandomProfile.lines`), which :func:`ride_day`
    measures over whole periods of it: ``frequency`` holds the lines, ``weighted_psd`` their
    powers over the spacing ``V / L``, ``statistical_bandwidth`` ``Delta (sum p)^2 / sum p^2``,
    ``quadrature_error`` 0 (an exact sum); ``mtvv`` and ``travel_peak`` over at most one period
    (the response repeats). ``a_w_class`` (m/s^2) is a_w on the class's continuous
    spectrum, the integral above (a_w itself for a class letter or G_d(n0)); a road whose lines
    are too sparse for a resonance departs from it, warned about by
    :class:`~tractor_fem.errors.ShortRoadWarning` past 1 % (:func:`resolving_length`).
    """

    a_w: float
    a_w_floor: float | None
    seat: float | None
    vdv: float
    mtvv: float
    exposure: DailyExposure
    exposure_time: float
    speed: float
    g0: float
    road_class: str | None
    weighting: str
    coordinate: int
    floor: int | None
    travel_pairs: tuple[tuple[int, int], ...]
    travel_rms: tuple[float, ...]
    travel_peak: tuple[float, ...]
    frequency: FloatArray
    weighted_psd: FloatArray
    quadrature_error: float
    statistical_bandwidth: float
    decoupling: str | None
    road_period: float | None = None
    a_w_class: float | None = None

    @property
    def a8(self) -> float:
        """A(8) (m/s^2) for the exposure time."""
        return self.exposure.a8

    def degrees_of_freedom(self, horizon: float, *, period: float | str | None = "road") -> float:
        """``nu`` of the mean square of a record of ``horizon`` s, distributed as
        ``chi^2_nu / nu``: ``2 B_s / (1/T - 1/T_p)`` with the period ``T_p`` (s) of a periodic
        road for ``T <= T_p``, ``2 B_s T`` for ``period=None``, a non-periodic Gaussian signal.
        A record of ``m`` whole periods and a rest ``T_r < T_p`` fluctuates only through the
        rest, weighted ``T_r / T``: ``2 B_s T^2 / (T_r (1 - T_r / T_p))`` (``inf`` for whole
        periods, which have no statistical error; the first form for ``m = 0``).
        ``period="road"`` (default) takes :attr:`road_period`, the period of the generated road
        the estimate was made for (so a record of that road, e.g. through
        :class:`PeriodicGround`, gets its own figure), or none when the estimate had no
        profile."""
        t = as_float("horizon", horizon, positive=True)
        inv_p = self._inverse_period(period)
        if inv_p == 0.0:
            return 2.0 * self.statistical_bandwidth * t
        rest = math.fmod(t, 1.0 / inv_p)
        inv = rest * (1.0 - rest * inv_p) / (t * t)
        return math.inf if inv <= 0.0 else 2.0 * self.statistical_bandwidth / inv

    def record_for(self, nu: float, *, period: float | str | None = "road") -> float:
        """The shortest record (s) whose mean square has ``nu`` :meth:`degrees_of_freedom`
        (``period`` as there): ``1 / (1/T_p + 2 B_s / nu)``, shorter than the period. ``nu = 200``
        gives a statistical error of 5 %."""
        dof = as_float("nu", nu, positive=True)
        return 1.0 / (self._inverse_period(period) + 2.0 * self.statistical_bandwidth / dof)

    def _inverse_period(self, period: float | str | None) -> float:
        """``1 / T_p`` (1/s) of a ``period`` argument: 0 for None, :attr:`road_period`'s for
        ``"road"``."""
        if isinstance(period, str):
            if period != "road":
                raise ValueError(f"period: expected a period in s, None or 'road', got {period!r}")
            period = self.road_period
        return 0.0 if period is None else 1.0 / as_float("period", period, positive=True)

    def statistical_error(self, horizon: float, *, period: float | str | None = "road") -> float:
        """Relative standard deviation of a_w measured over a record of ``horizon`` s, with
        ``nu`` :meth:`degrees_of_freedom` (``period`` as there): ``sqrt(1 - E^2)``, ``E`` the mean
        of ``sqrt(chi^2_nu / nu)``; ``1 / (2 sqrt(B_s T))`` (``sqrt((1/T - 1/T_p) / B_s) / 2`` for
        a periodic road) to first order in ``1 / nu``, and below 1 for any record, where the
        first-order figure passes 100 % for ``B_s T < 1/4``."""
        return chi_root_error(self.degrees_of_freedom(horizon, period=period))


def chi_root_error(nu: float) -> float:
    """Relative standard deviation of ``sqrt(chi^2_nu / nu)``: ``sqrt(1 - E^2)`` with ``E =
    sqrt(2 / nu) Gamma((nu + 1) / 2) / Gamma(nu / 2)``; 0 for ``nu = inf``. From ``nu = 100`` on,
    ``ln E`` is the asymptotic series of ``ln(Gamma(x + 1/2) / (Gamma(x) sqrt(x)))``, ``x = nu / 2``,
    whose first neglected term is below 1e-16 of it there (the log-gammas cancel to 1e-12)."""
    if math.isinf(nu):
        return 0.0
    if nu >= 100.0:
        x = 0.5 * nu
        log_e = -1.0 / (8.0 * x) + 1.0 / (192.0 * x**3) - 1.0 / (640.0 * x**5) + 17.0 / (14336.0 * x**7)
    else:
        log_e = 0.5 * math.log(2.0 / nu) + math.lgamma(0.5 * (nu + 1.0)) - math.lgamma(0.5 * nu)
    return math.sqrt(-math.expm1(2.0 * log_e))


def ride_estimate(
    model: SuspensionModel,
    road: str | float | Road,
    speed: float | None = None,
    *,
    coordinate: int = -1,
    floor: int | None = None,
    weighting: Weighting | str = "Wk",
    exposure_time: float = _8H,
    influence: Any = None,
    offsets: Any = None,
    wheelbase: float | None = None,
    suspension: Any = None,
    decoupling: str | None = None,
    band: tuple[float, float] | None = None,
    limits: ExposureLimits | None = None,
    tau: float = 1.0,
    rtol: float = 1e-4,
    max_level: int = 12,
) -> RideEstimate:
    """Frequency-domain screening estimate of the ride of ``model`` on an ISO 8608 road.

    Parameters
    ----------
    model : SuspensionModel
    road : class letter "A"-"H", G_d(n0) (m^3) or an ISO 8608 :class:`~tractor_fem.road.Road`
    speed : float
        Forward speed V (m/s); a Road's own constant speed when None.
    coordinate : int
        The output coordinate (the seat; default the last one, where :func:`~tractor_fem.seat.add_seat`
        puts it).
    floor : int, optional
        The coordinate the seat stands on: gives ``a_w_floor`` and SEAT.
    weighting : name or Weighting
        ISO 2631-1 weighting ("Wk" vertical).
    exposure_time : float
        Daily exposure T (s, in (0, 24 h]), default 8 h.
    influence, offsets, wheelbase
        Several contacts on one track: the influence matrix R (n, m) and the distance (m) of each
        contact behind the first (``wheelbase=w`` is ``offsets=(0, w)``); default one input
        under all ground attachments (R = 1).
    suspension : sequence of (i, j), optional
        Links whose travel ``x_i - x_j`` is reported; default every spring or damper link.
    decoupling : None, "coupled", "rayleigh" or "diagonal"
        None or "coupled" (the same): the exact coupled transfer functions, the default; else a
        modal approximation, for comparison only: "rayleigh" is the paper's Rayleigh quotient
        taken against the identity (for the paper's model with the typical seat it makes a_w
        about 12 times too low), "diagonal" drops the coupling of the generalized damping.
    band : (n_min, n_max), optional
        The road's spatial-frequency band (cycles/m); a Road's own, else ISO 8608's. For a Road it
        narrows the road's own band (the road has nothing outside it).
    rtol : float
        The grid is refined (each part doubled) until ``a_w`` of two successive grids differs
        by at most ``rtol`` relative (and every travel r.m.s. likewise).
    """
    c, fl, w = _outputs(model, coordinate, floor, weighting)
    t_exp = check_exposure_time("exposure_time", exposure_time)
    tau = as_float("tau", tau, positive=True)
    max_level = as_count("max_level", max_level, minimum=0)  # a bare TypeError for 1.5, an rtol error for -1 before
    rtol = as_float("rtol", rtol, positive=True)
    if decoupling is not None:
        decoupling = one_of("decoupling", decoupling, ("coupled", "rayleigh", "diagonal"))
        if decoupling == "coupled":
            decoupling = None
    g0, waviness, v, lo_hi, letter = _road_parameters(road, speed, band)
    road_period = None
    road_lines = None
    own_band = True
    road_length = math.inf
    if isinstance(road, Road):
        rnd = road.spectral_part()
        lo, hi = rnd.extent
        road_length = hi - lo
        road_period = road_length / v
        own_band = lo_hi == rnd.band
        if rnd.has_lines:
            n_lines, p_lines = rnd.lines()
            if not own_band:  # a narrower band: the lines inside it
                inside = (n_lines >= lo_hi[0]) & (n_lines <= lo_hi[1])
                n_lines, p_lines = n_lines[inside], p_lines[inside]
            keep = p_lines > 0.0
            n_lines, p_lines = n_lines[keep], p_lines[keep]
            road_lines = n_lines, p_lines, rnd
    inputs, off = _influence(model, influence, offsets, wheelbase)
    pairs = _pairs(suspension, model)
    outputs: list[Any] = [("a", c)] + ([("a", fl)] if fl is not None else []) + [("deflection", i, j) for i, j in pairs]
    f_lo, f_hi = lo_hi[0] * v, lo_hi[1] * v
    if not f_lo >= np.finfo(np.float64).tiny:  # subnormal frequencies: log grids and n = f / V fail
        blamed = "band" if band is not None and lo_hi[0] < ISO8608_BAND[0] else "speed"
        raise ValueError(
            f"{blamed}: {v:g} m/s puts the road's band ({lo_hi[0]:g}-{lo_hi[1]:g} cycles/m) at {f_lo:g}-{f_hi:g} Hz, "
            "below the normal float64 range"
        )
    f_max = highest_frequency(model, inputs)
    if f_hi > f_max:
        blamed = "band" if band is not None and lo_hi[1] > ISO8608_BAND[1] else "speed"
        raise ValueError(
            f"{blamed}: {v:g} m/s puts the road's band ({lo_hi[0]:g}-{lo_hi[1]:g} cycles/m) at {f_lo:g}-{f_hi:g} Hz, "
            f"above the {f_max:.4g} Hz at which this model's response can be formed in float64"
        )
    resonances = _resonances(model, decoupling)  # of the system solved: the warning's
    poles = resonances if decoupling is None else [complex(p) for p in _poles(model)] + resonances
    spread = float(np.max(off) - np.min(off))
    period = v / spread if spread > 0.0 else None

    def check_grid(n_all: int, n_new: int) -> None:
        """A grid of ``n_all`` frequencies, ``n_new`` of them to be solved: each the dynamic
        stiffness, its scaled copy and LU, the right-hand sides and the outputs (complex), and
        the grid's own arrays (the points, sorted, and the spectra). Contacts far apart make
        the grid as long as their ripple is fine."""
        per_new = 2 * (4 * model.n_dof**2 + 4 * model.n_dof * off.size + 4 * len(outputs))
        what = f"the frequency grid of {n_all} frequencies"
        if period is not None:
            what += f" (16 per {period:.3g} Hz ripple of contacts {spread:g} m apart: wheelbase, offsets)"
        check_memory(what, per_new * n_new + (6 + 2 * len(outputs)) * n_all)

    if period is not None:
        n_uniform = _Grid.uniform_points(f_lo, f_hi, period)
        check_grid(n_uniform, n_uniform)
    grid = _Grid(f_lo, f_hi, poles, period)
    f = np.zeros(0)
    s = np.zeros((0, len(outputs)))
    prev_ms: FloatArray | None = None
    prev_rich: FloatArray | None = None
    quad = math.inf
    # Every refinement solves the new frequencies; a modal decoupling warns of its departure at
    # each (the figure creeping up as the grid resolves the peak): the last grid's is the one said.
    with capture_records() as caught:  # thread-safe: a sweep's cases may run in threads
        for _ in range(max_level + 1):
            f_all = grid.points()
            new = ~np.isin(f_all, f)
            check_grid(f_all.size, int(np.count_nonzero(new)))
            psd = response_psd(
                model,
                g0,
                v,
                f_all[new],
                outputs=outputs,
                inputs=inputs,
                offsets=None if isinstance(inputs, str) else off,
                waviness=waviness,
                band=lo_hi,
                decoupling=decoupling,
            )
            s_new = np.array(psd.S, dtype=np.float64)
            w_new = w.magnitude(f_all[new]) ** 2
            s_new[:, 0] *= w_new
            if fl is not None:
                s_new[:, 1] *= w_new
            s_all = np.empty((f_all.size, len(outputs)))
            s_all[new] = s_new
            s_all[~new] = s
            f, s = f_all, s_all
            ms: FloatArray = np.asarray(np.trapezoid(s, f, axis=0), dtype=np.float64)
            if prev_ms is not None:
                rich: FloatArray = ms + (ms - prev_ms) / 3.0  # trapezoidal error ~ h^2
                if prev_rich is not None:
                    quad = float(np.max(np.abs(rich - prev_rich) / np.maximum(np.abs(rich), 1e-300)))
                    if quad <= 2.0 * rtol:  # a mean square within 2 rtol: the r.m.s. within rtol
                        ms = rich
                        break
                prev_rich = rich
            prev_ms = ms
            grid.refine()
        else:
            raise ValueError(
                f"rtol: the frequency grid did not converge to {rtol:g} within max_level = {max_level} refinements "
                f"(last relative change {quad:.3g})"
            )
    departures = [rec for rec in caught if issubclass(rec[1], DecouplingWarning)]
    others = [rec for rec in caught if not issubclass(rec[1], DecouplingWarning)]
    for text, category in dict.fromkeys(others + departures[-1:]):  # each once: every grid gives its own
        warn_at_caller(text, category)
    first_travel = 1 + (fl is not None)
    a_w_class = math.sqrt(float(ms[0]))
    sw = s[:, 0].copy()
    b_s = _bandwidth(float(ms[0]), sw, f)
    # the largest values from the spectra as lines: the grid's quadrature weights times the PSD,
    # scaled to the converged mean squares
    lines_f, lines_p = f, s * trapezoid_weights(f)[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        lines_p = lines_p * np.where(np.sum(lines_p, axis=0) > 0.0, ms / np.sum(lines_p, axis=0), 0.0)
    bands = [_bandwidth(float(ms[first_travel + k]), s[:, first_travel + k], f) for k in range(len(pairs))]
    t_extreme = t_exp  # the largest values are sought over this long
    if road_lines is not None:
        ms_class = ms
        n_k, power, profile = road_lines
        dx = profile._dx
        loss = np.sinc(n_k * dx) ** 4  # the interpolation's loss, divided out where the line spacing alone is judged
        f, p = n_k * v, _line_powers(model, v, n_k, power, outputs, inputs, off, decoupling, w, fl is not None)
        # the interpolation's images, which the road driven has too; a narrower band keeps the
        # lines inside it, whose images lie outside it
        n_img, power_img = profile.images(n_k, power) if own_band else (n_k[:0], power[:0])
        if _images_negligible(
            n_img, power_img, n_k.size, np.sum(p, axis=0), poles, model, v, outputs, inputs, off, decoupling, w, fl is not None
        ):
            n_img, power_img = n_img[:0], power_img[:0]
        p_img = _line_powers(model, v, n_img, power_img, outputs, inputs, off, decoupling, w, fl is not None)
        if n_k.size:
            _check_images(float(np.sum(p[:, 0])), float(np.sum(p_img[:, 0])), dx, v, float(np.max(n_k)), w.name)
        sparse = np.sum(p / loss[:, None], axis=0)  # the lines as generated, before the interpolation's loss and images
        order = np.argsort(np.concatenate([f, n_img * v]), kind="stable")
        f, p = np.concatenate([f, n_img * v])[order], np.concatenate([p, p_img])[order]
        ms = np.sum(p, axis=0)
        spacing = v / road_length
        sw = p[:, 0] / spacing  # the line powers over their spacing: a PSD whose sum times the spacing is a_w^2
        b_s = _line_bandwidth(p[:, 0], spacing)
        lines_f, lines_p = f, p
        bands = [_line_bandwidth(p[:, first_travel + k], spacing) for k in range(len(pairs))]
        quad = 0.0
        t_extreme = min(t_exp, road_length / v)  # the response repeats every period
        names = ["a_w"] + (["a_w_floor"] if fl is not None else []) + [f"the travel x{i} - x{j}" for i, j in pairs]
        variance = float(np.sum(power / loss)) / iso8608_variance(g0, waviness, lo_hi) - 1.0 if own_band else 0.0
        _check_road_length(sparse, ms_class, names, road_length, v, resonances, (f_lo, f_hi), variance, math.sqrt(float(ms[0])))
    a_w = math.sqrt(float(ms[0]))
    a_floor = math.sqrt(float(ms[1])) if fl is not None else None
    seat = 100.0 * a_w / a_floor if a_floor else None
    vdv = (3.0 * t_exp) ** 0.25 * a_w
    # never below the r.m.s. (the lines' sums round apart from the mean squares by an ulp)
    mtvv = max(a_w, largest_running_rms(lines_f, lines_p[:, 0], tau, t_extreme, b_s))
    travel_rms = [math.sqrt(float(ms[first_travel + k])) for k in range(len(pairs))]
    travel_peak = [
        max(sigma, largest_magnitude(lines_f, lines_p[:, first_travel + k], t_extreme, bands[k]))
        for k, sigma in enumerate(travel_rms)
    ]
    exposure = daily_exposure(a_w, t_exp, vdv=vdv, measurement_time=t_exp, limits=limits, weighting=w.name)
    return RideEstimate(
        a_w=a_w,
        a_w_floor=a_floor,
        seat=seat,
        vdv=vdv,
        mtvv=mtvv,
        exposure=exposure,
        exposure_time=t_exp,
        speed=v,
        g0=g0,
        road_class=letter,
        weighting=w.name,
        coordinate=c,
        floor=fl,
        travel_pairs=pairs,
        travel_rms=tuple(travel_rms),
        travel_peak=tuple(travel_peak),
        frequency=f,
        weighted_psd=sw,
        quadrature_error=quad,
        statistical_bandwidth=b_s,
        decoupling=decoupling,
        road_period=road_period,
        a_w_class=a_w_class,
    )


#: Images whose mean square is bounded below this share of the lines' in every output are left
#: out of :func:`ride_estimate` (their a_w share under 5e-7, far inside its quadrature tolerance).
IMAGE_NEGLIGIBLE = 1e-6


def _images_negligible(
    n_img: FloatArray,
    power_img: FloatArray,
    n_lines: int,
    lines: FloatArray,
    poles: Sequence[complex],
    model: SuspensionModel,
    v: float,
    outputs: list[Any],
    inputs: Any,
    off: FloatArray,
    decoupling: str | None,
    w: Weighting,
    floor: bool,
) -> bool:
    """Whether the images ``(n_img, power_img)`` (:meth:`~tractor_fem.road.RandomProfile.images`,
    ``n_lines`` of them per order) add under :data:`IMAGE_NEGLIGIBLE` of the lines' mean
    squares ``lines`` to every output: each order's input power times twice the largest gain
    on 65 points across its band and at the poles inside it. Driven at 3 m/s they lie above
    130 Hz and the bound decides it at the cost of about 500 transfer functions (the images
    themselves are 8 per line: 57,000 for a default road under the seated paper model, which
    took the estimate from 50 to 370 ms)."""
    if n_img.size == 0:
        return True
    if n_lines == 0 or not np.all(lines > 0.0):
        return n_lines == 0
    at_poles = [abs(z) / (2.0 * math.pi * v) for z in poles] + [abs(z.imag) / (2.0 * math.pi * v) for z in poles]
    probes, owners, totals = [], [], []
    for block in range(n_img.size // n_lines):
        part = slice(block * n_lines, (block + 1) * n_lines)
        lo, hi = float(np.min(n_img[part])), float(np.max(n_img[part]))
        probe = np.concatenate([np.linspace(lo, hi, 65), [n for n in at_poles if lo < n < hi]])
        probes.append(probe)
        owners.append(np.full(probe.size, block))
        totals.append(float(np.sum(power_img[part])))
    probe_all, owner = np.concatenate(probes), np.concatenate(owners)
    gain = _line_powers(model, v, probe_all, np.ones(probe_all.size), outputs, inputs, off, decoupling, w, floor)
    bound = sum(total * 2.0 * np.max(gain[owner == block], axis=0) for block, total in enumerate(totals))
    return bool(np.all(np.asarray(bound) <= IMAGE_NEGLIGIBLE * lines))


#: The share of a_w that a road's interpolation images may add before :func:`ride_estimate` warns.
IMAGE_SHARE = 0.01


def _check_images(lines: float, images: float, dx: float, v: float, n_top: float, weighting: str) -> None:
    """:class:`~tractor_fem.road.CoarseProfileWarning` where the images of the linear
    interpolation between a generated road's samples (:meth:`~tractor_fem.road.RandomProfile.images`,
    mean square ``images`` beside the lines' ``lines`` in the weighted output) add more than
    :data:`IMAGE_SHARE` to a_w: driven slowly, the samples' rate ``V / dx`` brings them into the
    weighting's band (class E at 0.1 m/s on the quarter car: +168 %). The spacing advised cuts
    their power by about ``(dx' / dx)^4`` (their ``sinc^4``) and moves them up."""
    if not (lines > 0.0 and images > 0.0):
        return
    share = math.sqrt(1.0 + images / lines) - 1.0
    if share <= IMAGE_SHARE:
        return
    # their sinc^4 alone would need (IMAGE_SHARE / share)^(1/4); the model's response where they
    # move to differs (a factor 2 covers the quarter car from 0.1 to 0.2 m/s, class E)
    finer = dx * (IMAGE_SHARE / (2.0 * share)) ** 0.25
    warn_at_caller(
        f"road: its samples {dx:.4g} m apart, driven at {v:g} m/s, put the images of the linear interpolation between "
        f"them at {v * (1.0 / dx - n_top):.4g} Hz and above, which add {100.0 * share:.3g} % to the {weighting}-weighted "
        f"a_w: the road driven is not its spectrum there; generate it with spacing <= about {finer:.3g} m "
        "(Road.iso8608(..., spacing=))",
        CoarseProfileWarning,
    )


#: Lines per call of the transfer functions in :func:`_line_powers` (bounds its memory).
_LINES_PER_CALL = 1 << 15


def _line_powers(
    model: SuspensionModel,
    v: float,
    n: FloatArray,
    power: FloatArray,
    outputs: list[Any],
    inputs: Any,
    offsets: FloatArray,
    decoupling: str | None,
    w: Weighting,
    floor: bool,
) -> FloatArray:
    """``(n_lines, n_outputs)`` mean squares of the steady-state response to road lines at
    ``n`` cycles/m of height mean square ``power`` (m^2) driven at ``v`` m/s: ``|H(n V)|^2
    power``, times ``|W|^2`` for the output acceleration (and the floor's)."""
    out = np.empty((n.size, len(outputs)))
    for i in range(0, n.size, _LINES_PER_CALL):
        part = slice(i, i + _LINES_PER_CALL)
        f = n[part] * v
        _, h = track_transfer(
            model,
            f,
            v,
            outputs=outputs,
            inputs=inputs,
            offsets=None if isinstance(inputs, str) else offsets,
            decoupling=decoupling,
        )
        gain = np.abs(h) ** 2
        gain *= power[part, None]
        weight = w.magnitude(f) ** 2
        gain[:, 0] *= weight
        if floor:
            gain[:, 1] *= weight
        out[part] = gain
    return out


def _line_bandwidth(p: FloatArray, spacing: float) -> float:
    """``B_s = Delta (sum p)^2 / sum p^2`` (Hz) of line powers ``p`` ``Delta`` Hz apart: the
    statistical bandwidth of the PSD ``p / Delta`` (:func:`_bandwidth`), inf for no power."""
    peak = float(np.max(p)) if p.size else 0.0
    if not (math.isfinite(peak) and peak > 0.0):
        return math.inf
    unit = p / peak
    return spacing * float(np.sum(unit)) ** 2 / float(np.sum(unit * unit))


def _check_road_length(
    ms: FloatArray,
    ms_class: FloatArray,
    names: Sequence[str],
    length: float,
    v: float,
    poles: Sequence[complex],
    band: tuple[float, float],
    variance: float,
    a_w_road: float,
) -> None:
    """Warn (:class:`~tractor_fem.errors.ShortRoadWarning`) when an r.m.s. on the road's lines
    (mean squares ``ms``, without the interpolation's loss, which no length changes) departs from
    that on its class's continuous spectrum (``ms_class``) by more than :data:`ROAD_RTOL`;
    ``names`` the outputs' (a_w first), ``a_w_road`` the road's a_w (the loss included).
    ``variance`` is the relative departure of the road's height variance from its class's over the
    band: beyond rounding, the profile was not generated for its G_d(n0), and no length mends that."""
    with np.errstate(divide="ignore", invalid="ignore"):
        dev = np.where(ms_class > 0.0, np.sqrt(ms / ms_class) - 1.0, 0.0)
    worst = int(np.argmax(np.abs(dev)))
    if not abs(float(dev[worst])) > ROAD_RTOL:
        return
    if abs(variance) > 1e-9:
        warn_at_caller(
            f"road: its height variance is {100.0 * variance:+.3g} % off its class's G_d(n0) over the band (a profile not "
            f"generated for it): a_w on this road is {a_w_road:.4g} m/s^2 against "
            f"{math.sqrt(float(ms_class[0])):.4g} on its class's continuous spectrum ({100.0 * float(dev[0]):+.1f} %)",
            ShortRoadWarning,
        )
        return
    narrow = _narrowest(poles, band[0], band[1])
    why, need = "resolve the response", ""
    if narrow is not None:
        why = f"resolve the resonance at {narrow[0]:.3g} Hz ({2.0 * narrow[1]:.3g} Hz wide at half power)"
        need = f"; a road of at least {_length_for(v, narrow[1], ROAD_RTOL):.4g} m rides as its class (ride.resolving_length)"
    worse = "" if worst == 0 else f"; {names[worst]}: {100.0 * float(dev[worst]):+.1f} %"
    warn_at_caller(
        f"road: a road of {length:g} m repeats every {length / v:.4g} s at {v:g} m/s, and its spectral lines "
        f"{v / length:.3g} Hz apart do not {why}: a_w on this road is {a_w_road:.4g} m/s^2 against "
        f"{math.sqrt(float(ms_class[0])):.4g} on its class's continuous spectrum ({100.0 * float(dev[0]):+.1f} %{worse}){need}",
        ShortRoadWarning,
    )


# --------------------------------------------------------------------------------------------
# Time domain: a working day in chunks


def _generated_road(ground: Any) -> Road | None:
    """The generated road that ``ground`` repeats, when it is a :class:`PeriodicGround` of a
    random road alone, at constant speed, with its own period ``L / V``: a ground whose
    steady-state response is the sum over the road's lines (:meth:`RandomProfile.lines`).
    None for any other ground."""
    if not isinstance(ground, PeriodicGround):
        return None
    road = ground.base
    if not (isinstance(road, Road) and isinstance(road.speed, ConstantSpeed) and isinstance(road.profile, RandomProfile)):
        return None
    lo, hi = road.profile.extent
    own = (hi - lo) / road.speed.value
    if not road.profile.has_lines or abs(ground.period - own) > 1e-12 * own:
        return None
    return road


def _check_periodic_road(
    model: SuspensionModel,
    ground: Any,
    coordinate: int,
    floor: int | None,
    weighting: Weighting,
    influence: Any,
    offsets: Any,
    wheelbase: float | None,
    suspension: Any,
    decoupling: str,
    tau: float,
) -> None:
    """:func:`ride_day`'s :class:`~tractor_fem.errors.ShortRoadWarning`: a
    :class:`PeriodicGround` of a generated road drives its lines, ``V / L`` apart, and a day on
    it rides as its class only where they resolve every resonance. The figures are those of
    :func:`ride_estimate` of the road (its line sums against its class's continuous spectrum),
    for the outputs the day measures; the estimate's other warnings are the day's to give."""
    road = _generated_road(ground)
    if road is None:
        return
    with capture_records() as caught:  # thread-safe: a sweep's cases may run in threads
        try:
            ride_estimate(
                model,
                road,
                coordinate=coordinate,
                floor=floor,
                weighting=weighting,
                influence=influence,
                offsets=offsets,
                wheelbase=wheelbase,
                suspension=suspension,
                decoupling=decoupling,
                tau=tau,
            )
        except (ValueError, ArithmeticError):
            # no estimate to judge by (an undamped resonance, whose class figure is unbounded; a
            # grid that does not converge): the day does not need one, and says nothing of it
            return
    for text, category in caught:  # of the road: its length, and its samples' images at this speed
        if issubclass(category, (ShortRoadWarning, CoarseProfileWarning)):
            warn_at_caller(text, category)


@dataclass(frozen=True, eq=False)
class PeriodicGround:
    """A ground input repeated with period ``period`` (s): ``z(t) = base(t0 + (t - t0) mod T)``.

    A generated ISO 8608 road of length L is periodic with ``T = L / V`` at constant speed, so a
    profile of a few km drives a whole day exactly as the unbounded periodic profile would, with
    memory independent of the horizon. ``t0`` is when the contact enters the profile.
    """

    base: Any
    period: float
    t0: float = 0.0

    def __post_init__(self) -> None:
        as_ground_input("base", self.base)
        object.__setattr__(self, "period", as_float("period", self.period, positive=True))
        object.__setattr__(self, "t0", as_float("t0", self.t0))
        if isinstance(self.base, Road):  # one period from t0 must be on the base road
            enter, leave = self.base.time_covered
            end = self.t0 + self.period
            if self.t0 < enter or end > leave * (1.0 + 1e-12) + 1e-12:
                raise ValueError(
                    f"period: the base road covers t = {enter:.6g} to {leave:.6g} s; one period of {self.period:g} s "
                    f"from t0 = {self.t0:g} s runs from {self.t0:.6g} to {end:.6g} s"
                )

    @classmethod
    def of(cls, road: Road) -> PeriodicGround:
        """The periodic continuation of a generated ISO 8608 ``road`` at constant speed."""
        if not isinstance(road, Road) or not isinstance(road.speed, ConstantSpeed):
            raise TypeError("road: expected a Road at constant speed")
        rnd = road._random()
        lo, hi = rnd.extent
        t_enter, _ = road.time_covered
        return cls(road, (hi - lo) / road.speed.value, t_enter)

    def _wrap(self, t: FloatArray) -> FloatArray:
        tt = np.asarray(t, dtype=np.float64)
        out: FloatArray = self.t0 + np.mod(tt - self.t0, self.period)
        return out

    def displacement(self, t: FloatArray) -> FloatArray:
        """``z(t)`` (m)."""
        out: FloatArray = np.asarray(self.base.displacement(self._wrap(t)), dtype=np.float64)
        return out

    def velocity(self, t: FloatArray) -> FloatArray:
        """``z'(t)`` (m/s)."""
        out: FloatArray = np.asarray(self.base.velocity(self._wrap(t)), dtype=np.float64)
        return out

    def kinks(self, t1: float, t2: float) -> FloatArray:
        """The times in ``(t1, t2)`` where the input has a kink: the base's (its ``kinks(t1,
        t2)``, if it has one: see :class:`~tractor_fem.road.GroundInput`) over one period from
        ``t0``, ends included, and the wrap ``t0 + k period`` itself (where the continuation joins
        the base's end to its start), repeated in every period the window meets; none when the
        base gives no ``kinks``."""
        lo, hi = as_float("t1", t1), as_float("t2", t2)
        if getattr(self.base, "kinks", None) is None or not hi > lo:
            return np.zeros(0)
        # one period, its ends included: the base's kinks strictly inside a window a little wider
        pad = 1e-9 * self.period
        one = input_kinks("base", self.base, np.array([self.t0 - pad, self.t0 + self.period + pad]))
        phase = np.mod(one - self.t0, self.period)
        phase = np.sort(np.append(np.where(phase > self.period - pad, 0.0, phase), 0.0))
        phase = phase[np.concatenate([[True], np.diff(phase) > pad])]  # each once, to rounding
        first, last = math.floor((lo - self.t0) / self.period), math.floor((hi - self.t0) / self.period)
        shifts = self.t0 + self.period * np.arange(first, last + 1, dtype=np.float64)
        every = (shifts[:, None] + phase[None, :]).reshape(-1)
        out: FloatArray = np.unique(every[(every > lo) & (every < hi)])
        return out

    def at_offset(self, distance: float) -> PeriodicGround:
        """The same input under a contact ``distance`` m behind (a Road base at constant speed)."""
        if not isinstance(self.base, Road) or not isinstance(self.base.speed, ConstantSpeed):
            raise TypeError("distance: only a periodic Road at constant speed can be put under a further contact")
        d = as_float("distance", distance)
        # the rear input is the front one delayed by d / V: its own period and phase, not those
        # of a fresh continuation of the base road (a period of 100 s on a 200 s road came back
        # as 200 s: 0.159 m off the delayed front, a_w 3.5 % off)
        return PeriodicGround(self.base.at_offset(d), self.period, self.t0 + d / self.base.speed.value)


@dataclass(frozen=True, eq=False)  # arrays inside: equal when identical
class RideDay:
    """Time-domain ride over a horizon solved in chunks.

    ``metrics`` (:class:`~tractor_fem.comfort.RideMetrics`) of the weighted output acceleration
    after the warm-up; ``exposure`` for ``exposure_time`` (s) from those metrics (VDV scaled from
    the measured duration); ``floor_metrics`` and ``seat`` (SEAT %) when a floor coordinate was
    given; ``travel_pairs`` and ``travel_peak`` (m) the largest ``|x_i - x_j|`` seen;
    ``running_rms_t`` (s) and ``running_rms`` (m/s^2) the 1 s running r.m.s. (linear form) sampled
    at every ``trace_step`` s; ``spectrum_f`` (Hz), ``spectrum`` ((m/s^2)^2/Hz) the Welch PSD of the
    weighted acceleration (Hann segments of ``2^14`` samples, or of the largest power of 2 a
    shorter record holds: :func:`welch_segment`; half overlapping, averaged over the measured
    horizon; empty below 256 samples); ``warmup`` (s) solved before the measurement and
    ``transient_fraction`` ``exp(-sigma warmup)``, what is left then of the start transient's
    amplitude (``sigma`` the slowest decay rate of the free motion); ``decoupling`` as solved;
    ``n_elements`` time elements in ``n_chunks`` chunks, ``elapsed`` wall time (s);
    ``t``, ``x``, ``v``, ``a`` the histories when ``keep_histories=True`` (else None).
    """

    metrics: RideMetrics
    exposure: DailyExposure
    floor_metrics: RideMetrics | None
    seat: float | None
    travel_pairs: tuple[tuple[int, int], ...]
    travel_peak: tuple[float, ...]
    running_rms_t: FloatArray
    running_rms: FloatArray
    spectrum_f: FloatArray
    spectrum: FloatArray
    coordinate: int
    floor: int | None
    duration: float
    warmup: float
    transient_fraction: float
    decoupling: str
    dt: float
    n_elements: int
    n_chunks: int
    elapsed: float
    t: FloatArray | None = None
    x: FloatArray | None = None
    v: FloatArray | None = None
    a: FloatArray | None = None


class _Trace:
    """The linear running r.m.s. (window ``n_tau`` samples) at every ``every``-th sample, streamed."""

    def __init__(self, n_tau: int, every: int, dt: float, t_first: float) -> None:
        self.n_tau, self.every, self.dt, self.t_first = n_tau, every, dt, t_first
        self.tail = np.zeros(0)
        self.n = 0  # samples seen
        self.t: list[FloatArray] = []
        self.v: list[FloatArray] = []

    def update(self, aw: FloatArray) -> None:
        a2 = aw * aw
        ext = np.concatenate((self.tail, a2))
        cs = np.concatenate(([0.0], np.cumsum(ext)))
        base = self.n - self.tail.size  # global index of ext[0]
        # windows end at global k = base + j, j >= n_tau - 1; keep those with (k + 1) % every == 0
        k_lo = max(base + self.n_tau - 1, self.n)
        k_hi = self.n + a2.size - 1
        first = k_lo + ((-(k_lo + 1)) % self.every)
        if first <= k_hi:
            ks = np.arange(first, k_hi + 1, self.every)
            j = ks - base
            ms = (cs[j + 1] - cs[j + 1 - self.n_tau]) / self.n_tau
            self.t.append(np.asarray(self.t_first + (ks + 1) * self.dt, dtype=np.float64))
            self.v.append(np.sqrt(np.maximum(ms, 0.0)))
        self.n += a2.size
        self.tail = ext[-(self.n_tau - 1) :].copy() if self.n_tau > 1 else np.zeros(0)

    def result(self) -> tuple[FloatArray, FloatArray]:
        if not self.t:
            return np.zeros(0), np.zeros(0)
        return np.concatenate(self.t), np.concatenate(self.v)


#: The Welch segments of :func:`ride_day`'s spectrum: ``2^14`` samples (16.4 s at 1 kHz) ...
WELCH_SEGMENT = 1 << 14
#: ... or, for a shorter record, the largest power of 2 it holds, down to this many samples.
WELCH_SHORTEST = 1 << 8


def welch_segment(samples: int) -> int:
    """The Welch segment (samples) of a record of ``samples``: :data:`WELCH_SEGMENT`, or the
    largest power of 2 the record holds (one segment, the frequency resolution ``fs / segment``
    the record allows), 0 below :data:`WELCH_SHORTEST` (no spectrum)."""
    if samples < WELCH_SHORTEST:
        return 0
    return min(WELCH_SEGMENT, 1 << (int(samples).bit_length() - 1))


class _Welch:
    """Welch PSD accumulated over chunks (the samples of an unfinished segment carry over)."""

    def __init__(self, fs: float, nperseg: int) -> None:
        self.fs, self.nperseg = fs, nperseg
        self.sum: FloatArray | None = None
        self.f = np.zeros(0)
        self.count = 0
        self.carry = np.zeros(0)

    def update(self, x: FloatArray) -> None:
        if self.nperseg == 0:
            return
        data = np.concatenate((self.carry, x))
        step = self.nperseg // 2
        n_seg = (data.size - self.nperseg) // step + 1 if data.size >= self.nperseg else 0
        if n_seg <= 0:
            self.carry = data
            return
        used = (n_seg - 1) * step + self.nperseg
        from scipy import signal  # type: ignore[import-untyped, unused-ignore]  # imported when used, as in comfort

        f, p = signal.welch(data[:used], fs=self.fs, window="hann", nperseg=self.nperseg, noverlap=step, detrend=False)
        self.f = np.asarray(f, dtype=np.float64)
        contrib = np.asarray(p, dtype=np.float64) * n_seg
        self.sum = contrib if self.sum is None else self.sum + contrib
        self.count += n_seg
        self.carry = data[used - (self.nperseg - step) :].copy()

    def result(self) -> tuple[FloatArray, FloatArray]:
        if self.sum is None:
            return np.zeros(0), np.zeros(0)
        return self.f, self.sum / self.count


def _judge_day(
    model: SuspensionModel,
    decoupling: str,
    span: float,
    measured_from: float,
    rate: float,
    order: int,
    histories: bool,
    inputs: Sequence[Any],
) -> None:
    """The warnings of a day's solve whose verdict depends on the horizon, judged for the whole
    day of ``span`` s on ``rate`` elements per second: the chunks are solved as pieces of the day
    (:func:`~tractor_fem._pieces.pieces`), whose own checks would judge each chunk's horizon, an
    artefact of ``chunk_seconds``. They are: a modal decoupling's departure over the day; whether
    each contact meets the bumps of its road within the day, and after the warm-up (from
    ``measured_from`` s: an event crossed before is in no metric); and with ``histories``, whether the
    elements carry the road's periodic content at the day's highest speed (the metrics' own
    accuracy is the digital weighting's, judged by ``rtol``), and the mesh's
    predicted error of the motion, from the phase error it accumulates over the day
    (:func:`~tractor_fem.diagnostics.phase_drift`, shown as one solve of the day shows it). The
    metrics do not depend on the phase of the motion: for a 1.59 Hz mode with damping ratio 7e-5
    at 820 elements/s, predicted 0.13 over a day of 700 s, a_w and VDV moved by 2.1e-4 and 6.1e-4
    from the same day on elements of degree 2 (``tests/test_ride.py``)."""
    if decoupling != "coupled":
        modal = modal_analysis(model, decoupling=decoupling)
        decoupling_check(modal, True, span)
    for j, g in enumerate(inputs):
        name = "road" if len(inputs) == 1 else f"road at contact {j}"
        if isinstance(g, Road):
            g.check_reach((0.0, span), name, measured_from=measured_from, stacklevel=caller_stacklevel())
        road = g.base if isinstance(g, PeriodicGround) else g  # a periodic road's content is its road's
        if histories and isinstance(road, Road):  # the metrics: the weighting's digital error
            for what, f, error, need in road.content_errors((0.0, span), 1.0 / rate, order):
                warn_at_caller(
                    f"elements_per_second: {name}: the road's {what} reaches {f:.4g} Hz at the contact: {rate:g} elements/s "
                    f"of degree {order} (omega h = {2.0 * math.pi * f / rate:.3g}) carry it with predicted relative error "
                    f"{error:.3g}; about {1.0 / need:.4g} elements/s bring it under {TARGET_ERROR:g}",
                    CoarseMeshWarning,
                )
    if not histories:
        return
    if decoupling == "coupled":
        modes = coupled_mode_labels(model.mass, model.damping, model.stiffness)
    else:
        pairs = zip(modal.modal_damping, modal.omega2, strict=True)
        modes = [(f"mode {i + 1}", float(c), float(k)) for i, (c, k) in enumerate(pairs)]
    for label, chk in phase_drift(modes, span, rate, order):
        need = chk.elements_needed / span
        shown = min(chk.predicted_error, 2.0)  # as an initial value problem's warning shows it
        warn_at_caller(
            f"elements_per_second: {label}: {rate:g} elements/s are too coarse for the histories of the day of {span:g} s "
            f"(warm-up and duration): predicted relative error {shown:.3g} {PHASE_DRIFT}; about {need:.4g} "
            f"elements/s bring it under {TARGET_ERROR:g} (the metrics do not depend on the phase)",
            CoarseMeshWarning,
        )


def _forced_response() -> Callable[..., Any]:
    from . import response

    fn = getattr(response, "forced_response", None)
    if fn is None:  # pragma: no cover - depends on the installed version
        raise RuntimeError("ride_day needs tractor_fem.forced_response (the forced response of the time elements)")
    return fn  # type: ignore[no-any-return]


def _slowest_decay_rate(model: SuspensionModel, decoupling: str) -> float:
    """The smallest decay rate (1/s) of the free motion of ``model`` as solved with
    ``decoupling``: ``min(-Re s)`` over the eigenvalues of the first-order form (the exact modes),
    or over the roots of every modal equation ``s^2 + b_i s + w_i^2`` of a modal decoupling."""
    if decoupling == "coupled":
        poles = _poles(model)
    else:
        ma = modal_analysis(model, decoupling=decoupling)
        poles = np.concatenate(
            [np.roots([1.0, float(b), float(w2)]) for w2, b in zip(ma.omega2, ma.modal_damping, strict=True)]
        ).astype(np.complex128)
    return max(0.0, float(np.min(-poles.real)))


def default_warmup(model: SuspensionModel, *, decoupling: str = "coupled") -> float:
    """The default warm-up (s) of :func:`ride_day`: ``ln(1 / WARMUP_FRACTION) / sigma`` with
    ``sigma`` (1/s) the slowest decay rate of the free motion of ``model`` as solved with
    ``decoupling`` (the exact modes for "coupled"), so that the start transient has decayed to
    ``WARMUP_FRACTION`` = 1 % of its amplitude when the measurement begins; at most
    ``WARMUP_CAP`` = 3600 s. Paper's model: 2751 s (its slowest exact mode decays at 0.0017 1/s);
    with the typical seat: 739 s (0.0062 1/s)."""
    if not isinstance(model, SuspensionModel):
        raise TypeError(f"model: expected a SuspensionModel, got {type(model).__name__}")
    check_rates(model)
    sigma = _slowest_decay_rate(model, one_of("decoupling", decoupling, _TIME_DECOUPLINGS))
    if sigma <= 0.0:
        return WARMUP_CAP
    return min(WARMUP_CAP, math.log(1.0 / WARMUP_FRACTION) / sigma)


def _bandwidth(mean_square: float, psd: FloatArray, f: FloatArray) -> float:
    """The statistical bandwidth ``B_s = (int S df)^2 / int S^2 df`` (Hz) of a one-sided PSD
    ``psd`` at ``f`` with ``int S df = mean_square``; inf for a zero spectrum. Taken relative to
    the spectrum's peak where the squares overflow or underflow (a road of 1e300 or 1e-200
    m^3): ``B_s`` does not depend on the spectrum's scale."""
    with np.errstate(over="ignore", under="ignore"):
        int2 = float(np.trapezoid(psd * psd, f))
    if math.isfinite(int2) and 1e-140 < mean_square < 1e150 and int2 > 1e-280:
        return mean_square**2 / int2
    peak = float(np.max(np.abs(psd)))
    if not (math.isfinite(peak) and peak > 0.0):
        return math.inf
    unit = psd / peak
    int2 = float(np.trapezoid(unit * unit, f))
    return (mean_square / peak) ** 2 / int2 if int2 > 0.0 else math.inf


def ride_time(name: str, value: Any, **sign: bool) -> float:
    """A ride's ``duration`` or ``warmup`` (s): :func:`as_float` with ``sign``, and at most
    :data:`MAX_RIDE_TIME`; ``name`` opens the error (``"duration"``, ``"ride.duration"``)."""
    t = as_float(name, value, **sign)
    if t > MAX_RIDE_TIME:
        why = "; a day's exposure needs at most 24 h of record" if name.endswith("duration") else ""
        raise ValueError(f"{name}: {t:g} s is more than a week ({MAX_RIDE_TIME:g} s) of driving{why}")
    return t


def ride_day(
    model: SuspensionModel,
    road: Any,
    duration: float,
    *,
    coordinate: int = -1,
    floor: int | None = None,
    weighting: Weighting | str = "Wk",
    exposure_time: float | None = None,
    elements_per_second: float = 1000.0,
    chunk_seconds: float = 60.0,
    warmup: float | None = None,
    keep_histories: bool = False,
    order: int = 1,
    decoupling: str = "coupled",
    influence: Any = None,
    offsets: Any = None,
    wheelbase: float | None = None,
    suspension: Any = None,
    limits: ExposureLimits | None = None,
    tau: float = 1.0,
    trace_step: float = 1.0,
    rtol: float = DEFAULT_DIGITAL_RTOL,
    threads: int | None = None,
    _road_estimate: RideEstimate | None = None,
) -> RideDay:
    """Solve the forced response of ``model`` to ``road`` over ``warmup + duration`` s in chunks
    of ``chunk_seconds`` and accumulate the ride metrics of the output ``coordinate``.

    Parameters
    ----------
    road : GroundInput
        A :class:`~tractor_fem.road.Road` or any object with ``displacement(t)`` and
        ``velocity(t)`` (e.g. :class:`PeriodicGround`); it must cover ``[0, warmup + duration]``.
        With several contacts (``influence``) the contact ``c`` sees ``road.at_offset(offsets[c])``.
    duration : float
        Measured horizon (s) after the warm-up; at least the running r.m.s. time ``tau``.
    elements_per_second : float
        Linear time elements per second: the sampling rate (Hz) of the acceleration at the
        nodes. Too coarse for the weighting's digital filter within ``rtol`` -> ValueError.
    chunk_seconds : float
        Length of a chunk (s); each chunk starts from the displacement and (flux-recovered)
        velocity at the end of the previous one, so the chunks reproduce one solve on the same
        mesh to rounding.
    warmup : float, optional
        Seconds solved first and not measured (the start-up transient). Default
        :func:`default_warmup`: until the slowest free motion of the solved system has decayed
        to 1 % (at most 3600 s, rounded up to a whole element); ``transient_fraction`` of the
        result reports what is left of it for any warm-up.
    exposure_time : float, optional
        Daily exposure (s, in (0, 24 h]) for A(8) and the daily VDV; default the measured
        duration (at most 24 h).
    keep_histories : bool
        Keep ``t``, ``x``, ``v``, ``a`` of the whole horizon (memory grows with it).
    decoupling : {"coupled", "rayleigh", "diagonal"}
        "coupled" (default): the exact physical equations, no decoupling error. "rayleigh" (the
        paper's Rayleigh quotient against the identity) and "diagonal" (the diagonal of the
        generalized damping) are modal approximations, for comparison only: for the paper's
        model with the typical seat "rayleigh" makes a_w, A(8) and VDV about 12 times too low.
    order, threads
        As in :func:`~tractor_fem.forced_response`.

    The run starts at rest on the ground under it, ``x(0) = R z(0)``, ``v(0) = 0`` (the static
    equilibrium there): a start moving with the ground, ``v(0) = R z'(0)``, would give the masses
    the profile's local slope times the speed, a start velocity far above that of the stationary
    response.
    """
    c, fl, w = _outputs(model, coordinate, floor, weighting)
    t_meas = ride_time("duration", duration, positive=True)
    tau = as_float("tau", tau, positive=True)
    fs = as_float("elements_per_second", elements_per_second, positive=True)
    check_threads(threads)  # before any warning about a day that would not be run
    dt = 1.0 / fs
    if t_meas < tau:
        raise ValueError(f"duration: the horizon {t_meas:g} s is shorter than the running r.m.s. integration time {tau:g} s")
    t_exp = min(t_meas, MAX_EXPOSURE_TIME) if exposure_time is None else check_exposure_time("exposure_time", exposure_time)
    rtol = as_float("rtol", rtol, positive=True)
    decoupling = one_of("decoupling", decoupling, _TIME_DECOUPLINGS)
    if fs <= 2.0 * w.f2:
        raise ValueError(f"elements_per_second: {fs:g} Hz is at or below twice the upper band limit f2 = {w.f2:g} Hz of {w.name}")
    err = digital_error(w, fs)
    if err > rtol:
        raise ValueError(
            f"elements_per_second: {fs:g} elements/s ({fs / w.f2:.3g} samples per cycle at f2 = {w.f2:g} Hz) makes the digital "
            f"{w.name} deviate by {100 * err:.3g} % from the analog weighting (rtol {100 * rtol:g} %); "
            + digital_rate_advice(w, fs, rtol)
        )
    chunk = as_float("chunk_seconds", chunk_seconds, positive=True)
    sigma = _slowest_decay_rate(model, decoupling)
    if warmup is None:
        t_warm = math.ceil(default_warmup(model, decoupling=decoupling) * fs - 1e-9) / fs
    else:
        t_warm = ride_time("warmup", warmup, nonnegative=True)
    transient = math.exp(-sigma * t_warm)
    if not isinstance(keep_histories, (bool, np.bool_)):
        raise TypeError(f"keep_histories: expected a bool, got {type(keep_histories).__name__}")
    step = as_float("trace_step", trace_step, positive=True)
    as_ground_input("road", road)
    r, off = _influence(model, influence, offsets, wheelbase)
    pairs = _pairs(suspension, model)
    if isinstance(r, str):
        ground: Any = road
        rmat = np.ones((model.n_dof, 1))
    else:
        rmat = r
        ground = (r, contact_inputs(road, off))
    inputs = [road] if isinstance(r, str) else ground[1]
    n_warm = round(t_warm * fs)
    n_meas = round(t_meas * fs)
    if abs(n_warm - t_warm * fs) > 1e-6 * max(1.0, t_warm * fs) or abs(n_meas - t_meas * fs) > 1e-6 * t_meas * fs:
        raise ValueError("elements_per_second: warmup and duration must each be a whole number of elements")
    n_total = n_warm + n_meas
    if keep_histories:  # the chunks and their joined arrays at once, at the end
        check_memory(f"keep_histories: t, x, v, a of {n_total + 1} nodes", 2 * (n_total + 1) * (1 + 3 * model.n_dof))
    n_chunk = max(1, round(chunk * fs))
    degree = as_count("order", order)
    if degree not in (1, 2, 3):  # as forced_response says it, before anything is judged on it
        raise ValueError(f"order: must be 1, 2 or 3, got {degree}")
    unstable = unstable_rate(model, fs, degree, n_total)
    if unstable is not None:
        raise ValueError(f"elements_per_second: {unstable}")
    for g in inputs:
        if isinstance(g, Road):
            try:
                g.check_covers((0.0, n_total * dt))
            except ValueError as exc:
                reach = str(exc).removeprefix("t: ")
                if warmup is None:
                    raise ValueError(
                        f"warmup: the default warm-up of {t_warm:.6g} s and the duration run past the road ({reach}); "
                        "drive a PeriodicGround, a longer road, or give warmup="
                    ) from None
                raise ValueError(
                    f"road: the warm-up of {t_warm:g} s and the duration of {t_meas:g} s are not all on it ({reach})"
                ) from None
    if warmup is None and transient > WARMUP_FRACTION:
        warnings.warn(
            f"warmup: the slowest free motion decays at {sigma:.3g} 1/s; after the longest default warm-up of "
            f"{t_warm:g} s {100 * transient:.3g} % of the start transient is left in the measurement",
            TractorFemWarning,
            stacklevel=2,
        )
    if _road_estimate is None:
        # (_road_estimate, private: the estimate of the road that the caller formed and whose
        # warnings it gave, the report's; the check would form the same one again, 90 ms)
        _check_periodic_road(model, road, c, fl, w, influence, offsets, wheelbase, suspension, decoupling, tau)
    _judge_day(model, decoupling, n_total * dt, n_warm * dt, fs, degree, bool(keep_histories), inputs)
    forced = _forced_response()
    tt0 = np.zeros(1)
    x0 = rmat @ np.array([float(g.displacement(tt0)[0]) for g in inputs])
    v0 = np.zeros(model.n_dof)
    filt = WeightingFilter(w.digital(fs, rtol=1.0))
    filt_floor = WeightingFilter(w.digital(fs, rtol=1.0)) if fl is not None else None
    acc = MetricAccumulator(dt, weighting=None, tau=tau)
    acc_floor = MetricAccumulator(dt, weighting=None, tau=tau) if fl is not None else None
    n_tau = max(1, round(tau / dt))
    trace = _Trace(n_tau, max(1, round(step * fs)), dt, t_warm)
    welch = _Welch(fs, welch_segment(n_meas))
    travel = np.zeros(len(pairs))
    kept: dict[str, list[FloatArray]] = {"t": [], "x": [], "v": [], "a": []}
    started = time.perf_counter()
    e0 = 0
    n_chunks = 0
    while e0 < n_total:
        e1 = min(n_total, e0 + n_chunk)
        t0, t1 = e0 * dt, e1 * dt
        with pieces():  # the verdicts on the horizon are the day's (_judge_day), not the chunk's
            resp = forced(
                model,
                (t0, t1),
                e1 - e0,
                initial=(x0, v0),
                ground=ground,
                decoupling=decoupling,
                order=order,
                derivatives="flux",
                threads=threads,
            )
        n_chunks += 1
        # the first node of a chunk repeats the last of the previous one
        first = 0 if e0 == 0 else 1
        a_out = np.ascontiguousarray(resp.a[first:, c])
        aw = filt.process(a_out)
        # node index of a_out[k] is e0 + first + k; measured samples are nodes n_warm + 1 .. n_total
        # (n_meas samples ending at t = warmup + duration; the node at t = warmup starts the window)
        m_from = max(0, n_warm + 1 - (e0 + first))
        if m_from < aw.size:
            acc.update(aw[m_from:])
            trace.update(aw[m_from:])
            welch.update(aw[m_from:])
            if filt_floor is not None and acc_floor is not None:
                awf = filt_floor.process(np.ascontiguousarray(resp.a[first:, fl]))
                acc_floor.update(awf[m_from:])
            for k, (i, j) in enumerate(pairs):
                d = resp.x[first + m_from :, i] - resp.x[first + m_from :, j]
                travel[k] = max(travel[k], float(np.max(np.abs(d))))
        elif filt_floor is not None:
            filt_floor.process(np.ascontiguousarray(resp.a[first:, fl]))
        if keep_histories:
            kept["t"].append(np.asarray(resp.t[first:], dtype=np.float64))
            kept["x"].append(np.asarray(resp.x[first:], dtype=np.float64))
            kept["v"].append(np.asarray(resp.v[first:], dtype=np.float64))
            kept["a"].append(np.asarray(resp.a[first:], dtype=np.float64))
        x0 = np.array(resp.x[-1], dtype=np.float64)
        v0 = np.array(resp.v[-1], dtype=np.float64)
        del resp
        e0 = e1
    elapsed = time.perf_counter() - started
    # weighted here (the filters above): the metrics say by which weighting, as daily_exposure
    # reads it (None, "already weighted", gave a Wd day's A(8) without its factor 1.4)
    metrics = dataclasses.replace(acc.result(), weighting=w.name)
    floor_metrics = dataclasses.replace(acc_floor.result(), weighting=w.name) if acc_floor is not None else None
    seat = 100.0 * metrics.a_w / floor_metrics.a_w if floor_metrics is not None and floor_metrics.a_w > 0 else None
    exposure = daily_exposure(metrics, t_exp, limits=limits, weighting=w.name)
    rt, rv = trace.result()
    sf, sp = welch.result()
    hist: dict[str, FloatArray | None] = {k: (np.concatenate(v) if keep_histories else None) for k, v in kept.items()}
    return RideDay(
        metrics=metrics,
        exposure=exposure,
        floor_metrics=floor_metrics,
        seat=seat,
        travel_pairs=pairs,
        travel_peak=tuple(float(x) for x in travel),
        running_rms_t=rt,
        running_rms=rv,
        spectrum_f=sf,
        spectrum=sp,
        coordinate=c,
        floor=fl,
        duration=t_meas,
        warmup=t_warm,
        transient_fraction=transient,
        decoupling=decoupling,
        dt=dt,
        n_elements=n_total,
        n_chunks=n_chunks,
        elapsed=elapsed,
        t=hist["t"],
        x=hist["x"],
        v=hist["v"],
        a=hist["a"],
    )


# --------------------------------------------------------------------------------------------
# Sweeps

#: Parameters of :meth:`SuspensionModel.two_dof` (the paper's model), sweepable by name.
_TWO_DOF = ("m1", "m2", "k1", "k2", "b1", "b2")
_PAPER = {"m1": 425.0, "m2": 225.0, "k1": 7500.0, "k2": 5350.0, "b1": 20.0, "b2": 1.0}
#: Seat parameters sweepable by name: the arguments of :meth:`SeatParameters.typical`.
_SEAT_KEYS = {
    "seat_frequency": "natural_frequency",
    "seat_damping": "damping_ratio",
    "seat_mass": "seat_mass",
    "seat_body_mass": "body_mass",
}
_METRICS = ("a_w", "vdv", "a8", "mtvv", "seat", "travel_peak", "time_to_action_h", "verdict")


@dataclass(frozen=True, eq=False)
class RideSweep:
    """The ride metrics of every case of a sweep.

    ``table`` a :class:`pandas.DataFrame`, one row per case: the swept parameters, ``road_class``,
    ``speed`` (m/s), then ``a_w`` (m/s^2), ``vdv`` (m/s^1.75, for the exposure time), ``a8``
    (m/s^2), ``mtvv`` (m/s^2), ``seat`` (SEAT %, NaN without a seat), ``travel_peak`` (m, the
    largest expected travel of the suspension links), ``time_to_action_h`` (h of exposure to
    reach the A(8) action value), ``verdict`` and ``warning`` (the warnings the case raised,
    ``""`` for none; :func:`ride_sweep` gives one :class:`~tractor_fem.SweepWarning` for
    them all). ``method`` "frequency" or "time"; ``runner`` names the executor used;
    ``elapsed`` (s).
    """

    table: Any
    parameters: tuple[str, ...]
    method: str
    runner: str
    elapsed: float

    def best(self, metric: str = "a8") -> dict[str, Any]:
        """The row (as a dict) with the lowest ``metric``."""
        if metric not in self.table.columns:
            raise ValueError(f"metric: no column {metric!r}; columns are {', '.join(map(str, self.table.columns))}")
        import pandas as pd  # type: ignore[import-untyped, unused-ignore]

        if not pd.api.types.is_numeric_dtype(self.table[metric]):
            raise ValueError(f"metric: column {metric!r} is not numeric (it has no lowest value)")
        column = self.table[metric].astype(float)
        if not column.notna().any():
            raise ValueError(f"metric: column {metric!r} has no value in any case (NaN in every row)")
        row = self.table.loc[column.idxmin()]
        return {str(k): v for k, v in row.items()}


def _case_model(base: Any, params: Mapping[str, float]) -> SuspensionModel:
    model_params = {k: v for k, v in params.items() if k not in _SEAT_KEYS}
    if callable(base) and not isinstance(base, SuspensionModel):
        m = base(**model_params)
        if not isinstance(m, SuspensionModel):
            raise TypeError(f"model: the callable returned {type(m).__name__}, not a SuspensionModel")
        return m
    if isinstance(base, SuspensionModel):
        if model_params:
            raise ValueError(
                f"grid: {', '.join(model_params)}: a fixed model takes no model parameters (pass model=None or a callable)"
            )
        return base
    values = dict(_PAPER)  # a dict model's parameters over the paper's (checked by ride_sweep)
    values.update(base or {})
    values.update(model_params)
    return SuspensionModel.two_dof(**values)


def _check_model_argument(model: Any) -> None:
    """:func:`ride_sweep`'s ``model``: None, a :class:`SuspensionModel`, a callable, or a dict of
    :meth:`SuspensionModel.two_dof` parameters (the others the paper's), refused by name before
    any case."""
    if model is None or isinstance(model, SuspensionModel) or callable(model):
        return
    if not isinstance(model, Mapping):
        raise TypeError(
            f"model: expected None, a SuspensionModel, a callable or a dict of {', '.join(_TWO_DOF)}, got {type(model).__name__}"
        )
    for key, value in model.items():
        if key not in _TWO_DOF:
            raise ValueError(f"model: unknown parameter {key!r} (a dict model takes {', '.join(_TWO_DOF)})")
        as_float(f"model: {key}", value)


def unstable_rate(model: SuspensionModel, elements_per_second: float, order: int, n_elements: int) -> str | None:
    """Why ``n_elements`` time elements of degree ``order`` at ``elements_per_second`` cannot
    march ``model`` stably (:class:`~tractor_fem.UnstableMeshError`), or None: the check of
    :func:`ride_day` and of ride configs, before anything is solved. The coupled equations'
    modes are checked; a modal decoupling keeps their undamped frequencies, which set the limit."""
    fs = elements_per_second
    chk = unstable_mode(model.mass, model.damping, model.stiffness, 1.0 / fs, order, n_elements)
    if chk is None:
        return None
    return (
        f"{fs:g} elements/s are too few to march the model stably: its mode at {chk.omega_h * fs / (2.0 * math.pi):.4g} Hz "
        f"(undamped) has omega h = {chk.omega_h:.3g}, and elements of degree {chk.order} carry a solution that grows by "
        f"{chk.growth_per_element:.3g} per element where the motion decays; use about {math.ceil(chk.omega_h * fs)} or more "
        "(omega h <= 1)"
    )


_TYPICAL_SEAT = ("body_mass", "seated_fraction", "seat_mass", "natural_frequency", "damping_ratio")


def _sweep_seat(seat: Any, keys: Sequence[str], coordinate: Any, seat_on: Any) -> Any:
    """The seat of every case of :func:`ride_sweep` (None, a :class:`SeatParameters` or a dict
    of :meth:`SeatParameters.typical` arguments), checked against the grid's seat ``keys``."""
    if seat is False and keys:
        raise ValueError(f"seat: False, but the grid varies the seat ({', '.join(keys)})")
    # True: the typical seat, as the dict of its arguments (so the grid may vary its mass too)
    value: Any = {} if seat is True else (None if seat is False else seat)
    if value is None and keys:
        value = {}
    if isinstance(value, Mapping):
        for k in value:
            if k not in _TYPICAL_SEAT:
                raise ValueError(f"seat: unknown key {k!r} (SeatParameters.typical takes {', '.join(_TYPICAL_SEAT)})")
        SeatParameters.typical(**value)  # its values checked once, before any case
    elif isinstance(value, SeatParameters):
        fixed = [k for k in keys if _SEAT_KEYS[k] not in ("natural_frequency", "damping_ratio")]
        if fixed:
            raise ValueError(
                f"seat: a SeatParameters fixes the seat's mass, so the grid cannot vary {', '.join(fixed)}; give seat as a "
                "dict of SeatParameters.typical arguments instead"
            )
    elif value is not None:
        raise TypeError(f"seat: expected True, False, None, a SeatParameters or a dict, got {type(seat).__name__}")
    if value is not None and coordinate is not None:
        raise ValueError(
            "coordinate: the output of a seated case is the seat (seat_on names the floor); give one of seat or coordinate"
        )
    if value is None and seat_on is not None:
        raise ValueError("seat_on: given without a seat (pass seat=True, a SeatParameters or a dict of its arguments)")
    return value


def _ride_case(spec: dict[str, Any]) -> dict[str, Any]:
    """One case of :func:`ride_sweep` (module level, so that it pickles for process pools and Dask)."""
    params: dict[str, float] = spec["params"]
    model = _case_model(spec["model"], params)
    n0 = model.n_dof
    pairs = model.links
    seat_kw = {_SEAT_KEYS[k]: v for k, v in params.items() if k in _SEAT_KEYS}
    seat = spec["seat"]
    if seat_kw and isinstance(seat, SeatParameters):
        # the seat given, at the grid's frequency and damping ratio (ride_sweep refuses mass keys)
        m = seat.mass
        k = m * (2.0 * math.pi * seat_kw.get("natural_frequency", seat.natural_frequency)) ** 2
        seat = SeatParameters(m, k, 2.0 * seat_kw.get("damping_ratio", seat.damping_ratio) * math.sqrt(k * m))
    elif seat_kw:
        base_seat = {} if not isinstance(seat, Mapping) else dict(seat)
        base_seat.update(seat_kw)
        seat = SeatParameters.typical(**base_seat)
    elif isinstance(seat, Mapping):
        seat = SeatParameters.typical(**seat)
    floor = None
    coordinate = spec["coordinate"]
    if seat is not None:
        on = n0 - 1 if spec["seat_on"] is None else int(spec["seat_on"])
        if not 0 <= on < n0:  # named here: add_seat would call it "coordinate"
            raise ValueError(f"seat_on: must be in [0, {n0 - 1}] (a coordinate of the model), got {on}")
        model = add_seat(model, on, seat if isinstance(seat, SeatParameters) else None)
        coordinate, floor = model.n_dof - 1, on
    elif coordinate is None:
        coordinate = n0 - 1
    row: dict[str, Any] = dict(params)
    row["road_class"] = spec["road_class"]
    row["speed"] = spec["speed"]
    t_exp = spec["exposure_time"]
    if spec["method"] == "frequency":
        e = ride_estimate(
            model,
            spec["road_class"],
            spec["speed"],
            coordinate=coordinate,
            floor=floor,
            weighting=spec["weighting"],
            exposure_time=t_exp,
            suspension=pairs,
            decoupling=spec["decoupling"],
            limits=spec["limits"],
        )
        row.update(
            a_w=e.a_w,
            vdv=e.exposure.vdv_day,
            a8=e.a8,
            mtvv=e.mtvv,
            seat=math.nan if e.seat is None else e.seat,
            travel_peak=max(e.travel_peak) if e.travel_peak else math.nan,
            time_to_action_h=e.exposure.time_to_a8_action / 3600.0,
            verdict=e.exposure.verdict,
        )
        return row
    duration = spec["duration"]
    v = float(spec["speed"])
    warmup = spec["warmup"]
    if warmup is None:
        fs = float(spec["elements_per_second"])
        warmup = math.ceil(default_warmup(model, decoupling=spec["decoupling_time"]) * fs - 1e-9) / fs
    length = spec["road_length"]
    if length is None:
        length = default_road_length(model, v, decoupling=spec["decoupling_time"])
    road = Road.iso8608(spec["road_class"], speed=v, length=length, seed=spec["seed"])
    day = ride_day(
        model,
        PeriodicGround.of(road),
        duration,
        coordinate=coordinate,
        floor=floor,
        weighting=spec["weighting"],
        exposure_time=t_exp,
        elements_per_second=spec["elements_per_second"],
        warmup=warmup,
        suspension=pairs,
        decoupling=spec["decoupling_time"],
        limits=spec["limits"],
    )
    row.update(
        a_w=day.metrics.a_w,
        vdv=day.exposure.vdv_day,
        a8=day.exposure.a8,
        mtvv=day.metrics.mtvv,
        seat=math.nan if day.seat is None else day.seat,
        travel_peak=max(day.travel_peak) if day.travel_peak else math.nan,
        time_to_action_h=day.exposure.time_to_a8_action / 3600.0,
        verdict=day.exposure.verdict,
    )
    return row


def _ride_cases(specs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows of ``specs``, each with the warnings its case raised in its ``warning`` column
    (captured here, in whatever process runs the cases, and given once by :func:`ride_sweep`)."""
    rows = []
    for spec in specs:
        with capture_warnings() as notes:
            row = _ride_case(spec)
        row["warning"] = "; ".join(dict.fromkeys(notes))
        rows.append(row)
    return rows


def _as_list(name: str, value: Any) -> list[Any]:
    if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
        return [value]
    out = list(value)
    if not out:
        raise ValueError(f"{name}: expected at least one value")
    return out


def ride_sweep(
    grid: Mapping[str, Sequence[float]],
    *,
    model: Any = None,
    road_class: str | Sequence[str] = "D",
    speeds: float | Sequence[float] = (2.0,),
    seat: SeatParameters | Mapping[str, float] | bool | None = None,
    seat_on: int | None = None,
    coordinate: int | None = None,
    weighting: str = "Wk",
    exposure_time: float = _8H,
    method: str = "frequency",
    decoupling: str | None = None,
    limits: ExposureLimits | None = None,
    duration: float = 600.0,
    warmup: float | None = None,
    elements_per_second: float = 1000.0,
    road_length: float | None = None,
    seed: int = 0,
    executor: Any = None,
    cases_per_task: int | None = None,
) -> RideSweep:
    """Ride metrics over the Cartesian product of ``grid`` (parameter name -> values), the road
    classes and the speeds (m/s).

    ``grid`` names parameters of the paper's two-mass model (``m1, m2, k1, k2, b1, b2``; the
    others keep those of a dict ``model``, and the paper's values where it gives none), of the seat (``seat_frequency``
    Hz, ``seat_damping``, ``seat_mass`` kg, ``seat_body_mass`` kg: :meth:`SeatParameters.typical`)
    or, when ``model`` is a callable ``model(**params) -> SuspensionModel``, its keyword
    arguments. ``seat`` (True, :class:`SeatParameters` or a dict of ``typical`` arguments) puts a
    seat on coordinate ``seat_on`` (default the last one of the model) and measures on it; else
    the output is ``coordinate`` (default the last one).

    ``method="frequency"`` (default) is the screening estimate :func:`ride_estimate`;
    ``"time"`` runs :func:`ride_day` for ``duration`` s after ``warmup`` s (default
    :func:`default_warmup` of each case) on a generated road (``seed``, a periodic profile of
    ``road_length`` m; by default :func:`default_road_length` of each case, long enough that the
    road rides as its class: a shorter one biases each case by its own resonances, see
    :class:`~tractor_fem.errors.ShortRoadWarning`). Both are exact by default (``decoupling`` None, which is
    "coupled"); "rayleigh" or "diagonal" ask for a modal approximation, for comparison only
    (the paper's "rayleigh" is far off: see :func:`ride_day`). ``executor``: None (in this
    process), a :class:`concurrent.futures.Executor` or a ``dask.distributed.Client``; tasks of
    ``cases_per_task`` cases each. The warnings of a case, in whatever process it ran (a road too
    short for its resonances, a modal decoupling's departure), go in its ``warning`` column, and
    one :class:`~tractor_fem.SweepWarning` names the first.
    """
    import pandas as pd  # type: ignore[import-untyped, unused-ignore]

    if not isinstance(grid, Mapping):
        raise TypeError(f"grid: expected a mapping of parameter name -> values, got {type(grid).__name__}")
    if method not in ("frequency", "time"):
        raise ValueError(f"method: expected 'frequency' or 'time', got {method!r}")
    for k in grid:
        if not isinstance(k, str):
            raise TypeError(f"grid: expected parameter names (str) as keys, got {type(k).__name__} {k!r}")
    names = tuple(grid)
    values: list[list[float]] = []
    for k in names:
        vals = _as_list(f"grid: {k}", grid[k])
        values.append([as_float(f"grid: {k}", x) for x in vals])
        if (not callable(model) or isinstance(model, SuspensionModel)) and k not in _TWO_DOF and k not in _SEAT_KEYS:
            allowed = ", ".join(_TWO_DOF + tuple(_SEAT_KEYS))
            raise ValueError(f"grid: {k}: unknown parameter (allowed: {allowed}; or pass a callable model)")
    classes = [str(c) for c in _as_list("road_class", road_class)]
    for c in classes:
        g0_of("road_class", c)
    v_list = [as_float("speeds", v, positive=True) for v in _as_list("speeds", speeds)]
    t_exp = check_exposure_time("exposure_time", exposure_time)
    if decoupling is not None:
        one_of("decoupling", decoupling, _TIME_DECOUPLINGS)
    if warmup is not None:
        as_float("warmup", warmup, nonnegative=True)
    if road_length is not None:
        road_length = as_float("road_length", road_length, positive=True)
        if road_length < 1.0 / ISO8608_BAND[0]:
            raise ValueError(
                f"road_length: must be at least the longest ISO 8608 wavelength 1/{ISO8608_BAND[0]:g} = "
                f"{1.0 / ISO8608_BAND[0]:.4g} m, got {road_length:g}"
            )
    directive_factor(_weighting_of(weighting).name)
    seat_value = _sweep_seat(seat, [k for k in names if k in _SEAT_KEYS], coordinate, seat_on)
    _check_model_argument(model)
    if cases_per_task is not None:
        cases_per_task = as_count("cases_per_task", cases_per_task)
    n_cases = math.prod(len(v) for v in values) * len(classes) * len(v_list)
    # each case is a spec and a row of a few kB (dicts of about 20 entries) before the table
    check_memory(f"ride sweep of {n_cases} cases (about 4 kB a case)", n_cases * 512)
    specs: list[dict[str, Any]] = []
    for combo in itertools.product(*values):
        params = dict(zip(names, combo, strict=True))
        for c in classes:
            for v in v_list:
                specs.append(
                    {
                        "params": params,
                        "model": model,
                        "road_class": c,
                        "speed": v,
                        "seat": seat_value,
                        "seat_on": seat_on,
                        "coordinate": coordinate,
                        "weighting": weighting,
                        "exposure_time": t_exp,
                        "method": method,
                        "decoupling": decoupling,
                        "decoupling_time": "coupled" if decoupling is None else decoupling,
                        "limits": limits,
                        "duration": duration,
                        "warmup": warmup,
                        "elements_per_second": elements_per_second,
                        "road_length": road_length,
                        "seed": seed,
                    }
                )
    started = time.perf_counter()
    if executor is None:
        rows = _ride_cases(specs)
        runner = "local"
    else:
        if not callable(getattr(executor, "submit", None)):
            raise TypeError(
                f"executor: expected a concurrent.futures.Executor or a dask.distributed.Client, got {type(executor).__name__}"
            )
        per = cases_per_task or max(1, math.ceil(len(specs) / 16))
        futures = [executor.submit(_ride_cases, specs[i : i + per]) for i in range(0, len(specs), per)]
        rows = [row for fut in futures for row in fut.result()]
        runner = f"{type(executor).__module__.split('.')[0]}:{type(executor).__name__}"
    elapsed = time.perf_counter() - started
    table = pd.DataFrame(rows, columns=[*names, "road_class", "speed", *_METRICS, "warning"])
    warned = [i for i, row in enumerate(rows) if row["warning"]]
    if warned:
        warnings.warn(summary(len(warned), len(rows), warned[0], rows[warned[0]]["warning"]), SweepWarning, stacklevel=2)
    return RideSweep(table=table, parameters=names, method=method, runner=runner, elapsed=elapsed)
