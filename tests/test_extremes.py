"""The expected largest values of a Gaussian response (MTVV, travel peak): against Monte Carlo of
Gaussian records with the same spectra, and against the closed forms of their limits."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import tractor_fem as tf
from gaussian_records import class_d_spectra, largest_values
from scipy import integrate
from tractor_fem.extremes import largest_magnitude, largest_running_rms
from tractor_fem.ride import ride_estimate

#: The estimates' accuracy against Monte Carlo where a record holds two envelope correlation
#: times (``python benches/ride_extremes.py``, docs/ride.md: 6.5 % at most over 31 cases).
MODEL_ERROR = 0.07


def _paper_damped(scale: float) -> tf.SuspensionModel:
    base = tf.SuspensionModel.paper()
    return dataclasses.replace(base, damping=base.damping * scale)


@pytest.mark.parametrize(
    ("model", "coordinate", "speed", "horizon", "record", "fs"),
    [
        # the paper's body mode (0.40 Hz, zeta 0.0025) under a seat: MTVV was 36 % low and the
        # travel peak 29 % high, from independent windows and independent crossings
        pytest.param(tf.add_seat(tf.SuspensionModel.paper(), 1), 2, 3.0, 1000.0, 8000.0, 32.0, id="paper-seated"),
        pytest.param(_paper_damped(10.0), 0, 3.0, 1000.0, 8000.0, 32.0, id="paper-damping-x10"),
        pytest.param(tf.SuspensionModel.quarter_car(), 0, 10.0, 600.0, 600.0, 128.0, id="quarter-car"),
    ],
)
def test_the_largest_values_are_those_of_gaussian_records_with_the_same_spectra(
    model: tf.SuspensionModel, coordinate: int, speed: float, horizon: float, record: float, fs: float
) -> None:
    est = ride_estimate(model, "D", speed, coordinate=coordinate, exposure_time=horizon)
    assert est.statistical_bandwidth * horizon >= 2.0  # the range the stated accuracy is for
    f, acc, travel = class_d_spectra(model, coordinate, est.travel_pairs[0], speed, points=200_001)
    mtvv, mtvv_se, peak, peak_se = largest_values(
        f, acc, travel, horizon=horizon, tau=1.0, record=record, fs=fs, reps=48, seed=20261225
    )
    assert math.sqrt(float(np.trapezoid(acc, f))) == pytest.approx(est.a_w, rel=1e-3)  # the same spectrum
    assert abs(est.mtvv / mtvv - 1.0) <= MODEL_ERROR + 3.0 * mtvv_se / mtvv
    assert abs(est.travel_peak[0] / peak - 1.0) <= MODEL_ERROR + 3.0 * peak_se / peak


def test_the_largest_magnitude_of_a_broad_band_signal_is_the_poisson_mean_davenport_expands() -> None:
    # without an envelope of its own (B_s = inf) the largest |x| of N = 2 nu0 T crossings is
    # sigma int_0^inf (1 - (1 - e^{-y^2/2}) exp(-N e^{-y^2/2})) dy, which expands as r + gamma/r -
    # (pi^2/12 + gamma^2/2)/r^3 + O(r^-5), r = sqrt(2 ln N): Davenport's sigma (r + gamma/r)
    gamma = 0.5772156649015329
    c3 = math.pi**2 / 12 + gamma**2 / 2
    one = (np.array([1.0]), np.array([1.0]))  # a line at 1 Hz: nu0 = 1 Hz, sigma = 1
    for n in (1e4, 1e6, 1e8, 1e12):
        r = math.sqrt(2 * math.log(n))
        est = largest_magnitude(*one, n / 2.0, math.inf)
        assert abs(est - (r + gamma / r - c3 / r**3)) <= 5 * r**-5
        exact = integrate.quad(
            lambda y, n=n: 1.0 - (-math.expm1(-y * y / 2)) * math.exp(-n * math.exp(-y * y / 2)),
            0.0,
            60.0,
            points=[r],
            limit=400,
            epsabs=0.0,
            epsrel=1e-12,
        )[0]
        assert est == pytest.approx(exact, rel=1e-9)  # the levels' quadrature
        assert largest_magnitude(one[0], 6.25 * one[1], n / 2.0, math.inf) == pytest.approx(2.5 * est, rel=1e-12)


def test_a_lightly_damped_modes_envelope_lowers_the_largest_magnitude_to_its_first_passage() -> None:
    # a narrow band (B_s small against nu0) crosses a level in clumps: the largest |x| is that of
    # its envelope, a squared Ornstein-Uhlenbeck amplitude, whose first passage to v = u^2/2 sigma^2
    # takes Ein(v) / (2 B_s); for B_s T << 1 and T nu0 >> 1 the largest |x| is the envelope's at
    # the start, Rayleigh: sigma sqrt(pi / 2)
    one = (np.array([1.0]), np.array([1.0]))
    broad = largest_magnitude(*one, 1000.0, math.inf)
    narrow = [largest_magnitude(*one, 1000.0, b) for b in (1.0, 0.1, 0.01, 1e-3)]
    assert broad > narrow[0] > narrow[1] > narrow[2] > narrow[3]
    assert largest_magnitude(*one, 1000.0, 1e-12) == pytest.approx(math.sqrt(math.pi / 2.0), rel=1e-3)


def test_the_largest_values_grow_with_the_record_and_scale_with_the_signal() -> None:
    rng = np.random.default_rng(1)
    f = np.sort(rng.uniform(0.3, 20.0, 400))
    p = rng.random(400) * np.exp(-f / 5.0)
    bandwidth = float(np.sum(p) ** 2 / np.sum(p * p)) * 0.05  # lines 0.05 Hz apart
    times = np.geomspace(2.0, 1e5, 40)
    mtvv = np.array([largest_running_rms(f, p, 1.0, t, bandwidth) for t in times])
    peak = np.array([largest_magnitude(f, p, t, bandwidth) for t in times])
    rms = math.sqrt(float(np.sum(p)))
    assert np.all(mtvv >= rms) and np.all(np.diff(mtvv) >= 0.0) and mtvv[-1] > 1.3 * rms
    assert np.all(peak >= rms) and np.all(np.diff(peak) >= 0.0) and peak[-1] > 3.0 * rms
    for scale in (1e-150, 1e150):  # the powers' scale leaves the shape, in the ratio to the r.m.s.
        assert largest_running_rms(f, scale * p, 1.0, times[30], bandwidth) == pytest.approx(
            math.sqrt(scale) * mtvv[30], rel=1e-12
        )
        assert largest_magnitude(f, scale * p, times[30], bandwidth) == pytest.approx(math.sqrt(scale) * peak[30], rel=1e-12)
    assert largest_running_rms(f, p, 1.0, 0.5, bandwidth) == rms  # no window fits: the record's r.m.s.
    assert largest_running_rms(f, 0.0 * p, 1.0, 1e4, bandwidth) == 0.0
    assert largest_magnitude(f, 0.0 * p, 1e4, bandwidth) == 0.0
