"""Physical response (paper sections 2.6-2.7, 6) against independent solutions."""

from __future__ import annotations

import numpy as np
import pytest
import tractor_fem as tf
from closed_form import closed_form
from scipy.integrate import solve_ivp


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
