"""Ride comfort on random roads: the frequency-domain estimate, a working day in chunks, sweeps.

Oracles: an independent adaptive quadrature (scipy.integrate.quad) of ``|W|^2 |H_a|^2 S_z`` with
the transfer function solved here from the matrices; the closed-form scaling of a_w with G_d(n0);
one solve of the whole horizon for the chunked day; the frequency-domain estimate with the
statistical error of a finite record (Bendat & Piersol) for the time-domain a_w.
"""

from __future__ import annotations

import csv
import itertools
import math
import re
import warnings
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest
import tractor_fem as tf
import tractor_fem.comfort as cf
from scipy import integrate  # type: ignore[import-untyped, unused-ignore]
from tractor_fem.ride import PeriodicGround, ride_day, ride_estimate, ride_sweep
from tractor_fem.road import ISO8608_BAND, ISO8608_CLASSES, N0, CoarseProfileWarning, Road
from tractor_fem.seat import SeatParameters, add_seat

# These tests measure their own error against exact references, also on the deliberately coarse
# meshes of convergence fits; the predicted-error warning itself is tested in test_error_bounds.py.
pytestmark = pytest.mark.filterwarnings("ignore::tractor_fem.errors.CoarseMeshWarning")

# A day on a periodic road too short to ride as its class says so (ShortRoadWarning, tested in
# test_a_day_on_a_short_road_says_what_its_estimate_says); the tests of the day's own machinery
# ride such roads on purpose, to be quick, and compare with that road's own figures.
short_road_day = pytest.mark.filterwarnings("ignore::tractor_fem.errors.ShortRoadWarning")


def quad_oracle(model: tf.SuspensionModel, coordinate: int, g0: float, v: float, weighting: str = "Wk") -> float:
    """a_w^2 by adaptive quadrature, the transfer function solved directly from M, B, K (r = 1)."""
    m, b, k = model.mass, model.damping, model.stiffness
    r = np.ones(model.n_dof)
    w = cf.weighting(weighting)

    def integrand(f: float) -> float:
        om = 2 * math.pi * f
        x = np.linalg.solve(k - om**2 * m + 1j * om * b, (k + 1j * om * b) @ r)
        h_a = -(om**2) * x[coordinate]
        s_z = g0 * (f / v / N0) ** -2 / v
        return float(abs(h_a) ** 2 * w.magnitude([f])[0] ** 2 * s_z)

    lo, hi = ISO8608_BAND[0] * v, ISO8608_BAND[1] * v
    ev = np.linalg.eigvals(np.block([[np.zeros_like(m), np.eye(len(m))], [-np.linalg.solve(m, k), -np.linalg.solve(m, b)]]))
    peaks = sorted({float(e.imag) / (2 * math.pi) for e in ev if e.imag > 0 and lo < e.imag / (2 * math.pi) < hi})
    edges = [lo, *peaks, hi]
    total = 0.0
    for a, c in itertools.pairwise(edges):
        val, _ = integrate.quad(integrand, a, c, limit=2000, epsrel=1e-11, epsabs=0.0)
        total += val
    return total


@pytest.mark.parametrize(
    ("model", "coordinate", "road_class", "speed"),
    [
        (tf.SuspensionModel.paper(), 1, "C", 2.0),
        (tf.SuspensionModel.paper(), 1, "E", 5.0),
        (tf.SuspensionModel.quarter_car(), 0, "D", 15.0),
        (add_seat(tf.SuspensionModel.paper(), 1), 2, "D", 3.0),
    ],
)
def test_estimate_matches_adaptive_quadrature(model: tf.SuspensionModel, coordinate: int, road_class: str, speed: float) -> None:
    g0 = ISO8608_CLASSES[road_class][1]
    ref = math.sqrt(quad_oracle(model, coordinate, g0, speed))
    est = ride_estimate(model, road_class, speed, coordinate=coordinate)
    # rtol = 1e-4 on a_w; the stated quadrature error bounds the change of a_w^2
    assert est.quadrature_error <= 2e-4
    assert est.a_w == pytest.approx(ref, rel=2e-4)
    assert est.a8 == pytest.approx(est.a_w, rel=1e-14)  # 8 h exposure
    assert est.vdv == pytest.approx((3 * 8 * 3600) ** 0.25 * est.a_w, rel=1e-14)


def test_estimate_scales_with_road_roughness_and_exposure() -> None:
    model = tf.SuspensionModel.paper()
    c = ride_estimate(model, "C", 3.0, coordinate=1, exposure_time=2 * 3600.0)
    e = ride_estimate(model, "E", 3.0, coordinate=1, exposure_time=2 * 3600.0)
    assert e.a_w / c.a_w == pytest.approx(4.0, rel=1e-12)  # a_w ~ sqrt(G_d(n0)), G_E / G_C = 16
    assert c.a8 == pytest.approx(c.a_w * 0.5, rel=1e-14)  # sqrt(2 h / 8 h)
    assert c.exposure.time_to_a8_action == pytest.approx(8 * 3600 * (0.5 / c.a_w) ** 2, rel=1e-12)
    g = ride_estimate(model, 1.024e-3, 3.0, coordinate=1, exposure_time=2 * 3600.0)
    d = ride_estimate(model, "D", 3.0, coordinate=1, exposure_time=2 * 3600.0)
    assert g.a_w == pytest.approx(d.a_w, rel=1e-14)


def test_estimate_seat_and_two_contacts() -> None:
    base = tf.SuspensionModel.paper()
    seat = SeatParameters.typical()
    model = add_seat(base, 1, seat)
    est = ride_estimate(model, "D", 3.0, floor=1)
    assert est.a_w_floor is not None
    assert est.seat == pytest.approx(100 * est.a_w / est.a_w_floor, rel=1e-14)
    g0 = ISO8608_CLASSES["D"][1]
    assert est.a_w_floor == pytest.approx(math.sqrt(quad_oracle(model, 1, g0, 3.0)), rel=2e-4)
    # two contacts at zero offset, each with half the ground attachment, is one contact
    one = ride_estimate(base, "D", 3.0, coordinate=1)
    half = np.full((2, 2), 0.5)
    two = ride_estimate(base, "D", 3.0, coordinate=1, influence=half, offsets=(0.0, 0.0))
    assert two.a_w == pytest.approx(one.a_w, rel=2e-4)
    delayed = ride_estimate(base, "D", 3.0, coordinate=1, influence=half, wheelbase=2.5)
    assert delayed.a_w < one.a_w  # a delayed second half filters the input


@pytest.mark.filterwarnings("ignore::tractor_fem.errors.ExcitationWarning")  # rougher than any class
def test_an_estimate_scales_with_the_road_up_to_the_float64_range() -> None:
    # a_w goes as sqrt(G_d(n0)) and the statistical bandwidth not at all; B_s = (int S)^2 / int S^2
    # overflowed (an OverflowError) for a road of 1e297 m^3
    one = ride_estimate(SEATED, 1e-3, 3.0)
    huge = ride_estimate(SEATED, 1e297, 3.0)
    assert huge.a_w == pytest.approx(1e150 * one.a_w, rel=1e-13)
    assert huge.statistical_bandwidth == pytest.approx(one.statistical_bandwidth, rel=1e-12)
    # and towards underflow: B_s of a 1e-200 m^3 road was inf (the squares of its spectrum are 0)
    tiny = ride_estimate(SEATED, 1e-200, 3.0)
    assert tiny.a_w == pytest.approx(10**-98.5 * one.a_w, rel=1e-13)
    assert tiny.statistical_bandwidth == pytest.approx(one.statistical_bandwidth, rel=1e-12)


def test_an_estimate_at_a_crawl_keeps_the_quasi_static_scaling() -> None:
    # Far below the resonances a travel's transfer function is c w^2 and Wk's |W|^2 goes as f^4,
    # so over the band [n_min V, n_max V] of S_z = G_d n0^2 V / f^2 the travel r.m.s. goes as V^2
    # and a_w as V^4. The travel came from x_i - x_j of absolute transfer functions that cancel:
    # tractor_chain's was 3x too large at 1e-7 m/s, and at 1e-8 m/s the grid never converged.
    model = tf.SuspensionModel.tractor_chain()
    ref = ride_estimate(model, "C", 1e-5)
    for v in (1e-7, 1e-8, 1e-10):
        est = ride_estimate(model, "C", v)
        scale = v / 1e-5
        # each estimate within rtol = 1e-4 of its converged value: their ratio within 2 rtol
        assert est.a_w == pytest.approx(ref.a_w * scale**4, rel=2e-4)
        np.testing.assert_allclose(est.travel_rms, np.asarray(ref.travel_rms) * scale**2, rtol=2e-4)


def test_the_largest_values_over_a_short_exposure_grow_with_it_from_the_rms() -> None:
    # MTVV took the 1 - 1/N quantile of N windows: 0.03 a_w for N just above 1; the travel peak
    # took Davenport's asymptote where 2 nu0 T is just above 1: 2.7e7 times the r.m.s.
    est = ride_estimate(tf.SuspensionModel.paper(), "D", 3.0)
    b_s = est.statistical_bandwidth
    times = np.geomspace(0.5 / b_s, 20.0 / b_s, 60)
    mtvv = np.array([ride_estimate(tf.SuspensionModel.paper(), "D", 3.0, exposure_time=t).mtvv for t in times])
    assert np.all(mtvv >= est.a_w) and np.all(np.diff(mtvv) >= 0.0)
    assert mtvv[-1] > 1.2 * est.a_w  # 20 windows: above a_w
    short = np.geomspace(0.5, 20.0, 60)
    peaks = np.array([ride_estimate(tf.SuspensionModel.paper(), "D", 3.0, exposure_time=t).travel_peak[0] for t in short])
    rms = est.travel_rms[0]
    assert np.all(peaks >= rms) and np.all(np.diff(peaks) >= 0.0) and peaks[-1] < 4.0 * rms


def test_a_bump_crossed_during_the_warm_up_is_said_to_be_in_no_metric() -> None:
    # the default warm-up of 738.5 s passed a bump crossed at 3.3 s without a word: VDV 7.3e-4
    # against the 0.159 m/s^1.75 of the bump measured from the start
    import warnings

    model = tf.add_seat(tf.SuspensionModel.paper(), 1)
    road = Road.bump(10.0, 0.5, 0.05, speed=3.0)
    with pytest.warns(
        tf.ExcitationWarning,
        match=r"^road: the contact crosses the bump at 10 to 10.5 m during the warm-up \(it leaves it at t = 3.5 s, the measurement starts at t = 738.541 s\)",
    ):
        ride_day(model, road, 5.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", tf.ExcitationWarning)
        measured = ride_day(model, road, 5.0, warmup=0.0)  # from the start: measured, and quiet
        ride_day(model, Road.bump(10.0, 0.5, 0.05, speed=3.0), 5.0, warmup=3.4)  # crossed in part: measured in part
    assert measured.metrics.vdv > 0.1


def test_estimate_bad_input() -> None:
    model = tf.SuspensionModel.paper()
    with pytest.raises(ValueError, match="^exposure_time: must be > 0"):
        ride_estimate(model, "D", 3.0, exposure_time=0.0)
    with pytest.raises(ValueError, match="^exposure_time: must be > 0"):
        ride_estimate(model, "D", 3.0, exposure_time=-1.0)
    with pytest.raises(ValueError, match="Wk"):
        ride_estimate(model, "D", 3.0, weighting="Wz")
    with pytest.raises(ValueError, match="^speed"):
        ride_estimate(model, "D", -1.0)
    with pytest.raises(ValueError, match="^coordinate"):
        ride_estimate(model, "D", 3.0, coordinate=5)
    with pytest.raises(ValueError, match="^offsets"):
        ride_estimate(model, "D", 3.0, offsets=(0.0, 2.0))
    with pytest.raises(ValueError, match="^exposure_time: a daily exposure is at most 24 h = 86400 s, got 90000 s$"):
        ride_estimate(model, "D", 3.0, exposure_time=90000.0)
    with pytest.raises(ValueError, match="^decoupling: expected one of 'coupled', 'rayleigh', 'diagonal', got 'modal'$"):
        ride_estimate(model, "D", 3.0, decoupling="modal")
    # Found by a review: bare NumPy errors, silent casts, an OOM kill, a ZeroDivisionError.
    half = [[0.5, 0.5], [0.5, 0.5]]
    for influence, error, text in [
        ("ab", TypeError, "^influence: expected a real \\(2, n_contacts\\) matrix, got str$"),
        ([[1, 2], [1]], ValueError, "^influence: expected a real \\(2, n_contacts\\) matrix, got a ragged"),
        (np.ones((2, 1)) * (1 + 1j), TypeError, "^influence: expected real numbers, got complex$"),
        ([True, True], TypeError, "^influence: expected real numbers, got dtype bool$"),
        (np.ones((2, 0)), ValueError, "^influence: expected a \\(2, n_contacts\\) matrix with at least one contact"),
        ([np.nan, 1.0], ValueError, "^influence: entries must be finite$"),
    ]:
        with pytest.raises(error, match=text):
            ride_estimate(model, "D", 3.0, influence=influence)
    with pytest.raises(TypeError, match="^offsets: expected real numbers, got dtype <U1$"):
        ride_estimate(model, "D", 3.0, influence=half, offsets=["a", "b"])
    with pytest.raises(ValueError, match="^speed: 4.94066e-324 m/s puts the road's band .* below the normal float64 range$"):
        ride_estimate(model, "D", 5e-324)
    with pytest.raises(ValueError, match="^band: 0.01 m/s puts the road's band \\(1e-307-1 cycles/m\\) at 1e-309-0.01 Hz"):
        ride_estimate(model, "D", 0.01, band=(1e-307, 1.0))
    with pytest.raises(ValueError, match="^speed: 1e\\+300 m/s puts the road's band .* above the 1.035e\\+152 Hz at which"):
        ride_estimate(model, "D", 1e300)  # it named the frequencies, which the user did not give
    with pytest.raises(ValueError, match="^band: 3 m/s puts the road's band \\(0.011-1e\\+300 cycles/m\\)"):
        ride_estimate(model, "D", 3.0, band=(0.011, 1e300))
    with pytest.raises(ValueError, match="^speed: 4.94066e-324 m/s is below the normal float64 range$"):
        tf.response_psd(model, "D", 5e-324, [1.0])
    # contacts 1e7 m apart (a wheelbase in mm for m) ripple every 3e-7 Hz: refused before any work
    with pytest.raises(
        MemoryError,
        match=r"^the frequency grid of 451040002 frequencies \(16 per 3e-07 Hz ripple of contacts 1e\+07 m apart: wheelbase, offsets\) needs",
    ):
        ride_estimate(model, "D", 3.0, influence=half, wheelbase=1e7)
    # a band so wide that f_hi / f_lo overflows gave an OverflowError of the grid, and one whose
    # road PSD overflows at its low end ran every refinement on NaN, then blamed rtol
    with pytest.raises(
        ValueError, match=r"^road: the response PSD at 3e-300 Hz \(1e-300 cycles/m\) is beyond float64 .*; narrow the band$"
    ):
        ride_estimate(model, "D", 3.0, band=(1e-300, 2.83))
    wide = ride_estimate(model, "D", 3.0, band=(1e-100, 1e100))  # Wk leaves out what lies beyond ISO's band
    assert wide.a_w == pytest.approx(ride_estimate(model, "D", 3.0).a_w, rel=2e-4)


def test_estimate_coupled_is_the_exact_default() -> None:
    # "coupled" names the exact transfer functions, as None does (the default); the paper's
    # Rayleigh quotient stays available and is far off for the seated model (a_w ~ 12x low)
    exact = ride_estimate(SEATED, "D", 3.0, floor=1)
    named = ride_estimate(SEATED, "D", 3.0, floor=1, decoupling="coupled")
    assert exact.decoupling is None and named.decoupling is None
    assert named.a_w == exact.a_w and named.seat == exact.seat
    with pytest.warns(tf.DecouplingWarning, match=r"^decoupling='rayleigh' .* differ from the exact ones") as caught:
        rayleigh = ride_estimate(SEATED, "D", 3.0, floor=1, decoupling="rayleigh")
    assert rayleigh.decoupling == "rayleigh" and rayleigh.a_w < 0.2 * exact.a_w
    # said once, for the finest grid (it was said for every refinement, seven times)
    assert len([w for w in caught if issubclass(w.category, tf.DecouplingWarning)]) == 1


def test_statistical_error_formula() -> None:
    with pytest.warns(tf.DecouplingWarning):
        est = ride_estimate(tf.SuspensionModel.paper(), "D", 3.0, coordinate=1, decoupling="rayleigh")
    assert est.road_period is None  # a class letter: no profile, no period
    nu = 2.0 * est.statistical_bandwidth * 100.0
    assert est.degrees_of_freedom(100.0) == pytest.approx(nu, rel=1e-15)
    assert est.statistical_error(100.0) == tf.ride.chi_root_error(est.degrees_of_freedom(100.0))
    # the first-order figure 1 / (2 sqrt(B_s T)), to its next term: a factor sqrt(1 - 1 / (4 nu))
    first = 0.5 / math.sqrt(est.statistical_bandwidth * 100.0)
    assert est.statistical_error(100.0) == pytest.approx(first * math.sqrt(1.0 - 0.25 / nu), rel=1.0 / nu**2)
    assert est.statistical_error(100.0, period=None) == est.statistical_error(100.0)
    # a record much shorter than 1 / B_s: below 100 % (the first-order figure passes it)
    short = 0.1 / est.statistical_bandwidth
    assert 0.5 / math.sqrt(est.statistical_bandwidth * short) > 1.5 > 1.0 > est.statistical_error(short) > 0.8
    assert est.statistical_error(400.0, period=400.0) == 0.0
    assert est.statistical_error(100.0, period=400.0) < est.statistical_error(100.0)
    with pytest.raises(ValueError, match="^period: expected a period in s, None or 'road', got 'x'$"):
        est.statistical_error(100.0, period="x")


def test_statistical_error_of_a_generated_road_is_periodic() -> None:
    # a generated road of L m at V m/s drives a response of period L / V: a record of it has the
    # periodic error sqrt((1/T - 1/T_p) / B_s) / 2 by default, zero over the whole period
    road = Road.iso8608("D", speed=3.0, length=600.0, seed=4)
    with pytest.warns(tf.ShortRoadWarning, match=r"^road: a road of 600 m repeats every 200 s at 3 m/s"):  # 0.005 Hz lines
        est = ride_estimate(SEATED, road, floor=1)
    assert est.road_period == pytest.approx(200.0, rel=1e-14)
    b_s = est.statistical_bandwidth
    assert est.degrees_of_freedom(50.0) == pytest.approx(2.0 * b_s / (1 / 50.0 - 1 / 200.0), rel=1e-14)
    assert est.statistical_error(50.0) == tf.ride.chi_root_error(est.degrees_of_freedom(50.0))
    assert est.statistical_error(200.0) == 0.0 and est.degrees_of_freedom(200.0) == math.inf
    assert est.degrees_of_freedom(50.0, period=None) == pytest.approx(2.0 * b_s * 50.0, rel=1e-14)
    # the record for 5 % (nu = 200): within the period, and 100 / B_s s without it
    assert est.statistical_error(est.record_for(200.0)) == pytest.approx(0.05, rel=1e-3)
    assert est.record_for(200.0) < 200.0
    assert est.record_for(200.0, period=None) == pytest.approx(100.0 / b_s, rel=1e-14)


@pytest.mark.parametrize("nu", [0.3, 1.0, 2.0, 10.0, 99.0, 100.0, 101.0, 1e4, 1e12])
def test_chi_root_error_is_the_spread_of_the_root_of_a_chi_square(nu: float) -> None:
    # against 50-digit arithmetic: sqrt(1 - E^2), E = sqrt(2 / nu) Gamma((nu + 1) / 2) / Gamma(nu / 2).
    # Below nu = 100 the log-gammas (about nu ln nu / 2) cancel to eps * 150 / (1 - E^2) = 6e-12.
    import mpmath

    with mpmath.workdps(50):
        v = mpmath.mpf(nu)
        e = mpmath.sqrt(2 / v) * mpmath.gamma((v + 1) / 2) / mpmath.gamma(v / 2)
        exact = float(mpmath.sqrt(1 - e**2))
    assert tf.ride.chi_root_error(nu) == pytest.approx(exact, rel=1e-11)


def test_chi_root_error_is_what_samples_give() -> None:
    # sqrt(chi^2_nu / nu) sampled 4e5 times: its standard deviation within 5 of its own sampling
    # errors (that of a standard deviation: sigma sqrt((kurtosis - 1) / (4 N)), kurtosis <= 9 here)
    rng = np.random.default_rng(7)
    n = 400_000
    for nu in (0.3, 3.0, 30.0):
        x = np.sqrt(rng.chisquare(nu, n) / nu)
        sigma = tf.ride.chi_root_error(nu)
        assert float(np.std(x)) == pytest.approx(sigma, rel=5.0 * math.sqrt(8.0 / (4 * n)))


# ---- sweeps --------------------------------------------------------------------------------


def test_sweep_matches_single_estimates_and_best() -> None:
    grid = {"k1": [6000.0, 9000.0], "b1": [300.0, 1200.0]}
    res = ride_sweep(grid, road_class="D", speeds=[2.0, 4.0])
    assert len(res.table) == 8
    for _, row in res.table.iterrows():
        model = tf.SuspensionModel.two_dof(m1=425.0, m2=225.0, k1=row.k1, k2=5350.0, b1=row.b1, b2=1.0)
        e = ride_estimate(model, "D", row.speed, coordinate=1)
        assert row.a_w == pytest.approx(e.a_w, rel=1e-14)
        assert row.a8 == pytest.approx(e.a8, rel=1e-14)
        assert row.travel_peak == pytest.approx(e.travel_peak[0], rel=1e-14)
    best = res.best("a8")
    assert best["a8"] == pytest.approx(float(res.table.a8.min()))


def test_sweep_seat_parameters_and_executor() -> None:
    grid = {"seat_frequency": [1.0, 1.6], "seat_damping": [0.25]}
    local = ride_sweep(grid, road_class="D", speeds=[3.0])
    with ThreadPoolExecutor(max_workers=2) as ex:
        pooled = ride_sweep(grid, road_class="D", speeds=[3.0], executor=ex, cases_per_task=1)
    assert pooled.runner == "concurrent:ThreadPoolExecutor"
    np.testing.assert_array_equal(pooled.table.a_w.to_numpy(), local.table.a_w.to_numpy())
    seat = SeatParameters.typical(natural_frequency=1.6, damping_ratio=0.25)
    e = ride_estimate(add_seat(tf.SuspensionModel.paper(), 1, seat), "D", 3.0, floor=1)
    assert float(local.table.a_w.iloc[1]) == pytest.approx(e.a_w, rel=1e-14)
    assert float(local.table.seat.iloc[1]) == pytest.approx(e.seat, rel=1e-14)


def test_sweep_bad_input() -> None:
    with pytest.raises(ValueError, match="^grid: k9: unknown parameter"):
        ride_sweep({"k9": [1.0]})
    with pytest.raises(ValueError, match="^road_class"):
        ride_sweep({"k1": [1.0e4]}, road_class="Q")
    with pytest.raises(ValueError, match="^exposure_time"):
        ride_sweep({"k1": [1.0e4]}, exposure_time=0.0)
    with pytest.raises(ValueError, match="^exposure_time: a daily exposure is at most 24 h"):
        ride_sweep({"k1": [1.0e4]}, exposure_time=1e9)
    with pytest.raises(ValueError, match="^decoupling: expected one of"):
        ride_sweep({"k1": [1.0e4]}, decoupling="modal")
    with pytest.raises(TypeError, match="^executor"):
        ride_sweep({"k1": [1.0e4]}, executor=object())
    # each of these ran: an empty table for cases_per_task=-1, a seat_on without a seat ignored,
    # or a bare TypeError / KeyError / MemoryError (1e12 cases spent 9 s building the case list)
    with ThreadPoolExecutor(max_workers=1) as ex:
        with pytest.raises(ValueError, match=r"^cases_per_task: must be >= 1, got -1$"):
            ride_sweep({"k1": [5000.0, 6000.0]}, executor=ex, cases_per_task=-1)
        with pytest.raises(TypeError, match="^cases_per_task: expected an integer"):
            ride_sweep({"k1": [5000.0]}, executor=ex, cases_per_task=1.5)
    with pytest.raises(TypeError, match="^model: expected None, a SuspensionModel, a callable or a dict"):
        ride_sweep({"k1": [5000.0]}, model="paper")
    with pytest.raises(ValueError, match="^model: unknown parameter 'k3'"):
        ride_sweep({"k1": [5000.0]}, model={"k3": 1.0})
    with pytest.raises(ValueError, match="^seat_on: given without a seat"):
        ride_sweep({"k1": [5000.0]}, seat_on=5)
    with pytest.raises(TypeError, match="^grid: expected parameter names"):
        ride_sweep({1: [1.0]})
    with pytest.raises(MemoryError, match="^ride sweep of 1000000000000 cases"):
        ride_sweep({"k1": np.linspace(1e3, 1e4, 10**4), "b1": np.linspace(1, 2, 10**4), "k2": np.linspace(1e3, 1e4, 10**4)})
    with pytest.raises(ValueError, match=r"^metric: column 'seat' has no value in any case"):
        ride_sweep({"k1": [5000.0]}).best("seat")


def test_a_sweeps_dict_model_keeps_the_papers_other_parameters_and_seat_true_takes_seat_keys() -> None:
    """model={"k2": 6000} was two_dof's TypeError for four missing arguments; seat=True with a
    seat_mass grid was refused as if a SeatParameters fixed the mass."""
    res = ride_sweep({"k1": [5000.0]}, model={"k2": 6000.0}, speeds=[3.0])
    e = ride_estimate(
        tf.SuspensionModel.two_dof(m1=425.0, m2=225.0, k1=5000.0, k2=6000.0, b1=20.0, b2=1.0), "D", 3.0, coordinate=1
    )
    assert float(res.table.a8.iloc[0]) == pytest.approx(e.a8, rel=1e-14)
    seated = ride_sweep({"seat_mass": [10.0, 20.0]}, seat=True, speeds=[3.0])
    for i, mass in enumerate((10.0, 20.0)):
        model = add_seat(tf.SuspensionModel.paper(), 1, SeatParameters.typical(seat_mass=mass))
        assert float(seated.table.a8.iloc[i]) == pytest.approx(ride_estimate(model, "D", 3.0, floor=1).a8, rel=1e-14)


# ---- a working day in chunks ---------------------------------------------------------------

SEATED = add_seat(tf.SuspensionModel.paper(), 1)


def _periodic(road_class: str, speed: float, period: float, seed: int) -> PeriodicGround:
    return PeriodicGround.of(Road.iso8608(road_class, speed=speed, length=speed * period, seed=seed))


def test_a_period_longer_than_its_base_road_is_refused_by_name() -> None:
    # accepted, then a mid-day failure naming t or ground, after chunks were solved
    road = Road.iso8608("D", speed=3.0, length=100.0, seed=1)
    with pytest.raises(ValueError, match=r"^period: the base road covers t = 0 to 33.3333 s; one period of 50 s from t0 = 0 s"):
        PeriodicGround(road, 50.0)
    PeriodicGround(road, 100.0 / 3.0)  # one period exactly: accepted


def test_periodic_ground_repeats_the_profile() -> None:
    road = Road.iso8608("D", speed=2.0, length=200.0, seed=3)
    g = PeriodicGround.of(road)
    assert g.period == pytest.approx(100.0, rel=1e-14)
    t = np.array([0.0, 12.3, 57.0, 99.9])
    np.testing.assert_allclose(g.displacement(t + 300.0), road.displacement(t), rtol=0, atol=1e-12)
    np.testing.assert_allclose(g.velocity(t + 100.0), road.velocity(t), rtol=0, atol=1e-9)


@pytest.mark.filterwarnings("ignore::tractor_fem.errors.DecouplingWarning")  # a modal decoupling on request
@short_road_day
@pytest.mark.parametrize("decoupling", ["coupled", "rayleigh"])
def test_chunked_day_reproduces_one_solve(decoupling: str) -> None:
    ground = _periodic("D", 3.0, 100.0, 5)
    kw = {} if decoupling == "coupled" else {"decoupling": decoupling}  # the default is the exact solve
    day = ride_day(SEATED, ground, 60.0, floor=1, chunk_seconds=7.0, keep_histories=True, warmup=0.0, **kw)
    assert day.n_chunks == 9 and day.n_elements == 60_000 and day.decoupling == decoupling
    # one solve from the same start: at rest on the ground under it
    z0 = ground.displacement(np.zeros(1))[0]
    one = tf.forced_response(
        SEATED,
        (0.0, 60.0),
        60_000,
        initial=(np.full(3, z0), np.zeros(3)),
        ground=ground,
        derivatives="flux",
        decoupling=decoupling,
    )
    assert day.t is not None and day.x is not None and day.v is not None and day.a is not None
    assert one.v is not None and one.a is not None
    np.testing.assert_allclose(day.t, one.t, rtol=1e-13, atol=1e-12)
    for mine, ref in ((day.x, one.x), (day.v, one.v), (day.a, one.a)):
        err = float(np.max(np.abs(mine - ref))) / float(np.max(np.abs(ref)))
        assert err < 1e-10, err
    # the metrics: the one-shot history through the same digital weighting (from the node at
    # t = 0, as the day's filter), measured from the next node on, fed in one go
    dig = cf.weighting("Wk").digital(1000.0)
    ref_m = cf.ride_metrics(dig.apply(one.a[:, 2])[1:], 1e-3, weighting=None)
    for name in ("a_w", "vdv", "mtvv", "peak"):
        assert getattr(day.metrics, name) == pytest.approx(getattr(ref_m, name), rel=1e-9)
    ref_floor = cf.ride_metrics(dig.apply(one.a[:, 1])[1:], 1e-3, weighting=None)
    assert day.seat == pytest.approx(100 * ref_m.a_w / ref_floor.a_w, rel=1e-9)
    assert day.travel_peak[0] == pytest.approx(float(np.max(np.abs(one.x[1:, 0] - one.x[1:, 1]))), rel=1e-9)
    # running r.m.s. trace: the linear 1 s form at every full second
    t_ref, r_ref = cf.running_rms(dig.apply(one.a[:, 2])[1:], 1e-3)
    every = np.isclose(np.mod(t_ref + 1e-3, 1.0), 0.0, atol=1e-9) | np.isclose(np.mod(t_ref + 1e-3, 1.0), 1.0, atol=1e-9)
    np.testing.assert_allclose(day.running_rms, r_ref[every], rtol=1e-9)


def _line_sum(model: tf.SuspensionModel, coordinate: int, ground: PeriodicGround, weighting: str, decoupling: str) -> float:
    """The mean square over one full period of the weighted steady-state response to the driven
    profile: the generated lines ``n_k = k / L`` of the samples, seen through the linear
    interpolation between samples (spacing dx), which passes a line at n with the factor
    ``sinc^2(n dx)`` and adds images at ``m / dx +- n`` with ``sinc^2(m +- n dx)`` (m = 1, 2 kept)."""
    from tractor_fem.frequency import frequency_response

    prof = ground.base._random()
    speed = ground.base.speed.value
    length = prof.extent[1] - prof.extent[0]
    n_samples = prof.heights.size - 1
    dx = length / n_samples
    c = np.fft.rfft(prof.heights[:-1])[1:] / n_samples
    n = np.arange(1, c.size + 1) / length
    keep = np.abs(c) > 0
    n, c = n[keep], c[keep]
    w = cf.weighting(weighting)
    total = 0.0
    for m in (0, 1, -1, 2, -2):
        f = np.abs(n + m / dx) * speed
        gain = np.sinc(n * dx + m) ** 2
        fr = frequency_response(model, f, outputs=[("a", coordinate)], decoupling=decoupling)
        # a line of amplitude A has mean square A^2 / 2 = 2 |c_k|^2
        total += float(np.sum(np.abs(fr.H[:, 0, 0]) ** 2 * w.magnitude(f) ** 2 * 2.0 * np.abs(c) ** 2 * gain**2))
    return total


@pytest.mark.filterwarnings("ignore::tractor_fem.errors.DecouplingWarning")  # both domains decoupled alike
@pytest.mark.parametrize(("road_class", "speed", "seed"), [("C", 2.0, 11), ("C", 5.0, 12), ("E", 2.0, 13), ("E", 5.0, 14)])
def test_time_domain_matches_frequency_domain(road_class: str, speed: float, seed: int) -> None:
    model, c, dec = tf.SuspensionModel.paper(), 1, "rayleigh"
    period = 200.0
    ground = _periodic(road_class, speed, period, seed)
    est = ride_estimate(model, road_class, speed, coordinate=c, decoupling=dec)
    # 1. A full period: no statistical error; what is left is the line spectrum of the driven
    # (linearly interpolated) profile against the integral, computed here, and the digital
    # weighting against the analog one, the time mesh and the start-up transient, bounded here.
    full = ride_day(model, ground, period, coordinate=c, warmup=20.0, decoupling=dec)
    lines = math.sqrt(_line_sum(model, c, ground, "Wk", dec))
    w = cf.weighting("Wk")
    dig = w.digital(1000.0)
    f = est.frequency
    ratio = np.abs(dig.frequency_response(f)) ** 2 / w.magnitude(f) ** 2
    digital_bias = abs(float(np.trapezoid(est.weighted_psd * (ratio - 1.0), f) / np.trapezoid(est.weighted_psd, f))) / 2
    f_top = speed * ISO8608_BAND[1]
    mesh = (2 * math.pi * min(f_top, 10.0) * 1e-3) ** 2 / 12  # linear elements: O((w h)^2) at the top of the response
    transient = math.exp(-0.5 * 1.0 * 20.0)  # slowest decoupled mode decays as exp(-B_1 t / 2), B_1 ~ 1 /s
    budget = digital_bias + mesh + transient + 1e-6
    assert full.metrics.a_w == pytest.approx(lines, rel=3 * budget)
    line_vs_integral = abs(lines / est.a_w - 1.0)
    assert full.metrics.a_w == pytest.approx(est.a_w, rel=line_vs_integral + 3 * budget)
    # 2. Shorter windows: the statistical error of a record of T s of a period-T_p signal
    for horizon in (period / 8, period / 2):
        part = ride_day(model, ground, horizon, coordinate=c, warmup=20.0, decoupling=dec)
        sigma = est.statistical_error(horizon, period=period)
        assert abs(part.metrics.a_w / est.a_w - 1.0) <= 3.5 * sigma + line_vs_integral + 3 * budget
        assert sigma > 20 * (line_vs_integral + budget)  # the statistical error dominates the short windows


def _budget(speed: float, est: tf.ride.RideEstimate, transient: float) -> float:
    """The bias of the day's a_w against the steady-state line sum: the digital weighting against
    the analog one, the linear elements' O((w h)^2) at the top of the response (1 kHz), and the
    start transient left (``transient`` of its amplitude)."""
    w = cf.weighting("Wk")
    f = est.frequency
    ratio = np.abs(w.digital(1000.0).frequency_response(f)) ** 2 / w.magnitude(f) ** 2
    digital_bias = abs(float(np.trapezoid(est.weighted_psd * (ratio - 1.0), f) / np.trapezoid(est.weighted_psd, f))) / 2
    mesh = (2 * math.pi * min(speed * ISO8608_BAND[1], 10.0) * 1e-3) ** 2 / 12
    return digital_bias + mesh + transient + 1e-6


@short_road_day
def test_default_day_is_exact() -> None:
    # The paper's model with the typical seat on a class-D road at 3 m/s, the road 1500 m long:
    # over a whole period T_p = 500 s there is no statistical error, and the default day (exact
    # coupled solve, default warm-up) must give the steady-state line sum of the driven profile
    # (computed here from the exact transfer function) within the bias budget, and so the exact
    # frequency-domain estimate within the lines' own discretisation of the integral (1/L apart;
    # the seated model's slowest mode, a damping ratio of 0.0025 at 0.40 Hz, is 0.002 Hz wide).
    speed, period = 3.0, 500.0
    ground = _periodic("D", speed, period, 1)
    est = ride_estimate(SEATED, "D", speed, floor=1)  # decoupling None: exact
    day = ride_day(SEATED, ground, period, floor=1)
    assert day.decoupling == "coupled"
    assert 0.01 * (1 - 1e-5) <= day.transient_fraction <= 0.01  # warm-up rounded up to a whole 1 ms element
    lines = math.sqrt(_line_sum(SEATED, 2, ground, "Wk", None))
    budget = _budget(speed, est, day.transient_fraction)
    assert day.metrics.a_w == pytest.approx(lines, rel=3 * budget)
    line_vs_integral = abs(lines / est.a_w - 1.0)
    assert line_vs_integral < 0.05  # L = 1500 m resolves the resonance
    assert day.metrics.a_w == pytest.approx(est.a_w, rel=line_vs_integral + 3 * budget)
    # the paper's Rayleigh quotient stays available on request, and is far from it
    with pytest.warns(tf.DecouplingWarning, match="decoupling='rayleigh'"):
        rayleigh = ride_day(SEATED, ground, period, floor=1, decoupling="rayleigh")
    assert rayleigh.decoupling == "rayleigh" and rayleigh.metrics.a_w < 0.2 * est.a_w


def test_an_estimate_of_a_road_is_the_ride_on_that_road() -> None:
    # A 600 m road at 3 m/s repeats every 200 s; its lines 0.005 Hz apart straddle the seated
    # model's slowest mode (0.40 Hz, 0.002 Hz wide at half power), so the ride on it is 23 % below
    # the ride on its class's continuous spectrum. The estimate of the road must be the ride on
    # the road (its line sum), with the class's figure beside it and a warning; it was the class's.
    speed, length = 3.0, 600.0
    road = Road.iso8608("D", speed=speed, length=length, seed=4)
    with pytest.warns(
        tf.ShortRoadWarning,
        match=r"^road: a road of 600 m repeats every 200 s at 3 m/s, and its spectral lines 0\.005 Hz apart do not "
        r"resolve the resonance at 0\.402 Hz \(0\.00198 Hz wide at half power\): a_w on this road is 0\.3571 m/s\^2 "
        r"against 0\.4659 on its class's continuous spectrum \(-23\.3 %; the travel x0 - x1: -25\.\d %\); "
        r"a road of at least 2549 m rides as its class \(ride\.resolving_length\)$",
    ) as est_said:
        est = ride_estimate(SEATED, road)
    cls = ride_estimate(SEATED, "D", speed)
    assert est.a_w_class == cls.a_w == cls.a_w_class
    # the line sum from the samples' own FFT, the interpolation's images included (test helper),
    # as the estimate has them (below 1e-15 of a_w here)
    ground = PeriodicGround.of(road)
    assert est.a_w == pytest.approx(math.sqrt(_line_sum(SEATED, 2, ground, "Wk", None)), rel=1e-12)
    assert est.a_w < 0.8 * cls.a_w
    # its spectrum is the lines k V / L (and their images, far above), their powers over the
    # spacing; the sum is exact
    lines = est.frequency[est.frequency <= ISO8608_BAND[1] * speed]
    assert lines.size > 1000 and np.all(np.diff(est.frequency) > 0)
    np.testing.assert_allclose(np.diff(lines), speed / length, rtol=1e-9)
    assert float(np.sum(est.weighted_psd)) * speed / length == pytest.approx(est.a_w**2, rel=1e-12)
    assert est.quadrature_error == 0.0
    # the day over one whole period (no statistical error) measures the road's figure, and says
    # what the estimate says of the road
    with pytest.warns(tf.ShortRoadWarning) as day_said:
        day = ride_day(SEATED, ground, length / speed)
    assert [str(w.message) for w in day_said if w.category is tf.ShortRoadWarning] == [
        str(w.message) for w in est_said if w.category is tf.ShortRoadWarning
    ]
    assert day.metrics.a_w == pytest.approx(est.a_w, rel=3 * _budget(speed, cls, day.transient_fraction))
    assert abs(day.metrics.a_w / cls.a_w - 1.0) > 0.2


def test_a_day_on_a_short_road_says_what_its_estimate_says() -> None:
    # A PeriodicGround of a generated road drives the road's lines: ride_day gives the
    # estimate's ShortRoadWarning where they are too sparse (the message is checked against the
    # estimate's in test_an_estimate_of_a_road_is_the_ride_on_that_road). A road long enough, a
    # ground repeated with another period than its road's and a road with a bump on it (neither
    # is the sum over the road's lines) are not judged by it.
    import warnings

    short = Road.iso8608("D", speed=3.0, length=600.0, seed=4)
    with pytest.warns(tf.ShortRoadWarning, match=r"^road: a road of 600 m repeats every 200 s at 3 m/s"):
        ride_day(SEATED, PeriodicGround.of(short), 2.0, warmup=0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", tf.ShortRoadWarning)
        ride_day(SEATED, PeriodicGround.of(Road.iso8608("D", speed=3.0, length=3000.0, seed=4)), 2.0, warmup=0.0)
        ride_day(SEATED, PeriodicGround(short, 150.0), 2.0, warmup=0.0)
        bumped = short + Road.bump(at=30.0, length=0.5, height=0.02, speed=3.0)
        ride_day(SEATED, PeriodicGround(bumped, 200.0), 2.0, warmup=0.0)
    # a model whose estimate cannot be formed (a grid that does not converge for damping of
    # 1e-6 N s/m) still rides: the check only warns (it made the day fail)
    feeble = tf.SuspensionModel.two_dof(m1=425.0, m2=225.0, k1=7500.0, k2=5350.0, b1=1e-6, b2=1e-6)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tf.errors.TractorFemWarning)
        assert ride_day(feeble, PeriodicGround.of(short), 2.0, warmup=0.0).metrics.a_w > 0.0
    # a bad input is said before the check is paid for (and not hidden behind its warning)
    with pytest.raises(ValueError, match=r"^elements_per_second: warmup and duration must each be a whole number of elements"):
        ride_day(SEATED, PeriodicGround.of(short), 10.0005, warmup=0.0)
    # two contacts on the short road: the estimate with the same offsets judges it
    with pytest.warns(tf.ShortRoadWarning, match=r"^road: a road of 600 m"):
        ride_day(tf.SuspensionModel.paper(), PeriodicGround.of(short), 2.0, warmup=0.0, influence=np.eye(2), offsets=(0.0, 2.5))


@short_road_day
def test_a_days_warnings_are_judged_for_the_day_not_for_its_chunks() -> None:
    # A 1.59 Hz mode with damping ratio 7e-5 (and 0.58 Hz, 1.1e-5) at 820 elements/s, a day of
    # 100 + 600 s. Each chunk's solve judged the phase error accumulated over its own horizon:
    # predicted 0.0111 over 60 s, past the 1 % of a CoarseMeshWarning, and 0.0009 over 5 s, so
    # the same day gave eleven warnings (each naming the elements of one chunk) or none. The
    # verdicts that depend on the horizon are now the day's own: the same whatever the chunks.
    import warnings

    from tractor_fem import diagnostics

    model = tf.SuspensionModel.two_dof(m1=425.0, m2=225.0, k1=13350.0, k2=9520.0, b1=0.2, b2=0.05)
    ground = PeriodicGround.of(Road.iso8608("C", speed=3.0, length=3000.0, seed=1))

    def day(chunk: float, **kw: object) -> tuple[object, list[tuple[type[Warning], str]]]:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            d = ride_day(model, ground, 600.0, warmup=100.0, elements_per_second=820.0, chunk_seconds=chunk, **kw)  # type: ignore[arg-type]
        return d, [(w.category, str(w.message)) for w in caught if not issubclass(w.category, tf.ShortRoadWarning)]

    (long_day, long_said), (short_day, short_said) = day(60.0), day(5.0)
    # The metrics do not depend on the phase of the motion: no warning about it. The same day on
    # elements of degree 2 (relative frequency error C_2 (omega h)^4 = 1.5e-11 for the 1.59 Hz
    # mode, and the same digital weighting at the same rate) measures the mesh's own error of a_w
    # and VDV: it is the stationary response's, below the relative frequency error
    # C_1 (2 pi f2 h)^2 = 0.0245 of linear elements at the weighting's upper band limit
    # f2 = 100 Hz, far below the 0.13 that the phase error over the day predicts (measured:
    # 2.1e-4 and 6.1e-4).
    assert long_said == short_said == []
    assert long_day.metrics.a_w == pytest.approx(short_day.metrics.a_w, rel=1e-12)  # type: ignore[attr-defined]
    fine, _ = day(60.0, order=2)
    bound = diagnostics.ORDER_CONSTANTS[1] * (2 * math.pi * 100.0 / 820.0) ** 2
    for metric in ("a_w", "vdv"):
        got, ref = getattr(long_day.metrics, metric), getattr(fine.metrics, metric)  # type: ignore[attr-defined]
        assert abs(got / ref - 1.0) < bound, metric
    # The histories do carry the phase: judged once, for the day, as one solve of the whole day
    # judges it (the same predicted error), and named by what sets the mesh.
    whole = diagnostics.check_coupled(model.mass, model.damping, model.stiffness, 0.0, 700.0, 574000, "initial", warn=False)
    phase = [t for t in whole if diagnostics.PHASE_DRIFT in t]
    assert len(phase) == 1
    predicted = re.search(r"predicted relative error (\S+) ", phase[0])
    assert predicted is not None and float(predicted.group(1)) > 0.1
    (_, kept_long), (_, kept_short) = day(60.0, keep_histories=True), day(5.0, keep_histories=True)
    assert kept_long == kept_short
    assert [c for c, _ in kept_long] == [tf.CoarseMeshWarning]
    assert re.fullmatch(
        r"elements_per_second: eigenvalues -0\.0006968 \+/- 9\.992i 1/s: 820 elements/s are too coarse for the histories of "
        rf"the day of 700 s \(warm-up and duration\): predicted relative error {re.escape(predicted.group(1))} from the "
        r"accumulated phase error; about \d+(\.\d+)? elements/s bring it under 0\.001 \(the metrics do not depend on the phase\)",
        kept_long[0][1],
    ), kept_long[0][1]
    # A modal decoupling's departure is judged over the day too, once.
    (_, modal_long), (_, modal_short) = day(60.0, decoupling="rayleigh"), day(5.0, decoupling="rayleigh")
    assert modal_long == modal_short
    assert [c for c, _ in modal_long] == [tf.DecouplingWarning]
    assert "over the 700 s horizon" in modal_long[0][1]
    # Whether a contact meets a bump is the day's verdict too: a bump crossed at t = 50 s and one
    # beyond the day (reached at t = 166.7 s). Chunks of 10 s said of the first eleven times that
    # the contact had not reached it or had passed it.
    bumps = Road.bump(at=150.0, length=0.5, height=0.05, speed=3.0) + Road.bump(at=500.0, length=0.5, height=0.05, speed=3.0)
    said = []
    for chunk in (60.0, 10.0):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            ride_day(model, bumps, 100.0, warmup=20.0, elements_per_second=820.0, chunk_seconds=chunk)
        said.append([(w.category, str(w.message)) for w in caught])
        assert all(w.filename == __file__ for w in caught)  # at the call, not inside the package
    assert (
        said[0]
        == said[1]
        == [
            (
                tf.ExcitationWarning,
                "road: the contact has not reached the bump at 500 to 500.5 m by the last node t = 120 s "
                "(it reaches it at t = 166.667 s): its input is constant over the mesh",
            )
        ]
    )
    # a bump crossed too fast for the mesh is the chunk's own verdict (on the mesh there), said
    # at the call too: it pointed inside ride_day
    sharp = Road.bump(at=150.0, length=0.01, height=0.01, speed=3.0)
    with pytest.warns(tf.CoarseMeshWarning, match="^ground: the bump at 150 to 150.01 m lasts 0.00333 s") as sharp_said:
        ride_day(model, sharp, 100.0, warmup=20.0, elements_per_second=820.0, chunk_seconds=10.0)
    assert [w.filename for w in sharp_said if w.category is tf.CoarseMeshWarning] == [__file__]


def test_sweep_warnings_from_other_processes_reach_the_table() -> None:
    # The cases of a sweep run in other processes: their warnings used to be lost there. Each
    # case's go in its row, and one SweepWarning names the first.
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    said = r"^2 of 2 cases raised warnings \(case 0: decoupling='rayleigh'"
    spawn = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=2, mp_context=spawn) as ex, pytest.warns(tf.SweepWarning, match=said):
        res = ride_sweep({"k1": [6000.0, 9000.0]}, speeds=[3.0], decoupling="rayleigh", executor=ex, cases_per_task=1)
    assert all(w.startswith("decoupling='rayleigh'") for w in res.table.warning)
    quiet = ride_sweep({"k1": [6000.0]}, speeds=[3.0])
    assert quiet.table.warning.iloc[0] == ""
    # in threads: each case's warnings in its own row (the estimate's warnings.catch_warnings,
    # process-wide, took the other threads' warnings into its list while it was open)
    for _ in range(3):
        with ThreadPoolExecutor(max_workers=2) as ex, pytest.warns(tf.SweepWarning, match=r"^4 of 4 cases raised warnings"):
            res = ride_sweep(
                {"k1": [5000.0, 6000.0, 8000.0, 9000.0]}, speeds=[3.0], decoupling="rayleigh", executor=ex, cases_per_task=1
            )
        assert all(w.startswith("decoupling='rayleigh'") and w.count("decoupling='rayleigh'") == 1 for w in res.table.warning)


def test_an_estimate_of_a_road_keeps_to_what_the_road_holds() -> None:
    import warnings

    from tractor_fem.road import RandomProfile

    chain = tf.SuspensionModel.chain([500.0] * 4, [2e5] * 3, [30.0] * 3, [4e5, 0, 0, 0], [50.0, 0, 0, 0])
    # 1. The interpolation's loss, sinc^4(n dx) (-2.5 % in power at n_max for the default
    # spacing), is the road's, and no length changes it: not a reason to warn. At 0.46 m/s this
    # chain responds near the top of the band; its default road warned, and so did one ten times
    # as long, both asking for the length they had.
    speed = 0.4598
    length = tf.ride.default_road_length(chain, speed)
    for road_length in (length, 10 * length):
        with warnings.catch_warnings():
            warnings.simplefilter("error", tf.ShortRoadWarning)
            est = ride_estimate(chain, Road.iso8608("D", speed=speed, length=road_length, seed=1))
        assert -0.03 < est.a_w / est.a_w_class - 1.0 < -0.005  # the loss, at most 2.5 % in power
    # 2. A band wider than the road's: the class's figure over the road's band only (it has
    # nothing outside); one beside it refused by name. A narrower band keeps the lines inside it.
    road = Road.iso8608("D", speed=1.0, length=20000.0, seed=1)
    wide = ride_estimate(chain, road, band=(0.011, 10.0))
    assert wide.a_w_class == ride_estimate(chain, road).a_w_class
    with pytest.raises(ValueError, match=r"^band: 3-5 cycles/m does not overlap the road's band 0\.011-2\.83 cycles/m$"):
        ride_estimate(chain, road, band=(3.0, 5.0))
    narrow = ride_estimate(chain, road, band=(0.1, 0.5))
    assert narrow.frequency[0] >= 0.1 and narrow.frequency[-1] <= 0.5
    # 3. The response repeats every period: the largest 1 s r.m.s. and travel over a day are
    # those over one period (they grew with the exposure time past it)
    road = Road.iso8608("D", speed=3.0, length=3000.0, seed=1)
    one, day = (ride_estimate(SEATED, road, exposure_time=t) for t in (1000.0, 28800.0))
    assert day.mtvv == one.mtvv and day.travel_peak == one.travel_peak
    assert ride_estimate(SEATED, road, exposure_time=500.0).mtvv < one.mtvv
    # 4. A profile that is not one period of a uniform grid has no lines: the class's figure, as
    # before. One that is, but not generated for its G_d(n0), warns so (a flat road: a_w 0).
    x = np.linspace(0.0, 1000.0, 10001)
    bumpy = Road(RandomProfile(x, 0.01 * np.sin(2 * np.pi * x / 50.0), g0=1e-3), 3.0)
    assert ride_estimate(SEATED, bumpy).a_w == ride_estimate(SEATED, 1e-3, 3.0).a_w
    # 5. A bump on the road: left out of the spectrum, and said so (it was silently ignored)
    road = Road.iso8608("D", speed=3.0, length=3000.0, seed=1)
    with pytest.warns(
        tf.ExcitationWarning, match=r"^road: a spectrum takes the road's random profile only and leaves out its HalfSine"
    ):
        bumped = ride_estimate(SEATED, road + Road.bump(100.0, 0.5, 0.05, speed=3.0))
    assert bumped.a_w == ride_estimate(SEATED, road).a_w
    with pytest.warns(tf.ExcitationWarning, match=r"leaves out its HalfSine, Step"):
        tf.response_psd(
            SEATED, road + Road.bump(100.0, 0.5, 0.05, speed=3.0) + Road.step(50.0, 0.02, rise=0.2, speed=3.0), None, [1.0]
        )
    flat = Road(RandomProfile(x, 0.0 * x, g0=1e-3), 3.0)
    with pytest.warns(tf.ShortRoadWarning, match=r"^road: its height variance is -100 % off its class's G_d\(n0\)"):
        assert ride_estimate(SEATED, flat).a_w == 0.0


def test_a_road_of_the_resolving_length_rides_as_its_class() -> None:
    # Poisson summation: a Lorentzian of half-width g summed over lines Delta apart departs from
    # its integral by at most coth(a / 2) - 1 = 2 e^-a / (1 - e^-a), a = 2 pi g / Delta, so
    # L = V ln(2 / rtol) / (2 pi g) keeps the mean square within 1.005 rtol and the r.m.s. within
    # half of it, wherever the lines fall (six lengths from L to 1.05 L move them through a whole
    # spacing and more); the slow variation of the rest of the spectrum across the peak adds a
    # little: the bound asserted is 0.55 rtol.
    import warnings

    speed, rtol = 3.0, tf.ride.ROAD_RTOL
    poles = np.linalg.eigvals(tf.modal.state_matrix(SEATED))
    g = float(np.min(-poles.real[poles.imag > 0])) / (2 * math.pi)  # every mode lies in the band
    need = tf.ride.resolving_length(SEATED, speed)
    assert need == pytest.approx(speed * math.log(2 / rtol) / (2 * math.pi * g), rel=1e-12)
    assert tf.ride.default_road_length(SEATED, speed) == need
    cls = ride_estimate(SEATED, "D", speed)
    for length in np.linspace(need, 1.05 * need, 6):
        with warnings.catch_warnings():
            warnings.simplefilter("error", tf.ShortRoadWarning)
            est = ride_estimate(SEATED, Road.iso8608("D", speed=speed, length=float(length), seed=1))
        assert abs(est.a_w / cls.a_w - 1.0) <= 0.55 * rtol
        for mine, theirs in zip(est.travel_rms, cls.travel_rms, strict=True):
            assert abs(mine / theirs - 1.0) <= 0.55 * rtol
    with pytest.warns(tf.ShortRoadWarning):
        ride_estimate(SEATED, Road.iso8608("D", speed=speed, length=need / 3, seed=1))
    # an undamped resonance needs an unbounded road: the default is the longest; no resonance in
    # the band (a stiff, heavily damped one-mass model) the shortest
    undamped = tf.SuspensionModel.chain([500.0, 100.0], [1e4], [0.0], [2e5, 0.0], [0.0, 0.0])
    assert tf.ride.resolving_length(undamped, speed) == math.inf
    assert tf.ride.default_road_length(undamped, speed) == tf.ride.MAX_ROAD_LENGTH
    stiff = tf.SuspensionModel.chain([10.0], [], [], [1e9], [1e6])
    assert tf.ride.resolving_length(stiff, speed) == 1 / ISO8608_BAND[0]
    assert tf.ride.default_road_length(stiff, speed) == tf.ride.MIN_ROAD_LENGTH
    with pytest.raises(ValueError, match=r"^speed: must be > 0"):
        tf.ride.resolving_length(SEATED, 0.0)
    with pytest.raises(ValueError, match=r"^rtol: must be below 2"):
        tf.ride.resolving_length(SEATED, 3.0, rtol=2.0)
    with pytest.raises(ValueError, match=r"^road_length: must be at least the longest ISO 8608 wavelength"):
        ride_sweep({"k1": [6000.0]}, road_class="D", speeds=[3.0], method="time", road_length=50.0)


@short_road_day
@pytest.mark.parametrize(("road_class", "speed", "seed"), [("E", 3.0, 1), ("E", 15.0, 2)])
def test_default_day_does_not_depend_on_the_start(road_class: str, speed: float, seed: int) -> None:
    # A periodic road repeats every T_p: a day warmed up whole periods longer measures the same
    # stretch of road, so with the start transient gone the metrics must agree up to what is left
    # of it, WARMUP_FRACTION = 1 % of its amplitude after the default warm-up (a hundredth of that
    # eight periods later). A start that gives the masses the profile's local slope times the
    # speed as velocity and measures at once inflates VDV 1.4-3.6 times.
    period = 100.0
    ground = _periodic(road_class, speed, period, seed)
    default = ride_day(SEATED, ground, 60.0, floor=1)
    assert default.warmup == pytest.approx(tf.ride.default_warmup(SEATED), abs=1e-3)
    later = ride_day(SEATED, ground, 60.0, floor=1, warmup=default.warmup + 8 * period)
    assert later.transient_fraction < 1e-2 * default.transient_fraction
    rel = 3 * default.transient_fraction
    for name in ("a_w", "vdv", "mtvv"):
        assert getattr(default.metrics, name) == pytest.approx(getattr(later.metrics, name), rel=rel), name
    assert default.seat == pytest.approx(later.seat, rel=rel)
    assert default.exposure.a8 == pytest.approx(later.exposure.a8, rel=rel)


def test_default_warmup_from_the_slowest_mode() -> None:
    # ln(100) / sigma with sigma the slowest decay rate of the exact modes (eigenvalues of the
    # first-order form, computed here independently), capped at 3600 s
    for model in (tf.SuspensionModel.paper(), SEATED, tf.SuspensionModel.quarter_car()):
        m, b, k = model.mass, model.damping, model.stiffness
        n = model.n_dof
        a = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(m, k), -np.linalg.solve(m, b)]])
        sigma = float(np.min(-np.linalg.eigvals(a).real))
        assert tf.ride.default_warmup(model) == pytest.approx(min(3600.0, math.log(100.0) / sigma), rel=1e-9)
    undamped = tf.SuspensionModel.paper().undamped()
    assert tf.ride.default_warmup(undamped) == 3600.0
    ground = _periodic("D", 3.0, 100.0, 5)
    with pytest.warns(tf.errors.TractorFemWarning, match="^warmup: the slowest free motion decays at 0 1/s"):
        day = ride_day(undamped, ground, 1.0, coordinate=1)
    assert day.warmup == 3600.0 and day.transient_fraction == 1.0


@short_road_day
def test_sweep_in_time_is_the_exact_default_day() -> None:
    # the road of 600 m is too short for the seat's slowest mode: the case says so in its row
    with pytest.warns(tf.SweepWarning, match=r"^1 of 1 cases raised warnings \(case 0: road: a road of 600 m repeats"):
        res = ride_sweep({}, road_class="D", speeds=[3.0], seat=True, method="time", duration=20.0, road_length=600.0)
    assert res.table.warning.iloc[0].startswith("road: a road of 600 m repeats every 200 s at 3 m/s")
    road = PeriodicGround.of(Road.iso8608("D", speed=3.0, length=600.0, seed=0))
    day = ride_day(SEATED, road, 20.0, floor=1, exposure_time=8 * 3600.0)
    assert float(res.table.a_w.iloc[0]) == day.metrics.a_w
    assert float(res.table.a8.iloc[0]) == day.exposure.a8


@short_road_day
def test_kept_histories_that_cannot_fit_are_refused_first(monkeypatch: pytest.MonkeyPatch) -> None:
    import tractor_fem._validation as validation

    monkeypatch.setattr(validation, "_available_bytes", lambda: (2**30, "MemAvailable"))
    ground = _periodic("D", 3.0, 100.0, 5)
    # 36 001 nodes of t and 3 x 3 coordinates, twice (the chunks and the joined arrays): 5.5 MiB
    # fit; a week, 90 GiB, does not
    day = ride_day(SEATED, ground, 36.0, warmup=0.0, keep_histories=True)
    assert day.x is not None and day.x.shape == (36_001, 3)
    with pytest.raises(MemoryError, match=r"^keep_histories: t, x, v, a of 604800001 nodes needs 90\.1 GiB but only 1\.0 GiB"):
        ride_day(SEATED, ground, 604800.0, warmup=0.0, keep_histories=True)


@short_road_day
def test_day_bad_input() -> None:
    ground = _periodic("D", 3.0, 100.0, 5)
    with pytest.raises(ValueError, match="^elements_per_second: 150 Hz is at or below twice"):
        ride_day(SEATED, ground, 10.0, elements_per_second=150.0)
    with pytest.raises(ValueError, match=r"^elements_per_second: 400 elements/s .* deviate by .*; use about 825.9 or more$"):
        ride_day(SEATED, ground, 10.0, elements_per_second=400.0)
    # a rate so fine that the filter's poles sit within rounding of z = 1: it advised a finer one
    # still (9.073e9 for 1e9), where the error is 330
    with pytest.raises(
        ValueError, match=r"^elements_per_second: 1e\+09 elements/s .* deviate by 412 % .*; use about 1e\+07 or fewer$"
    ):
        ride_day(SEATED, ground, 10.0, elements_per_second=1e9)
    assert tf.comfort.digital_error("Wk", 1e7) <= 0.025 < tf.comfort.digital_error("Wk", 1e9)
    # threads= was checked inside the first chunk, after the day's warnings about its road
    import warnings

    short = PeriodicGround.of(Road.iso8608("D", speed=3.0, length=600.0, seed=1))  # a ShortRoadWarning
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError, match=r"^threads: must be >= 1, got 0$"):
            ride_day(SEATED, short, 10.0, warmup=1.0, threads=0)
    # A 574 Hz seat mode on 1 ms elements (omega h = 3.6 > sqrt(12)): before, the march ran away
    # and the report said a_w = 5.4e82 m/s^2, "above the limit value".
    stiff = add_seat(tf.SuspensionModel.paper(), 1, SeatParameters.typical(natural_frequency=500.0))
    with pytest.raises(ValueError, match=r"^elements_per_second: 1000 elements/s are too few to march the model stably: "
                       r"its mode at 573\.7 Hz \(undamped\) has omega h = 3\.6.* use about 3605 or more"):  # fmt: skip
        ride_day(stiff, ground, 2.0, warmup=0.0)
    with pytest.raises(ValueError, match="^duration: the horizon 0.5 s is shorter than the running r.m.s. integration time 1 s"):
        ride_day(SEATED, ground, 0.5)
    # a degree the elements do not have (a bare KeyError: 4 from the stability check)
    with pytest.raises(ValueError, match=r"^order: must be 1, 2 or 3, got 4$"):
        ride_day(SEATED, ground, 2.0, warmup=0.0, order=4)
    with pytest.raises(ValueError, match=r"^order: must be >= 1, got 0$"):
        ride_day(SEATED, ground, 2.0, warmup=0.0, order=0)
    # a mistyped horizon is refused at once (it marched chunk after chunk, for years)
    with pytest.raises(ValueError, match=r"^duration: 1e\+12 s is more than a week \(604800 s\) of driving"):
        ride_day(SEATED, ground, 1e12)
    with pytest.raises(ValueError, match=r"^warmup: 1e\+300 s is more than a week \(604800 s\) of driving$"):
        ride_day(SEATED, ground, 10.0, warmup=1e300)
    with pytest.raises(ValueError, match="^exposure_time: must be > 0"):
        ride_day(SEATED, ground, 10.0, exposure_time=0.0)
    with pytest.raises(ValueError, match="^exposure_time: must be > 0"):
        ride_day(SEATED, ground, 10.0, exposure_time=-3600.0)
    with pytest.raises(ValueError, match="^exposure_time: a daily exposure is at most 24 h = 86400 s, got 1e[+]09 s$"):
        ride_day(SEATED, ground, 10.0, exposure_time=1e9)
    with pytest.raises(ValueError, match="^decoupling: expected one of 'coupled', 'rayleigh', 'diagonal'"):
        ride_day(SEATED, ground, 10.0, decoupling="modal")
    short = Road.iso8608("D", speed=3.0, length=300.0, seed=5)  # 100 s of road, less than the default warm-up
    with pytest.raises(ValueError, match="^warmup: the default warm-up of 738.541 s and the duration run past the road"):
        ride_day(SEATED, short, 10.0)
    # a given warm-up: the road is named, before any chunk is solved (it was forced_response's
    # 'ground', for the first chunk that ran past it)
    with pytest.raises(ValueError, match=r"^road: the warm-up of 0 s and the duration of 200 s are not all on it \(the road profile "
                       r"reaches s = 300 m \(t = 100 s at this speed\) but the contact is driven to s = 600 m"):  # fmt: skip
        ride_day(SEATED, short, 200.0, warmup=0.0)
    # a rear contact behind the road's start: not 'past' the road (the inner text names the fix)
    paper = tf.SuspensionModel.paper()
    with pytest.raises(ValueError, match=r"^road: the warm-up of 0 s and the duration of 20 s are not all on it \(the road "
                       r"profile starts at s = 0 m .* but the contact is at s = -2\.5 m; start further along \(start=\)"):  # fmt: skip
        ride_day(paper, short, 20.0, warmup=0.0, influence=np.eye(2), offsets=(0.0, 2.5))
    # an unknown weighting names the argument (it said 'name:')
    for call in (lambda: ride_day(SEATED, ground, 10.0, weighting="wk"), lambda: ride_estimate(SEATED, "D", 3.0, weighting="wk")):
        with pytest.raises(ValueError, match=r"^weighting: unknown weighting 'wk'; known: Wk, Wd"):
            call()
    with pytest.raises(ValueError, match="Wk"):
        ride_day(SEATED, ground, 10.0, weighting="W?")
    with pytest.raises(TypeError, match="^road"):
        ride_day(SEATED, "D", 10.0)


# ---- the report ----------------------------------------------------------------------------

CONFIG = """
[model]
preset = "paper"

[seat]
on = 1
natural_frequency = 1.2
damping_ratio = 0.3

[road]
class = "D"
seed = 2
speed = 3.0
length = 2600.0

[ride]
duration = 20.0
exposure_time = 14400.0
warmup = 2.0
chunk_seconds = 6.0
"""


def _write(tmp_path: Path, text: str, name: str = "day.toml") -> Path:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    return p


def test_ride_config_road_is_long_enough_by_default_and_a_short_one_is_named(tmp_path: Path) -> None:
    # The report's road: by default ride.default_road_length (2549 m for this seated model at
    # 3 m/s); a road.length too short to ride as its class is warned about naming the file and key.
    import warnings

    from tractor_fem.ride_report import _road, load_ride_config, run_ride

    cfg = load_ride_config(_write(tmp_path, CONFIG.replace("length = 2600.0\n", "")))
    road, _ = _road(cfg)
    lo, hi = road.profile.extent
    assert hi - lo == tf.ride.default_road_length(cfg.model, 3.0) == pytest.approx(2549.1, abs=0.1)
    short = _write(tmp_path, CONFIG.replace("length = 2600.0", "length = 300.0"))
    with pytest.warns(tf.ShortRoadWarning, match=rf"^{re.escape(str(short))}: road\.length: a road of 300 m repeats every 100 s"):
        run_ride(short, tmp_path / "short")
    with warnings.catch_warnings():
        warnings.simplefilter("error", tf.ShortRoadWarning)
        run_ride(_write(tmp_path, CONFIG), tmp_path / "long")


def test_a_report_forms_the_estimate_of_its_road_once(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    # The report forms the estimate of its road and gives its warnings, a short road's naming the
    # file and key; the day's road check is that same estimate, and the day formed it again (about
    # 90 ms of every report; its warning was dropped as the repeat it is). Formed once, the report
    # is the one the day with its own check gives.
    import warnings

    from tractor_fem import ride, ride_report
    from tractor_fem.ride_report import run_ride

    formed: list[object] = []
    estimate = ride.ride_estimate

    def counted(*args: object, **kwargs: object) -> object:
        formed.append(args[1])
        return estimate(*args, **kwargs)

    monkeypatch.setattr(ride, "ride_estimate", counted)
    monkeypatch.setattr(ride_report, "ride_estimate", counted)
    short = _write(tmp_path, CONFIG.replace("length = 2600.0", "length = 300.0"))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        once = run_ride(short, tmp_path / "once")
    assert len(formed) == 1 and isinstance(formed[0], Road)
    said = [(w.category, str(w.message)) for w in caught]
    assert len(said) == 1 and said[0][0] is tf.ShortRoadWarning
    assert said[0][1].startswith(f"{short}: road.length: a road of 300 m repeats every 100 s")
    # the day forming its own check, as before: it is the same estimate, and the same report
    day = ride_report.ride_day

    def checking(*args: object, _road_estimate: object = None, **kwargs: object) -> object:
        return day(*args, **kwargs)

    monkeypatch.setattr(ride_report, "ride_day", checking)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        twice = run_ride(short, tmp_path / "twice")
    assert len(formed) == 3 and formed[2] is formed[1]  # the day's check: the road of the report's estimate
    # (and the day's own warning, the estimate's without the file and key, is given too)
    unkeyed = "road: " + said[0][1].removeprefix(f"{short}: road.length: ")
    assert [(w.category, str(w.message)) for w in caught] == [said[0], (tf.ShortRoadWarning, unkeyed)]
    assert once.files == twice.files

    def without_time(rep: ride_report.RideReport, name: str) -> bytes:  # the file, but the time the day took
        data = (rep.out_dir / name).read_bytes()
        if name == "report.md":
            return data.replace(f"chunks, {rep.day.elapsed:.3g} s)".encode(), b"")
        if name == "metrics.csv":
            return b"\n".join(ln for ln in data.splitlines() if not ln.startswith(b"elapsed,"))
        return data

    for name in once.files:  # byte for byte
        assert without_time(once, name) == without_time(twice, name), name


def test_run_ride_writes_the_report(tmp_path: Path) -> None:
    from tractor_fem.cli import ride_main
    from tractor_fem.ride_report import run_ride

    cfg = _write(tmp_path, CONFIG)
    out = tmp_path / "report"
    rep = run_ride(cfg, out)
    expected = {"report.md", "metrics.csv", "running_rms.csv", "weighted_spectrum.csv"}
    expected |= {"road_psd.png", "transmissibility.png", "weighted_spectrum.png", "running_rms.png"}
    assert {p.name for p in out.iterdir()} == expected
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary left
    # the numbers are those of the same day run directly
    model = add_seat(tf.SuspensionModel.paper(), 1, SeatParameters.typical(natural_frequency=1.2, damping_ratio=0.3))
    road = PeriodicGround.of(Road.iso8608("D", speed=3.0, length=2600.0, seed=2))
    day = ride_day(
        model, road, 20.0, floor=1, warmup=2.0, chunk_seconds=6.0, exposure_time=14400.0, decoupling=rep.day.decoupling
    )
    with (out / "metrics.csv").open(newline="") as fh:
        rows = {r[0]: r[1] for r in csv.reader(fh) if r}
    assert float(rows["a_w"]) == pytest.approx(day.metrics.a_w, rel=1e-12)
    assert float(rows["a8"]) == pytest.approx(day.metrics.a_w * math.sqrt(0.5), rel=1e-12)
    assert float(rows["seat"]) == pytest.approx(day.seat, rel=1e-12)
    assert rep.estimate is not None
    assert "A(8) for 4 h" in (out / "report.md").read_text()
    # the record's statistical error, and whether 20 s can measure a_w at all
    nu = rep.estimate.degrees_of_freedom(20.0)
    assert float(rows["degrees_of_freedom"]) == pytest.approx(nu, rel=1e-12)
    assert float(rows["statistical_error_a_w"]) == pytest.approx(tf.ride.chi_root_error(nu), rel=1e-12)
    note = f"the record's mean square has {nu:.2g} degrees of freedom, too few to measure a_w"
    assert (note in (out / "report.md").read_text()) == (nu < 10.0)
    # an existing folder is kept unless forced
    with pytest.raises(FileExistsError, match="^out_dir: "):
        run_ride(cfg, out)
    assert ride_main([str(cfg), "--out", str(out)]) == 2
    assert ride_main([str(cfg), "--out", str(out), "--force"]) == 0
    assert (out / "report.md").is_file()


@pytest.mark.parametrize(
    ("change", "key", "message"),
    [
        (("weighting", '"Wz"'), "ride.weighting", "expected one of Wk, Wd"),
        (("exposure_time", "0.0"), "ride.exposure_time", "must be > 0"),
        (("exposure_time", "-1.0"), "ride.exposure_time", "must be > 0"),
        (("exposure_time", "90000.0"), "ride.exposure_time", "a daily exposure is at most 24 h = 86400 s, got 90000 s"),
        (("duration", "0.5"), "ride.duration", "shorter than the running r.m.s. integration time"),
        (("duration", "1e12"), "ride.duration", "1e+12 s is more than a week (604800 s) of driving"),
        (("warmup", "1e300"), "ride.warmup", "1e+300 s is more than a week (604800 s) of driving"),
        (("elements_per_second", "400.0"), "ride.elements_per_second", "deviate by"),
        (("elements_per_second", "150.0"), "ride.elements_per_second", "at or below twice"),
        (("decoupling", '"modal"'), "ride.decoupling", "expected one of "),
        (("colour", "1"), "ride.colour", "unknown key"),
    ],
)
def test_run_ride_bad_config(tmp_path: Path, change: tuple[str, str], key: str, message: str) -> None:
    from tractor_fem.errors import ConfigError
    from tractor_fem.ride_report import run_ride

    name, value = change
    lines = [ln for ln in CONFIG.splitlines() if not ln.startswith(f"{name} =")]
    i = lines.index("[ride]")
    lines.insert(i + 1, f"{name} = {value}")
    cfg = _write(tmp_path, "\n".join(lines))
    out = tmp_path / "never"
    with pytest.raises(ConfigError, match=f"^{re.escape(str(cfg))}: {re.escape(key)}: .*{re.escape(message)}"):
        run_ride(cfg, out)
    assert not out.exists()
    assert not list(tmp_path.glob(".never*"))


@pytest.mark.parametrize(
    ("old", "new", "key", "message"),
    [
        # before: the generator's "seed: ..." without the file and key
        ("seed = 2", "seed = -1", "road.seed", "must be >= 0, got -1"),
        # before: ">= 0" for a negative mass, though 0 is refused too
        ('preset = "paper"', "m1 = -425.0\nm2 = 225.0\nk1 = 7500.0\nk2 = 5350.0\nb1 = 20.0\nb2 = 1.0", "model.m1", "must be > 0"),
        # before: the report of a run away march (a_w = 5.4e82 m/s^2)
        ("natural_frequency = 1.2", "natural_frequency = 500.0", "ride.elements_per_second", "too few to march the model stably"),
        # before: "limits.a8_limit: 1.15 is below a8_action 2.0", a key the file did not set
        (
            "chunk_seconds = 6.0",
            "chunk_seconds = 6.0\n[limits]\na8_action = 2.0",
            "limits.a8_action",
            "is above the limit value 1.15",
        ),
    ],
)
def test_run_ride_config_errors_name_the_key(tmp_path: Path, old: str, new: str, key: str, message: str) -> None:
    from tractor_fem.errors import ConfigError
    from tractor_fem.ride_report import run_ride

    assert CONFIG.count(old) == 1
    cfg = _write(tmp_path, CONFIG.replace(old, new))
    out = tmp_path / "never"
    with pytest.raises(ConfigError, match=f"^{re.escape(str(cfg))}: {re.escape(key)}: .*{re.escape(message)}"):
        run_ride(cfg, out)
    assert not out.exists()


def test_run_ride_bad_road_and_seat(tmp_path: Path) -> None:
    from tractor_fem.errors import ConfigError
    from tractor_fem.ride_report import load_ride_config

    cfg = _write(tmp_path, CONFIG.replace('class = "D"', 'class = "Z"'))
    with pytest.raises(ConfigError, match=r": road\.class: expected one of 'A', 'B'"):
        load_ride_config(cfg)
    cfg = _write(tmp_path, CONFIG.replace("on = 1", "on = 7"))
    with pytest.raises(ConfigError, match=r": seat\.on: must be in \[0, 1\]"):
        load_ride_config(cfg)
    cfg = _write(tmp_path, CONFIG.replace("damping_ratio = 0.3", "damping_ratio = -0.3"))
    with pytest.raises(ConfigError, match=r": seat\.damping_ratio: must be >= 0"):
        load_ride_config(cfg)
    cfg = _write(tmp_path, CONFIG.replace("speed = 3.0", "speed = 0.0"))
    with pytest.raises(ConfigError, match=r": road\.speed: must be > 0"):
        load_ride_config(cfg)


def test_example_config_loads() -> None:
    from tractor_fem.ride_report import load_ride_config

    cfg = load_ride_config(Path(__file__).resolve().parent.parent / "examples" / "ride_day.toml")
    assert cfg.seat is not None and cfg.floor == 1 and cfg.coordinate == 2
    assert cfg.road_class == "D" and cfg.speed == 3.0


def test_sweep_on_a_dask_local_cluster() -> None:
    from distributed import Client, LocalCluster  # type: ignore[import-untyped, unused-ignore]

    grid = {"k1": [6000.0, 9000.0], "b1": [300.0, 1200.0]}
    local = ride_sweep(grid, road_class=["C", "E"], speeds=[3.0])
    with (
        LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster,  # type: ignore[no-untyped-call]
        Client(cluster) as client,  # type: ignore[no-untyped-call]
    ):
        remote = ride_sweep(grid, road_class=["C", "E"], speeds=[3.0], executor=client, cases_per_task=3)
    assert remote.runner == "distributed:Client"
    for col in ("a_w", "a8", "vdv", "mtvv", "travel_peak"):
        np.testing.assert_array_equal(remote.table[col].to_numpy(), local.table[col].to_numpy())
    assert list(remote.table.road_class) == list(local.table.road_class)


def test_ride_config_defaults_are_the_exact_equations_and_their_warm_up(tmp_path: Path) -> None:
    # Without [ride] decoupling and warmup the report solves the coupled equations (the exact
    # exposure) after ride.default_warmup of the model as solved, in whole elements.
    from tractor_fem import ride
    from tractor_fem.ride_report import load_ride_config

    lines = [ln for ln in CONFIG.splitlines() if not ln.startswith(("decoupling =", "warmup ="))]
    cfg = load_ride_config(_write(tmp_path, "\n".join(lines)))
    assert cfg.decoupling == "coupled"
    fs = cfg.elements_per_second
    expected = ride.default_warmup(cfg.model, decoupling="coupled")
    assert expected <= cfg.warmup < expected + 1.0 / fs
    assert cfg.warmup * fs == pytest.approx(round(cfg.warmup * fs), abs=1e-6)


def test_suspension_pairs_are_integers_and_default_to_the_links():
    # A float index was truncated (1.5 read as 1); now refused as in forced_response. The
    # default pairs are the model's links, as forced_response and frequency_response take them.
    model = tf.SuspensionModel.paper()
    with pytest.raises(TypeError, match=r"^suspension\[0\]: expected a pair of integer coordinate indices, got \(0, 1\.5\)$"):
        ride_estimate(model, "C", 3.0, coordinate=1, suspension=[(0, 1.5)])
    with pytest.raises(ValueError, match=r"^suspension\[1\]: \(1, 1\) must be two different coordinates in 0\.\.1$"):
        ride_estimate(model, "C", 3.0, coordinate=1, suspension=[(0, 1), (1, 1)])
    with pytest.raises(TypeError, match=r"^suspension\[0\]: expected a pair of integer coordinate indices, got \(True, 0\)$"):
        ride_estimate(model, "C", 3.0, coordinate=1, suspension=[(True, 0)])
    default = ride_estimate(model, "C", 3.0, coordinate=1)
    assert model.links == ((0, 1),) == default.travel_pairs and default.travel_rms[0] > 0.0


def test_a_g0_rougher_than_any_road_warns_once_naming_the_argument_or_the_key(tmp_path: Path) -> None:
    # G_d(n0) = 5 m^3 (a class given by its number, say) is 19x class H: an ExcitationWarning
    # naming the argument; class H itself and its own G_d(n0) pass quietly. A ride config
    # names its file and key, once (the road, estimate and figures do not repeat it).
    import warnings

    from tractor_fem.errors import ExcitationWarning
    from tractor_fem.ride_report import load_ride_config

    h = ISO8608_CLASSES["H"][1]
    with pytest.warns(ExcitationWarning, match=r"^road_class: G_d\(n0\) = 5 m\^3 is 19\.1 times class H's 0\.262144 m\^3"):
        Road.iso8608(5, speed=3.0, length=100.0, seed=1)
    with pytest.warns(ExcitationWarning, match=r"^g0: G_d\(n0\) = 1\.04858 m\^3 is 4 times class H"):
        Road.iso8608(g0=4 * h, speed=3.0, length=100.0, seed=1)
    with pytest.warns(ExcitationWarning, match=r"^road: "):
        tf.road.iso8608_psd([0.1], 2.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Road.iso8608("H", speed=3.0, length=100.0, seed=1)
        Road.iso8608(g0=3.99 * h, speed=3.0, length=100.0, seed=1)
    cfg = _write(tmp_path, CONFIG.replace('class = "D"', "g0 = 5.0"))
    with pytest.warns(ExcitationWarning) as record:
        loaded = load_ride_config(cfg)
    assert [str(w.message).split(" m^3")[0] for w in record] == [f"{cfg}: road.g0: G_d(n0) = 5"]
    assert loaded.g0 == 5.0


def test_a_ride_is_refused_for_a_weighting_without_a_directive_exposure(tmp_path: Path) -> None:
    # ride_estimate, ride_day and ride configs report A(8): a weighting of no Directive axis is
    # refused before anything is solved; Wd (horizontal) takes the factor 1.4.
    from tractor_fem.errors import ConfigError
    from tractor_fem.ride_report import load_ride_config

    model = tf.SuspensionModel.paper()
    with pytest.raises(ValueError, match=r"^weighting: the daily exposure of Directive 2002/44/EC .* got 'Wf'"):
        ride_estimate(model, "C", 3.0, coordinate=1, weighting="Wf")
    with pytest.raises(ValueError, match=r"^weighting: .* got 'We'"):
        ride_day(model, Road.iso8608("C", speed=3.0, length=200.0, seed=1), 5.0, coordinate=1, weighting="We")
    wk, wd = (ride_estimate(model, "C", 3.0, coordinate=1, weighting=w) for w in ("Wk", "Wd"))
    assert wk.exposure.axis_factor == 1.0 and wd.exposure.axis_factor == 1.4
    assert wd.exposure.a8 == pytest.approx(1.4 * wd.a_w * math.sqrt(wd.exposure_time / 28800.0), rel=1e-14)
    lines = [ln for ln in CONFIG.splitlines() if not ln.startswith("weighting =")]
    lines.insert(lines.index("[ride]") + 1, 'weighting = "Wc"')
    with pytest.raises(ConfigError, match=r": ride\.weighting: expected one of Wk, Wd \(the weightings of the Directive"):
        load_ride_config(_write(tmp_path, "\n".join(lines)))


def test_sweep_keeps_the_seat_it_is_given() -> None:
    # Before: a SeatParameters was replaced by SeatParameters.typical() as soon as the grid had
    # a seat key (0.46585 against 0.49117 m/s^2 for the seat given); seat=False with a seat key
    # still added a seat; coordinate= was ignored under a seat; a dict's bad key was a TypeError
    # of typical().
    heavy = SeatParameters.typical(body_mass=120.0, damping_ratio=0.15)  # 1.2 Hz
    swept = ride_sweep({"seat_frequency": [1.2, 2.0]}, seat=heavy, speeds=[3.0]).table
    fixed = ride_sweep({"k1": [7500.0]}, seat=heavy, speeds=[3.0]).table
    assert float(swept.a_w.iloc[0]) == pytest.approx(float(fixed.a_w.iloc[0]), rel=1e-12)
    k = heavy.mass * (2 * math.pi * 2.0) ** 2
    stiffer = SeatParameters(heavy.mass, k, 2 * 0.15 * math.sqrt(k * heavy.mass))
    alone = ride_sweep({"k1": [7500.0]}, seat=stiffer, speeds=[3.0]).table
    assert float(swept.a_w.iloc[1]) == pytest.approx(float(alone.a_w.iloc[0]), rel=1e-12)
    with pytest.raises(ValueError, match=r"^seat: False, but the grid varies the seat \(seat_frequency\)$"):
        ride_sweep({"seat_frequency": [1.2]}, seat=False)
    with pytest.raises(ValueError, match=r"^seat: a SeatParameters fixes the seat's mass, so the grid cannot vary seat_mass"):
        ride_sweep({"seat_mass": [10.0]}, seat=heavy)
    with pytest.raises(ValueError, match=r"^seat: unknown key 'mass' \(SeatParameters.typical takes body_mass"):
        ride_sweep({}, seat={"mass": 70.0})
    with pytest.raises(ValueError, match=r"^coordinate: the output of a seated case is the seat"):
        ride_sweep({}, seat=True, coordinate=0)


def test_ride_arguments_are_named_as_the_caller_gave_them() -> None:
    # Before: "offsets: ..." for a wheelbase, a bare TypeError for max_level=1.5 and an rtol
    # error for -1, "could not convert string to float" for best("verdict"), and "coordinate:"
    # for a bad seat_on.
    paper = tf.SuspensionModel.paper()
    with pytest.raises(ValueError, match=r"^wheelbase: several contacts need an influence matrix"):
        ride_estimate(paper, "D", 3.0, wheelbase=2.4)
    with pytest.raises(TypeError, match=r"^max_level: expected an integer, got float 1\.5$"):
        ride_estimate(paper, "D", 3.0, max_level=1.5)
    with pytest.raises(ValueError, match=r"^max_level: must be >= 0, got -1$"):
        ride_estimate(paper, "D", 3.0, max_level=-1)
    res = ride_sweep({"k1": [7500.0]}, speeds=[3.0])
    with pytest.raises(ValueError, match=r"^metric: column 'verdict' is not numeric"):
        res.best("verdict")
    with pytest.raises(ValueError, match=r"^seat_on: must be in \[0, 1\] \(a coordinate of the model\), got 5$"):
        ride_sweep({}, seat=True, seat_on=5, speeds=[3.0])


@short_road_day
@pytest.mark.parametrize(("duration", "segment"), [(5.0, 4096), (20.0, 16384), (1.2, 1024)])
def test_a_short_ride_has_the_spectrum_its_record_allows(duration: float, segment: int) -> None:
    # Before, the Welch segment was 2^14 samples whatever the record: a ride shorter than 16.4 s
    # had no spectrum (weighted_spectrum.csv held its header only). The segment is now the
    # largest power of 2 the record holds, and the spectrum is scipy's Welch estimate of the
    # weighted acceleration, computed here from the kept history.
    from scipy import signal  # type: ignore[import-untyped, unused-ignore]

    ground = PeriodicGround.of(Road.iso8608("D", speed=3.0, length=300.0, seed=1))
    day = ride_day(SEATED, ground, duration, warmup=1.0, floor=1, keep_histories=True)
    assert tf.ride.welch_segment(round(duration * 1000)) == segment
    assert day.spectrum_f[1] == pytest.approx(1000.0 / segment, rel=1e-15)
    assert day.a is not None
    aw = cf.WeightingFilter(cf.weighting("Wk").digital(1000.0, rtol=1.0)).process(np.ascontiguousarray(day.a[:, -1]))
    measured = aw[1001:]  # the nodes after the warm-up's last one
    step = segment // 2
    used = ((measured.size - segment) // step) * step + segment
    f, p = signal.welch(measured[:used], fs=1000.0, window="hann", nperseg=segment, noverlap=step, detrend=False)
    np.testing.assert_allclose(day.spectrum_f, f, rtol=1e-15)
    np.testing.assert_allclose(day.spectrum, p, rtol=1e-9, atol=1e-12 * float(np.max(p)))
    assert tf.ride.welch_segment(255) == 0 and tf.ride.welch_segment(256) == 256


def _multisine_mean_squares(freq: np.ndarray, horizon: float, draws: int, seed: int) -> np.ndarray:
    """Mean squares over ``[0, horizon]`` of unit cosines at ``freq`` (Hz) with random phases, one
    per draw, in closed form: with ``z = exp(i phi)`` and ``D(w) = (1/T) int_0^T exp(i w t) dt``,
    ``(1/T) int cos(w_j t + phi_j) cos(w_k t + phi_k) dt = Re(z_j conj(z_k) D(w_j - w_k) +
    z_j z_k D(w_j + w_k)) / 2``."""
    rng = np.random.default_rng(seed)
    w = 2.0 * np.pi * freq

    def mean_of_exp(x: np.ndarray) -> np.ndarray:
        out = np.ones(x.shape, dtype=complex)
        nz = x != 0.0
        out[nz] = np.expm1(1j * x[nz] * horizon) / (1j * x[nz] * horizon)
        return out

    d_minus, d_plus = mean_of_exp(w[:, None] - w[None, :]), mean_of_exp(w[:, None] + w[None, :])
    z = np.exp(1j * rng.uniform(0.0, 2.0 * np.pi, (draws, w.size)))
    pairs = np.einsum("dj,jk,dk->d", z, d_minus, z.conj()) + np.einsum("dj,jk,dk->d", z, d_plus, z)
    return np.asarray(0.5 * pairs.real)


def test_a_record_longer_than_the_road_period_keeps_the_error_of_its_rest() -> None:
    # A periodic road of lines 1/T_p apart: m whole periods measure the line sum exactly, the rest
    # T_r fluctuates. The figure was 0 for every T >= T_p; 1.5 periods have the error of half a
    # period weighted by 1/3. Checked against random-phase multisines (50 equal lines 0.01 Hz
    # apart: B_s = 0.5 Hz, T_p = 100 s), 6000 draws each: the relative variance of the mean square
    # against 2 / nu. The first-order figure reads 3-8 % high here (the band's ends), the same
    # below and above the period; the variance of 6000 draws scatters by about 2 %.
    import dataclasses

    df, lines = 0.01, 50
    est = ride_estimate(SEATED, "D", 3.0)
    est = dataclasses.replace(est, statistical_bandwidth=lines * df, road_period=1.0 / df)
    freq = 0.5 + df * np.arange(lines)
    for horizon in (30.0, 70.0, 130.0, 150.0, 250.0):
        ms = _multisine_mean_squares(freq, horizon, 6000, seed=int(horizon))
        ratio = float(np.var(ms) / np.mean(ms) ** 2) * est.degrees_of_freedom(horizon) / 2.0
        assert 0.86 <= ratio <= 1.04, (horizon, ratio)
    assert est.degrees_of_freedom(200.0) == math.inf  # whole periods
    assert est.degrees_of_freedom(150.0) == pytest.approx(2.0 * 0.5 * 150.0**2 / (50.0 * 0.5), rel=1e-12)
    assert est.degrees_of_freedom(50.0) == pytest.approx(2.0 * 0.5 / (1 / 50.0 - 1 / 100.0), rel=1e-12)


def test_a_days_histories_are_judged_by_the_periodic_content_of_its_road_once() -> None:
    # A 25 Hz harmonic road (wavelength 0.4 m at 10 m/s) at 1000 elements/s of degree 1:
    # omega h = 0.157, predicted relative error SAFETY (omega h)^2 / 6 = 0.0123 of the response to
    # it. The histories get one warning for the day, naming elements_per_second, whatever the
    # chunks (each chunk's solve is a piece of the day and leaves it to the day); the metrics,
    # whose accuracy is the digital weighting's (rtol), get none.
    import warnings

    road = Road.harmonic(0.01, 0.4, speed=10.0)

    def said(**kw: object) -> list[str]:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            ride_day(tf.SuspensionModel.paper(), road, 6.0, warmup=1.0, **kw)  # type: ignore[arg-type]
        return [str(w.message) for w in caught if issubclass(w.category, tf.CoarseMeshWarning)]

    for chunk in (7.0, 1.0):
        kept = said(chunk_seconds=chunk, keep_histories=True)
        assert len(kept) == 1, kept
        assert kept[0].startswith(
            "elements_per_second: road: the road's harmonic of wavelength 0.4 m reaches 25 Hz at the contact: 1000 "
            "elements/s of degree 1 (omega h = 0.157) carry it with predicted relative error 0.0123; about "
        ), kept[0]
        assert said(chunk_seconds=chunk) == []
    assert said(chunk_seconds=1.0, keep_histories=True, order=2) == []


def test_a_periodic_ground_repeats_the_kinks_of_its_base_in_every_period() -> None:
    # It gave none: a bump in the base was integrated by the Gauss rule across its edges in
    # every period (order 3 on 1,200 elements over 5 s: x off by 3.6e-3 of max |x|, now 4.9e-9).
    # The wrap t0 + k period is one too (the base's end joins its start there).
    bump = Road.bump(1.0, 0.03, 0.01, speed=3.0)  # edges at 1/3 s and 1.03/3 s
    g = PeriodicGround(bump, period=2.0)
    want = [1 / 3, 1.03 / 3, 2.0, 2 + 1 / 3, 2 + 1.03 / 3, 4.0, 4 + 1 / 3, 4 + 1.03 / 3]
    np.testing.assert_allclose(g.kinks(0.0, 5.0), want, rtol=1e-14)
    np.testing.assert_allclose(g.kinks(2.35, 4.34), [4.0, 4 + 1 / 3], rtol=1e-14)
    np.testing.assert_allclose(PeriodicGround(tf.Road.harmonic(0.01, 1.0, speed=3.0), period=2.0).kinks(0.0, 5.0), [2.0, 4.0])
    # a base kink on the period's ends (a bump from the profile's start to the period's end) is
    # repeated too: the base's kinks strictly inside one period missed it
    edge = PeriodicGround(Road.bump(0.0, 0.6, 0.01, speed=3.0), period=0.2, t0=0.0)
    np.testing.assert_allclose(edge.kinks(-0.1, 0.5), [0.0, 0.2, 0.4], rtol=0.0, atol=1e-15)
    with pytest.raises(TypeError, match=r"^base\.kinks: expected a method"):

        class Odd:
            displacement, velocity = bump.displacement, bump.velocity
            kinks = np.array([0.1])

        PeriodicGround(Odd(), period=2.0).kinks(0.0, 1.0)
    model = tf.SuspensionModel.paper()
    kw = {"initial": (np.zeros(2), np.zeros(2)), "decoupling": "coupled", "order": 3}
    t = np.linspace(0.0, 5.0, 12_001)
    edges = g.kinks(0.0, 5.0)
    edges = edges[np.min(np.abs(edges[:, None] - t[None, :]), axis=1) > 1e-9]
    ref = tf.forced_response(model, nodes=np.unique(np.concatenate([t, edges])), ground=g, **kw)
    r = tf.forced_response(model, (0.0, 5.0), 1200, ground=g, **kw)
    at = np.searchsorted(ref.t, r.t - 1e-9)
    # order 3 with the kinks integrated (O(h^5)): 1e-3 of max |x| is the package's target, met by far
    assert np.max(np.abs(r.x - ref.x[at])) < 1e-3 * np.max(np.abs(ref.x))


@pytest.mark.parametrize(("period", "t0"), [(100.0, 0.0), (100.0, 50.0), (200.0, 0.0)])
def test_a_periodic_ground_under_a_further_contact_is_the_front_delayed(period: float, t0: float) -> None:
    """at_offset rebuilt the rear input as a fresh continuation of the base road: a period of
    100 s on a 200 s road came back as 200 s, 0.159 m off the front delayed by d / V (against a
    front r.m.s. of 0.03 m)."""
    road = Road.iso8608("D", speed=3.0, length=600.0, seed=4)
    front = PeriodicGround(road, period, t0)
    rear = front.at_offset(2.4)
    t = np.linspace(0.0, 450.0, 20001)
    delayed = front.displacement(t - 2.4 / 3.0)
    assert np.max(np.abs(rear.displacement(t) - delayed)) <= 1e-12 * float(np.max(np.abs(delayed)))


def test_a_days_metrics_name_their_weighting_so_that_an_exposure_from_them_keeps_its_factor() -> None:
    """RideDay.metrics said weighting None ("already weighted"), so daily_exposure(day.metrics)
    of a Wd day gave A(8) = a_w, not 1.4 a_w (0.4878 against 0.6829 m/s^2)."""
    road = Road.iso8608("D", speed=3.0, length=600.0, seed=2)
    day = ride_day(tf.SuspensionModel.paper(), road, 20.0, coordinate=1, weighting="Wd", warmup=5.0)
    assert day.metrics.weighting == "Wd"
    again = cf.daily_exposure(day.metrics, day.exposure.exposure_time)
    assert again.a8 == pytest.approx(day.exposure.a8, rel=1e-15)
    assert again.a8 == pytest.approx(1.4 * day.metrics.a_w * math.sqrt(day.exposure.exposure_time / 28800.0), rel=1e-14)


def test_a_floor_that_is_the_output_coordinate_is_refused() -> None:
    """SEAT came out 100 % by construction, silently."""
    road = Road.iso8608("D", speed=3.0, length=600.0, seed=2)
    for call in (
        lambda: ride_estimate(SEATED, "D", 3.0, coordinate=2, floor=2),
        lambda: ride_estimate(SEATED, "D", 3.0, coordinate=2, floor=-1),
        lambda: ride_day(SEATED, road, 20.0, coordinate=2, floor=2, warmup=5.0),
    ):
        with pytest.raises(ValueError, match=r"^floor: the floor is the output coordinate itself \(2\)"):
            call()


def test_a_slow_drive_on_a_generated_road_has_its_samples_images_and_says_so() -> None:
    """At 0.1 m/s the default spacing (0.0217 m) samples the road at 4.6 Hz: the linear
    interpolation's images of its lines land at 4.3 Hz and above, in the Wk band, and add 168 %
    to the quarter car's a_w. The day measured them and the estimate of the road left them out
    (docs: "below 1e-15 of a_w"), with no warning. The estimate has them now, and says so; the
    spacing it advises keeps them under 1 %."""
    qc = tf.SuspensionModel.quarter_car()
    road = Road.iso8608("E", speed=0.1, length=100.0, seed=2)
    with pytest.warns(CoarseProfileWarning, match=r"^road: its samples 0\.0217 m apart, driven at 0\.1 m/s, .* add 168 %"):
        est = ride_estimate(qc, road, coordinate=0)
    with pytest.warns(CoarseProfileWarning, match="add 168 %"):
        day = ride_day(qc, PeriodicGround.of(road), 1000.0, coordinate=0)  # one whole period
    assert day.metrics.a_w == pytest.approx(est.a_w, rel=3 * _budget(0.1, est, day.transient_fraction))
    advised = float(
        re.search(r"spacing <= about (\S+) m", str(_warning_of(lambda: ride_estimate(qc, road, coordinate=0)))).group(1)
    )
    fine = Road.iso8608("E", speed=0.1, length=100.0, seed=2, spacing=advised)
    with warnings.catch_warnings():
        warnings.simplefilter("error", CoarseProfileWarning)
        fine_est = ride_estimate(qc, fine, coordinate=0)
    assert fine_est.a_w < 0.4 * est.a_w  # the images were most of it


def _warning_of(call):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        call()
    return next(w.message for w in caught if w.category is CoarseProfileWarning)


def test_images_bounded_below_a_millionth_are_left_out_and_change_nothing_measurable(monkeypatch) -> None:
    """At 3 m/s the images lie above 130 Hz: their bound decides it without solving them (8 per
    line took the seated paper model's estimate from 50 to 370 ms); what they would add is within
    the bound's 5e-7 of a_w."""
    qc = tf.SuspensionModel.quarter_car()
    road = Road.iso8608("E", speed=3.0, length=300.0, seed=2)
    skipped = ride_estimate(qc, road, coordinate=0)
    monkeypatch.setattr(tf.ride, "IMAGE_NEGLIGIBLE", -1.0)  # every image solved
    solved = ride_estimate(qc, road, coordinate=0)
    assert skipped.frequency.size < solved.frequency.size
    assert abs(skipped.a_w / solved.a_w - 1.0) <= 5e-7
