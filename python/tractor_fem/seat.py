"""A suspended seat with its operator on top of a suspension model, and the seat effective
amplitude transmissibility (SEAT) of ISO 10326-1.

Units: masses in kg, stiffness in N/m, damping in N s/m, frequency in Hz, PSDs one-sided.

Typical values (the defaults of :meth:`SeatParameters.typical`):

- Suspended tractor and off-road seats are tuned to a vertical natural frequency of about
  1-1.5 Hz with damping ratios about 0.2-0.4 (Griffin, *Handbook of Human Vibration*, Academic
  Press 1990, on seating dynamics; passive suspension seats cannot attenuate below about
  sqrt(2) times their natural frequency, so isolation starts near 1.5-2 Hz). Default 1.2 Hz, 0.3.
- The seat carries the operator's "sitting weight", not the whole body: about 75 % of the body
  mass rests on the seat pan, the rest on the feet and the floor (Fairley & Griffin, J. Biomech.
  22 (1989) 81-94 normalise the seated apparent mass by this sitting weight, measured near 0.5
  Hz). Default body mass 75 kg, fraction 0.75.
- The moving part of the seat (cushion, pan, upper scissors) adds about 10-20 kg; default 15 kg.
  ISO 7096 tests earth-moving-machinery seats with 52-55 kg and 98-103 kg operators.

The operator is a rigid mass here (the first step; a biodynamic model such as ISO 5982's would add
its own resonance near 4-6 Hz).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from ._validation import as_float, as_real_array, as_vector
from .comfort import DEFAULT_DIGITAL_RTOL, Weighting, as_weighting, digital_at_step
from .model import SuspensionModel

__all__ = [
    "SeatParameters",
    "add_seat",
    "seat_from_histories",
    "seat_from_spectra",
    "seat_transmissibility",
]

FloatArray = npt.NDArray[np.float64]
ComplexArray = npt.NDArray[np.complex128]


@dataclass(frozen=True)
class SeatParameters:
    """A seat-and-operator stage: ``mass`` (kg, seat moving mass plus the operator's share on the
    seat), ``stiffness`` (N/m) and ``damping`` (N s/m) between the seat and the floor."""

    mass: float
    stiffness: float
    damping: float

    def __post_init__(self) -> None:
        as_float("mass", self.mass, positive=True)
        as_float("stiffness", self.stiffness, positive=True)
        if as_float("damping", self.damping) < 0:
            raise ValueError(f"damping: must be >= 0, got {self.damping}")

    @classmethod
    def typical(
        cls,
        *,
        body_mass: float = 75.0,
        seated_fraction: float = 0.75,
        seat_mass: float = 15.0,
        natural_frequency: float = 1.2,
        damping_ratio: float = 0.3,
    ) -> SeatParameters:
        """A suspended seat of ``natural_frequency`` (Hz) and ``damping_ratio`` on a rigid floor,
        carrying ``seated_fraction`` of ``body_mass`` (kg) plus ``seat_mass`` (kg) (the module
        docstring gives the sources of the defaults)."""
        mb = as_float("body_mass", body_mass, positive=True)
        fr = as_float("seated_fraction", seated_fraction, positive=True)
        if fr > 1.0:
            raise ValueError(f"seated_fraction: must be <= 1, got {fr}")
        ms = as_float("seat_mass", seat_mass)
        if ms < 0:
            raise ValueError(f"seat_mass: must be >= 0, got {ms}")
        fn = as_float("natural_frequency", natural_frequency, positive=True)
        zeta = as_float("damping_ratio", damping_ratio)
        if zeta < 0:
            raise ValueError(f"damping_ratio: must be >= 0, got {zeta}")
        m = fr * mb + ms
        try:
            k = m * (2.0 * math.pi * fn) ** 2
        except OverflowError:
            k = math.inf
        c = 2.0 * zeta * math.sqrt(k * m) if math.isfinite(k * m) else 2.0 * zeta * math.sqrt(k) * math.sqrt(m)
        if not math.isfinite(k):
            raise ValueError(f"natural_frequency: {fn} Hz gives a seat stiffness m (2 pi f)^2 beyond float64 (m = {m} kg)")
        if not math.isfinite(c):
            raise ValueError(f"damping_ratio: {zeta} gives a seat damping 2 zeta sqrt(k m) beyond float64")
        return cls(m, k, c)

    @property
    def natural_frequency(self) -> float:
        """Undamped natural frequency on a rigid floor (Hz)."""
        return math.sqrt(self.stiffness / self.mass) / (2.0 * math.pi)

    @property
    def damping_ratio(self) -> float:
        """Damping ratio on a rigid floor."""
        return self.damping / (2.0 * math.sqrt(self.stiffness * self.mass))


def add_seat(model: SuspensionModel, coordinate: int, seat: SeatParameters | None = None) -> SuspensionModel:
    """``model`` with a seat-and-operator mass attached to ``coordinate`` (the cab or body
    coordinate, 0-based) by the seat spring and damper; the seat coordinate (absolute vertical
    displacement, m) is appended as the last one. ``seat`` defaults to
    :meth:`SeatParameters.typical`."""
    if not isinstance(model, SuspensionModel):
        raise TypeError(f"model: expected a SuspensionModel, got {type(model).__name__}")
    if isinstance(coordinate, (bool, np.bool_)) or not isinstance(coordinate, (int, np.integer)):
        raise TypeError(f"coordinate: expected an integer, got {type(coordinate).__name__}")
    n = model.n_dof
    c = int(coordinate)
    if not 0 <= c < n:
        raise ValueError(f"coordinate: must be in [0, {n - 1}], got {c}")
    s = SeatParameters.typical() if seat is None else seat
    if not isinstance(s, SeatParameters):
        raise TypeError(f"seat: expected SeatParameters, got {type(s).__name__}")

    def grow(a: FloatArray, value: float) -> FloatArray:
        out = np.zeros((n + 1, n + 1))
        out[:n, :n] = a
        out[c, c] += value
        out[n, n] += value
        out[c, n] -= value
        out[n, c] -= value
        return out

    mass = np.zeros((n + 1, n + 1))
    mass[:n, :n] = model.mass
    mass[n, n] = s.mass
    return SuspensionModel(
        mass,
        grow(model.damping, s.damping),
        grow(model.stiffness, s.stiffness),
        allow_indefinite=model.allow_indefinite,
    )


def seat_transmissibility(f: Any, seat: SeatParameters) -> ComplexArray:
    """Complex seat/floor acceleration transmissibility of the seat on a rigid floor,
    ``(k + i w c) / (k - w^2 m + i w c)`` at ``f`` (Hz), w = 2 pi f."""
    if not isinstance(seat, SeatParameters):
        raise TypeError(f"seat: expected SeatParameters, got {type(seat).__name__}")
    fa = as_real_array("f", f, "frequencies in Hz")  # any shape, kept
    if not np.all(np.isfinite(fa)):
        raise ValueError(f"f: entry {int(np.flatnonzero(~np.isfinite(fa))[0])} (flat) is not finite")
    if np.any(fa < 0):
        raise ValueError("f: frequencies must be >= 0 Hz")
    w = 2.0 * math.pi * fa
    num = seat.stiffness + 1j * w * seat.damping
    return np.asarray(num / (seat.stiffness - w * w * seat.mass + 1j * w * seat.damping), dtype=np.complex128)


def seat_from_histories(
    a_seat: Any, a_floor: Any, dt: float, *, weighting: Weighting | str = "Wk", rtol: float = DEFAULT_DIGITAL_RTOL
) -> float:
    """SEAT (%) of ISO 10326-1 from simultaneous seat and floor acceleration histories (m/s^2)
    at time step ``dt`` (s): ``100 a_w(seat) / a_w(floor)`` with the same ``weighting``, applied
    by its digital filter (``rtol`` as in :meth:`~tractor_fem.comfort.Weighting.digital`)."""
    s = as_vector("a_seat", a_seat)
    fl = as_vector("a_floor", a_floor)
    if s.shape != fl.shape:
        raise ValueError(f"a_floor: expected shape {s.shape} like a_seat, got {fl.shape}")
    if s.size == 0:
        raise ValueError("a_seat: no samples")
    w = as_weighting("weighting", weighting)
    dt = as_float("dt", dt, positive=True)
    digital = digital_at_step(w, dt, rtol)
    rms_floor = float(np.sqrt(np.mean(digital.apply(fl) ** 2)))
    if rms_floor == 0.0:
        raise ValueError("a_floor: the weighted floor acceleration is zero")
    return 100.0 * float(np.sqrt(np.mean(digital.apply(s) ** 2))) / rms_floor


def seat_from_spectra(
    f: Any,
    floor_psd: Any,
    *,
    transmissibility: Any = None,
    seat_psd: Any = None,
    weighting: Weighting | str = "Wk",
) -> float:
    """SEAT (%) from spectra: ``100 sqrt(int G_ss W^2 df / int G_ff W^2 df)`` (trapezoidal rule
    on the frequencies ``f``, Hz). Give the seat PSD ``seat_psd`` or the seat/floor
    ``transmissibility`` (|H| or complex, then ``G_ss = |H|^2 G_ff``); PSDs one-sided, same units."""
    fa = as_vector("f", f)
    if fa.size < 2 or np.any(np.diff(fa) <= 0) or fa[0] < 0:
        raise ValueError("f: expected at least 2 increasing frequencies >= 0")
    gff = as_vector("floor_psd", floor_psd)
    if gff.shape != fa.shape:
        raise ValueError(f"floor_psd: expected shape {fa.shape} like f, got {gff.shape}")
    if (transmissibility is None) == (seat_psd is None):
        raise ValueError("transmissibility: give exactly one of transmissibility and seat_psd")
    if seat_psd is not None:
        gss = as_vector("seat_psd", seat_psd)
        if gss.shape != fa.shape:
            raise ValueError(f"seat_psd: expected shape {fa.shape} like f, got {gss.shape}")
    else:
        h = np.asarray(transmissibility)
        if h.shape != fa.shape:
            raise ValueError(f"transmissibility: expected shape {fa.shape} like f, got {h.shape}")
        if not np.all(np.isfinite(h)):
            raise ValueError("transmissibility: values must be finite")
        gss = np.abs(h) ** 2 * gff
    if np.any(gff < 0):
        raise ValueError("floor_psd: PSD values must be >= 0")
    if np.any(gss < 0):
        raise ValueError("seat_psd: PSD values must be >= 0")
    w2 = as_weighting("weighting", weighting).magnitude(fa) ** 2
    den = float(np.trapezoid(gff * w2, fa))
    if den <= 0.0:
        raise ValueError("floor_psd: the weighted floor spectrum integrates to zero")
    return 100.0 * math.sqrt(float(np.trapezoid(gss * w2, fa)) / den)
