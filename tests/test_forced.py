"""Forced response (ground input and loads) against independent references: the steady state of
harmonic input from the frequency-response matrices, SciPy's DOP853, the unchanged free path."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import tractor_fem as tf
from scipy.integrate import solve_ivp
from tractor_fem.galerkin import solve_modal_batch

# These tests measure their own error against exact references, also on the deliberately coarse
# meshes of convergence fits; the predicted-error warning itself is tested in test_error_bounds.py.
# These tests run the modal decouplings on models with non-proportional damping (the paper's
# among them) to check other things; that such runs warn is checked in test_response.py.
pytestmark = [
    pytest.mark.filterwarnings("ignore::tractor_fem.errors.CoarseMeshWarning"),
    pytest.mark.filterwarnings("ignore::tractor_fem.errors.DecouplingWarning"),
]


class Harmonic:
    """Ground input z = Z cos(w t) (a GroundInput: displacement and exact velocity)."""

    def __init__(self, amplitude: float, omega: float) -> None:
        self.amplitude, self.omega = amplitude, omega

    def displacement(self, t: np.ndarray) -> np.ndarray:
        return self.amplitude * np.cos(self.omega * t)

    def velocity(self, t: np.ndarray) -> np.ndarray:
        return -self.amplitude * self.omega * np.sin(self.omega * t)


def chain10() -> tf.SuspensionModel:
    rng = np.random.default_rng(7)
    masses = rng.uniform(80.0, 200.0, 10)
    springs = rng.uniform(1.0e4, 3.0e4, 9)
    dampers = rng.uniform(50.0, 300.0, 9)
    ground_k = np.zeros(10)
    ground_b = np.zeros(10)
    ground_k[-1], ground_b[-1] = 1.5e5, 800.0
    return tf.SuspensionModel.chain(masses, springs, dampers, ground_k, ground_b)


def coupled_amplitude(model: tf.SuspensionModel, w: float, zamp: float) -> np.ndarray:
    """Steady state X of M x'' + B x' + K x = (K 1 + i w B 1) Z e^{iwt}: (K - w^2 M + i w B)^-1."""
    r = np.ones(model.n_dof)
    dyn = model.stiffness - w * w * model.mass + 1j * w * model.damping
    return np.linalg.solve(dyn, (model.stiffness @ r + 1j * w * (model.damping @ r)) * zamp)


def decoupled_amplitude(modal: tf.ModalAnalysis, w: float, zamp: float) -> np.ndarray:
    """The same steady state of the decoupled modal equations (their own modal damping B_i):
    eta_i = phi_hat_i^T F / (w_i^2 - w^2 + i w B_i), x = phi_hat eta."""
    model = modal.model
    r = np.ones(model.n_dof)
    force = (model.stiffness @ r + 1j * w * (model.damping @ r)) * zamp
    eta = (modal.phi_hat.T @ force) / (modal.omega2 - w * w + 1j * w * modal.modal_damping)
    return np.asarray(modal.phi_hat @ eta)


def steady_errors(model: tf.SuspensionModel, decoupling: str, order: int, ns: list[int], w: float, t_end: float) -> list[float]:
    zamp = 0.02
    modal = tf.modal_analysis(model, decoupling=decoupling)
    amp = decoupled_amplitude(modal, w, zamp)
    x0, v0 = amp.real, (1j * w * amp).real  # the exact steady state at t = 0: no transient
    errs = []
    for n in ns:
        resp = tf.forced_response(
            model, (0.0, t_end), n, initial=(x0, v0), ground=Harmonic(zamp, w), decoupling=decoupling, order=order
        )
        exact = (amp[None, :] * np.exp(1j * w * resp.t)[:, None]).real
        errs.append(float(np.max(np.abs(resp.x - exact)) / np.max(np.abs(amp))))
    return errs


def slope(ns: list[int], errs: list[float]) -> float:
    return float(-np.polyfit(np.log(ns), np.log(errs), 1)[0])


# Element counts per order: errors well above rounding (1e-12) and in the asymptotic range.
CASES = {
    "paper": (tf.SuspensionModel.paper, 2 * np.pi * 0.8, 6.0, {1: [400, 800, 1600], 2: [200, 400, 800], 3: [150, 300, 600]}),
    "chain10": (chain10, 2 * np.pi * 2.0, 1.0, {1: [2000, 4000, 8000], 2: [600, 900, 1350], 3: [400, 600, 900]}),
}


@pytest.mark.parametrize("decoupling", ["rayleigh", "diagonal"])
@pytest.mark.parametrize("order", [1, 2, 3])
@pytest.mark.parametrize("case", sorted(CASES))
def test_harmonic_ground_input_converges_to_decoupled_steady_state(case: str, order: int, decoupling: str) -> None:
    build, w, t_end, ns = CASES[case]
    counts = ns[order]
    if (case, order, decoupling) == ("chain10", 3, "diagonal"):
        counts = [60, 90, 135]  # 400 elements already reach the rounding floor (1e-13)
    errs = steady_errors(build(), decoupling, order, counts, w, t_end)
    p = slope(counts, errs)
    # Nodal superconvergence of degree-p time elements: O(h^(2p)).
    assert abs(p - 2 * order) < 0.35, (errs, p)
    assert errs[-1] < 1e-3, errs


def test_proportional_damping_matches_coupled_frequency_response() -> None:
    # With B = a M + b K the decoupling is exact: the modal steady state is the coupled one.
    base = chain10()
    model = base.with_damping(0.4 * base.mass + 2e-3 * base.stiffness)
    w, zamp = 2 * np.pi * 1.3, 0.01
    amp = coupled_amplitude(model, w, zamp)
    np.testing.assert_allclose(decoupled_amplitude(tf.modal_analysis(model, "diagonal"), w, zamp), amp, rtol=1e-9)
    resp = tf.forced_response(
        model, (0.0, 2.0), 400, initial=(amp.real, (1j * w * amp).real), ground=Harmonic(zamp, w), decoupling="diagonal", order=3
    )
    exact = (amp[None, :] * np.exp(1j * w * resp.t)[:, None]).real
    assert np.max(np.abs(resp.x - exact)) < 1e-7 * np.max(np.abs(amp))
    # Velocity by flux recovery, acceleration from the equation with the load: same order.
    v_exact = (1j * w * amp[None, :] * np.exp(1j * w * resp.t)[:, None]).real
    a_exact = (-w * w * amp[None, :] * np.exp(1j * w * resp.t)[:, None]).real
    assert np.max(np.abs(resp.v - v_exact)) < 1e-6 * np.max(np.abs(v_exact))
    assert np.max(np.abs(resp.a - a_exact)) < 1e-6 * np.max(np.abs(a_exact))


def test_constant_ground_offset_keeps_the_static_equilibrium_exactly() -> None:
    # Absolute coordinates: z = const has the equilibrium x = R z = z 1; started there it stays.
    model = tf.SuspensionModel.tractor_chain()
    z = 0.03
    x0 = np.full(model.n_dof, z)
    for order in (1, 3):
        resp = tf.forced_response(
            model,
            (0.0, 1.0),
            5000,
            initial=(x0, np.zeros(model.n_dof)),
            ground=np.full(5001, z),
            order=order,
            decoupling="diagonal",
        )
        np.testing.assert_allclose(resp.x, z, rtol=0, atol=1e-13)
        np.testing.assert_allclose(resp.tyre_deflection, 0.0, atol=1e-13)
        np.testing.assert_allclose(resp.suspension_deflection, 0.0, atol=1e-13)
        assert resp.contacts == ((3, 0),)
        assert resp.suspension_pairs == ((0, 1), (1, 2), (2, 3))


def test_deflections_and_input_histories() -> None:
    model = tf.SuspensionModel.paper()
    g = Harmonic(0.01, 3.0)
    resp = tf.forced_response(model, (0.0, 2.0), 200, initial=([0.0, 0.0], [0.0, 0.0]), ground=g, suspension=[(1, 0)])
    assert resp.contacts == ((0, 0),)  # the paper's ground spring k2 and damper b2 act on coordinate 0
    np.testing.assert_array_equal(resp.ground[:, 0], g.displacement(resp.t))
    np.testing.assert_array_equal(resp.ground_velocity[:, 0], g.velocity(resp.t))
    np.testing.assert_array_equal(resp.tyre_deflection[:, 0], resp.x[:, 0] - resp.ground[:, 0])
    np.testing.assert_array_equal(resp.suspension_deflection[:, 0], resp.x[:, 1] - resp.x[:, 0])
    np.testing.assert_array_equal(resp.influence, np.ones((2, 1)))
    assert resp.load is None


def test_two_inputs_superpose() -> None:
    # (R, [z, z]) with R = 1/2 per column is the single input z under R = 1.
    model = tf.SuspensionModel.quarter_car()
    g = Harmonic(0.01, 9.0)
    init = ([0.0, 0.0], [0.0, 0.0])
    one = tf.forced_response(model, (0.0, 1.0), 2000, initial=init, ground=g)
    two = tf.forced_response(model, (0.0, 1.0), 2000, initial=init, ground=(np.full((2, 2), 0.5), [g, g]))
    np.testing.assert_allclose(two.x, one.x, rtol=0, atol=1e-12 * np.max(np.abs(one.x)))
    assert two.contacts == ((1, 0), (1, 1))


def test_ground_as_nodal_values_agrees_with_exact_input_to_interpolation_error() -> None:
    # z linear between nodes: the input differs from z by at most h^2/8 max|z''| (and z' by
    # O(h) pointwise, O(h^2) in the element integrals): the responses agree to O(h^2).
    model = tf.SuspensionModel.quarter_car()
    w = 2 * np.pi * 3.0
    g = Harmonic(0.01, w)
    init = ([0.0, 0.0], [0.0, 0.0])
    diffs = []
    for n in (1000, 2000):
        exact = tf.forced_response(model, (0.0, 1.0), n, initial=init, ground=g, order=3)
        nodal = tf.forced_response(model, (0.0, 1.0), n, initial=init, ground=g.displacement(exact.t), order=3)
        plain = tf.forced_response(model, (0.0, 1.0), n, initial=init, ground=g.displacement, order=3)
        np.testing.assert_array_equal(plain.x, nodal.x)  # a plain callable is sampled at the nodes
        diffs.append(np.max(np.abs(nodal.x - exact.x)) / np.max(np.abs(exact.x)))
    assert 3.5 < diffs[0] / diffs[1] < 4.5, diffs
    assert diffs[1] < 1e-4, diffs


ONE_DOF = tf.SuspensionModel(mass=[[2.0]], damping=[[0.3]], stiffness=[[18.0]])


def smooth_load(t: np.ndarray) -> np.ndarray:
    """A random-ish smooth force (N): a few incommensurate harmonics, shape (len(t), 1)."""
    return np.asarray((1.3 * np.sin(2.1 * t + 0.4) + 0.7 * np.cos(5.3 * t) - 0.4 * np.sin(0.9 * t) ** 2)[:, None])


def test_callable_and_nodal_load_agree_to_interpolation_error() -> None:
    # Nodal values integrate the piecewise-linear interpolant, off by at most h^2/8 max|f''|
    # (max|f''| <= 1.3*2.1^2 + 0.7*5.3^2 + 0.4*2*0.9^2 < 26). The linear map from load to
    # nodal eta of m eta'' + c eta' + k eta = f is bounded by T / (m omega_d): so the two
    # responses differ by at most T h^2 26 / (8 m omega_d) (plus higher order terms).
    t_end = 5.0
    m, c, k = 2.0, 0.3, 18.0
    omega_d = np.sqrt(k / m - (c / (2 * m)) ** 2)
    diffs, bounds = [], []
    for n in (500, 1000):
        h = t_end / n
        t = np.linspace(0.0, t_end, n + 1)
        a = tf.forced_response(ONE_DOF, (0.0, t_end), n, initial=([0.1], [0.0]), load=smooth_load)
        b = tf.forced_response(ONE_DOF, (0.0, t_end), n, initial=([0.1], [0.0]), load=smooth_load(t))
        np.testing.assert_allclose(a.load, b.load, rtol=0, atol=1e-13)
        diffs.append(float(np.max(np.abs(a.x - b.x))))
        bounds.append(t_end * h * h * 26.0 / (8 * m * omega_d))
    assert all(d < b for d, b in zip(diffs, bounds)), (diffs, bounds)
    assert 3.5 < diffs[0] / diffs[1] < 4.5, diffs  # and it is the h^2 interpolation error


def test_smooth_load_on_one_dof_matches_dop853() -> None:
    m, c, k = 2.0, 0.3, 18.0
    t_end = 5.0

    def rhs(t: float, y: np.ndarray) -> list[float]:
        return [y[1], (smooth_load(np.array([t]))[0, 0] - c * y[1] - k * y[0]) / m]

    for order, ns, tol in ((1, (1000, 2000), 2e-5), (3, (100, 200), 2e-9)):
        errs = []
        for n in ns:
            resp = tf.forced_response(
                ONE_DOF, (0.0, t_end), n, initial=([0.1], [-0.2]), load=smooth_load, order=order, decoupling="diagonal"
            )
            ref = solve_ivp(rhs, (0.0, t_end), [0.1, -0.2], method="DOP853", rtol=1e-12, atol=1e-14, t_eval=resp.t)
            errs.append(float(np.max(np.abs(resp.x[:, 0] - ref.y[0]))))
            acc = (smooth_load(resp.t)[:, 0] - c * ref.y[1] - k * ref.y[0]) / m
            assert np.max(np.abs(resp.a[:, 0] - acc)) < 50 * errs[-1] * k / m
        # O(h^2) for linear elements, O(h^6) for cubic ones (down to the reference's 1e-12).
        assert errs[1] < tol, errs
        ratio = errs[0] / errs[1]
        assert ratio > (3.5 if order == 1 else 40.0), errs


def old_free_response(
    model: tf.SuspensionModel, t_span: Any, n: int, *, decoupling: str, order: int, **cond: Any
) -> dict[str, np.ndarray]:
    """The free response as it was computed before forced responses existed: project, one batch
    solve without loads, superpose (the path through solve_modal_batch, which is unchanged)."""
    modal = tf.modal_analysis(model, decoupling=decoupling)
    ((name, (first, second)),) = cond.items()
    a, b = modal.to_modal(np.asarray(first, float)), modal.to_modal(np.asarray(second, float))
    batch = solve_modal_batch(
        omega2=modal.omega2, damping=modal.modal_damping, t_span=t_span, n_elements=n, order=order, **{name: (a, b)}
    )
    return {
        "x": modal.to_physical(batch.eta.T),
        "v": modal.to_physical(batch.eta_dot.T),
        "a": modal.to_physical(batch.eta_ddot.T),
        "eta": batch.eta.T,
    }


@pytest.mark.parametrize("order", [1, 2])
@pytest.mark.parametrize("decoupling", ["rayleigh", "diagonal"])
def test_free_response_is_bitwise_unchanged(decoupling: str, order: int) -> None:
    for model, cond in (
        (tf.SuspensionModel.paper(), {"boundary": ([0.05, 0.02], [0.0, 0.0])}),
        (chain10(), {"initial": (np.linspace(0.01, 0.02, 10), np.zeros(10))}),
    ):
        old = old_free_response(model, (0.0, 3.0), 30_000, decoupling=decoupling, order=order, **cond)
        new = tf.free_response(model, (0.0, 3.0), 30_000, decoupling=decoupling, order=order, **cond)
        forced = tf.forced_response(model, (0.0, 3.0), 30_000, decoupling=decoupling, order=order, **cond)
        for key in ("x", "v", "a", "eta"):
            assert np.array_equal(getattr(new, key), old[key]), key
            assert np.array_equal(getattr(forced, key), old[key]), key
        assert new.load is None and new.ground is None and new.tyre_deflection is None
        # A zero load goes through the loaded rows: same numbers to rounding, not bit for bit,
        # which is what makes the comparison above able to fail.
        zero = tf.forced_response(
            model, (0.0, 3.0), 30_000, decoupling=decoupling, order=order, load=np.zeros((30_001, model.n_dof)), **cond
        )
        np.testing.assert_allclose(zero.x, old["x"], rtol=0, atol=1e-12 * np.max(np.abs(old["x"])))


def test_coupled_free_is_unchanged_and_forced_matches_the_coupled_steady_state() -> None:
    model = tf.SuspensionModel.paper()
    cond = {"boundary": ([0.05, 0.02], [0.0, 0.0])}
    ref = tf.solve_coupled(model, t_span=(0.0, 5.0), n_elements=2000, **cond)
    resp = tf.forced_response(model, (0.0, 5.0), 2000, decoupling="coupled", **cond)
    assert np.array_equal(resp.x, ref.x)
    # Ground input on the coupled path: no decoupling error, so the exact coupled steady state
    # (started on it: no transient) to the discretisation error of order-3 elements, the local
    # errors C_3 (Omega h)^7 (C_3 = 1/25200, Omega the highest natural frequency) over the window.
    w, zamp, n, t_end = 2 * np.pi * 0.8, 0.02, 200, 5.0
    amp = coupled_amplitude(model, w, zamp)
    forced = tf.forced_response(
        model, (0.0, t_end), n, initial=(amp.real, (1j * w * amp).real), ground=Harmonic(zamp, w), decoupling="coupled", order=3
    )
    exact = (amp[None, :] * np.exp(1j * w * forced.t)[:, None]).real
    omega = float(np.sqrt(np.max(np.linalg.eigvals(np.linalg.solve(model.mass, model.stiffness)).real)))
    bound = (omega * t_end / n) ** 6 / 25200 * omega * t_end
    assert np.max(np.abs(forced.x - exact)) < bound * np.max(np.abs(amp))
    assert forced.decoupling == "coupled" and forced.tyre_deflection is not None


def test_compare_decoupling_still_public() -> None:
    from tractor_fem import coupled, decoupling

    assert tf.compare_decoupling is decoupling.compare_decoupling
    assert not hasattr(coupled, "compare_decoupling")
    assert tf.FreeResponse is tf.Response


def test_solve_modal_callable_load_is_the_gauss_form() -> None:
    # A quadratic load in an order-2 element is integrated exactly: the polynomial solution of
    # eta'' + c eta' + k eta = F is reproduced at every node to rounding.
    c, k = 0.4, 6.0
    p = (0.2, -0.5, 0.8)  # eta = p0 + p1 t + p2 t^2
    eta = lambda t: p[0] + t * (p[1] + t * p[2])
    force = lambda t: 2 * p[2] + c * (p[1] + 2 * p[2] * t) + k * eta(t)
    sol = tf.solve_modal(omega2=k, damping=c, t_span=(0.0, 2.0), n_elements=37, initial=(eta(0.0), p[1]), load=force, order=2)
    np.testing.assert_allclose(sol.eta, eta(sol.t), rtol=0, atol=1e-13)
    nodal = tf.solve_modal(
        omega2=k, damping=c, t_span=(0.0, 2.0), n_elements=37, initial=(eta(0.0), p[1]), load=force(sol.t), order=2
    )
    assert np.max(np.abs(nodal.eta - eta(sol.t))) > 1e-8  # the nodal form only sees the interpolant
    batch = tf.solve_modal_batch(
        omega2=[k, k],
        damping=[c, c],
        t_span=(0.0, 2.0),
        n_elements=37,
        initial=([eta(0.0), 2 * eta(0.0)], [p[1], 2 * p[1]]),
        load=lambda t: np.stack([force(t), 2 * force(t)], axis=1),
        order=2,
    )
    np.testing.assert_allclose(batch.eta[0], eta(sol.t), rtol=0, atol=1e-12)
    np.testing.assert_allclose(batch.eta[1], 2 * eta(sol.t), rtol=0, atol=2e-12)


@pytest.mark.parametrize("where", ["gauss", "nodal"])
@pytest.mark.parametrize("batch", [False, True])
@pytest.mark.parametrize("trusted", [False, True])
def test_a_gauss_point_load_not_finite_is_named(where: str, batch: bool, trusted: bool) -> None:
    # Checked before any work, or (a load whose caller has checked it, as forced_response's
    # modal loads) by the core as it takes the values: a one-line error naming the argument.
    n, q = 20, 3
    gauss, nodal = np.ones((2, n, q)), np.ones((2, n + 1))
    if where == "gauss":
        gauss[1, 4, 2] = np.nan
    else:
        nodal[1, 6] = -np.inf
    kind = tf.galerkin.FiniteGaussPointLoad if trusted else tf.GaussPointLoad
    kw: dict[str, Any] = {"t_span": (0.0, 2.0), "n_elements": n, "order": 2}
    if batch:
        load = kind(gauss=gauss, nodal=nodal)
        run = lambda: tf.solve_modal_batch(
            omega2=[4.0, 9.0], damping=[0.1, 0.2], initial=([1.0, 1.0], [0.0, 0.0]), load=load, **kw
        ).raise_first_error()
        flat = (n * q + 4 * q + 2) if where == "gauss" else (n + 1) + 6
    else:
        load = kind(gauss=gauss[1], nodal=nodal[1])
        run = lambda: tf.solve_modal(omega2=4.0, damping=0.1, initial=(1.0, 0.0), load=load, **kw)
        flat = (4 * q + 2) if where == "gauss" else 6
    if not trusted:
        message = rf"^load: entry {flat} \(flat\) is not finite$"
    elif where == "gauss":
        message = r"^(system 1: )?load: Gauss-point value 2 of element 4 is not finite$"
    else:
        message = r"^(system 1: )?load: entry 6 is not finite$"
    with pytest.raises(ValueError, match=message):
        run()


def raising(t: np.ndarray) -> np.ndarray:
    raise RuntimeError("table lookup failed")


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"load": np.zeros((100, 2))}, ValueError, r"load: expected shape \(101, 2\)"),
        ({"load": np.zeros(101)}, ValueError, r"load: expected shape \(101, 2\)"),
        ({"load": np.full((101, 2), np.nan)}, ValueError, r"load: entry \(0, 0\) is not finite"),
        ({"load": np.full((101, 2), np.inf)}, ValueError, r"load: entry \(0, 0\) is not finite"),
        ({"load": "abc"}, TypeError, r"load: expected an array"),
        ({"load": lambda t: np.zeros(len(t))}, ValueError, r"load: the callable returned shape"),
        ({"load": lambda t: np.full((len(t), 2), np.nan)}, ValueError, r"load: the callable returned a non-finite"),
        ({"ground": np.zeros(100)}, ValueError, r"ground: expected 101 nodal values"),
        ({"ground": np.full(101, np.inf)}, ValueError, r"ground: entry 0 is not finite"),
        ({"ground": (np.ones((3, 1)), [np.zeros(101)])}, ValueError, r"ground: influence_matrix must have shape \(2, n_inputs\)"),
        ({"ground": (np.ones((2, 2)), [np.zeros(101)])}, ValueError, r"ground: 2 influence columns but 1 inputs"),
        ({"ground": lambda t: t[:-1]}, ValueError, r"ground: the callable returned shape"),
        ({"suspension": [(0, 5)], "ground": np.zeros(101)}, ValueError, r"suspension\[0\]"),
        # complex values would lose their imaginary part, bools are not forces: refused, not cast
        ({"load": np.ones((101, 2)) * 1j}, TypeError, r"load: expected real numbers, got complex"),
        ({"load": np.ones((101, 2), dtype=bool)}, TypeError, r"load: expected real numbers, got dtype bool"),
        (
            {"load": lambda t: 1j * np.ones((len(t), 2))},
            TypeError,
            r"load: the callable must return real numbers, got dtype complex128",
        ),
        (
            {"load": lambda t: np.ones((len(t), 2), dtype=bool)},
            TypeError,
            r"load: the callable must return real numbers, got dtype bool",
        ),
        ({"ground": np.ones(101) * 1j}, TypeError, r"ground: expected real numbers, got complex"),
        ({"ground": lambda t: 1j * t}, TypeError, r"ground: the callable must return real numbers, got dtype complex128"),
        (
            {"ground": (np.ones((2, 1)) * 1j, [np.zeros(101)])},
            TypeError,
            r"ground: influence_matrix: expected real numbers, got complex",
        ),
        # two inputs without the matrix that says where each acts (it read the first as one)
        ({"ground": (np.zeros(101) + 0.0, np.zeros(101))}, ValueError, r"ground: influence_matrix must have shape"),
        (
            {"ground": (lambda t: 0 * t, lambda t: 0 * t)},
            TypeError,
            r"ground: a tuple is \(influence_matrix, inputs\), got a function first; .* \(R, \[front, rear\]\)",
        ),
        # four items after two matrices: a ragged array of nodal values, with NumPy reprs in the message
        (
            {"ground": (np.ones((2, 1)), np.ones((2, 1)), [np.zeros(101)], 1)},
            TypeError,
            r"^ground: a tuple is \(influence_matrix, inputs\) or \(ground_stiffness, ground_damping, inputs\), got 4 items$",
        ),
        # order is checked as the solve checks it (a string was a ValueError here, a TypeError there)
        ({"ground": np.zeros(101), "order": "2"}, TypeError, r"order: expected an integer, got str '2'"),
        # an index of 0.5 is no coordinate (it was read as 0)
        ({"suspension": [(0.5, 1)], "ground": np.zeros(101)}, TypeError, r"suspension\[0\]: expected a pair of integer"),
        # the forcing's times and values are sized before any is made
        (
            {"ground": np.zeros(101), "n_elements": 10**15},
            MemoryError,
            r"n_elements=1000000000000000: the load and ground input .* GiB but only",
        ),
        ({"load": lambda t: np.zeros((len(t), 2)), "n_elements": 10**15}, MemoryError, r"GiB but only"),
    ],
)
def test_bad_forcing_input_is_a_one_line_error(kwargs: dict[str, Any], error: type, match: str) -> None:
    model = tf.SuspensionModel.paper()
    n = kwargs.pop("n_elements", 100)
    for decoupling in ("rayleigh", "coupled"):
        with pytest.raises(error, match=match) as info:
            tf.forced_response(model, (0.0, 1.0), n, initial=([0.0, 0.0], [0.0, 0.0]), decoupling=decoupling, **kwargs)
        assert "\n" not in str(info.value)


class Hole(Harmonic):
    """Not finite at one entry of the values at the nodes of a mesh of 0.01 s (``nodes``) or at
    its Gauss points (the other times asked for), finite elsewhere."""

    def __init__(self, bad: str, value: float, at: int = 37, nodes: bool = False) -> None:
        super().__init__(0.01, 3.0)
        self.bad, self.value, self.at, self.nodes = bad, value, at, nodes

    def _holed(self, t: np.ndarray, values: np.ndarray, which: str) -> np.ndarray:
        if which == self.bad and (t.size == 101) == self.nodes:
            values = values.copy()
            values[self.at] = self.value
        return values

    def displacement(self, t: np.ndarray) -> np.ndarray:
        return self._holed(t, super().displacement(t), "displacement")

    def velocity(self, t: np.ndarray) -> np.ndarray:
        return self._holed(t, super().velocity(t), "velocity")


@pytest.mark.parametrize("decoupling", ["rayleigh", "coupled"])
@pytest.mark.parametrize("bad", ["displacement", "velocity"])
@pytest.mark.parametrize("value", [np.nan, np.inf])
@pytest.mark.parametrize("with_load", [False, True])
def test_a_ground_input_not_finite_at_a_gauss_point_is_named(decoupling: str, bad: str, value: float, with_load: bool) -> None:
    # The Gauss-point values' own check runs only when the solve finds its load non-finite:
    # the error still names the input and the entry, on every path that reads them.
    model = tf.SuspensionModel.paper()
    kw: dict[str, Any] = {"load": np.zeros((101, 2))} if with_load else {}
    with pytest.raises(ValueError, match=rf"^ground\.{bad}: the callable returned a non-finite value \(flat entry 37\)$"):
        tf.forced_response(
            model,
            (0.0, 1.0),
            100,
            initial=([0.0, 0.0], [0.0, 0.0]),
            ground=Hole(bad, value),
            decoupling=decoupling,
            order=2,
            **kw,
        )


@pytest.mark.parametrize("decoupling", ["rayleigh", "coupled"])
@pytest.mark.parametrize("bad", ["displacement", "velocity"])
@pytest.mark.parametrize("value", [np.nan, -np.inf])
@pytest.mark.parametrize("at", [0, 63, 100])
def test_a_ground_input_not_finite_at_a_node_is_named(decoupling: str, bad: str, value: float, at: int) -> None:
    # The nodal values' finiteness is taken in the copy that stacks them: the error names the
    # input, the function and the entry, as a check of its own would; so it does for the
    # second of two inputs.
    model = tf.SuspensionModel.paper()
    kw: dict[str, Any] = {"initial": ([0.0, 0.0], [0.0, 0.0]), "decoupling": decoupling}
    with pytest.raises(ValueError, match=rf"^ground\.{bad}: the callable returned a non-finite value \(flat entry {at}\)$"):
        tf.forced_response(model, (0.0, 1.0), 100, ground=Hole(bad, value, at, nodes=True), **kw)
    two = (np.eye(2), [Harmonic(0.01, 3.0), Hole(bad, value, at, nodes=True)])
    with pytest.raises(
        ValueError, match=rf"^ground\[1\]\[1\]\.{bad}: the callable returned a non-finite value \(flat entry {at}\)$"
    ):
        tf.forced_response(model, (0.0, 1.0), 100, ground=two, **kw)

    def plain(t: np.ndarray) -> np.ndarray:
        z = 0.01 * np.cos(3.0 * t)
        z[at] = value
        return z

    with pytest.raises(ValueError, match=rf"^ground: the callable returned a non-finite value \(flat entry {at}\)$"):
        tf.forced_response(model, (0.0, 1.0), 100, ground=plain, **kw)


@pytest.mark.parametrize("decoupling", ["rayleigh", "coupled"])
def test_nodal_ground_values_whose_velocity_overflows_are_refused(decoupling: str) -> None:
    # Finite heights whose three-point differences exceed float64: the velocity the load needs
    # is not finite; the error says so, naming the input, instead of solving with it.
    z = np.zeros(101)
    z[40], z[41] = 1.5e308, -1.5e308
    model = tf.SuspensionModel.paper()
    with pytest.raises(
        ValueError, match=r"^ground: the velocity from its nodal values \(three-point differences\) is not finite$"
    ):
        tf.forced_response(model, (0.0, 1.0), 100, initial=([0.0, 0.0], [0.0, 0.0]), ground=z, decoupling=decoupling)


def test_raising_callable_is_chained() -> None:
    model = tf.SuspensionModel.paper()
    for kwargs in ({"load": raising}, {"ground": raising}):
        with pytest.raises(ValueError, match="the callable raised RuntimeError: table lookup failed") as info:
            tf.forced_response(model, (0.0, 1.0), 100, initial=([0.0, 0.0], [0.0, 0.0]), **kwargs)
        assert isinstance(info.value.__cause__, RuntimeError)
    with pytest.raises(ValueError, match=r"load: the callable raised") as info:
        tf.solve_modal(omega2=1.0, t_span=(0.0, 1.0), n_elements=10, initial=(0.0, 0.0), load=raising)
    assert isinstance(info.value.__cause__, RuntimeError)


@pytest.mark.parametrize("decoupling", ["rayleigh", "coupled"])
def test_undamped_drops_the_ground_damping_term_too(decoupling: str) -> None:
    # damped=False solves the model with B = 0, so the base excitation is K R z alone: the same
    # run as the undamped model itself, and (B R z' != 0 here) not the run with B R z' kept.
    model = tf.SuspensionModel.paper()
    ground = Harmonic(0.02, 2 * np.pi * 1.3)
    kw: dict[str, Any] = {"initial": ([0.0, 0.0], [0.0, 0.0]), "ground": ground, "decoupling": decoupling}
    off = tf.forced_response(model, (0.0, 4.0), 4000, damped=False, **kw)
    ref = tf.forced_response(model.undamped(), (0.0, 4.0), 4000, **kw)
    assert np.array_equal(off.x, ref.x) and np.array_equal(off.a, ref.a)
    assert off.damped is False
    on = tf.forced_response(model, (0.0, 4.0), 4000, **kw)
    assert on.damped is True and not np.allclose(on.x, off.x, rtol=0, atol=1e-6)


@pytest.mark.parametrize("decoupling", ["rayleigh", "coupled"])
def test_solver_options_object_and_keywords_agree(decoupling: str) -> None:
    model = tf.SuspensionModel.paper()
    kw: dict[str, Any] = {"boundary": ([0.05, 0.02], [0.0, 0.0]), "decoupling": decoupling}
    by_object = tf.free_response(model, (0.0, 3.0), 3000, options=tf.SolverOptions(derivatives="forward"), **kw)
    by_keyword = tf.free_response(model, (0.0, 3.0), 3000, derivatives="forward", **kw)
    default = tf.free_response(model, (0.0, 3.0), 3000, **kw)
    assert np.array_equal(by_object.v, by_keyword.v) and np.array_equal(by_object.x, default.x)
    assert not np.array_equal(by_object.v, default.v)  # forward differences, not central
    none = tf.forced_response(model, (0.0, 3.0), 3000, options=tf.SolverOptions(derivatives="forward"), derivatives="none", **kw)
    assert none.v is None and none.a is None  # the keyword wins over the object
    with pytest.raises(TypeError, match="unexpected keyword argument 'derivative'"):
        tf.forced_response(model, (0.0, 3.0), 3000, derivative="none", **kw)  # type: ignore[call-arg]


@pytest.mark.parametrize("decoupling", ["rayleigh", "coupled"])
def test_a_profile_coarser_than_the_mesh_warns_naming_both(decoupling: str) -> None:
    # Samples 0.1 m apart at 2 m/s: an element of 1 ms covers 2 mm of road, so the mesh resolves
    # the kinks of the interpolated profile, not a road; 10 elements (0.2 m each) do not warn of
    # that (their warning is of the detail between their nodes: test_profile_detail_...).
    from tractor_fem.road import CoarseProfileWarning

    road = tf.Road.from_arrays(np.arange(0.0, 100.0, 0.1), 0.01 * np.sin(np.arange(1000) * 0.3), speed=2.0)
    kw: dict[str, Any] = {"initial": ([0.0, 0.0], [0.0, 0.0]), "ground": road, "decoupling": decoupling}
    with pytest.warns(
        CoarseProfileWarning, match=r"spacing 0.1 m is coarser than the mesh .* 0.001 s covers at most 0.002 m"
    ) as rec:
        tf.forced_response(tf.SuspensionModel.paper(), (0.0, 1.0), 1000, **kw)
    assert rec[0].filename == __file__  # points at the caller's line
    with pytest.warns(CoarseProfileWarning) as rec:
        road.sample(np.linspace(0.0, 1.0, 1001))
    assert rec[0].filename == __file__
    with pytest.warns(tf.CoarseMeshWarning, match="finer than the mesh"):
        tf.forced_response(tf.SuspensionModel.paper(), (0.0, 1.0), 10, **kw)


@pytest.mark.parametrize("decoupling", ["rayleigh", "coupled"])
def test_profile_detail_shorter_than_the_elements_is_warned_of_naming_both(decoupling: str) -> None:
    """A 3 mm, 5 cm spike in a profile of 1 mm samples under elements of 15 mm: the elements see
    the profile at their nodes and Gauss points, and the run showed none of it (max |x| = 0, no
    warning). The departure of the samples from the line through the nodes is the spike's whole
    height; a smooth profile (a 3 m wave, the same samples and mesh) departs by (pi 15 mm /
    3 m)^2 / 2 = 1.2e-4 of its amplitude and does not warn."""
    s = np.arange(0.0, 8.0, 0.001)
    spike = np.where(np.abs(s - 3.0075) < 0.0015, 0.05, 0.0)  # between the nodes at 3 m and 3.015 m
    kw: dict[str, Any] = {"initial": ([0.0, 0.0], [0.0, 0.0]), "decoupling": decoupling}
    road = tf.Road.from_arrays(s, spike, speed=3.0)
    message = (
        r"^road: profile samples up to 0\.001 m apart are finer than the mesh \(an element of up to 0\.005 s covers up "
        r"to 0\.015 m at this speed\), and the profile departs from its line through the nodes by up to 0\.05 m, 100 % "
        r"of its 0\.05 m range over the drive: .* about 6000 elements cover a sample spacing each$"
    )
    with pytest.warns(tf.CoarseMeshWarning, match=message) as rec:
        tf.forced_response(tf.SuspensionModel.paper(), (0.0, 2.0), 400, ground=road, **kw)
    assert rec[0].filename == __file__
    smooth = tf.Road.from_arrays(s, 0.05 * np.sin(2.0 * np.pi * s / 3.0), speed=3.0)
    tf.forced_response(tf.SuspensionModel.paper(), (0.0, 2.0), 400, ground=smooth, **kw)  # no warning


# Two axles on their tyres (coordinates 0 and 1), coupled by a spring and a damper; the tyre
# damping is not proportional to the stiffness, so no one influence matrix R gives both K R
# and B R with each column on its own contact.
AXLES = tf.SuspensionModel(
    np.diag([300.0, 400.0]),
    np.array([[150.0 + 900.0, -900.0], [-900.0, 2500.0 + 900.0]]),
    np.array([[8e4 + 3e4, -3e4], [-3e4, 9e4 + 3e4]]),
)
TYRE_K = np.diag([8e4, 9e4])  # G_k: column j = the tyre spring under input j
TYRE_B = np.diag([150.0, 2500.0])  # G_b


def test_two_contacts_with_their_own_springs_and_dampers_match_the_coupled_steady_state() -> None:
    """``ground=(G_k, G_b, inputs)``: the rear input lags the front one; the exact steady state
    solves ``(K - w^2 M + i w B) X = (G_k + i w G_b) Z`` with the two complex amplitudes ``Z``.
    Started on it (no transient), order-3 elements on the coupled path reach it to the bound
    of the test above, and the static influence reported is ``K^-1 G_k``."""
    w, zamp, lag, n, t_end = 2 * np.pi * 1.5, 0.02, 0.4, 400, 4.0
    z = zamp * np.array([1.0, np.exp(-1j * w * lag)])
    dyn = AXLES.stiffness - w * w * AXLES.mass + 1j * w * AXLES.damping
    amp = np.linalg.solve(dyn, (TYRE_K + 1j * w * TYRE_B) @ z)
    front, rear = Harmonic(zamp, w), Harmonic(zamp, w)
    rear.displacement = lambda t: zamp * np.cos(w * (t - lag))  # type: ignore[method-assign]
    rear.velocity = lambda t: -zamp * w * np.sin(w * (t - lag))  # type: ignore[method-assign]
    resp = tf.forced_response(
        AXLES,
        (0.0, t_end),
        n,
        initial=(amp.real, (1j * w * amp).real),
        ground=(TYRE_K, TYRE_B, [front, rear]),
        decoupling="coupled",
        order=3,
    )
    exact = (amp[None, :] * np.exp(1j * w * resp.t)[:, None]).real
    omega = float(np.sqrt(np.max(np.linalg.eigvals(np.linalg.solve(AXLES.mass, AXLES.stiffness)).real)))
    bound = (omega * t_end / n) ** 6 / 25200 * omega * t_end
    assert np.max(np.abs(resp.x - exact)) < bound * np.max(np.abs(amp))
    np.testing.assert_allclose(resp.influence, np.linalg.solve(AXLES.stiffness, TYRE_K), rtol=1e-14)
    assert resp.contacts == ((0, 0), (1, 1))
    np.testing.assert_allclose(resp.tyre_deflection, resp.x - resp.ground, rtol=0, atol=0)
    # the same load as (R, inputs) where one R does split springs and dampers: proportional damping
    prop = tf.SuspensionModel(AXLES.mass, AXLES.stiffness / 100.0, AXLES.stiffness)
    r = np.linalg.solve(prop.stiffness, TYRE_K)
    by_r = tf.forced_response(prop, (0.0, t_end), n, initial=REST2, ground=(r, [front, rear]), decoupling="coupled", order=3)
    by_g = tf.forced_response(
        prop, (0.0, t_end), n, initial=REST2, ground=(TYRE_K, prop.damping @ r, [front, rear]), decoupling="coupled", order=3
    )
    np.testing.assert_allclose(by_g.x, by_r.x, rtol=0, atol=1e-12 * np.max(np.abs(by_r.x)))


REST2 = ([0.0, 0.0], [0.0, 0.0])


@pytest.mark.parametrize("decoupling", ["rayleigh", "coupled"])
def test_undamped_drops_ground_dampers_given_directly(decoupling: str) -> None:
    # (G_k, G_b, inputs) with G_b = B R is the (R, inputs) form; damped=False drops B, so G_b
    # too: the run equals the one with G_b = 0, and the one given by R.
    model = tf.SuspensionModel.paper()
    ones = np.ones((2, 1))
    ground = Harmonic(0.02, 2 * np.pi * 1.3)
    kw: dict[str, Any] = {"initial": REST2, "decoupling": decoupling, "damped": False}
    direct = tf.forced_response(model, (0.0, 4.0), 4000, ground=(model.stiffness @ ones, model.damping @ ones, [ground]), **kw)
    no_dampers = tf.forced_response(model, (0.0, 4.0), 4000, ground=(model.stiffness @ ones, 0 * ones, [ground]), **kw)
    by_r = tf.forced_response(model, (0.0, 4.0), 4000, ground=(ones, [ground]), **kw)
    assert np.array_equal(direct.x, no_dampers.x) and np.array_equal(direct.a, no_dampers.a)
    np.testing.assert_allclose(direct.x, by_r.x, rtol=0, atol=1e-14 * np.max(np.abs(by_r.x)))


@pytest.mark.parametrize(
    ("ground", "match"),
    [
        ((np.ones((3, 2)), TYRE_B, [np.zeros(101)] * 2), r"ground: ground_stiffness must have shape \(2, n_inputs\)"),
        ((TYRE_K, np.ones((2, 1)), [np.zeros(101)] * 2), r"ground: ground_damping must have the shape of ground_stiffness"),
        ((TYRE_K, TYRE_B * np.nan, [np.zeros(101)] * 2), r"ground: ground_damping must be finite"),
        ((TYRE_K, TYRE_B, [np.zeros(101)]), r"ground: 2 influence columns but 1 inputs"),
    ],
)
def test_bad_ground_springs_and_dampers_are_one_line_errors(ground: Any, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        tf.forced_response(AXLES, (0.0, 1.0), 100, initial=REST2, ground=ground, decoupling="coupled")


@pytest.mark.parametrize("decoupling", ["rayleigh", "diagonal", "coupled"])
@pytest.mark.parametrize("order", [1, 3])
def test_ground_input_kept_as_inputs_equals_the_formed_load(decoupling: str, order: int) -> None:
    """A ground input alone reaches the solvers as its inputs (z, z') and the weights [K r, B r]
    (the coupled core forms the load in its march, the modal loads are one superposition);
    the same load formed beforehand, as a callable ``K r z + B r z'``, gives the same answer
    to rounding, with the same accelerations (nodal force) and the same reported inputs."""
    model = tf.SuspensionModel.paper()
    g = Harmonic(0.02, 2 * np.pi * 1.3)
    kr, br = model.stiffness @ np.ones(2), model.damping @ np.ones(2)

    def formed(t: np.ndarray) -> np.ndarray:
        return np.outer(g.displacement(t), kr) + np.outer(g.velocity(t), br)

    kw = {"initial": REST2, "decoupling": decoupling, "order": order}
    by_ground = tf.forced_response(model, (0.0, 4.0), 800, ground=g, **kw)
    by_load = tf.forced_response(model, (0.0, 4.0), 800, load=formed, **kw)
    for name in ("x", "v", "a"):
        ref = getattr(by_load, name)
        np.testing.assert_allclose(getattr(by_ground, name), ref, rtol=0, atol=1e-12 * np.max(np.abs(ref)), err_msg=name)
    assert np.max(np.abs(by_ground.x)) > 1e-3


def _shared_inputs(n: int, order: int) -> tuple[list[np.ndarray], list[np.ndarray], np.ndarray]:
    """Two inputs (a ground input's z and z') at the Gauss points and at the nodes of ``n``
    elements on (0, 3), and the weights of three systems."""
    t = tf.galerkin.node_times(0.0, 3.0, n)
    tg = tf.galerkin.gauss_times(t, order).reshape(-1)
    gauss = [0.02 * np.sin(2.1 * tg) + 0.01 * np.cos(7.3 * tg), 0.042 * np.cos(2.1 * tg) - 0.073 * np.sin(7.3 * tg)]
    nodal = [0.02 * np.sin(2.1 * t) + 0.01 * np.cos(7.3 * t), 0.042 * np.cos(2.1 * t) - 0.073 * np.sin(7.3 * t)]
    weights = np.array([[3.1e3, 40.0], [-1.7e4, 2.5e2], [0.3, -1.1e-2]])
    return gauss, nodal, weights


@pytest.mark.filterwarnings("ignore::tractor_fem.errors.CoarseMeshWarning")
@pytest.mark.parametrize("n", [40, 5_000, 120_000])
@pytest.mark.parametrize("order", [1, 2, 3])
@pytest.mark.parametrize("derivatives", ["central", "flux", "none"])
@pytest.mark.parametrize("kind", ["initial", "boundary"])
def test_input_load_of_a_batch_equals_the_formed_loads_bit_for_bit(n: int, order: int, derivatives: str, kind: str) -> None:
    """An :class:`InputLoad` handed to ``solve_modal_batch`` (each system's load formed by the
    core from the shared inputs where it reads it, as ``forced_response`` hands a ground input's
    z and z' to every mode) gives exactly what the loads formed by ``superpose_planes`` give:
    eta, its derivatives and the reports, on 40 elements (row by row), 5,000 (two segments of
    unequal length: derivatives over more than one block of nodal loads) and 120,000 (the
    lockstep lanes), orders 1-3, every derivative setting, both kinds of conditions, and on
    explicit nodes."""
    gauss, nodal, weights = _shared_inputs(n, order)
    formed_gauss, _ = tf.modal.superpose_planes(gauss, weights.T)
    formed_nodal, _ = tf.modal.superpose_planes(nodal, weights.T)
    conditions = {kind: ([0.01, -0.02, 0.0], [0.0, 0.01, 0.003])}
    meshes: list[dict[str, Any]] = [{"t_span": (0.0, 3.0), "n_elements": n}]
    if n < 1000:
        meshes.append({"nodes": tf.galerkin.node_times(0.0, 3.0, n)})
    for mesh in meshes:
        kw: dict[str, Any] = {"omega2": [4.0, 90.0, 0.5], "damping": [0.1, 0.9, 0.0], "order": order, "derivatives": derivatives}
        kw |= mesh | conditions
        nodal_inputs = None if derivatives == "none" else nodal
        formed = tf.solve_modal_batch(
            load=tf.GaussPointLoad(
                gauss=formed_gauss.reshape(3, n, order + 1), nodal=None if derivatives == "none" else formed_nodal
            ),
            **kw,
        )
        inputs = tf.solve_modal_batch(load=tf.galerkin.InputLoad(weights=weights, gauss=gauss, nodal_inputs=nodal_inputs), **kw)
        formed.raise_first_error()
        inputs.raise_first_error()
        for name in ("eta", "eta_dot", "eta_ddot"):
            a, b = getattr(formed, name), getattr(inputs, name)
            assert (a is None) == (b is None), name
            if a is not None:
                assert a.tobytes() == b.tobytes(), (name, mesh.keys())
        for ra, rb in zip(formed.reports, inputs.reports, strict=True):
            assert ra is not None and rb is not None
            figures = [(ra.scaled_residual, rb.scaled_residual), (ra.condition_estimate, rb.condition_estimate)]
            assert ra.solver == rb.solver and all(np.array(x).tobytes() == np.array(y).tobytes() for x, y in figures)


@pytest.mark.parametrize("kind", ["initial", "boundary"])
@pytest.mark.parametrize("n", [40, 120_000])
def test_input_load_of_a_batch_not_finite_or_malformed_is_named(kind: str, n: int) -> None:
    """A non-finite input at a Gauss point or at a node is named by input, point and element
    (by the core: an initial value problem's only when its solve fails, a two-point problem's up
    front); a malformed :class:`InputLoad` is a one-line error naming ``load``."""
    gauss, nodal, weights = _shared_inputs(n, 1)
    kw: dict[str, Any] = {"omega2": [4.0, 90.0, 0.5], "damping": [0.1, 0.9, 0.0], "t_span": (0.0, 3.0), "n_elements": n}
    kw[kind] = (0.01, 0.0)
    last = 2 * n - 1
    for where, at, message in (
        ("gauss", (1, 0), r"load: input 1 at Gauss point 0 of element 0 is not finite"),
        ("gauss", (0, last), rf"load: input 0 at Gauss point 1 of element {n - 1} is not finite"),
        ("nodal", (1, n), rf"load: input 1 at node {n} is not finite"),
    ):
        g2, nd2 = [a.copy() for a in gauss], [a.copy() for a in nodal]
        (g2 if where == "gauss" else nd2)[at[0]][at[1]] = np.nan
        load = tf.galerkin.InputLoad(weights=weights, gauss=g2, nodal_inputs=nd2)
        with pytest.raises(ValueError, match=rf"^system 0: {message}$"):
            tf.solve_modal_batch(load=load, **kw).raise_first_error()
    bad: list[tuple[dict[str, Any], type[Exception], str]] = [
        ({"weights": weights[:2]}, ValueError, r"^load: InputLoad.weights must have shape \(3, n_inputs\)"),
        ({"weights": weights * np.nan}, ValueError, "^load: InputLoad.weights must be finite$"),
        ({"gauss": gauss[:1]}, ValueError, r"^load: InputLoad.gauss: 2 inputs \(weights columns\) but 1 arrays$"),
        ({"gauss": [gauss[0], gauss[1][:-1]]}, ValueError, r"^load: InputLoad.gauss\[1\]: \d+ values expected \(order=1\)"),
        ({"nodal_inputs": None}, ValueError, "^load: the accelerations need the inputs at the nodes"),
        ({"nodal_inputs": [nodal[0]]}, ValueError, r"^load: InputLoad.nodal_inputs: 2 inputs \(weights columns\) but 1 arrays$"),
        (
            {"nodal": np.zeros((3, n + 1)), "nodal_inputs": None},
            ValueError,
            "^load: solve_modal_batch takes the inputs at the nodes",
        ),
        (
            {"gauss": [gauss[0] + 1j, gauss[1]]},
            TypeError,
            r"^load: InputLoad.gauss\[0\]: expected real numbers, got dtype complex128$",
        ),
        ({"gauss": ["ab", gauss[1]]}, TypeError, r"^load: InputLoad.gauss\[0\]: expected real numbers, got dtype <U2$"),
        ({"weights": weights.astype(bool)}, TypeError, r"^load: InputLoad.weights: expected real numbers, got dtype bool$"),
        ({"nodal_inputs": [nodal[0], nodal[1] + 0j]}, TypeError, r"^load: InputLoad.nodal_inputs\[1\]: expected real numbers"),
    ]
    for change, exc, message in bad:
        fields: dict[str, Any] = {"weights": weights, "gauss": gauss, "nodal_inputs": nodal} | change
        with pytest.raises(exc, match=message):
            tf.solve_modal_batch(load=tf.galerkin.InputLoad(**fields), **kw)


@pytest.mark.parametrize("decoupling", ["rayleigh", "coupled"])
def test_forced_response_checks_the_events_of_a_road_against_its_mesh(decoupling: str) -> None:
    # Road.check_mesh (tests/test_road.py) runs on every Road input of forced_response: a 2 ms
    # bump between the nodes of 5 ms elements, and a bump the contact reaches after t2.
    model = tf.SuspensionModel.quarter_car()
    kw: dict[str, Any] = {"initial": REST2, "decoupling": decoupling}
    short = tf.Road.bump(5.003, 0.02, 0.03, speed=10.0)
    with pytest.warns(tf.CoarseMeshWarning, match=r"^ground: the bump at 5\.003 to 5\.023 m lasts 0\.002 s"):
        tf.forced_response(model, (0.0, 1.0), 200, ground=short, **kw)
    late = tf.Road.bump(50.0, 0.5, 0.03, speed=10.0)
    with pytest.warns(tf.ExcitationWarning, match=r"^ground: the contact has not reached the bump at 50 to 50\.5 m"):
        tf.forced_response(model, (0.0, 1.0), 2000, ground=late, **kw)


class _Buffered:
    """A ground input that fills and returns views of its own buffers (one for both methods
    with ``shared``): each call overwrites what the previous call returned."""

    def __init__(self, shared: bool) -> None:
        self.z = np.empty(10**4)
        self.zd = self.z if shared else np.empty(10**4)

    def displacement(self, t: np.ndarray) -> np.ndarray:
        out = self.z[: t.size]
        out[:] = 0.02 * np.sin(2 * np.pi * t)
        return out

    def velocity(self, t: np.ndarray) -> np.ndarray:
        out = self.zd[: t.size]
        out[:] = 0.04 * np.pi * np.cos(2 * np.pi * t)
        return out


class _Fresh(_Buffered):
    def displacement(self, t: np.ndarray) -> np.ndarray:
        return 0.02 * np.sin(2 * np.pi * t)

    def velocity(self, t: np.ndarray) -> np.ndarray:
        return 0.04 * np.pi * np.cos(2 * np.pi * t)


@pytest.mark.parametrize("decoupling", ["diagonal", "coupled"])
@pytest.mark.parametrize("shared", [False, True])
def test_an_input_that_reuses_its_buffers_gives_the_same_response(decoupling: str, shared: bool) -> None:
    # Before: the nodal values were kept without a copy, so the Gauss-point call overwrote them:
    # ground and tyre_deflection were off by 0.035 m (x was right); with one buffer for both
    # methods the displacement at the Gauss points was the velocity's.
    model = tf.SuspensionModel.paper()
    kw: dict[str, Any] = {"initial": ([0.0, 0.0], [0.0, 0.0]), "decoupling": decoupling, "order": 2}
    ref = tf.forced_response(model, (0.0, 2.0), 1000, ground=_Fresh(shared), **kw)
    got = tf.forced_response(model, (0.0, 2.0), 1000, ground=_Buffered(shared), **kw)
    np.testing.assert_array_equal(got.ground, ref.ground)
    np.testing.assert_array_equal(got.ground_velocity, ref.ground_velocity)
    np.testing.assert_array_equal(got.tyre_deflection, ref.tyre_deflection)
    np.testing.assert_array_equal(got.x, ref.x)
    # one buffered input under two contacts, and a plain callable that reuses its buffer
    two = (np.eye(2), [_Buffered(shared)] * 2)
    np.testing.assert_array_equal(
        tf.forced_response(model, (0.0, 2.0), 1000, ground=two, **kw).x,
        tf.forced_response(model, (0.0, 2.0), 1000, ground=(np.eye(2), [_Fresh(shared)] * 2), **kw).x,
    )
    buf = _Buffered(shared)
    calls = (np.eye(2), [buf.displacement, lambda t: buf.displacement(t) * 0.5])
    fresh = _Fresh(shared)
    np.testing.assert_array_equal(
        tf.forced_response(model, (0.0, 2.0), 1000, ground=calls, **kw).ground,
        tf.forced_response(
            model, (0.0, 2.0), 1000, ground=(np.eye(2), [fresh.displacement, lambda t: fresh.displacement(t) * 0.5]), **kw
        ).ground,
    )


def test_an_input_with_a_displacement_but_no_velocity_is_named() -> None:
    class OnlyDisplacement:
        def displacement(self, t: np.ndarray) -> np.ndarray:
            return 0.01 * np.sin(t)

    # before: "ground: expected real numbers, got dtype object"
    with pytest.raises(
        TypeError, match=r"^ground: expected a ground input with displacement\(t\) and velocity\(t\), got OnlyDisplacement$"
    ):
        tf.forced_response(tf.SuspensionModel.paper(), (0.0, 1.0), 100, initial=([0, 0], [0, 0]), ground=OnlyDisplacement())


# -- a road's kinks: the elements that hold an event's edge integrate the input exactly -----------

_KINK_ROAD = tf.Road.bump(1.0, 0.4, 0.03, speed=3.0)  # edges at t = 1/3 s and 1.4/3 s
_KINK_T = 3.0


def _edge_mesh(n: int) -> np.ndarray:
    """``n`` equal elements on [0, 3] s with the two edges of the bump added as nodes."""
    return np.unique(np.concatenate([np.linspace(0.0, _KINK_T, n + 1), _KINK_ROAD.kinks(0.0, _KINK_T)]))


def _shared_nodes(fine: np.ndarray, coarse: np.ndarray) -> np.ndarray:
    """The index in ``fine`` of every node of ``coarse`` (the same times, to rounding)."""
    at = np.searchsorted(fine, coarse - 1e-9)
    assert np.allclose(fine[at], coarse, rtol=0.0, atol=1e-13)
    return at


@pytest.mark.parametrize(("decoupling", "name"), [("coupled", "tractor_chain"), ("rayleigh", "paper")])
def test_a_bumps_edges_inside_elements_keep_the_order_of_the_elements(decoupling: str, name: str) -> None:
    # The ground velocity jumps at a bump's edges. A Gauss rule across the jump errs by O(h) in
    # that element, which gave the nodes O(h) at every order (before: order 3 on the chain at 300
    # elements was 1.1e-4 off, and halving h only halved it). With the exact moments of the
    # elements that hold an edge (kink_free_gauss_values), the nodes converge as O(h^min(2p,
    # p+2)): the global O(h^(2p)), and the element that holds the jump of x'' contributes
    # O(h^(p+1.5)) in its interpolation error times O(h^(p+0.5)) in the dual's. Measured against
    # nodes on the edges, each decoupling against its own equations (the Rayleigh modes of the
    # chain are stiff and overdamped, pre-asymptotic here at any mesh: the paper's model instead).
    model = getattr(tf.SuspensionModel, name)()
    d = model.n_dof
    kw: dict[str, Any] = {"initial": (np.zeros(d), np.zeros(d)), "ground": _KINK_ROAD, "decoupling": decoupling}
    ref = tf.forced_response(model, nodes=_edge_mesh(6000), order=3, **kw)
    for order in (1, 2, 3):
        errors = []
        for n in (300, 600):
            r = tf.forced_response(model, (0.0, _KINK_T), n, order=order, **kw)
            errors.append(float(np.max(np.abs(r.x - ref.x[_shared_nodes(ref.t, r.t)]))))
        rate = np.log2(errors[0] / errors[1])
        # within the pre-asymptotic spread of one halving (measured: 2.0, 4.0, 5.4 on the chain)
        assert rate > min(2 * order, order + 2) - 0.5, (order, errors)


class _RoadBuffer:
    """The road of ``_KINK_ROAD`` returned in one buffer it fills again on every call, with or
    without the road's kinks: what a user's own ground input may be."""

    def __init__(self, kinks: bool) -> None:
        self.buf = np.empty(10**5)
        if kinks:
            self.kinks = self._kinks

    def _kinks(self, t1: float, t2: float) -> np.ndarray:
        # in the same buffer too: it overwrote the Gauss-point values just returned, and the
        # velocity's correction read the kink times the displacement's calls had overwritten
        k = _KINK_ROAD.kinks(t1, t2)
        self.buf[: k.size] = k
        return self.buf[: k.size]

    def displacement(self, t: np.ndarray) -> np.ndarray:
        self.buf[: t.size] = _KINK_ROAD.displacement(t)
        return self.buf[: t.size]

    def velocity(self, t: np.ndarray) -> np.ndarray:
        self.buf[: t.size] = _KINK_ROAD.velocity(t)
        return self.buf[: t.size]


def test_a_ground_input_that_gives_its_kinks_is_integrated_exactly_across_them() -> None:
    # Any ground input may give kinks(t1, t2): a buffer that its next call fills again is copied
    # before the elements that hold a kink are evaluated once more, so the result is the Road's
    # bit for bit; without kinks() it is the Gauss rule's across the edges, 1e4 times further off.
    model = tf.SuspensionModel.tractor_chain()
    d = model.n_dof
    kw: dict[str, Any] = {"initial": (np.zeros(d), np.zeros(d)), "decoupling": "coupled", "order": 3}
    road = tf.forced_response(model, (0.0, _KINK_T), 300, ground=_KINK_ROAD, **kw)
    own = tf.forced_response(model, (0.0, _KINK_T), 300, ground=_RoadBuffer(kinks=True), **kw)
    np.testing.assert_array_equal(own.x, road.x)
    np.testing.assert_array_equal(own.ground, road.ground)
    ref = tf.forced_response(model, nodes=_edge_mesh(3000), ground=_KINK_ROAD, **kw)
    at = _shared_nodes(ref.t, road.t)
    plain = tf.forced_response(model, (0.0, _KINK_T), 300, ground=_RoadBuffer(kinks=False), **kw)
    assert np.max(np.abs(plain.x - ref.x[at])) > 1e4 * np.max(np.abs(road.x - ref.x[at]))


def test_kinks_outside_the_mesh_change_nothing_and_a_kinks_that_is_not_a_method_is_refused() -> None:
    # Times outside (t1, t2) are dropped before anything is judged on them: the velocities stay
    # the three-point ones, bit for bit (they switched to the flux on any kink given).
    model = tf.SuspensionModel.paper()
    smooth = tf.Road.harmonic(0.01, 1.0, speed=3.0)

    class Outside:
        displacement, velocity = smooth.displacement, smooth.velocity

        @staticmethod
        def kinks(t1: float, t2: float) -> list[float]:
            return [t1 - 1.0, t1, t2, t2 + 5.0]

    for decoupling in ("coupled", "rayleigh"):
        kw: dict[str, Any] = {"initial": REST2, "decoupling": decoupling}
        plain = tf.forced_response(model, (0.0, 1.0), 300, ground=smooth, **kw)
        outside = tf.forced_response(model, (0.0, 1.0), 300, ground=Outside(), **kw)
        np.testing.assert_array_equal(outside.x, plain.x)
        np.testing.assert_array_equal(outside.v, plain.v)

    class NotAMethod(Outside):
        kinks = np.array([0.5])  # type: ignore[assignment]

    with pytest.raises(TypeError, match=r"^ground\.kinks: expected a method kinks\(t1, t2\)"):
        tf.forced_response(model, (0.0, 1.0), 300, initial=REST2, ground=NotAMethod())


@pytest.mark.parametrize(
    ("kinks", "exc", "message"),
    [
        (lambda t1, t2: 1 / 0, ValueError, r"^ground\.kinks: the callable raised ZeroDivisionError"),
        (lambda t1, t2: [1.0, float("nan")], ValueError, r"^ground\.kinks: entry 1 is not finite"),
        (lambda t1, t2: ["a"], TypeError, r"^ground\.kinks: expected a 1-D sequence of times in s, got dtype <U1"),
        (lambda t1, t2: None, TypeError, r"^ground\.kinks: expected a 1-D sequence of times in s, got NoneType"),
        (
            lambda t1, t2: [[0.1, 0.2]],
            TypeError,
            r"^ground\.kinks: expected a 1-D sequence of times in s, got dtype float64, shape \(1, 2\)",
        ),
    ],
)
def test_a_ground_inputs_bad_kinks_are_refused_by_name(kinks: Any, exc: type[Exception], message: str) -> None:
    g = _RoadBuffer(kinks=False)
    g.kinks = kinks  # type: ignore[attr-defined]
    model = tf.SuspensionModel.quarter_car()
    with pytest.raises(exc, match=message):
        tf.forced_response(model, (0.0, 1.0), 100, initial=REST2, ground=g)


_SHORT_BUMP = tf.Road.bump(1.0, 0.03, 0.01, speed=3.0)  # 10 ms at the contact, from t = 1/3 s


@pytest.mark.parametrize(("decoupling", "name"), [("coupled", "tractor_chain"), ("rayleigh", "paper"), ("coupled", "paper")])
def test_linear_elements_velocities_under_a_kinked_road_are_the_elements_flux(decoupling: str, name: str) -> None:
    # Three-point velocities err by O(h) beside a kink, where the acceleration jumps, and by a
    # large O(h^2) inside a short event: 7.1e-2 (chain, coupled) and 4.3e-2 (paper, rayleigh) of
    # max |v| on four elements per crossing. Under a ground input with kinks, linear elements take
    # the flux of their element equations instead (the coupled core's derivatives="flux"; the
    # modes' in _Forcing.flux_at_kinks), O(h^2) with the load's exact moments: measured against
    # order 3 with nodes on the edges, each decoupling against its own equations.
    model = getattr(tf.SuspensionModel, name)()
    d = model.n_dof
    kw: dict[str, Any] = {"initial": (np.zeros(d), np.zeros(d)), "ground": _SHORT_BUMP, "decoupling": decoupling}
    t = np.linspace(0.0, _KINK_T, 12_001)
    ref = tf.forced_response(model, nodes=np.unique(np.concatenate([t, _SHORT_BUMP.kinks(0.0, _KINK_T)])), order=3, **kw)
    scale = float(np.max(np.abs(ref.v)))

    def error(n: int, **extra: Any) -> float:
        r = tf.forced_response(model, (0.0, _KINK_T), n, **kw, **extra)
        assert r.v is not None
        return float(np.max(np.abs(r.v - ref.v[_shared_nodes(ref.t, r.t)]))) / scale

    e1, e2 = error(1200), error(2400)
    assert np.log2(e1 / e2) > 1.5, (e1, e2)  # O(h^2)
    assert e1 < 0.1 * error(1200, derivatives="central"), e1  # the three-point values, asked for by name


def test_the_flux_of_linear_elements_is_taken_only_under_kinks_and_keeps_a_given_velocity() -> None:
    model = tf.SuspensionModel.paper()
    v0 = np.array([0.3, -0.2])
    kw: dict[str, Any] = {"initial": (np.zeros(2), v0)}
    # coupled: the core's flux, bit for bit; without kinks the three-point values
    default = tf.forced_response(model, (0.0, 1.0), 600, ground=_SHORT_BUMP, decoupling="coupled", **kw)
    flux = tf.forced_response(model, (0.0, 1.0), 600, ground=_SHORT_BUMP, decoupling="coupled", derivatives="flux", **kw)
    np.testing.assert_array_equal(default.v, flux.v)
    np.testing.assert_array_equal(default.a, flux.a)
    smooth = tf.Road.harmonic(0.01, 1.0, speed=3.0)
    for decoupling in ("coupled", "rayleigh"):
        plain = tf.forced_response(model, (0.0, 1.0), 600, ground=smooth, decoupling=decoupling, **kw)
        central = tf.forced_response(model, (0.0, 1.0), 600, ground=smooth, decoupling=decoupling, derivatives="central", **kw)
        np.testing.assert_array_equal(plain.v, central.v)
    # the modes: the given velocity at t1 stays, and the flux changes the rest
    modal = tf.forced_response(model, (0.0, 1.0), 600, ground=_SHORT_BUMP, **kw)
    central = tf.forced_response(model, (0.0, 1.0), 600, ground=_SHORT_BUMP, derivatives="central", **kw)
    assert modal.v is not None and central.v is not None
    np.testing.assert_allclose(modal.v[0], v0, rtol=1e-15, atol=0.0)
    assert np.max(np.abs(modal.v[1:] - central.v[1:])) > 0.0


class _StepForce:
    """A force of 100 N on coordinate 0 from t = 0.3172 s on (a jump), with its kink when
    ``kinks`` (the callable form of ``load=`` that says where it jumps)."""

    at = 0.3172

    def __init__(self, kinks: bool) -> None:
        if kinks:
            self.kinks = lambda t1, t2: np.array([self.at]) if t1 < self.at < t2 else np.zeros(0)

    def __call__(self, t: np.ndarray) -> np.ndarray:
        out = np.zeros((t.size, 2))
        out[:, 0] = np.where(t > self.at, 100.0, 0.0)
        return out


def test_a_load_that_gives_its_kinks_is_integrated_exactly_across_them() -> None:
    # A jump of the force inside an element: the Gauss rule across it errs by O(h) there, which
    # the nodes inherit at every order; with kinks() the element's moments are exact and order 3
    # converges as O(h^5) (test_a_bumps_edges_inside_elements_keep_the_order_of_the_elements).
    # Against the same force with a node on its jump, where the Gauss rule is exact.
    model = tf.SuspensionModel.paper()
    kw: dict[str, Any] = {"initial": REST2, "decoupling": "coupled", "order": 3}
    t = np.linspace(0.0, 1.0, 6001)
    ref = tf.forced_response(model, nodes=np.unique(np.append(t, _StepForce.at)), load=_StepForce(False), **kw)
    errors = {}
    for kinks in (True, False):
        errors[kinks] = [
            float(np.max(np.abs(r.x - ref.x[_shared_nodes(ref.t, r.t)])))
            for r in (tf.forced_response(model, (0.0, 1.0), n, load=_StepForce(kinks), **kw) for n in (200, 400))
        ]
    assert np.log2(errors[True][0] / errors[True][1]) > 4.5, errors
    assert np.log2(errors[False][0] / errors[False][1]) < 1.5, errors  # the Gauss rule's O(h)
    with pytest.raises(ValueError, match=r"^load\.kinks: entry 0 is not finite"):
        bad = _StepForce(False)
        bad.kinks = lambda t1, t2: [float("inf")]  # type: ignore[attr-defined]
        tf.forced_response(model, (0.0, 1.0), 100, load=bad, **kw)


def test_a_bump_between_two_nodes_is_taken_in_whole_by_x_and_v_and_sampled_by_a() -> None:
    # Road.check_mesh's warning says it: a 2 ms bump between the nodes of 5 ms elements (before
    # its kinks were integrated, the elements did not see it at all). Coupled, degree 3, against
    # 20,000 elements with nodes on the edges: x, v and a at the nodes within the package's target
    # error of a resolved run, 1e-3 of their largest values (measured 1.2e-6, 6.2e-7, 8.5e-8;
    # before, the bump was not seen at all), but no node is on the bump, where the peak of a is
    # (8 % of it seen).
    model = tf.SuspensionModel.quarter_car()
    road = tf.Road.bump(5.003, 0.02, 0.03, speed=10.0)
    kw: dict[str, Any] = {"initial": REST2, "ground": road, "decoupling": "coupled", "order": 3}
    t = np.linspace(0.0, 1.0, 20_001)
    edges = road.kinks(0.0, 1.0)
    edges = edges[np.min(np.abs(edges[:, None] - t[None, :]), axis=1) > 1e-9]
    ref = tf.forced_response(model, nodes=np.unique(np.concatenate([t, edges])), **kw)
    r = tf.forced_response(model, (0.0, 1.0), 200, **kw)
    at = _shared_nodes(ref.t, r.t)
    assert r.v is not None and r.a is not None and ref.v is not None and ref.a is not None
    for got, want in ((r.x, ref.x), (r.v, ref.v), (r.a, ref.a)):
        assert np.max(np.abs(got - want[at])) < tf.diagnostics.TARGET_ERROR * np.max(np.abs(want))
    assert np.max(np.abs(r.a)) < 0.1 * np.max(np.abs(ref.a))
