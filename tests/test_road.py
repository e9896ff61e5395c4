"""Road inputs: ISO 8608 profiles against the standard's classes and their own target PSD
(Welch, with the estimator's statistical error), exact velocities, speed histories, offsets,
measured profiles from files and the bad-input messages."""

import math
import warnings

import numpy as np
import pytest
import scipy.integrate
import tractor_fem as tf
from tractor_fem import diagnostics
from tractor_fem.road import (
    ISO8608_BAND,
    ISO8608_CLASSES,
    CoarseProfileWarning,
    GroundInput,
    HalfSine,
    Ramp,
    Road,
    SampledProfile,
    SpeedHistory,
    as_ground_input,
    delayed,
    iso8608_class,
    iso8608_psd,
    iso8608_variance,
    profile_psd,
)

# ISO 8608 Table: lower limit, geometric mean, upper limit of G_d(n0) in 1e-6 m^3
ISO_TABLE = {
    "A": (None, 16, 32),
    "B": (32, 64, 128),
    "C": (128, 256, 512),
    "D": (512, 1024, 2048),
    "E": (2048, 4096, 8192),
    "F": (8192, 16384, 32768),
    "G": (32768, 65536, 131072),
    "H": (131072, 262144, None),
}


def test_class_table_matches_the_standard():
    for letter, (lo, mean, hi) in ISO_TABLE.items():
        got = iso8608_class(letter)
        assert got[1] == pytest.approx(mean * 1e-6, rel=1e-15)
        assert got[0] == (0.0 if lo is None else pytest.approx(lo * 1e-6, rel=1e-15))
        assert got[2] == (math.inf if hi is None else pytest.approx(hi * 1e-6, rel=1e-15))
    assert list(ISO8608_CLASSES) == list("ABCDEFGH")
    assert iso8608_class("d") == iso8608_class("D")
    np.testing.assert_allclose(iso8608_psd([0.1, 0.2, 1.0], "D"), 1024e-6 * np.array([1.0, 0.25, 0.01]), rtol=1e-15)


@pytest.fixture(scope="module")
def long_d_road():
    # 2^21 samples at the default spacing 1/(16 n_max): ~46 km
    spacing = 1 / (16 * ISO8608_BAND[1])
    return Road.iso8608("D", speed=10 / 3.6, length=2**21 * spacing, seed=20260101)


def test_variance_equals_the_band_integral_exactly(long_d_road):
    prof = long_d_road.profile
    z = prof.heights[:-1]
    # closed form for w = 2: G_d(n0) n0^2 (1/n_min - 1/n_max)
    exact = 1024e-6 * 0.1**2 * (1 / ISO8608_BAND[0] - 1 / ISO8608_BAND[1])
    assert iso8608_variance("D") == pytest.approx(exact, rel=1e-14)
    # each harmonic carries the exact integral of G_d over its bin; the N samples of a full
    # period are orthogonal, so their mean square equals the sum to rounding (N eps)
    assert np.mean(z**2) == pytest.approx(exact, rel=z.size * 1e-16 * 10)
    assert abs(np.mean(z)) <= 1e-12 * math.sqrt(exact)
    assert prof.heights[-1] == prof.heights[0]  # periodic, sample N repeats sample 0


def test_welch_psd_within_the_class_band_and_the_statistical_error(long_d_road):
    prof = long_d_road.profile
    n_samples = prof.distance.size - 1
    nperseg = 2**14
    seg_len = nperseg * prof._dx
    n, g = profile_psd(long_d_road, segment_length=seg_len)
    # Welch, Hann, 50 % overlap: K segments, var(G_hat)/G^2 = (1 + 2 rho^2)/K with the overlap
    # correlation rho = 0.167 of the Hann window (Welch 1967)
    k_seg = (n_samples - nperseg) // (nperseg // 2) + 1
    sigma = math.sqrt((1 + 2 * 0.167**2) / k_seg)
    # away from the band edges (8 bins: the Hann leakage of the edge there is < 1e-4) and with
    # the smoothing bias of the window, ~ (1/3) G''/G / L_seg^2 = 1/(n L_seg)^2 for w = 2
    lo, hi = ISO8608_BAND
    sel = (n >= lo + 8 / seg_len) & (n <= hi - 8 / seg_len)
    ratio = g[sel] / iso8608_psd(n[sel], "D")
    bias = 1 / (n[sel] * seg_len) ** 2
    m = int(sel.sum())
    # every bin: 4.5 sigma (two-sided normal tail 7e-6 per bin, < 1 % for all m bins)
    assert np.all(np.abs(ratio - 1) <= 4.5 * sigma + bias), np.max(np.abs(ratio - 1)) / sigma
    # their mean: adjacent Hann bins are correlated, count three bins as one independent
    assert abs(np.mean(ratio) - 1) <= 4 * sigma * math.sqrt(3 / m) + np.max(bias)
    # the class: G_d(n0) fitted with w = 2 (geometric mean of G_hat (n/n0)^2) lies in class D
    g0_fit = math.exp(np.mean(np.log(g[sel] * (n[sel] / 0.1) ** 2)))
    lower, _, upper = long_d_road.class_limits
    assert lower < g0_fit < upper
    # a log-mean is biased by E[log(chi2_nu / nu)] ~ -1/nu, nu = 2 K / (1 + 2 rho^2) degrees of freedom
    nu = 2 * k_seg / (1 + 2 * 0.167**2)
    assert g0_fit == pytest.approx(1024e-6, rel=4 * sigma * math.sqrt(3 / m) + 2 / nu)


def test_seed_reproduces_and_band_is_honoured():
    a = Road.iso8608("C", speed=3.0, length=400.0, seed=7)
    b = Road.iso8608("C", speed=3.0, length=400.0, seed=7)
    c = Road.iso8608("C", speed=3.0, length=400.0, seed=8)
    np.testing.assert_array_equal(a.profile.heights, b.profile.heights)
    assert not np.allclose(a.profile.heights, c.profile.heights)
    assert a.road_class == "C" and a.band == ISO8608_BAND
    # a periodogram of the full period shows no line outside the band
    z = a.profile.heights[:-1]
    spec = np.abs(np.fft.rfft(z)) ** 2
    nk = np.fft.rfftfreq(z.size, a.profile._dx)
    outside = (nk < ISO8608_BAND[0] - 0.5 / 400.0) | (nk > ISO8608_BAND[1] + 0.5 / 400.0)
    assert np.max(spec[outside]) <= 1e-20 * np.max(spec)
    np.testing.assert_allclose(a.psd([0.05, 1.0, 5.0]), [iso8608_psd(0.05, "C")[0], iso8608_psd(1.0, "C")[0], 0.0])
    user = Road.iso8608(None, g0=5e-4, waviness=2.5, band=(0.05, 1.0), speed=2.0, length=100.0, seed=1)
    assert user.road_class is None
    assert np.mean(user.profile.heights[:-1] ** 2) == pytest.approx(iso8608_variance(5e-4, 2.5, (0.05, 1.0)), rel=1e-12)


# ---- time -> distance, exact velocities ---------------------------------------------------------


def test_velocity_is_the_exact_derivative_for_a_sampled_profile():
    rng = np.random.default_rng(0)
    d = np.cumsum(rng.uniform(0.05, 0.2, 200))
    h = rng.normal(0, 0.01, 200)
    road = Road.from_arrays(d, h, speed=2.5)
    assert isinstance(road, GroundInput)
    # inside each segment the profile is linear: a central difference there is exact to rounding
    mid = 0.5 * (d[1:] + d[:-1]) - d[0]
    t = mid / 2.5
    dt = 1e-4 * np.diff(d) / 2.5
    fd = (road.displacement(t + dt) - road.displacement(t - dt)) / (2 * dt)
    np.testing.assert_allclose(road.velocity(t), fd, rtol=1e-6)
    np.testing.assert_allclose(road.velocity(t), 2.5 * np.diff(h) / np.diff(d), rtol=1e-13)
    np.testing.assert_allclose(road.displacement((d - d[0]) / 2.5), h, rtol=1e-12, atol=1e-15)


def test_events_closed_forms():
    v = 4.0
    t = np.linspace(0.0, 3.0, 3001)
    s = v * t
    bump = Road.bump(2.0, 0.8, 0.05, speed=v)
    inside = (s >= 2.0) & (s < 2.8)
    np.testing.assert_allclose(bump.displacement(t), np.where(inside, 0.05 * np.sin(np.pi * (s - 2.0) / 0.8), 0.0), atol=1e-16)
    np.testing.assert_allclose(
        bump.velocity(t), np.where(inside, 0.05 * np.pi / 0.8 * v * np.cos(np.pi * (s - 2.0) / 0.8), 0.0), atol=1e-15
    )
    ramp = Road.ramp(1.0, 2.0, 0.1, speed=v)
    np.testing.assert_allclose(ramp.displacement(t), 0.1 * np.clip((s - 1.0) / 2.0, 0, 1), atol=1e-16)
    np.testing.assert_allclose(ramp.velocity(t), np.where((s >= 1) & (s < 3), 0.05 * v, 0.0), atol=1e-16)
    step = Road.step(5.0, 0.04, rise=0.1, speed=v)
    z = step.displacement(t)
    assert z[s < 5.0].max() == 0.0 and np.all(z[s >= 5.1] == 0.04)
    # the half-cosine rise: z' continuous, peak height pi V / (2 rise)
    assert np.max(step.velocity(np.linspace(1.2, 1.3, 100001))) == pytest.approx(0.04 * np.pi * v / 0.2, rel=1e-8)
    hole = Road.pothole(3.0, 1.0, 0.06, speed=v, shape="rectangular", edge=0.1)
    np.testing.assert_allclose(
        hole.displacement(np.array([2.9, 3.05, 3.5, 3.95, 4.1]) / v), [0, -0.03, -0.06, -0.03, 0], atol=1e-15
    )
    sine_hole = Road.pothole(3.0, 1.0, 0.06, speed=v)
    assert sine_hole.displacement(np.array([3.5 / v]))[0] == pytest.approx(-0.06, rel=1e-15)
    total = bump + ramp
    np.testing.assert_allclose(total.displacement(t), bump.displacement(t) + ramp.displacement(t), rtol=1e-15)
    np.testing.assert_allclose(total.velocity(t), bump.velocity(t) + ramp.velocity(t), rtol=1e-15)
    assert total.distance == (-math.inf, math.inf) and total.duration_covered == math.inf


def test_speed_history_distance_and_inverse():
    times, speeds = np.array([0.0, 4.0, 10.0, 12.0]), np.array([1.0, 3.0, 2.0, 2.5])
    hist = SpeedHistory(times, speeds)
    t = np.linspace(0.0, 12.0, 97)
    ref = [
        scipy.integrate.quad(lambda x: np.interp(x, times, speeds), 0.0, ti, points=times[1:-1], epsabs=0, epsrel=1e-13)[0]
        for ti in t
    ]
    np.testing.assert_allclose(hist.travelled(t), ref, rtol=1e-12, atol=1e-13)
    for d in (0.0, 3.3, 8.0, 20.0, float(hist.travelled(np.array([12.0]))[0])):
        assert hist.travelled(np.array([hist.time_at(d)]))[0] == pytest.approx(d, rel=1e-13, abs=1e-13)
    prof = Road.harmonic(0.01, 1.5, speed=(times, speeds))
    z_dot = prof.velocity(t)
    p = hist.travelled(t)
    np.testing.assert_allclose(
        z_dot, -0.01 * 2 * np.pi / 1.5 * np.sin(2 * np.pi * p / 1.5) * np.interp(t, times, speeds), atol=1e-15
    )
    with pytest.raises(ValueError, match="^t: 13.0 s is outside the speed history"):
        prof.displacement(np.array([13.0]))
    # braking to a near stop: v(t)^2 at the segment's end is 1e-18, below the rounding of the
    # distance there; its square root was taken of a negative number (math domain error)
    braking = SpeedHistory(np.array([0.0, 2.7]), np.array([1.0, 1e-9]))
    end = float(braking.travelled(np.array([2.7]))[0])
    for d in np.linspace(0.0, end, 2001):
        t_d = braking.time_at(float(d))
        # the time of a distance near the stop is as uncertain as the distance's rounding over
        # the speed there: 1.35 m * 2.2e-16 / 1e-9 m/s = 3e-7 s
        assert 0.0 <= t_d <= 2.7 + 1e-6
        assert braking.travelled(np.array([min(t_d, 2.7)]))[0] == pytest.approx(d, abs=1e-12)
    reach = 0.5 * (1.0 + 1e-9) * 2.7  # a profile that ends where the braking ends, as a user writes it
    s = np.linspace(0.0, reach, 200)
    measured = Road.from_arrays(s, 0.01 * np.sin(2 * np.pi * s / 0.5), speed=([0.0, 2.7], [1.0, 1e-9]))
    assert measured.time_covered == pytest.approx((0.0, 2.7), abs=1e-6)
    at_1s = braking.travelled(np.array([1.0]))
    assert measured.displacement(np.array([1.0]))[0] == pytest.approx(measured.profile.height(at_1s)[0], rel=1e-12)
    # a horizon rounded past the history's end (0.1 + 0.2 > 0.3) is inside it, as a profile's
    # extent allows rounding (before: refused as outside)
    short = Road.bump(0.2, 0.3, 0.05, speed=([0.0, 0.3], [2.0, 3.0]))
    assert short.displacement(np.array([0.1 + 0.2]))[0] == short.displacement(np.array([0.3]))[0]
    tf.forced_response(
        tf.SuspensionModel.paper(), (0.0, 0.1 + 0.2), 100, initial=([0, 0], [0, 0]), ground=short, decoupling="coupled"
    )
    with pytest.raises(ValueError, match=r"^t: 0\.3001 s is outside the speed history"):
        short.displacement(np.array([0.3001]))


def test_rear_contact_sees_the_front_delayed():
    front = Road.iso8608("E", speed=3.0, length=300.0, seed=5, start=0.0)
    rear = front.at_offset(2.4)
    assert delayed(front, 2.4) == rear
    t = np.linspace(1.0, 90.0, 1001)
    np.testing.assert_allclose(rear.displacement(t), front.displacement(t - 2.4 / 3.0), rtol=1e-12, atol=1e-14)
    # the slope is piecewise constant: away from the samples (where rounding picks a side) equal
    pos = (rear.position(t) - front.profile.distance[0]) / front.profile._dx
    away = np.abs(pos - np.round(pos)) > 1e-6
    np.testing.assert_allclose(rear.velocity(t)[away], front.velocity(t - 2.4 / 3.0)[away], rtol=1e-9, atol=1e-12)
    assert rear.time_covered == pytest.approx((0.8, 100.8))
    with pytest.raises(ValueError, match=r"^t: the road profile starts at s = 0 m .* contact is at s = -2.4 m"):
        rear.displacement(np.array([0.0]))
    # a front axle that starts one wheelbase along keeps the rear on the profile from t = 0
    ahead = Road.iso8608("E", speed=3.0, length=300.0, seed=5, start=2.4)
    assert ahead.at_offset(2.4).time_covered == pytest.approx((0.0, 100.0))
    assert ahead.duration_covered == pytest.approx((300.0 - 2.4) / 3.0)
    np.testing.assert_array_equal(ahead.at_offset(2.4).displacement(t), front.displacement(t))


def test_profile_shorter_than_the_drive_says_how_far_it_reaches():
    road = Road.from_arrays([0.0, 50.0, 100.0], [0.0, 0.01, 0.0], speed=2.0)
    assert road.distance == (0.0, 100.0) and road.duration_covered == 50.0
    with pytest.raises(ValueError, match=r"^t: the road profile reaches s = 100 m \(t = 50 s at this speed\) .* s = 120 m"):
        road.displacement(np.linspace(0.0, 60.0, 7))
    with pytest.raises(ValueError, match="reaches s = 100 m"):
        road.check_covers((0.0, 51.0))
    road.check_covers((0.0, 50.0))


def test_sample_warns_when_the_profile_is_coarser_than_the_mesh():
    road = Road.from_arrays(np.arange(0.0, 100.0, 0.1), np.zeros(1000), speed=2.0)
    with pytest.warns(CoarseProfileWarning, match=r"spacing 0.1 m is coarser than the mesh .* 0.001 s covers at most 0.002 m"):
        road.sample(np.linspace(0.0, 1.0, 1001))
    out = road.sample(np.linspace(0.0, 1.0, 11))  # 0.2 m per element: fine, no warning
    assert out.z.shape == (11,) and out.s[-1] == pytest.approx(2.0)
    # a generated ISO profile is band limited: its sample grid is not data, no warning
    Road.iso8608("D", speed=2.0, length=200.0, seed=1).sample(np.linspace(0.0, 1.0, 10001))


# ---- files ---------------------------------------------------------------------------------------


def test_from_file_csv_and_npy(tmp_path):
    d = np.linspace(0.0, 20.0, 41)
    h = 0.01 * np.sin(d)
    csv = tmp_path / "track.csv"
    csv.write_text("distance_m,height_m\n" + "".join(f"{a:.17g},{b:.17g}\n" for a, b in zip(d, h)))
    npy = tmp_path / "track.npy"
    np.save(npy, np.column_stack([d, h]))
    t = np.linspace(0.0, 10.0, 33)
    ref = Road.from_arrays(d, h, speed=2.0)
    for path in (csv, npy):
        road = Road.from_file(path, speed=2.0)
        np.testing.assert_array_equal(road.displacement(t), ref.displacement(t))


def test_from_file_bad_files(tmp_path):
    empty = tmp_path / "empty.csv"
    empty.write_text("")
    with pytest.raises(ValueError, match="^path: .*empty.csv: holds no profile samples"):
        Road.from_file(empty, speed=1.0)
    back = tmp_path / "back.csv"
    back.write_text("0,0\n1,0.01\n0.5,0\n")
    with pytest.raises(ValueError, match=r"^path: .*back.csv: distance: must be strictly increasing \(entry 2 = 0.5 after 1.0\)"):
        Road.from_file(back, speed=1.0)
    three = tmp_path / "three.npy"
    np.save(three, np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"^path: .*three.npy: expected two columns"):
        Road.from_file(three, speed=1.0)
    text = tmp_path / "text.csv"
    text.write_text("a,b\nc,d\n")
    with pytest.raises(ValueError, match="^path: .*text.csv: not a table of numbers"):
        Road.from_file(text, speed=1.0)
    with pytest.raises(ValueError, match="^path: no such file"):
        Road.from_file(tmp_path / "missing.csv", speed=1.0)


def test_reading_a_file_keeps_to_the_warnings_of_its_thread(tmp_path, monkeypatch):
    # Two threads held inside the CSV reader while a third raises its own warnings in its
    # capture: the third keeps them, and the warnings state is left as found (reading under
    # warnings.catch_warnings, to silence numpy's warning of an empty file, dropped the third
    # thread's warning, and its exit put back the capture's router the third had removed).
    # A file without data is still refused, and without a warning, in a thread that captures.
    from thread_warnings import Hold, overlapping
    from tractor_fem.sweep.capture import capture_warnings

    d = np.linspace(0.0, 20.0, 41)
    h = 0.01 * np.sin(d)
    path = tmp_path / "track.csv"
    path.write_text("distance_m,height_m\n" + "".join(f"{a:.17g},{b:.17g}\n" for a, b in zip(d, h)))
    loadtxt = np.loadtxt
    hold = Hold(2)

    def held(*args, **kwargs):
        hold.here()
        return loadtxt(*args, **kwargs)

    monkeypatch.setattr(np, "loadtxt", held)
    seen = overlapping(hold, lambda i: Road.from_file(path, speed=2.0), [("the other thread's", UserWarning)])
    assert seen.others == ["the other thread's"]
    assert seen.shown == [] and seen.restored and seen.errors == []
    for road in seen.results:
        np.testing.assert_array_equal(road.profile.distance, d)
        np.testing.assert_array_equal(road.profile.heights, h)
    monkeypatch.setattr(np, "loadtxt", loadtxt)
    # lines blank but for a comment are all np.loadtxt skips: a file of only those holds nothing;
    # a line of blanks is data to it (a cell that is not a number), as before
    for name, text, message in [
        ("empty.csv", "", "holds no profile samples"),
        ("comments.csv", "# c\n\ndistance,height\n# nothing else\n", "holds no profile samples"),
        ("blanks.csv", "distance,height\n   \n", r"not a table of numbers \(could not convert string '   ' to float64"),
    ]:
        (tmp_path / name).write_text(text)
        with capture_warnings() as notes, pytest.raises(ValueError, match=f"^path: .*{name}: {message}"):
            Road.from_file(tmp_path / name, speed=1.0)
        assert notes == []


def test_bad_arguments():
    with pytest.raises(ValueError, match="^speed: must be > 0, got 0.0"):
        Road.bump(0.0, 1.0, 0.1, speed=0.0)
    with pytest.raises(ValueError, match="^speed: must be > 0, got -2.0"):
        Road.from_arrays([0.0, 1.0], [0.0, 0.0], speed=-2.0)
    with pytest.raises(ValueError, match=r"^speed: must be > 0 m/s, got 0.0 at t = 1.0 s"):
        Road.ramp(0.0, 1.0, 0.1, speed=(np.array([0.0, 1.0]), np.array([1.0, 0.0])))
    with pytest.raises(ValueError, match="^road_class: expected one of the ISO 8608 classes A-H"):
        Road.iso8608("I", speed=1.0, length=100.0)
    with pytest.raises(ValueError, match="^road_class: expected one of the ISO 8608 classes A-H"):
        iso8608_class("Z")
    with pytest.raises(ValueError, match=r"^length: 50.0 m is shorter than the band's longest wavelength"):
        Road.iso8608("D", speed=1.0, length=50.0)
    # a waviness whose PSD overflows towards n_min: all heights were NaN
    with pytest.raises(ValueError, match=r"^waviness: 200 with g0 = 0.00102 m\^3 puts a height variance beyond float64"):
        Road.iso8608("D", speed=3.0, length=100.0, waviness=200.0)
    with pytest.raises(ValueError, match=r"^spacing: 0.5 m is too coarse for n_max = 2.83"):
        Road.iso8608("D", speed=1.0, length=500.0, spacing=0.5)
    with pytest.raises(ValueError, match="^rise: must be > 0, got 0.0"):
        Road.step(1.0, 0.1, rise=0.0, speed=1.0)
    with pytest.raises(ValueError, match="^distance: a profile needs at least 2 samples, got 0"):
        Road.from_arrays([], [], speed=1.0)
    with pytest.raises(ValueError, match="^height: expected 3 values like distance, got 2"):
        Road.from_arrays([0.0, 1.0, 2.0], [0.0, 1.0], speed=1.0)
    with pytest.raises(ValueError, match="^edge: two edges of 0.6 m do not fit"):
        Road.pothole(0.0, 1.0, 0.1, speed=1.0, shape="rectangular", edge=0.6)
    with pytest.raises(ValueError, match="^road: not an ISO 8608 random profile"):
        Road.bump(0.0, 1.0, 0.1, speed=1.0).psd([0.1])
    with pytest.raises(ValueError, match="^other: roads are summed only with the same speed"):
        Road.bump(0.0, 1.0, 0.1, speed=1.0) + Road.bump(0.0, 1.0, 0.1, speed=2.0)


def test_plot_road_psd_writes_a_png(tmp_path):
    from tractor_fem.plots_frequency import plot_road_psd

    road = Road.iso8608("E", speed=3.0, length=2000.0, seed=2)
    out = plot_road_psd(road, tmp_path / "psd.png")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    measured = Road.from_arrays(
        np.arange(0.0, 500.0, 0.05), np.asarray(road.profile.height(np.arange(0.0, 500.0, 0.05))), speed=3.0
    )
    assert plot_road_psd(measured, tmp_path / "m.png", road_class="E").is_file()
    with pytest.raises(TypeError, match="^road: expected a Road"):
        plot_road_psd(road.profile, tmp_path / "x.png")


def test_sum_with_equal_speed_histories_built_apart():
    hist = (np.array([0.0, 10.0]), np.array([1.0, 2.0]))
    a = Road.bump(1.0, 1.0, 0.1, speed=hist)
    b = Road.ramp(1.0, 1.0, 0.1, speed=(hist[0].copy(), hist[1].copy()))
    # d(1 s) = 1 + 0.05 m: the bump at 0.05 of its length, the ramp at 0.05
    assert (a + b).displacement(np.array([1.0]))[0] == pytest.approx(0.1 * np.sin(0.05 * np.pi) + 0.005, rel=1e-13)


def test_ground_input_protocol_and_its_check():
    class Minimal:
        def displacement(self, t):
            return 0.0 * t

        def velocity(self, t):
            return 0.0 * t

    class NotCallable:
        displacement = 1.0
        velocity = 2.0

    road = Road.bump(1.0, 0.5, 0.05, speed=2.0)
    assert isinstance(Minimal(), GroundInput) and isinstance(road, GroundInput)
    assert as_ground_input("road", road) is road
    m = Minimal()
    assert as_ground_input("road", m) is m
    for bad in (NotCallable(), object(), lambda t: t):
        with pytest.raises(TypeError, match=r"^road: expected a ground input with displacement\(t\) and velocity\(t\), got "):
            as_ground_input("road", bad)


# ---- review fixes: files, seeds, sizes ------------------------------------------------------------


def test_from_file_skips_comments_before_and_after_the_header(tmp_path):
    d = np.linspace(0.0, 20.0, 41)
    h = 0.01 * np.sin(d)
    rows = [f"{a:.17g},{b:.17g}" for a, b in zip(d, h)]
    ref = Road.from_arrays(d, h, speed=2.0)
    t = np.linspace(0.0, 10.0, 33)
    texts = {
        "before.csv": "# measured 2026-03-01\n# second comment\ndistance_m,height_m\n" + "\n".join(rows) + "\n",
        "around.csv": "# a comment\n\ndistance_m, height_m  # units\n# another\n"
        + "\n".join(rows[:20])
        + "\n# mid\n"
        + "\n".join(rows[20:])
        + "\n",
        "noheader.csv": "# only comments above the numbers\n" + "\n".join(rows) + "\n",
    }
    for name, text in texts.items():
        path = tmp_path / name
        path.write_text(text)
        road = Road.from_file(path, speed=2.0)
        np.testing.assert_array_equal(road.profile.distance, d)
        np.testing.assert_array_equal(road.displacement(t), ref.displacement(t))
    # a header in a legacy encoding (latin-1 "Höhe") is a header all the same
    legacy = tmp_path / "legacy.csv"
    legacy.write_bytes(("# Messung\nStrecke_m,H\xf6he_m\n" + "\n".join(rows) + "\n").encode("latin-1"))
    np.testing.assert_array_equal(Road.from_file(legacy, speed=2.0).displacement(t), ref.displacement(t))
    # only the first non-comment line may be a header
    two = tmp_path / "two.csv"
    two.write_text("# c\ndistance,height\nd,h\n0,0\n1,0\n")
    with pytest.raises(ValueError, match="^path: .*two.csv: not a table of numbers"):
        Road.from_file(two, speed=1.0)
    header_only = tmp_path / "header_only.csv"
    header_only.write_text("# c\ndistance,height\n# nothing else\n")
    with pytest.raises(ValueError, match="^path: .*header_only.csv: holds no profile samples"):
        Road.from_file(header_only, speed=1.0)


def test_from_file_path_must_be_a_path():
    for bad, name in ((None, "NoneType"), (3, "int"), (b"track.csv", "bytes")):
        with pytest.raises(TypeError, match=f"^path: expected a str or os.PathLike, got {name}$"):
            Road.from_file(bad, speed=1.0)


def test_seed_is_a_non_negative_integer_or_none():
    with pytest.raises(ValueError, match="^seed: expected a non-negative integer or None, got -1$"):
        Road.iso8608("D", speed=1.0, length=100.0, seed=-1)
    with pytest.raises(ValueError, match="^seed: expected a non-negative integer or None, got -3$"):
        Road.iso8608("D", speed=1.0, length=100.0, seed=np.int64(-3))
    for bad, name in ((True, "bool"), (1.0, "float"), ([1, 2], "list")):
        with pytest.raises(TypeError, match=f"^seed: expected a non-negative integer or None, got {name}$"):
            Road.iso8608("D", speed=1.0, length=100.0, seed=bad)
    # what was accepted still is, with the same profile
    a = Road.iso8608("D", speed=1.0, length=100.0, seed=np.int64(7))
    b = Road.iso8608("D", speed=1.0, length=100.0, seed=7)
    np.testing.assert_array_equal(a.profile.heights, b.profile.heights)
    assert a.profile.seed == 7
    Road.iso8608("D", speed=1.0, length=100.0, seed=0)
    Road.iso8608("D", speed=1.0, length=100.0)


def _gib(message):
    return float(message.split(" needs ")[1].split(" GiB")[0])


def test_iso8608_refuses_a_profile_that_cannot_fit(monkeypatch):
    from tractor_fem import _validation

    monkeypatch.setattr(_validation, "_available_bytes", lambda: (2**30, "MemAvailable"))
    default_dx = 1 / (16 * ISO8608_BAND[1])
    cases = [
        # (arguments, what the message names, samples: length / spacing)
        (
            dict(length=1e12),
            r"^length=1e\+12 m at spacing=1/\(16 band\[1\]\) = 0.0221 m by default \(4.53e\+13 samples\) and band\[1\]=2.83 cycles/m \(2.83e\+12 harmonics\) needs ",
            1e12 / default_dx,
        ),
        (
            dict(length=100.0, band=(0.011, 1e9)),
            r"^length=100 m at spacing=1/\(16 band\[1\]\) = 6.25e-11 m by default \(1.6e\+12 samples\) and band\[1\]=1e\+09 cycles/m \(1e\+11 harmonics\) needs ",
            100.0 * 16e9,
        ),
        (
            dict(length=100.0, spacing=1e-9),
            r"^length=100 m at spacing=1e-09 m \(1e\+11 samples\) and band\[1\]=2.83 cycles/m \(284 harmonics\) needs ",
            1e11,
        ),
    ]
    for kwargs, named, samples in cases:
        with pytest.raises(
            MemoryError, match=named + r".* GiB but only 1.0 GiB of memory is available \(MemAvailable\)$"
        ) as info:
            Road.iso8608("D", speed=1.0, **kwargs)
        # at least the three arrays of the result (distances, heights, slopes), float64
        assert 3 * 8 * samples / 2**30 <= _gib(str(info.value)) <= 10 * 8 * samples / 2**30
    # past any 64-bit address space: refused before an integer of that size is formed
    with pytest.raises(
        MemoryError, match=r"^length=1e\+18 m at .*\(4.53e\+19 samples\) .* needs .* GiB, more than a 64-bit process can address$"
    ):
        Road.iso8608("D", speed=1.0, length=1e18)
    with pytest.raises(
        MemoryError, match=r"^length=1e\+300 m at spacing=1e-10 m \(inf samples\) .* is more than a 64-bit process can address$"
    ):
        Road.iso8608("D", speed=1.0, length=1e300, spacing=1e-10)
    # what fits is built
    assert Road.iso8608("D", speed=1.0, length=400.0, seed=1).profile.distance[-1] == pytest.approx(400.0)


def test_iso8608_size_is_refused_on_this_machine_too():
    # no machine holds petabytes: the real limits refuse these before NumPy tries
    for kwargs in (dict(length=1e12), dict(length=100.0, band=(0.011, 1e9)), dict(length=1e7, spacing=1e-9)):
        with pytest.raises(MemoryError, match=r"^length=.* needs .* GiB"):
            Road.iso8608("D", speed=1.0, **kwargs)


# ---- check_mesh: events against the time mesh ---------------------------------------------------


def _no_warning(road, t, label="ground"):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        road.check_mesh(t, label)


def test_check_mesh_a_short_bump_between_the_nodes():
    from tractor_fem.errors import CoarseMeshWarning

    # the review's case: a 2 ms bump (0.02 m at 10 m/s, t = 0.5003 to 0.5023 s)
    bump = Road.bump(5.003, 0.02, 0.03, speed=10.0)
    coarse = np.linspace(0.0, 1.0, 201)  # h = 5 ms: the bump lies between the nodes 0.5 and 0.505
    assert np.all(bump.displacement(coarse) == 0.0)
    with pytest.warns(CoarseMeshWarning) as rec:
        bump.check_mesh(coarse, "ground")
    assert len(rec) == 1
    assert str(rec[0].message) == (
        "ground: the bump at 5.003 to 5.023 m lasts 0.002 s at the contact, less than 4 elements of h = 0.005 s there: "
        "the nodes sample it too coarsely (the elements integrate it exactly, so x and v at the nodes take it in "
        "whole, but the accelerations and the input there may miss its peak); use more elements "
        "(h <= 0.0005 s where it is crossed)"
    )
    fine = np.linspace(0.0, 1.0, 20001)  # h = 0.05 ms: 40 elements across
    assert np.max(bump.displacement(fine)) == pytest.approx(0.03, rel=1e-3)
    _no_warning(bump, fine)
    # "fewer than 4 elements": at h = 1 ms a 4 ms bump is enough, a 3.9 ms one is not
    t = np.linspace(0.0, 1.0, 1001)
    _no_warning(Road.bump(5.003, 0.04, 0.03, speed=10.0), t)
    with pytest.warns(CoarseMeshWarning, match=r"^ground\[1\]: the bump at 5.003 to 5.042 m lasts 0.0039 s .* h = 0.001 s"):
        Road.bump(5.003, 0.039, 0.03, speed=10.0).check_mesh(t, "ground[1]")
    # h is the longest element the crossing overlaps: one 1.2 ms element in a 0.1 ms mesh
    graded = np.linspace(0.0, 1.0, 10001)
    graded = graded[(graded < 0.50045) | (graded > 0.50155)]  # no node from 0.5004 to 0.5016 s
    with pytest.warns(CoarseMeshWarning, match=r"lasts 0.002 s at the contact, less than 4 elements of h = 0.0012 s there"):
        bump.check_mesh(graded, "ground")
    # a bump under a rear contact 2 m behind is crossed 0.2 s later, as briefly
    with pytest.warns(CoarseMeshWarning, match="^rear: the bump at 5.003 to 5.023 m lasts 0.002 s"):
        bump.at_offset(2.0).check_mesh(coarse, "rear")
    # the duration is the length over the speed there: at 1 m/s the same bump lasts 20 ms
    _no_warning(Road.bump(5.003, 0.02, 0.03, speed=1.0), np.linspace(0.0, 10.0, 2001))


def test_check_mesh_an_event_the_contact_does_not_meet():
    from tractor_fem.errors import CoarseMeshWarning, ExcitationWarning

    bump = Road.bump(5.003, 0.02, 0.03, speed=10.0)
    early = np.linspace(0.0, 0.4, 1001)
    assert np.all(bump.displacement(early) == 0.0)
    with pytest.warns(ExcitationWarning) as rec:
        bump.check_mesh(early, "ground")
    assert [str(w.message) for w in rec] == [
        "ground: the contact has not reached the bump at 5.003 to 5.023 m by the last node t = 0.4 s "
        "(it reaches it at t = 0.5003 s): its input is constant over the mesh"
    ]
    late = np.linspace(0.6, 1.0, 1001)
    with pytest.warns(ExcitationWarning) as rec:
        bump.check_mesh(late, "ground[0]")
    assert [str(w.message) for w in rec] == [
        "ground[0]: the contact has passed the bump at 5.003 to 5.023 m before the first node t = 0.6 s "
        "(it left it at t = 0.5023 s): its input is constant over the mesh"
    ]
    # the rear contact, 2 m behind, reaches it at (5.003 + 2) / 10 s
    with pytest.warns(
        ExcitationWarning, match=r"^ground\[1\]: the contact has not reached the bump .* \(it reaches it at t = 0.7003 s\)"
    ):
        bump.at_offset(2.0).check_mesh(np.linspace(0.0, 0.7, 1001), "ground[1]")
    # a ramp passed before the mesh: the ground is level at its height throughout
    ramp = Road.ramp(1.0, 2.0, 0.1, speed=4.0)
    assert np.all(ramp.displacement(np.linspace(1.0, 2.0, 11)) == 0.1)
    with pytest.warns(
        ExcitationWarning,
        match=r"^ground: the contact has passed the ramp at 1 to 3 m before the first node t = 1 s \(it left it at t = 0.75 s\)",
    ):
        ramp.check_mesh(np.linspace(1.0, 2.0, 11), "ground")
    # met by the mesh, only just: no warning (it is entered at the last node / left at the first)
    _no_warning(bump, np.linspace(0.0, 0.5004, 50001))
    _no_warning(bump, np.linspace(0.5022, 1.0, 50001))
    # a speed history that ends before the bump
    hist = (np.array([0.0, 10.0]), np.array([1.0, 2.0]))  # 15 m in 10 s
    with pytest.warns(
        ExcitationWarning,
        match=r"^g: the contact has not reached the bump at 100 to 101 m by the last node t = 10 s \(its speed history ends first\)",
    ):
        Road.bump(100.0, 1.0, 0.1, speed=hist).check_mesh(np.linspace(0.0, 10.0, 1001), "g")
    # with a history the crossing time comes from it: d(t) = t + t^2/20, the bump at 1 to 2 m
    # is crossed from t = 10 (sqrt(1.2) - 1) to 10 (sqrt(1.4) - 1) s
    dur = 10 * (math.sqrt(1.4) - math.sqrt(1.2))
    with pytest.warns(
        CoarseMeshWarning, match=rf"^g: the bump at 1 to 2 m lasts {dur:.3g} s at the contact, less than 4 elements of h = 1 s"
    ):
        Road.bump(1.0, 1.0, 0.1, speed=hist).check_mesh(np.linspace(0.0, 10.0, 11), "g")


def test_check_mesh_steps_and_potholes():
    from tractor_fem.errors import CoarseMeshWarning, ExcitationWarning

    # a step is as short as its rise: 0.1 m at 10 m/s = 10 ms
    step = Road.step(5.0, 0.04, rise=0.1, speed=10.0)
    with pytest.warns(
        CoarseMeshWarning,
        match=r"^ground: the rise of the step at 5 to 5.1 m lasts 0.01 s at the contact, less than 4 elements of h = 0.01 s there: .* use more elements \(h <= 0.0025 s",
    ):
        step.check_mesh(np.linspace(0.0, 1.0, 101), "ground")
    _no_warning(step, np.linspace(0.0, 1.0, 1001))
    with pytest.warns(
        ExcitationWarning, match=r"^ground: the contact has passed the step at 5 to 5.1 m before the first node t = 0.6 s"
    ):
        step.check_mesh(np.linspace(0.6, 1.0, 11), "ground")
    # a rounded pothole of 1 m at 4 m/s lasts 0.25 s
    hole = Road.pothole(3.0, 1.0, 0.06, speed=4.0)
    with pytest.warns(
        CoarseMeshWarning,
        match=r"^ground: the pothole at 3 to 4 m lasts 0.25 s at the contact, less than 4 elements of h = 0.1 s",
    ):
        hole.check_mesh(np.linspace(0.0, 2.0, 21), "ground")
    _no_warning(hole, np.linspace(0.0, 2.0, 101))
    with pytest.warns(
        ExcitationWarning,
        match=r"^ground: the contact has not reached the pothole at 3 to 4 m .* \(it reaches it at t = 0.75 s\)",
    ):
        hole.check_mesh(np.linspace(0.0, 0.5, 101), "ground")
    # a rectangular one: its edges (0.1 m, 25 ms) must be resolved
    flat = Road.pothole(3.0, 1.0, 0.06, speed=4.0, shape="rectangular", edge=0.1)
    with pytest.warns(CoarseMeshWarning) as rec:
        flat.check_mesh(np.linspace(0.0, 2.0, 101), "ground")
    assert [str(w.message).split(" lasts ")[0] for w in rec] == [
        "ground: the first edge of the pothole at 3 to 4 m",
        "ground: the last edge of the pothole at 3 to 4 m",
    ]
    assert all("lasts 0.025 s at the contact, less than 4 elements of h = 0.02 s" in str(w.message) for w in rec)
    _no_warning(flat, np.linspace(0.0, 2.0, 1001))
    # its exact velocity: -depth V / edge on the first edge, +depth V / edge on the last, 0 between
    t = np.array([3.05, 3.5, 3.95, 4.05]) / 4.0
    np.testing.assert_allclose(flat.velocity(t), [-0.06 * 4.0 / 0.1, 0.0, 0.06 * 4.0 / 0.1, 0.0], rtol=1e-14)
    # events in a sum are checked one by one
    both = Road.bump(1.0, 0.02, 0.01, speed=4.0) + Road.ramp(20.0, 1.0, 0.1, speed=4.0)
    with pytest.warns(Warning) as rec:
        both.check_mesh(np.linspace(0.0, 2.0, 201), "ground")
    assert [(w.category, str(w.message).split(" lasts ")[0].split(" by ")[0]) for w in rec] == [
        (CoarseMeshWarning, "ground: the bump at 1 to 1.02 m"),
        (ExcitationWarning, "ground: the contact has not reached the ramp at 20 to 21 m"),
    ]


def test_check_mesh_leaves_random_and_measured_profiles_alone_and_checks_its_arguments():
    rough = Road.iso8608("D", speed=10.0, length=200.0, seed=3)
    _no_warning(rough, np.linspace(0.0, 10.0, 3))
    _no_warning(Road.from_arrays([0.0, 0.01, 100.0], [0.0, 0.01, 0.0], speed=10.0), np.linspace(0.0, 5.0, 3))
    _no_warning(Road.harmonic(0.01, 0.05, speed=10.0), np.linspace(0.0, 5.0, 3))
    bump = Road.bump(1.0, 0.5, 0.05, speed=2.0)
    with pytest.raises(TypeError, match="^label: expected a str, got int"):
        bump.check_mesh(np.linspace(0.0, 1.0, 11), 0)
    with pytest.raises(ValueError, match=r"^t: expected a 1-D array of at least 2 node times, got shape \(1,\)"):
        bump.check_mesh(np.array([0.0]), "ground")


def test_a_uniform_profile_gives_the_slope_ahead_at_every_sample_as_a_non_uniform_one():
    # floor((s - d0) / dx) rounds below at some samples (4.3 / 0.1 = 42.999...), which gave the
    # slope of the segment behind there; the module promises the segment ahead, as the
    # non-uniform search gives. Checked at every sample but the last and between samples.
    # Distances on the ideal grid d0 + i dx (linspace) and off it (0.3 as read from a file is
    # not 3 * 0.1): both uniform to the profile's test, both must give the stored samples.
    h = np.cumsum(np.random.default_rng(3).normal(size=101)) * 1e-3
    for d in (np.linspace(0.0, 10.0, 101), np.round(np.arange(101) * 0.1, 12)):
        slopes = np.diff(h) / np.diff(d)
        uniform = Road.from_arrays(d, h, speed=1.0)
        at = d[:-1].copy()
        np.testing.assert_array_equal(uniform.velocity(at), slopes)
        mid = 0.5 * (d[:-1] + d[1:])
        np.testing.assert_allclose(uniform.velocity(mid), slopes, rtol=1e-12)
        np.testing.assert_array_equal(uniform.displacement(at), h[:-1])


def test_a_bump_crossed_beyond_a_speed_history_is_judged_on_its_part_in_the_mesh():
    # The same motion as a constant 1 m/s, given as a history over the mesh: a bump the contact
    # is on at t = 0 (it began before the history) or still on at the end was not checked.
    import warnings

    from tractor_fem.errors import CoarseMeshWarning

    t = np.linspace(0.0, 4.0, 5)
    for at, length in ((0.0, 1.0), (3.5, 2.0)):
        constant = Road.bump(at, length, 0.05, speed=1.0, start=0.5)
        history = Road.bump(at, length, 0.05, speed=([0.0, 4.0], [1.0, 1.0]), start=0.5)
        with pytest.warns(CoarseMeshWarning, match=r"^ground: the bump at .* less than 4 elements of h = 1 s"):
            constant.check_mesh(t, "ground")
        with pytest.warns(CoarseMeshWarning, match=r"^ground: the bump at .* less than 4 elements of h = 1 s"):
            history.check_mesh(t, "ground")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # resolved: a 1 s crossing on elements of 10 ms, either way
        fine = np.linspace(0.0, 4.0, 401)
        for start in (0.5, 0.99):  # 0.99: 10 ms of the crossing in the mesh, but it lasts 1 s
            Road.bump(0.0, 1.0, 0.05, speed=1.0, start=start).check_mesh(fine, "ground")
            Road.bump(0.0, 1.0, 0.05, speed=([0.0, 4.0], [1.0, 1.0]), start=start).check_mesh(fine, "ground")


def test_a_sine_pothole_refuses_an_edge():
    with pytest.raises(ValueError, match=r"^edge: only a rectangular pothole has edges"):
        Road.pothole(0.0, 1.0, 0.1, speed=1.0, shape="sine", edge=0.3)


def test_an_event_that_float64_cannot_place_or_whose_slope_it_cannot_hold_is_refused_by_name():
    # accepted before, then a non-finite ground.velocity inside the solve with RuntimeWarnings, or
    # (a bump of 1e-200 m at 1 m: no length in float64) a "solution" with max |a| = 3.7e196 m/s^2
    for make, text in [
        (lambda: Road.bump(1.0, 1e-200, 0.05, speed=1.0), r"^length: 1e-200 m is below the resolution of float64 at at = 1 m$"),
        (lambda: Road.step(1.0, 0.05, rise=1e-310, speed=1.0), r"^rise: 1e-310 m is below the resolution"),
        (lambda: Road.ramp(1.0, 1e-310, 0.05, speed=1.0), r"^length: 1e-310 m is below the resolution"),
        (lambda: Road.pothole(1.0, 0.5, 0.05, shape="rectangular", edge=1e-310, speed=1.0), r"^edge: 1e-310 m is below"),
        (lambda: Road.bump(1.0, 0.5, 1e308, speed=1.0), r"^height: 1e\+308 m over 0.5 m rises with a slope beyond float64$"),
        (lambda: Road.bump(0.0, 1e-310, 0.05, speed=1.0), r"^height: 0.05 m over 1e-310 m rises with a slope beyond float64$"),
    ]:
        with pytest.raises(ValueError, match=text):
            make()
    Road.bump(1e6, 1e-6, 0.05, speed=1.0)  # short, and still placed: accepted


def test_lines_of_a_generated_road_are_its_band_powers_as_driven():
    # generate_iso8608 puts P_k = int G_d dn over [n_k - dn/2, n_k + dn/2] (cut to the band) on the
    # line n_k = k / L; the linear interpolation between samples passes it with sinc^2(n dx) in
    # amplitude. The FFT recovers P_k to rounding: 1e-9 relative, or 1e-15 of the largest line.
    from tractor_fem.road import RandomProfile, _psd_integral

    road = tf.Road.iso8608("E", speed=2.0, length=700.0, seed=8)
    prof = road.profile
    n, power = prof.lines()
    length = 700.0
    k = np.rint(n * length)
    np.testing.assert_array_equal(k, np.arange(k[0], k[-1] + 1))
    lo, hi = ISO8608_BAND
    a, b = np.clip((k - 0.5) / length, lo, hi), np.clip((k + 0.5) / length, lo, hi)
    assert np.all(b > a) and k[0] == math.floor(lo * length - 0.5) + 1  # exactly the lines with power
    dx = length / (prof.heights.size - 1)
    expected = _psd_integral(prof.g0, prof.waviness, a, b) * np.sinc(n * dx) ** 4
    np.testing.assert_allclose(power, expected, rtol=1e-9, atol=1e-15 * float(np.max(expected)))
    # a narrower band keeps the lines whose bins overlap it
    n2, p2 = prof.lines((0.1, 0.5))
    assert n2[0] <= 0.1 + 0.5 / length and n2[-1] >= 0.5 - 0.5 / length
    np.testing.assert_array_equal(p2, power[(n >= n2[0]) & (n <= n2[-1])])
    # a profile that is not one period of a uniform grid has no lines
    odd = RandomProfile(np.array([0.0, 1.0, 3.0]), np.zeros(3), g0=1e-3)
    with pytest.raises(ValueError, match=r"^road: the profile's lines need a uniform, periodic sample grid"):
        odd.lines()


def test_generated_roads_have_an_fft_friendly_even_sample_count():
    # next_fast_len gave 5625 samples for 120 m; made even by adding one, 5626 = 2 x 29 x 97, and
    # the FFT of the road (and of its lines) took up to ten times longer at some lengths.
    for length in (120.0, 700.0, 50_000.0):
        n = tf.Road.iso8608("D", speed=1.0, length=length, seed=0).profile.heights.size - 1
        assert n % 2 == 0
        for p in (2, 3, 5):
            while n % p == 0:
                n //= p
        assert n == 1, length


# ----------------------------------------------------------------------- the road's periodic content


def _content_warnings(caught: list[warnings.WarningMessage], what: str) -> list[str]:
    return [str(w.message) for w in caught if issubclass(w.category, tf.CoarseMeshWarning) and what in str(w.message)]


@pytest.mark.parametrize("order", [1, 2, 3])
@pytest.mark.parametrize("name", ["paper", "quarter_car", "tractor_chain"])
def test_the_mesh_is_judged_by_the_periodic_content_of_its_road(name: str, order: int) -> None:
    # Nothing compared the elements with the frequency of a road's harmonic: 200 elements of
    # degree 3 over 10 s under a 20 Hz road (omega h = 6.3) gave the paper's model x off by 144 %
    # without a warning. The prediction (diagnostics.input_error) is checked against the exact
    # forced response: from its steady state, so that the error measured is the response's to
    # the input, on the mesh where the prediction is half the warning's 1 % (no warning) and
    # twice it (one warning).
    model = getattr(tf.SuspensionModel, name)()
    f, span, z0 = 20.0, 2.0, 0.01
    w = 2.0 * math.pi * f
    road = Road.harmonic(z0, 10.0 / f, speed=10.0)
    r = np.ones(model.n_dof)
    x_hat = np.linalg.solve(
        model.stiffness - w * w * model.mass + 1j * w * model.damping, (model.stiffness @ r + 1j * w * (model.damping @ r)) * z0
    )
    for target, warned in ((diagnostics.WARN_ERROR / 2, 0), (2 * diagnostics.WARN_ERROR, 1)):
        n = math.ceil(span * w / diagnostics.input_omega_h(target, order))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            resp = tf.forced_response(
                model, (0.0, span), n, initial=(x_hat.real, (1j * w * x_hat).real), ground=road, decoupling="coupled", order=order
            )
        said = _content_warnings(caught, "the road's harmonic of wavelength 0.5 m reaches 20 Hz at the contact")
        assert len(said) == warned, said
        predicted = diagnostics.input_error(w * span / n, order)
        phase = np.exp(1j * w * resp.t)[:, None]
        for got, amp in ((resp.x, x_hat), (resp.v, 1j * w * x_hat)):
            exact = (phase * amp[None, :]).real
            assert np.max(np.abs(got - exact)) <= predicted * np.max(np.abs(exact))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        tf.forced_response(
            model, (0.0, 10.0), 200, initial=(np.zeros(model.n_dof),) * 2, ground=road, decoupling="coupled", order=3
        )
    said = _content_warnings(caught, "reaches 20 Hz")
    assert len(said) == 1 and "degree 3 of up to h = 0.05 s (omega h = 6.28)" in said[0], said


def test_a_harmonic_on_a_random_road_and_a_speed_historys_top_speed_judge_the_mesh() -> None:
    # Of a random road plus a 20 Hz harmonic, the harmonic is named; the random profile is not
    # judged by the top of its band (Profile.content: the response carries little of it).
    random = Road.iso8608("D", speed=10.0, length=800.0, seed=1)
    road = random + Road.harmonic(0.01, 0.5, speed=10.0)
    w = 2.0 * math.pi * 20.0
    for order in (1, 2, 3):
        for target, warned in ((diagnostics.WARN_ERROR / 2, 0), (2 * diagnostics.WARN_ERROR, 1)):
            n = math.ceil(60.0 * w / diagnostics.input_omega_h(target, order))
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                road.check_mesh(np.linspace(0.0, 60.0, n + 1), "ground", order=order)
                random.check_mesh(np.linspace(0.0, 60.0, 61), "ground", order=order)
            said = _content_warnings(caught, "")
            assert len(said) == warned and all("harmonic of wavelength 0.5 m reaches 20 Hz" in t for t in said), said
    with warnings.catch_warnings(record=True) as caught:  # without the degree: the events alone, as before
        warnings.simplefilter("always")
        road.check_mesh(np.linspace(0.0, 60.0, 11), "ground")
    assert caught == []
    # A speed history: its highest speed over the mesh, 12 m/s at t = 5 s inside [0, 10], and
    # 2 + 10 * 2 / 5 = 6 m/s at the end of [0, 2].
    history = SpeedHistory(np.array([0.0, 5.0, 10.0]), np.array([2.0, 12.0, 4.0]))
    wavy = Road.harmonic(0.01, 0.5, speed=history)
    ((what, f, _, _),) = wavy.content_errors((0.0, 10.0), 0.01, 1)
    assert (what, f) == ("harmonic of wavelength 0.5 m", pytest.approx(24.0, rel=1e-12))
    ((_, f, _, _),) = wavy.content_errors((0.0, 2.0), 0.01, 1)
    assert f == pytest.approx(12.0, rel=1e-12)
    assert wavy.content_errors((0.0, 10.0), 1e-5, 1) == []


def test_the_psd_of_an_unevenly_sampled_profile_is_that_of_the_profile() -> None:
    # Measured profiles are often sampled at uneven spacing; profile_psd refused them, and
    # `tractor-fem ride` failed on its road figure after solving the whole day. A sine of
    # wavelength 2 m and amplitude 0.01 m sampled at spacings 0.04-0.06 m: its PSD peaks at
    # 0.5 cycles/m and holds its mean square a^2 / 2 (Welch with Hann windows keeps the
    # integral of a tone to the leakage outside the summed band).
    rng = np.random.default_rng(4)
    s = np.concatenate([[0.0], np.cumsum(rng.uniform(0.04, 0.06, 8000))])
    a = 0.01
    road = Road.from_arrays(s, a * np.sin(2.0 * np.pi * s / 2.0), speed=3.0)
    n, g = profile_psd(road)
    assert n[np.argmax(g)] == pytest.approx(0.5, abs=n[1] - n[0])
    assert np.sum(g) * (n[1] - n[0]) == pytest.approx(a * a / 2.0, rel=1e-2)


def test_a_profile_whose_step_between_samples_is_beyond_float64_is_refused_by_name() -> None:
    # Finite samples whose straight line is not in float64 (a rise of 2e308): every height and
    # slope read between them was inf, reported inside the solve as a non-finite value of the
    # ground's displacement, naming neither the profile nor the samples.
    with pytest.raises(ValueError, match=r"^height: the step from entry 1 to 2 \(1e\+308 to -1e\+308\) is beyond float64$"):
        Road.from_arrays([0.0, 1.0, 2.0], [0.0, 1e308, -1e308], speed=1.0)
    with pytest.raises(ValueError, match=r"^distance: the step from entry 0 to 1 \(-1e\+308 to 1e\+308\) is beyond float64$"):
        Road.from_arrays([-1e308, 1e308], [0.0, 0.0], speed=1.0)
    edge = Road.from_arrays([0.0, 1.0], [0.0, 1e308], speed=1.0)  # a step at the largest double stays
    assert np.isfinite(edge.displacement(np.array([0.5])))[0]


def test_a_roads_kinks_are_the_times_its_contact_crosses_the_edges_of_its_events() -> None:
    # A bump's two ends, a flat pothole's four corners, a step's rise; a rear contact's later;
    # a speed history's own times; only those inside the open window, sorted, each once.
    bump = tf.Road.bump(1.0, 0.4, 0.03, speed=2.0)
    np.testing.assert_allclose(bump.kinks(0.0, 10.0), [0.5, 0.7], rtol=1e-15)
    assert bump.kinks(0.5, 0.7).size == 0  # ends of the window are not inside it
    np.testing.assert_allclose(bump.at_offset(1.0).kinks(0.0, 10.0), [1.0, 1.2], rtol=1e-15)
    hole = tf.Road.pothole(2.0, 1.0, 0.05, speed=4.0, shape="rectangular", edge=0.2)
    np.testing.assert_allclose(hole.kinks(0.0, 10.0), [0.5, 0.55, 0.7, 0.75], rtol=1e-15)
    step = tf.Road.step(3.0, 0.1, rise=0.5, speed=5.0)
    np.testing.assert_allclose(step.kinks(0.0, 10.0), [0.6, 0.7], rtol=1e-15)
    both = tf.Road(HalfSine(1.0, 0.4, 0.03) + Ramp(5.0, 1.0, 0.1), 2.0)
    np.testing.assert_allclose(both.kinks(0.0, 2.55), [0.5, 0.7, 2.5], rtol=1e-15)
    history = tf.Road(HalfSine(3.0, 1.0, 0.03), SpeedHistory([0.0, 2.0, 4.0], [1.0, 2.0, 2.0]))
    # 3 m at t = 2 s (the ramp from 1 to 2 m/s covers 3 m), 4 m at 2.5 s
    np.testing.assert_allclose(history.kinks(0.0, 4.0), [2.0, 2.5], rtol=1e-12)
    assert tf.Road.harmonic(0.01, 2.0, speed=3.0).kinks(0.0, 10.0).size == 0


def test_a_contact_off_the_profile_for_the_whole_speed_history_is_said_so_not_at_an_infinite_time() -> None:
    # The time at which the contact is at the profile's end was -inf or inf there: "(t = -inf s
    # at this speed)".
    prof = SampledProfile(np.linspace(0.0, 100.0, 1001), 0.01 * np.sin(np.linspace(0.0, 100.0, 1001)))
    history = SpeedHistory([0.0, 10.0], [2.0, 3.0])
    past = Road(prof, history, start=150.0)
    with pytest.raises(ValueError, match=r"^t: the road profile reaches s = 100 m \(passed before the speed history begins\)"):
        past.displacement(np.array([0.0, 1.0]))
    short = Road(prof, history, start=-50.0)
    with pytest.raises(ValueError, match=r"^t: the road profile starts at s = 0 m \(not reached before the speed history ends\)"):
        short.displacement(np.array([0.0, 1.0]))
    with pytest.raises(ValueError, match=r"\(t = 4\.\d+ s at this speed\)"):
        Road(prof, history, start=90.0).displacement(np.array([0.0, 9.0]))
