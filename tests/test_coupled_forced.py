"""Loads, elements of order 2 and 3, and non-uniform meshes on the coupled path, against exact
references: the matrix exponential of the state matrix augmented by the harmonic input (exact at
any time), python-control and SciPy's first-order-hold propagation of a random road input, and the
results of the free coupled solve before these features existed (tests/data, written by
tests/data/make_coupled_free_reference.py at commit 0b759ce).

Error model for the tolerances: Galerkin elements of degree p have nodal error
``C (omega h)^(2p)`` relative; convergence is checked by fitted slopes of log(error) against
log(h), within 0.4 of 2p.
"""

from __future__ import annotations

import pathlib
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest
import scipy.linalg
import scipy.signal
import tractor_fem as tf
from tractor_fem.galerkin import gauss_times, node_times

DATA = pathlib.Path(__file__).parent / "data" / "coupled_free_reference.npz"
PAPER = tf.SuspensionModel.paper()
EPS = np.finfo(float).eps


def chain5() -> tf.SuspensionModel:
    return tf.SuspensionModel.chain(
        [300.0, 120.0, 40.0, 80.0, 500.0],
        [8e3, 2e4, 5e3, 9e3],
        [60.0, 30.0, 10.0, 40.0],
        [2e5, 0, 0, 0, 1e5],
        [300.0, 0, 0, 0, 100.0],
    )


# ---- defaults unchanged ---------------------------------------------------------------------


def reference_cases() -> list[tuple[str, tf.SuspensionModel, dict[str, object]]]:
    cases: list[tuple[str, tf.SuspensionModel, dict[str, object]]] = []
    for name, model in (("paper", PAPER), ("chain", chain5())):
        d = model.n_dof
        x0 = 0.01 * np.arange(1, d + 1)
        v0 = -0.02 * np.ones(d)
        cases.append((name, model, {"initial": (x0, v0)}))
        for meth in ("auto", "block_thomas", "sparse_lu"):
            cases.append((f"{name}_{meth}", model, {"boundary": (x0, -0.5 * x0), "method": meth}))
    return cases


def _central_uniform(model: tf.SuspensionModel, x: np.ndarray, h: float, kw: dict[str, object]) -> dict[str, np.ndarray]:
    """Three-point velocities on the uniform step ``h`` (one-sided second order at the ends, the
    given rate at t1 of an initial value problem) and the accelerations of the free equation."""
    v = np.empty_like(x)
    v[1:-1] = (x[2:] - x[:-2]) * (0.5 / h)
    v[0] = (4.0 * x[1] - 3.0 * x[0] - x[2]) * (0.5 / h)
    v[-1] = (3.0 * x[-1] - 4.0 * x[-2] + x[-3]) * (0.5 / h)
    if "initial" in kw:
        v[0] = kw["initial"][1]  # type: ignore[index]
    a = np.linalg.solve(model.mass, -(model.damping @ v.T + model.stiffness @ x.T)).T
    return {"v": v, "a": a}


@pytest.mark.parametrize("deriv", ["central", "forward", "none"])
def test_defaults_reproduce_the_free_solve_before_loads(deriv: str) -> None:
    ref = np.load(DATA)
    for key, model, kw in reference_cases():
        s = tf.solve_coupled(model, t_span=(0.0, 3.0), n_elements=250, derivatives=deriv, warn=False, **kw)  # type: ignore[arg-type]
        # Displacements and residuals: bit for bit.
        np.testing.assert_array_equal(s.x, ref[f"{key}_{deriv}_x"], err_msg=key)
        np.testing.assert_array_equal(np.array([s.scaled_residual]), ref[f"{key}_{deriv}_res"], err_msg=key)
        if deriv == "none":
            assert s.v is None and s.a is None
            continue
        assert s.v is not None and s.a is not None
        # Velocities and accelerations are recovered in Rust. Forward differences: the formulas
        # of the stored reference, to a few rounding units of their size. Central differences on
        # this uniform mesh: three-point formulas on the step h itself (the reference took
        # differences of rounded node times), checked against that formula written here on the
        # reference displacements, and a = M^-1 (-B v - K x).
        wants = {"v": ref[f"{key}_{deriv}_v"], "a": ref[f"{key}_{deriv}_a"]}
        if deriv == "central":
            wants = _central_uniform(model, ref[f"{key}_{deriv}_x"], 3.0 / 250, kw)
        if deriv == "forward":
            # The stored reference ends its accelerations on a[-2] = (v[-1] - v[-2]) / h = 0 (v[-1]
            # is a copy of v[-2]), twice; like the modal path they now repeat the last difference
            # of two true velocities.
            want_a = ref[f"{key}_{deriv}_a"].copy()
            assert np.all(want_a[-2:] == 0.0), key
            want_a[-2:] = want_a[-3]
            wants["a"] = want_a
        for name, got in (("v", s.v), ("a", s.a)):
            want = wants[name]
            tol = 64 * EPS * float(np.max(np.abs(want)))
            assert float(np.max(np.abs(got - want))) <= tol, (key, name)
    b = tf.solve_coupled_batch(
        PAPER, t_span=(0.0, 2.0), n_elements=500, initial=(np.array([[0.01, 0.0], [0.0, 0.02]]), np.zeros((2, 2)))
    )
    np.testing.assert_array_equal(b.x, ref["batch_x"])


# ---- exact references -----------------------------------------------------------------------


def harmonic_reference(
    model: tf.SuspensionModel, t: npt.NDArray[np.float64], amp: float, w: float, *, rates: bool = False
) -> npt.NDArray[np.float64]:
    """Exact x(t) from rest under the ground input z = amp sin(w t) acting as the load
    K r z + B r z' (r = ones): the state (x, x', z, z'/w) is linear and time-invariant, so
    x(t) = [expm(A t) s0]_x exactly."""
    d = model.n_dof
    mi = np.linalg.inv(model.mass)
    r = np.ones(d)
    a = np.zeros((2 * d + 2, 2 * d + 2))
    a[:d, d : 2 * d] = np.eye(d)
    a[d : 2 * d, :d] = -mi @ model.stiffness
    a[d : 2 * d, d : 2 * d] = -mi @ model.damping
    a[d : 2 * d, 2 * d] = mi @ model.stiffness @ r
    a[d : 2 * d, 2 * d + 1] = w * (mi @ model.damping @ r)
    a[2 * d, 2 * d + 1] = w
    a[2 * d + 1, 2 * d] = -w
    s0 = np.zeros(2 * d + 2)
    s0[2 * d + 1] = amp  # z'(0) / w = amp
    part = slice(d, 2 * d) if rates else slice(0, d)
    return np.array([(scipy.linalg.expm(a * ti) @ s0)[part] for ti in t])


def harmonic_load(model: tf.SuspensionModel, amp: float, w: float):  # type: ignore[no-untyped-def]
    kr = model.stiffness @ np.ones(model.n_dof)
    br = model.damping @ np.ones(model.n_dof)

    def f(t: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        out: npt.NDArray[np.float64] = np.outer(amp * np.sin(w * t), kr) + np.outer(amp * w * np.cos(w * t), br)
        return out

    return f


def slope(hs: list[float], errs: list[float]) -> float:
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


T_END = 3.0
AMP, W = 0.02, 9.0


@pytest.mark.filterwarnings("ignore::tractor_fem.errors.CoarseMeshWarning")  # coarse meshes on purpose
@pytest.mark.parametrize(
    ("order", "counts"),
    [(1, [200, 400, 800]), (2, [40, 80, 160]), (3, [20, 40, 80])],
)
def test_forced_harmonic_convergence_orders(order: int, counts: list[int]) -> None:
    f = harmonic_load(PAPER, AMP, W)
    errs, hs = [], []
    for n in counts:
        s = tf.solve_coupled(PAPER, t_span=(0.0, T_END), n_elements=n, initial=([0, 0], [0, 0]), load=f, order=order)
        ref = harmonic_reference(PAPER, s.t, AMP, W)
        errs.append(float(np.max(np.abs(s.x - ref)) / np.max(np.abs(ref))))
        hs.append(T_END / n)
    p = slope(hs, errs)
    assert abs(p - 2 * order) < 0.4, (errs, p)
    # The finest mesh: the phase error accumulates, C (omega h)^(2p) per radian with C < 1.
    assert errs[-1] < W * T_END * (W * hs[-1]) ** (2 * order), errs


@pytest.mark.parametrize("order", [2, 3])
def test_boundary_solvers_with_load_give_the_initial_value_solution(order: int) -> None:
    f = harmonic_load(PAPER, AMP, W)
    n = 300
    ivp = tf.solve_coupled(PAPER, t_span=(0.0, T_END), n_elements=n, initial=([0.01, 0], [0, 0.1]), load=f, order=order)
    scale = float(np.max(np.abs(ivp.x)))
    for method in ("shooting", "block_thomas", "sparse_lu"):
        bvp = tf.solve_coupled(
            PAPER, t_span=(0.0, T_END), n_elements=n, boundary=([0.01, 0], ivp.x[-1]), load=f, order=order, method=method
        )
        # Two solves of one discrete system: rounding, amplified by the conditioning of the
        # standard form (eps / (omega h)^2 ~ 1e-12) for the two standard-form solvers.
        assert float(np.max(np.abs(bvp.x - ivp.x))) < 1e-10 * scale, method
        assert bvp.scaled_residual < 100.0, (method, bvp.scaled_residual)
        # Flux velocities of the two-point problem recover x'(t1) of the initial value problem.
        assert bvp.v is not None and ivp.v is not None
        assert float(np.max(np.abs(bvp.v - ivp.v))) < 1e-8 * float(np.max(np.abs(ivp.v)))


@pytest.mark.parametrize("order", [2, 3])
def test_flux_velocity_and_equation_acceleration_converge(order: int) -> None:
    f = harmonic_load(PAPER, AMP, W)
    errs, hs = [], []
    for n in (40, 80, 160):
        s = tf.solve_coupled(PAPER, t_span=(0.0, T_END), n_elements=n, initial=([0, 0], [0, 0]), load=f, order=order)
        ref_v = harmonic_reference(PAPER, s.t, AMP, W, rates=True)
        assert s.v is not None and s.a is not None
        errs.append(float(np.max(np.abs(s.v - ref_v)) / np.max(np.abs(ref_v))))
        hs.append(T_END / n)
        res = PAPER.mass @ s.a.T + PAPER.damping @ s.v.T + PAPER.stiffness @ s.x.T - f(s.t).T
        # The equation of motion holds at the nodes to rounding.
        assert float(np.max(np.abs(res))) < 1e-9 * float(np.max(np.abs(f(s.t))))
    assert errs[-1] < W * T_END * (W * hs[-1]) ** (2 * order), errs
    assert abs(slope(hs, errs) - 2 * order) < 0.5, errs


def test_callable_and_nodal_load_agree_to_interpolation_error() -> None:
    f = harmonic_load(PAPER, AMP, W)
    diffs, hs = [], []
    for n in (200, 400, 800):
        t = np.linspace(0.0, T_END, n + 1)
        a = tf.solve_coupled(PAPER, t_span=(0.0, T_END), n_elements=n, initial=([0, 0], [0, 0]), load=f, order=3)
        b = tf.solve_coupled(PAPER, t_span=(0.0, T_END), n_elements=n, initial=([0, 0], [0, 0]), load=f(a.t), order=3)
        diffs.append(float(np.max(np.abs(a.x - b.x)) / np.max(np.abs(a.x))))
        hs.append(T_END / n)
        assert t.size == a.t.size
    # Linear interpolation of the load: error h^2/8 max|f''| / max|f| = (W h)^2 / 8 in the
    # load, at most that (times the dynamic gain, < 10 here) in the response; order 2 in h.
    assert abs(slope(hs, diffs) - 2.0) < 0.3, diffs
    assert diffs[-1] < 10 * (W * hs[-1]) ** 2 / 8, diffs


def test_linear_load_callable_and_nodal_agree_to_rounding() -> None:
    def f(t: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        return np.stack([100.0 + 50.0 * t, -30.0 * t], axis=1)

    for order in (1, 2, 3):
        a = tf.solve_coupled(PAPER, t_span=(0.0, 2.0), n_elements=500, initial=([0.01, 0], [0, 0]), load=f, order=order)
        b = tf.solve_coupled(PAPER, t_span=(0.0, 2.0), n_elements=500, initial=([0.01, 0], [0, 0]), load=f(a.t), order=order)
        assert float(np.max(np.abs(a.x - b.x))) < 1e-12 * float(np.max(np.abs(a.x))), order


def test_gauss_times() -> None:
    t = np.array([0.0, 1.0, 3.0])
    g = gauss_times(t, 1).reshape(-1)
    np.testing.assert_allclose(g, [0.5 - 0.5 / np.sqrt(3), 0.5 + 0.5 / np.sqrt(3), 2 - 1 / np.sqrt(3), 2 + 1 / np.sqrt(3)])


# ---- non-uniform meshes ---------------------------------------------------------------------


@pytest.mark.filterwarnings("ignore::tractor_fem.errors.CoarseMeshWarning")  # coarse meshes on purpose
@pytest.mark.parametrize("order", [1, 2, 3])
def test_nodes_uniform_equal_the_uniform_mesh(order: int) -> None:
    f = harmonic_load(PAPER, AMP, W)
    a = tf.solve_coupled(PAPER, t_span=(0.0, T_END), n_elements=120, initial=([0.01, 0], [0, 0]), load=f, order=order)
    b = tf.solve_coupled(PAPER, nodes=a.t, initial=([0.01, 0], [0, 0]), load=f, order=order)
    # The same discrete system, assembled per row instead of once: rounding only.
    assert float(np.max(np.abs(a.x - b.x))) < 1e-12 * float(np.max(np.abs(a.x)))


@pytest.mark.filterwarnings("ignore::tractor_fem.errors.CoarseMeshWarning")  # coarse meshes on purpose
@pytest.mark.parametrize("order", [1, 2, 3])
def test_non_uniform_nodes_as_accurate_as_uniform_of_same_h_max(order: int) -> None:
    f = harmonic_load(PAPER, AMP, W)
    rng = np.random.default_rng(7)
    n = {1: 400, 2: 60, 3: 30}[order]
    h_max = T_END / n
    # Elements between h_max / 2 and h_max, in random order.
    lengths = rng.uniform(0.5, 1.0, size=4 * n) * h_max
    lengths = lengths[: int(np.searchsorted(np.cumsum(lengths), T_END)) + 1]
    lengths[-1] = T_END - lengths[:-1].sum()
    assert 0 < lengths[-1] <= h_max
    nodes = np.concatenate([[0.0], np.cumsum(lengths)])
    nodes[-1] = T_END
    for kind in ("initial", "boundary"):
        cond = {"initial": ([0.0, 0.0], [0.0, 0.0])} if kind == "initial" else {"boundary": ([0.0, 0.0], [0.0, 0.0])}
        nu = tf.solve_coupled(PAPER, nodes=nodes, load=f, order=order, **cond)  # type: ignore[arg-type]
        un = tf.solve_coupled(PAPER, t_span=(0.0, T_END), n_elements=n, load=f, order=order, **cond)  # type: ignore[arg-type]
        if kind == "initial":
            ref_nu = harmonic_reference(PAPER, nu.t, AMP, W)
            ref_un = harmonic_reference(PAPER, un.t, AMP, W)
            e_nu = float(np.max(np.abs(nu.x - ref_nu)))
            e_un = float(np.max(np.abs(un.x - ref_un)))
            assert e_nu <= 1.2 * e_un, (e_nu, e_un)
        else:
            bt = tf.solve_coupled(PAPER, nodes=nodes, load=f, order=order, method="sparse_lu", **cond)  # type: ignore[arg-type]
            assert float(np.max(np.abs(nu.x - bt.x))) < 1e-10 * float(np.max(np.abs(nu.x)))


# ---- random road input against python-control and SciPy ------------------------------------


def iso8608_like(t: npt.NDArray[np.float64], speed: float, seed: int) -> npt.NDArray[np.float64]:
    """A class-D ISO 8608 profile (G_d(n0) = 1024e-6 m^3 at n0 = 0.1 cycles/m, waviness 2) by
    harmonic superposition with random phases, seen at ``speed`` (m/s): z(t) in m."""
    rng = np.random.default_rng(seed)
    n = np.linspace(0.02, 2.0, 200)  # cycles/m
    dn = n[1] - n[0]
    amp = np.sqrt(2.0 * 1024e-6 * (n / 0.1) ** -2.0 * dn)
    phase = rng.uniform(0, 2 * np.pi, n.size)
    out: npt.NDArray[np.float64] = np.cos(2 * np.pi * np.outer(speed * t, n) + phase) @ amp
    return out


def ground_state_space(model: tf.SuspensionModel) -> scipy.signal.StateSpace:
    """x'' = M^-1 (-K x - B x' + K r z + B r z') as a state space with input z: states
    (x, x' - M^-1 B r z), which absorbs z'."""
    d = model.n_dof
    mi = np.linalg.inv(model.mass)
    r = np.ones(d)
    a = np.block([[np.zeros((d, d)), np.eye(d)], [-mi @ model.stiffness, -mi @ model.damping]])
    g = mi @ model.damping @ r
    b = np.concatenate([g, mi @ (model.stiffness @ r) - mi @ model.damping @ g])[:, None]
    c = np.hstack([np.eye(d), np.zeros((d, d))])
    return scipy.signal.StateSpace(a, b, c, np.zeros((d, 1)))


def road_load(model: tf.SuspensionModel, t: npt.NDArray[np.float64], z: npt.NDArray[np.float64]):  # type: ignore[no-untyped-def]
    """K r z + B r z' of the piecewise-linear interpolant of z on t (z' is constant on each
    element, so the callable is evaluated only inside the elements, at the Gauss points)."""
    kr = model.stiffness @ np.ones(model.n_dof)
    br = model.damping @ np.ones(model.n_dof)
    slope_z = np.diff(z) / np.diff(t)

    def f(tt: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        e = np.clip(np.searchsorted(t, tt, side="right") - 1, 0, t.size - 2)
        out: npt.NDArray[np.float64] = np.outer(np.interp(tt, t, z), kr) + np.outer(slope_z[e], br)
        return out

    return f


ROAD_SPEED = 10.0 / 3.6  # m/s
ROAD_T = 60.0
ROAD_N = 12_000  # elements of order 3: h = 5 ms, (omega h)^6 ~ 1e-10 for the body and wheel modes


def test_random_road_matches_control_and_lsim() -> None:
    control = pytest.importorskip("control")
    t = node_times(0.0, ROAD_T, ROAD_N)  # the solver's node times, given to the peers too
    z = iso8608_like(t, ROAD_SPEED, seed=3)
    sol = tf.solve_coupled(
        PAPER, t_span=(0.0, ROAD_T), n_elements=ROAD_N, initial=([0, 0], [0, 0]), load=road_load(PAPER, t, z), order=3
    )
    np.testing.assert_array_equal(sol.t, t)
    ss = ground_state_space(PAPER)
    # At rest: x(0) = 0, x'(0) = 0, so the second state starts at -M^-1 B r z(0).
    x0 = np.concatenate([np.zeros(2), -ss.B[:2, 0] * z[0]])
    ctrl = control.forced_response(control.ss(ss.A, ss.B, ss.C, ss.D), T=t, U=z, X0=x0).outputs.T
    _, y_lsim, _ = scipy.signal.lsim(ss, z, t, X0=x0)
    scale = float(np.max(np.abs(ctrl)))
    assert float(np.max(np.abs(sol.x - ctrl))) < 1e-8 * scale
    assert float(np.max(np.abs(sol.x - y_lsim))) < 1e-8 * scale


# ---- bad input ------------------------------------------------------------------------------


def one_line(exc: pytest.ExceptionInfo[BaseException]) -> str:
    msg = str(exc.value)
    assert "\n" not in msg
    return msg


def test_bad_loads_are_one_line_errors_naming_load() -> None:
    kw = {"initial": ([0, 0], [0, 0])}
    with pytest.raises(ValueError, match="^load: expected shape \\(11, 2\\)") as e:
        tf.solve_coupled(PAPER, t_span=(0, 1), n_elements=10, load=np.zeros((10, 2)), **kw)  # type: ignore[arg-type]
    one_line(e)
    bad = np.zeros((11, 2))
    for v in (np.nan, np.inf):
        bad[4, 1] = v
        with pytest.raises(ValueError, match="^load: value at t = 0.4 s, coordinate 1 is not finite") as e:
            tf.solve_coupled(PAPER, t_span=(0, 1), n_elements=10, load=bad, **kw)  # type: ignore[arg-type]
        one_line(e)
    with pytest.raises(TypeError, match="^load:"):
        tf.solve_coupled(PAPER, t_span=(0, 1), n_elements=10, load="road", **kw)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="^load:"):
        tf.solve_coupled(PAPER, t_span=(0, 1), n_elements=10, load=np.zeros((11, 2), dtype=complex), **kw)  # type: ignore[arg-type]

    def raises(t: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        raise RuntimeError("sensor file missing")

    with pytest.raises(ValueError, match="^load: the callable raised RuntimeError: sensor file missing") as e:
        tf.solve_coupled(PAPER, t_span=(0, 1), n_elements=10, load=raises, **kw)  # type: ignore[arg-type]
    assert isinstance(e.value.__cause__, RuntimeError)
    one_line(e)
    with pytest.raises(ValueError, match="^load: the callable returned shape \\(20,\\) for 20 times, expected \\(20, 2\\)"):
        tf.solve_coupled(PAPER, t_span=(0, 1), n_elements=10, load=lambda t: np.sin(t), **kw)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="^load: the callable returned a non-finite value"):
        tf.solve_coupled(
            PAPER, t_span=(0, 1), n_elements=10, load=lambda t: np.stack([np.where(t > 0.5, np.inf, t), t], axis=1), **kw
        )  # type: ignore[arg-type]


def test_input_load_one_array_per_input_equals_the_inputs_side_by_side() -> None:
    """An :class:`InputLoad` whose Gauss-point inputs come one array per input gives bit for
    bit what the same inputs side by side (``(n, q, w)``) give: the core reads the same values."""
    n, order = 400, 3
    t = np.linspace(0.0, 4.0, n + 1)
    tg = gauss_times(t, order)
    u = np.stack([0.01 * np.sin(3.0 * tg), 0.03 * np.cos(3.0 * tg)], axis=2)  # (n, q, 2): z, z'
    weights = np.stack([PAPER.stiffness @ np.ones(2), PAPER.damping @ np.ones(2)], axis=1)
    nodal = np.outer(0.01 * np.sin(3.0 * t), weights[:, 0]) + np.outer(0.03 * np.cos(3.0 * t), weights[:, 1])
    kw = {"t_span": (0.0, 4.0), "n_elements": n, "initial": ([0, 0], [0, 0]), "order": order}
    side = tf.solve_coupled(PAPER, load=tf.coupled.InputLoad(weights=weights, gauss=u, nodal=nodal), **kw)  # type: ignore[arg-type]
    planes = [np.ascontiguousarray(u[:, :, 0]), np.ascontiguousarray(u[:, :, 1]).reshape(-1)]
    apart = tf.solve_coupled(PAPER, load=tf.coupled.InputLoad(weights=weights, gauss=planes, nodal=nodal), **kw)  # type: ignore[arg-type]
    assert float(np.max(np.abs(side.x))) > 1e-4
    for name in ("x", "v", "a"):
        np.testing.assert_array_equal(getattr(side, name), getattr(apart, name), err_msg=name)
    bad_nan = [planes[0].copy(), planes[1].copy()]
    bad_nan[1][9] = np.nan
    cases = [
        ([planes[0]], "^load: InputLoad.gauss: 2 inputs \\(weights columns\\) but 1 arrays$"),
        ([planes[0], planes[1][:-1]], "^load: InputLoad.gauss\\[1\\]: 1600 values expected \\(order=3\\), got 1599$"),
        (bad_nan, "^load: input 1 at Gauss point 1 of element 2 is not finite$"),
    ]
    for gauss, message in cases:
        with pytest.raises(ValueError, match=message):
            tf.solve_coupled(PAPER, load=tf.coupled.InputLoad(weights=weights, gauss=gauss, nodal=nodal), **kw)  # type: ignore[arg-type]
    not_real: list[tuple[Any, Any, str]] = [
        (weights, [planes[0] + 1j, planes[1]], r"^load: InputLoad.gauss\[0\]: expected real numbers, got dtype complex128$"),
        (weights, ["ab", planes[1]], r"^load: InputLoad.gauss\[0\]: expected real numbers, got dtype <U2$"),
        (weights, u.astype(bool), r"^load: InputLoad.gauss: expected real numbers, got dtype bool$"),
        (weights + 0j, planes, r"^load: InputLoad.weights: expected real numbers, got dtype complex128$"),
    ]
    for w, gauss, message in not_real:
        with pytest.raises(TypeError, match=message):
            tf.solve_coupled(PAPER, load=tf.coupled.InputLoad(weights=w, gauss=gauss, nodal=nodal), **kw)  # type: ignore[arg-type]


@pytest.mark.parametrize("n", [400, 70_000])
def test_input_load_nodal_inputs_equal_the_formed_nodal_force(n: int) -> None:
    """``InputLoad.nodal_inputs`` (the inputs at the nodes, the force ``W u`` formed by the
    core) against ``nodal`` (that force formed beforehand): the same displacements and
    velocities bit for bit (neither reads the nodal force), and accelerations within the
    rounding of the two groupings, ``M^-1 (W u)`` and ``(M^-1 W) u``, carried through
    ``(M^-1 f - M^-1 B v) - M^-1 K x``: a few units in the last place of the terms' size,
    ``|M^-1| (|W| |u| + |B| |v| + |K| |x|)`` (measured: 1.7 of them). 70,000 nodes is past the
    recovery's parallel threshold."""
    order = 2
    t = np.linspace(0.0, 4.0, n + 1)
    tg = gauss_times(t, order)
    planes = [0.01 * np.sin(3.0 * tg).reshape(-1), 0.03 * np.cos(3.0 * tg).reshape(-1)]
    u = [0.01 * np.sin(3.0 * t), 0.03 * np.cos(3.0 * t)]
    weights = np.stack([PAPER.stiffness @ np.ones(2), PAPER.damping @ np.ones(2)], axis=1)
    nodal = np.outer(u[0], weights[:, 0]) + np.outer(u[1], weights[:, 1])
    kw = {"t_span": (0.0, 4.0), "n_elements": n, "initial": ([0.01, 0], [0, 0]), "order": order}
    formed = tf.solve_coupled(PAPER, load=tf.coupled.InputLoad(weights=weights, gauss=planes, nodal=nodal), **kw)  # type: ignore[arg-type]
    inputs = tf.solve_coupled(PAPER, load=tf.coupled.InputLoad(weights=weights, gauss=planes, nodal_inputs=u), **kw)  # type: ignore[arg-type]
    np.testing.assert_array_equal(formed.x, inputs.x)
    np.testing.assert_array_equal(formed.v, inputs.v)
    assert formed.a is not None and inputs.a is not None
    terms = (
        np.abs(weights) @ np.abs(np.stack(u))
        + np.abs(PAPER.damping) @ np.abs(formed.v.T)
        + np.abs(PAPER.stiffness) @ np.abs(formed.x.T)
    )
    size = np.abs(np.linalg.inv(PAPER.mass)) @ terms
    err = np.abs(formed.a - inputs.a).T
    assert np.all(err <= 4 * np.finfo(float).eps * size), float(np.max(err / size))
    assert float(np.max(err)) > 0.0 or n < 1000  # the two groupings do round differently
    bad = [u[0], u[1].copy()]
    bad[1][9] = np.inf
    cases = [
        ({"nodal": nodal, "nodal_inputs": u}, ValueError, "^load: InputLoad takes nodal or nodal_inputs, not both$"),
        ({"nodal_inputs": u[:1]}, ValueError, "^load: InputLoad.nodal_inputs: 2 inputs \\(weights columns\\) but 1 arrays$"),
        (
            {"nodal_inputs": [u[0], u[1][:-1]]},
            ValueError,
            f"^load: InputLoad.nodal_inputs\\[1\\]: {n + 1} values expected \\(one per node\\), got shape \\({n},\\)$",
        ),
        ({"nodal_inputs": np.stack(u)}, TypeError, "^load: InputLoad.nodal_inputs must be a sequence of 2 arrays"),
        ({"nodal_inputs": "zz"}, TypeError, "^load: InputLoad.nodal_inputs must be a sequence of 2 arrays"),
        (
            {"nodal_inputs": [u[0], u[1] > 0]},
            TypeError,
            "^load: InputLoad.nodal_inputs\\[1\\]: expected real numbers, got dtype bool$",
        ),
        (
            {"nodal_inputs": [u[0], u[1] + 0j]},
            TypeError,
            "^load: InputLoad.nodal_inputs\\[1\\]: expected real numbers, got dtype complex128$",
        ),
        (
            {"nodal_inputs": [u[0], u[1][:, None]]},
            ValueError,
            "^load: InputLoad.nodal_inputs\\[1\\]: .* values expected \\(one per node\\), got shape",
        ),
        ({"nodal_inputs": bad}, ValueError, "^load: input 1 at node 9 is not finite$"),
        ({"nodal_inputs": bad, "derivatives": "none"}, ValueError, "^load: input 1 at node 9 is not finite$"),
        ({"nodal_inputs": bad, "derivatives": "forward"}, ValueError, "^load: input 1 at node 9 is not finite$"),
    ]
    for extra, kind, message in cases:
        options = {k: v for k, v in extra.items() if k == "derivatives"}
        fields = {k: v for k, v in extra.items() if k != "derivatives"}
        with pytest.raises(kind, match=message):
            tf.solve_coupled(PAPER, load=tf.coupled.InputLoad(weights=weights, gauss=planes, **fields), **kw, **options)  # type: ignore[arg-type]


def test_bad_order_and_nodes() -> None:
    kw = {"initial": ([0, 0], [0, 0])}
    with pytest.raises(ValueError, match="^order: must be 1, 2 or 3"):
        tf.solve_coupled(PAPER, t_span=(0, 1), n_elements=10, order=4, **kw)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="^nodes: must be strictly increasing"):
        tf.solve_coupled(PAPER, nodes=[0.0, 0.5, 0.5, 1.0], **kw)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="^n_elements: 5 does not match"):
        tf.solve_coupled(PAPER, n_elements=5, nodes=[0.0, 0.5, 1.0], **kw)  # type: ignore[arg-type]


class _RefilledLoad:
    """``f(t)`` returned in one buffer that every call fills again (with ``kinks``: a jump of
    the force at ``at`` that it names), ``d`` columns, or one value per time when ``d`` is 0."""

    at = 2.3172

    def __init__(self, d: int, kinks: bool = False) -> None:
        self.buf = np.empty((10**5, d)) if d else np.empty(10**5)
        self.d = d
        if kinks:
            self.kinks = lambda t1, t2: np.array([self.at])

    @classmethod
    def values(cls, t: np.ndarray) -> np.ndarray:
        return np.sin(3.0 * t) + np.where(t > cls.at, 1.0, 0.0)

    def __call__(self, t: np.ndarray) -> np.ndarray:
        v = self.values(t)
        if self.d:
            self.buf[: t.size] = np.stack([v] + [0.0 * v] * (self.d - 1), axis=1)
        else:
            self.buf[: t.size] = v
        return self.buf[: t.size]


@pytest.mark.filterwarnings("ignore::tractor_fem.errors.CoarseMeshWarning")  # equal runs compared, not an error
def test_a_load_callable_that_refills_one_buffer_is_read_as_a_fresh_one_by_both_solvers() -> None:
    # The nodal values were views of the buffer that the Gauss-point call filled again: solve_modal's
    # eta'' was off by 1.77 (max |eta| 0.44), solve_coupled's a by 1.0e-2 beside max |a| 9.7e-3.
    model = tf.SuspensionModel.paper()
    fresh2 = lambda t: np.stack([_RefilledLoad.values(t), 0.0 * t], axis=1)
    kw: dict[str, Any] = {"t_span": (0.0, 5.0), "n_elements": 500}
    a = tf.solve_coupled(model, initial=(np.zeros(2), np.zeros(2)), load=fresh2, **kw)
    b = tf.solve_coupled(model, initial=(np.zeros(2), np.zeros(2)), load=_RefilledLoad(2), **kw)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.a, b.a)
    m1 = tf.solve_modal(omega2=4.0, damping=0.1, initial=(0.0, 0.0), load=_RefilledLoad.values, **kw)
    m2 = tf.solve_modal(omega2=4.0, damping=0.1, initial=(0.0, 0.0), load=_RefilledLoad(0), **kw)
    np.testing.assert_array_equal(m1.eta, m2.eta)
    np.testing.assert_array_equal(m1.eta_ddot, m2.eta_ddot)


@pytest.mark.filterwarnings("ignore::tractor_fem.errors.CoarseMeshWarning")  # coarse meshes of a convergence fit
@pytest.mark.parametrize("solver", ["modal", "coupled"])
def test_the_solvers_integrate_a_load_callable_exactly_across_the_kinks_it_gives(solver: str) -> None:
    # As forced_response does (tests/test_forced.py): order 3 across the jump of the force converges
    # as O(h^5) with kinks(), as the Gauss rule's O(h) without; against a node on the jump.
    model = tf.SuspensionModel.paper()

    def run(load: Any, **mesh: Any) -> np.ndarray:
        if solver == "coupled":
            return np.asarray(tf.solve_coupled(model, initial=(np.zeros(2), np.zeros(2)), load=load, order=3, **mesh).x)
        return np.asarray(tf.solve_modal(omega2=4.0, damping=0.1, initial=(0.0, 0.0), load=load, order=3, **mesh).eta)

    t = np.linspace(0.0, 5.0, 6001)
    ref = run(_RefilledLoad(2 if solver == "coupled" else 0), nodes=np.unique(np.append(t, _RefilledLoad.at)))
    at = np.searchsorted(np.unique(np.append(t, _RefilledLoad.at)), t - 1e-9)
    errors: dict[bool, list[float]] = {}
    for kinks in (True, False):
        errors[kinks] = []
        for n in (200, 400):
            got = run(_RefilledLoad(2 if solver == "coupled" else 0, kinks=kinks), t_span=(0.0, 5.0), n_elements=n)
            errors[kinks].append(float(np.max(np.abs(got - ref[at[:: 6000 // n]]))))
    assert np.log2(errors[True][0] / errors[True][1]) > 4.5, errors
    assert np.log2(errors[False][0] / errors[False][1]) < 1.5, errors
