"""Physical response (paper sections 2.6-2.7, 6) against independent solutions."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import tractor_fem as tf
from closed_form import closed_form
from scipy.integrate import solve_ivp


@pytest.mark.filterwarnings("ignore::tractor_fem.errors.DecouplingWarning")  # the decoupled equations are the reference here
def test_free_response_equals_superposed_closed_form_modes():
    model = tf.SuspensionModel.paper()
    xa, xb = np.array([0.05, 0.02]), np.array([0.0, -0.01])
    for damped in (True, False):
        errs = []
        for n in (10_000, 20_000):
            resp = tf.free_response(model, (0.0, 5.0), n, boundary=(xa, xb), damped=damped)
            ma = resp.modal
            eta_a, eta_b = ma.to_modal(xa), ma.to_modal(xb)
            c = ma.modal_damping if damped else np.zeros(2)
            eta = np.column_stack([closed_form(1.0, c[i], ma.omega2[i], resp.t, boundary=(eta_a[i], eta_b[i])) for i in range(2)])
            x = eta @ ma.phi_hat.T
            errs.append(np.max(np.abs(resp.x - x)) / np.max(np.abs(x)))
            np.testing.assert_allclose(resp.x[0], xa, atol=1e-15)
            np.testing.assert_allclose(resp.x[-1], xb, atol=1e-15)
            assert resp.x.shape == (n + 1, 2) and resp.a.shape == (n + 1, 2)
        # Second order: halving h divides the error by 4 (+-10 %).
        assert 3.6 < errs[0] / errs[1] < 4.4, errs
        # Size: consistent-mass linear elements shift a frequency by w (w h)^2 / 24, so the phase
        # error after T is (w h)^2 w T / 24; the two-point problem amplifies it by its condition
        # estimate; decaying modes add (rate h)^2 / 24. Allow twice the largest mode's estimate.
        h = 5.0 / 20_000
        bound = 0.0
        for i in range(2):
            w = ma.omega[i]
            rate = max(w, c[i] / 2 + np.sqrt(max(c[i] ** 2 / 4 - w * w, 0.0)))
            osc = w * 5.0 if c[i] ** 2 < 4 * w * w else 0.0
            bound = max(bound, 2 * (rate * h) ** 2 * (1 + osc) / 24 * resp.condition_estimates[i])
        assert errs[1] < bound, (errs[1], bound)


def test_proportional_damping_matches_coupled_solve_ivp():
    m = np.diag([425.0, 225.0])
    k = np.array([[12850.0, -7500.0], [-7500.0, 7500.0]])
    b = 0.3 * m + 0.002 * k  # proportional: the modal equations decouple exactly
    model = tf.SuspensionModel(mass=m, damping=b, stiffness=k)
    x0, v0 = np.array([0.05, 0.02]), np.array([0.0, 0.1])
    n = 40_000
    resp = tf.free_response(model, (0.0, 5.0), n, initial=(x0, v0), decoupling="diagonal")
    minv = np.linalg.inv(m)

    def rhs(t, y):
        x, v = y[:2], y[2:]
        return np.r_[v, -minv @ (b @ v + k @ x)]

    ref = solve_ivp(rhs, (0.0, 5.0), np.r_[x0, v0], method="DOP853", rtol=1e-12, atol=1e-14, t_eval=resp.t[::400])
    err = np.max(np.abs(resp.x[::400] - ref.y[:2].T))
    # Linear elements: O((omega h)^2) relative with omega = 7.5, h = 1.25e-4 -> ~1e-6 * scale.
    assert err < 2e-6 * np.max(np.abs(ref.y[:2]))
    verr = np.max(np.abs(resp.v[::400] - ref.y[2:].T))
    assert verr < 1e-5 * np.max(np.abs(ref.y[2:]))


def test_free_response_bad_input():
    model = tf.SuspensionModel.paper()
    with pytest.raises(ValueError, match="exactly one"):
        tf.free_response(model, (0.0, 1.0), 100)
    with pytest.raises(ValueError, match="boundary"):
        tf.free_response(model, (0.0, 1.0), 100, boundary=([0.0], [0.0, 0.0]))
    with pytest.raises(ValueError, match="decoupling"):
        tf.free_response(model, (0.0, 1.0), 100, boundary=([0.0, 0.0], [0.0, 0.0]), decoupling="exact")
    with pytest.raises(TypeError, match="model"):
        tf.free_response("paper", (0.0, 1.0), 100, boundary=([0.0, 0.0], [0.0, 0.0]))


# --- the decoupling error and its warning -------------------------------------------------------

CHAIN3 = tf.SuspensionModel.chain([100.0, 400.0, 800.0], [5e3, 4e4], [200.0, 1500.0], [0, 0, 3e5], [0, 0, 800.0])


def _critical_model() -> tf.SuspensionModel:
    """Unit masses whose first decoupled mode is critically damped, (B_n)_00 = 2 w_1: the
    decoupled state matrix is defective, so the measure takes its matrix-exponential path."""
    k = np.array([[200.0, -100.0], [-100.0, 100.0]])
    w2, v = np.linalg.eigh(k)
    b = v @ np.array([[2.0 * np.sqrt(w2[0]), 0.3], [0.3, 1.0]]) @ v.T
    return tf.SuspensionModel(np.eye(2), 0.5 * (b + b.T), k)


def _transition_gap_by_expm(modal: tf.ModalAnalysis, horizon: float, steps: int = 4000) -> float:
    """max over a dense grid of ||expm(A t) - expm(A_dec t)||_2 in the energy-scaled modal state
    [max(w, 1/T) eta, eta'], each transition propagated by its own one-step expm."""
    import scipy.linalg

    w = modal.omega
    s = np.maximum(w, 1.0 / horizon)
    n = w.size

    def state(b):
        a = np.zeros((2 * n, 2 * n))
        a[:n, n:] = np.diag(s)
        a[n:, :n] = -np.diag(w**2 / s)
        a[n:, n:] = -b
        return scipy.linalg.expm(a * horizon / steps)

    one, two = state(modal.generalized_damping), state(np.diag(modal.modal_damping))
    p, q, best = np.eye(2 * n), np.eye(2 * n), 0.0
    for _ in range(steps):
        p, q = p @ one, q @ two
        best = max(best, float(np.linalg.norm(p - q, 2)))
    return best


@pytest.mark.parametrize("model_name", ["paper", "chain3", "critical"])
@pytest.mark.parametrize("decoupling", ["rayleigh", "diagonal"])
@pytest.mark.parametrize("horizon", [0.2, 5.0])
def test_decoupling_error_is_the_largest_transition_gap(model_name, decoupling, horizon):
    model = {"paper": tf.SuspensionModel.paper, "chain3": lambda: CHAIN3, "critical": _critical_model}[model_name]()
    modal = tf.modal_analysis(model, decoupling=decoupling)
    got = modal.decoupling_error(horizon)
    ref = _transition_gap_by_expm(modal, horizon)
    # both are maxima of the same smooth function sampled at spacings h <= T/512 (refined around
    # the largest) and T/4000: each is below the supremum by about (rate h)^2 / 8 of it, well
    # under 1e-3 for the fastest rates here (<= 40 1/s oscillating; the fast decays are sampled
    # geometrically)
    assert got == pytest.approx(ref, rel=1e-3)
    assert 0.0 <= got <= 2.0


def test_decoupling_error_is_the_largest_transition_gap_of_random_models():
    # the samples were ranked by 8 power iterations from one start and only the top 8 taken
    # exactly: 23 of 120 random 2-3 DOF cases came out over 1e-3 low, the worst by 1.8 %
    rng = np.random.default_rng(1)
    for _ in range(10):
        n = int(rng.integers(2, 4))
        root = rng.standard_normal((n, n))
        damping = root @ root.T * rng.uniform(0.05, 3.0)
        model = tf.SuspensionModel(np.diag(rng.uniform(0.5, 2.0, n)), damping, np.diag(rng.uniform(0.5, 10.0, n)))
        for decoupling in ("diagonal", "rayleigh"):
            modal = tf.modal_analysis(model, decoupling=decoupling)
            horizon = float(rng.uniform(1.0, 10.0))
            # the tolerance as in test_decoupling_error_is_the_largest_transition_gap
            assert modal.decoupling_error(horizon) == pytest.approx(_transition_gap_by_expm(modal, horizon), rel=1e-3)


def test_decoupling_error_is_zero_where_nothing_is_dropped():
    # proportional damping B = 0.1 M + 0.002 K: B_n is diagonal, so "diagonal" drops nothing;
    # with unit masses the Rayleigh quotient is that diagonal too
    m = np.diag([1.0, 1.0, 1.0])
    k = np.array([[3e3, -1e3, 0.0], [-1e3, 2e3, -1e3], [0.0, -1e3, 1e3]])
    unit = tf.SuspensionModel(m, 0.1 * m + 0.002 * k, k)
    assert tf.modal_analysis(unit, decoupling="diagonal").decoupling_error(10.0) <= 1e-12
    assert tf.modal_analysis(unit, decoupling="rayleigh").decoupling_error(10.0) <= 1e-12
    heavy = tf.SuspensionModel(np.diag([2.0, 5.0, 1.0]), 0.1 * np.diag([2.0, 5.0, 1.0]) + 0.002 * k, k)
    assert tf.modal_analysis(heavy, decoupling="diagonal").decoupling_error(10.0) <= 1e-12
    # the Rayleigh quotient divides by phi_hat^T phi_hat, not phi_hat^T M phi_hat: wrong for non-unit masses
    assert tf.modal_analysis(heavy, decoupling="rayleigh").decoupling_error(10.0) > 0.01
    with pytest.raises(ValueError, match="horizon"):
        tf.modal_analysis(heavy).decoupling_error(0.0)


@pytest.mark.filterwarnings("ignore::tractor_fem.errors.DecouplingWarning")
@pytest.mark.parametrize("decoupling", ["rayleigh", "diagonal"])
def test_decoupling_error_bounds_the_change_of_a_free_motion(decoupling):
    # the decoupled run against the exact one from the same starts: the change of the state in the
    # energy norm x^T K x + v^T M v, over its start's, stays under the bound (plus the meshes' own
    # errors: O((rate h)^2) ~ 1e-3 at h = 5e-5 s for the fastest Rayleigh decay, 3089 1/s; the
    # oscillating modes, w <= 40 1/s, far less)
    model, horizon = CHAIN3, 2.0
    bound = tf.modal_analysis(model, decoupling=decoupling).decoupling_error(horizon)
    rng = np.random.default_rng(3)
    worst = 0.0
    for _ in range(4):
        x0, v0 = rng.standard_normal(3) * 0.01, rng.standard_normal(3) * 0.1
        a = tf.free_response(model, (0.0, horizon), 40_000, initial=(x0, v0), decoupling=decoupling)
        b = tf.free_response(model, (0.0, horizon), 40_000, initial=(x0, v0), decoupling="coupled", order=3)
        dx, dv = a.x - b.x, a.v - b.v
        change = np.sqrt(np.einsum("ti,ij,tj->t", dx, model.stiffness, dx) + np.einsum("ti,ij,tj->t", dv, model.mass, dv))
        start = np.sqrt(x0 @ model.stiffness @ x0 + v0 @ model.mass @ v0)
        worst = max(worst, float(np.max(change)) / start)
    assert worst <= bound + 1e-3
    assert worst > 0.5 * bound  # four random starts see most of the worst one (0.99 and 0.90 of it)


def test_modal_runs_warn_where_the_decoupling_error_is_large():
    paper = tf.SuspensionModel.paper()
    start = ([0.05, 0.02], [0.0, 0.0])
    with pytest.warns(tf.DecouplingWarning, match=r"decoupling='rayleigh'.* 2 s horizon.*153 %.*decoupling='coupled'") as rec:
        r = tf.free_response(paper, (0.0, 2.0), 2000, initial=start)
    assert rec[0].filename == __file__  # the user's call, not the package's inside
    assert r.decoupling_error == pytest.approx(tf.modal_analysis(paper).decoupling_error(2.0), rel=1e-12)
    with pytest.warns(tf.DecouplingWarning, match="decoupling='rayleigh'") as rec:
        tf.forced_response(paper, (0.0, 2.0), 2000, initial=start, load=np.ones((2001, 2)))
    assert rec[0].filename == __file__
    # the diagonal of B_n is 0.43 % off for the paper's model, the exact and the undamped runs 0:
    # no warning (pytest turns any warning into an error here)
    assert 0.0 < tf.free_response(paper, (0.0, 2.0), 2000, initial=start, decoupling="diagonal").decoupling_error < 0.01
    assert tf.free_response(paper, (0.0, 2.0), 2000, initial=start, decoupling="coupled").decoupling_error == 0.0
    assert tf.free_response(paper, (0.0, 2.0), 2000, initial=start, damped=False).decoupling_error == 0.0


def test_an_unstable_model_has_no_decoupling_error_and_no_warning():
    neg = tf.SuspensionModel(np.diag([1.0, 2.0]), [[0.3, 0.0], [0.0, 0.0]], [[-1.0, 0.5], [0.5, 2.0]], allow_indefinite=True)
    modal = tf.modal_analysis(neg)
    assert np.isnan(modal.omega).any() and np.isnan(modal.decoupling_error(1.0))
    # a damping that feeds energy in (allowed, not positive semi-definite) grows: no bound either
    feeding = tf.SuspensionModel(np.eye(2), [[-0.5, 0.2], [0.2, 0.1]], [[200.0, -100.0], [-100.0, 100.0]], allow_indefinite=True)
    assert np.isnan(tf.modal_analysis(feeding).decoupling_error(2.0))
    r = tf.free_response(neg, (0.0, 1.0), 400, initial=([1e-3, 0.0], [0.0, 0.0]))
    assert np.isnan(r.decoupling_error)


def test_a_one_mass_model_warns_of_the_rayleigh_quotient_not_of_coupling():
    # One mass of 2 kg: no coupling to drop, but the paper's quotient gives B_i = c, not c / m.
    # The diagonal of B_n is exact here and silent.
    one = tf.SuspensionModel(np.array([[2.0]]), np.array([[3.0]]), np.array([[800.0]]))
    with pytest.warns(tf.DecouplingWarning, match=r"^decoupling='rayleigh' \(the paper's Rayleigh quotient: .* only for 1 kg"):
        tf.free_response(one, (0.0, 5.0), 5000, initial=([0.01], [0.0]))
    with warnings.catch_warnings():
        warnings.simplefilter("error", tf.DecouplingWarning)
        r = tf.free_response(one, (0.0, 5.0), 5000, initial=([0.01], [0.0]), decoupling="diagonal")
    assert r.decoupling_error < 1e-12
