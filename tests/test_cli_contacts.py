"""Two contacts (``wheelbase``, ``contacts``) and the element degree (``scenario.order``) in
``tractor-fem run``: the columns written equal a direct :func:`tractor_fem.forced_response`
call with an influence matrix worked out by hand, the rear input is the front one delayed by
wheelbase / speed, and bad values are one keyed line with exit status 2 and nothing written."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
import tractor_fem as tf
from tractor_fem.cli import main
from tractor_fem.road import CoarseProfileWarning, Road

# These tests run the modal decouplings on models with non-proportional damping (the paper's
# among them) to check other things; that such runs warn is checked in test_response.py.
pytestmark = pytest.mark.filterwarnings("ignore::tractor_fem.errors.DecouplingWarning")

# A front axle (coordinate 0) and a rear axle (coordinate 1) on their tyres kf, kr, coupled by
# k12; damping 1/100 of the stiffness (one influence matrix splits springs and dampers).
KF, KR, K12 = 8e4, 9e4, 3e4
STIFFNESS = np.array([[KF + K12, -K12], [-K12, KR + K12]])
DAMPING = STIFFNESS / 100.0
MODEL = tf.SuspensionModel(np.diag([300.0, 400.0]), DAMPING, STIFFNESS)
T_SPAN = (0.0, 4.0)
N = 800  # time step 0.005 s
REST = ([0.0, 0.0], [0.0, 0.0])
SPEED, WHEELBASE = 2.0, 2.4  # the rear follows 1.2 s = 240 time steps later

TWO_AXLES = (
    "[model]\nmass = [[300.0, 0.0], [0.0, 400.0]]\n"
    f"stiffness = [[{KF + K12}, {-K12}], [{-K12}, {KR + K12}]]\n"
    f"damping = [[{(KF + K12) / 100}, {-K12 / 100}], [{-K12 / 100}, {(KR + K12) / 100}]]\n"
)
PAPER = '[model]\npreset = "paper"\n'
SCENARIO = "[scenario]\nt_span = [0.0, 4.0]\nn_elements = 800\ninitial = { displacement = [0.0, 0.0], velocity = [0.0, 0.0] }\n"
# the paper's Rayleigh decoupling gives this model modal rates too fast for 800 elements
COUPLED = 'decoupling = "coupled"\n'
BUMP = "bump = { height = 0.05, length = 0.6, at = 1.0 }\n"


def _influence(front: int) -> np.ndarray:
    """R of the two axles by hand: column k is the static displacement of both axles when the
    ground under contact k alone rises by 1 m (2x2 inverse of K, times that tyre's stiffness)."""
    det = (KF + K12) * (KR + K12) - K12**2
    under_0 = KF * np.array([KR + K12, K12]) / det  # ground under coordinate 0 raised
    under_1 = KR * np.array([K12, KF + K12]) / det
    return np.column_stack([under_0, under_1] if front == 0 else [under_1, under_0])


def _write(tmp_path: Path, excitation: str | None, *, model: str = TWO_AXLES, scenario: str = "", plots: bool = False) -> Path:
    cfg = tmp_path / "run.toml"
    ex = "" if excitation is None else "[excitation]\n" + excitation
    cfg.write_text(model + SCENARIO + scenario + ex + f"[output]\nstem = 'r'\nplots = {str(plots).lower()}\n")
    return cfg


def _run(cfg: Path, out: Path, capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = main(["run", str(cfg), "--out", str(out)])
    return code, capsys.readouterr().err


def _run_showing_warnings(cfg: Path, out: Path, capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    """As ``_run``, with the coarse-profile warning shown on stderr as the command line shows it
    (the test suite otherwise turns warnings into errors)."""
    with warnings.catch_warnings():
        warnings.simplefilter("default", CoarseProfileWarning)
        return _run(cfg, out, capsys)


def _columns(path: Path) -> dict[str, np.ndarray]:
    header = path.read_text().splitlines()[0].split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    return {name: data[:, j] for j, name in enumerate(header)}


def _expected(resp: tf.Response) -> dict[str, np.ndarray]:
    out = {"t": resp.t}
    for name, arr in (
        ("x", resp.x),
        ("v", resp.v),
        ("a", resp.a),
        ("eta", resp.eta),
        ("z", resp.ground),
        ("suspension", resp.suspension_deflection),
        ("tyre", resp.tyre_deflection),
    ):
        if arr is not None:
            for j in range(arr.shape[1]):
                out[f"{name}{j + 1}"] = arr[:, j]
    return out


@pytest.mark.parametrize("front", [0, 1])
def test_two_contact_bump_is_the_front_input_delayed_and_a_direct_forced_response(tmp_path, capsys, front):
    rear = 1 - front
    excitation = BUMP + f"speed = {SPEED}\nwheelbase = {WHEELBASE}\ncontacts = [{front}, {rear}]\n"
    cfg = _write(tmp_path, excitation, scenario=COUPLED, plots=front == 1)
    code, err = _run(cfg, tmp_path, capsys)
    assert code == 0, err
    got = _columns(tmp_path / "r.csv")
    t = got["t"]
    # the rear input is the front one wheelbase / speed later (a whole number of time steps, so
    # the interpolation is exact up to the rounding of the node times), and it holds the bump
    delay = WHEELBASE / SPEED
    np.testing.assert_allclose(got["z2"], np.interp(t - delay, t, got["z1"], left=0.0), rtol=0, atol=1e-12)
    assert got["z2"].max() == pytest.approx(0.05, abs=1e-6) and t[np.argmax(got["z2"])] == pytest.approx(
        (1.0 + 0.3 + WHEELBASE) / SPEED, abs=0.005
    )
    # the tyre deflection of each contact: its coordinate minus its own ground input
    np.testing.assert_array_equal(got["tyre1"], got[f"x{front + 1}"] - got["z1"])
    np.testing.assert_array_equal(got["tyre2"], got[f"x{rear + 1}"] - got["z2"])
    # a direct call with the influence matrix and the front/rear roads built by hand
    road = Road.bump(1.0, 0.6, 0.05, speed=SPEED)
    resp = tf.forced_response(
        MODEL,
        T_SPAN,
        N,
        initial=REST,
        ground=(_influence(front), [road, road.at_offset(WHEELBASE)]),
        decoupling="coupled",
    )
    want = _expected(resp)
    assert list(got) == list(want)
    for name, col in want.items():
        np.testing.assert_allclose(got[name], col, rtol=0, atol=1e-12 * max(1e-300, float(np.max(np.abs(col)))), err_msg=name)
    assert resp.contacts == ((front, 0), (rear, 1))
    if front == 1:  # the figure shows both inputs and both tyre deflections
        png = tmp_path / "r_forced.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_contact_influence_splits_the_single_contact_one(tmp_path):
    # R 1 = 1: both contacts raised together is the one-contact ground input R = 1
    cfg = _write(tmp_path, BUMP + f"speed = {SPEED}\nwheelbase = {WHEELBASE}\ncontacts = [0, 1]\n")
    ex = tf.config.load_scenario(cfg).excitation
    assert ex is not None and ex.influence is not None and ex.contacts == (0, 1) and ex.wheelbase == WHEELBASE
    np.testing.assert_allclose(ex.influence, _influence(0), rtol=1e-14)
    np.testing.assert_allclose(ex.influence.sum(axis=1), 1.0, rtol=0, atol=4e-16)


def test_two_contacts_with_damping_not_proportional_to_stiffness_run_with_their_own_dampers(tmp_path, capsys):
    """The coupling damper doubled: no one influence matrix splits springs and dampers, so the
    run drives each contact through its own tyre spring and damper (``G_k z + G_b z'``), equal
    to a direct call with those matrices built by hand; the old form ``(R, inputs)`` is not."""
    model_text = TWO_AXLES.replace("-300.0", "-600.0")
    cfg = _write(
        tmp_path, BUMP + f"speed = {SPEED}\nwheelbase = {WHEELBASE}\ncontacts = [0, 1]\n", model=model_text, scenario=COUPLED
    )
    code, err = _run(cfg, tmp_path, capsys)
    assert code == 0, err
    got = _columns(tmp_path / "r.csv")
    damping = DAMPING.copy()
    damping[0, 1] = damping[1, 0] = -600.0
    model = tf.SuspensionModel(MODEL.mass, damping, STIFFNESS)
    road = Road.bump(1.0, 0.6, 0.05, speed=SPEED)
    inputs = [road, road.at_offset(WHEELBASE)]
    tyre_b = np.diag(damping @ np.ones(2))  # (B 1)[c] under contact c
    kwargs = {"initial": REST, "decoupling": "coupled"}
    resp = tf.forced_response(model, T_SPAN, N, ground=(np.diag([KF, KR]), tyre_b, inputs), **kwargs)
    want = _expected(resp)
    assert list(got) == list(want)
    for name, col in want.items():
        np.testing.assert_allclose(got[name], col, rtol=0, atol=1e-12 * max(1e-300, float(np.max(np.abs(col)))), err_msg=name)
    np.testing.assert_allclose(resp.influence, _influence(0), rtol=1e-14)
    by_r = tf.forced_response(model, T_SPAN, N, ground=(_influence(0), inputs), **kwargs)
    assert np.max(np.abs(by_r.x - resp.x)) > 1e-3 * np.max(np.abs(resp.x))


def test_two_contact_profile_starts_under_the_rear_contact(tmp_path, capsys):
    s = np.linspace(0.0, 20.0, 401)
    h = 0.02 * np.sin(2 * np.pi * s / 3.0)
    np.savetxt(tmp_path / "track.csv", np.column_stack([s, h]), delimiter=",")
    cfg = _write(
        tmp_path, f'profile = "track.csv"\nspeed = {SPEED}\nwheelbase = {WHEELBASE}\ncontacts = [0, 1]\n', scenario=COUPLED
    )
    # samples 0.05 m apart, 0.01 m of road per element: the run warns (shown, not raised) and goes on
    code, err = _run_showing_warnings(cfg, tmp_path, capsys)
    assert code == 0, err
    assert "warning: CoarseProfileWarning: road: profile sample spacing 0.05 m is coarser than the mesh" in err
    got = _columns(tmp_path / "r.csv")
    # rear contact from the profile's start, the front one wheelbase ahead: linear between samples
    np.testing.assert_allclose(got["z2"], np.interp(SPEED * got["t"], s, h), rtol=0, atol=1e-15)
    np.testing.assert_allclose(got["z1"], np.interp(WHEELBASE + SPEED * got["t"], s, h), rtol=0, atol=1e-15)


def test_order_2_is_a_direct_forced_response_of_order_2_and_not_order_1(tmp_path, capsys):
    cfg = _write(tmp_path, BUMP + "speed = 2.0\n", model=PAPER, scenario="order = 2\n")
    code, err = _run(cfg, tmp_path, capsys)
    assert code == 0, err
    got = _columns(tmp_path / "r.csv")
    road = Road.bump(1.0, 0.6, 0.05, speed=2.0)
    paper = tf.SuspensionModel.paper()
    for name, col in _expected(tf.forced_response(paper, T_SPAN, N, initial=REST, ground=road, order=2)).items():
        np.testing.assert_array_equal(got[name], col, err_msg=name)
    linear = tf.forced_response(paper, T_SPAN, N, initial=REST, ground=road, order=1)
    # the degree changes the answer by more than rounding (the order-1 error at this mesh)
    assert np.max(np.abs(got["x1"] - linear.x[:, 0])) > 1e-9 * np.max(np.abs(linear.x[:, 0]))


def test_order_3_free_run_is_free_response_of_order_3(tmp_path, capsys):
    cfg = _write(tmp_path, None, model=PAPER, scenario="order = 3\n")
    cfg.write_text(cfg.read_text().replace("displacement = [0.0, 0.0]", "displacement = [0.01, 0.0]"))
    code, err = _run(cfg, tmp_path, capsys)
    assert code == 0, err
    got = _columns(tmp_path / "r.csv")
    resp = tf.free_response(tf.SuspensionModel.paper(), T_SPAN, N, initial=([0.01, 0.0], [0.0, 0.0]), order=3)
    for name, col in _expected(resp).items():
        np.testing.assert_array_equal(got[name], col, err_msg=name)


TWO = f"speed = {SPEED}\nwheelbase = {WHEELBASE}\n"
BAD = {
    "wheelbase alone": (TWO_AXLES, "", BUMP + TWO, "excitation.wheelbase", "needs contacts too"),
    "contacts alone": (TWO_AXLES, "", BUMP + "speed = 2.0\ncontacts = [0, 1]\n", "excitation.contacts", "needs wheelbase too"),
    "wheelbase with load": (
        TWO_AXLES,
        "",
        'load = "forces.csv"\nwheelbase = 2.4\n',
        "excitation.wheelbase",
        "not used with load",
    ),
    "wheelbase zero": (TWO_AXLES, "", BUMP + "speed = 2.0\nwheelbase = 0.0\ncontacts = [0, 1]\n", "excitation.wheelbase", "> 0"),
    "out of range": (TWO_AXLES, "", BUMP + TWO + "contacts = [0, 2]\n", "excitation.contacts[1]", "out of range"),
    "negative": (TWO_AXLES, "", BUMP + TWO + "contacts = [-1, 0]\n", "excitation.contacts[0]", "must be >= 0"),
    "not integer": (TWO_AXLES, "", BUMP + TWO + "contacts = [0, 1.0]\n", "excitation.contacts[1]", "expected an integer"),
    "duplicate": (TWO_AXLES, "", BUMP + TWO + "contacts = [1, 1]\n", "excitation.contacts", "the same coordinate 1"),
    "three": (TWO_AXLES, "", BUMP + TWO + "contacts = [0, 1, 0]\n", "excitation.contacts", "expected two coordinates"),
    "no ground spring": (
        PAPER,
        "",
        BUMP + TWO + "contacts = [0, 1]\n",
        "excitation.contacts[1]",
        "coordinate 1 has no ground spring",
    ),
    # 0..10 m at 2 m/s for 4 s: 8 m for one contact, but the front one drives from 2.4 to 10.4 m
    "profile short": (
        TWO_AXLES,
        "",
        'profile = "track.csv"\n' + TWO + "contacts = [0, 1]\n",
        "excitation.profile",
        "the front contact (coordinate 0): the road profile reaches s = 10 m",
    ),
    # 100 m driven by the rear contact at 25 m/s, 102.4 m by the front one
    "road short": (
        TWO_AXLES,
        "",
        'road = "D"\nlength = 101.0\nspeed = 25.0\nwheelbase = 2.4\ncontacts = [0, 1]\n',
        "excitation.length",
        "front contact (coordinate 0): the road profile reaches s = 101 m",
    ),
    "order 4": (PAPER, "order = 4\n", BUMP + "speed = 2.0\n", "scenario.order", "1, 2 or 3, got 4"),
    "order 0": (PAPER, "order = 0\n", BUMP + "speed = 2.0\n", "scenario.order", "must be >= 1"),
    "order float": (PAPER, "order = 2.0\n", BUMP + "speed = 2.0\n", "scenario.order", "expected an integer"),
    "order text": (PAPER, 'order = "2"\n', BUMP + "speed = 2.0\n", "scenario.order", "expected an integer"),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_contacts_and_order_exit_2_one_keyed_line_nothing_written(tmp_path, capsys, name):
    model, scenario, excitation, key, words = BAD[name]
    np.savetxt(tmp_path / "track.csv", np.column_stack([np.linspace(0.0, 10.0, 11), np.zeros(11)]), delimiter=",")
    np.savetxt(tmp_path / "forces.csv", [[0.0, 1.0, 1.0], [4.0, 1.0, 1.0]], delimiter=",")
    cfg = _write(tmp_path, excitation, model=model, scenario=scenario)
    code, err = _run(cfg, tmp_path / "out", capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"error: {cfg}: {key}: "), lines[0]
    assert words in lines[0], lines[0]
    assert not (tmp_path / "out").exists()


def test_the_profile_without_wheelbase_fits(tmp_path, capsys):
    # the "profile short" case above fails only through the front contact's extra wheelbase
    np.savetxt(tmp_path / "track.csv", np.column_stack([np.linspace(0.0, 10.0, 11), np.zeros(11)]), delimiter=",")
    cfg = _write(tmp_path, 'profile = "track.csv"\nspeed = 2.0\n', scenario=COUPLED)
    code, err = _run_showing_warnings(cfg, tmp_path / "out", capsys)
    assert code == 0, err
    assert "CoarseProfileWarning: road: profile sample spacing 1 m" in err  # 1 m samples, 1 cm per element


def test_order_is_not_a_sweep_key(tmp_path):
    cfg = tmp_path / "sweep.toml"
    cfg.write_text(PAPER + SCENARIO + "order = 2\n[sweep]\nk1 = [7000.0, 7500.0]\n")
    with pytest.raises(tf.errors.ConfigError, match=r"scenario\.order: not used by sweeps"):
        tf.config.load_sweep(cfg)


def test_two_contact_road_default_length_reaches_the_front_contact(tmp_path, capsys):
    # 30 m/s for 4 s: the rear contact drives 0 to 120 m, the front one 2.4 to 122.4 m
    cfg = _write(tmp_path, f'road = "D"\nspeed = 30.0\nwheelbase = {WHEELBASE}\ncontacts = [0, 1]\n', scenario=COUPLED)
    code, err = _run(cfg, tmp_path, capsys)
    assert code == 0, err
    got = _columns(tmp_path / "r.csv")
    road = Road.iso8608("D", speed=30.0, length=120.0 + WHEELBASE, seed=0, start=WHEELBASE)
    np.testing.assert_array_equal(got["z1"], road.displacement(got["t"]))
    np.testing.assert_array_equal(got["z2"], road.at_offset(WHEELBASE).displacement(got["t"]))
    assert road.profile.extent[1] == pytest.approx(122.4, abs=0.03)  # one sample spacing


def test_a_bump_the_rear_contact_meets_after_t2_is_warned_naming_it(tmp_path, capsys):
    # front contact: 0 to 8 m over 4 s at 2 m/s, meets the bump at 6 m (t = 3 s); the rear one
    # (2.4 m behind) gets to 5.6 m and would meet it at t = 4.2 s
    bump = "bump = { height = 0.05, length = 0.6, at = 6.0 }\n"
    cfg = _write(tmp_path, bump + f"speed = {SPEED}\nwheelbase = {WHEELBASE}\ncontacts = [0, 1]\n", scenario=COUPLED)
    with pytest.warns(
        tf.ExcitationWarning,
        match=r"excitation\.bump: .*the rear contact \(coordinate 1\) reaches it at t = 4\.2 s, after t2 = 4 s",
    ) as rec:
        ex = tf.config.load_scenario(cfg).excitation
    assert len(rec) == 1 and ex is not None and ex.wheelbase == WHEELBASE
    # the command line shows it as one line and runs
    with warnings.catch_warnings():
        warnings.simplefilter("default", tf.ExcitationWarning)
        code, err = _run(cfg, tmp_path / "out", capsys)
    assert code == 0, err
    lines = [line for line in err.splitlines() if line.startswith("warning:")]
    assert len(lines) == 1 and "ExcitationWarning" in lines[0] and "sees level ground throughout" in lines[0], err


@pytest.mark.parametrize("two", [False, True])
def test_a_bump_no_contact_meets_within_t_span_is_refused(tmp_path, capsys, two):
    # the front contact gets to 8 m at t2 = 4 s; the bump is at 9 m (t = 4.5 s)
    bump = "bump = { height = 0.05, length = 0.6, at = 9.0 }\n" + f"speed = {SPEED}\n"
    if two:
        bump += f"wheelbase = {WHEELBASE}\ncontacts = [0, 1]\n"
    cfg = _write(tmp_path, bump, scenario=COUPLED)
    code, err = _run(cfg, tmp_path / "out", capsys)
    assert code == 2
    assert err.startswith(f"error: {cfg}: excitation.bump: no contact meets the bump at 9 to 9.6 m within t_span: "), err
    assert "reaches it at t = 4.5 s, after t2 = 4 s" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()
