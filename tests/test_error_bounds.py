"""The continuous problem judged before it is solved (tractor_fem.diagnostics): resonant
two-point problems, the accumulated phase error of the time elements, stiff stability and the
whole-domain conditioning; and the property that every answer is within its own predicted
error bound or comes with a warning."""

from __future__ import annotations

import math
import re
import subprocess
import sys
import warnings

import numpy as np
import pytest
import tractor_fem as tf
from closed_form import closed_form
from hypothesis import HealthCheck, given, seed, settings
from hypothesis import strategies as st
from tractor_fem import _core
from tractor_fem import diagnostics as dg

PAPER = tf.SuspensionModel.paper()
W1 = float(tf.modal_analysis(PAPER).omega[0])
EPS = float(np.finfo(float).eps)


def fitted_roots(eta, h):
    """Roots lambda_h of the two-term recurrence eta[i+1] = p eta[i] + q eta[i-1] that the nodal
    values of the time elements obey (least squares), as exp(lambda_h h) = mu."""
    a = np.c_[eta[1:-1], eta[:-2]]
    (p, q), *_ = np.linalg.lstsq(a, eta[2:], rcond=None)
    return np.log(np.roots([1.0, -p, -q]).astype(complex)) / h


# ---- item 2: the discrete dispersion constants ------------------------------------------------


@pytest.mark.parametrize(("order", "wh"), [(1, 0.05), (2, 0.1), (3, 0.25)])
def test_phase_error_constants_match_the_element_recurrence(order, wh):
    """Undamped: omega_h = omega (1 - c_p (omega h)^(2p)), c_p = (p!)^2 / (2 (2p)! (2p+1)!)."""
    w = 1.7
    h = wh / w
    s = tf.solve_modal(omega2=w * w, t_span=(0.0, 40 * h), n_elements=40, initial=(1.0, 0.2), order=order, derivatives="none")
    lam = fitted_roots(s.eta / np.max(np.abs(s.eta)), h)
    w_h = float(np.max(lam.imag))
    measured = (w - w_h) / w / wh ** (2 * order)
    # next term of the series is O((omega h)^2) relative: 1 % at these omega h
    assert measured == pytest.approx(dg.ORDER_CONSTANTS[order], rel=0.02)
    assert pytest.approx({1: 1 / 24, 2: 1 / 1440, 3: 1 / 201600}) == dg.ORDER_CONSTANTS


def test_accumulated_phase_error_warns_with_the_figures():
    # The case: 200 % off, silently, before.
    with pytest.warns(tf.CoarseMeshWarning, match=r"predicted relative error 2 .*about \d+ elements bring it under 0.001"):
        s = tf.solve_modal(omega2=56.0126, t_span=(0.0, 1000.0), n_elements=20000, initial=(1.0, 0.0))
    assert any("predicted relative error" in w for w in s.warnings)


def test_the_suggested_element_count_meets_the_target():
    kw = {"omega2": 56.0126, "t_span": (0.0, 100.0), "initial": (1.0, 0.0), "derivatives": "none"}
    with pytest.warns(tf.CoarseMeshWarning) as rec:
        coarse = tf.solve_modal(n_elements=2000, **kw)
    exact = closed_form(1.0, 0.0, 56.0126, coarse.t, initial=(1.0, 0.0))
    assert np.max(np.abs(coarse.eta - exact)) > 0.1  # the warning was right
    n = int(str(rec[-1].message).split("about ")[1].split()[0])
    fine = tf.solve_modal(n_elements=n, **kw)  # and no warning at the suggested count
    exact = closed_form(1.0, 0.0, 56.0126, fine.t, initial=(1.0, 0.0))
    assert np.max(np.abs(fine.eta - exact)) < 1e-3


def test_coupled_path_warns_on_long_horizons():
    with pytest.warns(tf.CoarseMeshWarning, match=r"eigenvalues .*predicted relative error"):
        tf.solve_coupled(PAPER.undamped(), t_span=(0.0, 500.0), n_elements=20000, initial=([0.05, 0.02], [0.0, 0.0]))
    with pytest.warns(tf.CoarseMeshWarning, match=r"eigenvalues .*predicted relative error"):
        tf.solve_coupled_batch(
            PAPER.undamped(), t_span=(0.0, 500.0), n_elements=20000, initial=(np.array([[0.05, 0.02]]), np.zeros((1, 2)))
        )
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tf.solve_coupled(
            PAPER, t_span=(0.0, 5.0), n_elements=20000, initial=([0.05, 0.02], [0.0, 0.0])
        )  # the paper's case stays quiet


# ---- item 1: two-point problems at resonance --------------------------------------------------


def test_undamped_resonant_two_point_problem_raises():
    with pytest.raises(tf.SingularSystemError, match=r"omega_d\*\(t2-t1\)/pi = 1 \(nearest integer 1.*amplification"):
        tf.solve_modal(omega2=1.0, damping=0.0, t_span=(0.0, math.pi), n_elements=1000, boundary=(1.0, 0.0))


def test_damped_resonance_is_omega_d_not_omega():
    # m eta'' + c eta' + k eta: e^{-sigma t} sin(omega_d t) vanishes at omega_d T = 2 pi.
    c, wd = 0.6, 3.0
    k = wd * wd + (c / 2) ** 2
    with pytest.raises(tf.SingularSystemError, match="nearest integer 2"):
        tf.solve_modal(omega2=k, damping=c, t_span=(0.0, 2 * math.pi / wd), n_elements=4000, boundary=(1.0, 0.5))
    # omega (undamped) T = 2 pi is not singular for the damped equation
    w = math.sqrt(k)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tf.solve_modal(omega2=k, damping=c, t_span=(0.0, 2 * math.pi / w), n_elements=4000, boundary=(1.0, 0.5))


def test_near_resonance_warns_with_amplification():
    w = 1.0 + 1e-5  # omega T / pi = 1 + 1e-5: amplification 1 / sin(pi 1e-5) = 3.2e4
    with pytest.warns(tf.IllConditionedWarning, match=r"amplification 1/\|sin\(omega_d\*\(t2-t1\)\)\| = 3.18e\+04"):
        s = tf.solve_modal(omega2=w * w, t_span=(0.0, math.pi), n_elements=200000, boundary=(1.0, 0.0))
    exact = closed_form(1.0, 0.0, w * w, s.t, boundary=(1.0, 0.0))
    assert np.max(np.abs(s.eta)) > 1e4  # the answer is large, and right
    assert np.max(np.abs(s.eta - exact)) / np.max(np.abs(exact)) < 1e-3


def test_mesh_phase_error_comparable_to_the_distance_from_resonance_warns():
    # omega T / pi = 1 + 1e-4: the mesh (omega h = 0.03) moves the phase by 7e-4 rad > 3e-4 rad.
    w = 1.0 + 1e-4
    with (
        pytest.warns(tf.IllConditionedWarning, match="nearly singular"),
        pytest.warns(tf.CoarseMeshWarning, match="comparable to the distance"),
    ):
        tf.solve_modal(omega2=w * w, t_span=(0.0, math.pi), n_elements=100, boundary=(1.0, 0.0))


def test_batch_refuses_only_the_resonant_system():
    k = np.array([1.0, 4.3])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # refused, not warned; the second system is fine
        b = tf.solve_modal_batch(omega2=k, damping=0.0, t_span=(0.0, math.pi), n_elements=1000, boundary=([1.0, 1.0], [0.0, 0.0]))
    assert isinstance(b.errors[0], tf.SingularSystemError) and b.errors[1] is None
    assert np.all(np.isnan(b.eta[0])) and np.all(np.isfinite(b.eta[1]))
    with pytest.raises(tf.SingularSystemError, match="system 0: two-point problem singular"):
        b.raise_first_error()


@pytest.mark.parametrize("decoupling", ["rayleigh", "coupled"])
def test_free_response_of_the_undamped_paper_model_on_half_a_period_raises(decoupling):
    with pytest.raises(tf.SingularSystemError, match="nearest integer 1"):
        tf.free_response(
            PAPER, (0.0, math.pi / W1), 1000, boundary=([0.05, 0.02], [0.0, 0.0]), damped=False, decoupling=decoupling
        )


def test_cli_refuses_the_resonant_scenario(tmp_path):
    cfg = tmp_path / "res.toml"
    cfg.write_text(
        '[model]\npreset = "paper"\n[scenario]\n'
        f"t_span = [0.0, {math.pi / W1!r}]\nn_elements = 1000\n"
        "boundary = { start = [0.05, 0.02], end = [0.0, 0.0] }\ndamped = false\n"
        '[output]\nstem = "r"\nplots = false\n'
    )
    res = subprocess.run(
        [sys.executable, "-m", "tractor_fem.cli", "run", str(cfg), "--out", str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert res.returncode != 0
    assert res.stderr.startswith("error: mode 1: two-point problem singular: omega_d*(t2-t1)/pi = 1 (nearest integer 1")
    assert not (tmp_path / "r.csv").exists()


# ---- item 4: stability of stiff models --------------------------------------------------------


def test_stiff_stability_verdicts():
    chain = tf.SuspensionModel.chain
    # The model: frequencies 0.707 and 1414 rad/s, undamped -> marginally stable.
    assert tf.stability(chain([1.0, 1.0], [1e6], [0.0], [1.0, 0.0], [0.0, 0.0])).verdict == "marginally stable"
    # Frequencies spanning 1e6 (0.47 ... 1.4e6 rad/s).
    undamped = chain([1.0, 1.0, 1.0], [1e12, 1.0], [0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0])
    r = tf.stability(undamped)
    w = np.sort(np.abs(r.eigenvalues))
    assert w[-1] / w[0] > 1e6 and r.verdict == "marginally stable" and not r.defective_on_axis
    light = chain([1.0, 1.0, 1.0], [1e12, 1.0], [2e4, 0.1], [0.0, 0.0, 1.0], [0.0, 0.0, 0.1])
    with pytest.warns(tf.IllConditionedWarning, match="Lyapunov"):  # LAPACK's trsyl on ||A|| = 2e12
        assert tf.stability(light).verdict == "exponentially stable"
    # Free-free stiff chain, undamped: the rigid-body mode drifts (a Jordan block at 0).
    rigid = tf.stability(chain([1.0, 1.0], [1e12], [0.0]))
    assert rigid.verdict == "unstable" and rigid.defective_on_axis
    # Free-free with link dampers: still the drifting rigid mode; grounded damper: marginal.
    assert tf.stability(chain([1.0, 1.0, 1.0], [1e12, 1.0], [2e3, 1e-2])).verdict == "unstable"
    # (a grounded damper of 1e-2 would put the second root at -3e-3, closer to 0 than rounding
    # on ||A|| = 2e12 can tell apart from a Jordan block)
    grounded = tf.stability(chain([1.0, 1.0, 1.0], [1e12, 1.0], [2e3, 1e-2], [0.0, 0.0, 0.0], [0.0, 0.0, 1.0]))
    assert grounded.verdict == "marginally stable" and not grounded.defective_on_axis


# ---- item 6: whole-domain Galerkin ------------------------------------------------------------


def test_whole_domain_window_far_from_zero():
    kw = {"omega2": 4.0, "damping": 0.3, "n_terms": 25, "boundary": (1.0, 0.3), "basis": "monomial"}
    # A condition number near 1e36 is known in float64 only to its order of magnitude (it
    # moves with the LAPACK build); what matters is that shifting the window to t1 = 100 s
    # costs nothing like the 3e99 of expanding in t instead of t - t1.
    with pytest.warns(tf.IllConditionedWarning, match=r"condition number") as caught:
        far = tf.solve_whole_domain(t_span=(100.0, 105.0), **kw)
    conds = [float(m.group(1)) for w in caught if (m := re.search(r"condition number ([0-9.e+]+)", str(w.message)))]
    assert conds and all(1e30 < c < 1e40 for c in conds), conds
    exact = closed_form(1.0, 0.3, 4.0, far.t, boundary=(1.0, 0.3))
    assert np.max(np.abs(far.eta - exact)) < 1e-4  # was 44 % at condition 3e99
    with pytest.warns(tf.IllConditionedWarning):
        near = tf.solve_whole_domain(t_span=(0.0, 5.0), **kw)
    np.testing.assert_allclose(far.eta, near.eta, rtol=0, atol=1e-10)  # t - t1 rounds at 100 s
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        leg = tf.solve_whole_domain(t_span=(100.0, 105.0), **{**kw, "basis": "legendre"})
    assert leg.condition_number < 1e6


# ---- the closing property ---------------------------------------------------------------------

#: Factor on the prediction in the property below: the prediction carries SAFETY = 3 over a
#: measured worst case of 2.6 (diagnostics.SAFETY); 2 more covers draws beyond that calibration.
FACTOR = 2.0


@seed(20261216)  # the same 100 draws on every machine and checkout (derandomize hashes the file's path)
@settings(max_examples=100, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    log_w=st.floats(-1.0, 1.5),
    zeta=st.one_of(st.just(0.0), st.just(1.0), st.floats(-0.05, 3.0)),
    periods=st.floats(0.2, 150.0),
    log_wh=st.floats(-2.3, 0.0),
    order=st.sampled_from([1, 2, 3]),
    kind=st.sampled_from(["initial", "boundary"]),
    a=st.floats(-1.0, 1.0).filter(lambda x: abs(x) > 0.05),
    b=st.floats(-2.0, 2.0),
)
def test_every_answer_is_within_its_predicted_bound_or_warned(log_w, zeta, periods, log_wh, order, kind, a, b):
    w = 10.0**log_w
    c, k = 2.0 * zeta * w, w * w
    t2 = 2.0 * math.pi * periods / w
    rate = max(abs(z) for z in np.roots([1.0, c, k]))
    n = max(1, int(t2 * rate / 10.0**log_wh))
    n = min(n, 100_000)
    cond = (a, b * w) if kind == "initial" else (a, b)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            s = tf.solve_modal(
                omega2=k, damping=c, t_span=(0.0, t2), n_elements=n, order=order, derivatives="none", **{kind: cond}
            )
        except tf.SingularSystemError:
            return
        except tf.SolutionOverflowError:
            # right when the problem's own solution is at the edge of float64 (a two-point
            # problem over hundreds of decay times: eta ~ e^(a T) / T in the middle), or on a
            # mesh the solver warned about
            warned = any(issubclass(x.category, tf.TractorFemWarning) for x in caught)
            exact = closed_form(1.0, c, k, np.linspace(0.0, t2, n + 1), **{kind: cond})
            assert warned or not np.all(np.isfinite(exact)) or np.max(np.abs(exact)) > 1e300, (log_w, zeta, periods, kind)
            return
    warned = any(issubclass(x.category, tf.TractorFemWarning) for x in caught)
    exact = closed_form(1.0, c, k, s.t, **{kind: cond})
    err = float(np.max(np.abs(s.eta - exact)) / np.max(np.abs(exact)))
    chk = dg.check_mode(1.0, c, k, 0.0, t2, t2 / n, order, kind, n)
    # rounding: eps per step, amplified like the data (the solver's own floor)
    floor = 10.0 * EPS * n * chk.amplification
    assert warned or err <= FACTOR * chk.predicted_error + floor, (err, chk)


@pytest.mark.parametrize("horizon", [740.0, 800.0, 1000.0, 2000.0])
@pytest.mark.parametrize("order", [2, 3])
def test_two_point_problem_over_hundreds_of_decay_times_is_accurate(horizon, order):
    # Critically damped, eta(0) = 1, eta(T) = 0: exact (1 - t/T) e^-t, bounded by 1. The states
    # of the shooting segments fall to e^-T, outside float64's normal range beyond T ~ 708 (they
    # used to return 8e-7 at T = 740 and 1e-4 at 1000 s without a warning); the reduced system is
    # solved in scaled unknowns. The bound is the property's above: the mesh's predicted error
    # and the rounding floor.
    n = 100_000
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s = tf.solve_modal(omega2=1.0, damping=2.0, t_span=(0.0, horizon), n_elements=n, order=order, boundary=(1.0, 0.0))
    err = float(np.max(np.abs(s.eta - closed_form(1.0, 2.0, 1.0, s.t, boundary=(1.0, 0.0)))))
    chk = dg.check_mode(1.0, 2.0, 1.0, 0.0, horizon, horizon / n, order, "boundary", n)
    bound = FACTOR * chk.predicted_error + 10.0 * EPS * n * chk.amplification
    assert err <= bound, (err, chk)


@pytest.mark.parametrize("horizon", [100.0, 720.0, 800.0, 1500.0])
def test_coupled_two_point_problem_over_hundreds_of_decay_times_is_accurate(horizon):
    # The same problem on the coupled path (one coordinate): it used to be refused as singular
    # from T ~ 720 s on.
    m = tf.SuspensionModel(mass=[[1.0]], damping=[[2.0]], stiffness=[[1.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        r = tf.free_response(m, (0.0, horizon), 100_000, boundary=([1.0], [0.0]), decoupling="coupled", order=3)
    err = float(np.max(np.abs(r.x[:, 0] - closed_form(1.0, 2.0, 1.0, r.t, boundary=(1.0, 0.0)))))
    assert err < 1e3 * EPS, err


def _far_cancellation(path: str, horizon: float, f: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Critically damped under a constant load f with eta(T) = f, on the modal solve, the modal
    batch (forced_response with a decoupling) or the coupled solve: (t, x)."""
    if path == "modal":
        s = tf.solve_modal(
            omega2=1.0, damping=2.0, t_span=(0.0, horizon), n_elements=n, order=3, boundary=(1.0, f), load=np.full(n + 1, f)
        )
        return s.t, s.eta
    m = tf.SuspensionModel(mass=[[1.0]], damping=[[2.0]], stiffness=[[1.0]])
    how = "diagonal" if path == "batch" else "coupled"
    r = tf.forced_response(m, (0.0, horizon), n, boundary=([1.0], [f]), load=np.full((n + 1, 1), f), decoupling=how, order=3)
    return r.t, r.x[:, 0]


@pytest.mark.parametrize("horizon", [10.0, 20.0, 30.0, 38.0])
@pytest.mark.parametrize("path", ["modal", "batch", "coupled"])
def test_a_far_value_met_by_cancellation_is_warned_and_within_its_sensitivity(horizon, path):
    # Critically damped under a constant load f with eta(T) = f, the steady state: exact
    # f + (1 - f)(1 - t/T) e^-t. The far value is met by the load's response, so a relative
    # rounding eps of that response reaches t1 amplified ~e^T / T (the solution with eta(0) = 0,
    # eta(T) = 1): both paths returned 0.02-0.08 at T = 40 s (and 7e24 at 100 s) without a warning.
    f, n = 0.3, 100_000
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        t, x = _far_cancellation(path, horizon, f, n)
    ill = [w for w in caught if issubclass(w.category, tf.IllConditionedWarning)]
    sensitivity = dg.modal_far_sensitivity(1.0, 2.0, 1.0, horizon, x)
    # e^T f / max|x| with max|x| = 1: the figure is the continuous problem's, not the solver's
    assert sensitivity == pytest.approx(math.exp(horizon) * f, rel=1e-9)
    assert bool(ill) == (sensitivity > dg.FAR_SENSITIVITY), [str(w.message) for w in caught]
    err = float(np.max(np.abs(x - (f + (1 - f) * (1 - t / horizon) * np.exp(-t)))))
    # rounding amplified by the sensitivity, and the solver's own floor (~1e3 eps on 1e5 elements)
    assert err <= EPS * (sensitivity + 1e3), (err, sensitivity)


@pytest.mark.parametrize(
    ("path", "horizon"),
    [("modal", 40.0), ("modal", 60.0), ("modal", 100.0), ("batch", 40.0), ("batch", 100.0), ("coupled", 40.0)],
)
def test_a_far_value_met_by_cancellation_beyond_float64_is_refused_on_every_path(path, horizon):
    # eps e^T f >= 10 (T = 40 s: 15.7; the answer had 2-8 % errors there, and 1.9 at 45 s, 1e3 at
    # 50 s, 7e24 at 100 s): no digit is assured, so the solve refuses instead of warning.
    assert EPS * math.exp(horizon) * 0.3 >= dg.FAR_REFUSAL
    with pytest.raises(tf.SingularSystemError, match=r"two-point problem too ill conditioned as posed for float64: .* amplified"):
        _far_cancellation(path, horizon, 0.3, 100_000)


def test_a_far_value_the_free_motion_must_reach_is_not_warned():
    # eta(0) = 0, eta(T) = 1 over 30 decay times: the answer itself is ~e^29 / 30, so rounding
    # is relative to it and nothing is amplified.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        s = tf.solve_modal(omega2=1.0, damping=2.0, t_span=(0.0, 30.0), n_elements=100_000, order=3, boundary=(0.0, 1.0))
    exact = closed_form(1.0, 2.0, 1.0, s.t, boundary=(0.0, 1.0))
    assert np.max(np.abs(s.eta - exact)) / np.max(np.abs(exact)) < 1e3 * EPS
    assert dg.modal_far_sensitivity(1.0, 2.0, 1.0, 30.0, s.eta) < 1e3


def test_a_loaded_coupled_two_point_problem_beyond_float64_is_refused_with_its_reason():
    # The same problem over 100 decay times: the far value reaches t1 through e^-100 against the
    # load's response, past what float64 can cancel (the modal path returned 7e24 here).
    f, n = 0.3, 100_000
    m = tf.SuspensionModel(mass=[[1.0]], damping=[[2.0]], stiffness=[[1.0]])
    with pytest.raises(tf.SingularSystemError, match=r"loaded two-point problem .* e\^-100 against the load's response"):
        tf.forced_response(m, (0.0, 100.0), n, boundary=([1.0], [f]), load=np.full((n + 1, 1), f), decoupling="coupled", order=3)


# ---- stability of the time elements --------------------------------------------------------


@pytest.mark.parametrize("order", [1, 2, 3])
def test_element_growth_is_the_decay_of_the_solvers_own_march(order):
    # A damped mode at omega h = 1 (complex roots z, conj(z)): the solver's nodal values obey
    # Q_j = eta_{j+1}^2 - 2 Re(z) eta_{j+1} eta_j + |z|^2 eta_j^2 = const |z|^(2 j), so the
    # ratio of Q over many elements measures |z| of the rows the solver marched.
    c, k, n = 0.6, 1.0, 400
    warnings.simplefilter("ignore", tf.CoarseMeshWarning)  # omega h = 1: coarse by design
    rho = dg.element_growth(1.0, c, k, 1.0, order)
    e = np.array(tf.element_matrix(1.0, c, k, 1.0, order=order))
    z = np.roots([e[0, 1], e[1, 1] + e[0, 0], e[1, 0]])
    assert np.iscomplexobj(z) and abs(z[0]) == pytest.approx(rho, rel=1e-12)
    eta = tf.solve_modal(omega2=k, damping=c, t_span=(0.0, n), n_elements=n, initial=(1.0, 0.0), order=order).eta
    q = eta[1:] ** 2 - 2.0 * z[0].real * eta[1:] * eta[:-1] + rho**2 * eta[:-1] ** 2
    measured = (q[300] / q[10]) ** (1.0 / (2 * 290))
    assert measured == pytest.approx(rho, rel=1e-9)
    assert rho == pytest.approx(math.exp(-0.3), abs=0.05)  # the exact decay per element e^(-c h / 2)


def test_linear_elements_are_stable_up_to_omega_h_sqrt_12():
    # The rows of undamped linear elements: (1 + s/6) (eta_{i-1} + eta_{i+1}) = (2 - 2 s/3) eta_i,
    # s = (omega h)^2; complex roots on the unit circle iff s < 12.
    limit = math.sqrt(12.0)
    assert dg.element_growth(1.0, 0.0, (limit * (1 - 1e-6)) ** 2, 1.0, 1) == pytest.approx(1.0, abs=1e-12)
    assert dg.element_growth(1.0, 0.0, (limit * (1 + 1e-3)) ** 2, 1.0, 1) > 1.0 + 1e-3
    # at any damping (an overdamped mode's fast root tends to -1 and passes it at the same limit)
    for c in (0.6, 50.0, 500.0):
        assert dg.element_growth(1.0, c, (limit * 0.999) ** 2, 1.0, 1) <= 1.0
        assert dg.element_growth(1.0, c, (limit * 1.01) ** 2, 1.0, 1) > 1.0
    # scale-free: the same rows for m, c, k and h scaled together
    assert dg.element_growth(1e-200, 0.6e-200, 16e-200, 1.0, 2) == dg.element_growth(1.0, 0.6, 16.0, 1.0, 2)


@pytest.mark.parametrize(("order", "omega_h"), [(1, 3.5), (2, 3.4), (2, 10.0), (3, 30.0)])
def test_a_mesh_the_elements_cannot_march_stably_is_refused(order, omega_h):
    # Before: CoarseMeshWarnings and max|eta| of 2.6e28 (order 1, 3.5), 8.2e16 (order 2, 3.4),
    # 5.2e191 (order 2, 10) or an overflow error (order 3, 30), on 400 undamped elements.
    n = 400
    warnings.simplefilter("ignore", tf.CoarseMeshWarning)  # (the rate * h warning comes first)
    with pytest.raises(tf.UnstableMeshError, match=r"^mesh too coarse to be stable for the mode: elements of degree"):
        tf.solve_modal(omega2=omega_h**2, damping=0.0, t_span=(0.0, n), n_elements=n, initial=(1.0, 0.0), order=order)
    # a two-point problem too (end values 1 and 0.5 gave max|eta| of 3.5e14 at order 1, 3.5)
    with pytest.raises(tf.UnstableMeshError, match=r"^mesh too coarse to be stable for the mode"):
        tf.solve_modal(omega2=omega_h**2, damping=0.0, t_span=(0.0, n), n_elements=n, boundary=(1.0, 0.5), order=order)
    with pytest.raises(tf.UnstableMeshError, match=r"^mode 1: mesh too coarse to be stable"):
        tf.free_response(
            tf.SuspensionModel.chain([1.0], [], [], [omega_h**2], [0.0]), (0.0, n), n, initial=([1.0], [0.0]), order=order
        )


@pytest.mark.parametrize(("order", "omega_h"), [(1, 3.4), (2, 3.0), (2, 6.0), (3, 10.0)])
def test_a_coarse_but_stable_mesh_is_warned_and_bounded(order, omega_h):
    # Stable rows (|z| = 1 undamped): the march stays within the start's energy bound, however
    # coarse (its phase is wrong: a CoarseMeshWarning says so).
    n = 400
    with pytest.warns(tf.CoarseMeshWarning):
        s = tf.solve_modal(omega2=omega_h**2, damping=0.0, t_span=(0.0, n), n_elements=n, initial=(1.0, 0.0), order=order)
    assert np.max(np.abs(s.eta)) < 10.0


def _march(nodes, omega2, order):
    """The core's march of (1, 0) on ``nodes``, without the Python layer's checks: what a
    refused mesh would have returned."""
    eta, _, _, _ = _core.solve_modal(
        mass=1.0, damping=0.0, omega2=omega2, mesh=_core.Mesh(t1=nodes[0], t2=nodes[-1], n_elements=nodes.size - 1, nodes=nodes),
        conditions=_core.Conditions(kind=_core.ConditionKind.INITIAL, first=1.0, second=0.0), load=None, order=order,
        options=_core.Options(
            method=_core.Method.AUTO, pivoting=_core.Pivoting.AUTO, derivatives=_core.Derivatives.NONE,
            check_residual=False, threads=None,
        ),
    )  # fmt: skip
    return float(np.max(np.abs(eta)))


@pytest.mark.parametrize(("order", "omega_h"), [(2, 3.3), (3, 3.152), (3, 7.08)])
def test_the_bands_of_growth_below_the_last_limit_are_refused(order, omega_h):
    # Degrees 2 and 3 grow in bands below their last limit (benches/stability_bands.py); degree 3
    # at omega h = 7.08 marched (1, 0) on 400 undamped elements to 1e64.
    n = 400
    nodes = np.arange(n + 1) * 1.0
    rho = dg.element_growth(1.0, 0.0, omega_h**2, 1.0, order)
    assert rho > 1.005
    # the march grows as the figure says: within two factors of rho of rho^(n - 1)
    assert _march(nodes, omega_h**2, order) == pytest.approx(rho ** (n - 1), rel=rho**2)
    warnings.simplefilter("ignore", tf.CoarseMeshWarning)
    with pytest.raises(tf.UnstableMeshError, match=r"^mesh too coarse to be stable for the mode: elements of degree"):
        tf.solve_modal(omega2=omega_h**2, t_span=(0.0, n), n_elements=n, initial=(1.0, 0.0), order=order)


def test_explicit_nodes_count_only_the_elements_that_grow():
    # omega = 1 on 1000 elements of 0.01 s, then m elements of omega h = 3.6 (degree 1): the
    # spurious solution grows across the m long elements only. Before, every one of the 1000 + m
    # elements was taken at the longest length (one 4 s element: "1.19e258 over the 1001
    # elements"), and a mesh whose march stays within 1.6 of the start was refused.
    warnings.simplefilter("ignore", tf.CoarseMeshWarning)
    fine = np.arange(1001) * 0.01
    lone = np.r_[fine, 14.0]  # one element at omega h = 4
    s = tf.solve_modal(omega2=1.0, nodes=lone, initial=(1.0, 0.0))
    assert np.max(np.abs(s.eta)) < 2.0
    rho = dg.element_growth(1.0, 0.0, 3.6**2, 1.0, 1)
    marched = {}
    for m in (5, 20, 50):
        nodes = np.r_[fine, 10.0 + 3.6 * np.arange(1, m + 1)]
        chk = dg.check_mode(1.0, 0.0, 1.0, 0.0, nodes[-1], 3.6, 1, "initial", nodes.size - 1, dg.Lengths(nodes))
        assert chk.growing_elements == m and chk.growth == pytest.approx(rho ** (m - 1), rel=1e-9)
        assert chk.split_nodes == 3 * m  # three more nodes in each 3.6 s element: four of omega h = 0.9
        marched[m] = _march(nodes, 1.0, 1)
        # the march's maximum: the figure times the amplitude the fine-to-coarse step excites,
        # which is O(1) and the same for every m
        assert 1.0 < marched[m] / chk.growth < 3.0
        with pytest.raises(
            tf.UnstableMeshError, match=rf"^mesh too coarse to be stable for the mode: {m} of the {1000 + m} elements"
        ):
            tf.solve_modal(omega2=1.0, nodes=nodes, initial=(1.0, 0.0))
    # that amplitude aside, the growth across the long elements is rho per element: the spurious
    # root dominates (1e-3: the physical one, of amplitude 1, is 1/780 of the maximum at m = 20)
    assert marched[50] / marched[20] == pytest.approx(rho**30, rel=1e-3)
    # the longest element may be stable while shorter ones grow (degree 3: 3.152 in a band, 5 not)
    nodes = np.r_[0.0, np.cumsum(np.r_[np.full(400, 3.152), 5.0])]
    with pytest.raises(
        tf.UnstableMeshError, match=r"400 of the 401 elements of degree 3 \(the fastest-growing at omega h = 3.15"
    ):
        tf.solve_modal(omega2=1.0, nodes=nodes, initial=(1.0, 0.0), order=3)
    # the coupled path and the modal batch read the same lengths
    model = tf.SuspensionModel.chain([1.0], [], [], [1.0], [0.0])
    tf.free_response(model, nodes=lone, initial=([1.0], [0.0]), decoupling="coupled")
    with pytest.raises(tf.UnstableMeshError, match=r"5 of the 1005 elements"):
        tf.free_response(model, nodes=np.r_[fine, 10.0 + 3.6 * np.arange(1, 6)], initial=([1.0], [0.0]), decoupling="coupled")
    batch = tf.solve_modal_batch(omega2=[1.0, 1.0], nodes=lone, initial=([1.0, 1.0], [0.0, 0.0]), derivatives="none")
    assert np.max(np.abs(batch.eta)) < 2.0


FREE_FREE = tf.SuspensionModel.chain([100.0, 200.0, 50.0], [1e4, 2e4], [50.0, 80.0])


@pytest.mark.parametrize(
    ("decoupling", "horizon"),
    [("rayleigh", 3.0), ("rayleigh", 6.0), ("rayleigh", 10.0), ("diagonal", 20.0), ("diagonal", 30.0), ("diagonal", 40.0)],
)
def test_a_rigid_motion_as_a_modal_two_point_problem_is_warned_or_refused_where_rounding_grows(decoupling, horizon):
    """x = 0.1 + 0.5 t on every mass of a free-free chain: the boundary values reach its decaying
    modes only as the rounding of Phi^T M x (1e-16), which each mode's two-point problem
    amplifies by e^(decay T). The answer was 290 times off at 10 s (Rayleigh) and 315 times at
    40 s (diagonal) with no warning. Now the part those modes add is measured against the rest:
    a warning where it passes 1e6 eps, with that ratio, which bounds the error; a refusal where
    it reaches the answer's size."""
    a, b = np.full(3, 0.1), np.full(3, 0.1 + 0.5 * horizon)
    kw = {"boundary": (a, b), "decoupling": decoupling, "order": 2}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            r = tf.free_response(FREE_FREE, (0.0, horizon), int(1000 * horizon), **kw)
        except tf.SingularSystemError as exc:
            assert "no digit of the answer is assured" in str(exc)
            assert (decoupling, horizon) in (("rayleigh", 10.0), ("diagonal", 40.0))
            return
    err = float(np.max(np.abs(r.x - (0.1 + 0.5 * r.t[:, None])))) / float(np.max(np.abs(b)))
    said = [re.search(r"it makes (\S+) of the rest", str(w.message)) for w in caught if w.category is tf.IllConditionedWarning]
    ratios = [float(m.group(1)) for m in said if m is not None]
    if err > 1e6 * EPS:
        assert ratios, (err, [str(w.message) for w in caught])
    # the ratio is the rounding those modes add, measured: the error is that within the
    # discretisation's own (order 2 on 1 ms elements: far below)
    assert err <= 2.0 * max(ratios, default=1e6 * EPS) + 1e-9, (err, ratios)
