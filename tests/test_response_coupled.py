"""``forced_response(decoupling="coupled")``: loads and ground input through the coupled block
solve, against references that do not share its code: the harmonic steady state
``Re(H(f) Z e^{i w t})`` of the frequency-response matrices (``frequency.steady_state``), the
first-order-hold propagation of python-control and SciPy on the same piecewise-linear input, the
modal path where the decoupling is exact (proportional damping), and ``solve_coupled`` itself.

Error model for the tolerances: time elements of degree p have a nodal error of order
``(Omega h)^(2p)``, ``Omega`` the fastest rate of the problem (the forcing frequency or the
highest natural frequency), and the local errors of the diagonal Pade approximant of ``exp``,
``C_p (Omega h)^(2p+1)`` with ``C_p = (p!)^4 / ((2p)!^2 (2p + 1))``, add up over the horizon
(``Omega T / (Omega h)`` steps).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
import scipy.signal
import tractor_fem as tf
from tractor_fem.frequency import steady_state
from tractor_fem.galerkin import GaussPointLoad, node_times
from tractor_fem.road import Road

Array = npt.NDArray[np.float64]
PAPER = tf.SuspensionModel.paper()
SPEED = 10.0 / 3.6  # m/s


def chain10() -> tf.SuspensionModel:
    """Ten masses in a chain, the last one on a tyre (ground spring and damper)."""
    rng = np.random.default_rng(7)
    ground_k, ground_b = np.zeros(10), np.zeros(10)
    ground_k[-1], ground_b[-1] = 1.5e5, 800.0
    return tf.SuspensionModel.chain(
        rng.uniform(80.0, 200.0, 10), rng.uniform(1.0e4, 3.0e4, 9), rng.uniform(50.0, 300.0, 9), ground_k, ground_b
    )


MODELS = {"paper": PAPER, "chain10": chain10()}


def omega_max(model: tf.SuspensionModel) -> float:
    return float(np.sqrt(np.max(np.linalg.eigvals(np.linalg.solve(model.mass, model.stiffness)).real)))


def pade_constant(p: int) -> float:
    return math.factorial(p) ** 4 / (math.factorial(2 * p) ** 2 * (2 * p + 1))


# ---- harmonic ground input against the frequency response ---------------------------------

FREQ, AMP = 1.5, 0.02  # Hz, m
T_END = 2.0
# Element counts per model and order: halvings of h in the asymptotic range, the finest error
# well above the rounding floor (1e-12).
COUNTS = {
    "paper": {1: [200, 400, 800], 2: [40, 80, 160], 3: [40, 80, 160]},
    "chain10": {1: [1000, 2000, 4000], 2: [200, 400, 800], 3: [60, 120, 240]},
}


def harmonic_errors(name: str, order: int, kind: str) -> tuple[list[float], list[float]]:
    model = MODELS[name]
    road = Road.harmonic(AMP, SPEED / FREQ, speed=SPEED)  # z = AMP cos(2 pi FREQ t), exact z'
    # Started on the steady state itself (x, x' at t1 from H): the exact response has no
    # transient, so it is the steady state on the whole window.
    x0 = steady_state(model, FREQ, AMP, [0.0])[0]
    v0 = steady_state(model, FREQ, AMP, [0.0], outputs="v")[0]
    x_end = steady_state(model, FREQ, AMP, [T_END])[0]
    cond: dict[str, Any] = {"initial": (x0, v0)} if kind == "initial" else {"boundary": (x0, x_end)}
    errs, hs = [], []
    for n in COUNTS[name][order]:
        resp = tf.forced_response(model, (0.0, T_END), n, ground=road, decoupling="coupled", order=order, **cond)
        ref = steady_state(model, FREQ, AMP, resp.t)
        errs.append(float(np.max(np.abs(resp.x - ref)) / np.max(np.abs(ref))))
        hs.append(T_END / n)
    return errs, hs


@pytest.mark.filterwarnings("ignore::tractor_fem.errors.CoarseMeshWarning")  # coarse meshes on purpose
@pytest.mark.parametrize("kind", ["initial", "boundary"])
@pytest.mark.parametrize("order", [1, 2, 3])
@pytest.mark.parametrize("name", sorted(MODELS))
def test_harmonic_ground_input_converges_to_the_steady_state(name: str, order: int, kind: str) -> None:
    errs, hs = harmonic_errors(name, order, kind)
    observed = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    # Halving h divides the nodal error by 2^(2p): order 2, 4, 6.
    assert np.all(np.abs(observed - 2 * order) < 0.5), (errs, observed)
    # And its size: the accumulated local errors of the fastest rate over the window, times
    # the amplification of the two-point problem, max_i 1 / |sin(omega_i T)| (undamped modes).
    model = MODELS[name]
    omegas = np.sqrt(np.linalg.eigvals(np.linalg.solve(model.mass, model.stiffness)).real)
    gain = 1.0 if kind == "initial" else float(np.max(1.0 / np.abs(np.sin(omegas * T_END))))
    omega = max(2 * np.pi * FREQ, float(np.max(omegas)))
    bound = gain * pade_constant(order) * (omega * hs[-1]) ** (2 * order) * omega * T_END
    assert errs[-1] < bound, (errs, bound)


# ---- random road against python-control and SciPy -----------------------------------------

ROAD_T = 60.0  # s
ROAD_TOL = 1e-8


def ground_state_space(model: tf.SuspensionModel) -> tuple[Array, Array, Array, Array]:
    """``M x'' + B x' + K x = K r z + B r z'`` (r = 1) with input z: states
    ``(x, x' - M^-1 B r z)``, which absorbs z'."""
    d = model.n_dof
    mi = np.linalg.inv(model.mass)
    r = np.ones(d)
    a = np.block([[np.zeros((d, d)), np.eye(d)], [-mi @ model.stiffness, -mi @ model.damping]])
    g = mi @ model.damping @ r
    b = np.concatenate([g, mi @ (model.stiffness @ r) - mi @ model.damping @ g])[:, None]
    return a, b, np.hstack([np.eye(d), np.zeros((d, d))]), np.zeros((d, 1))


@pytest.mark.parametrize("name", sorted(MODELS))
def test_iso8608_road_matches_control_and_lsim(name: str) -> None:
    control = pytest.importorskip("control")
    model = MODELS[name]
    # Order 3 on a mesh from the error model: C_3 (w h)^6 w T below a tenth of the tolerance.
    omega = omega_max(model)
    wh = (0.1 * ROAD_TOL / (pade_constant(3) * omega * ROAD_T)) ** (1 / 6)
    n = math.ceil(omega * ROAD_T / wh)
    t = node_times(0.0, ROAD_T, n)
    road = Road.iso8608("D", speed=SPEED, length=SPEED * ROAD_T, seed=11)
    z = road.displacement(t)  # the piecewise-linear input all three solvers get
    d = model.n_dof
    x0 = np.full(d, z[0])  # at rest in the static equilibrium x = r z(0)
    resp = tf.forced_response(
        model, (0.0, ROAD_T), n, initial=(x0, np.zeros(d)), ground=z, decoupling="coupled", order=3, derivatives="none"
    )
    np.testing.assert_array_equal(resp.t, t)
    a, b, c, dd = ground_state_space(model)
    s0 = np.concatenate([x0, -b[:d, 0] * z[0]])  # x'(0) = 0
    ctrl = control.forced_response(control.ss(a, b, c, dd), T=t, U=z, X0=s0).outputs.T
    _, lsim, _ = scipy.signal.lsim((a, b, c, dd), z, t, X0=s0)
    scale = float(np.max(np.abs(ctrl)))
    assert float(np.max(np.abs(resp.x - ctrl))) < ROAD_TOL * scale
    assert float(np.max(np.abs(resp.x - lsim))) < ROAD_TOL * scale
    # The reported inputs and deflections are those of this input.
    np.testing.assert_array_equal(resp.ground[:, 0], z)
    np.testing.assert_array_equal(resp.tyre_deflection[:, 0], resp.x[:, resp.contacts[0][0]] - z)


# ---- consistency with the other paths ------------------------------------------------------


def harmonic_force(model: tf.SuspensionModel):  # type: ignore[no-untyped-def]
    def f(t: Array) -> Array:
        out: Array = np.outer(np.sin(7.0 * t), 100.0 * np.arange(1, model.n_dof + 1))
        return out

    return f


def random_nodes(n: int, t_end: float, seed: int) -> Array:
    lengths = np.random.default_rng(seed).uniform(0.5, 1.0, n)
    nodes = np.concatenate([[0.0], np.cumsum(lengths)]) * (t_end / lengths.sum())
    nodes[-1] = t_end
    return nodes


@pytest.mark.filterwarnings("ignore::tractor_fem.errors.CoarseMeshWarning")  # two paths on one mesh: accuracy is not the point
@pytest.mark.parametrize("order", [1, 2, 3])
def test_free_response_is_forced_response_without_input_bit_for_bit(order: int) -> None:
    nodes = random_nodes(300, 3.0, seed=2)
    for mesh in ({"t_span": (0.0, 3.0), "n_elements": 300}, {"nodes": nodes}):
        for cond in ({"initial": ([0.01, 0.0], [0.0, 0.1])}, {"boundary": ([0.01, 0.0], [0.0, -0.02])}):
            for damped in (True, False):
                kw: dict[str, Any] = {**mesh, **cond, "decoupling": "coupled", "order": order, "damped": damped}
                free = tf.free_response(PAPER, **kw)
                forced = tf.forced_response(PAPER, **kw)
                for key in ("x", "v", "a", "eta", "eta_dot", "eta_ddot"):
                    np.testing.assert_array_equal(getattr(free, key), getattr(forced, key), err_msg=key)
                assert forced.load is None and forced.ground is None and forced.tyre_deflection is None
                # The same numbers as the coupled solve it wraps.
                sol = tf.solve_coupled(PAPER if damped else PAPER.undamped(), order=order, **mesh, **cond)
                np.testing.assert_array_equal(forced.x, sol.x)


@pytest.mark.filterwarnings("ignore::tractor_fem.errors.DecouplingWarning")  # the modal run beside it
def test_coupled_modal_coordinates_are_the_projections_of_x_v_a_formed_when_read() -> None:
    """On the coupled path eta, eta_dot, eta_ddot are Phi^T M (x, v, a): not formed by the call,
    formed on first read (then kept), and carried by copies and pickles of the response."""
    import dataclasses
    import pickle

    kw: dict[str, Any] = {"t_span": (0.0, 2.0), "n_elements": 400, "initial": ([0.01, 0.0], [0.0, 0.1])}
    resp = tf.forced_response(PAPER, load=harmonic_force(PAPER), decoupling="coupled", order=2, **kw)
    stored = ("_eta", "_eta_dot", "_eta_ddot")
    assert all(getattr(resp, name) is None for name in stored)
    phi_t_m = resp.modal.phi_hat.T @ PAPER.mass
    twin = pickle.loads(pickle.dumps(resp))
    for key, phys in (("eta", resp.x), ("eta_dot", resp.v), ("eta_ddot", resp.a)):
        assert phys is not None
        value = getattr(resp, key)
        # superpose sums the d = 2 products in order: the same rounding as this matrix product
        # up to one ulp of the largest term per entry
        scale = np.abs(phys) @ np.abs(phi_t_m.T)
        assert np.all(np.abs(value - phys @ phi_t_m.T) <= 4 * np.finfo(float).eps * scale), key
        assert getattr(resp, key) is value  # formed once
        np.testing.assert_array_equal(getattr(twin, key), value)
    copy = dataclasses.replace(resp, load=None)
    np.testing.assert_array_equal(copy.eta, resp.eta)
    # the modal decouplings keep their own solve's modal coordinates
    modal = tf.forced_response(PAPER, load=harmonic_force(PAPER), order=2, **kw)
    assert all(getattr(modal, name) is not None for name in stored)


@pytest.mark.filterwarnings("ignore::tractor_fem.errors.CoarseMeshWarning")  # two paths on one mesh: accuracy is not the point
@pytest.mark.parametrize("order", [1, 2, 3])
def test_forced_response_is_solve_coupled_with_the_same_load(order: int) -> None:
    f = harmonic_force(PAPER)
    cond = {"initial": ([0.0, 0.0], [0.0, 0.0])}
    for mesh in ({"t_span": (0.0, 3.0), "n_elements": 400}, {"nodes": random_nodes(400, 3.0, seed=4)}):
        sol = tf.solve_coupled(PAPER, load=f, order=order, **mesh, **cond)  # type: ignore[arg-type]
        resp = tf.forced_response(PAPER, load=f, decoupling="coupled", order=order, **mesh, **cond)  # type: ignore[arg-type]
        np.testing.assert_array_equal(resp.x, sol.x)
        np.testing.assert_array_equal(resp.v, sol.v)
        np.testing.assert_array_equal(resp.a, sol.a)
        nodal = tf.forced_response(PAPER, load=f(resp.t), decoupling="coupled", order=order, **mesh, **cond)  # type: ignore[arg-type]
        np.testing.assert_array_equal(nodal.x, tf.solve_coupled(PAPER, load=f(resp.t), order=order, **mesh, **cond).x)  # type: ignore[arg-type]


@pytest.mark.filterwarnings("ignore::tractor_fem.errors.CoarseMeshWarning")  # two paths on one mesh: accuracy is not the point
@pytest.mark.parametrize("order", [1, 2, 3])
def test_proportional_damping_coupled_equals_modal_with_load_and_ground(order: int) -> None:
    # With B = a M + b K the modes decouple the element system exactly: the modal path and the
    # coupled block solve are the same discrete problem, on any mesh, up to rounding.
    base = chain10()
    model = base.with_damping(0.4 * base.mass + 2e-3 * base.stiffness)
    road = Road.harmonic(0.01, SPEED / 1.3, speed=SPEED)
    f = harmonic_force(model)
    nodes = random_nodes(300, 2.0, seed=9)
    d = model.n_dof
    for cond in ({"initial": (np.zeros(d), np.zeros(d))}, {"boundary": (np.zeros(d), np.full(d, 0.002))}):
        kw: dict[str, Any] = {"nodes": nodes, "load": f, "ground": road, "order": order, **cond}
        coupled = tf.forced_response(model, decoupling="coupled", **kw)
        modal = tf.forced_response(model, decoupling="diagonal", **kw)
        scale = float(np.max(np.abs(modal.x)))
        assert float(np.max(np.abs(coupled.x - modal.x))) < 1e-9 * scale
        assert float(np.max(np.abs(coupled.tyre_deflection - modal.tyre_deflection))) < 1e-9 * scale
        assert coupled.contacts == modal.contacts
        np.testing.assert_array_equal(coupled.ground, modal.ground)
        np.testing.assert_array_equal(coupled.load, modal.load)


def test_bad_load_on_the_coupled_path_is_the_same_one_line_error() -> None:
    kw: dict[str, Any] = {"initial": ([0, 0], [0, 0]), "decoupling": "coupled"}
    with pytest.raises(ValueError, match=r"^load: expected shape \(11, 2\)"):
        tf.forced_response(PAPER, (0, 1), 10, load=np.zeros((10, 2)), **kw)
    with pytest.raises(ValueError, match=r"^ground: expected 11 nodal values"):
        tf.forced_response(PAPER, (0, 1), 10, ground=np.zeros(12), **kw)
    with pytest.raises(ValueError, match="^order: must be 1, 2 or 3"):
        tf.forced_response(PAPER, (0, 1), 10, ground=np.zeros(11), order=4, **kw)
    # The Gauss-point form handed to the coupled solve is checked like the others.
    init: dict[str, Any] = {"initial": ([0, 0], [0, 0])}
    with pytest.raises(ValueError, match=r"^load: Gauss-point values of shape \(10, 2, 2\) expected \(order=1\)"):
        tf.solve_coupled(PAPER, t_span=(0, 1), n_elements=10, load=GaussPointLoad(gauss=np.zeros((10, 3, 2))), **init)
    bad = np.zeros((10, 2, 2))
    bad[3, 1, 0] = np.nan
    with pytest.raises(ValueError, match="^load: Gauss-point value 1 of element 3, coordinate 0 is not finite"):
        tf.solve_coupled(PAPER, t_span=(0, 1), n_elements=10, load=GaussPointLoad(gauss=bad), **init)
    with pytest.raises(ValueError, match=r"^load: nodal values of shape \(11, 2\) expected"):
        tf.solve_coupled(
            PAPER, t_span=(0, 1), n_elements=10, load=GaussPointLoad(gauss=np.zeros((10, 2, 2)), nodal=np.zeros(11)), **init
        )
    with pytest.raises(ValueError, match=r"^load: the accelerations need the load at the nodes"):
        tf.solve_coupled(PAPER, t_span=(0, 1), n_elements=10, load=GaussPointLoad(gauss=np.zeros((10, 2, 2))), **init)
