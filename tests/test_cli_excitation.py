"""``[excitation]`` in ``tractor-fem run``: the columns written equal a direct
:func:`tractor_fem.forced_response` call on the same input, bit for bit; bad values are one
keyed line with exit status 2; without the table the run is the free response it always was."""

from __future__ import annotations

import subprocess
import sys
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

ROOT = Path(__file__).resolve().parent.parent
MODEL = tf.SuspensionModel.paper()
T_SPAN = (0.0, 4.0)
N = 800
INITIAL = ([0.01, 0.0], [0.0, 0.0])

HEAD = (
    '[model]\npreset = "paper"\n[scenario]\nt_span = [0.0, 4.0]\nn_elements = 800\n'
    "initial = { displacement = [0.01, 0.0], velocity = [0.0, 0.0] }\n"
)


def _write(tmp_path: Path, excitation: str, *, scenario: str = "", output: str = "plots = false\n") -> Path:
    cfg = tmp_path / "run.toml"
    cfg.write_text(HEAD + scenario + ("[excitation]\n" + excitation if excitation else "") + "[output]\nstem = 'r'\n" + output)
    return cfg


def _run(cfg: Path, out: Path, capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = main(["run", str(cfg), "--out", str(out)])
    return code, capsys.readouterr().err


def _columns(path: Path) -> dict[str, np.ndarray]:
    header = path.read_text().splitlines()[0].split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    return {name: data[:, j] for j, name in enumerate(header)}


def _expected(resp: tf.Response) -> dict[str, np.ndarray]:
    """The columns of a response, named as the command line names them."""
    out = {"t": resp.t}
    for name, arr in (
        ("x", resp.x),
        ("v", resp.v),
        ("a", resp.a),
        ("eta", resp.eta),
        ("f", resp.load),
        ("z", resp.ground),
        ("suspension", resp.suspension_deflection),
        ("tyre", resp.tyre_deflection),
    ):
        if arr is not None:
            for j in range(arr.shape[1]):
                out[f"{name}{j + 1}"] = arr[:, j]
    return out


def _assert_same(got: dict[str, np.ndarray], resp: tf.Response) -> None:
    want = _expected(resp)
    assert list(got) == list(want)
    for name in want:
        np.testing.assert_array_equal(got[name], want[name], err_msg=name)


@pytest.mark.parametrize("decoupling", ["rayleigh", "coupled"])
def test_road_class_run_equals_forced_response_on_the_same_road(tmp_path, capsys, decoupling):
    cfg = _write(tmp_path, 'road = "D"\nseed = 7\nspeed = 2.5\nlength = 120.0\n', scenario=f'decoupling = "{decoupling}"\n')
    code, err = _run(cfg, tmp_path, capsys)
    assert code == 0, err
    road = Road.iso8608("D", speed=2.5, length=120.0, seed=7)
    resp = tf.forced_response(MODEL, T_SPAN, N, initial=INITIAL, ground=road, decoupling=decoupling, damped=True)
    got = _columns(tmp_path / "r.csv")
    _assert_same(got, resp)
    # The input written is the road under the contact, and the deflections are what they say.
    np.testing.assert_array_equal(got["z1"], road.displacement(resp.t))
    np.testing.assert_array_equal(got["tyre1"], got["x1"] - got["z1"])  # the paper's ground spring is on x1
    np.testing.assert_array_equal(got["suspension1"], got["x1"] - got["x2"])


def test_road_default_length_is_the_distance_driven(tmp_path, capsys):
    # 30 m/s for 4 s: 120 m driven, more than the 100 m minimum.
    cfg = _write(tmp_path, 'road = "C"\nspeed = 30.0\n')
    code, err = _run(cfg, tmp_path, capsys)
    assert code == 0, err
    road = Road.iso8608("C", speed=30.0, length=120.0, seed=0)
    resp = tf.forced_response(MODEL, T_SPAN, N, initial=INITIAL, ground=road)
    _assert_same(_columns(tmp_path / "r.csv"), resp)


def test_profile_file_run_equals_forced_response_npz(tmp_path, capsys):
    s = np.linspace(0.0, 12.0, 241)
    track = tmp_path / "data" / "track.csv"
    track.parent.mkdir()
    np.savetxt(track, np.column_stack([s, 0.03 * np.sin(2 * np.pi * s / 3.0) + 0.01 * s / 12.0]), delimiter=",", header="s,h")
    cfg = _write(tmp_path, 'profile = "data/track.csv"\nspeed = 3.0\n', output='plots = false\nformat = "npz"\n')
    # 0.05 m between samples, 15 mm of road per element: the run says so, once, and goes on.
    with warnings.catch_warnings():
        warnings.simplefilter("default", CoarseProfileWarning)  # shown (as the command line does), not raised
        code, err = _run(cfg, tmp_path, capsys)
    assert code == 0, err
    assert err.count("warning: CoarseProfileWarning: road: profile sample spacing 0.05 m is coarser than the mesh") == 1, err
    with pytest.warns(CoarseProfileWarning, match="sample spacing 0.05 m"):
        resp = tf.forced_response(MODEL, T_SPAN, N, initial=INITIAL, ground=Road.from_file(track, speed=3.0))
    with np.load(tmp_path / "r.npz") as npz:
        got = {k: npz[k] for k in npz.files}
    _assert_same(got, resp)


@pytest.mark.parametrize("suffix", ["csv", "npy"])
def test_load_table_run_equals_forced_response_with_nodal_values(tmp_path, capsys, suffix):
    t = tf.free_response(MODEL, T_SPAN, N, initial=INITIAL).t  # the run's node times
    rng = np.random.default_rng(5)
    forces = rng.normal(scale=200.0, size=(t.size, 2))
    table = tmp_path / f"forces.{suffix}"
    if suffix == "npy":
        np.save(table, np.column_stack([t, forces]))
    else:
        np.savetxt(table, np.column_stack([t, forces]), delimiter=",", header="t,f1,f2", comments="", fmt="%.17g")
    cfg = _write(tmp_path, f'load = "forces.{suffix}"\n')
    code, err = _run(cfg, tmp_path, capsys)
    assert code == 0, err
    resp = tf.forced_response(MODEL, T_SPAN, N, initial=INITIAL, load=forces)
    got = _columns(tmp_path / "r.csv")
    _assert_same(got, resp)
    np.testing.assert_array_equal(np.column_stack([got["f1"], got["f2"]]), forces)
    assert "z1" not in got and "tyre1" not in got


def test_a_load_table_finer_than_the_mesh_is_integrated_exactly_between_its_rows(tmp_path, capsys):
    """A 1000 N peak, 2 ms triangle in a table of 1 ms rows, inside the 5 ms elements: read at the
    nodes only, it was lost (x off by 100 % of its response, f1 zero). The rows are the load's
    kinks, so each element integrates it exactly; x at the nodes is then within the elements'
    O((omega h)^2) of a run on 50 times finer nodes that hold every row."""
    times = np.round(np.arange(0.0, 4.0005, 1e-3), 12)
    forces = np.zeros((times.size, 2))
    forces[int(np.argmin(np.abs(times - 1.003))), 0] = 1000.0
    np.savetxt(tmp_path / "pulse.csv", np.column_stack([times, forces]), delimiter=",", fmt="%.17g")
    cfg = _write(tmp_path, 'load = "pulse.csv"\n')
    code, err = _run(cfg, tmp_path, capsys)
    assert code == 0, err
    got = _columns(tmp_path / "r.csv")
    fine_t = tf.galerkin.node_times(*T_SPAN, 50 * N)
    fine_load = np.column_stack([np.interp(fine_t, times, forces[:, j]) for j in range(2)])
    ref = tf.forced_response(MODEL, T_SPAN, 50 * N, initial=INITIAL, load=fine_load).x[::50]
    free = tf.free_response(MODEL, T_SPAN, N, initial=INITIAL).x
    pulse = np.max(np.abs(ref - free))  # 4.3e-4 m
    omega_h = float(np.max(tf.modal_analysis(MODEL).omega)) * (T_SPAN[1] - T_SPAN[0]) / N
    x = np.column_stack([got["x1"], got["x2"]])
    assert np.max(np.abs(x - ref)) <= omega_h**2 * pulse  # 6.8e-4 of the pulse's response, against 1.9e-3


def test_coarse_load_table_is_linear_between_its_rows(tmp_path, capsys):
    # Rows every 0.5 s, a force linear in time between them: at the nodes it is that line.
    times = np.arange(0.0, 4.01, 0.5)
    table = tmp_path / "forces.csv"
    np.savetxt(table, np.column_stack([times, 100.0 * times, -50.0 * times]), delimiter=",")
    cfg = _write(tmp_path, 'load = "forces.csv"\n')
    code, err = _run(cfg, tmp_path, capsys)
    assert code == 0, err
    got = _columns(tmp_path / "r.csv")
    np.testing.assert_allclose(got["f1"], 100.0 * got["t"], rtol=1e-14, atol=1e-12)
    np.testing.assert_allclose(got["f2"], -50.0 * got["t"], rtol=1e-14, atol=1e-12)


def test_bump_run_equals_forced_response(tmp_path, capsys):
    cfg = _write(tmp_path, "bump = { height = 0.05, length = 0.6, at = 2.0 }\nspeed = 2.0\n")
    code, err = _run(cfg, tmp_path, capsys)
    assert code == 0, err
    road = Road.bump(2.0, 0.6, 0.05, speed=2.0)
    resp = tf.forced_response(MODEL, T_SPAN, N, initial=INITIAL, ground=road)
    _assert_same(_columns(tmp_path / "r.csv"), resp)


def test_without_excitation_the_run_is_the_free_response(tmp_path, capsys):
    cfg = _write(tmp_path, "")
    code, err = _run(cfg, tmp_path, capsys)
    assert code == 0, err
    resp = tf.free_response(MODEL, T_SPAN, N, initial=INITIAL)
    got = _columns(tmp_path / "r.csv")
    assert list(got) == ["t", "x1", "x2", "v1", "v2", "a1", "a2", "eta1", "eta2"]
    _assert_same(got, resp)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.csv", "run.toml"]


def _track(tmp_path: Path, s: np.ndarray) -> None:
    np.savetxt(tmp_path / "track.csv", np.column_stack([s, np.zeros_like(s)]), delimiter=",")


BAD = {
    "class": ('road = "Z"\nspeed = 3.0\n', "excitation.road", "ISO 8608 class A-H, got 'Z'"),
    "speed zero": ('road = "D"\nspeed = 0\n', "excitation.speed", "must be > 0"),
    "speed negative": ('profile = "track.csv"\nspeed = -2.0\n', "excitation.speed", "must be > 0"),
    "speed missing": ('road = "D"\n', "excitation.speed", "missing"),
    "speed text": ('road = "D"\nspeed = "fast"\n', "excitation.speed", "expected a real number"),
    "seed": ('road = "D"\nspeed = 3.0\nseed = 1.5\n', "excitation.seed", "expected an integer"),
    "length": ('road = "D"\nspeed = 3.0\nlength = 50.0\n', "excitation.length", "longest ISO 8608 wavelength"),
    "length too short": ('road = "D"\nspeed = 30.0\nlength = 100.0\n', "excitation.length", "reaches s = 100 m"),
    "profile missing": ('profile = "nowhere.csv"\nspeed = 3.0\n', "excitation.profile", "no such file"),
    "profile not monotone": ('profile = "bad.csv"\nspeed = 3.0\n', "excitation.profile", "strictly increasing"),
    "profile too short": ('profile = "track.csv"\nspeed = 3.0\n', "excitation.profile", "reaches s = 10 m (t = 3.33333 s"),
    "two forms": ('road = "D"\nprofile = "track.csv"\nspeed = 3.0\n', "excitation", "got road and profile"),
    "no form": ("speed = 3.0\n", "excitation", "got none"),
    "unknown key": ('road = "D"\nspeed = 3.0\ncolour = 1\n', "excitation.colour", "unknown key"),
    "key of another form": ('profile = "track.csv"\nspeed = 3.0\nseed = 1\n', "excitation.seed", "not used with profile"),
    "bump keys": ("bump = { height = 0.05 }\nspeed = 3.0\n", "excitation.bump", "expected a table"),
    "bump length": ("bump = { height = 0.05, length = -1.0, at = 0.0 }\nspeed = 3.0\n", "excitation.bump", "length: must be > 0"),
    "load missing": ('load = "nowhere.csv"\n', "excitation.load", "no such file"),
    "load columns": ('load = "track.csv"\n', "excitation.load", "3 columns"),
    "load not monotone": ('load = "backwards.csv"\n', "excitation.load", "strictly increasing (line 2: 0 s after 4 s)"),
    "load not monotone npy": ('load = "backwards.npy"\n', "excitation.load", "strictly increasing (row 1: 0 s after 4 s)"),
    # places in a CSV file are its lines, counting the comments, the header and blank lines
    "load header then text": ('load = "header.csv"\n', "excitation.load", "(line 2, column 1: 'x' is not a number)"),
    "load comment, header, text": ('load = "commented.csv"\n', "excitation.load", "(line 5, column 3: 'y' is not a number)"),
    "load ragged": ('load = "ragged.csv"\n', "excitation.load", "(line 3: expected 3 columns like the lines above, got 2)"),
    "load nan": ('load = "nan.csv"\n', "excitation.load", "line 3, column 2 is not finite"),
    "profile header then text": ('profile = "text.csv"\nspeed = 3.0\n', "excitation.profile", "(line 4, column 2: 'abc'"),
    # a road too long to generate: the generator's MemoryError, keyed, before anything is allocated
    "length huge": ('road = "D"\nspeed = 3.0\nlength = 1e9\n', "excitation.length", "GiB"),
    # the default length is the road driven: the speed is named (the file sets no length)
    "length huge by default": (
        'road = "D"\nspeed = 3e8\n',
        "excitation.speed",
        "the road driven over the 4 s of scenario.t_span at this speed: length=1.2e+09 m",
    ),
    # finite values whose straight line between two samples or rows is not in float64: each read
    # as non-finite inside the solve, named as ground.displacement or load: entry, without the key
    "profile step beyond float64": (
        'profile = "steep.csv"\nspeed = 3.0\n',
        "excitation.profile",
        "height: the step from entry 1 to 2",
    ),
    "load step beyond float64": ('load = "steep_load.csv"\n', "excitation.load", "line 4: the step of the force in column 2"),
    # finite heights whose ground load G_k z is not: refused by the solve, keyed by the part of
    # the file that gave it (the bare "error: ground: ..." named neither)
    "profile load beyond float64": ('profile = "huge.csv"\nspeed = 3.0\n', "excitation.profile", "ground: the ground load"),
    "load short": ('load = "short.csv"\n', "excitation.load", "covers t = 0 to 2 s, the scenario needs 0 to 4 s"),
    "load speed": ('load = "short.csv"\nspeed = 3.0\n', "excitation.speed", "not used with load"),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_excitation_exit_2_one_keyed_line(tmp_path, capsys, name):
    text, key, words = BAD[name]
    _track(tmp_path, np.linspace(0.0, 10.0, 11))
    np.savetxt(tmp_path / "bad.csv", [[0.0, 0.0], [2.0, 0.0], [1.0, 0.0], [20.0, 0.0]], delimiter=",")
    np.savetxt(tmp_path / "short.csv", [[0.0, 1.0, 1.0], [2.0, 1.0, 1.0]], delimiter=",")
    np.savetxt(tmp_path / "backwards.csv", [[4.0, 1.0, 1.0], [0.0, 1.0, 1.0]], delimiter=",")
    np.save(tmp_path / "backwards.npy", np.array([[4.0, 1.0, 1.0], [0.0, 1.0, 1.0]]))
    (tmp_path / "header.csv").write_text("t,f1,f2\nx,1,1\n4,1,1\n")
    (tmp_path / "commented.csv").write_text("# forces\nt,f1,f2\n0,1,1\n\n4,1,y\n")
    (tmp_path / "ragged.csv").write_text("t,f1,f2\n0,1,1\n4,1\n")
    (tmp_path / "nan.csv").write_text("t,f1,f2\n0,1,1\n4,nan,1\n")
    (tmp_path / "text.csv").write_text("# track\ndistance,height\n0,0\n5,abc\n20,0\n")
    (tmp_path / "steep.csv").write_text("0,0\n5,1e308\n10,-1e308\n20,0\n")
    s = np.linspace(0.0, 20.0, 2001)
    np.savetxt(tmp_path / "huge.csv", np.column_stack([s, np.full_like(s, 1e308)]), delimiter=",")
    (tmp_path / "steep_load.csv").write_text("t,f1,f2\n0,0,0\n2,1e308,0\n4,-1e308,0\n")
    cfg = _write(tmp_path, text)
    code, err = _run(cfg, tmp_path / "out", capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"error: {cfg}: {key}: "), lines[0]
    assert words in lines[0], lines[0]
    assert not (tmp_path / "out").exists()  # refused before anything is written


@pytest.mark.parametrize(
    ("head", "excitation", "key"),
    [
        # four CoarseMeshWarning lines came before the error of 2 elements over a bump
        (HEAD.replace("n_elements = 800", "n_elements = 2"), "bump = { height = 0.05, length = 0.5, at = 1.0 }\nspeed = 3.0\n",
         "scenario.n_elements"),
        # the solve's refusal of a mass was "error: mass: ..." with no file or key
        (HEAD.replace('preset = "paper"', "m1 = 1e-300\nm2 = 225.0\nk1 = 7500.0\nk2 = 5350.0\nb1 = 20.0\nb2 = 1.0")
         .replace("n_elements = 800\n", 'n_elements = 800\ndecoupling = "coupled"\n'),
         'road = "D"\nspeed = 3.0\n', "model"),
    ],
)  # fmt: skip
def test_a_value_the_solve_refuses_is_one_keyed_line(tmp_path, capsys, head, excitation, key):
    cfg = tmp_path / "run.toml"
    cfg.write_text(head + "[excitation]\n" + excitation + "[output]\nstem = 'r'\nplots = false\n")
    with warnings.catch_warnings():
        warnings.simplefilter("default")  # shown, as the command line shows them, not raised
        code, err = _run(cfg, tmp_path / "out", capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {cfg}: {key}: "), err
    assert not (tmp_path / "out").exists()


def test_excitation_is_not_a_sweep_table(tmp_path):
    cfg = tmp_path / "sweep.toml"
    cfg.write_text(HEAD + '[excitation]\nroad = "D"\nspeed = 3.0\n[sweep]\nk1 = [7000.0, 7500.0]\n')
    with pytest.raises(tf.errors.ConfigError, match=r"excitation: unknown table"):
        tf.config.load_sweep(cfg)


def test_field_example_writes_the_input_the_response_and_the_figure(tmp_path):
    res = subprocess.run(
        [sys.executable, "-m", "tractor_fem.cli", "run", str(ROOT / "examples" / "field_run.toml"), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    got = _columns(tmp_path / "field_response.csv")
    assert list(got)[-3:] == ["z1", "suspension1", "tyre1"]
    road = Road.iso8608("D", speed=3.0, length=100.0, seed=1)
    np.testing.assert_array_equal(got["z1"], road.displacement(got["t"]))
    np.testing.assert_array_equal(got["tyre1"], got["x1"] - got["z1"])
    for name in ("modal", "physical", "forced"):
        png = tmp_path / f"field_response_{name}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    assert "field_response_forced.png" in res.stdout


def test_a_default_road_is_the_road_driven_from_t1(tmp_path, capsys):
    """t_span = [1e7, 1e7 + 4] s at 3 m/s drives 12 m: the default road was generated from s = 0
    to the contact's 3e7 m at t2, and refused as 55 GiB (blaming excitation.length, which the
    file does not set). It is now 100 m (the shortest default) from under the contact at t1."""
    cfg = (
        _write(tmp_path, 'road = "D"\nspeed = 3.0\n', scenario="")
        .read_text()
        .replace("t_span = [0.0, 4.0]", "t_span = [1e7, 10000004.0]")
    )
    (tmp_path / "run.toml").write_text(cfg)
    code, err = _run(tmp_path / "run.toml", tmp_path, capsys)
    assert code == 0, err
    got = _columns(tmp_path / "r.csv")
    road = Road.iso8608("D", speed=3.0, length=100.0, seed=0, start=-3e7)
    np.testing.assert_array_equal(got["z1"], road.displacement(got["t"]))
