"""The coupled (non-decoupled) solve against independent references: DOP853 on the first-order
form, the matrix exponential, and the exact transition matrix for two-point problems.

Error model used for the tolerances: linear time elements have nodal error
``C (omega_max h)^2 max|x|`` with ``C`` about 1/12 times the number of periods in the window
(the phase error accumulates linearly in time); each tolerance below is that bound with the
constants stated, never a fit of today's output.
"""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
import scipy.integrate
import scipy.linalg
import scipy.optimize
import tractor_fem as tf
from tractor_fem.modal import state_matrix


def six_dof() -> tf.SuspensionModel:
    return tf.SuspensionModel.chain(
        [120.0, 300.0, 500.0, 900.0, 350.0, 60.0],
        [8e3, 3e4, 6e4, 9e4, 1.2e5],
        [300.0, 900.0, 500.0, 2e3, 700.0],
        [0, 0, 0, 0, 0, 2.5e5],
        [0, 0, 0, 0, 0, 1e3],
    )


MODELS = {
    "paper2": tf.SuspensionModel.paper,
    "quarter_car": tf.SuspensionModel.quarter_car,
    "chain3": lambda: tf.SuspensionModel.chain([100.0, 400.0, 800.0], [5e3, 4e4], [200.0, 1500.0], [0, 0, 3e5], [0, 0, 800.0]),
    "tractor4": tf.SuspensionModel.tractor_chain,
    "chain6": six_dof,
}


def omega_max(model: tf.SuspensionModel) -> float:
    return float(np.max(np.abs(np.linalg.eigvals(state_matrix(model)))))


def expm_ivp(model, t, x0, v0):
    a = state_matrix(model)
    z0 = np.concatenate([x0, v0])
    h = t[1] - t[0]
    step = scipy.linalg.expm(a * h)
    out = np.empty((t.size, a.shape[0]))
    out[0] = z0
    for i in range(1, t.size):
        out[i] = step @ out[i - 1]
    return out[:, : model.n_dof]


def tolerance(model, t_span, n, scale):
    """(omega_max h)^2 / 12 per radian of phase times the phases in the window, plus a factor 4
    for the superposition of modes and the velocity-to-displacement coupling."""
    w = omega_max(model)
    h = (t_span[1] - t_span[0]) / n
    periods = max(1.0, w * (t_span[1] - t_span[0]))
    return 4.0 * (w * h) ** 2 / 12.0 * periods * scale


@pytest.mark.parametrize("name", ["paper2", "chain3", "chain6"])
def test_ivp_against_dop853_and_expm(name):
    model = MODELS[name]()
    d = model.n_dof
    x0 = 0.01 * np.cos(np.arange(d))
    v0 = 0.05 * np.sin(np.arange(d) + 1.0)
    t_span = (0.0, 2.0)
    n = 40_000
    sol = tf.solve_coupled(model, t_span=t_span, n_elements=n, initial=(x0, v0))
    assert sol.solver == "marching"
    a = state_matrix(model)
    ref = scipy.integrate.solve_ivp(
        lambda _t, z: a @ z,
        t_span,
        np.concatenate([x0, v0]),
        method="DOP853",
        t_eval=sol.t[::400],
        rtol=1e-12,
        atol=1e-14,
    )
    assert ref.success
    scale = np.max(np.abs(sol.x))
    tol = tolerance(model, t_span, n, scale)
    err_dop = np.max(np.abs(sol.x[::400] - ref.y[:d].T))
    assert err_dop < tol, (err_dop, tol)
    err_expm = np.max(np.abs(sol.x - expm_ivp(model, sol.t, x0, v0)))
    assert err_expm < tol, (err_expm, tol)
    # The error is genuinely O(h^2), not far below the bound by accident of a trivial solution.
    assert err_expm > 1e-4 * tol


@pytest.mark.parametrize("name", ["paper2", "chain3", "chain6"])
@pytest.mark.parametrize("method", ["auto", "block_thomas", "sparse_lu"])
def test_bvp_against_exact_transition_matrix(name, method):
    """x'(0) from the exact transition matrix Phi(T) = expm(A T): x(T) = P11 x(0) + P12 x'(0)."""
    model = MODELS[name]()
    d = model.n_dof
    t_span = (0.0, 1.5)
    n = 20_000
    xa = 0.02 * np.cos(np.arange(d) + 0.5)
    xb = -0.01 * np.sin(np.arange(d) + 2.0)
    phi = scipy.linalg.expm(state_matrix(model) * (t_span[1] - t_span[0]))
    v0 = np.linalg.solve(phi[:d, d:], xb - phi[:d, :d] @ xa)
    sol = tf.solve_coupled(model, t_span=t_span, n_elements=n, boundary=(xa, xb), method=method)
    assert (
        sol.solver in {"auto": ("shooting",), "block_thomas": ("block_thomas", "sparse_lu"), "sparse_lu": ("sparse_lu",)}[method]
    )
    exact = expm_ivp(model, sol.t, xa, v0)
    scale = np.max(np.abs(exact))
    # Two-point problems: the same local bound, times 10 for the amplification by the boundary
    # map (the error is pinned to zero at both ends, so it cannot exceed the IVP's bound by much
    # on a window of a few periods), plus the standard-form rounding floor
    # eps M / (K h^2) ~ eps / (w h)^2 relative for the two standard-form solvers.
    w = omega_max(model)
    h = (t_span[1] - t_span[0]) / n
    floor = 0.0 if method == "auto" else 100 * np.finfo(float).eps / (w * h) ** 2 * scale
    tol = 10.0 * tolerance(model, t_span, n, scale) + floor
    err = np.max(np.abs(sol.x - exact))
    assert err < tol, (err, tol)
    np.testing.assert_array_equal(sol.x[0], xa)
    np.testing.assert_array_equal(sol.x[-1], xb)
    assert sol.scaled_residual < 1e3


def test_convergence_order_two():
    model = six_dof()
    d = model.n_dof
    x0 = 0.01 * np.ones(d)
    v0 = np.zeros(d)
    errs, hs = [], []
    for n in (1000, 2000, 4000, 8000, 16000):
        sol = tf.solve_coupled(model, t_span=(0.0, 1.0), n_elements=n, initial=(x0, v0), derivatives="none")
        errs.append(np.max(np.abs(sol.x - expm_ivp(model, sol.t, x0, v0))))
        hs.append(1.0 / n)
    slope = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert 1.9 < slope < 2.1, (slope, errs)


def test_one_dof_equals_scalar_core():
    model = tf.SuspensionModel(2.0, 0.3, 5.0)
    c = tf.solve_coupled(model, t_span=(0.0, 3.0), n_elements=500, boundary=([1.0], [-0.5]))
    s = tf.solve_modal(omega2=2.5, damping=0.15, t_span=(0.0, 3.0), n_elements=500, boundary=(1.0, -0.5))
    np.testing.assert_allclose(c.x[:, 0], s.eta, rtol=0, atol=1e-12)


def test_proportional_damping_all_decouplings_agree():
    base = MODELS["chain3"]()
    b = 0.4 * base.mass + 2e-3 * base.stiffness  # B = a M + b K: classical damping
    model = base.with_damping(b)
    t_span, n = (0.0, 2.0), 20_000
    cmp = tf.compare_decoupling(model, t_span, n, boundary=([0.02, 0.01, 0.0], [0.0, 0.0, 0.0]))
    # Both are the same discretisation of the same equations up to the modal projection, so
    # they agree to the discretisation error (bound as above, relative).
    tol = 10.0 * tolerance(model, t_span, n, 1.0)
    assert cmp.max_difference["diagonal"] < tol, cmp.max_difference
    assert cmp.max_difference["coupled"] == 0.0


def test_paper_model_decouplings_differ_by_the_pinned_amount():
    """For the paper's non-proportional damping the decouplings change the physics. The
    difference from the coupled response is a property of the model (it converges as h -> 0);
    pinned to the n = 320,000 value (docs/coupled.md) with the tolerance of the discretisation
    error at n = 20,000: (w2 h)^2 / 12 per radian times w2 T radians, (7.49 * 2.5e-4)^2 / 12 *
    37.4 = 1.1e-5 relative, doubled."""
    model = tf.SuspensionModel.paper()
    bnd = ([0.05, 0.02], [0.0, 0.0])
    coarse = tf.compare_decoupling(model, (0.0, 5.0), 20_000, boundary=bnd)
    fine = tf.compare_decoupling(model, (0.0, 5.0), 80_000, boundary=bnd)
    for name in ("rayleigh", "diagonal"):
        assert abs(coarse.max_difference[name] - fine.max_difference[name]) < 2.2e-5
    for cmp in (coarse, fine):
        assert cmp.max_difference["diagonal"] == pytest.approx(PINNED_DIAGONAL, abs=2.2e-5)
        assert cmp.max_difference["rayleigh"] == pytest.approx(PINNED_RAYLEIGH, abs=2.2e-5)


def test_compare_decoupling_keeps_to_the_warnings_of_its_thread(monkeypatch):
    # compare_decoupling drops the DecouplingWarning of the decouplings it measures and gives the
    # other warnings again. Two threads held inside its first solve while a third raises its own
    # warnings in its capture: each warning ends where it was raised, and the warnings state is
    # left as found (warnings.catch_warnings, entered to ignore DecouplingWarning, dropped the
    # third thread's too, and its exit put back the capture's router the third had removed).
    import warnings

    from thread_warnings import Hold, overlapping

    model, t_span, n, initial = tf.SuspensionModel.paper(), (0.0, 1.0), 400, ([0.05, 0.02], [0.0, 0.0])
    ref = tf.compare_decoupling(model, t_span, n, initial=initial)
    solve = tf.response.free_response
    hold = Hold(2)

    def held(*args, **kwargs):  # the paper's Rayleigh decoupling also gives its DecouplingWarning
        if kwargs["decoupling"] == "rayleigh":
            warnings.warn(f"coarse in caller {hold.caller}", tf.CoarseMeshWarning, stacklevel=1)
            hold.here()
        return solve(*args, **kwargs)

    monkeypatch.setattr(tf.response, "free_response", held)
    notes = [("the other thread's departure", tf.DecouplingWarning), ("the other thread's", UserWarning)]
    seen = overlapping(hold, lambda i: tf.compare_decoupling(model, t_span, n, initial=initial), notes)
    assert seen.others == ["the other thread's departure", "the other thread's"]
    assert seen.shown == [(f"coarse in caller {i}", tf.CoarseMeshWarning) for i in range(2)]
    assert seen.restored and seen.errors == []
    for cmp in seen.results:
        assert cmp.max_difference == ref.max_difference
    # a warning of a solve before one that fails is still given, as it was when shown as it arose

    def failing(*args, **kwargs):
        if kwargs["decoupling"] == "diagonal":
            raise tf.SingularSystemError("singular")
        warnings.warn(f"coarse under {kwargs['decoupling']}", tf.CoarseMeshWarning, stacklevel=1)
        return solve(*args, **kwargs)

    monkeypatch.setattr(tf.response, "free_response", failing)
    with pytest.raises(tf.SingularSystemError, match="^singular$"), pytest.warns(tf.CoarseMeshWarning) as caught:
        tf.compare_decoupling(model, t_span, n, initial=initial)
    assert [(str(w.message), w.category) for w in caught] == [("coarse under rayleigh", tf.CoarseMeshWarning)]


def test_complex_modes_match_decoupled_for_proportional_and_differ_for_paper():
    base = MODELS["chain3"]()
    model = base.with_damping(0.4 * base.mass + 2e-3 * base.stiffness)
    ma = tf.modal_analysis(model, decoupling="diagonal")
    np.testing.assert_allclose(ma.exact_frequency, ma.omega, rtol=1e-10)
    np.testing.assert_allclose(ma.exact_zeta, ma.zeta, rtol=1e-9)
    np.testing.assert_allclose(ma.damped_frequency, ma.omega * np.sqrt(1 - ma.zeta**2), rtol=1e-9)
    paper = tf.modal_analysis(tf.SuspensionModel.paper())
    assert paper.complex_eigenvalues.shape == (4,)
    assert np.all(paper.complex_eigenvalues.real < 0)
    # Light damping: the exact ratios are small; the paper's Rayleigh quotient (unit-inconsistent
    # division by phi_hat^T phi_hat) reports 0.18 and 2.6.
    assert np.all(paper.exact_zeta < 0.05)
    assert paper.zeta[1] > 1.0


def test_chain_builder_reproduces_two_dof():
    a = tf.SuspensionModel.chain([425.0, 225.0], [7500.0], [20.0], [5350.0, 0.0], [1.0, 0.0])
    b = tf.SuspensionModel.paper()
    for m in ("mass", "damping", "stiffness"):
        np.testing.assert_array_equal(getattr(a, m), getattr(b, m))
    with pytest.raises(ValueError, match="springs"):
        tf.SuspensionModel.chain([1.0, 2.0], [1.0, 2.0], [0.0])
    with pytest.raises(ValueError, match="masses"):
        tf.SuspensionModel.chain([1.0, -2.0], [1.0], [0.0])


def test_presets_have_their_documented_frequencies():
    qc = tf.modal_analysis(tf.SuspensionModel.quarter_car())
    assert 1.0 < qc.frequency_hz[0] < 1.5  # body bounce
    assert 10.0 < qc.frequency_hz[1] < 13.0  # wheel hop
    tr = tf.modal_analysis(tf.SuspensionModel.tractor_chain())
    assert tr.n_modes == 4
    assert 0.8 < tr.frequency_hz[0] < 1.6  # seat


def test_free_response_coupled_and_errors():
    model = tf.SuspensionModel.paper()
    r = tf.free_response(model, (0.0, 5.0), 2000, boundary=([0.05, 0.02], [0.0, 0.0]), decoupling="coupled")
    assert r.decoupling == "coupled" and r.solvers == ("shooting",)
    np.testing.assert_allclose(r.modal.to_physical(r.eta), r.x, atol=1e-15)
    # Explicit nodes on the coupled path: the uniform nodes give the same discrete system,
    # assembled per row instead of once (rounding only).
    rn = tf.free_response(model, nodes=r.t, boundary=([0.05, 0.02], [0.0, 0.0]), decoupling="coupled")
    assert float(np.max(np.abs(rn.x - r.x))) < 1e-12 * float(np.max(np.abs(r.x)))
    with pytest.raises(ValueError, match="^nodes: must be strictly increasing"):
        tf.free_response(model, nodes=[0.0, 0.5, 0.5, 1.0], boundary=([0, 0], [0, 0]), decoupling="coupled")
    with pytest.raises(ValueError, match="method"):
        tf.solve_coupled(model, t_span=(0, 1), n_elements=10, initial=([0, 0], [0, 0]), method="magic")
    with pytest.raises(ValueError, match=r"initial\[1\]"):
        tf.solve_coupled(model, t_span=(0, 1), n_elements=10, initial=([0, 0], [0, np.nan]))


def test_singular_horizon_raises_singular_system_error():
    # Undamped 1-DOF: the discrete solution through x(0) = 0 returns to 0 when the discrete
    # phase reaches pi. Two elements with D = 2M/h - 2Kh/3 = 0 is that case exactly.
    h = 0.5
    model = tf.SuspensionModel(1.0, 0.0, 3.0 / h**2)
    for method in ("sparse_lu", "block_thomas"):
        with (
            pytest.warns(tf.CoarseMeshWarning, match="rate \\* h = 1.73|predicted relative error"),
            pytest.raises(tf.SingularSystemError),
        ):
            tf.solve_coupled(model, t_span=(0.0, 1.0), n_elements=2, boundary=([0.0], [1.0]), method=method)


# max|x_decoupled - x_coupled| / max|x_coupled| for the paper's 5 s scenario, measured at
# n = 320,000 (docs/coupled.md; n = 20,000 and 80,000 agree to 1.4e-6).
PINNED_DIAGONAL = 0.0041986
PINNED_RAYLEIGH = 0.8061279


def test_coupled_batch_equals_single_solves():
    model = tf.SuspensionModel.paper()
    xa = np.array([[0.05, 0.02], [0.0, 0.01], [-0.03, 0.0]])
    xb = np.zeros_like(xa)
    n = 30_000
    batch = tf.solve_coupled_batch(model, t_span=(0.0, 5.0), n_elements=n, boundary=(xa, xb), threads=2)
    assert batch.x.shape == (3, n + 1, 2) and all(e is None for e in batch.errors)
    for i in range(3):
        single = tf.solve_coupled(model, t_span=(0.0, 5.0), n_elements=n, boundary=(xa[i], xb[i]), derivatives="none")
        np.testing.assert_array_equal(batch.x[i], single.x)
    ivp = tf.solve_coupled_batch(model, t_span=(0.0, 5.0), n_elements=n, initial=(xa, xb), threads=1)
    single = tf.solve_coupled(model, t_span=(0.0, 5.0), n_elements=n, initial=(xa[1], xb[1]), derivatives="none")
    np.testing.assert_array_equal(ivp.x[1], single.x)
    with pytest.raises(ValueError, match=r"boundary\[0\]"):
        tf.solve_coupled_batch(model, t_span=(0.0, 5.0), n_elements=n, boundary=(xa[:, :1], xb))


def test_coupled_entry_points_are_keyword_only_and_share_the_solver_options():
    model = tf.SuspensionModel.paper()
    cond = dict(boundary=([0.05, 0.02], [0.0, 0.0]))
    with pytest.raises(TypeError):
        tf.solve_coupled(model, (0.0, 1.0), 100, **cond)
    by_kw = tf.solve_coupled(model, t_span=(0.0, 1.0), n_elements=100, method="sparse_lu", check_residual=False, **cond)
    by_obj = tf.solve_coupled(
        model, t_span=(0.0, 1.0), n_elements=100, options=tf.SolverOptions(method="sparse_lu", check_residual=False), **cond
    )
    np.testing.assert_array_equal(by_kw.x, by_obj.x)
    assert by_kw.solver == "sparse_lu" and np.isnan(by_kw.scaled_residual)
    with pytest.raises(ValueError, match="method: expected one of"):
        tf.solve_coupled(model, t_span=(0.0, 1.0), n_elements=100, method="elimination", **cond)
    with pytest.raises(TypeError, match="'residual'"):
        tf.solve_coupled(model, t_span=(0.0, 1.0), n_elements=100, residual=True, **cond)


def test_coupled_batch_reports_are_typed():
    model = tf.SuspensionModel.paper()
    xa = np.array([[0.05, 0.02], [0.0, 0.01]])
    xb = np.zeros((2, 2))
    batch = tf.solve_coupled_batch(model, t_span=(0.0, 1.0), n_elements=200, boundary=(xa, xb), threads=1)
    assert all(isinstance(r, tf.CoupledReport) for r in batch.reports) and batch.errors == (None, None)
    for i in range(2):
        single = tf.solve_coupled(model, t_span=(0.0, 1.0), n_elements=200, boundary=(xa[i], xb[i]), derivatives="none")
        r = batch.reports[i]
        assert (r.solver, r.segments, r.fell_back) == (single.solver, single.segments, single.fell_back)
        assert r.scaled_residual == single.scaled_residual
        np.testing.assert_array_equal(batch.x[i], single.x)


@pytest.mark.parametrize("order", [1, 3])
def test_free_masses_two_point_problem_is_the_closed_form(order):
    # B = K = 0: M x'' = f with x(0) = 0, x(3) = 1 is well posed (x = t/3 + f (t^2 - 3 t) / (2 m));
    # with no rate faster than 1/T its condition is measured on the horizon, not refused.
    masses = np.array([1.0, 2.0])
    model = tf.SuspensionModel(mass=np.diag(masses), damping=np.zeros((2, 2)), stiffness=np.zeros((2, 2)))
    cond = ([0.0, 0.0], [1.0, 1.0])
    free = tf.solve_coupled(model, t_span=(0.0, 3.0), n_elements=100, boundary=cond, order=order)
    np.testing.assert_allclose(free.x, np.repeat(free.t[:, None] / 3.0, 2, axis=1), rtol=0, atol=1e-14)
    pushed = tf.solve_coupled(
        model, t_span=(0.0, 3.0), n_elements=100, boundary=cond, order=order, load=lambda t: np.ones((len(t), 2))
    )
    t = pushed.t[:, None]
    # quadratic in t: every order reproduces it at the nodes to rounding
    np.testing.assert_allclose(pushed.x, t / 3.0 + (t * t - 3.0 * t) / (2.0 * masses), rtol=0, atol=1e-13)
    assert free.warnings == () and pushed.warnings == ()


def _two_point_exact(model, span, a, b, times):
    """x(t) of M x'' + B x' + K x = 0, x(0) = a, x(span) = b, from the transition matrix."""
    d = model.n_dof
    A = state_matrix(model)
    e_end = scipy.linalg.expm(A * span)
    v0 = np.linalg.solve(e_end[:d, d:], b - e_end[:d, :d] @ a)
    return np.array([(scipy.linalg.expm(A * t) @ np.concatenate([a, v0]))[:d] for t in times])


def test_coupled_two_point_problem_is_singular_where_its_transition_block_is_not_at_pi_over_omega_d():
    # The paper's damping is not proportional: det P12(T) = 0 (P12 the block of expm(A T) from
    # the start velocity to the end displacement) 5.9e-7 relative below pi / omega_d of its slow
    # pair. There the problem is refused; at pi / omega_d it is well posed (cond P12 1.5e5) and
    # solved, with the near-singularity warned and the figures measured from the true horizon.
    model = tf.SuspensionModel.paper()
    lam = np.linalg.eigvals(state_matrix(model))
    wd = float(min(z.imag for z in lam if z.imag > 0))
    t0 = np.pi / wd
    d = model.n_dof
    A = state_matrix(model)
    p12 = lambda t: scipy.linalg.expm(A * t)[:d, d:]
    t_star = scipy.optimize.brentq(lambda t: np.linalg.det(p12(t)), t0 * (1 - 1e-4), t0 * (1 + 1e-4), xtol=1e-15)
    assert 1e-7 < (t0 - t_star) / t0 < 1e-5
    a, b = np.array([0.01, 0.0]), np.array([0.0, 0.01])
    with pytest.raises(tf.SingularSystemError, match=r"singular at t2 - t1 = 1\.1485741\d* s, not at 1 pi / omega_d"):
        tf.solve_coupled(model, t_span=(0.0, t_star), n_elements=20000, boundary=(a, b), order=3)
    with pytest.warns(tf.IllConditionedWarning, match=r"nearly singular") as caught:
        sol = tf.solve_coupled(model, t_span=(0.0, t0), n_elements=20000, boundary=(a, b), order=3)
    amplification = float(re.search(r"amplification 1/\|sin\(omega_d\*\(t2-t1\)\)\| = (\S+),", str(caught[0].message)).group(1))
    # the figure measures the distance from t_star: 1 / sin(omega_d (t0 - t_star))
    assert amplification == pytest.approx(1.0 / np.sin(wd * (t0 - t_star)), rel=1e-3)
    pick = np.linspace(0, sol.t.size - 1, 9).astype(int)
    ref = _two_point_exact(model, t0, a, b, sol.t[pick])
    # rounding of the data amplified by the near-singularity (eps * amplification * omega_d T,
    # times 100 for the solve's own), far above the order-3 discretisation error here
    tol = 100.0 * np.finfo(float).eps * amplification * np.pi
    assert np.max(np.abs(sol.x[pick] - ref)) <= tol * np.max(np.abs(ref))


@pytest.mark.parametrize(("name", "lo", "hi"), [("quarter_car", 0.29, 0.31), ("tractor_chain", 0.43, 0.44)])
def test_a_coupled_two_point_problem_just_past_a_singular_horizon_far_from_k_pi_over_omega_d_warns(name, lo, hi):
    """det P12 (the block of expm(A T) from the start velocity to the end displacement) is zero
    at 0.30100 s for the quarter car, 0.0107 s from 7 pi / omega_d of its wheel hop and beyond
    the steps taken from there; and at 0.43502 s for tractor_chain, where the steps from k pi /
    omega_d of two pairs settled on another zero (0.428 s). 1e-6 relative past it, linear
    elements were 1.7e-2 (6.4e-4) off with no warning; the rounding of the data alone is then
    amplified past 1e3, which the modal path warns of."""
    model = getattr(tf.SuspensionModel, name)()
    d = model.n_dof
    A = state_matrix(model)
    t_star = scipy.optimize.brentq(lambda t: np.linalg.det(scipy.linalg.expm(A * t)[:d, d:]), lo, hi, xtol=1e-16)
    span = t_star * (1 + 1e-6)
    a, b = np.linspace(0.05, 0.02, d), np.zeros(d)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sol = tf.solve_coupled(model, t_span=(0.0, span), n_elements=20000, boundary=(a, b))
    # the near-singularity, and (quarter car) the mesh's phase error it amplifies: 0.168 predicted
    said = [re.search(r"singular at t2 - t1 = (\S+) s", str(w.message)) for w in caught if w.category is tf.IllConditionedWarning]
    assert any(m is not None and float(m.group(1)) == pytest.approx(t_star, rel=1e-10) for m in said)
    pick = np.linspace(0, sol.t.size - 1, 9).astype(int)
    ref = _two_point_exact(model, span, a, b, sol.t[pick])
    assert np.max(np.abs(ref)) > 1e3 * np.max(np.abs(a))  # the solution is that much larger than its data


@pytest.mark.parametrize("order", [1, 3])
def test_forward_differences_end_on_a_true_acceleration(order: int) -> None:
    # derivatives="forward" ended on a[-2] = (v[-1] - v[-2]) / h = 0, with v[-1] a copy of v[-2],
    # and copied that 0 into a[-1]: the last two accelerations were 100 % off.
    model = tf.SuspensionModel.two_dof(m1=50.0, m2=10.0, k1=2000.0, k2=30000.0, b1=60.0, b2=20.0)
    x0, v0 = np.array([0.01, 0.0]), np.array([0.0, 0.2])
    t_span, n = (0.5, 2.5), 20_000
    s = tf.solve_coupled(model, t_span=t_span, n_elements=n, initial=(x0, v0), order=order, derivatives="forward")
    assert s.a is not None
    t = s.t - t_span[0]
    a_mat = state_matrix(model)
    exact = np.array([scipy.linalg.expm(a_mat * ti) @ np.concatenate([x0, v0]) for ti in t[::50]])
    acc = (a_mat @ exact.T).T[:, model.n_dof :]
    acc = np.vstack([acc, (a_mat @ scipy.linalg.expm(a_mat * t[-1]) @ np.concatenate([x0, v0]))[model.n_dof :]])
    got = np.vstack([s.a[::50], s.a[-1]])
    # a_i is the second difference about t_(i+1): off by about h |a'| <= omega_max h max|a|, twice
    # for the last node (its difference sits at t_(n-1)), plus the solve's own nodal error
    scale = float(np.max(np.abs(acc)))
    h = (t_span[1] - t_span[0]) / n
    tol = (2.0 * omega_max(model) * h + tolerance(model, t_span, n, 1.0)) * scale
    assert float(np.max(np.abs(got - acc))) <= tol
    np.testing.assert_array_equal(s.a[-1], s.a[-3])
    np.testing.assert_array_equal(s.a[-2], s.a[-3])
