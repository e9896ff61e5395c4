"""Ride comfort on random roads: the frequency-domain estimate, a working day in chunks, sweeps.

Oracles: an independent adaptive quadrature (scipy.integrate.quad) of ``|W|^2 |H_a|^2 S_z`` with
the transfer function solved here from the matrices; the closed-form scaling of a_w with G_d(n0);
one solve of the whole horizon for the chunked day; the frequency-domain estimate with the
statistical error of a finite record (Bendat & Piersol) for the time-domain a_w.
"""

from __future__ import annotations

import itertools
import math
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from scipy import integrate  # type: ignore[import-untyped, unused-ignore]

import tractor_fem as tf
import tractor_fem.comfort as cf
from tractor_fem.ride import ride_estimate, ride_sweep
from tractor_fem.road import ISO8608_BAND, ISO8608_CLASSES, N0
from tractor_fem.seat import SeatParameters, add_seat

HAS_FORCED = hasattr(tf, "forced_response")
needs_forced = pytest.mark.skipif(not HAS_FORCED, reason="needs tractor_fem.forced_response")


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


def test_statistical_error_formula() -> None:
    est = ride_estimate(tf.SuspensionModel.paper(), "D", 3.0, coordinate=1, decoupling="rayleigh")
    assert est.statistical_error(100.0) == pytest.approx(0.5 / math.sqrt(est.statistical_bandwidth * 100.0))
    assert est.statistical_error(400.0, period=400.0) == 0.0
    assert est.statistical_error(100.0, period=400.0) < est.statistical_error(100.0)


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
    with pytest.raises(TypeError, match="^executor"):
        ride_sweep({"k1": [1.0e4]}, executor=object())
