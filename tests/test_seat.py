"""Seat-and-operator stage and ISO 10326-1 SEAT.

Oracles: the assembly written out by hand, the closed-form transmissibility of a base-excited
single-degree-of-freedom system, and a simulated time history (scipy.signal.lsim) whose SEAT must
agree with the spectral one within the derived statistical error.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg  # type: ignore[import-untyped, unused-ignore]
import tractor_fem as tf
import tractor_fem.comfort as cf
from scipy import signal  # type: ignore[import-untyped, unused-ignore]
from tractor_fem.seat import SeatParameters, add_seat, seat_from_histories, seat_from_spectra, seat_transmissibility


def test_typical_seat_round_trip() -> None:
    s = SeatParameters.typical(body_mass=80.0, seated_fraction=0.75, seat_mass=12.0, natural_frequency=1.3, damping_ratio=0.25)
    assert s.mass == pytest.approx(72.0)
    assert s.natural_frequency == pytest.approx(1.3, rel=1e-14)
    assert s.damping_ratio == pytest.approx(0.25, rel=1e-14)
    assert s.stiffness == pytest.approx(72.0 * (2 * math.pi * 1.3) ** 2)


def test_add_seat_assembles_and_keeps_model() -> None:
    base = tf.SuspensionModel.paper()
    s = SeatParameters(70.0, 4000.0, 300.0)
    m = add_seat(base, 1, s)
    assert m.n_dof == 3
    np.testing.assert_array_equal(m.mass, np.diag([425.0, 225.0, 70.0]))
    k1, k2, b1, b2 = 7500.0, 5350.0, 20.0, 1.0
    np.testing.assert_allclose(m.stiffness, np.array([[k1 + k2, -k1, 0], [-k1, k1 + 4000, -4000], [0, -4000, 4000]]), rtol=1e-15)
    np.testing.assert_allclose(m.damping, np.array([[b1 + b2, -b1, 0], [-b1, b1 + 300, -300], [0, -300, 300]]), rtol=1e-15)
    # the seat row of the dynamic stiffness gives the closed-form transmissibility
    for f in (0.5, 1.2, 3.0, 10.0):
        w = 2 * math.pi * f
        d = m.stiffness + 1j * w * m.damping - w * w * m.mass
        assert -d[2, 1] / d[2, 2] == pytest.approx(complex(seat_transmissibility(f, s)), rel=1e-13)


def test_add_seat_on_heavy_floor_has_seat_frequency() -> None:
    floor = tf.SuspensionModel(np.array([[1e9]]), np.array([[0.0]]), np.array([[1e9]]))  # 5 mHz... rigid-ish floor
    s = SeatParameters.typical()
    m = add_seat(floor, 0, s)
    lam = scipy.linalg.eigh(m.stiffness, m.mass, eigvals_only=True)
    f_seat = math.sqrt(float(lam[-1])) / (2 * math.pi)
    assert f_seat == pytest.approx(s.natural_frequency, rel=1e-6)  # floor/seat mass ratio 1e-7


def test_add_seat_bad_input() -> None:
    base = tf.SuspensionModel.paper()
    with pytest.raises(ValueError, match=r"^coordinate: must be in \[0, 1\], got 2"):
        add_seat(base, 2)
    with pytest.raises(TypeError, match="^coordinate: expected an integer"):
        add_seat(base, 1.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="^damping_ratio: must be >= 0"):
        SeatParameters.typical(damping_ratio=-0.1)
    with pytest.raises(ValueError, match="^stiffness: must be > 0"):
        SeatParameters(70.0, 0.0, 10.0)
    # a stiffness or damping past float64 is refused by name (it was an OverflowError of **)
    with pytest.raises(ValueError, match=r"^natural_frequency: 1e\+200 Hz gives a seat stiffness .* beyond float64"):
        SeatParameters.typical(natural_frequency=1e200)
    with pytest.raises(ValueError, match=r"^damping_ratio: 1e\+306 gives a seat damping .* beyond float64"):
        SeatParameters.typical(damping_ratio=1e306)
    # k m overflows while k and c fit: c = 2 zeta m omega, not a refusal naming damping_ratio
    fast = SeatParameters.typical(natural_frequency=5e151)
    assert fast.damping == pytest.approx(2 * 0.3 * 71.25 * 2 * math.pi * 5e151, rel=1e-14)
    # the stiffness is the formula m (2 pi f)^2 as it was computed before, bit for bit
    assert SeatParameters.typical(natural_frequency=1.6322).stiffness == 71.25 * (2.0 * math.pi * 1.6322) ** 2


def test_seat_from_spectra_two_forms_agree() -> None:
    f = np.linspace(0.05, 80, 4000)
    g = 1.0 / (1 + (f / 5) ** 4)
    s = SeatParameters.typical()
    h = seat_transmissibility(f, s)
    a = seat_from_spectra(f, g, transmissibility=np.abs(h))
    b = seat_from_spectra(f, g, seat_psd=np.abs(h) ** 2 * g)
    assert a == pytest.approx(b, rel=1e-15)
    assert seat_from_spectra(f, g, transmissibility=np.ones_like(f)) == pytest.approx(100.0)
    with pytest.raises(ValueError, match="^transmissibility: give exactly one"):
        seat_from_spectra(f, g)


def test_seat_time_histories_agree_with_spectra() -> None:
    """Floor: unit white noise through a 2nd-order low-pass at 5 Hz, fs = 250 Hz, T = 1200 s.
    Floor PSD G_ff = 2 dt |H_lp|^2 exactly; seat by lsim of (c s + k)/(m s^2 + c s + k).

    Statistical error: a time-averaged mean square of a Gaussian process over T has relative
    variance 1/(B_e T), B_e = (int G)^2 / int G^2 of its (weighted) PSD. SEAT = sqrt(P_s/P_f) with
    positively correlated estimates, so its relative standard deviation is at most
    0.5 sqrt(1/(B_s T) + 1/(B_f T)). Bias: the digital Wk at 250 Hz over the band holding the
    weighted content, and the start from rest (about 2 s / T)."""
    fs, T = 250.0, 1200.0
    dt = 1 / fs
    n = int(fs * T)
    rng = np.random.default_rng(2026)
    sos_lp = signal.butter(2, 5.0, fs=fs, output="sos")
    floor = signal.sosfilt(sos_lp, rng.standard_normal(n))
    seat = SeatParameters.typical()
    t = np.arange(n) * dt
    _, a_seat, _ = signal.lsim(([seat.damping, seat.stiffness], [seat.mass, seat.damping, seat.stiffness]), floor, t)
    seat_td = seat_from_histories(a_seat, floor, dt, rtol=1.0)

    f = np.linspace(0.0, fs / 2, 100_001)
    _, h_lp = signal.sosfreqz(sos_lp, worN=f, fs=fs)
    g_ff = 2 * dt * np.abs(h_lp) ** 2
    trans = np.abs(seat_transmissibility(f, seat))
    seat_fd = seat_from_spectra(f, g_ff, transmissibility=trans)

    w2 = cf.weighting("Wk").magnitude(f) ** 2
    gf, gs = g_ff * w2, g_ff * trans**2 * w2
    b_f = np.trapezoid(gf, f) ** 2 / np.trapezoid(gf**2, f)
    b_s = np.trapezoid(gs, f) ** 2 / np.trapezoid(gs**2, f)
    sigma = 0.5 * math.sqrt(1 / (b_f * T) + 1 / (b_s * T))
    band = np.geomspace(0.2, 20.0, 400)
    dig = cf.weighting("Wk").digital(fs, rtol=1.0)
    bias = 2 * float(np.max(np.abs(np.abs(dig.frequency_response(band)) / cf.weighting("Wk").magnitude(band) - 1)))
    bias += 2.0 / T
    assert 20.0 < seat_fd < 150.0
    assert abs(seat_td / seat_fd - 1) <= 4 * sigma + bias, (seat_td, seat_fd, sigma, bias)
