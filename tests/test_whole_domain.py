"""Whole-domain polynomial Galerkin (paper Algorithm 1) against the closed-form two-point
solution; conditioning of the monomial vs the Legendre basis."""

import itertools

import numpy as np
import pytest
from tractor_fem import SingularSystemError, solve_whole_domain
from tractor_fem.whole_domain import whole_domain_matrix

# The monomial basis is ill conditioned by design (the paper's point, measured here); its
# IllConditionedWarning is asserted in test_error_bounds.py.
pytestmark = pytest.mark.filterwarnings(
    "ignore:whole-domain system .*basis='monomial'.* ill conditioned:tractor_fem.IllConditionedWarning"
)

K, C = 7.4789, 1.0061  # mode 1 of the paper: w1^2 and B1 (Table 3)
T = 2.0
BC = (1.0, 0.3)
TT = np.linspace(0.0, T, 401)


def exact(t, k=K, c=C, span=(0.0, T), bc=BC):
    """Underdamped two-point solution eta = exp(-a t) (A cos(wd t) + B sin(wd t)), shifted to t1."""
    t1, t2 = span
    a = c / 2.0
    wd = np.sqrt(k - a * a)
    h = t2 - t1
    A = bc[0]
    Bc = (bc[1] * np.exp(a * h) - A * np.cos(wd * h)) / np.sin(wd * h)
    s = np.asarray(t) - t1
    e = np.exp(-a * s)
    eta = e * (A * np.cos(wd * s) + Bc * np.sin(wd * s))
    deta = e * ((-a * A + wd * Bc) * np.cos(wd * s) + (-a * Bc - wd * A) * np.sin(wd * s))
    return eta, deta


def err(n, basis, **kw):
    sol = solve_whole_domain(omega2=K, damping=C, t_span=(0.0, T), n_terms=n, boundary=BC, basis=basis, t_eval=TT, **kw)
    return sol, float(np.max(np.abs(sol.eta - exact(TT)[0])))


def test_monomial_condition_number_explodes():
    conds = [err(n, "monomial")[0].condition_number for n in (4, 8, 12, 16)]
    # measured: 1.2e3, 8.2e7, 2.4e14, 9.3e19
    assert all(b > a for a, b in itertools.pairwise(conds))
    assert conds[-1] / conds[0] > 1e6
    assert conds[-1] > 1e15


def test_legendre_condition_number_stays_modest():
    ns = np.array([8, 12, 16, 20, 24, 30])
    conds = np.array([err(int(n), "legendre")[0].condition_number for n in ns])
    # measured: 2.8e2 (n=8) ... 1.4e4 (n=30); it grows like n^3, not exponentially: the
    # residual rows hold int P_i P_j'' = j(j+1) - i(i+1) = O(n^2) times 2/(t2 - t1) factors.
    assert conds[-1] < 1e5
    slope = np.polyfit(np.log(ns), np.log(conds), 1)[0]
    assert 2.0 < slope < 3.5
    mono = err(16, "monomial")[0].condition_number
    assert mono > 1e12 * conds[2]


def test_legendre_converges_spectrally():
    ns = [6, 8, 10, 12, 14, 16]
    errors = np.array([err(n, "legendre")[1] for n in ns])
    # measured: 4.1e-2, 5.9e-4, 2.9e-6, 1.3e-7, 2.4e-9, 2.4e-11: faster than any power of n
    rates = errors[1:] / errors[:-1]
    assert np.all(rates < 0.05)
    assert err(30, "legendre")[1] < 1e-10
    assert err(30, "legendre")[1] < 1e-13  # measured 4.8e-15


def test_monomial_error_stalls():
    mono = {n: err(n, "monomial")[1] for n in (16, 20, 24, 30)}
    # the monomial error never gets below ~1e-9 (measured 4e-9 .. 8e-5) while Legendre reaches 1e-15
    assert min(mono.values()) > 1e-10
    assert mono[30] > 1e4 * err(30, "legendre")[1]


def test_bases_agree_in_exact_arithmetic_regime():
    # Same trial and test spaces: while the monomial system is well conditioned, same polynomial.
    for n in (4, 6, 8):
        a = err(n, "monomial")[0]
        b = err(n, "legendre")[0]
        np.testing.assert_allclose(a.eta, b.eta, rtol=0, atol=1e-9)


def test_boundary_values_and_derivatives():
    sol, _ = err(24, "legendre")
    assert sol.eta[0] == pytest.approx(BC[0], abs=1e-14)
    assert sol.eta[-1] == pytest.approx(BC[1], abs=1e-14)
    np.testing.assert_allclose(sol.eta_dot, exact(TT)[1], atol=1e-11)
    # the ODE itself holds pointwise to spectral accuracy
    res = sol.eta_ddot + C * sol.eta_dot + K * sol.eta
    assert np.max(np.abs(res)) < 1e-9
    np.testing.assert_allclose(sol(TT, 1), sol.eta_dot, rtol=1e-14)


def test_tau_orthogonality_of_the_residual():
    # The kept equations are the exact weighted residuals: R is orthogonal to P_0 .. P_{n-3}.
    n = 10
    sol = solve_whole_domain(omega2=K, damping=C, t_span=(0.0, T), n_terms=n, boundary=BC, basis="legendre")
    x, w = np.polynomial.legendre.leggauss(n + 2)
    t = (x + 1.0) * T / 2.0
    res = sol(t, 2) + C * sol(t, 1) + K * sol(t)
    proj = [np.sum(w * res * np.polynomial.legendre.Legendre.basis(i)(x)) for i in range(n - 2)]
    assert np.max(np.abs(proj)) < 1e-12
    full = [np.sum(w * res * np.polynomial.legendre.Legendre.basis(i)(x)) for i in range(n)]
    assert np.max(np.abs(full[n - 2 :])) > 1e-6  # the two dropped equations are not satisfied


def test_monomial_matrix_uses_readme_formulas():
    n, t1, t2 = 5, 0.5, 1.5
    m, c, k = 2.0, 0.7, 3.0
    s = whole_domain_matrix(omega2=k, damping=c, t_span=(t1, t2), n_terms=n, mass=m)
    t1, t2 = 0.0, t2 - t1  # monomials in t - t1: the README formulas on the translated window
    for i in range(n - 2):
        for j in range(n):
            k1 = i * j * (t2 ** (i + j - 1) - t1 ** (i + j - 1)) / (i + j - 1) if i * j else 0.0
            k2 = j * (t2 ** (i + j) - t1 ** (i + j)) / (i + j) if j else 0.0
            k3 = (t2 ** (i + j + 1) - t1 ** (i + j + 1)) / (i + j + 1)
            bt = t2**i * j * t2 ** (j - 1) - t1**i * j * t1 ** (j - 1) if j else 0.0
            assert s[i, j] == pytest.approx(-m * k1 + c * k2 + k * k3 + m * bt, rel=1e-13)
    np.testing.assert_allclose(s[-2], t1 ** np.arange(n))
    np.testing.assert_allclose(s[-1], t2 ** np.arange(n))


@pytest.mark.parametrize("basis", ["monomial", "legendre"])
def test_shifted_window_and_mass(basis):
    # m eta'' + c eta' + k eta with m = 4 is the unit-mass problem with c/4, k/4.
    span = (1.0, 2.5)
    sol = solve_whole_domain(
        omega2=4 * K, damping=4 * C, mass=4.0, t_span=span, n_terms=18, boundary=BC, basis=basis, t_eval=[1.0, 1.7, 2.5]
    )
    ref = exact(np.array([1.0, 1.7, 2.5]), span=span)[0]
    np.testing.assert_allclose(sol.eta, ref, atol=1e-7)


def test_argument_validation():
    kw = dict(omega2=K, damping=C, t_span=(0.0, T), n_terms=8, boundary=BC)
    with pytest.raises(ValueError, match="n_terms"):
        solve_whole_domain(**{**kw, "n_terms": 2})
    with pytest.raises(TypeError, match="n_terms"):
        solve_whole_domain(**{**kw, "n_terms": 8.0})
    with pytest.raises(ValueError, match="t_span"):
        solve_whole_domain(**{**kw, "t_span": (1.0, 0.0)})
    with pytest.raises(ValueError, match="basis"):
        solve_whole_domain(**kw, basis="chebyshev")
    with pytest.raises(ValueError, match="mass"):
        solve_whole_domain(**kw, mass=0.0)
    with pytest.raises(TypeError, match="boundary"):
        solve_whole_domain(**{**kw, "boundary": 1.0})
    with pytest.raises(ValueError, match="omega2"):
        solve_whole_domain(**{**kw, "omega2": np.nan})


def test_singular_system_raises(monkeypatch):
    def boom(a, b):
        raise np.linalg.LinAlgError("Singular matrix")

    monkeypatch.setattr(np.linalg, "solve", boom)
    with pytest.raises(SingularSystemError, match="singular"):
        solve_whole_domain(omega2=K, damping=C, t_span=(0.0, T), n_terms=8, boundary=BC)
    assert issubclass(SingularSystemError, np.linalg.LinAlgError)


def test_result_is_frozen_and_readonly():
    sol, _ = err(8, "legendre")
    assert sol.n_terms == 8 and sol.basis == "legendre"
    assert not sol.eta.flags.writeable and not sol.coefficients.flags.writeable
    with pytest.raises(AttributeError):
        sol.eta = None  # type: ignore[misc]
