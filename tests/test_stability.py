"""Stability verdicts, the Lyapunov matrix and the paper's energy function."""

import subprocess
import sys
import warnings

import numpy as np
import pytest
import scipy.linalg
from tractor_fem import SuspensionModel

# Imported from the submodule: `tractor_fem.lyapunov` is the module, not the function, once
# the submodule has been imported by another route (see test_public_name_is_the_function).
from tractor_fem.lyapunov import energy_matrices, stability


@pytest.fixture(scope="module")
def paper_model():
    return SuspensionModel.paper()


def test_paper_model_exponentially_stable(paper_model):
    r = stability(paper_model)
    assert r.verdict == "exponentially stable" and r.is_exponentially_stable
    # state-matrix eigenvalues from SciPy's general eigensolver
    lam = scipy.linalg.eigvals(r.state_matrix)
    np.testing.assert_allclose(np.sort_complex(r.eigenvalues), np.sort_complex(lam), rtol=1e-12)
    assert r.max_real_part == pytest.approx(np.max(lam.real), rel=1e-10)
    assert r.max_real_part < 0
    # Lyapunov: A^T P + P A = -I with P > 0
    a, p = r.state_matrix, r.lyapunov
    assert p is not None and r.lyapunov_positive_definite
    assert np.linalg.norm(a.T @ p + p @ a + np.eye(4)) / (np.linalg.norm(a) * np.linalg.norm(p)) < 1e-12
    assert np.linalg.eigvalsh(p)[0] > 0
    # the energy function with cross term works for some eps
    assert r.eps_range is not None
    lo, hi = r.eps_range
    assert lo == 0.0 and hi > 0.0
    assert r.eps == pytest.approx(hi / 2)
    assert r.energy_positive_definite and r.energy_decay_ok
    assert r.energy_min_eigenvalue > 0 and r.decay_min_eigenvalue > 0


def test_state_matrix_layout(paper_model):
    a = stability(paper_model).state_matrix
    m, b, k = paper_model.mass, paper_model.damping, paper_model.stiffness
    np.testing.assert_array_equal(a[:2, :2], 0)
    np.testing.assert_array_equal(a[:2, 2:], np.eye(2))
    np.testing.assert_allclose(a[2:, :2], -np.linalg.solve(m, k), rtol=1e-15)
    np.testing.assert_allclose(a[2:, 2:], -np.linalg.solve(m, b), rtol=1e-15)


def test_energy_derivative_matches_W(paper_model):
    # V' = grad V . X' must equal -X^T W X for random states (checks the derivation).
    eps = 0.01
    p, w = energy_matrices(paper_model, eps)
    a = stability(paper_model).state_matrix
    rng = np.random.default_rng(3)
    for _ in range(5):
        x = rng.standard_normal(4)
        vdot = x @ p @ (a @ x)  # V = 1/2 X^T P X
        assert vdot == pytest.approx(-x @ w @ x, rel=1e-10, abs=1e-10)
    # V itself: 1/2 x'Mx' + 1/2 x'Kx + eps x'Mv
    m, k = paper_model.mass, paper_model.stiffness
    x, v = rng.standard_normal(2), rng.standard_normal(2)
    X = np.concatenate([x, v])
    assert 0.5 * X @ p @ X == pytest.approx(0.5 * v @ m @ v + 0.5 * x @ k @ x + eps * x @ m @ v, rel=1e-13)


def test_eps_range_against_scan(paper_model):
    r = stability(paper_model)
    hi = r.eps_range[1]
    for eps in np.geomspace(hi * 1e-4, hi * 10, 60):
        p, w = energy_matrices(paper_model, eps)
        both = np.linalg.eigvalsh(p)[0] > 0 and np.linalg.eigvalsh(w)[0] > 0
        if abs(eps / hi - 1) > 1e-6:
            assert both == (eps < hi), eps
    # closed form: eps_max = min(w1, lambda_min(B, M + B K^-1 B / 4))
    m, b, k = paper_model.mass, paper_model.damping, paper_model.stiffness
    w1 = np.sqrt(scipy.linalg.eigh(k, m, eigvals_only=True)[0])
    lam = scipy.linalg.eigh(b, m + 0.25 * b @ np.linalg.solve(k, b), eigvals_only=True)[0]
    assert hi == pytest.approx(min(w1, lam), rel=1e-10)
    # an explicit eps outside the range is reported as failing
    bad = stability(paper_model, eps=2 * hi)
    assert bad.verdict == "exponentially stable" and not bad.energy_decay_ok


def test_undamped_marginally_stable(paper_model):
    r = stability(paper_model.undamped())
    assert r.verdict == "marginally stable"
    assert abs(r.max_real_part) <= r.tolerance
    assert r.lyapunov is None and r.lyapunov_positive_definite is None
    assert r.eps_range is None and r.eps is None
    assert not r.energy_decay_ok


def test_negative_damping_unstable(paper_model):
    model = SuspensionModel(paper_model.mass, -paper_model.damping, paper_model.stiffness, allow_indefinite=True)
    r = stability(model)
    assert r.verdict == "unstable"
    assert r.max_real_part > 0.06  # mirror image of the damped spectrum
    assert r.lyapunov is None and r.eps_range is None


def test_rigid_body_mode_not_exponentially_stable():
    k = np.array([[1.0, -1.0], [-1.0, 1.0]])
    undamped = stability(SuspensionModel(np.diag([1.0, 2.0]), np.zeros((2, 2)), k))
    assert undamped.verdict != "exponentially stable"
    # zero stiffness and zero damping on the rigid mode: a Jordan block, position drifts linearly
    assert undamped.verdict == "unstable" and undamped.defective_on_axis
    damped = stability(SuspensionModel(np.diag([1.0, 2.0]), k, k))
    assert damped.verdict != "exponentially stable"
    assert damped.eps_range is None


def test_grounded_damper_on_rigid_mode_marginal():
    # K singular but B > 0: eigenvalue 0 is simple (the rest decays) -> marginally stable.
    k = np.array([[1.0, -1.0], [-1.0, 1.0]])
    r = stability(SuspensionModel(np.eye(2), np.eye(2), k))
    assert r.verdict == "marginally stable" and not r.defective_on_axis


def test_eps_validation(paper_model):
    with pytest.raises(ValueError, match="eps"):
        stability(paper_model, eps=-1.0)
    # eps K past float64: named (it was LAPACK's "Eigenvalues did not converge")
    with pytest.raises(ValueError, match=r"^eps: 1\.7e\+308 1/s puts the energy matrices P_eps, W\(eps\) beyond float64"):
        stability(paper_model, eps=1.7e308)
    with pytest.raises(TypeError, match="model"):
        stability("tractor")


def test_public_name_is_the_function():
    # In a fresh interpreter, with the submodule imported first by another route, the package's
    # `stability` is still the function and gives the verdict and spectrum computed here.
    code = (
        "import tractor_fem.lyapunov as ly, tractor_fem as tf; "
        "assert tf.stability is ly.stability, tf.stability; "
        "r = tf.stability(tf.SuspensionModel.paper()); "
        "print(r.verdict); print(repr(float(r.max_real_part)))"
    )
    res = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    verdict, max_re = res.stdout.splitlines()
    here = stability(SuspensionModel.paper())
    assert verdict == here.verdict == "exponentially stable"
    assert float(max_re) == here.max_real_part
    lam = scipy.linalg.eigvals(here.state_matrix)
    assert float(max_re) == pytest.approx(np.max(lam.real), rel=1e-12)


def test_state_matrix_is_the_modal_one(paper_model):
    from tractor_fem.modal import state_matrix

    np.testing.assert_array_equal(stability(paper_model).state_matrix, state_matrix(paper_model))


@pytest.mark.parametrize("mass", [1e-20, 1e-100, 1e-300])
def test_slow_modes_below_the_rounding_of_the_state_matrix_are_judged_by_the_energy(mass):
    # m x'' + x' + x = 0 with m << 1: lambda = -1 and about -1/m, both negative. eig of the state
    # matrix has an absolute error of eps ||A|| = eps / m, far above 1: it returns 0 for the slow
    # one, which sat on the axis within its tolerance ("marginally stable"), and below m = 1e-160
    # counted as defective ("unstable"). The energy function V = 1/2 X^T P_eps X, V' = -X^T W X
    # with both positive definite (checked after scaling each to a unit diagonal) proves the decay.
    res = stability(SuspensionModel(mass, 1.0, 1.0))
    assert res.verdict == "exponentially stable"
    assert res.energy_positive_definite and res.energy_decay_ok
    assert res.lyapunov is None  # P of the state matrix would carry its rounding only
    p, w = energy_matrices(SuspensionModel(mass, 1.0, 1.0), res.eps)
    assert np.linalg.eigvalsh(w)[0] > 0.1 and np.linalg.cholesky(p) is not None
    # the energy does not decide against the eigenvalues: an undamped model stays marginal,
    # negative damping unstable (its W is indefinite), an undamped free-free pair (a rigid mode
    # that drifts; K singular, so P_eps is not definite) unstable
    assert stability(SuspensionModel(mass, 0.0, 1.0)).verdict == "marginally stable"
    assert stability(SuspensionModel(mass, -1.0, 1.0, allow_indefinite=True)).verdict == "unstable"
    assert stability(SuspensionModel.chain([1.0, 1.0], [1.0], [0.0])).verdict == "unstable"


def test_the_energy_decides_only_where_rounding_leaves_the_sign_open():
    # A damping ratio below RTOL = 1e-9 is resolved by the eigenvalues (Re = -5e-11 against a
    # rounding of about 1e-16) and counts as none, as before: marginally stable, though the
    # energy function would prove the decay.
    light = stability(SuspensionModel(1.0, 1e-10, 1.0))
    assert light.verdict == "marginally stable" and light.energy_decay_ok
    # Several masses, one of them 1e-20 or 1e-300 kg: two decoupled copies of m x'' + x' + x = 0
    # and a grounded chain. The default eps needs the same scaled definiteness test (eps_max was
    # None, so no eps was tried: "marginally stable", or "unstable" at 1e-300).
    for model in (
        SuspensionModel(np.diag([1e-20, 1.0]), np.eye(2), np.eye(2)),
        SuspensionModel(np.diag([1e-300, 1.0]), np.eye(2), np.eye(2)),
        SuspensionModel.chain([1e-20, 1.0], [1.0], [1.0], [1.0, 1.0], [1.0, 1.0]),
    ):
        res = stability(model)
        assert res.verdict == "exponentially stable" and res.eps_range is not None
        # the fields agree with the proof: no defective eigenvalue on the axis, both forms definite
        assert not res.defective_on_axis and res.energy_positive_definite and res.energy_decay_ok
    # K singular to rounding (a scaled free pair with grounded dampers: its rigid mode keeps its
    # position): no V of this form, and no LinAlgError from K^-1 B
    tiny = 1e-30
    free = SuspensionModel(np.eye(2) * tiny, np.eye(2) * tiny, np.array([[1.0, -1.0], [-1.0, 1.0]]) * tiny)
    res = stability(free)
    assert res.verdict == "marginally stable" and res.eps_range is None


def test_the_lyapunov_solvers_warnings_stay_in_their_thread(paper_model, monkeypatch):
    # stability gives each warning of the Lyapunov solve again as IllConditionedWarning. Two
    # threads held inside that solve while a third raises its own warnings in its capture: each
    # warning ends where it was raised, and the warnings state is left as found
    # (warnings.catch_warnings(record=True) took the third thread's warning into the list of the
    # last caller to open it, and its exit put back the capture's router the third had removed).
    from thread_warnings import Hold, overlapping
    from tractor_fem.errors import IllConditionedWarning

    p_ref = stability(paper_model).lyapunov
    solve = scipy.linalg.solve_continuous_lyapunov
    hold = Hold(2)

    def held(a, q):  # the solver, warning as LAPACK's trsyl does of a perturbed problem
        warnings.warn(f"perturbed in caller {hold.caller}", RuntimeWarning, stacklevel=1)
        hold.here()
        return solve(a, q)

    monkeypatch.setattr(scipy.linalg, "solve_continuous_lyapunov", held)
    seen = overlapping(hold, lambda i: stability(paper_model), [("the other thread's", UserWarning)])
    assert seen.others == ["the other thread's"]
    assert seen.shown == [
        (f"Lyapunov matrix P may be inaccurate: perturbed in caller {i}", IllConditionedWarning) for i in range(2)
    ]
    assert seen.restored and seen.errors == []
    for res in seen.results:
        np.testing.assert_array_equal(res.lyapunov, p_ref)
