"""Ride comfort and whole-body vibration exposure: ISO 2631-1 frequency weightings, the metrics of
a weighted acceleration, streaming accumulation over a working day, and the daily exposure of
Directive 2002/44/EC.

Units: acceleration in m/s^2 (rad/s^2 for the rotational weighting We), time in s, frequency in
Hz, VDV in m/s^1.75, power spectral densities one-sided in (m/s^2)^2/Hz.

Sources
-------
- ISO 2631-1:1997, Annex A (Table A.2: parameters of the transfer functions), Tables 3 and 4
  (weighting factors at one-third-octave centres), 6.3.1 (running r.m.s., Eq. 2 linear and Eq. 3
  exponential integration, MTVV Eq. 4), 6.3.2 (VDV, Eq. 5), 6.2.1 (crest factor 9), 6.3.3
  (ratios 1.5 and 1.75), 6.5 (vector sum, Eq. 10), 7.2 (k factors for health: 1.4, 1.4, 1),
  Annex C (comfort reactions).
- ISO 2631-4:2001, Table A.1 (Wb).
- ISO 8041:2005, Table of weighting parameters (the same parameters; it gives the exact value
  Q1 = Q2 = 1/sqrt(2) where ISO 2631-4 rounds to 0.71, and the gain K = 1.024 of Wb).
- Directive 2002/44/EC, Article 3(2): whole-body action value A(8) = 0.5 m/s^2 (VDV 9.1
  m/s^1.75), limit value A(8) = 1.15 m/s^2 (VDV 21 m/s^1.75).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from ._validation import as_count, as_float, as_real_array, as_vector
from .errors import TractorFemWarning, warn_at_caller

__all__ = [
    "DEFAULT_DIGITAL_RTOL",
    "DIRECTIVE_FACTORS",
    "MAX_EXPOSURE_TIME",
    "CoarseSamplingWarning",
    "DailyExposure",
    "DigitalWeighting",
    "ExposureLimits",
    "MetricAccumulator",
    "RideMetrics",
    "Weighting",
    "WeightingFilter",
    "combined_exposure",
    "comfort_reactions",
    "daily_exposure",
    "digital_at_step",
    "digital_error",
    "directive_factor",
    "ride_metrics",
    "rms_from_psd",
    "running_rms",
    "vector_sum",
    "weight_psd",
    "weighting",
    "weighting_names",
]


def _signal() -> Any:
    """``scipy.signal``, imported where a filter is first built or run: the import takes most of
    ``import tractor_fem`` (2.2 of 2.5 s, ``python -X importtime``), and only ride comfort needs it."""
    from scipy import signal  # type: ignore[import-untyped, unused-ignore]

    return signal


FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]

#: Default accuracy asked of the digital weighting filter: the largest relative magnitude
#: deviation from the analog weighting over [f1/2, f2]. 5 % is under half the +-1 dB
#: (+12 %/-11 %) of ISO 8041's pass-band tolerance.
DEFAULT_DIGITAL_RTOL = 0.05

_SQRT2 = math.sqrt(2.0)


class CoarseSamplingWarning(TractorFemWarning):
    """The sampling rate is too low for the digital weighting filter to follow the analog
    weighting within the requested accuracy over the weighting's band."""


# --------------------------------------------------------------------------------------------
# Frequency weightings
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Weighting:
    """An ISO 2631 frequency weighting as a product of analog stages (s = i 2 pi f, w = 2 pi f):

    - band limiting high-pass ``1 / (1 + sqrt(2) w1/s + (w1/s)^2)`` and low-pass
      ``1 / (1 + sqrt(2) s/w2 + (s/w2)^2)`` (2nd-order Butterworth, Q1 = Q2 = 1/sqrt(2));
    - acceleration-velocity transition ``(1 + s/w3) / (1 + s/(Q4 w4) + (s/w4)^2)``
      (``f3 = None``: numerator 1, as for Wf; ``f4 = None``: stage absent, as for Wj);
    - upward step ``(1 + s/(Q5 w5) + (s/w5)^2) / (1 + s/(Q6 w6) + (s/w6)^2) * (w5/w6)^2``
      (``f5 = None``: stage absent, as for Wd, Wc, We);
    - a constant gain ``gain`` (1.024 for Wb, 1 otherwise).

    Frequencies in Hz. ``response(f)`` is the complex, dimensionless H(i 2 pi f) (for the
    rotational We: rad/s^2 in, weighted rad/s^2 out).
    """

    name: str
    f1: float
    f2: float
    f3: float | None
    f4: float | None
    q4: float | None
    f5: float | None
    q5: float | None
    f6: float | None
    q6: float | None
    gain: float = 1.0
    description: str = ""

    def __post_init__(self) -> None:
        """Checks a weighting made by hand (each field named): frequencies and Q factors finite
        and > 0, the band ``f1 < f2``, and each optional stage given whole."""
        if not isinstance(self.name, str):
            raise TypeError(f"name: expected a str, got {type(self.name).__name__}")
        for key in ("f1", "f2", "gain"):
            object.__setattr__(self, key, as_float(key, getattr(self, key), positive=True))
        if not self.f1 < self.f2:
            raise ValueError(f"f1: the band's lower limit {self.f1:g} Hz must lie below f2 = {self.f2:g} Hz")
        stages = (("f4", ("q4",), ("f3",)), ("f5", ("q5", "f6", "q6"), ()))
        for key, needed, optional in stages:
            given = getattr(self, key) is not None
            for part in (key, *needed, *optional):
                value = getattr(self, part)
                if value is not None:
                    if not given:
                        raise ValueError(f"{part}: given without {key}, the stage it belongs to")
                    object.__setattr__(self, part, as_float(part, value, positive=True))
                elif given and part != key and part not in optional:
                    raise ValueError(f"{part}: the stage of {key} = {getattr(self, key):g} needs it")

    def _stages(self) -> list[tuple[ComplexArray, ComplexArray, float, float]]:
        """The analog stages as (zeros, poles, gain, characteristic frequency in Hz), s in rad/s."""
        out: list[tuple[ComplexArray, ComplexArray, float, float]] = []
        w1 = 2.0 * math.pi * self.f1
        w2 = 2.0 * math.pi * self.f2
        butter: ComplexArray = np.array([-1.0 + 1.0j, -1.0 - 1.0j], dtype=np.complex128) / _SQRT2
        # high-pass s^2 / (s^2 + sqrt2 w1 s + w1^2)
        out.append((np.zeros(2, dtype=np.complex128), (w1 * butter).astype(np.complex128), 1.0, self.f1))
        # low-pass w2^2 / (s^2 + sqrt2 w2 s + w2^2)
        out.append((np.zeros(0, dtype=np.complex128), (w2 * butter).astype(np.complex128), w2 * w2, self.f2))
        if self.f4 is not None:
            assert self.q4 is not None
            w4 = 2.0 * math.pi * self.f4
            poles = np.roots([1.0, w4 / self.q4, w4 * w4]).astype(complex)
            if self.f3 is None:
                out.append((np.zeros(0, dtype=complex), poles, w4 * w4, self.f4))
            else:
                w3 = 2.0 * math.pi * self.f3
                out.append((np.array([-w3], dtype=complex), poles, w4 * w4 / w3, self.f4))
        if self.f5 is not None:
            assert self.q5 is not None and self.f6 is not None and self.q6 is not None
            w5 = 2.0 * math.pi * self.f5
            w6 = 2.0 * math.pi * self.f6
            zeros = np.roots([1.0, w5 / self.q5, w5 * w5]).astype(complex)
            poles = np.roots([1.0, w6 / self.q6, w6 * w6]).astype(complex)
            out.append((zeros, poles, 1.0, math.sqrt(self.f5 * self.f6)))
        return out

    def analog_zpk(self) -> tuple[ComplexArray, ComplexArray, float]:
        """Zeros, poles (rad/s) and gain of the analog transfer function H(s)."""
        z = [s[0] for s in self._stages()]
        p = [s[1] for s in self._stages()]
        k = self.gain * math.prod(s[2] for s in self._stages())
        return np.concatenate(z), np.concatenate(p), float(k)

    def analog_ba(self) -> tuple[FloatArray, FloatArray]:
        """Numerator and denominator polynomials of H(s) in s (rad/s), highest power first."""
        z, p, k = self.analog_zpk()
        b, a = _signal().zpk2tf(z, p, k)
        return np.real(b).astype(np.float64), np.real(a).astype(np.float64)

    def response(self, f: Any) -> ComplexArray:
        """The complex analog response H(i 2 pi f) at the frequencies ``f`` (Hz, >= 0)."""
        fa = as_real_array("f", f, "frequencies in Hz")
        if not np.all(np.isfinite(fa)) or np.any(fa < 0):
            raise ValueError("f: frequencies must be finite and >= 0")
        s = 2j * math.pi * fa
        h = np.full(fa.shape, self.gain, dtype=complex)
        for z, p, k, _ in self._stages():
            num = np.ones(fa.shape, dtype=complex)
            for zz in z:
                num = num * (s - zz)
            den = np.ones(fa.shape, dtype=complex)
            for pp in p:
                den = den * (s - pp)
            h = h * k * num / den
        return h

    def magnitude(self, f: Any) -> FloatArray:
        """|H(i 2 pi f)| at the frequencies ``f`` (Hz)."""
        return np.abs(self.response(f)).astype(np.float64)

    @property
    def band(self) -> tuple[float, float]:
        """The band [f1/2, f2] (Hz) over which the digital filter's error is stated."""
        return 0.5 * self.f1, self.f2

    def digital(self, fs: float, *, rtol: float = DEFAULT_DIGITAL_RTOL) -> DigitalWeighting:
        """The digital filter at sampling rate ``fs`` (Hz); see :class:`DigitalWeighting`."""
        return DigitalWeighting.design(self, fs, rtol=rtol)


def _w(
    name: str,
    f1: float,
    f2: float,
    f3: float | None,
    f4: float | None,
    q4: float | None,
    f5: float | None,
    q5: float | None,
    f6: float | None,
    q6: float | None,
    *,
    gain: float = 1.0,
    description: str,
) -> Weighting:
    return Weighting(name, f1, f2, f3, f4, q4, f5, q5, f6, q6, gain=gain, description=description)


_WEIGHTINGS: dict[str, Weighting] = {
    # name: f1, f2, f3, f4, Q4, f5, Q5, f6, Q6 (ISO 2631-1 Table A.2; ISO 2631-4 Table A.1)
    "Wk": _w("Wk", 0.4, 100.0, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91, description="vertical z (seat, feet, recumbent)"),
    "Wd": _w("Wd", 0.4, 100.0, 2.0, 2.0, 0.63, None, None, None, None, description="horizontal x, y"),
    "Wf": _w("Wf", 0.08, 0.63, None, 0.25, 0.86, 0.0625, 0.80, 0.10, 0.80, description="motion sickness, vertical"),
    "Wc": _w("Wc", 0.4, 100.0, 8.0, 8.0, 0.63, None, None, None, None, description="seat-back x"),
    "We": _w("We", 0.4, 100.0, 1.0, 1.0, 0.63, None, None, None, None, description="rotational (rad/s^2), seat"),
    "Wj": _w("Wj", 0.4, 100.0, None, None, None, 3.75, 0.91, 5.32, 0.91, description="vertical, recumbent head"),
    "Wb": _w(
        "Wb", 0.4, 100.0, 16.0, 16.0, 0.55, 2.5, 0.90, 4.0, 0.95, gain=1.024, description="vertical z (ISO 2631-4, BS 6841)"
    ),
}


def weighting_names() -> tuple[str, ...]:
    """The names accepted by :func:`weighting`."""
    return tuple(_WEIGHTINGS)


def weighting(name: str) -> Weighting:
    """The frequency weighting called ``name`` (Wk, Wd, Wf, Wc, We, Wj of ISO 2631-1; Wb of
    ISO 2631-4).

    Parameters (ISO 2631-1:1997 Table A.2, ISO 2631-4:2001 Table A.1, identical in
    ISO 8041:2005):

    ====  =====  =====  =====  =====  ====  ======  ====  =====  ====  =====
    name  f1     f2     f3     f4     Q4    f5      Q5    f6     Q6    gain
    ====  =====  =====  =====  =====  ====  ======  ====  =====  ====  =====
    Wk    0.4    100    12.5   12.5   0.63  2.37    0.91  3.35   0.91  1
    Wd    0.4    100    2.0    2.0    0.63  -       -     -      -     1
    Wf    0.08   0.63   -      0.25   0.86  0.0625  0.80  0.10   0.80  1
    Wc    0.4    100    8.0    8.0    0.63  -       -     -      -     1
    We    0.4    100    1.0    1.0    0.63  -       -     -      -     1
    Wj    0.4    100    -      -      -     3.75    0.91  5.32   0.91  1
    Wb    0.4    100    16     16     0.55  2.5     0.90  4.0    0.95  1.024
    ====  =====  =====  =====  =====  ====  ======  ====  =====  ====  =====

    "-" marks an absent stage (f3 = infinity for Wf: the a-v transition has no zero; Wj has no
    a-v transition). Wf is the only weighting with other band limits (0.08-0.63 Hz, motion
    sickness); the rotational We and the recumbent-head Wj use the same 0.4-100 Hz band as Wk
    and Wd in ISO 2631-1 Table A.2 and ISO 8041.
    """
    if not isinstance(name, str):
        raise TypeError(f"name: expected a weighting name (str), got {type(name).__name__}")
    try:
        return _WEIGHTINGS[name]
    except KeyError:
        raise ValueError(f"name: unknown weighting {name!r}; known: {', '.join(_WEIGHTINGS)}") from None


def as_weighting(name: str, value: Any) -> Weighting:
    if isinstance(value, Weighting):
        return value
    if isinstance(value, str):
        try:
            return weighting(value)
        except ValueError:
            raise ValueError(f"{name}: unknown weighting {value!r}; known: {', '.join(_WEIGHTINGS)}") from None
    raise TypeError(f"{name}: expected a Weighting or a weighting name, got {type(value).__name__}")


# --------------------------------------------------------------------------------------------
# Digital filter
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DigitalWeighting:
    """A weighting as a digital filter at sampling rate ``fs`` (Hz), second-order sections.

    Each analog stage goes through the bilinear transform pre-warped at its own characteristic
    frequency (f1, f2, f4, sqrt(f5 f6)), so each stage is exact there. The remaining error is
    the frequency warping ``tan(pi f/fs)``: the largest relative magnitude deviation from the
    analog weighting over [f1/2, f2] is ``c / N^2`` with ``N = fs / f2`` samples per cycle at
    f2 and c = 3.3 (Wk, Wd, Wc, We), 3.2 (Wb), 0.70 (Wj), 5.7 (Wf) for N >= 10 (measured by
    :func:`digital_error` on 2000 log-spaced frequencies for N = 5 ... 80). Wk: 3.3 % at
    fs = 1 kHz, 0.82 % at 2 kHz, 0.20 % at 4 kHz; 1 % needs N >= 18.1 (fs >= 1.81 kHz), 5 %
    N >= 8.1. Wf (f2 = 0.63 Hz): 1 % needs fs >= 15.1 Hz.

    ``max_relative_error`` is that figure for this ``fs``; ``design`` warns
    (:class:`CoarseSamplingWarning`) when it exceeds ``rtol`` and refuses ``fs <= 2 f2``.
    """

    weighting: Weighting
    fs: float
    sos: FloatArray
    max_relative_error: float

    @classmethod
    def design(cls, w: Weighting, fs: float, *, rtol: float = DEFAULT_DIGITAL_RTOL) -> DigitalWeighting:
        fs = as_float("fs", fs, positive=True)
        return cls._design(w, fs, rtol, f"fs: {fs:g} Hz")

    @classmethod
    def _design(cls, w: Weighting, fs: float, rtol: float, rate: str) -> DigitalWeighting:
        """:meth:`design` at the checked rate ``fs``; ``rate`` opens the error and the warning
        about it (at the caller's line), naming the argument the caller gave (``"fs: 500 Hz"``)."""
        rtol = as_float("rtol", rtol, positive=True)
        if fs <= 2.0 * w.f2:
            raise ValueError(f"{rate} is at or below twice the upper band limit f2 = {w.f2:g} Hz of {w.name}")
        with np.errstate(all="ignore"):
            sos, err = _sos_and_error(w, fs)
        if not math.isfinite(err):
            # the poles within rounding of z = 1: the filter's response is not even finite
            advice = digital_rate_advice(w, fs, rtol)
            raise ValueError(f"{rate}: the digital {w.name}'s response is not finite in float64 at this rate; {advice}")
        if err > rtol:
            n_have = fs / w.f2
            if _finer_helps(w, fs, err):
                n_need = n_have * math.sqrt(err / rtol)  # the error falls as 1 / N^2
                advice = f"rtol {100 * rtol:g} % needs about {n_need:.3g} samples per cycle, fs >= {n_need * w.f2:.4g} Hz"
            else:
                advice = f"rtol {100 * rtol:g} %: {digital_rate_advice(w, fs, rtol)}"
            warn_at_caller(
                f"{rate} gives {n_have:.3g} samples per cycle at f2 = {w.f2:g} Hz; the digital {w.name} deviates "
                f"from the analog weighting by up to {100 * err:.3g} % over [{w.band[0]:g}, {w.band[1]:g}] Hz "
                f"({advice})",
                CoarseSamplingWarning,
            )
        sos.setflags(write=False)
        return cls(w, fs, sos, err)

    def frequency_response(self, f: Any) -> ComplexArray:
        """The digital filter's complex response at ``f`` (Hz), for comparison with the analog."""
        fa = np.atleast_1d(np.asarray(f, dtype=np.float64))
        _, h = _signal().sosfreqz(np.array(self.sos), worN=fa, fs=self.fs)
        return np.asarray(h, dtype=np.complex128)

    def apply(self, x: Any) -> FloatArray:
        """The weighted history of the samples ``x`` (starting from rest)."""
        arr = as_vector("x", x)
        if arr.size == 0:
            return np.zeros(0)
        return np.asarray(_signal().sosfilt(np.array(self.sos), arr), dtype=np.float64)  # sosfilt needs a writable sos

    def stream(self) -> WeightingFilter:
        """A stateful filter for feeding a history in consecutive chunks."""
        return WeightingFilter(self)


def _design_sos(w: Weighting, fs: float) -> FloatArray:
    sections = []
    for z, p, k, fc in w._stages():
        wp = 2.0 * math.pi * fc
        fs_warped = wp / (2.0 * math.tan(wp / (2.0 * fs)))  # bilinear with s = 2 fs' (z-1)/(z+1), exact at fc
        zd, pd, kd = _signal().bilinear_zpk(z, p, k, fs_warped)
        sections.append(_signal().zpk2sos(zd, pd, kd))
    sos = np.ascontiguousarray(np.vstack(sections), dtype=np.float64)
    sos[0, :3] *= w.gain
    return sos


def digital_error(w: Weighting | str, fs: float, *, sos: FloatArray | None = None, n: int = 2000) -> float:
    """The largest relative magnitude deviation ``max | |H_d| / |H_a| - 1 |`` of the digital
    weighting at ``fs`` (Hz) from the analog one over [f1/2, f2], on ``n`` log-spaced frequencies."""
    ww = as_weighting("w", w)
    fs = as_float("fs", fs, positive=True)
    n = as_count("n", n, minimum=2)
    if sos is None:
        if fs <= 2.0 * ww.f2:
            raise ValueError(f"fs: {fs:g} Hz is at or below twice f2 = {ww.f2:g} Hz of {ww.name}")
        sos = _design_sos(ww, fs)
    f = np.geomspace(ww.band[0], ww.band[1], n)
    _, hd = _signal().sosfreqz(sos, worN=f, fs=fs)
    ha = ww.response(f)
    return float(np.max(np.abs(np.abs(hd) / np.abs(ha) - 1.0)))


def digital_rate_advice(w: Weighting | str, fs: float, rtol: float) -> str:
    """What to do about a rate ``fs`` (Hz) whose digital weighting deviates by more than
    ``rtol`` (:func:`digital_error`): a coarse rate errs by the bilinear warping, ``~ (f2 /
    fs)^2``, so a finer one helps; a very fine one puts the filter's poles within rounding of
    ``z = 1`` (the error grows with ``fs``: 0.39 for Wk at 1e8 Hz), so a coarser one does."""
    ww = as_weighting("w", w)
    with np.errstate(all="ignore"):
        err = _error_or_inf(ww, fs)
        if math.isfinite(err) and _finer_helps(ww, fs, err):
            return f"use about {fs * math.sqrt(err / rtol):.4g} or more"
        coarser = fs
        while coarser > 4.0 * ww.f2:
            coarser /= 10.0
            if coarser > 2.0 * ww.f2 and _error_or_inf(ww, coarser) <= 0.5 * rtol:
                return (
                    f"the rate is so fine that the filter's poles lie within rounding of z = 1 (its error grows with "
                    f"the rate); use about {coarser:.4g} or fewer"
                )
    return "no rate of this weighting's digital filter meets it; loosen the tolerance"


def _sos_and_error(w: Weighting, fs: float) -> tuple[FloatArray, float]:
    """The digital filter at ``fs`` and its :func:`digital_error`, infinite where the filter or
    its error is not finite."""
    sos = _design_sos(w, fs)
    if not bool(np.all(np.isfinite(sos))):
        return sos, math.inf
    err = digital_error(w, fs, sos=sos)
    return sos, err if math.isfinite(err) else math.inf


def _error_or_inf(w: Weighting, fs: float) -> float:
    """:func:`digital_error` at ``fs``, infinite where the filter or its error is not finite."""
    return _sos_and_error(w, fs)[1]


def _finer_helps(w: Weighting, fs: float, err: float) -> bool:
    """Whether ``fs`` is coarse (the error ``err`` falls with a finer rate, as the bilinear
    warping's ``(f2 / fs)^2``), not so fine that rounding near ``z = 1`` makes the error."""
    with np.errstate(all="ignore"):  # coarse: a quarter at twice the rate; saturated near 1, rounding decides
        return _error_or_inf(w, 2.0 * fs) < 0.5 * err


def digital_at_step(w: Weighting, dt: float, rtol: float = DEFAULT_DIGITAL_RTOL) -> DigitalWeighting:
    """``w.digital(1 / dt)``, its refusal of a too coarse rate and its warning of a coarse one
    naming ``dt`` (the argument the caller gave), not the design's ``fs``."""
    dt = as_float("dt", dt, positive=True)
    fs = 1.0 / dt
    if not math.isfinite(fs):
        raise ValueError(f"dt: {dt:g} s is too small for a sampling rate 1/dt in float64")
    return DigitalWeighting._design(w, fs, rtol, f"dt: {dt:g} s, fs = 1/dt = {fs:g} Hz")


class WeightingFilter:
    """A digital weighting that keeps its state (``sosfilt`` zi) between calls, so that a history
    fed in consecutive chunks gives the same output as one call (to rounding)."""

    def __init__(self, digital: DigitalWeighting) -> None:
        self.digital = digital
        self._sos = np.array(digital.sos)  # sosfilt needs a writable sos
        self._zi = np.zeros((digital.sos.shape[0], 2))

    def process(self, chunk: Any) -> FloatArray:
        """The weighted samples of the next ``chunk``."""
        x = as_vector("chunk", chunk)
        if x.size == 0:
            return np.zeros(0)
        y, self._zi = _signal().sosfilt(self._sos, x, zi=self._zi)
        return np.asarray(y, dtype=np.float64)

    def reset(self) -> None:
        """Back to rest."""
        self._zi[:] = 0.0


# --------------------------------------------------------------------------------------------
# Frequency domain
# --------------------------------------------------------------------------------------------


def weight_psd(f: Any, psd: Any, w: Weighting | str) -> FloatArray:
    """The weighted spectrum ``|W(f)|^2 psd(f)`` (one-sided PSD in (m/s^2)^2/Hz at ``f`` in Hz)."""
    ww = as_weighting("w", w)
    fa = as_vector("f", f)
    p = as_vector("psd", psd)
    if p.shape != fa.shape:
        raise ValueError(f"psd: expected shape {fa.shape} like f, got {p.shape}")
    if np.any(fa < 0):
        raise ValueError("f: frequencies must be >= 0")
    if np.any(p < 0):
        raise ValueError("psd: values must be >= 0")
    return (ww.magnitude(fa) ** 2 * p).astype(np.float64)


def rms_from_psd(f: Any, psd: Any, w: Weighting | str | None = None) -> float:
    """r.m.s. ``sqrt(int |W|^2 psd df)`` by the trapezoidal rule (unweighted when ``w`` is None)."""
    fa = as_vector("f", f)
    if fa.size < 2 or np.any(np.diff(fa) <= 0):
        raise ValueError("f: expected at least 2 increasing frequencies")
    p = weight_psd(fa, psd, w) if w is not None else as_vector("psd", psd)
    if p.shape != fa.shape:
        raise ValueError(f"psd: expected shape {fa.shape} like f, got {p.shape}")
    if fa[0] < 0:
        raise ValueError("f: frequencies must be >= 0")
    if np.any(p < 0):
        raise ValueError("psd: values must be >= 0")
    return float(math.sqrt(float(np.trapezoid(p, fa))))


# --------------------------------------------------------------------------------------------
# Metrics
# --------------------------------------------------------------------------------------------

#: ISO 2631-1 Annex C comfort reactions: (lower, upper, reaction), a_w in m/s^2; bands overlap.
COMFORT_BANDS: tuple[tuple[float, float, str], ...] = (
    (0.0, 0.315, "not uncomfortable"),
    (0.315, 0.63, "a little uncomfortable"),
    (0.5, 1.0, "fairly uncomfortable"),
    (0.8, 1.6, "uncomfortable"),
    (1.25, 2.5, "very uncomfortable"),
    (2.0, math.inf, "extremely uncomfortable"),
)


def comfort_reactions(a_w: float) -> tuple[str, ...]:
    """The ISO 2631-1 Annex C reactions whose band holds ``a_w`` (m/s^2); the bands overlap, so
    0.7 m/s^2 is "fairly uncomfortable" only and 0.55 both "a little" and "fairly". A band
    holds ``lower <= a_w < upper`` (the first band ``a_w < 0.315``)."""
    a = as_float("a_w", a_w)
    if a < 0:
        raise ValueError(f"a_w: must be >= 0, got {a}")
    return tuple(name for lo, hi, name in COMFORT_BANDS if lo <= a < hi)


def vector_sum(a_x: float, a_y: float, a_z: float, *, k: tuple[float, float, float] = (1.4, 1.4, 1.0)) -> float:
    """The vibration total value ``sqrt((k_x a_x)^2 + (k_y a_y)^2 + (k_z a_z)^2)`` of ISO 2631-1
    Eq. (10) (m/s^2); the default k are those for health on a seat (7.2.2)."""
    vals = [as_float(n, v, nonnegative=True) for n, v in (("a_x", a_x), ("a_y", a_y), ("a_z", a_z))]
    try:
        kx, ky, kz = k
    except (TypeError, ValueError):
        raise TypeError(f"k: expected three factors, got {k!r}") from None
    ks = [as_float(f"k[{i}]", v, nonnegative=True) for i, v in enumerate((kx, ky, kz))]
    return _root_sum_powers([kk * v for kk, v in zip(ks, vals, strict=True)], 2)


@dataclass(frozen=True)
class RideMetrics:
    """Metrics of a weighted acceleration history (ISO 2631-1 clause 6).

    ``a_w`` r.m.s. (m/s^2); ``mtvv`` the maximum of the running r.m.s. with integration time
    ``tau`` (s) by ``running_rms_method`` ("linear", Eq. 2, or "exponential", Eq. 3); ``vdv``
    (m/s^1.75); ``peak`` max |a_w(t)| (m/s^2); ``crest_factor`` peak / a_w; ``mtvv_ratio`` MTVV /
    a_w; ``vdv_ratio`` VDV / (a_w T^(1/4)); the three flags say the basic method is not
    sufficient (crest factor > 9, ratios > 1.5 and 1.75); a history of zeros (a_w = 0) has the
    three ratios NaN and the flags False. ``comfort`` the Annex C reactions. ``duration``
    T = n_samples dt (s). ``weighting`` is the name of the weighting applied, or None when the
    input was already weighted.
    """

    a_w: float
    vdv: float
    mtvv: float
    peak: float
    crest_factor: float
    mtvv_ratio: float
    vdv_ratio: float
    crest_factor_exceeded: bool
    mtvv_ratio_exceeded: bool
    vdv_ratio_exceeded: bool
    comfort: tuple[str, ...]
    duration: float
    dt: float
    n_samples: int
    tau: float
    running_rms_method: str
    weighting: str | None

    @property
    def basic_method_sufficient(self) -> bool:
        """True when none of the three ISO 2631-1 6.2.1 / 6.3.3 criteria is exceeded."""
        return not (self.crest_factor_exceeded or self.mtvv_ratio_exceeded or self.vdv_ratio_exceeded)


#: Samples per internal block of the accumulator (bounds the cancellation in the running sums).
_BLOCK = 1 << 17


class _Kahan:
    """Compensated sum of floats (the chunking changes only the last bits)."""

    __slots__ = ("c", "s")

    def __init__(self) -> None:
        self.s = 0.0
        self.c = 0.0

    def add(self, x: float) -> None:
        y = x - self.c
        t = self.s + y
        self.c = (t - self.s) - y
        self.s = t


def _window_steps(tau: float, dt: float) -> int:
    """``n_tau = round(tau / dt)``, at least 1: the samples of the linear running r.m.s.'s
    window; a ``dt`` so small that float64 cannot count them is refused by name."""
    ratio = tau / dt
    if not ratio < 2.0**53:
        raise ValueError(f"dt: {dt:g} s is too small to count the steps in the integration time tau = {tau:g} s ({ratio:.3g})")
    return max(1, round(ratio))


def _power_of_two_above(x: FloatArray) -> float:
    """The power of two at or above the largest ``|x|`` (1 for zeros, or for values beyond float64)."""
    peak = float(np.max(np.abs(x))) if x.size else 0.0
    return math.ldexp(1.0, math.frexp(peak)[1]) if peak > 0.0 and math.isfinite(peak) else 1.0


class MetricAccumulator:
    """Streaming accumulation of :class:`RideMetrics` over a long history fed in consecutive chunks.

    ``dt`` (s) is the time step; ``weighting`` (a :class:`Weighting`, a name, or None for an
    already weighted input) is applied by a digital filter whose state is carried across chunk
    borders (``rtol`` as in :meth:`Weighting.digital`). The running r.m.s. keeps the last
    ``n_tau - 1`` squared samples (``n_tau = round(tau / dt)``, the window of the linear form)
    or one number (exponential form). Memory is O(n_tau), independent of the horizon; each
    chunk is processed with vectorised NumPy in blocks of 131072 samples. The weighting filter
    starts from rest (zero state) at the first sample.

    Discrete forms (rectangle rule, samples a_k, k = 0 .. N-1):
    ``a_w^2 = (1/N) sum a_k^2``, ``VDV^4 = dt sum a_k^4``, linear running mean square at
    ``k >= n_tau - 1``: ``(1/n_tau) sum_{j=k-n_tau+1..k} a_j^2``; exponential:
    ``m_k = exp(-dt/tau) m_{k-1} + (dt/tau) a_k^2`` evaluated for ``(k + 1) dt >= tau`` (once
    the samples so far span tau).
    """

    def __init__(
        self,
        dt: float,
        *,
        weighting: Weighting | str | None = "Wk",
        tau: float = 1.0,
        running_rms_method: str = "linear",
        rtol: float = DEFAULT_DIGITAL_RTOL,
    ) -> None:
        self.dt = as_float("dt", dt, positive=True)
        self.tau = as_float("tau", tau, positive=True)
        if running_rms_method not in ("linear", "exponential"):
            raise ValueError(f"running_rms_method: expected 'linear' or 'exponential', got {running_rms_method!r}")
        self.method = running_rms_method
        self.n_tau = _window_steps(self.tau, self.dt)
        self._weighting: Weighting | None = None if weighting is None else as_weighting("weighting", weighting)
        self._filter = None if self._weighting is None else digital_at_step(self._weighting, self.dt, rtol).stream()
        self._n = 0
        # The sums, the window's squares and the running mean square are of a / _scale, a power
        # of two at or above the largest |a| so far: a^4 at 1e80 m/s^2 (or a^2 at 1e-170) stays
        # within float64, and a rescale by a power of two is exact.
        self._scale = 1.0
        self._sum2 = _Kahan()
        self._sum4 = _Kahan()
        self._peak = 0.0
        self._max_ms = -math.inf
        self._tail = np.zeros(0)  # last n_tau - 1 squared samples (linear form)
        self._decay = math.exp(-self.dt / self.tau)
        self._ms_exp = 0.0

    def update(self, chunk: Any, dt: float | None = None) -> None:
        """Add the next ``chunk`` of samples (acceleration, m/s^2). ``dt`` if given must equal the
        accumulator's time step."""
        if dt is not None:
            d = as_float("dt", dt, positive=True)
            if abs(d - self.dt) > 1e-9 * self.dt:
                raise ValueError(f"dt: chunks must share the time step {self.dt:g} s, got {d:g}")
        x = as_vector("chunk", chunk)
        for start in range(0, x.size, _BLOCK):
            self._block(x[start : start + _BLOCK])

    def _rescale(self, scale: float, first: bool) -> None:
        """Make :attr:`_scale` the power of two ``scale`` if that is larger, or if the samples
        so far (whose state is zeros) were all zero (``first``); the scaled state multiplied by
        the powers of the (power of two) ratio."""
        if first:
            self._scale = scale
            return
        if scale <= self._scale:
            return
        r = self._scale / scale
        for acc, factor in ((self._sum2, r * r), (self._sum4, r**4)):
            acc.s *= factor
            acc.c *= factor
        if math.isfinite(self._max_ms):  # -inf before the first full window
            self._max_ms *= r * r
        self._tail *= r * r
        self._ms_exp *= r * r
        self._scale = scale

    def _block(self, x: FloatArray) -> None:
        a = self._filter.process(x) if self._filter is not None else x
        if a.size:
            first = self._peak == 0.0
            self._peak = max(self._peak, float(np.max(np.abs(a))))
            if self._peak > 0.0:
                self._rescale(_power_of_two_above(a), first)
        a = a / self._scale
        a2 = a * a
        self._sum2.add(float(np.sum(a2)))
        self._sum4.add(float(np.sum(a2 * a2)))
        n0 = self._n
        self._n += a.size
        if self.method == "linear":
            ext = np.concatenate((self._tail, a2))
            if ext.size >= self.n_tau:
                cs = np.concatenate(([0.0], np.cumsum(ext)))
                win = cs[self.n_tau :] - cs[: -self.n_tau]
                self._max_ms = max(self._max_ms, float(np.max(win)) / self.n_tau)
            self._tail = ext[-(self.n_tau - 1) :].copy() if self.n_tau > 1 else np.zeros(0)
        else:
            g = self.dt / self.tau
            y, _ = _signal().lfilter([g], [1.0, -self._decay], a2, zi=[self._decay * self._ms_exp])
            self._ms_exp = float(y[-1]) if y.size else self._ms_exp
            k = np.arange(n0, self._n)
            valid = (k + 1) * self.dt >= self.tau * (1.0 - 1e-12)
            if np.any(valid):
                self._max_ms = max(self._max_ms, float(np.max(y[valid])))

    @property
    def n_samples(self) -> int:
        return self._n

    def result(self) -> RideMetrics:
        """The metrics of everything fed so far."""
        n = self._n
        duration = n * self.dt
        if n == 0:
            raise ValueError("chunk: no samples were fed")
        if duration < self.tau * (1.0 - 1e-12) or (self.method == "linear" and n < self.n_tau):
            raise ValueError(
                f"tau: the horizon {duration:g} s is shorter than the running r.m.s. integration time {self.tau:g} s"
            )
        scale = self._scale
        a_w = scale * math.sqrt(max(self._sum2.s, 0.0) / n)
        vdv = scale * max(self._sum4.s, 0.0) ** 0.25 * self.dt**0.25
        mtvv = scale * math.sqrt(max(self._max_ms, 0.0))
        if a_w > 0:
            crest = self._peak / a_w
            mtvv_ratio = mtvv / a_w
            vdv_ratio = vdv / (a_w * duration**0.25)
        else:
            crest = mtvv_ratio = vdv_ratio = math.nan
        return RideMetrics(
            a_w=a_w,
            vdv=vdv,
            mtvv=mtvv,
            peak=self._peak,
            crest_factor=crest,
            mtvv_ratio=mtvv_ratio,
            vdv_ratio=vdv_ratio,
            crest_factor_exceeded=bool(crest > 9.0),
            mtvv_ratio_exceeded=bool(mtvv_ratio > 1.5),
            vdv_ratio_exceeded=bool(vdv_ratio > 1.75),
            comfort=comfort_reactions(a_w),
            duration=duration,
            dt=self.dt,
            n_samples=n,
            tau=self.tau,
            running_rms_method=self.method,
            weighting=None if self._weighting is None else self._weighting.name,
        )


def ride_metrics(
    a: Any,
    dt: float,
    *,
    weighting: Weighting | str | None = "Wk",
    tau: float = 1.0,
    running_rms_method: str = "linear",
    rtol: float = DEFAULT_DIGITAL_RTOL,
) -> RideMetrics:
    """The :class:`RideMetrics` of the acceleration samples ``a`` (m/s^2) at time step ``dt`` (s),
    weighted by ``weighting`` (None: ``a`` is already weighted). The same metrics as feeding
    ``a`` to a :class:`MetricAccumulator` in one chunk; ``a`` must hold samples, and a mean over 3
    times the fluctuation warns (the weighting filter starts from rest: an offset rings it)."""
    x = as_vector("a", a)
    if x.size == 0:
        raise ValueError("a: no samples")
    if weighting is not None:
        mean, spread = float(np.mean(x)), float(np.std(x))
        if abs(mean) > 3.0 * spread:  # a half-sine shock filling the record: 2.1; gravity on 0.35 m/s^2: 28
            warnings.warn(
                f"a: the samples' mean {mean:.4g} m/s^2 is over 3 times their fluctuation (standard deviation {spread:.4g}): "
                "the weighting filter starts from rest, so an offset (gravity in an accelerometer record?) rings its "
                "high-pass and adds to every metric; subtract it first",
                TractorFemWarning,
                stacklevel=2,
            )
    acc = MetricAccumulator(dt, weighting=weighting, tau=tau, running_rms_method=running_rms_method, rtol=rtol)
    acc.update(x)
    return acc.result()


def running_rms(a_w: Any, dt: float, *, tau: float = 1.0, method: str = "linear") -> tuple[FloatArray, FloatArray]:
    """The running r.m.s. of the weighted samples ``a_w`` (m/s^2): sample times t_k = k dt (s, the
    end of each window) and values (m/s^2), from the first full window on (linear: k >= n_tau - 1;
    exponential: (k + 1) dt >= tau); forms as in :class:`MetricAccumulator`."""
    x = as_vector("a_w", a_w)
    dt = as_float("dt", dt, positive=True)
    tau = as_float("tau", tau, positive=True)
    if method not in ("linear", "exponential"):
        raise ValueError(f"method: expected 'linear' or 'exponential', got {method!r}")
    n_tau = _window_steps(tau, dt)
    if x.size * dt < tau * (1.0 - 1e-12) or x.size < n_tau:
        raise ValueError(f"tau: the horizon {x.size * dt:g} s is shorter than the integration time {tau:g} s")
    scale = _power_of_two_above(x)  # the squares of x / scale stay within float64
    a2 = (x / scale) ** 2
    t: FloatArray = np.arange(x.size, dtype=np.float64) * dt
    if method == "linear":
        cs = np.concatenate(([0.0], np.cumsum(a2)))
        ms = (cs[n_tau:] - cs[:-n_tau]) / n_tau
        return t[n_tau - 1 :], (scale * np.sqrt(np.maximum(ms, 0.0))).astype(np.float64)
    y = np.asarray(_signal().lfilter([dt / tau], [1.0, -math.exp(-dt / tau)], a2), dtype=np.float64)  # exponential
    keep = (t + dt) >= tau * (1.0 - 1e-12)
    return t[keep], (scale * np.sqrt(np.maximum(y[keep], 0.0))).astype(np.float64)


# --------------------------------------------------------------------------------------------
# Daily exposure
# --------------------------------------------------------------------------------------------

_8H = 8.0 * 3600.0

#: The longest daily exposure (s): a day has 24 h. Directive 2002/44/EC's A(8) is the exposure
#: of one working day normalised to 8 h, so ``exposure_time`` above 86 400 s is refused.
MAX_EXPOSURE_TIME = 24.0 * 3600.0


def check_exposure_time(name: str, value: Any) -> float:
    """``value`` as a daily exposure (s) in ``(0, 86400]``; a one-line ValueError naming ``name``."""
    t = as_float(name, value)
    if not t > 0.0:
        raise ValueError(f"{name}: must be > 0 s, got {t}")
    if t > MAX_EXPOSURE_TIME:
        raise ValueError(f"{name}: a daily exposure is at most 24 h = {MAX_EXPOSURE_TIME:g} s, got {t:g} s")
    return t


@dataclass(frozen=True)
class ExposureLimits:
    """Exposure action and limit values: A(8) in m/s^2, VDV in m/s^1.75. The defaults are
    Directive 2002/44/EC Article 3(2) for whole-body vibration."""

    a8_action: float = 0.5
    a8_limit: float = 1.15
    vdv_action: float = 9.1
    vdv_limit: float = 21.0

    def __post_init__(self) -> None:
        for name in ("a8_action", "a8_limit", "vdv_action", "vdv_limit"):
            as_float(name, getattr(self, name), positive=True)
        # a pair, named both ways: either value may be the one the caller gave
        if self.a8_limit < self.a8_action:
            raise ValueError(f"a8_action, a8_limit: the action value {self.a8_action} is above the limit value {self.a8_limit}")
        if self.vdv_limit < self.vdv_action:
            raise ValueError(
                f"vdv_action, vdv_limit: the action value {self.vdv_action} is above the limit value {self.vdv_limit}"
            )


#: The multiplying factors of Directive 2002/44/EC (Annex B) by weighting: A(8) and the daily
#: VDV take ``1.4 a_w`` on the horizontal axes (Wd) and ``a_w`` on the vertical one (Wk). The
#: Directive knows no other weighting (no A(8) of a rotation, a seat back or motion sickness).
DIRECTIVE_FACTORS: dict[str, float] = {"Wk": 1.0, "Wd": 1.4}


def directive_factor(weighting: Any) -> float:
    """The Directive's factor k of accelerations weighted with ``weighting`` (a name or a
    :class:`Weighting`): :data:`DIRECTIVE_FACTORS` for Wk and Wd; None (already weighted and
    scaled by the caller) and a :class:`Weighting` of the caller's own making (a name that is
    not one of :func:`weighting_names`, as :class:`RideMetrics` of such a weighting carry it) take
    k = 1, as a bare a_w does. The ISO weightings of no Directive axis (Wf, Wc, We, Wj, Wb) are
    refused."""
    name = weighting.name if isinstance(weighting, Weighting) else weighting
    if name is None:
        return 1.0
    if not isinstance(name, str):
        raise TypeError(f"weighting: expected a weighting name ('Wk' or 'Wd') or a Weighting, got {type(weighting).__name__}")
    if name in DIRECTIVE_FACTORS:
        return DIRECTIVE_FACTORS[name]
    if name in weighting_names():
        raise ValueError(
            f"weighting: the daily exposure of Directive 2002/44/EC is defined for Wk (vertical, k = 1) and Wd "
            f"(horizontal, k = 1.4) accelerations, got {name!r}; its a_w and VDV are in comfort.ride_metrics"
        )
    return 1.0


@dataclass(frozen=True)
class DailyExposure:
    """Daily exposure of an operator (Directive 2002/44/EC, Annex B).

    ``a8 = k a_w sqrt(T_exp / 8 h)`` (m/s^2); ``vdv_day = k VDV (T_exp / T_meas)^(1/4)``
    (m/s^1.75), with the axis factor ``k`` (``axis_factor``: 1.4 for Wd, 1 for Wk, see
    :data:`DIRECTIVE_FACTORS`; ``weighting`` the one it was taken for, None when not named);
    times (s) of exposure at this a_w to reach the action and limit values, ``8 h (value / (k
    a_w))^2`` and ``T_meas (value / (k VDV))^4``; each verdict is "below action value", "above
    action value" or "above limit value" (a value equal to a threshold counts as above);
    ``verdict`` is the worse of the two. Several operations of a day: :func:`combined_exposure`.
    """

    a8: float
    vdv_day: float
    exposure_time: float
    time_to_a8_action: float
    time_to_a8_limit: float
    time_to_vdv_action: float
    time_to_vdv_limit: float
    verdict_a8: str
    verdict_vdv: str
    verdict: str
    limits: ExposureLimits = field(default_factory=ExposureLimits)
    axis_factor: float = 1.0
    weighting: str | None = None


_VERDICTS = ("below action value", "above action value", "above limit value")


def _verdict(value: float, action: float, limit: float) -> str:
    return _VERDICTS[2] if value >= limit else _VERDICTS[1] if value >= action else _VERDICTS[0]


def _time_to(span: float, value: float, level: float, power: int) -> float:
    """``span (value / level)^power``: the time over which ``level`` accumulates to ``value``;
    inf for a zero level, or where the figure is beyond float64 (a level of 1e-80 m/s^2)."""
    if not level > 0:
        return math.inf
    try:
        return span * (value / level) ** power
    except OverflowError:
        return math.inf


#: Sums of powers below this have lost digits to underflow (the smallest normal float64 is 2.2e-308).
_TINY = 1e-290


def _root_sum_powers(values: list[float], power: int) -> float:
    """``(sum_j v_j^power)^(1/power)`` of values >= 0, scaled by the largest where the powers
    overflow or underflow float64 (two operations at 1e200 m/s^2 combine to 1.19e200, not inf;
    at 1e-160 to 1.19e-160, not 0)."""
    try:  # v * v and v**4, as these sums were formed before the scaled path
        total = math.fsum(v * v if power == 2 else v**power for v in values)
    except OverflowError:
        total = math.inf
    if math.isfinite(total) and total > _TINY:
        return math.sqrt(total) if power == 2 else float(total ** (1.0 / power))
    big = max(values)
    if big == 0.0:
        return 0.0
    if not math.isfinite(big):
        return math.inf
    scaled: float = math.fsum((v / big) ** power for v in values) ** (1.0 / power)
    return big * scaled


def daily_exposure(
    a_w: float | RideMetrics,
    exposure_time: float,
    *,
    vdv: float | None = None,
    measurement_time: float | None = None,
    limits: ExposureLimits | None = None,
    weighting: Weighting | str | None = None,
) -> DailyExposure:
    """Daily exposure for ``exposure_time`` (s, at most 24 h = 86 400 s) per day at the weighted
    r.m.s. ``a_w`` (m/s^2), or from a :class:`RideMetrics` (which supplies a_w, VDV, the
    measurement time and its weighting). ``vdv`` (m/s^1.75) measured over ``measurement_time``
    (s); when not given, the VDV is the estimate for a stationary signal, ``eVDV = 1.4 a_w
    T^(1/4)`` (BS 6841; valid only when the crest factor is small).

    ``weighting`` (``"Wk"`` or ``"Wd"``, a name or a :class:`Weighting`; default the metrics'
    own, None for a bare ``a_w``) sets the Directive's axis factor (:func:`directive_factor`):
    1.4 for the horizontal Wd, 1 for Wk. With None, or a weighting of the caller's own, the
    given values are taken as already scaled (the highest axis with its factor). The ISO
    weightings of no Directive axis (We, Wf, Wc, Wj, Wb) are refused."""
    lim = ExposureLimits() if limits is None else limits
    if not isinstance(lim, ExposureLimits):
        raise TypeError(f"limits: expected ExposureLimits, got {type(lim).__name__}")
    t_exp = check_exposure_time("exposure_time", exposure_time)
    if isinstance(weighting, Weighting):
        weighting = weighting.name
    elif weighting is not None and not isinstance(weighting, str):
        raise TypeError(f"weighting: expected a weighting name ('Wk' or 'Wd') or a Weighting, got {type(weighting).__name__}")
    elif weighting is not None and weighting not in weighting_names():
        # a name is one of the standard's (a mistyped "wd" took k = 1, not Wd's 1.4); a weighting
        # of the caller's own comes as a Weighting
        raise ValueError(
            f"weighting: unknown weighting {weighting!r}; the Directive's daily exposure takes 'Wk' (vertical) or 'Wd' "
            "(horizontal), or a Weighting of your own (k = 1)"
        )
    if isinstance(a_w, RideMetrics):
        m = a_w
        aw = m.a_w
        if weighting is None:
            weighting = m.weighting
        elif m.weighting is not None and m.weighting != weighting:
            raise ValueError(f"weighting: {weighting!r} given for metrics weighted with {m.weighting!r}")
        vdv_m = m.vdv if vdv is None else as_float("vdv", vdv)
        t_meas = m.duration if measurement_time is None else as_float("measurement_time", measurement_time)
    else:
        aw = as_float("a_w", a_w)
        if vdv is None:
            t_meas = t_exp if measurement_time is None else as_float("measurement_time", measurement_time)
            if not t_meas > 0:
                raise ValueError(f"measurement_time: must be > 0 s, got {t_meas}")
            vdv_m = 1.4 * aw * t_meas**0.25
        else:
            vdv_m = as_float("vdv", vdv)
            if measurement_time is None:
                raise ValueError("measurement_time: required with vdv (the duration over which VDV was measured)")
            t_meas = as_float("measurement_time", measurement_time)
    if aw < 0:
        raise ValueError(f"a_w: must be >= 0, got {aw}")
    if vdv_m < 0:
        raise ValueError(f"vdv: must be >= 0, got {vdv_m}")
    if not t_meas > 0:
        raise ValueError(f"measurement_time: must be > 0 s, got {t_meas}")
    k = directive_factor(weighting)
    aw, vdv_m = k * aw, k * vdv_m
    a8 = aw * math.sqrt(t_exp / _8H)
    vdv_day = vdv_m * (t_exp / t_meas) ** 0.25

    def t_rms(v: float) -> float:
        return _time_to(_8H, v, aw, 2)

    def t_vdv(v: float) -> float:
        return _time_to(t_meas, v, vdv_m, 4)

    va = _verdict(a8, lim.a8_action, lim.a8_limit)
    vv = _verdict(vdv_day, lim.vdv_action, lim.vdv_limit)
    worst = _VERDICTS[max(_VERDICTS.index(va), _VERDICTS.index(vv))]
    return DailyExposure(
        a8=a8,
        vdv_day=vdv_day,
        exposure_time=t_exp,
        time_to_a8_action=t_rms(lim.a8_action),
        time_to_a8_limit=t_rms(lim.a8_limit),
        time_to_vdv_action=t_vdv(lim.vdv_action),
        time_to_vdv_limit=t_vdv(lim.vdv_limit),
        verdict_a8=va,
        verdict_vdv=vv,
        verdict=worst,
        limits=lim,
        axis_factor=k,
        weighting=weighting,
    )


def combined_exposure(parts: Any, *, limits: ExposureLimits | None = None) -> DailyExposure:
    """The daily exposure of a day of several operations, each a :class:`DailyExposure` over its
    own ``exposure_time`` (Directive 2002/44/EC, Annex A.1 and B.1):
    ``A(8) = sqrt(sum_j A_j(8)^2)`` (that is ``sqrt(sum_j (k a_wj)^2 T_j / 8 h)``) and
    ``VDV = (sum_j VDV_j^4)^(1/4)``, over ``sum_j T_j`` (at most 24 h).

    The parts must be of one axis (one weighting, or all given without one): the Directive
    takes the highest axis, not a sum across axes. ``limits`` defaults to the parts' own (which
    must then agree). The times to the action and limit values are those of the same mix of
    operations, all scaled together: ``T (value / A(8))^2`` and ``T (value / VDV)^4``."""
    if isinstance(parts, DailyExposure):
        raise TypeError("parts: expected a sequence of DailyExposure (one per operation), got one DailyExposure")
    try:
        items = list(parts)
    except TypeError:
        raise TypeError(f"parts: expected a sequence of DailyExposure, got {type(parts).__name__}") from None
    if not items:
        raise ValueError("parts: no operations")
    for j, e in enumerate(items):
        if not isinstance(e, DailyExposure):
            raise TypeError(f"parts[{j}]: expected a DailyExposure, got {type(e).__name__}")
    axes = {e.weighting for e in items}
    if len(axes) > 1:
        raise ValueError(
            f"parts: operations of different weightings ({', '.join(sorted(str(a) for a in axes))}); the Directive's "
            "exposure is the highest axis, each axis combined on its own"
        )
    if limits is None:
        lim = items[0].limits
        if any(e.limits != lim for e in items):
            raise ValueError("limits: the parts have different exposure limits; give limits=")
    elif isinstance(limits, ExposureLimits):
        lim = limits
    else:
        raise TypeError(f"limits: expected ExposureLimits, got {type(limits).__name__}")
    t_exp = math.fsum(e.exposure_time for e in items)
    if t_exp > MAX_EXPOSURE_TIME:
        raise ValueError(f"parts: the operations add up to {t_exp:g} s, more than a day (24 h = {MAX_EXPOSURE_TIME:g} s)")
    a8 = _root_sum_powers([e.a8 for e in items], 2)
    vdv = _root_sum_powers([e.vdv_day for e in items], 4)
    va = _verdict(a8, lim.a8_action, lim.a8_limit)
    vv = _verdict(vdv, lim.vdv_action, lim.vdv_limit)
    return DailyExposure(
        a8=a8,
        vdv_day=vdv,
        exposure_time=t_exp,
        time_to_a8_action=_time_to(t_exp, lim.a8_action, a8, 2),
        time_to_a8_limit=_time_to(t_exp, lim.a8_limit, a8, 2),
        time_to_vdv_action=_time_to(t_exp, lim.vdv_action, vdv, 4),
        time_to_vdv_limit=_time_to(t_exp, lim.vdv_limit, vdv, 4),
        verdict_a8=va,
        verdict_vdv=vv,
        verdict=_VERDICTS[max(_VERDICTS.index(va), _VERDICTS.index(vv))],
        limits=lim,
        axis_factor=items[0].axis_factor,
        weighting=items[0].weighting,
    )
