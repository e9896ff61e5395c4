"""Ground input under the contacts (tyres): road and terrain profiles driven at a forward speed.

A profile is a height ``h(s)`` (m) along the track distance ``s`` (m). A :class:`Road` drives it
at a forward speed and gives the ground input of one contact as a function of time::

    z(t) = h(p(t)),   z'(t) = h'(p(t)) v(t),   p(t) = start - offset + d(t)

with ``d(t) = V t`` for a constant speed ``V`` (m/s) or ``d(t) = int_{t_0}^{t} v`` for a speed
history (piecewise-linear ``v``, so ``d`` is piecewise quadratic and integrated exactly). ``z'``
is the exact derivative, never a finite difference: a sampled (piecewise-linear) profile gives
the piecewise-constant slope times the speed (at a sample the slope of the segment ahead).

Every input object offers the protocol :class:`GroundInput` that the forced response uses:
``displacement(t)`` and ``velocity(t)``. A :class:`Road` also has ``distance`` (the profile's
extent, m), ``time_covered`` and ``duration_covered`` (s), and checks a time mesh against its
events (:meth:`Road.check_mesh`) and its samples (:meth:`Road.check_spacing`).

Profiles: ISO 8608 random roads (:meth:`Road.iso8608`), measured profiles
(:meth:`Road.from_file`, :meth:`Road.from_arrays`), deterministic events (:meth:`Road.bump`,
:meth:`Road.step`, :meth:`Road.ramp`, :meth:`Road.pothole`, :meth:`Road.harmonic`), sums of these
(``road_a + road_b``) and further contacts behind the first (:meth:`Road.at_offset`,
:func:`delayed`).
"""

from __future__ import annotations

import math
import os
import sys
import warnings
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from ._pieces import in_pieces
from ._validation import as_float, as_real_array, as_vector, check_memory
from .diagnostics import TARGET_ERROR, WARN_ERROR, input_error, input_omega_h
from .errors import CoarseMeshWarning, ExcitationWarning, TractorFemWarning, warn_at_caller

__all__ = [
    "G0_ROUGHEST",
    "ISO8608_BAND",
    "ISO8608_CLASSES",
    "N0",
    "CoarseProfileWarning",
    "ConstantSpeed",
    "GroundInput",
    "HalfSine",
    "Harmonic",
    "Profile",
    "Ramp",
    "RandomProfile",
    "Road",
    "RoadSample",
    "SampledProfile",
    "SpeedHistory",
    "Step",
    "SumProfile",
    "Trapezoid",
    "as_ground_input",
    "contact_inputs",
    "delayed",
    "generate_iso8608",
    "iso8608_class",
    "iso8608_psd",
    "iso8608_variance",
    "profile_psd",
]

FloatArray = NDArray[np.float64]

#: Reference spatial frequency of ISO 8608 (cycles/m).
N0 = 0.1

#: The spatial-frequency range of ISO 8608 (cycles/m): wavelengths 0.35 m to 90.9 m. The default
#: band of generated profiles and of the frequency-domain estimate.
ISO8608_BAND = (0.011, 2.83)

#: ISO 8608 classes: (lower limit, geometric mean, upper limit) of ``G_d(n0)`` in m^3; the
#: geometric mean of class k (A = 1) is ``16e-6 * 4^(k-1)``, the limits a factor 2 either side
#: (class A has no lower, class H no upper limit).
ISO8608_CLASSES: dict[str, tuple[float, float, float]] = {
    letter: (
        0.0 if k == 0 else 8e-6 * 4.0**k,
        16e-6 * 4.0**k,
        math.inf if letter == "H" else 32e-6 * 4.0**k,
    )
    for k, letter in enumerate("ABCDEFGH")
}

#: Default sample spacing of a generated profile, as a fraction of the shortest wavelength
#: ``1 / n_max`` of its band: 16 samples per shortest wavelength, where linear interpolation
#: between samples is off by at most ``(pi / 16)^2 / 2 = 1.9 %`` of that harmonic's amplitude.
_SAMPLES_PER_WAVELENGTH = 16


class CoarseProfileWarning(TractorFemWarning):
    """The samples of a measured profile are further apart than the time mesh resolves."""


@runtime_checkable
class GroundInput(Protocol):
    """What the forced response and the ride day need of a ground input: the vertical
    displacement (m) and exact velocity (m/s) of the ground under one contact at the times
    ``t`` (s), each an array of ``len(t)`` float64 values. :class:`Road` also tells where its
    profile is (``distance``, ``time_covered``, ``duration_covered``).

    A ground input may also give ``kinks(t1, t2)``: the times (s) inside ``(t1, t2)`` where its
    displacement or velocity jumps or bends sharply (a bump's edges, as :meth:`Road.kinks`
    gives them). The forced response then integrates the input exactly over each element that
    holds one (:func:`~tractor_fem.galerkin.kink_free_gauss_values`), which keeps the order of
    convergence of the elements; without it the Gauss rule across the jump costs O(h) there."""

    def displacement(self, t: FloatArray) -> FloatArray:
        """Ground displacement ``z(t)`` (m)."""
        ...

    def velocity(self, t: FloatArray) -> FloatArray:
        """Ground velocity ``z'(t)`` (m/s), exact."""
        ...


def as_ground_input(name: str, value: Any) -> GroundInput:
    """``value`` if its ``displacement`` and ``velocity`` can be called; TypeError naming ``name``
    otherwise."""
    if not (callable(getattr(value, "displacement", None)) and callable(getattr(value, "velocity", None))):
        raise TypeError(f"{name}: expected a ground input with displacement(t) and velocity(t), got {type(value).__name__}")
    ground: GroundInput = value
    return ground


# --------------------------------------------------------------------------------------------
# ISO 8608


def iso8608_class(road_class: str) -> tuple[float, float, float]:
    """``(lower, geometric mean, upper)`` of ``G_d(n0)`` (m^3) for an ISO 8608 class ``"A"``-``"H"``."""
    if not isinstance(road_class, str) or road_class.upper() not in ISO8608_CLASSES:
        raise ValueError(f"road_class: expected one of the ISO 8608 classes A-H, got {road_class!r}")
    return ISO8608_CLASSES[road_class.upper()]


def g0_of(name: str, road: str | float) -> tuple[float, str | None]:
    """``(G_d(n0) in m^3, class letter or None)`` of a class letter or a number."""
    if isinstance(road, str):
        letter = road.upper()
        if letter not in ISO8608_CLASSES:
            raise ValueError(f"{name}: expected one of the ISO 8608 classes A-H or G_d(n0) in m^3, got {road!r}")
        return ISO8608_CLASSES[letter][1], letter
    return rough_g0(name, as_float(name, road, positive=True)), None


#: ``G_d(n0)`` (m^3) four times class H's geometric mean, where a class I would sit: rougher
#: than any ISO 8608 road (heights of metres), as when a class is given by its number.
G0_ROUGHEST = 4.0 * ISO8608_CLASSES["H"][1]


def rough_g0(name: str, g0: float) -> float:
    """``g0``, with an :class:`~tractor_fem.errors.ExcitationWarning` above :data:`G0_ROUGHEST`."""
    if g0 >= G0_ROUGHEST:
        warn_at_caller(f"{name}: {rough_g0_text(g0)}", ExcitationWarning)
    return g0


def rough_g0_text(g0: float) -> str:
    """What :func:`rough_g0` says of ``g0`` (a config reader prefixes its file and key)."""
    h = ISO8608_CLASSES["H"][1]
    return (
        f"G_d(n0) = {g0:g} m^3 is {g0 / h:.3g} times class H's {h:g} m^3, {ROUGHER_THAN_ANY}; a class is given by its "
        "letter ('A'-'H'), G_d(n0) in m^3 (class D: 1.024e-3)"
    )


#: The words of :func:`rough_g0_text` that a caller which has said it already filters on.
ROUGHER_THAN_ANY = "rougher than any ISO 8608 road"


def iso8608_psd(n: Any, road: str | float = "D", waviness: float = 2.0) -> FloatArray:
    """Displacement PSD ``G_d(n) = G_d(n0) (n / n0)^(-w)`` (m^3, one-sided) at spatial frequencies
    ``n`` (cycles/m, > 0); ``road`` is a class letter (its geometric mean) or ``G_d(n0)`` (m^3)."""
    g0, _ = g0_of("road", road)
    w = as_float("waviness", waviness, positive=True)
    arr = as_vector("n", np.atleast_1d(np.asarray(n, dtype=np.float64)))
    if np.any(arr <= 0.0):
        raise ValueError("n: spatial frequencies must be > 0 cycles/m")
    out: FloatArray = g0 * (arr / N0) ** (-w)
    return out


def _psd_integral(g0: float, w: float, a: FloatArray, b: FloatArray) -> FloatArray:
    """``int_a^b G_d(n) dn`` in closed form (m^2), elementwise, ``0 < a <= b``."""
    if w == 1.0:
        out: FloatArray = g0 * N0 * np.log(b / a)
        return out
    res: FloatArray = g0 * N0**w * (b ** (1.0 - w) - a ** (1.0 - w)) / (1.0 - w)
    return res


def iso8608_variance(road: str | float = "D", waviness: float = 2.0, band: tuple[float, float] = ISO8608_BAND) -> float:
    """Height variance ``int_{n_min}^{n_max} G_d(n) dn`` (m^2) of a profile limited to ``band``."""
    g0, _ = g0_of("road", road)
    w = as_float("waviness", waviness, positive=True)
    lo, hi = as_band("band", band)
    return float(_psd_integral(g0, w, np.array([lo]), np.array([hi]))[0])


def as_band(name: str, band: Any) -> tuple[float, float]:
    try:
        lo, hi = band
    except (TypeError, ValueError):
        raise TypeError(f"{name}: expected a pair (n_min, n_max) in cycles/m, got {band!r}") from None
    lo = as_float(f"{name}[0]", lo, positive=True)
    hi = as_float(f"{name}[1]", hi, positive=True)
    if not hi > lo:
        raise ValueError(f"{name}: must satisfy n_min < n_max, got ({lo}, {hi})")
    return lo, hi


# --------------------------------------------------------------------------------------------
# Profiles h(s)


def _readonly(a: Any) -> FloatArray:
    arr = np.array(a, dtype=np.float64, order="C", copy=True)
    arr.setflags(write=False)
    return arr


class Profile(ABC):
    """A height profile ``h(s)`` (m) along the track distance ``s`` (m)."""

    @property
    @abstractmethod
    def extent(self) -> tuple[float, float]:
        """``(s_start, s_end)`` (m) where the profile is defined."""

    @abstractmethod
    def height(self, s: FloatArray) -> FloatArray:
        """``h(s)`` (m)."""

    @abstractmethod
    def slope(self, s: FloatArray) -> FloatArray:
        """``dh/ds`` (m/m), exact (right derivative at a kink)."""

    @property
    def spacing(self) -> float | None:
        """Largest distance (m) between the samples of a measured profile; None otherwise."""
        return None

    @property
    def content(self) -> tuple[tuple[str, float], ...]:
        """The periodic content the time mesh must carry, ``(what, n)`` per harmonic part: ``n``
        (cycles/m) its spatial frequency. Empty for the others: events are judged by the time
        their crossing takes, measured profiles by their sample spacing (:meth:`Road.check_mesh`,
        :meth:`Road.check_spacing`). An ISO 8608 random profile is not judged by the top of its
        band: the response carries little of it. Class D, the paper's model at 30 m/s on 200
        elements/s of degree 1 (84.9 Hz at the contact, omega h = 2.67): x, v and a within 7.6e-4
        of degree-3 elements at 4000/s, where a harmonic at that frequency would be carried with
        the error 3.6 of :func:`~tractor_fem.diagnostics.input_error` (a one-off comparison; the
        quarter car and the tractor chain gave at most 3.1e-2, from their own fastest modes,
        which their mesh checks judge)."""
        return ()

    def __add__(self, other: Profile) -> SumProfile:
        if not isinstance(other, Profile):
            return NotImplemented
        return SumProfile(_flatten(self) + _flatten(other))


def _flatten(p: Profile) -> tuple[Profile, ...]:
    return p.parts if isinstance(p, SumProfile) else (p,)


@dataclass(frozen=True)
class SumProfile(Profile):
    """The sum of several profiles, defined where all of them are."""

    parts: tuple[Profile, ...]

    @property
    def extent(self) -> tuple[float, float]:
        return max(p.extent[0] for p in self.parts), min(p.extent[1] for p in self.parts)

    def height(self, s: FloatArray) -> FloatArray:
        out = np.zeros_like(s)
        for p in self.parts:
            out += p.height(s)
        return out

    def slope(self, s: FloatArray) -> FloatArray:
        out = np.zeros_like(s)
        for p in self.parts:
            out += p.slope(s)
        return out

    @property
    def spacing(self) -> float | None:
        gaps = [g for g in (p.spacing for p in self.parts) if g is not None]
        return max(gaps) if gaps else None

    @property
    def content(self) -> tuple[tuple[str, float], ...]:
        return tuple(c for p in self.parts for c in p.content)


@dataclass(frozen=True, eq=False)  # arrays inside: equal when identical
class SampledProfile(Profile):
    """A profile given at samples ``(distance, height)`` (m), linear between them.

    ``distance`` is strictly increasing with at least two samples; a uniform spacing (to 1e-9
    relative) is detected and looked up without a search.
    """

    distance: FloatArray
    heights: FloatArray
    checks_spacing: bool = field(default=True, kw_only=True)
    _uniform: bool = field(default=False, init=False, repr=False, compare=False)
    _dx: float = field(default=0.0, init=False, repr=False, compare=False)
    _slopes: FloatArray = field(default_factory=lambda: np.zeros(0), init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        d = as_vector("distance", self.distance)
        h = as_vector("height", self.heights)
        if d.size < 2:
            raise ValueError(f"distance: a profile needs at least 2 samples, got {d.size}")
        if h.size != d.size:
            raise ValueError(f"height: expected {d.size} values like distance, got {h.size}")
        with np.errstate(over="ignore"):
            gaps = np.diff(d)
        if not np.all(gaps > 0.0):
            i = int(np.flatnonzero(~(gaps > 0.0))[0]) + 1
            raise ValueError(f"distance: must be strictly increasing (entry {i} = {d[i]} after {d[i - 1]})")
        with np.errstate(over="ignore"):  # a step beyond float64 is refused by name below
            rises = np.diff(h)
        for name, steps, values in (("distance", gaps, d), ("height", rises, h)):
            if not np.all(np.isfinite(steps)):  # the straight line between two samples is not in float64
                i = int(np.flatnonzero(~np.isfinite(steps))[0]) + 1
                raise ValueError(
                    f"{name}: the step from entry {i - 1} to {i} ({values[i - 1]:g} to {values[i]:g}) is beyond float64"
                )
        dx = (d[-1] - d[0]) / (d.size - 1)
        uniform = bool(np.all(np.abs(gaps - dx) <= 1e-9 * max(dx, abs(d[-1]) * 1e-7)))
        object.__setattr__(self, "distance", _readonly(d))
        object.__setattr__(self, "heights", _readonly(h))
        object.__setattr__(self, "_uniform", uniform)
        object.__setattr__(self, "_dx", float(dx))
        object.__setattr__(self, "_slopes", _readonly(rises / gaps))

    @property
    def extent(self) -> tuple[float, float]:
        return float(self.distance[0]), float(self.distance[-1])

    @property
    def spacing(self) -> float | None:
        return float(np.max(np.diff(self.distance))) if self.checks_spacing else None

    def _segment(self, s: FloatArray) -> NDArray[np.intp]:
        n = self.distance.size
        idx: NDArray[np.intp]
        if self._uniform:
            idx = np.floor((s - self.distance[0]) / self._dx).astype(np.intp)
            np.clip(idx, 0, n - 2, out=idx)
            # the quotient rounds, and stored distances (0.3 read from a file) are not on the
            # ideal grid: at a sample floor can give the segment behind. The segment of s is the
            # one whose stored start is at or below s, as the search below finds it.
            ahead: NDArray[np.bool_] = (idx < n - 2) & (self.distance[np.minimum(idx + 1, n - 1)] <= s)
            idx = idx + ahead.astype(np.intp)
            behind: NDArray[np.bool_] = (idx > 0) & (self.distance[idx] > s)
            out: NDArray[np.intp] = np.subtract(idx, behind.astype(np.intp), dtype=np.intp)
            return out
        idx = np.searchsorted(self.distance, s, side="right") - 1
        np.clip(idx, 0, n - 2, out=idx)
        return idx

    def height(self, s: FloatArray) -> FloatArray:
        i = self._segment(s)
        out: FloatArray = self.heights[i] + (s - self.distance[i]) * self._slopes[i]  # exact at the stored samples
        return out

    def slope(self, s: FloatArray) -> FloatArray:
        out: FloatArray = self._slopes[self._segment(s)]
        return out


@dataclass(frozen=True, eq=False)  # arrays inside: equal when identical
class RandomProfile(SampledProfile):
    """An ISO 8608 random profile: a :class:`SampledProfile` plus its target PSD.

    ``g0`` is ``G_d(n0)`` (m^3), ``waviness`` w, ``band`` ``(n_min, n_max)`` (cycles/m) the
    spatial frequencies it contains, ``road_class`` the class letter or None, ``seed`` the seed.
    """

    g0: float = field(default=0.0, kw_only=True)
    waviness: float = field(default=2.0, kw_only=True)
    band: tuple[float, float] = field(default=ISO8608_BAND, kw_only=True)
    road_class: str | None = field(default=None, kw_only=True)
    seed: int | None = field(default=None, kw_only=True)

    def psd(self, n: Any) -> FloatArray:
        """The target ``G_d(n)`` (m^3) inside the band, 0 outside."""
        g = iso8608_psd(np.maximum(np.atleast_1d(np.asarray(n, dtype=np.float64)), 1e-300), self.g0, self.waviness)
        arr = np.atleast_1d(np.asarray(n, dtype=np.float64))
        out: FloatArray = np.where((arr >= self.band[0]) & (arr <= self.band[1]), g, 0.0)
        return out

    @property
    def variance(self) -> float:
        """``int_band G_d dn`` (m^2): the exact mean square of the samples over the full length."""
        return iso8608_variance(self.g0, self.waviness, self.band)

    def narrowed_band(self, band: Any = None) -> tuple[float, float]:
        """The profile's band narrowed to ``band`` ``(n_min, n_max)`` (cycles/m; its own for
        None): the profile has nothing outside its own band, so a wider one adds nothing. A band
        that does not overlap it is refused by name."""
        if band is None:
            return self.band
        lo, hi = as_band("band", band)
        out = (max(lo, self.band[0]), min(hi, self.band[1]))
        if not out[0] < out[1]:
            raise ValueError(
                f"band: {lo:g}-{hi:g} cycles/m does not overlap the road's band {self.band[0]:g}-{self.band[1]:g} cycles/m"
            )
        return out

    @property
    def has_lines(self) -> bool:
        """Whether the samples are one period of a uniform grid (the last repeats the first), as
        generated: a profile with :meth:`lines`."""
        return self._uniform and self.heights.size > 2 and bool(self.heights[-1] == self.heights[0])

    def lines(self, band: tuple[float, float] | None = None) -> tuple[FloatArray, FloatArray]:
        """The spectral lines of the profile as it is driven, repeated with period L (its length).

        Returns ``(n, power)``: the spatial frequencies ``n_k = k / L`` (cycles/m) whose bin
        ``[n_k - 1/(2L), n_k + 1/(2L)]`` overlaps ``band`` (default the profile's own band, the lines
        :func:`generate_iso8608` gives power), and the mean square (m^2) each line contributes,
        ``2 |c_k|^2 sinc^4(n_k dx)``: ``c_k`` the discrete Fourier coefficient of the N samples over
        one period, and ``sinc^2(n dx)`` the amplitude that the linear interpolation between samples
        (spacing dx) passes. The interpolation's images, at ``m / dx +- n_k`` (45 cycles/m and above
        for the default spacing), are left out. Needs a uniform periodic grid (the last sample
        repeats the first), as generated."""
        lo, hi = self.band if band is None else as_band("band", band)
        h = self.heights
        n_samples = h.size - 1
        if not self.has_lines:
            raise ValueError("road: the profile's lines need a uniform, periodic sample grid, as generate_iso8608 makes it")
        import scipy.fft  # type: ignore[import-untyped, unused-ignore]

        length = float(self.distance[-1] - self.distance[0])
        k_lo = max(1, math.floor(lo * length - 0.5) + 1)
        k_hi = min(n_samples // 2 - (n_samples % 2 == 0), math.ceil(hi * length + 0.5) - 1)  # below Nyquist
        k = np.arange(k_lo, k_hi + 1, dtype=np.float64)
        c = scipy.fft.rfft(h[:-1], workers=1)[k_lo : k_hi + 1]
        n = k / length
        power: FloatArray = 2.0 * (np.abs(c) / n_samples) ** 2 * np.sinc(n * self._dx) ** 4
        return n, power

    def images(self, n: FloatArray, power: FloatArray, orders: int = 4) -> tuple[FloatArray, FloatArray]:
        """The images that the linear interpolation between samples (spacing dx) adds to the
        lines ``(n, power)`` of :meth:`lines`: at ``|n + m / dx|`` for ``m = +-1 .. +-orders``,
        each with the mean square ``power sinc^4(n dx + m) / sinc^4(n dx)`` (the triangle
        kernel's transfer at the image over the one at the line). They fall off as ``1 / m^4``:
        the orders left out carry under 1 % of what the first four carry. Driven slowly they
        land in the band a ride is weighted over: 0.1 m/s puts the default spacing's first
        images at 4.3 Hz and up."""
        x = np.asarray(n, dtype=np.float64) * self._dx
        base = np.sinc(x) ** 4
        m = np.concatenate([np.arange(1, orders + 1), -np.arange(1, orders + 1)]).astype(np.float64)
        at: FloatArray = np.abs(np.asarray(n, dtype=np.float64)[None, :] + m[:, None] / self._dx).reshape(-1)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(base > 0.0, np.sinc(x[None, :] + m[:, None]) ** 4 / base[None, :], 0.0)
        out: FloatArray = (np.asarray(power, dtype=np.float64)[None, :] * ratio).reshape(-1)
        return at, out


def as_seed(name: str, seed: Any) -> int | None:
    """``seed`` if it is None or a non-negative integer (what :func:`numpy.random.default_rng`
    takes as a plain seed); TypeError or ValueError naming ``name`` otherwise."""
    if seed is None:
        return None
    if isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer)):
        raise TypeError(f"{name}: expected a non-negative integer or None, got {type(seed).__name__}")
    if seed < 0:
        raise ValueError(f"{name}: expected a non-negative integer or None, got {seed}")
    return int(seed)


#: float64 values :func:`generate_iso8608` holds at its peak, per sample and per harmonic: the
#: spectrum, the inverse FFT, heights, distances (and their temporary) or slopes; the line
#: frequencies, band limits, powers, phases, amplitudes and a mask.
_FLOATS_PER_SAMPLE = 5
_FLOATS_PER_HARMONIC = 7


def _check_size(what: str, n_floats: float) -> None:
    """MemoryError before allocating ``n_floats`` float64 (a float: it may be past any integer
    type) that no 64-bit process can address, or that :func:`check_memory` says do not fit."""
    if not math.isfinite(n_floats):
        raise MemoryError(f"{what} is more than a 64-bit process can address")
    if 8.0 * n_floats > sys.maxsize:
        raise MemoryError(f"{what} needs {8.0 * n_floats / 2**30:.3g} GiB, more than a 64-bit process can address")
    check_memory(what, math.ceil(n_floats))


def generate_iso8608(
    g0: float,
    waviness: float,
    length: float,
    *,
    band: tuple[float, float],
    spacing: float | None,
    seed: int | None,
    start: float = 0.0,
    road_class: str | None = None,
) -> RandomProfile:
    """Harmonic superposition on a uniform spatial-frequency grid, evaluated by one inverse FFT.

    ``N >= length / spacing`` samples (the next FFT-friendly even count), ``dx = length / N``,
    harmonics ``n_k = k / length`` (k = 1 up to the line past ``n_max``, below N/2) with random
    phases (``numpy.random.default_rng(seed)``) and deterministic
    amplitudes ``A_k = sqrt(2 P_k)``, ``P_k = int G_d dn`` over ``[n_k - dn/2, n_k + dn/2]`` cut
    to the band (closed form). So the mean square of the ``N`` samples is exactly
    ``int_band G_d dn`` (discrete orthogonality), and every harmonic carries exactly its share
    of the target PSD. The profile is periodic with period ``length``; sample ``N`` repeats
    sample 0 so that it covers ``[start, start + length]``.
    """
    g0 = as_float("g0", g0, positive=True)  # no roughness warning here: Road.iso8608 gives it, naming its argument
    waviness = as_float("waviness", waviness, positive=True)
    length = as_float("length", length, positive=True)
    lo, hi = as_band("band", band)
    start = as_float("start", start)
    seed = as_seed("seed", seed)
    default_spacing = spacing is None
    if spacing is None:
        spacing = 1.0 / (_SAMPLES_PER_WAVELENGTH * hi)
    spacing = as_float("spacing", spacing, positive=True)
    if spacing > 0.5 / hi:
        raise ValueError(
            f"spacing: {spacing} m is too coarse for n_max = {hi} cycles/m (needs <= 1/(2 n_max) = {0.5 / hi:.6g} m)"
        )
    if length < 1.0 / lo:
        raise ValueError(
            f"length: {length} m is shorter than the band's longest wavelength 1/n_min = {1.0 / lo:.6g} m; "
            "lengthen the profile or raise n_min"
        )
    import scipy.fft  # type: ignore[import-untyped, unused-ignore]

    dn = 1.0 / length
    where = f"spacing=1/(16 band[1]) = {spacing:.3g} m by default" if default_spacing else f"spacing={spacing:.6g} m"

    def size(n_samples: float, n_lines: float) -> str:
        return f"length={length:g} m at {where} ({n_samples:.3g} samples) and band[1]={hi:g} cycles/m ({n_lines:.3g} harmonics)"

    # The counts, first as floats (they may be past any integer type), checked before anything
    # is converted or allocated; then exactly.
    k_est = hi * length + 1.5
    n_est = max(length / spacing, 2.0 * k_est + 2.0)
    _check_size(size(n_est, k_est), _FLOATS_PER_SAMPLE * n_est + _FLOATS_PER_HARMONIC * k_est)
    # Only the lines k = 1 .. k_top can carry power; k_top < N/2 (the Nyquist line, a pure
    # (-1)^j, is never a cosine of random phase). One phase is drawn per line k = 1 .. k_top.
    k_top = math.floor(hi / dn + 0.5) + 1
    n = max(math.ceil(length / spacing - 1e-9), 2 * k_top + 2)
    n = int(scipy.fft.next_fast_len(n, real=True))
    while n % 2:  # even, and still a product of small primes (an odd one plus 1 may be 2 x a large prime)
        n = int(scipy.fft.next_fast_len(n + 1, real=True))
    _check_size(size(n, k_top), _FLOATS_PER_SAMPLE * (n + 1) + _FLOATS_PER_HARMONIC * k_top)
    dx = length / n
    k = np.arange(1, k_top + 1, dtype=np.float64)
    a = np.clip((k - 0.5) * dn, lo, hi)
    b = np.clip((k + 0.5) * dn, lo, hi)
    power = np.zeros_like(k)
    inside = b > a
    with np.errstate(over="ignore", invalid="ignore"):
        power[inside] = _psd_integral(g0, waviness, a[inside], b[inside])
        variance = float(np.sum(power))
    if not (np.all(np.isfinite(power)) and math.isfinite(variance)):
        raise ValueError(
            f"waviness: {waviness:g} with g0 = {g0:.3g} m^3 puts a height variance beyond float64 into the band "
            f"{lo:g}-{hi:g} cycles/m (G_d(n) = g0 (n / {N0:g})^-w grows without bound towards n_min)"
        )
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0.0, 2.0 * np.pi, size=k.size)
    amp = np.sqrt(2.0 * power)
    amp *= 0.5 * n
    coeff = np.zeros(n // 2 + 1, dtype=np.complex128)
    coeff.real[1 : k_top + 1] = amp * np.cos(phase)
    coeff.imag[1 : k_top + 1] = amp * np.sin(phase)
    z = scipy.fft.irfft(coeff, n=n, workers=1)
    heights = np.empty(n + 1)
    heights[:n] = z
    heights[n] = z[0]
    distance = start + dx * np.arange(n + 1, dtype=np.float64)
    # Built field by field: the grid is uniform and finite by construction, so the checks of
    # SampledProfile (a third of the cost at 1e7 samples) are skipped.
    prof = object.__new__(RandomProfile)
    slopes = np.diff(heights)
    slopes /= dx
    for name, value in (
        ("distance", distance),
        ("heights", heights),
        ("checks_spacing", False),
        ("_uniform", True),
        ("_dx", dx),
        ("_slopes", slopes),
        ("g0", g0),
        ("waviness", waviness),
        ("band", (lo, hi)),
        ("road_class", road_class),
        ("seed", seed),
    ):
        if isinstance(value, np.ndarray):
            value.setflags(write=False)
        object.__setattr__(prof, name, value)
    return prof


def profile_psd(profile: SampledProfile | Road, *, segment_length: float | None = None) -> tuple[FloatArray, FloatArray]:
    """Welch estimate of the one-sided displacement PSD of a sampled profile:
    ``(n in cycles/m, G_d in m^3)``; Hann segments of ``segment_length`` m (default: 1/8 of the
    profile, rounded to a power of two of samples), 50 % overlap, mean removed per segment. A
    profile sampled at uneven spacing (as measured profiles often are) is read at as many evenly
    spaced points over its extent, on the straight lines between its samples that it is."""
    import scipy.signal  # type: ignore[import-untyped, unused-ignore]

    prof = profile.profile if isinstance(profile, Road) else profile
    if isinstance(prof, SumProfile):
        sampled = [p for p in prof.parts if isinstance(p, SampledProfile)]
        prof = sampled[0] if len(sampled) == 1 else prof
    if not isinstance(prof, SampledProfile):
        raise ValueError("profile: a Welch PSD needs a sampled profile (generated or measured)")
    n_samples = prof.distance.size - 1
    if n_samples < 16:
        raise ValueError(f"profile: a Welch PSD needs at least 16 sample spacings, got {n_samples}")
    if prof._uniform:
        dx, heights = prof._dx, prof.heights
    else:
        s = np.linspace(float(prof.distance[0]), float(prof.distance[-1]), n_samples + 1)
        dx, heights = float(s[1] - s[0]), prof.height(s)
    if segment_length is None:
        nperseg = 1 << max(4, int(math.log2(max(n_samples // 8, 16))))
    else:
        seg = as_float("segment_length", segment_length, positive=True)
        nperseg = round(seg / dx)
        if not 16 <= nperseg <= n_samples:
            raise ValueError(f"segment_length: {seg} m gives {nperseg} samples; needs 16 to {n_samples}")
    n, g = scipy.signal.welch(heights[:n_samples], fs=1.0 / dx, window="hann", nperseg=nperseg, detrend="constant")
    return np.asarray(n, dtype=np.float64), np.asarray(g, dtype=np.float64)


# --------------------------------------------------------------------------------------------
# Deterministic events


def _inside(u: FloatArray) -> NDArray[np.bool_]:
    """Where the local coordinate ``u`` of an event is on ``[0, 1)``."""
    return (u >= 0.0) & (u < 1.0)


class _Event(Profile):
    """The part the events share: ``at`` (m), a span (m, > 0; the field named by ``_SPAN``)
    and ``height_m`` (m) checked on construction, no end (extent ``(-inf, inf)``), and the
    local coordinate ``u = (s - at) / span``. A subclass is a frozen dataclass with the fields
    ``(at, <span>, height_m)`` and gives its shape as :meth:`height` and :meth:`slope` in ``u``.

    For the checks of :meth:`Road.check_mesh`, an event is called by its kind (``_KIND``, or
    :meth:`_kind`) and its place, and :meth:`_parts` says which stretches the time mesh must
    resolve (the whole event unless the subclass says otherwise)."""

    _SPAN: ClassVar[str] = "length"
    _KIND: ClassVar[str] = "event"
    at: float
    height_m: float

    def _kind(self) -> str:
        return self._KIND

    @property
    def _name(self) -> str:
        """``"the bump at 5 to 5.03 m"``."""
        return f"the {self._kind()} at {self.at:.6g} to {self.at + self._span:.6g} m"

    def _parts(self) -> tuple[tuple[str, float, float], ...]:
        """``(name, start m, length m)`` of each stretch whose crossing the mesh must resolve."""
        return ((self._name, self.at, self._span),)

    @property
    def _span(self) -> float:
        span: float = getattr(self, self._SPAN)
        return span

    def __post_init__(self) -> None:
        values = (as_float("at", self.at), as_float(self._SPAN, self._span, positive=True), as_float("height", self.height_m))
        for name, value in zip(("at", self._SPAN, "height_m"), values, strict=True):
            object.__setattr__(self, name, value)
        self._check_stretch(self._SPAN, self._span)

    def _check_stretch(self, name: str, length: float) -> None:
        """Refuse a stretch of ``length`` m (the argument ``name``) that float64 cannot place
        after ``at`` (``at + length == at``: an event of no length), or over which the height
        rises with a slope beyond float64."""
        if self.at + length == self.at:
            raise ValueError(f"{name}: {length:g} m is below the resolution of float64 at at = {self.at:g} m")
        with np.errstate(over="ignore"):
            steep = not math.isfinite(4.0 * abs(self.height_m) / length)
        if steep:
            raise ValueError(f"height: {self.height_m:g} m over {length:g} m rises with a slope beyond float64")

    @property
    def extent(self) -> tuple[float, float]:
        return -math.inf, math.inf

    def _local(self, s: FloatArray) -> FloatArray:
        u: FloatArray = (s - self.at) / self._span
        return u


@dataclass(frozen=True)
class HalfSine(_Event):
    """``h = height sin(pi (s - at) / length)`` on ``[at, at + length]``, 0 elsewhere: a bump
    (height > 0) or a rounded pothole (height < 0)."""

    at: float
    length: float
    height_m: float

    def _kind(self) -> str:
        return "pothole" if self.height_m < 0.0 else "bump"

    def height(self, s: FloatArray) -> FloatArray:
        u = self._local(s)
        out: FloatArray = np.where(_inside(u), self.height_m * np.sin(np.pi * u), 0.0)
        return out

    def slope(self, s: FloatArray) -> FloatArray:
        u = self._local(s)
        out: FloatArray = np.where(_inside(u), self.height_m * np.pi / self.length * np.cos(np.pi * u), 0.0)
        return out


@dataclass(frozen=True)
class Ramp(_Event):
    """0 before ``at``, rising linearly by ``height`` over ``length``, ``height`` after."""

    _KIND: ClassVar[str] = "ramp"
    at: float
    length: float
    height_m: float

    def height(self, s: FloatArray) -> FloatArray:
        out: FloatArray = self.height_m * np.clip(self._local(s), 0.0, 1.0)
        return out

    def slope(self, s: FloatArray) -> FloatArray:
        out: FloatArray = np.where(_inside(self._local(s)), self.height_m / self.length, 0.0)
        return out


@dataclass(frozen=True)
class Step(_Event):
    """A step of ``height`` whose rise is a half cosine over ``rise`` (m):
    ``h = height (1 - cos(pi (s - at) / rise)) / 2`` on ``[at, at + rise]``, ``height`` after.

    A true step (``rise = 0``) has ``z' = height V delta(t)``, a Dirac impulse that the damper
    term ``B r z'`` cannot take as a function; it is refused. The half cosine keeps ``z'``
    continuous; the rise length is the tyre's envelope (a few cm to the contact length).
    """

    _SPAN: ClassVar[str] = "rise"
    _KIND: ClassVar[str] = "step"
    at: float
    rise: float
    height_m: float

    def _parts(self) -> tuple[tuple[str, float, float], ...]:
        return ((f"the rise of {self._name}", self.at, self.rise),)

    def height(self, s: FloatArray) -> FloatArray:
        u = np.clip(self._local(s), 0.0, 1.0)
        out: FloatArray = 0.5 * self.height_m * (1.0 - np.cos(np.pi * u))
        return out

    def slope(self, s: FloatArray) -> FloatArray:
        u = self._local(s)
        out: FloatArray = np.where(_inside(u), 0.5 * self.height_m * np.pi / self.rise * np.sin(np.pi * u), 0.0)
        return out


@dataclass(frozen=True)
class Trapezoid(_Event):
    """Linear edges of ``edge`` m at both ends of ``[at, at + length]`` and ``height`` between,
    0 elsewhere: a flat-bottomed pothole (height < 0) or a flat-topped bump (height > 0).
    ``0 < 2 edge <= length``."""

    at: float
    length: float
    height_m: float
    edge: float

    def __post_init__(self) -> None:
        super().__post_init__()
        e = as_float("edge", self.edge, positive=True)
        if 2.0 * e > self.length:
            raise ValueError(f"edge: two edges of {e} m do not fit in a {self._kind()} of length {self.length} m")
        object.__setattr__(self, "edge", e)
        self._check_stretch("edge", e)

    def _kind(self) -> str:
        return "pothole" if self.height_m < 0.0 else "bump"

    def _parts(self) -> tuple[tuple[str, float, float], ...]:
        name = self._name
        return (
            (f"the first edge of {name}", self.at, self.edge),
            (f"the last edge of {name}", self.at + self.length - self.edge, self.edge),
        )

    def _edges(self, s: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The local coordinates of ``s`` on the first and on the last edge."""
        first: FloatArray = (s - self.at) / self.edge
        last: FloatArray = (s - (self.at + self.length - self.edge)) / self.edge
        return first, last

    def height(self, s: FloatArray) -> FloatArray:
        first, last = self._edges(s)
        out: FloatArray = self.height_m * (np.clip(first, 0.0, 1.0) - np.clip(last, 0.0, 1.0))
        return out

    def slope(self, s: FloatArray) -> FloatArray:
        first, last = self._edges(s)
        rate = self.height_m / self.edge
        out: FloatArray = np.where(_inside(first), rate, 0.0) - np.where(_inside(last), rate, 0.0)
        return out


@dataclass(frozen=True)
class Harmonic(Profile):
    """``h = amplitude cos(2 pi s / wavelength + phase)`` everywhere (phase in rad): at speed V
    a harmonic input of frequency ``V / wavelength`` Hz."""

    amplitude: float
    wavelength: float
    phase: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", as_float("amplitude", self.amplitude))
        object.__setattr__(self, "wavelength", as_float("wavelength", self.wavelength, positive=True))
        object.__setattr__(self, "phase", as_float("phase", self.phase))

    @property
    def extent(self) -> tuple[float, float]:
        return -math.inf, math.inf

    def height(self, s: FloatArray) -> FloatArray:
        out: FloatArray = self.amplitude * np.cos(2.0 * np.pi * s / self.wavelength + self.phase)
        return out

    def slope(self, s: FloatArray) -> FloatArray:
        k = 2.0 * np.pi / self.wavelength
        out: FloatArray = -self.amplitude * k * np.sin(k * s + self.phase)
        return out

    @property
    def content(self) -> tuple[tuple[str, float], ...]:
        return ((f"harmonic of wavelength {self.wavelength:g} m", 1.0 / self.wavelength),)


# --------------------------------------------------------------------------------------------
# Speed: time -> distance


@dataclass(frozen=True)
class ConstantSpeed:
    """``d(t) = V t`` (m), ``V`` in m/s, for every t."""

    value: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "value", as_float("speed", self.value, positive=True))

    @property
    def time_range(self) -> tuple[float, float]:
        return -math.inf, math.inf

    def travelled(self, t: FloatArray, name: str = "t") -> FloatArray:
        """Distance (m) travelled at the times ``t`` (s); ``name`` names ``t`` in errors."""
        out: FloatArray = self.value * t
        return out

    def speed(self, t: FloatArray) -> FloatArray:
        return np.full_like(t, self.value)

    def time_at(self, d: float) -> float:
        return d / self.value

    def top(self, t0: float, t1: float) -> float:
        """The highest speed (m/s) between the times ``t0`` and ``t1`` (s)."""
        return self.value


@dataclass(frozen=True, eq=False)  # arrays inside: equal when identical
class SpeedHistory:
    """Speeds ``v_i`` (m/s, all > 0) at strictly increasing times ``t_i`` (s), linear between;
    ``d(t) = int_{t_0}^{t} v`` (piecewise quadratic, exact). Defined on ``[t_0, t_end]`` only."""

    times: FloatArray
    speeds: FloatArray
    _cum: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        t = as_vector("speed", self.times)
        v = as_vector("speed", self.speeds)
        if t.size < 2 or v.size != t.size:
            raise ValueError(f"speed: a speed history needs >= 2 (time, speed) pairs of equal length, got {t.size} and {v.size}")
        if not np.all(np.diff(t) > 0.0):
            raise ValueError("speed: the times of a speed history must be strictly increasing")
        if not np.all(v > 0.0):
            i = int(np.flatnonzero(~(v > 0.0))[0])
            raise ValueError(f"speed: must be > 0 m/s, got {v[i]} at t = {t[i]} s")
        cum = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
        object.__setattr__(self, "times", _readonly(t))
        object.__setattr__(self, "speeds", _readonly(v))
        object.__setattr__(self, "_cum", _readonly(cum))

    @property
    def time_range(self) -> tuple[float, float]:
        return float(self.times[0]), float(self.times[-1])

    def _check(self, t: FloatArray, name: str = "t") -> NDArray[np.intp]:
        t0, t1 = self.time_range
        # rounding of the caller's times (0.1 + 0.2 for a history to 0.3 s) is inside, as a
        # profile's extent allows it in distance; the end segments carry on over it
        tol = 1e-9 * max(1.0, abs(t0), abs(t1))
        if t.size and (float(np.min(t)) < t0 - tol or float(np.max(t)) > t1 + tol):
            bad = float(np.min(t)) if float(np.min(t)) < t0 - tol else float(np.max(t))
            raise ValueError(f"{name}: {bad} s is outside the speed history ({t0} s to {t1} s)")
        i = np.searchsorted(self.times, t, side="right") - 1
        np.clip(i, 0, self.times.size - 2, out=i)
        return i

    def travelled(self, t: FloatArray, name: str = "t") -> FloatArray:
        """Distance (m) travelled at the times ``t`` (s); ``name`` names ``t`` in errors."""
        i = self._check(t, name)
        tau = t - self.times[i]
        dt = self.times[i + 1] - self.times[i]
        acc = (self.speeds[i + 1] - self.speeds[i]) / dt
        out: FloatArray = self._cum[i] + self.speeds[i] * tau + 0.5 * acc * tau * tau
        return out

    def speed(self, t: FloatArray) -> FloatArray:
        i = self._check(t)
        tau = t - self.times[i]
        dt = self.times[i + 1] - self.times[i]
        out: FloatArray = self.speeds[i] + (self.speeds[i + 1] - self.speeds[i]) * (tau / dt)
        return out

    def top(self, t0: float, t1: float) -> float:
        """The highest speed (m/s) between the times ``t0`` and ``t1`` (s), within the history
        (linear between its samples: the largest at the ends or a sample between them)."""
        lo, hi = self.time_range
        a, b = min(max(t0, lo), hi), min(max(t1, lo), hi)
        inside = self.speeds[(self.times > a) & (self.times < b)]
        ends = self.speed(np.array([a, b]))
        return float(max(np.max(ends), np.max(inside) if inside.size else 0.0))

    def time_at(self, d: float) -> float:
        """The time at which ``d`` m are travelled (inf past the end, -inf before the start)."""
        if d > self._cum[-1]:
            return math.inf
        if d < 0.0:
            return -math.inf
        i = min(int(np.searchsorted(self._cum, d, side="right")) - 1, self.times.size - 2)
        rem = d - float(self._cum[i])
        v0, v1 = float(self.speeds[i]), float(self.speeds[i + 1])
        half_acc = 0.5 * (v1 - v0) / float(self.times[i + 1] - self.times[i])
        # v(tau)^2 = v0^2 + 4 half_acc rem lies between v0^2 and v1^2; braking to a near stop, the
        # rounding of rem at the segment's end could take it below 0
        v_tau = math.sqrt(max(v0 * v0 + 4.0 * half_acc * rem, min(v0, v1) ** 2))
        tau = 2.0 * rem / (v0 + v_tau)  # the root of the quadratic, stably
        return float(self.times[i]) + tau


def _crossing_time(speed: ConstantSpeed | SpeedHistory, d: float) -> float:
    """``speed.time_at(d)``, continued beyond a speed history at its first and last speeds: how
    long an event that the contact is on when the history begins (or still on when it ends)
    takes to cross, as :meth:`Road.check_mesh` judges it (the same as at a constant speed)."""
    t = speed.time_at(d)
    if math.isfinite(t) or not isinstance(speed, SpeedHistory):
        return t
    if d < 0.0:
        return float(speed.times[0]) + d / float(speed.speeds[0])
    return float(speed.times[-1]) + (d - float(speed._cum[-1])) / float(speed.speeds[-1])


def _when(t: float) -> str:
    """When the contact is at an end of the profile, for the errors of a contact driven off it:
    a time, or (a speed history's) that it is there before the history begins or after it ends."""
    if math.isfinite(t):
        return f"t = {t:.6g} s at this speed"
    return "passed before the speed history begins" if t < 0 else "not reached before the speed history ends"


def _same_speed(a: ConstantSpeed | SpeedHistory, b: ConstantSpeed | SpeedHistory) -> bool:
    if isinstance(a, ConstantSpeed) and isinstance(b, ConstantSpeed):
        return a.value == b.value
    if isinstance(a, SpeedHistory) and isinstance(b, SpeedHistory):
        return bool(np.array_equal(a.times, b.times) and np.array_equal(a.speeds, b.speeds))
    return False


def _as_speed(speed: Any) -> ConstantSpeed | SpeedHistory:
    if isinstance(speed, (ConstantSpeed, SpeedHistory)):
        return speed
    if isinstance(speed, tuple) and len(speed) == 2:
        return SpeedHistory(*speed)
    if isinstance(speed, (list, np.ndarray)):
        raise TypeError("speed: expected a number (m/s) or a pair (times s, speeds m/s)")
    return ConstantSpeed(speed)


# --------------------------------------------------------------------------------------------
# Road: a profile driven at a speed


def _without_header(lines: list[str]) -> list[str]:
    """The lines of a CSV table with its header, the first line that is not a comment (``#``)
    or blank, blanked if it does not read as comma-separated numbers (line numbers kept)."""
    for i, line in enumerate(lines):
        text = line.partition("#")[0].strip()
        if not text:
            continue
        try:
            [float(cell) for cell in text.split(",")]
        except ValueError:
            return [*lines[:i], "", *lines[i + 1 :]]
        return lines
    return lines


#: Elements of the time mesh that the crossing of an event must span at least
#: (:meth:`Road.check_mesh`).
_ELEMENTS_PER_EVENT = 4

#: A crossing that overlaps more elements than this is taken as resolved by
#: :meth:`Road.check_mesh` without reading their lengths (keeping the check O(1) per event):
#: an element of a quarter of the crossing among 4096 would need a mesh graded a thousandfold
#: within one event.
_SCAN_LIMIT = 4096


@dataclass(frozen=True, eq=False)  # arrays inside: equal when identical
class RoadSample:
    """A ground input sampled at time nodes: ``t`` (s), contact position ``s`` (m), ``z`` (m),
    ``z_dot`` (m/s)."""

    t: FloatArray
    s: FloatArray
    z: FloatArray
    z_dot: FloatArray


@dataclass(frozen=True)
class Road:
    """The ground input of one contact: ``profile`` driven at ``speed`` (m/s, or a
    :class:`SpeedHistory`); the contact is at ``start - offset`` (m) along the profile when the
    travelled distance is zero (t = 0 at constant speed, ``t_0`` of a history).

    ``offset`` (m) puts the contact that far behind the reference point (a rear axle one
    wheelbase behind the front: at constant speed its input is the front's delayed by
    ``offset / V``).
    """

    profile: Profile
    speed: ConstantSpeed | SpeedHistory
    start: float = 0.0
    offset: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.profile, Profile):
            raise TypeError(f"profile: expected a Profile, got {type(self.profile).__name__}")
        object.__setattr__(self, "speed", _as_speed(self.speed))
        object.__setattr__(self, "start", as_float("start", self.start))
        object.__setattr__(self, "offset", as_float("offset", self.offset))

    # ---- constructors --------------------------------------------------------------------
    @classmethod
    def iso8608(
        cls,
        road_class: str | None = None,
        *,
        speed: Any,
        length: float,
        seed: int | None = None,
        g0: float | None = None,
        waviness: float = 2.0,
        band: tuple[float, float] = ISO8608_BAND,
        spacing: float | None = None,
        start: float = 0.0,
    ) -> Road:
        """A random ISO 8608 profile covering ``[0, length]`` m (see :func:`generate_iso8608`),
        the contact at ``start`` m when the travelled distance is zero (give a front axle
        ``start >= wheelbase`` so that its :meth:`at_offset` rear axle starts on the profile).

        ``road_class`` ``"A"``-``"H"`` takes ``G_d(n0)`` as the class's geometric mean; or pass
        ``g0=`` (m^3) instead. ``waviness`` w (2 in ISO 8608), ``band`` ``(n_min, n_max)``
        cycles/m (default ISO 8608's 0.011-2.83), ``spacing`` m (default ``1 / (16 n_max)``,
        0.0221 m for the default band), ``seed`` for :func:`numpy.random.default_rng`.
        """
        if g0 is not None:
            if road_class is not None:
                raise ValueError("road_class: give either a class or g0, not both")
            g0_value, letter = rough_g0("g0", as_float("g0", g0, positive=True)), None
        elif road_class is None:
            raise ValueError("road_class: give a class A-H or g0 (m^3)")
        else:
            g0_value, letter = g0_of("road_class", road_class)
        w = as_float("waviness", waviness, positive=True)
        lo_hi = as_band("band", band)
        length = as_float("length", length, positive=True)
        seed = as_seed("seed", seed)
        speed_obj = _as_speed(speed)
        start = as_float("start", start)
        prof = generate_iso8608(g0_value, w, length, band=lo_hi, spacing=spacing, seed=seed, road_class=letter)
        return cls(prof, speed_obj, start=start)

    @classmethod
    def from_arrays(cls, distance: Any, height: Any, *, speed: Any, start: float | None = None) -> Road:
        """A measured profile: ``distance`` (m, strictly increasing) and ``height`` (m), linear
        between samples; the contact starts at ``start`` (default the first sample)."""
        prof = SampledProfile(distance, height)
        return cls(prof, _as_speed(speed), start=prof.extent[0] if start is None else start)

    @classmethod
    def from_file(cls, path: str | os.PathLike[str], *, speed: Any, start: float | None = None) -> Road:
        """A measured profile from ``.npy`` (an (n, 2) array) or CSV (two columns ``distance m,
        height m``; ``#`` comments anywhere, and one header line: the first line that is not a
        comment, if it is not numeric)."""
        if not isinstance(path, (str, os.PathLike)):
            raise TypeError(f"path: expected a str or os.PathLike, got {type(path).__name__}")
        p = Path(path)
        if not p.is_file():
            raise ValueError(f"path: no such file {str(p)!r}")
        try:
            if p.suffix.lower() == ".npy":
                data = np.load(p, allow_pickle=False)
            else:
                raw = p.read_bytes()
                try:
                    text = raw.decode("utf-8-sig")
                except UnicodeDecodeError:  # a header or comment in a legacy encoding: numbers are ASCII
                    text = raw.decode("latin-1")
                lines = _without_header(text.splitlines())
                # Lines that are empty but for a comment are all np.loadtxt skips; with nothing else
                # it would warn of no data (we refuse that below), so it is not asked: silencing it
                # takes the process-wide warnings state, which other threads share.
                if any(line.partition("#")[0] for line in lines):
                    data = np.loadtxt(lines, delimiter=",", comments="#", ndmin=2)
                else:
                    data = np.zeros((0, 2))
        except (ValueError, OSError) as exc:
            raise ValueError(f"path: {p}: not a table of numbers ({str(exc).splitlines()[0]})") from None
        data = np.asarray(data)
        if data.size == 0:
            raise ValueError(f"path: {p}: holds no profile samples")
        if data.ndim != 2 or data.shape[1] != 2:
            raise ValueError(f"path: {p}: expected two columns (distance m, height m), got shape {data.shape}")
        try:
            return cls.from_arrays(data[:, 0], data[:, 1], speed=speed, start=start)
        except (ValueError, TypeError) as exc:
            msg = str(exc)
            if msg.startswith(("distance", "height")):
                raise ValueError(f"path: {p}: {msg}") from None
            raise

    @classmethod
    def bump(cls, at: float, length: float, height: float, *, speed: Any, start: float = 0.0) -> Road:
        """A half-sine bump of ``height`` m and ``length`` m beginning at distance ``at`` m."""
        return cls(HalfSine(at, length, height), _as_speed(speed), start=start)

    @classmethod
    def pothole(
        cls,
        at: float,
        length: float,
        depth: float,
        *,
        speed: Any,
        shape: str = "sine",
        edge: float | None = None,
        start: float = 0.0,
    ) -> Road:
        """A pothole of ``depth`` m (> 0, the road goes down) and ``length`` m from ``at``:
        ``shape="sine"`` a negative half sine; ``"rectangular"`` a flat bottom with linear edges
        of ``edge`` m each (default ``length / 10``; ``2 edge <= length``; a :class:`Trapezoid`)."""
        d = as_float("depth", depth, positive=True)
        ln = as_float("length", length, positive=True)
        a = as_float("at", at)
        if shape == "sine":
            if edge is not None:
                raise ValueError("edge: only a rectangular pothole has edges (shape='rectangular')")
            prof: Profile = HalfSine(a, ln, -d)
        elif shape == "rectangular":
            prof = Trapezoid(a, ln, -d, ln / 10.0 if edge is None else edge)
        else:
            raise ValueError(f"shape: expected 'sine' or 'rectangular', got {shape!r}")
        return cls(prof, _as_speed(speed), start=start)

    @classmethod
    def ramp(cls, at: float, length: float, height: float, *, speed: Any, start: float = 0.0) -> Road:
        """A linear ramp rising by ``height`` m over ``length`` m from ``at``, level after."""
        return cls(Ramp(at, length, height), _as_speed(speed), start=start)

    @classmethod
    def step(cls, at: float, height: float, *, rise: float, speed: Any, start: float = 0.0) -> Road:
        """A step of ``height`` m at ``at`` m with a half-cosine rise over ``rise`` m (> 0; see
        :class:`Step` for why a zero rise is refused)."""
        return cls(Step(at, rise, height), _as_speed(speed), start=start)

    @classmethod
    def harmonic(cls, amplitude: float, wavelength: float, *, speed: Any, phase: float = 0.0, start: float = 0.0) -> Road:
        """``amplitude cos(2 pi s / wavelength + phase)``; at speed V the frequency is V / wavelength."""
        return cls(Harmonic(amplitude, wavelength, phase), _as_speed(speed), start=start)

    # ---- combinations --------------------------------------------------------------------
    def __add__(self, other: Road) -> Road:
        if not isinstance(other, Road):
            return NotImplemented
        if not _same_speed(self.speed, other.speed) or (other.start, other.offset) != (self.start, self.offset):
            raise ValueError("other: roads are summed only with the same speed, start and offset")
        return Road(self.profile + other.profile, self.speed, start=self.start, offset=self.offset)

    def at_offset(self, distance: float) -> Road:
        """The same road under a contact ``distance`` m further behind (a rear axle one wheelbase
        behind the front: ``z_rear(t) = z_front(t - distance / V)`` at constant speed V)."""
        d = as_float("distance", distance)
        return Road(self.profile, self.speed, start=self.start, offset=self.offset + d)

    # ---- the protocol --------------------------------------------------------------------
    def position(self, t: Any) -> FloatArray:
        """Contact position ``p(t)`` (m) along the profile."""
        return self._position(t, "t")

    def _position(self, t: Any, name: str) -> FloatArray:
        """:meth:`position`, its errors naming the times ``name``."""
        # strings, bools, complex and ragged times refused by name
        tt = as_vector(name, np.atleast_1d(as_real_array(name, t, "times in s")))
        out: FloatArray = (self.start - self.offset) + self.speed.travelled(tt, name)
        return out

    def _covered_position(self, t: Any, name: str = "t") -> FloatArray:
        """:meth:`position`, or the one-line error (naming the times ``name``) of a contact
        driven beyond the profile."""
        p = self._position(t, name)
        lo, hi = self.profile.extent
        if p.size:
            tol = 1e-9 * max(1.0, abs(lo), abs(hi))
            p_min, p_max = float(np.min(p)), float(np.max(p))
            t_enter, t_leave = self.time_covered
            if p_max > hi + tol:
                raise ValueError(
                    f"{name}: the road profile reaches s = {hi:.6g} m ({_when(t_leave)}) but the contact "
                    f"is driven to s = {p_max:.6g} m; lengthen the profile or shorten the horizon"
                )
            if p_min < lo - tol:
                raise ValueError(
                    f"{name}: the road profile starts at s = {lo:.6g} m ({_when(t_enter)}) but the "
                    f"contact is at s = {p_min:.6g} m; start further along (start=) or extend the profile"
                )
            np.clip(p, lo, hi, out=p)
        return p

    def kinks(self, t1: float, t2: float) -> FloatArray:
        """The times (s) in ``(t1, t2)``, sorted and each once, at which the contact crosses an edge of an
        event of the profile (a bump's, ramp's or pothole's ends, a flat pothole's four corners,
        the ends of a step's rise): there the ground velocity jumps (its slope, for a step), and
        the forced response integrates the input exactly over the element that holds it (see
        :class:`GroundInput`). Measured and random profiles, linear between their samples, give
        none: their samples are the data, not edges of a shape. A :class:`SpeedHistory` adds its
        times, where the speed's slope jumps."""
        lo, hi = as_float("t1", t1), as_float("t2", t2)
        base = self.start - self.offset
        # the ends of the stretches the mesh checks judge: there the slope (a step: its
        # curvature) jumps
        times = [
            _crossing_time(self.speed, d - base)
            for event in _flatten(self.profile)
            if isinstance(event, _Event)
            for _, start, length in event._parts()
            for d in (start, start + length)
        ]
        inside = [x for x in times if lo < x < hi]
        if isinstance(self.speed, SpeedHistory):
            h = self.speed.times
            inside += list(h[int(np.searchsorted(h, lo, side="right")) : int(np.searchsorted(h, hi, side="left"))])
        out: FloatArray = np.unique(np.array(inside, dtype=np.float64))
        return out

    def displacement(self, t: FloatArray) -> FloatArray:
        """Ground displacement ``z(t)`` (m) under this contact."""
        return self.profile.height(self._covered_position(t))

    def velocity(self, t: FloatArray) -> FloatArray:
        """Ground velocity ``z'(t) = h'(p(t)) v(t)`` (m/s), exact."""
        p = self._covered_position(t)
        tt = np.atleast_1d(np.asarray(t, dtype=np.float64))
        out: FloatArray = self.profile.slope(p) * self.speed.speed(tt)
        return out

    @property
    def distance(self) -> tuple[float, float]:
        """``(s_start, s_end)`` (m) of the profile (``(-inf, inf)`` for events)."""
        return self.profile.extent

    @property
    def time_covered(self) -> tuple[float, float]:
        """``(t_enter, t_leave)`` (s): when the contact is on the profile (and the speed defined)."""
        lo, hi = self.profile.extent
        base = self.start - self.offset
        t0, t1 = self.speed.time_range
        enter = -math.inf if lo == -math.inf else self.speed.time_at(lo - base)
        leave = math.inf if hi == math.inf else self.speed.time_at(hi - base)
        if isinstance(self.speed, SpeedHistory):
            enter = max(enter, t0)
            leave = min(leave, t1)
        return enter, leave

    @property
    def duration_covered(self) -> float:
        """``t_leave`` (s): the time up to which the input is defined."""
        return self.time_covered[1]

    def check_covers(self, t_span: tuple[float, float]) -> None:
        """Raise the one-line ``ValueError`` if the contact leaves the profile within ``t_span``."""
        self._covered_position(np.asarray(t_span, dtype=np.float64))

    def sample(self, t: Any) -> RoadSample:
        """``z`` and ``z'`` at time nodes ``t`` (s, increasing). Warns
        (:class:`CoarseProfileWarning`) when a measured profile's sample spacing is longer than
        the road every element of the mesh covers, naming both."""
        tt = as_vector("t", t)
        if tt.size >= 2 and not np.all(np.diff(tt) > 0.0):
            raise ValueError("t: time nodes must be strictly increasing")
        s = self._covered_position(tt)
        self._warn_coarse(tt, s, stacklevel=2)
        z = self.profile.height(s)
        zd = self.profile.slope(s) * self.speed.speed(tt)
        return RoadSample(tt, s, z, zd)

    def check_spacing(self, t: Any, *, name: str = "t", stacklevel: int = 2) -> None:
        """Warn (:class:`CoarseProfileWarning`) when a measured profile's sample spacing is longer
        than the road any element of the time nodes ``t`` (s, increasing) covers, naming both;
        as :meth:`sample` does. Where the elements are longer than the spacing, warn
        (:class:`~tractor_fem.errors.CoarseMeshWarning`, naming both) when the profile's samples
        depart from the line through its heights at the nodes by more than 1 % of its range over
        the drive: detail between the nodes that the elements do not see (:meth:`_unseen_detail`).
        A contact driven beyond the profile (or the speed history) is the
        one-line ``ValueError`` of :meth:`displacement`, opening with ``name`` (the input the
        caller gave, e.g. ``"ground[1][0]"``). ``stacklevel`` as ``warnings.warn`` would take it
        here."""
        tt = as_vector(name, t)
        self._warn_coarse(tt, self._covered_position(tt, name), stacklevel=stacklevel)

    def _warn_coarse(self, tt: FloatArray, s: FloatArray, *, stacklevel: int) -> None:
        """The warning of :meth:`check_spacing`; ``stacklevel`` as ``warnings.warn`` would take it
        in the caller's frame."""
        spacing = self.profile.spacing
        if spacing is None or tt.size < 2:
            return
        covered = float(np.max(np.diff(s)))
        h = float(np.max(np.diff(tt)))
        if spacing > covered:
            warnings.warn(
                f"road: profile sample spacing {spacing:.4g} m is coarser than the mesh (an element of up to "
                f"{h:.4g} s covers at most {covered:.4g} m at this speed): the input is piecewise linear "
                "between samples",
                CoarseProfileWarning,
                stacklevel=stacklevel + 1,
            )
        elif spacing < covered:
            unseen = self._unseen_detail(s)
            if unseen is not None:
                dev, span = unseen
                # a piece of a longer run (a working day's chunk) says it in the same words each
                # time, so that it is shown once; a run of its own gives its figures
                found = (
                    f"more than {100.0 * WARN_ERROR:g} % of its range"
                    if in_pieces()
                    else f"up to {dev:.4g} m, {100.0 * dev / span:.3g} % of its {span:.4g} m range over the drive"
                )
                need = (
                    f"elements of up to {spacing / covered * h:.3g} s"
                    if in_pieces()
                    else f"about {math.ceil((tt.size - 1) * covered / spacing)} elements"
                )
                warnings.warn(
                    f"road: profile samples up to {spacing:.4g} m apart are finer than the mesh (an element of up to "
                    f"{h:.4g} s covers up to {covered:.4g} m at this speed), and the profile departs from its line "
                    f"through the nodes by {found}: the elements see it at their nodes and Gauss points only; {need} "
                    "cover a sample spacing each",
                    CoarseMeshWarning,
                    stacklevel=stacklevel + 1,
                )

    def _unseen_detail(self, s: FloatArray) -> tuple[float, float] | None:
        """Where elements longer than the sample spacing drive the contact over the positions
        ``s`` (m, the nodes'): the largest departure of the measured profile's samples in
        ``(s[0], s[-1])`` from the straight lines through its heights at the nodes, and the
        profile's range there, when that departure exceeds
        :data:`~tractor_fem.diagnostics.WARN_ERROR` of the range (detail shorter than the
        elements: a 3 mm spike of 5 cm under 15 mm elements is 100 %, and the run shows none
        of it); else None. The events of the profile are judged by :meth:`check_mesh`."""
        sampled = [p for p in _flatten(self.profile) if isinstance(p, SampledProfile) and p.checks_spacing]
        lo, hi = float(np.min(s)), float(np.max(s))
        at = [
            p.distance[int(np.searchsorted(p.distance, lo, "right")) : int(np.searchsorted(p.distance, hi, "left"))]
            for p in sampled
        ]
        samples = np.concatenate(at) if at else np.zeros(0)
        if samples.size == 0:
            return None

        def height(x: FloatArray) -> FloatArray:
            total: FloatArray = np.sum([p.height(x) for p in sampled], axis=0)
            return total

        order = np.argsort(s, kind="stable")
        line = np.interp(samples, s[order], height(s)[order])
        at_samples = height(samples)
        dev = float(np.max(np.abs(at_samples - line)))
        span = float(max(np.max(at_samples), np.max(line)) - min(np.min(at_samples), np.min(line)))
        return (dev, span) if span > 0.0 and dev > WARN_ERROR * span else None

    def _unmet(self, event: _Event, label: str, t0: float, t1: float, p0: float, p1: float) -> str | None:
        """The :class:`~tractor_fem.errors.ExcitationWarning` of :meth:`check_mesh` when the
        contact, at ``p0`` and ``p1`` (m) at the times ``t0`` and ``t1`` (s), has not reached
        ``event`` by ``t1`` or has passed it before ``t0``; None when it meets it."""
        base = self.start - self.offset
        if p1 <= event.at:
            when = self.speed.time_at(event.at - base)
            reach = f"it reaches it at t = {when:.6g} s" if math.isfinite(when) else "its speed history ends first"
            return (
                f"{label}: the contact has not reached {event._name} by the last node t = {t1:.6g} s ({reach}): "
                "its input is constant over the mesh"
            )
        if p0 >= event.at + event._span:
            left = self.speed.time_at(event.at + event._span - base)
            gone = f"it left it at t = {left:.6g} s" if math.isfinite(left) else "before its speed history begins"
            return (
                f"{label}: the contact has passed {event._name} before the first node t = {t0:.6g} s ({gone}): "
                "its input is constant over the mesh"
            )
        return None

    def check_reach(
        self, t_span: tuple[float, float], label: str, *, measured_from: float | None = None, stacklevel: int = 2
    ) -> None:
        """The :class:`~tractor_fem.errors.ExcitationWarning` of :meth:`check_mesh` alone, for a
        run over ``t_span`` (s) solved in pieces (:func:`~tractor_fem._pieces.pieces`), whose
        own checks leave it to the caller: each piece's verdict would be its own, not the run's.
        With ``measured_from`` (s), the start of what the run measures (after a warm-up), also an
        event that the contact leaves before it: it is solved but in no measured value.
        ``stacklevel`` as ``warnings.warn`` would take it here."""
        t0, t1 = (float(x) for x in t_span)
        p0, p1 = (float(x) for x in self.position(np.array([t0, t1])))
        base = self.start - self.offset
        p_measured = None if measured_from is None else float(self.position(np.array([float(measured_from)]))[0])
        for event in (p for p in _flatten(self.profile) if isinstance(p, _Event)):
            unmet = self._unmet(event, label, t0, t1, p0, p1)
            if unmet is None and p_measured is not None and p_measured >= event.at + event._span:
                left = self.speed.time_at(event.at + event._span - base)
                unmet = (
                    f"{label}: the contact crosses {event._name} during the warm-up (it leaves it at t = {left:.6g} s, "
                    f"the measurement starts at t = {measured_from:.6g} s): it is in no measured value; give a shorter "
                    "warmup, or place the event later on the road"
                )
            if unmet is not None:
                warnings.warn(unmet, ExcitationWarning, stacklevel=stacklevel)

    def content_errors(self, t_span: tuple[float, float], h: float, order: int) -> list[tuple[str, float, float, float]]:
        """The periodic content of the profile (:attr:`Profile.content`) that elements of degree
        ``order`` and of up to ``h`` s carry with a predicted relative error above
        :data:`~tractor_fem.diagnostics.WARN_ERROR` over ``t_span`` (s), at the highest speed
        there: ``(what, f, error, h_needed)`` per part, ``f`` (Hz) its highest frequency at the
        contact, ``error`` :func:`~tractor_fem.diagnostics.input_error` and ``h_needed`` (s) the
        element length that brings it under :data:`~tractor_fem.diagnostics.TARGET_ERROR`."""
        t0, t1 = (float(x) for x in t_span)
        top = self.speed.top(t0, t1)
        out = []
        for what, n in self.profile.content:
            f = n * top
            error = input_error(2.0 * math.pi * f * h, order)
            if error > WARN_ERROR:
                out.append((what, f, error, input_omega_h(TARGET_ERROR, order) / (2.0 * math.pi * f)))
        return out

    def check_mesh(self, t: FloatArray, label: str, *, order: int | None = None, stacklevel: int = 2) -> None:
        """Warn about the deterministic events of the profile (bumps, potholes, ramps, steps)
        that the time nodes ``t`` (s, 1-D, increasing: not checked) of a run do not resolve under
        this contact; ``label`` names the input in the warnings (``"ground"``, ``"ground[1]"``):

        - :class:`~tractor_fem.errors.ExcitationWarning` when the contact reaches an event only
          after ``t[-1]``, or has passed it before ``t[0]``: its input does not change on the mesh;
        - :class:`~tractor_fem.errors.CoarseMeshWarning` when the time the contact takes to cross
          an event (a step: its rise; a :class:`Trapezoid`: each edge) is shorter than 4 elements
          of the mesh there, ``h`` being the longest element the crossing overlaps: the nodes
          then sample it too coarsely. The elements integrate the event exactly (its
          :meth:`kinks`), so x and v at the nodes take it in whole, but the accelerations and
          the input at the nodes are samples: a 2 ms bump between the nodes of 5 ms elements
          shows 8 % of its peak acceleration there. A crossing that overlaps more than
          ``_SCAN_LIMIT`` elements is taken as resolved without reading their lengths.

        - with ``order`` (the degree of the elements), a :class:`~tractor_fem.errors.CoarseMeshWarning`
          for each harmonic part whose frequency at the contact the elements carry with a
          predicted error above 1 % (:meth:`content_errors`, from the longest element and the
          highest speed over the mesh). Not in a piece of a longer run
          (:func:`~tractor_fem._pieces.pieces`): its caller judges the run once.

        Measured profiles are not checked here (see :meth:`check_spacing`). The cost is
        O(number of events) plus two binary searches in ``t`` per event, and one pass over ``t``
        for a profile with periodic content. ``stacklevel`` as ``warnings.warn`` would take it
        here."""
        if not isinstance(label, str):
            raise TypeError(f"label: expected a str, got {type(label).__name__}")
        tt = np.asarray(t, dtype=np.float64)
        if tt.ndim != 1 or tt.size < 2:
            raise ValueError(f"t: expected a 1-D array of at least 2 node times, got shape {tt.shape}")
        if order is not None and self.profile.content and not in_pieces():
            h = float(np.max(np.diff(tt)))
            for what, f, error, need in self.content_errors((float(tt[0]), float(tt[-1])), h, order):
                warnings.warn(
                    f"{label}: the road's {what} reaches {f:.4g} Hz at the contact: elements of degree {order} of up to "
                    f"h = {h:.3g} s (omega h = {2.0 * math.pi * f * h:.3g}) carry it with predicted relative error "
                    f"{error:.3g}; about h <= {need:.3g} s ({math.ceil((float(tt[-1]) - float(tt[0])) / need)} elements "
                    f"over the mesh) bring it under {TARGET_ERROR:g}",
                    CoarseMeshWarning,
                    stacklevel=stacklevel,
                )
        events = [p for p in _flatten(self.profile) if isinstance(p, _Event)]
        if not events:
            return
        t0, t1 = float(tt[0]), float(tt[-1])
        p0, p1 = (float(x) for x in self.position(np.array([t0, t1])))
        base = self.start - self.offset
        for event in events:
            unmet = self._unmet(event, label, t0, t1, p0, p1)
            if unmet is not None:
                if not in_pieces():  # a piece of a longer run: its caller judges the whole run (check_reach)
                    warnings.warn(unmet, ExcitationWarning, stacklevel=stacklevel)
                continue
            for part, start, length in event._parts():
                t_in, t_out = _crossing_time(self.speed, start - base), _crossing_time(self.speed, start + length - base)
                if t_out <= t0 or t_in >= t1:
                    continue  # crossed outside the mesh
                # the elements i0 .. i1 - 1 overlap the crossing [t_in, t_out] within the mesh
                i0 = int(np.searchsorted(tt, max(t_in, t0), side="right")) - 1
                i0 = min(max(i0, 0), tt.size - 2)
                i1 = max(int(np.searchsorted(tt, min(t_out, t1), side="left")), i0 + 1)
                if i1 - i0 > _SCAN_LIMIT:
                    continue
                h = float(np.max(np.diff(tt[i0 : i1 + 1])))
                duration = t_out - t_in
                if duration < _ELEMENTS_PER_EVENT * h * (1.0 - 1e-9):  # not for rounding at exactly 4
                    warnings.warn(
                        f"{label}: {part} lasts {duration:.3g} s at the contact, less than {_ELEMENTS_PER_EVENT} "
                        f"elements of h = {h:.3g} s there: the nodes sample it too coarsely (the elements integrate it "
                        "exactly, so x and v at the nodes take it in whole, but the accelerations and the input there "
                        "may miss its peak); use more elements "
                        f"(h <= {duration / _ELEMENTS_PER_EVENT:.3g} s where it is crossed)",
                        CoarseMeshWarning,
                        stacklevel=stacklevel,
                    )

    # ---- ISO 8608 information --------------------------------------------------------------
    def _random(self) -> RandomProfile:
        prof = self.profile
        if isinstance(prof, SumProfile):
            rnd = [p for p in prof.parts if isinstance(p, RandomProfile)]
            if len(rnd) == 1:
                return rnd[0]
        if isinstance(prof, RandomProfile):
            return prof
        raise ValueError("road: not an ISO 8608 random profile (it has no target PSD)")

    def spectral_part(self) -> RandomProfile:
        """The random profile a frequency-domain computation takes (:meth:`_random`), warning
        (:class:`~tractor_fem.errors.ExcitationWarning`) when the road has other parts, which a
        spectrum leaves out (a bump on the random road)."""
        rnd = self._random()
        others = [type(part).__name__ for part in getattr(self.profile, "parts", ()) if part is not rnd]
        if others:
            warn_at_caller(
                f"road: a spectrum takes the road's random profile only and leaves out its {', '.join(others)} "
                "(a time-domain solve drives the whole road)",
                ExcitationWarning,
            )
        return rnd

    def psd(self, n: Any) -> FloatArray:
        """The target ``G_d(n)`` (m^3) of an ISO 8608 road at ``n`` cycles/m (0 outside its band)."""
        return self._random().psd(n)

    def temporal_psd(self, f: Any) -> FloatArray:
        """``S_z(f) = G_d(f / V) / V`` (m^2/Hz, one-sided) at ``f`` Hz; constant speed only."""
        if not isinstance(self.speed, ConstantSpeed):
            raise TypeError("speed: a temporal PSD needs a constant speed")
        v = self.speed.value
        ff = as_vector("f", np.atleast_1d(np.asarray(f, dtype=np.float64)))
        out: FloatArray = self._random().psd(ff / v) / v
        return out

    @property
    def band(self) -> tuple[float, float]:
        """``(n_min, n_max)`` (cycles/m) of an ISO 8608 road."""
        return self._random().band

    @property
    def road_class(self) -> str | None:
        """The ISO 8608 class letter (None for a user-given ``G_d(n0)``)."""
        return self._random().road_class

    @property
    def class_limits(self) -> tuple[float, float, float]:
        """``(lower, mean, upper)`` of ``G_d(n0)`` (m^3) of the road's class."""
        letter = self.road_class
        if letter is None:
            raise ValueError("road: a user-given G_d(n0) has no class limits")
        return ISO8608_CLASSES[letter]


def delayed(road: Road, distance: float) -> Road:
    """``road`` under a contact ``distance`` m behind (``road.at_offset(distance)``)."""
    if not isinstance(road, Road):
        raise TypeError(f"road: expected a Road, got {type(road).__name__}")
    return road.at_offset(distance)


def contact_inputs(road: Any, offsets: Any) -> list[Any]:
    """The ground inputs of contacts ``offsets`` m behind ``road``'s contact, one per offset:
    ``road`` itself at offset 0, ``road.at_offset(offset)`` otherwise (a :class:`Road` or any
    input with ``at_offset``). ``contact_inputs(front, (0, wheelbase))`` is a front and a rear axle."""
    return [road if o == 0.0 else road.at_offset(float(o)) for o in np.atleast_1d(np.asarray(offsets, dtype=np.float64))]
