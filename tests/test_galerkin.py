"""Galerkin time elements (paper section 5) against closed forms, the discrete-recurrence oracle,
SciPy/LAPACK, and the method's known convergence order."""

from __future__ import annotations

import math
import os
import threading
import warnings

import mpmath as mp
import numpy as np
import pytest
import scipy.linalg
import tractor_fem as tf
from closed_form import closed_form

EPS = np.finfo(float).eps

# (mass, damping, stiffness): the paper's two modes and the other regimes.
MODES = {
    "underdamped": (1.0, 1.0061, 7.4789),  # paper mode 1, zeta = 0.18
    "overdamped": (1.0, 38.946, 56.0126),  # paper mode 2, zeta = 2.6
    "critical": (2.0, 2.0 * 2.0 * 1.5, 2.0 * 1.5**2),  # zeta = 1 exactly
    "undamped": (1.0, 0.0, 7.4789),
}


def observed_order(ns, errors):
    slope = np.polyfit(np.log(1.0 / np.asarray(ns, float)), np.log(errors), 1)[0]
    return slope


@pytest.mark.parametrize("regime", list(MODES))
@pytest.mark.parametrize("problem", ["boundary", "initial"])
@pytest.mark.parametrize("horizon", [5.0, 60.0])
def test_second_order_convergence_against_closed_form(regime, problem, horizon):
    m, c, k = MODES[regime]
    cond = {"boundary": (1.0, 0.25)} if problem == "boundary" else {"initial": (1.0, -0.5)}
    if problem == "boundary" and regime == "overdamped" and horizon > 10:
        cond = {"boundary": (1.0, 0.0)}  # eta(t2) != 0 would need exp(1.5 * 60) in the interior
    # Long horizons need finer meshes: the phase error accumulates (a CoarseMeshWarning below these).
    ns = [4000, 8000, 16000, 32000] if horizon < 10 else [32000, 64000, 128000, 256000]
    errs = []
    for n in ns:
        sol = tf.solve_modal(omega2=k, damping=c, mass=m, t_span=(0.0, horizon), n_elements=n, derivatives="none", **cond)
        key = "boundary" if problem == "boundary" else "initial"
        exact = closed_form(m, c, k, sol.t, **{key: cond[key]})
        scale = max(1.0, float(np.max(np.abs(exact))))
        errs.append(float(np.max(np.abs(sol.eta - exact))) / scale)
        assert sol.scaled_residual < 30
    order = observed_order(ns, errs)
    assert abs(order - 2.0) < 0.1, (errs, order)


def mp_recurrence(m, c, k, t_end, n, kind, a, b, idx):
    """The exact nodal values of the discrete equations on a uniform mesh, in 40-digit
    arithmetic from the same float64 row coefficients (the oracle of the solver alone)."""
    mp.mp.dps = 40
    h = t_end / n
    base = -(m / h + k * h / 6.0)
    S = mp.mpf(base - 0.5 * c)
    r = mp.mpf(-k * h)
    g = mp.mpf(c)
    disc = mp.sqrt((r - g) ** 2 - 4 * S * r)
    l1 = 1 + (-(r - g) + disc) / (2 * S)
    l2 = 1 + (-(r - g) - disc) / (2 * S)
    if kind == "boundary":
        det = l2**n - l1**n
        ca, cb = (a * l2**n - b) / det, (b - a * l1**n) / det
    else:
        s0 = mp.mpf(base - 0.5 * c)
        eta1 = a + (-m * b - mp.mpf(-0.5 * k * h) * a) / s0
        cb = (eta1 - a * l1) / (l2 - l1)
        ca = a - cb
    return np.array([float(mp.re(ca * l1**i + cb * l2**i)) for i in idx])


@pytest.mark.parametrize("regime", ["underdamped", "undamped", "overdamped"])
@pytest.mark.parametrize("kind", ["boundary", "initial"])
def test_solver_error_is_rounding_level(regime, kind):
    """Against the exact solution of the *discrete* equations the solver error must be a few
    hundred ulps even at a million elements: no cancellation floor, no n*eps growth."""
    m, c, k = MODES[regime]
    n = 1_000_000
    a, b = (1.0, 0.7) if kind == "boundary" else (1.0, -0.5)
    if regime == "overdamped" and kind == "boundary":
        b = 0.7 * math.exp(-1.5 * 5.0)
    sol = tf.solve_modal(omega2=k, damping=c, mass=m, t_span=(0.0, 5.0), n_elements=n, derivatives="none", **{kind: (a, b)})
    idx = np.linspace(0, n, 201).astype(int)
    exact = mp_recurrence(m, c, k, 5.0, n, kind, a, b, idx)
    err = np.max(np.abs(sol.eta[idx] - exact)) / np.max(np.abs(exact))
    # A sum of n rounding errors of eps/2 with random signs is ~ sqrt(n) eps; demand 10x below
    # that (compensated accumulation gives a few eps).
    assert err < 0.1 * math.sqrt(n) * EPS, err


def test_rust_and_numpy_backends_agree():
    """The NumPy reference forms the diagonal 2m/h - 2kh/3 explicitly; its rounding is
    ~ eps m / (k h^2) relative, 5e-12 at n = 2000 on 5 s: compare to 1e-10."""
    for regime in MODES:
        m, c, k = MODES[regime]
        for cond in ({"boundary": (1.0, -0.3)}, {"initial": (0.5, 1.0)}):
            r = tf.solve_modal(omega2=k, damping=c, mass=m, t_span=(0.0, 5.0), n_elements=2000, **cond)
            p = tf.solve_modal(omega2=k, damping=c, mass=m, t_span=(0.0, 5.0), n_elements=2000, backend="numpy", **cond)
            scale = np.max(np.abs(p.eta))
            assert np.max(np.abs(r.eta - p.eta)) <= 1e-10 * scale
            assert np.max(np.abs(r.eta_dot - p.eta_dot)) <= 1e-8 * np.max(np.abs(p.eta_dot))
            assert p.solver == "lapack_gbsv" and p.scaled_residual < 30


def test_large_outputs_start_on_a_huge_page_and_are_ordinary_arrays():
    """Outputs of at least two huge pages (4 MiB) are views that start on a 2 MiB boundary of a
    longer allocation: exactly n + 1 values, writeable, C-contiguous, picklable, and the view is
    where the core wrote (a view shifted into the zero padding would lose the first or the last
    values: the initial displacement at node 0 and the free decay at the end)."""
    import pickle

    n = 600_000  # 4.8 MB per array
    m, c, k = MODES["underdamped"]
    sol = tf.solve_modal(omega2=k, damping=c, mass=m, t_span=(0.0, 5.0), n_elements=n, initial=(0.5, 1.0))
    for arr in (sol.eta, sol.eta_dot, sol.eta_ddot):
        assert arr.shape == (n + 1,) and arr.flags.c_contiguous and arr.flags.writeable
        assert arr.ctypes.data % (1 << 21) == 0
        assert np.array_equal(pickle.loads(pickle.dumps(arr)), arr)
    assert sol.eta[0] == 0.5 and sol.eta_dot[0] == 1.0
    assert sol.eta[-1] != 0.0 and sol.eta_ddot[-1] != 0.0


def test_scaled_residual_of_standard_form_below_30():
    m, c, k = MODES["underdamped"]
    n = 5000
    sol = tf.solve_modal(omega2=k, damping=c, t_span=(0.0, 5.0), n_elements=n, boundary=(1.0, 0.2))
    h = 5.0 / n
    em = tf.element_matrix(m, c, k, h)
    diag = np.full(n + 1, em[0, 0] + em[1, 1])
    lower = np.full(n + 1, em[1, 0])
    upper = np.full(n + 1, em[0, 1])
    x = sol.eta
    ax = diag[1:-1] * x[1:-1] + lower[1:-1] * x[:-2] + upper[1:-1] * x[2:]
    a_norm = np.abs(diag[1]) + np.abs(lower[1]) + np.abs(upper[1])
    ratio = np.max(np.abs(ax)) / (a_norm * np.max(np.abs(x)) * EPS)
    # The discrete equations hold to rounding; ax includes the cancellation of forming diag.
    assert ratio < 30
    assert sol.scaled_residual < 30


def test_derivative_orders():
    _m, c, k = MODES["underdamped"]
    ns = [500, 1000, 2000, 4000]
    errs = {"central": ([], []), "forward": ([], [])}
    a = c / 2
    wd = math.sqrt(k - a * a)
    for n in ns:
        for kind in errs:
            s = tf.solve_modal(omega2=k, damping=c, t_span=(0.0, 5.0), n_elements=n, initial=(1.0, 0.0), derivatives=kind)
            t = s.t
            x = np.exp(-a * t) * (np.cos(wd * t) + a / wd * np.sin(wd * t))
            v = -np.exp(-a * t) * (k / wd) * np.sin(wd * t)
            acc = -(c * v + k * x)
            errs[kind][0].append(np.max(np.abs(s.eta_dot - v)))
            errs[kind][1].append(np.max(np.abs(s.eta_ddot - acc)))
    assert abs(observed_order(ns, errs["central"][0]) - 2) < 0.1
    assert abs(observed_order(ns, errs["central"][1]) - 2) < 0.1
    assert abs(observed_order(ns, errs["forward"][0]) - 1) < 0.1
    assert abs(observed_order(ns, errs["forward"][1]) - 1) < 0.1
    none = tf.solve_modal(omega2=k, damping=c, t_span=(0.0, 5.0), n_elements=100, initial=(1.0, 0.0), derivatives="none")
    assert none.eta_dot is None and none.eta_ddot is None


def test_forced_response_and_nonuniform_mesh_converge():
    # eta'' + eta = 1, eta(0) = eta'(0) = 0  ->  1 - cos t, on a graded mesh.
    errs, ns = [], [400, 800, 1600, 3200]
    for n in ns:
        s = np.linspace(0.0, 1.0, n + 1)
        t = 6.0 * (s + 0.3 * s * (1 - s))
        sol = tf.solve_modal(omega2=1.0, nodes=t, initial=(0.0, 0.0), load=np.ones(n + 1))
        errs.append(np.max(np.abs(sol.eta - (1 - np.cos(t)))))
    assert abs(observed_order(ns, errs) - 2) < 0.1
    # Two-point with load: eta'' = -2 (omega2 = 0), eta(0) = eta(1) = 0 -> t (1 - t).
    t = np.sort(np.r_[0.0, np.random.default_rng(1).uniform(0, 1, 50), 1.0])
    sol = tf.solve_modal(omega2=0.0, nodes=t, boundary=(0.0, 0.0), load=-2.0 * np.ones(t.size))
    assert np.max(np.abs(sol.eta - t * (1 - t))) < 1e-13  # linear elements are nodally exact here


def _zero_pivot_stiffness(n, j):
    """k such that the discrete near-pinned solution sin(theta i) vanishes at node j."""
    h = 1.0 / n
    theta = math.pi / j
    x = 2 * math.sin(theta / 2) ** 2 / (math.cos(theta) / 6 + 1 / 3)
    return x / h**2


@pytest.mark.filterwarnings("ignore::tractor_fem.CoarseMeshWarning")  # solvers cross-checked on a coarse mesh
def test_pivoted_path_is_taken_and_accurate():
    n = 25
    k = _zero_pivot_stiffness(n, 10)
    piv = tf.solve_modal(omega2=k, t_span=(0.0, 1.0), n_elements=n, boundary=(1.0, 0.5), method="elimination")
    assert piv.solver == "pivoted" and piv.interchanges >= 1
    shot = tf.solve_modal(omega2=k, t_span=(0.0, 1.0), n_elements=n, boundary=(1.0, 0.5))
    assert shot.solver == "shooting"
    lapack = tf.solve_modal(omega2=k, t_span=(0.0, 1.0), n_elements=n, boundary=(1.0, 0.5), backend="numpy")
    # Independent oracle: Eq. 8 assembled here, Dirichlet rows in place, LAPACK gbsv.
    h = 1.0 / n
    diag_el, off = 2.0 / h - 2.0 * k * h / 3.0, -1.0 / h - k * h / 6.0
    ab = np.zeros((3, n + 1))
    ab[0, 2:], ab[1, 1:-1], ab[2, :-2] = off, diag_el, off
    ab[1, 0] = ab[1, -1] = 1.0
    rhs = np.zeros(n + 1)
    rhs[0], rhs[-1] = 1.0, 0.5
    ref = scipy.linalg.solve_banded((1, 1), ab, rhs)
    # The pivot that Thomas would meet is zero: the matrix is far from singular, so a backward
    # stable solver agrees with LAPACK to a few ulps of max|eta| times its condition (< 1e3 here).
    scale = np.max(np.abs(ref))
    for sol in (piv, shot, lapack):
        np.testing.assert_allclose(sol.eta, ref, rtol=0, atol=1e-12 * scale)
    assert np.ptp(ref) > 0.5  # a genuine, non-trivial solution (from 1.0 to 0.5 at least)


def test_singular_and_nearly_singular_horizons():
    n = 50
    k = _zero_pivot_stiffness(n, n)  # discrete theta * n = pi
    # The continuous problem is nearly singular too (omega T / pi = 1.00016) and the mesh phase
    # error equals its distance from pi: both are said before the discrete solve refuses.
    with (
        pytest.warns(tf.IllConditionedWarning, match="nearly singular"),
        pytest.warns(tf.CoarseMeshWarning, match="comparable to the distance"),
        pytest.raises(tf.SingularSystemError, match="singular"),
    ):
        tf.solve_modal(omega2=k, t_span=(0.0, 1.0), n_elements=n, boundary=(1.0, 0.0))
    with pytest.warns(tf.TractorFemWarning), pytest.raises(np.linalg.LinAlgError):
        tf.solve_modal(omega2=k, t_span=(0.0, 1.0), n_elements=n, boundary=(1.0, 0.0))
    # Continuous omega T = pi (1 + 1e-9): the discrete problem is a little off, but close.
    w = math.pi * (1 + 1e-8)
    with pytest.warns(tf.IllConditionedWarning, match="nearly singular"):
        s = tf.solve_modal(omega2=w * w, t_span=(0.0, 1.0), n_elements=200_000, boundary=(1.0, 0.0))
    assert s.condition_estimate > 1e6 and s.warnings


def test_coarse_mesh_warns():
    with pytest.warns(tf.CoarseMeshWarning, match="too coarse"):
        tf.solve_modal(omega2=56.0126, damping=38.946, t_span=(0.0, 5.0), n_elements=20, initial=(1.0, 0.0))


def test_batch_matches_single_and_isolates_failures():
    n = 40_000
    k = np.array([7.4789, 56.0126, _zero_pivot_stiffness(n, n) * 1.0, 3.0])
    # system 2 is made singular on [0, 1]
    c = np.array([1.0061, 38.946, 0.0, 0.2])
    bvals = (np.array([1.0, 1.0, 1.0, 0.0]), np.array([0.0, 0.0, 0.0, 1.0]))
    with (
        pytest.warns(tf.IllConditionedWarning, match="system 2: two-point problem nearly singular"),
        pytest.warns(tf.CoarseMeshWarning, match="system 2: .*comparable to the distance"),
    ):
        batch = tf.solve_modal_batch(omega2=k, damping=c, t_span=(0.0, 1.0), n_elements=n, boundary=bvals, threads=2)
    assert list(batch.ok) == [True, True, False, True]
    assert isinstance(batch.errors[2], tf.SingularSystemError)
    assert np.all(np.isnan(batch.eta[2]))
    for i in (0, 1, 3):
        single = tf.solve_modal(omega2=k[i], damping=c[i], t_span=(0.0, 1.0), n_elements=n, boundary=(bvals[0][i], bvals[1][i]))
        np.testing.assert_array_equal(batch.eta[i], single.eta)
        np.testing.assert_array_equal(batch.eta_dot[i], single.eta_dot)
    with pytest.raises(tf.SingularSystemError, match="system 2"):
        batch.raise_first_error()


def test_threads_give_identical_results():
    kw = dict(omega2=7.4789, damping=1.0061, t_span=(0.0, 5.0), n_elements=300_000, boundary=(1.0, 0.0))
    ref = tf.solve_modal(**kw).eta
    out = [None] * 4

    def work(i):
        out[i] = tf.solve_modal(**kw).eta

    threads = [threading.Thread(target=work, args=(i,)) for i in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    for o in out:
        np.testing.assert_array_equal(o, ref)


@pytest.mark.parametrize(
    "kwargs, exc, match",
    [
        (dict(n_elements=0), ValueError, "n_elements"),
        (dict(n_elements=-3), ValueError, "n_elements"),
        (dict(n_elements=10.0), TypeError, "n_elements"),
        (dict(n_elements=True), TypeError, "n_elements"),
        (dict(t_span=(1.0, 0.0)), ValueError, "t_span"),
        (dict(t_span=(0.0, 0.0)), ValueError, "t_span"),
        (dict(t_span=(0.0, math.inf)), ValueError, "t_span"),
        (dict(omega2=math.nan), ValueError, "omega2"),
        (dict(mass=0.0), ValueError, "mass"),
        (dict(boundary=(1.0, math.nan)), ValueError, "boundary"),
        (dict(initial=(1.0, 0.0)), ValueError, "exactly one"),
        (dict(boundary=None), ValueError, "exactly one"),
        (dict(backend="fortran"), ValueError, "backend"),
        (dict(derivatives="spline"), ValueError, "derivatives"),
        (dict(load=[1.0, 2.0]), ValueError, "load"),
        (dict(load=np.full(11, np.inf)), ValueError, "load"),
        (dict(n_elements=10**15), MemoryError, "GiB"),
    ],
)
def test_bad_arguments_are_refused(kwargs, exc, match):
    base = dict(omega2=7.4789, damping=1.0061, t_span=(0.0, 5.0), n_elements=10, boundary=(1.0, 0.0))
    base.update(kwargs)
    with pytest.raises(exc, match=match):
        tf.solve_modal(**base)


def test_inputs_are_not_mutated_and_odd_arrays_accepted():
    t = np.linspace(0.0, 2.0, 41)[::-1][::-1]  # a view
    t_ro = t.copy()
    t_ro.setflags(write=False)
    load = np.asfortranarray(np.ones(41, dtype=np.float32))
    before = load.copy()
    s1 = tf.solve_modal(omega2=3.0, nodes=t_ro, initial=(0.0, 1.0), load=load)
    s2 = tf.solve_modal(omega2=3.0, nodes=list(t), initial=(0.0, 1.0), load=[1] * 41)
    np.testing.assert_array_equal(s1.eta, s2.eta)
    np.testing.assert_array_equal(load, before)


def test_general_tridiagonal_against_lapack():
    rng = np.random.default_rng(7)
    n = 300
    lo, up = rng.normal(size=n), rng.normal(size=n)
    d = rng.normal(size=n)  # not diagonally dominant: the pivoted path
    b = rng.normal(size=n)
    sol = tf.solve_tridiagonal(lo, d, up, b)
    ab = np.zeros((3, n))
    ab[0, 1:], ab[1], ab[2, :-1] = up[:-1], d, lo[1:]
    ref = scipy.linalg.solve_banded((1, 1), ab, b)
    assert sol.method == "pivoted"
    np.testing.assert_allclose(sol.x, ref, rtol=1e-10, atol=1e-12)
    assert sol.scaled_residual < 30
    dom = tf.solve_tridiagonal(lo, 4 + np.abs(lo) + np.abs(up), up, b)
    assert dom.method == "thomas" and dom.scaled_residual < 30


@pytest.mark.parametrize("regime", ["underdamped", "undamped", "overdamped"])
@pytest.mark.parametrize("problem", ["boundary", "initial"])
@pytest.mark.parametrize("order", [2, 3])
def test_higher_order_elements_converge_at_2p(regime, problem, order):
    """Condensed elements of degree p: nodal values (and flux-recovered velocities) converge as
    O(h^(2p)) -- superconvergence of continuous Galerkin at the element ends."""
    m, c, k = MODES[regime]
    cond = {problem: (1.0, 0.25) if problem == "initial" else (1.0, 0.25 * math.exp(-1.5 * 5.0))}
    ns = [100, 200, 400] if order == 2 else [60, 120, 240]
    if regime == "overdamped":  # fastest rate 37 1/s: keep the predicted error below the warning level
        ns = [4 * n for n in ns]
    errs, verrs = [], []
    for n in ns:
        s = tf.solve_modal(omega2=k, damping=c, mass=m, t_span=(0.0, 5.0), n_elements=n, order=order, **cond)
        exact, exact_v = closed_form(m, c, k, s.t, velocity=True, **cond)
        scale = max(1.0, float(np.max(np.abs(exact))))
        errs.append(float(np.max(np.abs(s.eta - exact))) / scale)
        verrs.append(float(np.max(np.abs(s.eta_dot - exact_v))) / float(np.max(np.abs(exact_v))))
        assert s.derivatives == "flux"
    order_eta = observed_order(ns, errs)
    assert abs(order_eta - 2 * order) < 0.25, (errs, order_eta)
    order_v = observed_order(ns, verrs)
    assert order_v > 2 * order - 0.3, (verrs, order_v)
    with warnings.catch_warnings():  # linear elements on this mesh are coarse: that is the comparison
        warnings.simplefilter("ignore", tf.CoarseMeshWarning)
        linear = tf.solve_modal(omega2=k, damping=c, mass=m, t_span=(0.0, 5.0), n_elements=ns[-1], **cond)
    lin_err = float(np.max(np.abs(linear.eta - closed_form(m, c, k, linear.t, **cond)))) / scale
    assert errs[-1] < lin_err / 100


def test_order_argument_checked():
    base = dict(omega2=1.0, t_span=(0.0, 1.0), n_elements=10, initial=(1.0, 0.0))
    with pytest.raises(ValueError, match="order"):
        tf.solve_modal(order=4, **base)
    with pytest.raises(ValueError, match="order"):
        tf.solve_modal(order=2, backend="numpy", **base)
    with pytest.raises(TypeError, match="order"):
        tf.solve_modal(order=2.0, **base)


# ---- the typed solver options and batch results ---------------------------------------------


def test_options_object_and_keywords_give_identical_results():
    kw = dict(omega2=7.4789, damping=1.0061, t_span=(0.0, 5.0), n_elements=5000, boundary=(1.0, 0.0))
    by_kw = tf.solve_modal(method="elimination", pivoting="never", threads=1, **kw)
    by_obj = tf.solve_modal(options=tf.SolverOptions(method="elimination", pivoting="never", threads=1), **kw)
    np.testing.assert_array_equal(by_kw.eta, by_obj.eta)
    assert by_kw.solver == by_obj.solver == "thomas"
    # a keyword wins over the options object
    shot = tf.solve_modal(options=tf.SolverOptions(method="elimination"), method="shooting", **kw)
    assert shot.solver == "shooting"
    with pytest.raises(TypeError, match="'metod'"):
        tf.solve_modal(metod="shooting", **kw)
    with pytest.raises(TypeError, match="options"):
        tf.solve_modal(options={"method": "shooting"}, **kw)
    with pytest.raises(ValueError, match="method: expected one of"):
        tf.solve_modal(method="block_thomas", **kw)  # a coupled method, not a modal one
    with pytest.raises(TypeError, match="check_residual"):
        tf.solve_modal(check_residual="yes", **kw)


def test_warn_false_keeps_the_messages_in_the_result():
    kw = dict(omega2=56.0126, damping=38.946, t_span=(0.0, 5.0), n_elements=20, initial=(1.0, 0.0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sol = tf.solve_modal(warn=False, **kw)
        batch = tf.solve_modal_batch(
            omega2=[0.01, 56.0126], damping=[0.1, 38.946], t_span=(0.0, 5.0), n_elements=20, initial=(1.0, 0.0), warn=False
        )
    assert any("too coarse" in w for w in sol.warnings)
    assert batch.reports[0].warnings == ()
    assert any("too coarse" in w for w in batch.reports[1].warnings)
    assert not any(w.startswith("system") for w in batch.reports[1].warnings)
    assert any(w.startswith("system 1: ") and "too coarse" in w for w in batch.warnings)


@pytest.mark.filterwarnings("ignore::tractor_fem.errors.CoarseMeshWarning")  # system 1 is also refused for its phase error
def test_batch_reports_are_typed_and_none_where_a_system_failed():
    n = 50
    k = np.array([4.0, _zero_pivot_stiffness(n, n), 9.0])  # system 1 is singular on [0, 1]
    with pytest.warns(tf.IllConditionedWarning, match="system 1: two-point problem nearly singular"):
        batch = tf.solve_modal_batch(omega2=k, t_span=(0.0, 1.0), n_elements=n, boundary=(1.0, 0.0))
    assert isinstance(batch.errors[1], tf.SingularSystemError) and batch.reports[1] is None
    for i in (0, 2):
        r = batch.reports[i]
        assert isinstance(r, tf.ModalReport)
        single = tf.solve_modal(omega2=k[i], t_span=(0.0, 1.0), n_elements=n, boundary=(1.0, 0.0))
        assert (r.solver, r.condition_estimate, r.interchanges) == (single.solver, single.condition_estimate, single.interchanges)
        assert r.scaled_residual == single.scaled_residual and r.eliminated_from_end == single.eliminated_from_end


def test_batch_conditions_with_two_systems_are_unambiguous():
    """Two systems (two modes): a (2, 2) array could be (values, rates) or one row per system."""
    kw = dict(omega2=[4.0, 9.0], damping=0.0, t_span=(0.0, 1.0), n_elements=200)
    rows = np.array([[1.0, 0.0], [2.0, 0.5]])
    with pytest.raises(TypeError, match="initial: .*initial_rows="):
        tf.solve_modal_batch(initial=rows, **kw)
    with pytest.raises(TypeError, match="initial: .*two systems"):
        tf.solve_modal_batch(initial=[[1.0, 2.0], [0.0, 0.5]], **kw)
    by_rows = tf.solve_modal_batch(initial_rows=rows, **kw)
    by_pair = tf.solve_modal_batch(initial=((1.0, 2.0), (0.0, 0.5)), **kw)
    np.testing.assert_array_equal(by_rows.eta, by_pair.eta)
    for i, (w2, (x0, v0)) in enumerate(zip((4.0, 9.0), rows)):
        single = tf.solve_modal(omega2=w2, t_span=(0.0, 1.0), n_elements=200, initial=(x0, v0))
        np.testing.assert_array_equal(by_rows.eta[i], single.eta)
        assert by_rows.eta[i, 0] == x0
    with pytest.raises(ValueError, match=r"boundary_rows: expected shape \(2, 2\)"):
        tf.solve_modal_batch(boundary_rows=rows.T[:1], **kw)
    with pytest.raises(ValueError, match="exactly one of"):
        tf.solve_modal_batch(initial=((1.0, 2.0), (0.0, 0.0)), initial_rows=rows, **kw)
    # scalars in the pair are the same for every system
    same = tf.solve_modal_batch(boundary=(1.0, 0.0), **kw)
    np.testing.assert_array_equal(same.eta[:, 0], [1.0, 1.0])
    np.testing.assert_array_equal(same.eta[:, -1], [0.0, 0.0])


def test_threads_are_capped_at_the_available_cores_and_absurd_values_refused():
    cores = len(os.sched_getaffinity(0))
    kw = dict(omega2=7.4789, damping=1.0061, t_span=(0.0, 5.0), n_elements=30_000, boundary=(1.0, 0.0))
    ref = tf.solve_modal(threads=cores, **kw)
    with pytest.warns(tf.TractorFemWarning, match=rf"threads: {cores + 5} requested but only {cores} cores .* using {cores}"):
        capped = tf.solve_modal(threads=cores + 5, **kw)
    np.testing.assert_array_equal(capped.eta, ref.eta)
    assert any("threads" in w for w in capped.warnings)
    for bad in (0, -3, 10**5, 2**64):
        with pytest.raises(ValueError, match="threads"):
            tf.solve_modal(threads=bad, **kw)
        with pytest.raises(ValueError, match="threads"):
            tf.solve_modal_batch(omega2=[1.0], threads=bad, t_span=(0, 1), n_elements=10, initial=(1.0, 0.0))
    for bad in (True, 2.0, "2", np.float64(2.0)):
        with pytest.raises(TypeError, match="threads"):
            tf.solve_modal(threads=bad, **kw)


def test_three_point_derivative_is_exact_for_quadratics_on_any_mesh():
    from tractor_fem.galerkin import three_point_derivative

    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.1, 1.0, 12))
    z = 2.0 - 3.0 * t + 0.7 * t**2
    slopes, v = three_point_derivative(z, t)
    np.testing.assert_allclose(slopes, (z[1:] - z[:-1]) / np.diff(t), rtol=0, atol=1e-12)
    np.testing.assert_allclose(v, -3.0 + 1.4 * t, rtol=0, atol=1e-11)
    one_slope, one_v = three_point_derivative(np.array([1.0, 3.0]), np.array([0.0, 0.5]))
    assert one_slope.tolist() == [4.0] and one_v.tolist() == [4.0, 4.0]


@pytest.mark.parametrize("n", [1, 7, 8, 9, 65535, 65536, 65537, 200_003])
@pytest.mark.parametrize("span", [(0.0, 5.0), (-3.3, 0.1), (1e6, 1e6 + 0.1)])  # -3.3 + 3.4 != 0.1
def test_node_and_gauss_times_are_numpys_formulas_bit_for_bit(n: int, span: tuple[float, float]) -> None:
    """The core's parallel passes (groups of 8 nodes, the rule's size fixed for the loop) round
    each value as ``t1 + (t2 - t1) * (i / n)`` (the last node exactly ``t2``) and
    ``t[:-1] + h * c`` do in NumPy, across block boundaries (65,536 nodes, 16,384 elements) and
    for rules of 1 to 5 points (2-4 are the fixed kernels)."""
    t1, t2 = span
    t = tf.galerkin.node_times(t1, t2, n)
    want = t1 + (t2 - t1) * (np.arange(n + 1) / n)
    want[-1] = t2
    assert t.tobytes() == want.tobytes()
    h = (t[1:] - t[:-1])[:, None]
    for q in range(1, 6):
        c = np.linspace(0.1, 0.9, q)
        got = tf._core.gauss_times(t=t, fractions=c)
        assert got.tobytes() == (t[:-1, None] + h * c[None, :]).reshape(-1).tobytes(), q
