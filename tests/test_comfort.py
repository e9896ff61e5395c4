"""ISO 2631-1 weightings, ride metrics, streaming accumulation and daily exposure.

Oracles: the standard's tabulated weighting factors (ISO 2631-1 Tables 3 and 4), the analog
definition written out independently here, closed forms of the metrics for a sampled sine and a
half-sine shock, and the Directive's formulas evaluated by hand.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import tractor_fem.comfort as cf
from scipy import signal  # type: ignore[import-untyped, unused-ignore]

# Weighting factors x 1000 at the nominal one-third-octave centres (Hz), as printed. Wk: the check
# values of the project's ride README (16 Hz: 769) plus ISO 2631-1 Table 3; Wd, Wf: ISO 2631-1 Table 3; Wc,
# We, Wj: ISO 2631-1 Table 4. Strings keep the printed digits (the rounding unit).
TABLES: dict[str, dict[float, str]] = {
    "Wk": {
        0.1: "31.2",
        0.125: "48.6",
        0.16: "79.0",
        0.2: "121",
        0.25: "182",
        0.315: "263",
        0.4: "352",
        0.5: "418",
        0.63: "459",
        0.8: "477",
        1.0: "482",
        1.25: "484",
        1.6: "494",
        2.0: "531",
        2.5: "631",
        3.15: "804",
        4.0: "967",
        5.0: "1039",
        6.3: "1054",
        8.0: "1036",
        10.0: "988",
        12.5: "902",
        16.0: "769",
        20.0: "636",
        25.0: "513",
        31.5: "405",
        40.0: "314",
        50.0: "246",
        63.0: "186",
        80.0: "132",
    },
    "Wd": {
        0.1: "62.4",
        0.125: "97.3",
        0.16: "158",
        0.2: "243",
        0.25: "365",
        0.315: "530",
        0.4: "713",
        0.5: "853",
        0.63: "944",
        0.8: "992",
        1.0: "1011",
        1.25: "1008",
        1.6: "968",
        2.0: "890",
        2.5: "776",
        3.15: "642",
        4.0: "512",
        5.0: "409",
        6.3: "323",
        8.0: "253",
        10.0: "212",
        12.5: "161",
        16.0: "125",
        20.0: "100",
        25.0: "80.0",
        31.5: "63.2",
        40.0: "49.4",
        50.0: "38.8",
        63.0: "29.5",
        80.0: "21.1",
    },
    "Wf": {
        0.02: "24.2",
        0.025: "37.7",
        0.0315: "59.7",
        0.04: "97.1",
        0.05: "157",
        0.063: "267",
        0.08: "461",
        0.1: "695",
        0.125: "895",
        0.16: "1006",
        0.2: "992",
        0.25: "854",
        0.315: "619",
        0.4: "384",
        0.5: "224",
        0.63: "116",
        0.8: "53.0",
        1.0: "23.5",
        1.25: "9.98",
        1.6: "3.77",
        2.0: "1.55",
        2.5: "0.64",
        3.15: "0.25",
        4.0: "0.097",
    },
    "Wc": {
        0.1: "62.4",
        0.125: "97.2",
        0.16: "158",
        0.2: "243",
        0.25: "364",
        0.315: "527",
        0.4: "708",
        0.5: "843",
        0.63: "929",
        0.8: "972",
        1.0: "991",
        1.25: "1000",
        1.6: "1007",
        2.0: "1012",
        2.5: "1017",
        3.15: "1022",
        4.0: "1024",
        5.0: "1013",
        6.3: "974",
        8.0: "891",
        10.0: "776",
        12.5: "647",
        16.0: "512",
        20.0: "409",
        25.0: "325",
        31.5: "256",
        40.0: "199",
        50.0: "156",
        63.0: "118",
        80.0: "84.4",
    },
    "We": {
        0.1: "62.5",
        0.125: "97.5",
        0.16: "159",
        0.2: "245",
        0.25: "368",
        0.315: "536",
        0.4: "723",
        0.5: "862",
        0.63: "939",
        0.8: "941",
        1.0: "880",
        1.25: "772",
        1.6: "632",
        2.0: "512",
        2.5: "409",
        3.15: "323",
        4.0: "253",
        5.0: "202",
        6.3: "160",
        8.0: "125",
        10.0: "100",
        12.5: "80.1",
        16.0: "62.5",
        20.0: "50.0",
        25.0: "39.9",
        31.5: "31.6",
        40.0: "24.7",
        50.0: "19.4",
        63.0: "14.8",
        80.0: "10.5",
    },
    "Wj": {
        0.1: "31.0",
        0.125: "48.3",
        0.16: "78.5",
        0.2: "120",
        0.25: "181",
        0.315: "262",
        0.4: "351",
        0.5: "417",
        0.63: "458",
        0.8: "478",
        1.0: "484",
        1.25: "485",
        1.6: "483",
        2.0: "482",
        2.5: "489",
        3.15: "524",
        5.0: "793",
        6.3: "946",
        8.0: "1017",
        10.0: "1030",
        12.5: "1026",
        16.0: "1018",
        20.0: "1012",
        25.0: "1007",
        31.5: "1001",
        40.0: "991",
        50.0: "972",
        63.0: "931",
        80.0: "843",
    },
}
# Wj at 4 Hz is left out: the copy of Table 4 available here prints 528, which breaks the
# monotone run 524 -> 793 of its neighbours; the analog definition gives 628.
# Wd at 10 Hz: the printed 212 is a known misprint of ISO 2631-1 Table 3 (the analog definition
# gives 202); it is held to the ISO 8041 tolerance only, not to the rounding of the table.
MISPRINTS = {("Wd", 10.0)}

#: ISO 8041:2005 tolerance on the frequency weighting in the nominal band: +-1 dB (+12 %/-11 %).
ISO8041_DB = 1.0


def _table_cases() -> list[tuple[str, float, str]]:
    return [(name, f, v) for name, tab in TABLES.items() for f, v in tab.items()]


@pytest.mark.parametrize(("name", "f", "printed"), _table_cases())
def test_weighting_matches_standard_table(name: str, f: float, printed: str) -> None:
    w = cf.weighting(name)
    value = float(printed) / 1000.0
    got = float(w.magnitude(f))
    assert abs(20.0 * math.log10(got / value)) <= ISO8041_DB
    if (name, f) not in MISPRINTS:
        decimals = len(printed.split(".")[1]) if "." in printed else 0
        unit = 10.0 ** (-decimals) / 1000.0
        # within one unit of the last printed digit (the printed factors are rounded, and a few
        # differ by one unit from rounding the exact analog value: Wk 1.25 Hz 484 vs 484.55)
        assert abs(got - value) <= unit


def _independent(f: np.ndarray, p: tuple[float | None, ...], gain: float) -> np.ndarray:
    """ISO 2631-1 Annex A written out stage by stage, as in the ride README."""
    f1, f2, f3, f4, q4, f5, q5, f6, q6 = p
    s = 2j * np.pi * f
    w1, w2 = 2 * np.pi * f1, 2 * np.pi * f2  # type: ignore[operator]
    h = 1 / (1 + np.sqrt(2) * w1 / s + (w1 / s) ** 2) / (1 + np.sqrt(2) * s / w2 + (s / w2) ** 2)
    if f4 is not None:
        w4 = 2 * np.pi * f4
        num = 1 if f3 is None else 1 + s / (2 * np.pi * f3)
        h = h * num / (1 + s / (q4 * w4) + (s / w4) ** 2)  # type: ignore[operator]
    if f5 is not None:
        w5, w6 = 2 * np.pi * f5, 2 * np.pi * f6  # type: ignore[operator]
        h = h * (1 + s / (q5 * w5) + (s / w5) ** 2) / (1 + s / (q6 * w6) + (s / w6) ** 2) * (w5 / w6) ** 2  # type: ignore[operator]
    return np.asarray(gain * h)


PARAMS = {
    "Wk": (0.4, 100, 12.5, 12.5, 0.63, 2.37, 0.91, 3.35, 0.91),
    "Wd": (0.4, 100, 2.0, 2.0, 0.63, None, None, None, None),
    "Wf": (0.08, 0.63, None, 0.25, 0.86, 0.0625, 0.80, 0.10, 0.80),
    "Wc": (0.4, 100, 8.0, 8.0, 0.63, None, None, None, None),
    "We": (0.4, 100, 1.0, 1.0, 0.63, None, None, None, None),
    "Wj": (0.4, 100, None, None, None, 3.75, 0.91, 5.32, 0.91),
    "Wb": (0.4, 100, 16.0, 16.0, 0.55, 2.5, 0.90, 4.0, 0.95),
}


@pytest.mark.parametrize("name", list(PARAMS))
def test_response_matches_analog_definition(name: str) -> None:
    # Wb: no tabulated ISO 2631-4 factors were available; it is checked against its analog
    # definition (ISO 2631-4 Table A.1, gain 1.024 from ISO 8041) only.
    w = cf.weighting(name)
    f = np.geomspace(0.01, 400, 300)
    want = _independent(f, PARAMS[name], 1.024 if name == "Wb" else 1.0)
    np.testing.assert_allclose(w.response(f), want, rtol=1e-12)
    b, a = w.analog_ba()
    _, h = signal.freqs(b, a, worN=2 * np.pi * f)
    np.testing.assert_allclose(h, want, rtol=1e-9)


def test_unknown_weighting_lists_names() -> None:
    with pytest.raises(ValueError, match=r"^name: unknown weighting 'Wz'; known: Wk, Wd, Wf, Wc, We, Wj, Wb$"):
        cf.weighting("Wz")
    assert cf.weighting_names() == ("Wk", "Wd", "Wf", "Wc", "We", "Wj", "Wb")


#: err * N^2 as stated in DigitalWeighting's docstring
WARP_CONSTANT = {"Wk": 3.3, "Wd": 3.3, "Wc": 3.3, "We": 3.3, "Wb": 3.2, "Wj": 0.70, "Wf": 5.7}


@pytest.mark.parametrize("name", list(WARP_CONSTANT))
def test_digital_error_scales_as_inverse_square_of_samples_per_cycle(name: str) -> None:
    w = cf.weighting(name)
    c = WARP_CONSTANT[name]
    for n_per_cycle in (10.0, 20.0, 40.0):
        err = cf.digital_error(w, n_per_cycle * w.f2)
        assert abs(err * n_per_cycle**2 / c - 1) < 0.03  # bilinear warping, second order
    assert cf.digital_error(w, math.sqrt(c / 0.0097) * w.f2) < 0.01


def test_sine_through_digital_filter_gives_weighting_factor() -> None:
    # a sine of r.m.s. 1 m/s^2 at f: a_w = |W(f)| to 1e-3 after the transient, fs = 4 kHz
    # (digital error over the band < 0.21 %, at f <= 31.5 Hz below 2e-4).
    fs = 4000.0
    for name, f in (("Wk", 1.0), ("Wk", 5.0), ("Wk", 31.5), ("Wd", 2.0), ("Wc", 8.0), ("Wj", 10.0), ("Wb", 16.0)):
        w = cf.weighting(name)
        dig = w.digital(fs)
        per = round(fs / f)
        n_settle = int(10 * fs)
        n = n_settle + 40 * per
        t = np.arange(n) / fs
        y = dig.apply(math.sqrt(2) * np.sin(2 * np.pi * f * t))[n_settle:]
        aw = math.sqrt(float(np.mean(y**2)))
        assert abs(aw / float(w.magnitude(f)) - 1) < 1e-3, (name, f)
    w = cf.weighting("Wf")  # motion sickness band: fs = 20 Hz is 32 samples per cycle at f2
    dig = w.digital(20.0)
    t = np.arange((200 * 20) + 20 * 125) / 20.0
    y = dig.apply(math.sqrt(2) * np.sin(2 * np.pi * 0.16 * t))[4000:]
    assert abs(math.sqrt(float(np.mean(y**2))) / float(w.magnitude(0.16)) - 1) < 1e-3


def test_streaming_filter_equals_one_call() -> None:
    rng = np.random.default_rng(1)
    x = rng.standard_normal(50_000)
    dig = cf.weighting("Wk").digital(1000.0)
    whole = dig.apply(x)
    stream = dig.stream()
    cuts = np.sort(rng.choice(np.arange(1, x.size), 30, replace=False))
    parts = [stream.process(c) for c in np.split(x, cuts)]
    np.testing.assert_allclose(np.concatenate(parts), whole, rtol=0, atol=1e-12 * np.max(np.abs(whole)))


def test_coarse_sampling_warns_and_refuses() -> None:
    w = cf.weighting("Wk")
    with pytest.warns(cf.CoarseSamplingWarning, match=r"^fs: 500 Hz gives 5 samples per cycle at f2 = 100 Hz"):
        d = w.digital(500.0)
    assert d.max_relative_error > 0.05
    with pytest.raises(ValueError, match="^fs: 200 Hz is at or below twice"):
        w.digital(200.0)
    assert w.digital(1000.0).max_relative_error < 0.035  # no warning at 1 kHz (filterwarnings=error)
    with pytest.warns(cf.CoarseSamplingWarning):
        w.digital(1000.0, rtol=0.01)


def test_a_rate_too_fine_for_float64_is_told_to_be_coarser_or_refused() -> None:
    """Above about 1e7 Hz the poles of the digital Wk lie within rounding of z = 1: its error
    grows with the rate (0.39 at 1e8 Hz, 1.0 at 3e8 Hz, against 4.6e-3 at 1e7 Hz), so the
    warning advises a coarser rate (it advised 2.8e8 Hz for 1e8); at 1e20 Hz the response is not
    even finite, which NaN > rtol hid: the filter was returned without a warning."""
    w = cf.weighting("Wk")
    assert cf.digital_error(w, 1e7) < 0.5 * cf.DEFAULT_DIGITAL_RTOL < cf.digital_error(w, 1e8)
    assert cf.digital_error(w, 3e8) > cf.digital_error(w, 1e8)
    with pytest.warns(cf.CoarseSamplingWarning, match=r"^fs: 1e\+08 Hz gives .*; use about 1e\+07 or fewer\)$"):
        w.digital(1e8)
    for fs in (1e20, 1e300):
        with pytest.raises(ValueError, match=r"^fs: 1e\+\d+ Hz: the digital Wk's response is not finite .* 1e\+07 or fewer$"):
            w.digital(fs)
    # where the error is saturated at 1 (Wd at 1e12 Hz: 0.99999998, and 0.99999898 at 2e12) the
    # rounding of the two decided "finer", and the warning advised 4.5e12 Hz
    with pytest.warns(cf.CoarseSamplingWarning, match=r"^fs: 1e\+12 Hz gives .*; use about 1e\+07 or fewer\)$"):
        cf.weighting("Wd").digital(1e12)
    with pytest.raises(ValueError, match=r"^dt: 1e-20 s, fs = 1/dt = 1e\+20 Hz: the digital Wk's response is not finite"):
        cf.ride_metrics(np.sin(np.arange(2000.0)), 1e-20, tau=1e-18)


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: cf.digital_at_step(cf.weighting("Wk"), 0.0), r"^dt: must be > 0, got 0\.0$"),
        (lambda: cf.digital_at_step(cf.weighting("Wk"), -1e-3), r"^dt: must be > 0, got -0\.001$"),
        (lambda: cf.digital_at_step(cf.weighting("Wk"), 1e-320), r"^dt: .* too small for a sampling rate"),
        (lambda: cf.MetricAccumulator(1e-320, weighting=None), r"^dt: .* too small to count the steps in .* tau = 1 s"),
        (lambda: cf.running_rms([1.0], 1e-320), r"^dt: .* too small to count the steps"),
        (lambda: cf.digital_error("Wk", 1000.0, n=0), r"^n: must be >= 2, got 0$"),
        (lambda: cf.digital_error("Wk", 1000.0, n=2.5), r"^n: expected an integer"),
        (lambda: cf.vector_sum(-0.5, 0.0, 0.0), r"^a_x: must be >= 0, got -0\.5$"),
        (lambda: cf.vector_sum(0.5, 0.0, 0.0, k=(1.4, -1.0, 1.0)), r"^k\[1\]: must be >= 0"),
        (lambda: cf.Weighting("X", 0.4, 100.0, None, None, None, 2.0, None, 3.0, 0.9), r"^q5: the stage of f5 = 2 needs it$"),
        (lambda: cf.Weighting("X", 0.0, 100.0, None, None, None, None, None, None, None), r"^f1: must be > 0, got 0\.0$"),
        (lambda: cf.Weighting("X", 100.0, 0.4, None, None, None, None, None, None, None), r"^f1: the band's lower limit 100 Hz"),
        (lambda: cf.Weighting("X", 0.4, math.nan, None, None, None, None, None, None, None), r"^f2: must be finite, got nan$"),
        (lambda: cf.Weighting("X", 0.4, 100.0, 12.5, None, None, None, None, None, None), r"^f3: given without f4"),
        (lambda: cf.Weighting("X", 0.4, 100.0, None, 12.5, -0.6, None, None, None, None), r"^q4: must be > 0"),
    ],
)
def test_bad_rates_counts_values_and_weightings_are_refused_by_name(call, message) -> None:
    """Each was a bare ZeroDivisionError, OverflowError, AssertionError, NumPy error, or a value
    taken (a negative a_x in the vector sum, a band with f1 > f2 giving |H(4 Hz)| = 1.6e-5)."""
    with pytest.raises((ValueError, TypeError), match=message):
        call()


def test_empty_input_filters_to_an_empty_history() -> None:
    """As MetricAccumulator.update([]) takes an empty chunk (SciPy's sosfilt raised a reshape error)."""
    dig = cf.weighting("Wk").digital(1000.0)
    assert dig.apply([]).shape == (0,)
    stream = dig.stream()
    assert stream.process(np.zeros(0)).shape == (0,)
    x = np.sin(np.arange(100.0))
    np.testing.assert_array_equal(stream.process(x), dig.apply(x))  # the state is still at rest


@pytest.mark.parametrize("amplitude", [1e-170, 1e-90, 1e80, 1e150])
def test_the_metrics_scale_with_the_amplitude_over_all_of_float64(amplitude) -> None:
    """The metrics are homogeneous of degree 1 in the samples. The sums of a^2 and a^4 are of a
    over a power of two (exact), so a sine of 1e-90 m/s^2 keeps its VDV (it was 0, and the VDV
    ratio 0) and one of 1e80 its VDV (it was inf, and the ratio flagged as exceeded); a chunked
    feed whose scale grows gives the same metrics."""
    t = np.arange(2000) * 1e-3
    s = np.sin(2 * np.pi * 3 * t)
    one = cf.ride_metrics(s, 1e-3, weighting=None)
    assert one.vdv == pytest.approx((3 / 8 * 2.0) ** 0.25, rel=1e-3)  # the closed form A (3 T / 8)^(1/4)
    for method in ("linear", "exponential"):
        ref = cf.ride_metrics(s, 1e-3, weighting=None, running_rms_method=method)
        got = cf.ride_metrics(amplitude * s, 1e-3, weighting=None, running_rms_method=method)
        for key in ("a_w", "vdv", "mtvv", "peak"):
            assert getattr(got, key) == pytest.approx(amplitude * getattr(ref, key), rel=1e-14), key
        for key in ("crest_factor", "mtvv_ratio", "vdv_ratio"):
            assert getattr(got, key) == pytest.approx(getattr(ref, key), rel=1e-14), key
        growing = s * np.geomspace(amplitude * 1e-30, amplitude, s.size)
        acc = cf.MetricAccumulator(1e-3, weighting=None, running_rms_method=method)
        for part in np.array_split(growing, 7):
            acc.update(part)
        whole = cf.ride_metrics(growing, 1e-3, weighting=None, running_rms_method=method)
        for key in ("a_w", "vdv", "mtvv"):
            assert getattr(acc.result(), key) == pytest.approx(getattr(whole, key), rel=1e-14), key
    tt, rr = cf.running_rms(amplitude * s, 1e-3, tau=0.5)
    tt1, rr1 = cf.running_rms(s, 1e-3, tau=0.5)
    np.testing.assert_array_equal(tt, tt1)
    np.testing.assert_allclose(rr, amplitude * rr1, rtol=1e-14)
    assert cf.vector_sum(amplitude, amplitude, 0.0) == pytest.approx(math.sqrt(2 * 1.96) * amplitude, rel=1e-15)


# ---------------------------------------------------------------------------------------------
# metrics
# ---------------------------------------------------------------------------------------------


def test_sine_metrics_closed_form() -> None:
    amp, f, fs, periods = 1.7, 2.0, 400.0, 120
    n = int(periods * fs / f)  # whole periods, 200 samples per period (a multiple of 4: hits the peak)
    t = np.arange(n) / fs
    a = amp * np.sin(2 * np.pi * f * t)
    m = cf.ride_metrics(a, 1 / fs, weighting=None)
    T = n / fs
    assert m.duration == pytest.approx(T, rel=1e-15)
    assert m.a_w == pytest.approx(amp / math.sqrt(2), rel=1e-13)
    assert m.vdv == pytest.approx(amp * (3 * T / 8) ** 0.25, rel=1e-13)
    assert m.crest_factor == pytest.approx(math.sqrt(2), rel=1e-13)
    assert m.mtvv == pytest.approx(m.a_w, rel=1e-12)  # 1 s window = 2 whole periods
    assert m.mtvv_ratio == pytest.approx(1.0, rel=1e-12)
    assert m.vdv_ratio == pytest.approx((3 / 8) ** 0.25 * math.sqrt(2), rel=1e-13)
    assert m.basic_method_sufficient and m.weighting is None
    assert m.comfort == cf.comfort_reactions(amp / math.sqrt(2)) == ("uncomfortable",)
    # exponential running r.m.s. (ISO 2631-1 Eq. 3): ripple of sin^2 at 2f through 1/(1 + i 4 pi f tau)
    e = cf.ride_metrics(a, 1 / fs, weighting=None, running_rms_method="exponential")
    ripple = 1 / math.hypot(1, 4 * math.pi * f)
    assert abs(e.mtvv / m.a_w - 1) <= 0.5 * ripple + 1e-3


def test_shock_flags_vdv_ratio() -> None:
    fs, T, amp, d, b = 1000.0, 60.0, 10.0, 0.05, 0.05
    n = int(T * fs)
    t = np.arange(n) / fs
    background = b * np.sin(2 * np.pi * 3.0 * t)
    i0 = int(20 * fs)
    n_p = int(d * fs)
    pulse = np.zeros(n)
    pulse[i0 : i0 + n_p + 1] = amp * np.sin(np.pi * np.arange(n_p + 1) / n_p)
    m = cf.ride_metrics(background + pulse, 1 / fs, weighting=None)
    # hand values: a_w^2 = b^2/2 + amp^2 d / (2 T), VDV^4 = 3 b^4 T / 8 + 3 amp^4 d / 8; cross
    # terms bounded by Cauchy-Schwarz with the background inside the pulse (|bg| <= b)
    aw2 = b**2 / 2 + amp**2 * d / (2 * T)
    cross2 = 2 * b * amp * math.sqrt(d * 0.5 * d) / T
    assert abs(m.a_w**2 - aw2) <= cross2 + 1e-6
    vdv4 = 3 * b**4 * T / 8 + 3 * amp**4 * d / 8
    assert abs(m.vdv**4 / vdv4 - 1) <= 4 * b / amp * 2 + 1e-3  # sum of the mixed terms relative to amp^4
    assert m.vdv_ratio > 1.75 and m.vdv_ratio_exceeded
    assert m.crest_factor_exceeded and m.mtvv_ratio_exceeded and not m.basic_method_sufficient


def test_running_rms_linear_is_window_mean() -> None:
    rng = np.random.default_rng(3)
    x = rng.standard_normal(3000)
    t, r = cf.running_rms(x, 0.01, tau=1.0)
    assert t[0] == pytest.approx(0.99) and r.size == 3000 - 100 + 1
    k = 1234
    assert r[k] == pytest.approx(math.sqrt(np.mean(x[k : k + 100] ** 2)), rel=1e-12)
    m = cf.ride_metrics(x, 0.01, weighting=None)
    assert m.mtvv == pytest.approx(float(np.max(r)), rel=1e-12)


@pytest.mark.parametrize("method", ["linear", "exponential"])
def test_accumulator_chunks_equal_one_shot(method: str) -> None:
    rng = np.random.default_rng(7)
    x = rng.standard_normal(200_000)
    one = cf.ride_metrics(x, 1e-3, weighting="Wk", running_rms_method=method)
    acc = cf.MetricAccumulator(1e-3, weighting="Wk", running_rms_method=method)
    cuts = np.sort(rng.choice(np.arange(1, x.size), 57, replace=False))
    cuts = np.concatenate((cuts, [cuts[0]]))  # an empty chunk too
    for c in np.split(x, np.sort(cuts)):
        acc.update(c, 1e-3)
    got = acc.result()
    for name in ("a_w", "vdv", "mtvv", "peak", "crest_factor", "mtvv_ratio", "vdv_ratio", "duration"):
        assert getattr(got, name) == pytest.approx(getattr(one, name), rel=1e-12), name
    assert got.n_samples == one.n_samples and got.comfort == one.comfort


def test_metric_bad_input() -> None:
    with pytest.raises(ValueError, match="^dt: must be > 0"):
        cf.MetricAccumulator(0.0)
    acc = cf.MetricAccumulator(1e-3)
    with pytest.raises(ValueError, match="^chunk: entry 2 is not finite"):
        acc.update([0.0, 1.0, math.nan])
    with pytest.raises(ValueError, match="^dt: chunks must share the time step"):
        acc.update([0.0], 2e-3)
    acc.update(np.zeros(500))
    with pytest.raises(ValueError, match="^tau: the horizon 0.5 s is shorter than the running r.m.s. integration time 1 s"):
        acc.result()
    with pytest.raises(ValueError, match="^tau: the horizon"):
        cf.running_rms(np.ones(10), 0.01)
    with pytest.raises(ValueError, match="^running_rms_method:"):
        cf.MetricAccumulator(1e-3, running_rms_method="peak")
    with pytest.raises(ValueError, match="^weighting: unknown weighting 'W'; known: Wk"):
        cf.MetricAccumulator(1e-3, weighting="W")


def test_psd_estimate_matches_time_domain_white_noise() -> None:
    # white noise of variance s2 at fs: one-sided PSD 2 s2 / fs on [0, fs/2]. The time-domain
    # a_w^2 has relative standard deviation 1/sqrt(B_e T), B_e = (int G)^2 / int G^2 of the
    # weighted PSD; the digital filter adds < 0.82 % in magnitude at fs = 2 kHz (1.7 % in power).
    fs, T = 2000.0, 200.0
    rng = np.random.default_rng(11)
    x = rng.standard_normal(int(fs * T))
    m = cf.ride_metrics(x, 1 / fs, weighting="Wk")
    f = np.linspace(0.0, fs / 2, 200_001)
    g = np.full_like(f, 2.0 / fs)
    gw = cf.weight_psd(f, g, "Wk")
    be = np.trapezoid(gw, f) ** 2 / np.trapezoid(gw**2, f)
    aw_psd = cf.rms_from_psd(f, g, "Wk")
    assert aw_psd == pytest.approx(math.sqrt(np.trapezoid(gw, f)))
    rel_sd = 1 / math.sqrt(be * T)
    assert abs(m.a_w**2 / aw_psd**2 - 1) <= 4 * rel_sd + 2 * cf.digital_error("Wk", fs) + 1e-3


# ---------------------------------------------------------------------------------------------
# comfort, vector sum, exposure
# ---------------------------------------------------------------------------------------------


def test_comfort_bands_overlap() -> None:
    assert cf.comfort_reactions(0.2) == ("not uncomfortable",)
    assert cf.comfort_reactions(0.55) == ("a little uncomfortable", "fairly uncomfortable")
    assert cf.comfort_reactions(0.9) == ("fairly uncomfortable", "uncomfortable")
    assert cf.comfort_reactions(2.2) == ("very uncomfortable", "extremely uncomfortable")
    assert cf.comfort_reactions(5.0) == ("extremely uncomfortable",)
    with pytest.raises(ValueError, match="^a_w: must be >= 0"):
        cf.comfort_reactions(-1.0)


def test_vector_sum() -> None:
    assert cf.vector_sum(0.3, 0.4, 0.5) == pytest.approx(math.sqrt(0.42**2 + 0.56**2 + 0.25))
    assert cf.vector_sum(0.3, 0.4, 0.5, k=(1, 1, 1)) == pytest.approx(math.sqrt(0.5))


def test_daily_exposure_directive_values() -> None:
    e = cf.daily_exposure(1.0, 2 * 3600.0, vdv=8.0, measurement_time=1800.0)
    assert e.a8 == pytest.approx(0.5)
    assert e.time_to_a8_action == pytest.approx(2 * 3600.0)
    assert e.time_to_a8_limit == pytest.approx(8 * 3600 * 1.15**2)
    assert e.vdv_day == pytest.approx(8.0 * 4**0.25)
    assert e.time_to_vdv_action == pytest.approx(1800 * (9.1 / 8) ** 4)
    assert e.time_to_vdv_limit == pytest.approx(1800 * (21 / 8) ** 4)
    assert e.verdict_a8 == "above action value"  # equal to the action value
    assert e.verdict_vdv == "above action value"  # 11.3 m/s^1.75
    assert e.verdict == "above action value"
    low = cf.daily_exposure(0.2, 4 * 3600.0, vdv=2.0, measurement_time=600.0)
    assert low.verdict == "below action value"
    hi = cf.daily_exposure(0.2, 4 * 3600.0, vdv=15.0, measurement_time=600.0, limits=cf.ExposureLimits(vdv_limit=17.0))
    assert hi.verdict_vdv == "above limit value" and hi.verdict_a8 == "below action value" and hi.verdict == hi.verdict_vdv


def test_daily_exposure_from_metrics() -> None:
    fs = 200.0
    t = np.arange(int(60 * fs)) / fs
    m = cf.ride_metrics(np.sin(2 * np.pi * 2 * t), 1 / fs, weighting=None)
    e = cf.daily_exposure(m, 8 * 3600.0)
    assert e.a8 == pytest.approx(m.a_w)
    assert e.vdv_day == pytest.approx(m.vdv * (8 * 3600 / 60) ** 0.25)


def test_daily_exposure_takes_the_directive_axis_factors() -> None:
    # Directive 2002/44/EC, Annex B: A(8) and the daily VDV of the horizontal axes (Wd) take
    # 1.4 a_w, the vertical (Wk) a_w. A 2 Hz sine of unit amplitude over 10 s, Wd: A(8) over 8 h
    # is 1.4 a_w, and the time to the action value 8 h (0.5 / (1.4 a_w))^2.
    fs = 1000.0
    t = np.arange(int(10 * fs)) / fs
    x = np.sin(2 * np.pi * 2.0 * t)
    wd, wk = (cf.ride_metrics(x, 1 / fs, weighting=w) for w in ("Wd", "Wk"))
    e_d, e_k = cf.daily_exposure(wd, 8 * 3600.0), cf.daily_exposure(wk, 8 * 3600.0)
    assert (e_d.axis_factor, e_k.axis_factor) == (1.4, 1.0)
    assert e_d.a8 == pytest.approx(1.4 * wd.a_w, rel=1e-15) and e_k.a8 == pytest.approx(wk.a_w, rel=1e-15)
    assert e_d.vdv_day == pytest.approx(1.4 * wd.vdv * (8 * 3600 / 10) ** 0.25, rel=1e-15)
    assert e_d.time_to_a8_action == pytest.approx(8 * 3600 * (0.5 / (1.4 * wd.a_w)) ** 2, rel=1e-14)
    # a bare a_w takes the factor of the weighting named, else none (taken as already scaled)
    assert cf.daily_exposure(0.5, 8 * 3600.0, weighting="Wd").a8 == pytest.approx(0.7, rel=1e-15)
    assert cf.daily_exposure(0.5, 8 * 3600.0).a8 == 0.5
    assert cf.daily_exposure(0.5, 8 * 3600.0, weighting=cf.weighting("Wd")).a8 == pytest.approx(0.7, rel=1e-15)
    # a weighting of the caller's own (not an ISO name) is taken as already scaled, k = 1
    import dataclasses

    custom = dataclasses.replace(cf.weighting("Wk"), name="Wk-custom")
    own = cf.daily_exposure(cf.ride_metrics(x, 1 / fs, weighting=custom), 8 * 3600.0)
    assert own.axis_factor == 1.0 and own.weighting == "Wk-custom"
    assert cf.daily_exposure(0.5, 8 * 3600.0, weighting=custom).axis_factor == 1.0
    # a name that is none of the standard's is refused: a mistyped "wd" took k = 1 and turned
    # A(8) = 0.56 m/s^2 ("above action value") into 0.40 ("below")
    with pytest.raises(ValueError, match=r"^weighting: unknown weighting 'wd'; the Directive's daily exposure takes 'Wk'"):
        cf.daily_exposure(0.4, 8 * 3600.0, weighting="wd")
    # no Directive exposure of a rotation, a seat back or motion sickness
    for w in ("We", "Wc", "Wf", "Wj", "Wb"):
        with pytest.raises(
            ValueError, match=rf"^weighting: the daily exposure of Directive 2002/44/EC is defined for Wk .* got '{w}'"
        ):
            cf.daily_exposure(cf.ride_metrics(x, 1 / fs, weighting=w), 8 * 3600.0)
    with pytest.raises(ValueError, match=r"^weighting: 'Wk' given for metrics weighted with 'Wd'$"):
        cf.daily_exposure(wd, 8 * 3600.0, weighting="Wk")
    with pytest.raises(ValueError, match=r"^measurement_time: must be > 0 s, got -5\.0$"):
        cf.daily_exposure(1.0, 3600.0, measurement_time=-5.0)


def test_exposure_bad_input() -> None:
    with pytest.raises(ValueError, match="^exposure_time: must be > 0 s, got 0.0"):
        cf.daily_exposure(1.0, 0.0)
    with pytest.raises(ValueError, match="^exposure_time: must be > 0 s"):
        cf.daily_exposure(1.0, -5.0)
    with pytest.raises(ValueError, match="^exposure_time: must be finite"):
        cf.daily_exposure(1.0, math.nan)
    with pytest.raises(ValueError, match="^a_w: must be finite"):
        cf.daily_exposure(math.nan, 3600.0)
    with pytest.raises(ValueError, match="^measurement_time: required with vdv"):
        cf.daily_exposure(1.0, 3600.0, vdv=3.0)
    with pytest.raises(ValueError, match="^a8_action, a8_limit: the action value 0.5 is above the limit value 0.4$"):
        cf.ExposureLimits(a8_limit=0.4)


def test_exposure_figures_past_float64() -> None:
    # the times to the action and limit values of a tiny exposure are beyond float64: inf, not an
    # OverflowError of (value / level)^4
    tiny = cf.daily_exposure(1e-80, 3600.0)
    assert tiny.time_to_vdv_action == math.inf and tiny.time_to_vdv_limit == math.inf
    assert tiny.time_to_a8_action == pytest.approx(8 * 3600.0 * (0.5 / 1e-80) ** 2, rel=1e-14)
    assert tiny.verdict == "below action value"
    assert cf.daily_exposure(0.5, 3600.0, vdv=1e-80, measurement_time=10.0).time_to_vdv_action == math.inf
    # two operations of 1e200 m/s^2 combine to sqrt(2) and 2^(1/4) times one, scaled, not inf
    one = cf.daily_exposure(1e200, 3600.0)
    two = cf.combined_exposure([one, one])
    assert two.a8 == pytest.approx(math.sqrt(2.0) * one.a8, rel=1e-15)
    assert two.vdv_day == pytest.approx(2.0**0.25 * one.vdv_day, rel=1e-15)
    assert two.time_to_a8_action == 0.0 and two.verdict == "above limit value"
    # and towards underflow: at 1e-160 m/s^2 the VDV's fourth powers are 0 (it combined to 0)
    low = cf.daily_exposure(1e-160, 3600.0)
    both_low = cf.combined_exposure([low, low])
    assert both_low.a8 == pytest.approx(math.sqrt(2.0) * low.a8, rel=1e-15)
    assert both_low.vdv_day == pytest.approx(2.0**0.25 * low.vdv_day, rel=1e-15)
    # and ordinary ones as before
    e = cf.daily_exposure(0.7, 3600.0)
    both = cf.combined_exposure([e, e])
    assert both.a8 == pytest.approx(math.sqrt(2.0) * e.a8, rel=1e-15)
    assert both.time_to_vdv_action == pytest.approx(both.exposure_time * (9.1 / both.vdv_day) ** 4, rel=1e-15)


def test_exposure_of_at_most_one_day() -> None:
    # a daily exposure is at most 24 h: A(8) = a_w sqrt(T / 8 h) is largest, sqrt(3) a_w, there
    e = cf.daily_exposure(0.3, 86400.0)
    assert e.a8 == pytest.approx(0.3 * math.sqrt(3.0), rel=1e-15)
    msg = "^exposure_time: a daily exposure is at most 24 h = 86400 s, got 90000 s$"
    with pytest.raises(ValueError, match=msg):
        cf.daily_exposure(0.3, 90000.0)
    with pytest.raises(ValueError, match="^exposure_time: a daily exposure is at most 24 h"):
        cf.daily_exposure(0.3, 1e9)
    m = cf.ride_metrics(np.ones(400), 0.01, weighting=None)
    with pytest.raises(ValueError, match="^exposure_time: a daily exposure is at most 24 h"):
        cf.daily_exposure(m, 86400.5)


def test_ride_inputs_are_checked_and_named() -> None:
    # Each refused with the argument the caller passed (before: ZeroDivisionError, math domain
    # errors, a silent 0.0, or the names of internal arguments).
    from tractor_fem import seat as st

    with pytest.raises(ValueError, match=r"^psd: values must be >= 0$"):
        cf.rms_from_psd([1.0, 2.0, 3.0], [1.0, -1.0, 1.0])
    with pytest.raises(ValueError, match=r"^f: frequencies must be >= 0$"):
        cf.rms_from_psd([-1.0, 2.0, 3.0], [1.0, 1.0, 1.0])
    with pytest.raises(ValueError, match=r"^a: no samples$"):
        cf.ride_metrics([], 1e-3)
    with pytest.raises(ValueError, match=r"^a: entry 1 is not finite"):
        cf.ride_metrics([0.0, math.nan] * 1000, 1e-3)
    with pytest.raises(ValueError, match=r"^dt: 0\.00666667 s, fs = 1/dt = 150 Hz is at or below twice"):
        cf.ride_metrics(np.zeros(3000), 1 / 150)
    # the warning of a coarse rate names dt too, at the caller's line (it said "fs: 500 Hz", at
    # a line of comfort.py)
    with pytest.warns(cf.CoarseSamplingWarning, match=r"^dt: 0\.002 s, fs = 1/dt = 500 Hz gives 5 samples") as rec:
        cf.ride_metrics(np.zeros(3000), 1 / 500)
    assert [Path(w.filename).resolve() for w in rec] == [Path(__file__).resolve()]
    with pytest.raises(ValueError, match=r"^method: expected 'linear' or 'exponential', got 'foo'$"):
        cf.running_rms(np.zeros(10), 1e-3, method="foo")
    with pytest.raises(ValueError, match=r"^a_seat: no samples$"):
        st.seat_from_histories([], [], 1e-3)
    with pytest.raises(ValueError, match=r"^seat_psd: PSD values must be >= 0$"):
        st.seat_from_spectra([1.0, 2.0, 3.0], [1.0, 1.0, 1.0], seat_psd=[1.0, -1.0, 1.0])
    with pytest.raises(ValueError, match=r"^f: frequencies must be >= 0 Hz$"):
        st.seat_transmissibility([-1.0, 1.0], st.SeatParameters.typical())
    with pytest.raises(TypeError, match=r"^seat: expected SeatParameters, got NoneType$"):
        st.seat_transmissibility([1.0], None)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"^f: expected frequencies in Hz, got str$"):
        st.seat_transmissibility("3", st.SeatParameters.typical())
    with pytest.raises(ValueError, match=r"^f: entry 3 \(flat\) is not finite$"):
        st.seat_transmissibility([[1.0, 2.0], [3.0, math.nan]], st.SeatParameters.typical())
    assert st.seat_transmissibility(np.ones((2, 3)), st.SeatParameters.typical()).shape == (2, 3)  # any shape, kept


def test_an_offset_larger_than_the_motion_warns() -> None:
    # Wk(0) = 0, yet the filter starts from rest: a 9.81 m/s^2 offset (gravity left in a record)
    # rings the high-pass and raised a_w by 28 % here. Warned; a record about zero is not.
    import warnings

    dt = 1e-3
    t = np.arange(60000) * dt
    x = 0.5 * np.sin(2 * np.pi * 4 * t)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        clean = cf.ride_metrics(x, dt)
        cf.ride_metrics(np.sin(np.pi * t / t[-1]), dt)  # one half-sine shock filling the record: mean 2.1 std
    with pytest.warns(cf.TractorFemWarning, match=r"^a: the samples' mean 9\.81 m/s\^2 is over 3 times their fluctuation"):
        offset = cf.ride_metrics(x + 9.81, dt)
    assert offset.a_w > 1.2 * clean.a_w


def test_a_day_of_several_operations_combines_as_the_directive_says() -> None:
    # Annex A.1 / B.1: A(8) = sqrt(sum a_wj^2 T_j / 8 h), VDV = (sum VDV_j^4)^(1/4). Ploughing
    # 5 h at 0.6 m/s^2 and transport 2 h at 0.9 m/s^2 (Wk): A(8) = sqrt((0.36*5 + 0.81*2) / 8).
    plough = cf.daily_exposure(0.6, 5 * 3600.0, vdv=7.0, measurement_time=600.0, weighting="Wk")
    transport = cf.daily_exposure(0.9, 2 * 3600.0, vdv=9.0, measurement_time=600.0, weighting="Wk")
    day = cf.combined_exposure([plough, transport])
    a8 = math.sqrt((0.36 * 5 + 0.81 * 2) / 8)
    vdv = ((7.0 * 30**0.25) ** 4 + (9.0 * 12**0.25) ** 4) ** 0.25
    # both sides a few roundings (sums, sqrt, **0.25) of the same numbers: 1e-14
    assert day.a8 == pytest.approx(a8, rel=1e-14) and day.vdv_day == pytest.approx(vdv, rel=1e-14)
    assert day.exposure_time == 7 * 3600.0 and day.weighting == "Wk" and day.axis_factor == 1.0
    assert day.time_to_a8_action == pytest.approx(7 * 3600.0 * (0.5 / a8) ** 2, rel=1e-14)
    assert day.verdict_a8 == "above action value" and day.verdict_vdv == "above action value"
    # one operation alone is its own exposure
    alone = cf.combined_exposure([plough])
    assert (alone.a8, alone.vdv_day, alone.time_to_a8_action) == pytest.approx(
        (plough.a8, plough.vdv_day, plough.time_to_a8_action)
    )
    # axes are not summed (the Directive takes the highest); a day is at most 24 h
    with pytest.raises(ValueError, match=r"^parts: operations of different weightings \(Wd, Wk\)"):
        cf.combined_exposure([plough, cf.daily_exposure(0.3, 3600.0, weighting="Wd")])
    with pytest.raises(ValueError, match=r"^parts: the operations add up to 90000 s, more than a day \(24 h = 86400 s\)$"):
        cf.combined_exposure([plough] * 5)
    with pytest.raises(ValueError, match=r"^parts: no operations$"):
        cf.combined_exposure([])
    with pytest.raises(TypeError, match=r"^parts\[1\]: expected a DailyExposure, got float$"):
        cf.combined_exposure([plough, 0.5])
