"""Modal analysis against the paper's Table 3, SciPy/LAPACK and LAPACK-style residuals."""

import math

import numpy as np
import pytest
import scipy.linalg
from tractor_fem import SuspensionModel, modal_analysis
from tractor_fem.modal import PAPER_TABLE3, table3

EPS = np.finfo(float).eps


@pytest.fixture(scope="module")
def paper():
    return modal_analysis(SuspensionModel.paper())


def test_table3_within_two_percent(paper):
    rows = table3(paper)
    assert [r[0] for r in rows] == list(PAPER_TABLE3)
    for name, ours, ref, unit in rows:
        # The paper prints 4-5 significant digits; its smallest entry Bn[0,0] = 0.0034 carries a
        # rounding error of up to 0.00005 (1.5 %), so 2 % relative is the honest tolerance for
        # every entry (the fitted parameters reproduce the table to 1.6 %).
        assert ours == pytest.approx(ref, rel=0.02), (name, ours, ref, unit)
    assert dict((r[0], r[3]) for r in rows)["w1"] == "rad/s"
    assert paper.table3() == rows


def test_table3_entries_exact_for_unit_entries(paper):
    assert paper.X[0, 0] == 1.0 and paper.X[0, 1] == 1.0
    assert paper.phi[1, 0] == 1.0 and paper.phi[0, 1] == 1.0  # mode 2 stays [1, -1.4645]
    assert paper.phi[1, 1] < 0


def test_against_scipy_eigh(paper):
    model = SuspensionModel.paper()
    lam = scipy.linalg.eigh(model.stiffness, model.mass, eigvals_only=True)
    np.testing.assert_allclose(paper.omega2, lam, rtol=1e-13)
    np.testing.assert_allclose(paper.omega, np.sqrt(lam), rtol=1e-13)
    np.testing.assert_allclose(paper.frequency_hz, np.sqrt(lam) / (2 * np.pi), rtol=1e-13)
    np.testing.assert_allclose(paper.modal_stiffness / paper.modal_mass, paper.omega2, rtol=1e-12)


def _residual_ratios(model, analysis):
    m, k = model.mass, model.stiffness
    phi = analysis.phi_hat
    n = model.n_dof
    ortho = np.linalg.norm(phi.T @ m @ phi - np.eye(n)) / (n * EPS)
    res = max(
        np.linalg.norm(k @ phi[:, i] - analysis.omega2[i] * (m @ phi[:, i]))
        / (np.linalg.norm(k, 2) * np.linalg.norm(phi[:, i]) * EPS)
        for i in range(n)
    )
    return ortho, res


def test_mass_orthonormality_and_eigen_residual(paper):
    ortho, res = _residual_ratios(SuspensionModel.paper(), paper)
    assert ortho < 30 and res < 30


def test_random_models_residuals():
    rng = np.random.default_rng(1)
    for n in (1, 3, 6, 10):
        a = rng.standard_normal((n, n))
        m = a @ a.T + n * np.eye(n)
        c = rng.standard_normal((n, n))
        k = c @ c.T
        model = SuspensionModel(m, np.zeros((n, n)), k)
        an = modal_analysis(model)
        ortho, res = _residual_ratios(model, an)
        assert ortho < 30 and res < 30, (n, ortho, res)
        assert np.all(np.diff(an.omega) >= 0)


def test_generalized_matrices(paper):
    model = SuspensionModel.paper()
    phi = paper.phi_hat
    np.testing.assert_allclose(phi.T @ model.stiffness @ phi, np.diag(paper.omega2), atol=1e-12 * paper.omega2[-1])
    np.testing.assert_allclose(paper.generalized_damping, phi.T @ model.damping @ phi, rtol=1e-14, atol=1e-16)
    np.testing.assert_allclose(paper.phi_hat, paper.phi / np.sqrt(paper.modal_mass), rtol=1e-15)


def test_decouplings(paper):
    model = SuspensionModel.paper()
    phi = paper.phi_hat
    b = model.damping
    ray = np.array([phi[:, i] @ b @ phi[:, i] / (phi[:, i] @ phi[:, i]) for i in range(2)])
    np.testing.assert_allclose(paper.modal_damping, ray, rtol=1e-13)
    np.testing.assert_allclose(paper.zeta, ray / (2 * paper.omega), rtol=1e-13)
    assert paper.zeta[1] > 1.0  # mode 2 overdamped (paper section 3)
    diag = modal_analysis(model, decoupling="diagonal")
    np.testing.assert_allclose(diag.modal_damping, np.diag(paper.generalized_damping), rtol=1e-14)
    np.testing.assert_allclose(diag.rayleigh_damping, ray, rtol=1e-13)
    with pytest.raises(ValueError, match="decoupling"):
        modal_analysis(model, decoupling="exact")
    with pytest.raises(TypeError, match="model"):
        modal_analysis(np.eye(2))


def test_non_proportional_damping_diagnostics(paper):
    bn = paper.generalized_damping
    assert paper.coupling_ratio == pytest.approx(abs(bn[0, 1]) / abs(bn[1, 1]), rel=1e-14)
    assert 0.1 < paper.coupling_ratio < 0.13  # paper: 0.0156 / 0.1349 = 0.116
    assert paper.commutation_residual > 0.05
    und = modal_analysis(SuspensionModel.paper().undamped())
    assert und.coupling_ratio == 0.0 and und.commutation_residual == 0.0
    # Rayleigh damping B = a M + b K is proportional: no coupling, commuting.
    model = SuspensionModel.paper()
    prop = model.with_damping(0.3 * model.mass + 0.002 * model.stiffness)
    an = modal_analysis(prop)
    assert an.coupling_ratio < 1e-13 and an.commutation_residual < 1e-13
    np.testing.assert_allclose(np.diag(an.generalized_damping), 0.3 + 0.002 * an.omega2, rtol=1e-12)


def test_to_modal_and_back(paper):
    model = SuspensionModel.paper()
    x = np.array([0.01, -0.02])
    eta = paper.to_modal(x)
    np.testing.assert_allclose(eta, paper.phi_hat.T @ model.mass @ x, rtol=1e-14)
    np.testing.assert_allclose(paper.to_physical(eta), x, rtol=1e-13)
    xs = np.random.default_rng(0).standard_normal((7, 2))
    etas = paper.to_modal(xs)
    assert etas.shape == (7, 2)
    np.testing.assert_allclose(etas[3], paper.to_modal(xs[3]), rtol=1e-14)
    np.testing.assert_allclose(paper.to_physical(etas), xs, rtol=1e-12, atol=1e-15)
    with pytest.raises(ValueError, match="x"):
        paper.to_modal(np.zeros(3))
    with pytest.raises(ValueError, match="eta"):
        paper.to_physical(np.zeros((4, 3)))


def test_free_free_model_gives_zero_not_nan():
    k = 1000.0 * np.array([[1.0, -1.0], [-1.0, 1.0]])
    model = SuspensionModel(np.diag([425.0, 225.0]), np.zeros((2, 2)), k)
    an = modal_analysis(model)
    assert an.omega[0] == 0.0 and an.omega2[0] == 0.0
    assert np.all(np.isfinite(an.omega)) and np.all(np.isfinite(an.phi_hat))
    np.testing.assert_allclose(an.X[:, 0], [1.0, 1.0], rtol=1e-12)  # rigid translation
    assert an.omega[1] == pytest.approx(np.sqrt(1000.0 * (1 / 425 + 1 / 225)), rel=1e-13)
    assert np.isnan(an.zeta[0])  # B_i = 0 and w_i = 0: no critical damping (documented)
    damped = modal_analysis(model.with_damping(np.diag([1.0, 0.0])))
    assert damped.zeta[0] == np.inf


def test_repeated_frequencies_still_mass_orthonormal():
    m = np.diag([2.0, 2.0, 3.0])
    k = np.diag([8.0, 8.0, 3.0])  # w^2 = 1, 4, 4
    model = SuspensionModel(m, np.zeros((3, 3)), k)
    an = modal_analysis(model)
    np.testing.assert_allclose(an.omega2, [1.0, 4.0, 4.0], rtol=1e-14)
    ortho, res = _residual_ratios(model, an)
    assert ortho < 30 and res < 30


def test_zero_first_entry_scaled_by_largest():
    # Mode 1 of this uncoupled model is [0, 1]: X scaled by its largest entry.
    model = SuspensionModel(np.eye(2), np.zeros((2, 2)), np.diag([4.0, 1.0]))
    an = modal_analysis(model)
    np.testing.assert_array_equal(an.X[:, 0], [0.0, 1.0])
    np.testing.assert_array_equal(an.X[:, 1], [1.0, 0.0])


def test_deterministic_sign():
    model = SuspensionModel.paper()
    a1 = modal_analysis(model)
    a2 = modal_analysis(SuspensionModel(model.mass[::-1, ::-1], model.damping[::-1, ::-1], model.stiffness[::-1, ::-1]))
    np.testing.assert_allclose(np.max(a2.phi, axis=0), 1.0)
    np.testing.assert_allclose(a1.omega, a2.omega, rtol=1e-13)
    assert not a1.phi.flags.writeable


@pytest.mark.parametrize("n", [0, 1, 5, 2**14 + 3, 50_001])
@pytest.mark.parametrize("q,p", [(2, 2), (3, 2), (1, 4)])
def test_superpose_equals_the_sum_of_products(n, q, p):
    """``superpose`` against the product written out as the same ordered sum of products (so the
    comparison is exact), for a C-order history, the transpose of a C-order array (read in place)
    and a strided view (copied first)."""
    from tractor_fem.modal import superpose

    rng = np.random.default_rng(n + 10 * q + p)
    w = rng.standard_normal((q, p))
    rows = rng.standard_normal((n, q))
    expect = np.zeros((n, p))
    for k in range(q):
        expect = expect + rows[:, k : k + 1] * w[k]
    wide = rng.standard_normal((n, 2 * q))
    wide[:, ::2] = rows
    for history in (rows, np.ascontiguousarray(rows.T).T, wide[:, ::2]):
        out, finite = superpose(history, w)
        assert finite and out.flags.c_contiguous and out.shape == (n, p)
        np.testing.assert_array_equal(out, expect)


def test_superpose_flags_overflow_and_refuses_shapes():
    from tractor_fem.modal import superpose

    out, finite = superpose(np.full((3, 2), 1e308), np.full((2, 2), 10.0))
    assert not finite and np.isinf(out).all()
    with pytest.raises(ValueError, match="do not chain"):
        superpose(np.ones((3, 2)), np.ones((3, 2)))


@pytest.mark.parametrize(
    "model",
    [
        SuspensionModel(np.eye(2), np.diag([4.0, 4.8]), np.diag([1.0, 4.0])),  # (1 rad/s, zeta 2), (2, 1.2)
        SuspensionModel(np.eye(2), np.diag([5.0, 4.0]), np.diag([0.0, 1.0])),  # a damped rigid mode, (1, 2)
        SuspensionModel.chain([100.0, 200.0], [1e4], [1e4]),  # free-free, B = K: a rigid mode, (12.2, 6.1)
        SuspensionModel.chain([100.0, 200.0, 50.0], [1e4, 2e4], [3e3, 6e3], [5e3, 0.0, 0.0], [1.5e3, 0.0, 0.0]),  # B = 0.3 K
    ],
)
def test_exact_modes_of_proportional_damping_are_the_decoupled_ones_overdamped_too(model):
    """The docstring's promise for proportional damping, with overdamped modes: the real roots
    were paired i-th smallest with i-th of the larger half, which gave (0.99928, 2.00145) for
    modes of 1 and 2 rad/s, 1.157 rad/s and zeta 2.276 for (1, 2) beside a rigid mode, and
    2.3e-8 / 8.0e-7 rad/s with zeta 2.2e7 for a free-free chain. The decoupled values are the
    roots' own: omega_i^2 = l1 l2, B_i = -(l1 + l2)."""
    ma = modal_analysis(model, "diagonal")
    np.testing.assert_allclose(ma.exact_frequency, ma.omega, rtol=1e-10, atol=1e-7 * float(np.max(ma.omega)))
    elastic = ma.omega > 0
    np.testing.assert_allclose(ma.exact_zeta[elastic], ma.zeta[elastic], rtol=1e-10)


def test_a_rigid_mode_without_damping_has_no_damping_ratio_whatever_the_rounding():
    """B 1 = 0 on a free-free chain: its rigid mode's modal damping came out -8.3e-15 (Rayleigh)
    and 6.4e-33 (diagonal), so its zeta was -inf or inf by rounding; no damping is nan."""
    model = SuspensionModel.chain([100.0, 200.0], [1e4], [100.0])
    for decoupling in ("rayleigh", "diagonal"):
        ma = modal_analysis(model, decoupling)
        assert ma.modal_damping[0] == 0.0 and math.isnan(ma.zeta[0]), (decoupling, ma.modal_damping)


@pytest.mark.parametrize("c", [5e3, 1e4, 1e5])
def test_a_heavily_overdamped_mode_keeps_its_slow_root(c):
    """1 DOF, m = k = 1: the slow root k / c (2e-4 1/s at zeta 5000) lies within sqrt(eps) of
    the fast one, and was snapped to 0 as a rigid mode's is (exact_frequency 0, zeta inf)."""
    ma = modal_analysis(SuspensionModel([[1.0]], [[c]], [[1.0]]))
    # the slow root carries the eigen-solver's rounding relative to the fast one: eps c^2
    assert ma.exact_frequency[0] == pytest.approx(1.0, rel=10 * EPS * c**2)
    assert ma.exact_zeta[0] == pytest.approx(c / 2.0, rel=10 * EPS * c**2)
