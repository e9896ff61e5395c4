"""Issue 7: every public entry point under adversarial input -- a clear error, an accurate result
with evidence, or a flagged one; never a PanicException, a silent NaN/inf or a mutated input.

Complements (does not repeat) test_galerkin.py (bad solve_modal arguments, singular horizons,
coarse meshes, threads, memory-layout of solve_modal inputs), test_properties.py, test_cli.py,
test_sweep.py, test_model.py and test_modal.py. ``benches/reliability_cases.py`` writes the table
of messages in docs/reliability.md from the same kinds of calls.

LAPACK-style acceptance ratios (threshold 30, as in LAPACK's test suite, e.g. dget01/dget02/dget04):

    scaled residual   ||b - A x^|| / (||A|| ||x^|| eps)
    backward error    ||b - A x^|| / ((||A|| ||x^|| + ||b||) eps)
    forward error     ||x - x^|| / (||x|| cond(A) eps)        (x manufactured, b = A x)
    eigen-residual    ||K Phi - M Phi W|| / ((||K|| + ||M|| ||W||) ||Phi|| n eps)
    orthonormality    ||Phi^T M Phi - I|| / (||M|| ||Phi||^2 n eps)
"""

from __future__ import annotations

import math
import subprocess
import sys
import warnings
from pathlib import Path

import mpmath
import numpy as np
import pytest
import tractor_fem as tf
import tractor_fem.ride  # tf.ride below: the package does not import it itself
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from tractor_fem import _core
from tractor_fem._atomic import atomic_write as _atomic_write

EPS = np.finfo(float).eps
THRESH = 30.0
HUGE = 10**15
PAPER = tf.SuspensionModel.paper()
B0 = ([0.05, 0.02], [0.0, 0.0])
FREE_FREE = tf.SuspensionModel.chain([1.0, 2.0], [100.0], [1.0])
REPEATED = tf.SuspensionModel(np.eye(2), 0.1 * np.eye(2), 4.0 * np.eye(2))
RATIO_1E12 = tf.SuspensionModel.two_dof(m1=1.0, m2=1e12, k1=1.0, k2=1e12, b1=0.0, b2=0.0)

#: Hypothesis examples per property test below (deterministic profile of test_properties.py).
N_EXAMPLES = 200
DETERMINISTIC = settings(derandomize=True, max_examples=N_EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])

# Everything a documented failure may raise; anything else (PanicException first) fails a test.
DOCUMENTED = (ValueError, TypeError, MemoryError, OverflowError, tf.TractorFemError)


def quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tf.TractorFemWarning)
        return fn(*args, **kwargs)


def readonly(a):
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


# ---- models --------------------------------------------------------------------------------


COARSE_BY_DESIGN = [
    # robustness, not accuracy: these meshes are coarse on purpose (test_error_bounds.py checks the warnings)
    pytest.mark.filterwarnings("ignore:.*mesh too coarse for the (horizon|mode):tractor_fem.CoarseMeshWarning"),
    pytest.mark.filterwarnings("ignore:.*cases raised warnings:tractor_fem.SweepWarning"),
]


def coarse_by_design(f):
    for m in COARSE_BY_DESIGN:
        f = m(f)
    return f


@coarse_by_design
def test_free_free_model_rigid_mode_is_exactly_zero_and_free_response_translates():
    modes = tf.modal_analysis(FREE_FREE)
    assert modes.omega[0] == 0.0 and np.isfinite(modes.omega).all()
    # A uniform velocity is pure rigid-body motion: x(t) = v t exactly for both coordinates.
    # (the Rayleigh quotient of the elastic mode is 0.9 1/s where B_n has 0.75: it warns, but
    # the rigid motion does not see that mode)
    for decoupling in ("rayleigh", "diagonal", "coupled"):
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", category=tf.DecouplingWarning)
            r = tf.free_response(FREE_FREE, (0.0, 1.0), 200, initial=([0.0, 0.0], [1.0, 1.0]), decoupling=decoupling)
        np.testing.assert_allclose(r.x, np.column_stack([r.t, r.t]), rtol=0, atol=1e-12)
        assert (r.decoupling_error > 0.01) == (decoupling == "rayleigh")
    with pytest.warns(tf.DecouplingWarning, match="decoupling='rayleigh'"):
        r = tf.free_response(FREE_FREE, (0.0, 1.0), 200, boundary=([0.0, 0.0], [1.0, 1.0]))
    np.testing.assert_allclose(r.x, np.column_stack([r.t, r.t]), rtol=0, atol=1e-12)
    assert tf.stability(FREE_FREE).verdict != "exponentially stable"


def test_negative_spring_refused_unless_allowed_then_unstable():
    with pytest.raises(ValueError, match="stiffness: must be positive semi-definite.*allow_indefinite=True"):
        tf.SuspensionModel(np.eye(1), [[0.0]], [[-1.0]])
    with pytest.raises(ValueError, match="damping: must be positive semi-definite"):
        tf.SuspensionModel(np.eye(1), [[-0.1]], [[1.0]])
    for b, k in (([[0.0]], [[-1.0]]), ([[-0.1]], [[1.0]])):
        m = tf.SuspensionModel(np.eye(1), b, k, allow_indefinite=True)
        assert tf.stability(m).verdict == "unstable"
    neg = tf.SuspensionModel(np.eye(1), [[0.0]], [[-1.0]], allow_indefinite=True)
    r = tf.free_response(neg, (0.0, 1.0), 400, initial=([1.0], [0.0]))
    np.testing.assert_allclose(r.x[:, 0], np.cosh(r.t), rtol=1e-5)  # x'' = x


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(mass=[[0.0]], damping=[[0.0]], stiffness=[[1.0]]), "mass: must be positive definite"),
        (dict(mass=[[-2.0]], damping=[[0.0]], stiffness=[[1.0]]), "mass: must be positive definite"),
        (dict(mass=[[1, 2], [2, 1]], damping=np.zeros((2, 2)), stiffness=np.eye(2)), "mass: must be positive definite"),
        (dict(mass=np.eye(2), damping=np.zeros((2, 2)), stiffness=[[2, -1], [0, 1]]), "stiffness: must be symmetric"),
        (dict(mass=[[1, 1e-3], [0, 1]], damping=np.zeros((2, 2)), stiffness=np.eye(2)), "mass: must be symmetric"),
    ],
)
def test_bad_mass_and_non_symmetric_models_refused_even_with_allow_indefinite(kwargs, match):
    for allow in (False, True):
        with pytest.raises(ValueError, match=match):
            tf.SuspensionModel(**kwargs, allow_indefinite=allow)


def _modal_ratios(model):
    ma = tf.modal_analysis(model)
    m, k, phi, w2 = model.mass, model.stiffness, ma.phi_hat, ma.omega2
    n = m.shape[0]
    norm = lambda a: np.linalg.norm(a, 1)
    eig = norm(k @ phi - m @ phi * w2) / ((norm(k) + norm(m) * np.max(np.abs(w2))) * norm(phi) * n * EPS)
    orth = norm(phi.T @ m @ phi - np.eye(n)) / (norm(m) * norm(phi) ** 2 * n * EPS)
    return eig, orth


@pytest.mark.parametrize(
    "model",
    [
        PAPER,
        FREE_FREE,
        REPEATED,
        RATIO_1E12,
        tf.SuspensionModel.tractor_chain(),
        tf.SuspensionModel.quarter_car(),
        tf.SuspensionModel([[1e-200]], [[0.0]], [[1e-200]]),
    ],
    ids=["paper", "free-free", "repeated", "ratio-1e12", "tractor-chain", "quarter-car", "mass-1e-200"],
)
def test_modal_eigen_residual_and_mass_orthonormality_ratios_below_30(model):
    eig, orth = _modal_ratios(model)
    assert eig < THRESH and orth < THRESH, (eig, orth)


def test_repeated_frequencies_give_orthonormal_modes_and_the_uncoupled_response():
    ma = tf.modal_analysis(REPEATED)
    np.testing.assert_allclose(ma.omega, [2.0, 2.0], rtol=1e-15)
    r = tf.free_response(REPEATED, (0.0, 2.0), 4000, initial=([1.0, 2.0], [0.0, 0.0]))
    # Each coordinate is the same damped oscillator: x_i(t) = x_i(0) y(t).
    np.testing.assert_allclose(r.x[:, 1], 2.0 * r.x[:, 0], rtol=1e-12, atol=1e-15)
    wd = np.sqrt(4.0 - 0.05**2)
    y = np.exp(-0.05 * r.t) * (np.cos(wd * r.t) + 0.05 / wd * np.sin(wd * r.t))
    np.testing.assert_allclose(r.x[:, 0], y, atol=2e-6)


@coarse_by_design
def test_parameter_ratio_1e12_resolved_mesh_is_accurate_and_coarse_mesh_refuses_clearly():
    ma = tf.modal_analysis(RATIO_1E12)
    assert ma.omega[1] == pytest.approx(1e6, rel=1e-9)
    # 1 ms, omega h = 0.05: the fast mode is resolved.
    r = tf.free_response(RATIO_1E12, (0.0, 1e-3), 20_000, initial=([0.0, 1.0], [0.0, 0.0]))
    assert np.isfinite(r.x).all()
    np.testing.assert_allclose(r.x[:, 1], 1.0, atol=1e-9)  # the heavy mass barely moves
    c = tf.solve_coupled(RATIO_1E12, t_span=(0.0, 1e-3), n_elements=20_000, initial=([0.0, 1.0], [0.0, 0.0]))
    np.testing.assert_allclose(c.x, r.x, atol=1e-6)
    # omega h = 1000: the elements carry a solution growing 3.73-fold per element (linear
    # elements are stable for omega h < sqrt(12)): refused before the solve, on every path
    # (it was a warning, then an overflow error after the march had run away).
    stable = "mesh too coarse to be stable for the mode: elements of degree 1 at omega h = 1e\\+03"
    with pytest.raises(tf.UnstableMeshError, match=f"^mode 2: {stable}"):
        tf.free_response(RATIO_1E12, (0.0, 1.0), 1000, initial=([1.0, 1.0], [0.0, 0.0]))
    with pytest.raises(tf.UnstableMeshError, match=f"^eigenvalues -?0 \\+/- 1e\\+06i 1/s: {stable}"):
        tf.solve_coupled(RATIO_1E12, t_span=(0.0, 1.0), n_elements=1000, initial=([1.0, 1.0], [0.0, 0.0]))
    # The solution's own error, at its first node that is not finite, whether the rates are
    # recovered (their finiteness then stands for the nodes') or not, free and driven: a
    # resolved mesh (omega h = 0.016) from a state whose motion exceeds float64.
    unit = tf.SuspensionModel.two_dof(m1=1.0, m2=1.0, k1=1.0, k2=1.0, b1=0.0, b2=0.0)
    start = ([1.7e308, 0.0], [1.7e308, 0.0])
    messages = set()
    for rates in ({}, {"derivatives": "none"}):
        with pytest.raises(
            tf.SolutionOverflowError, match=r"coupled solution is not representable in float64 \(first at node \d+\)"
        ) as e:
            tf.solve_coupled(unit, t_span=(0.0, 10.0), n_elements=1000, initial=start, **rates)
        messages.add(str(e.value))
        with pytest.raises(
            tf.SolutionOverflowError, match=r"coupled solution is not representable in float64 \(first at node \d+\)"
        ) as e:
            tf.forced_response(unit, (0.0, 10.0), 1000, initial=start, ground=np.zeros(1001), decoupling="coupled", **rates)
        messages.add(str(e.value))
    assert len(messages) == 1, messages


# ---- sizes and counts ----------------------------------------------------------------------


@coarse_by_design
@pytest.mark.parametrize("n", [1, 2])
def test_one_and_two_elements_keep_the_conditions(n):
    xa, xb = np.array(B0[0]), np.array([0.01, -0.01])
    r = quiet(tf.free_response, PAPER, (0.0, 0.5), n, boundary=(xa, xb))
    assert r.x.shape == (n + 1, 2)
    np.testing.assert_allclose(r.x[0], xa, rtol=1e-14)
    np.testing.assert_allclose(r.x[-1], xb, rtol=1e-14, atol=1e-17)
    r = quiet(tf.free_response, PAPER, (0.0, 0.5), n, initial=(xa, xb))
    np.testing.assert_allclose(r.x[0], xa, rtol=1e-14)
    for kind in ("boundary", "initial"):
        for method in ("auto", "block_thomas", "sparse_lu") if kind == "boundary" else ("auto",):
            c = tf.solve_coupled(PAPER, t_span=(0.0, 0.5), n_elements=n, method=method, **{kind: (xa, xb)})
            assert c.x.shape == (n + 1, 2) and np.isfinite(c.x).all()
            np.testing.assert_allclose(c.x[0], xa, rtol=1e-14)
    b = quiet(tf.solve_modal_batch, omega2=[1.0, 4.0], damping=[0.1, 0.0], t_span=(0, 1), n_elements=n, boundary=([1, 2], [3, 4]))
    np.testing.assert_array_equal(b.eta[:, 0], [1, 2])
    np.testing.assert_array_equal(b.eta[:, -1], [3, 4])
    cmp = quiet(tf.compare_decoupling, PAPER, (0.0, 0.5), n, boundary=(xa, xb))
    assert np.isfinite(list(cmp.max_difference.values())).all()


def test_empty_inputs():
    with pytest.raises(ValueError, match="diag: must not be empty"):
        tf.solve_tridiagonal([], [], [], [])
    one = tf.solve_tridiagonal([9.0], [4.0], [9.0], [2.0])
    assert one.x.tolist() == [0.5]
    b = tf.solve_modal_batch(omega2=[], damping=[], t_span=(0, 1), n_elements=10, initial=([], []))
    assert b.eta.shape == (0, 11) and b.errors == ()
    with pytest.raises(ValueError, match=r"grid\['k1'\]: no values"):
        tf.sweep({"k1": []}, t_span=(0, 1), n_elements=10, initial=B0, execution=tf.SweepExecution(progress=False))
    for n_terms in (0, 1, 2):
        with pytest.raises(ValueError, match="n_terms: must be >= 3"):
            tf.solve_whole_domain(omega2=1.0, damping=0.1, t_span=(0, 1), n_terms=n_terms, boundary=(1, 0))


ENTRY_POINTS = {
    "free_response": lambda n: tf.free_response(PAPER, (0, 5), n, initial=B0),
    "free_response-coupled": lambda n: tf.free_response(PAPER, (0, 5), n, initial=B0, decoupling="coupled"),
    "solve_coupled": lambda n: tf.solve_coupled(PAPER, t_span=(0, 5), n_elements=n, boundary=B0),
    "compare_decoupling": lambda n: tf.compare_decoupling(PAPER, (0, 5), n, boundary=B0),
    "solve_modal_batch": lambda n: tf.solve_modal_batch(
        omega2=[1.0, 4.0], damping=0.1, t_span=(0, 1), n_elements=n, initial=([1, 1], [0, 0])
    ),
    "sweep": lambda n: tf.sweep(
        {"k1": [1.0]}, t_span=(0, 5), n_elements=n, initial=B0, execution=tf.SweepExecution(progress=False)
    ),
    "solve_whole_domain": lambda n: tf.solve_whole_domain(omega2=1.0, damping=0.1, t_span=(0, 1), n_terms=n, boundary=(1, 0)),
}


@pytest.mark.parametrize("entry", sorted(ENTRY_POINTS))
@pytest.mark.parametrize(
    "bad, exc, match",
    [
        (2.0, TypeError, "expected an integer, got float"),
        (True, TypeError, "expected an integer, got bool"),
        (np.bool_(True), TypeError, "expected an integer"),
        ("10", TypeError, "got str"),
        (-3, ValueError, "must be >= "),
    ],
)
def test_non_integer_negative_bool_counts(entry, bad, exc, match):
    with pytest.raises(exc, match=match):
        ENTRY_POINTS[entry](bad)


@pytest.mark.parametrize("entry", sorted(ENTRY_POINTS))
def test_counts_that_cannot_fit_raise_memory_error_before_allocating(entry):
    n = 10**6 if entry == "solve_whole_domain" else HUGE  # n_terms^2 floats: 7 TiB
    with pytest.raises(MemoryError, match="GiB but only"):
        ENTRY_POINTS[entry](n)


@pytest.mark.parametrize("entry", sorted(ENTRY_POINTS))
@pytest.mark.parametrize("n", [2**63, 10**400])
def test_counts_past_any_index_or_float64_are_refused_by_name(entry, n):
    # 10**400 elements: h = (t2 - t1) / n and the memory figure overflowed float() (OverflowError)
    name = "n_terms" if entry == "solve_whole_domain" else "n_elements"
    with pytest.raises((ValueError, MemoryError), match=f"^{name}[:=]"):
        ENTRY_POINTS[entry](n)


@pytest.mark.filterwarnings("ignore::tractor_fem.errors.DecouplingWarning")  # the paper model, Rayleigh: checked elsewhere
def test_sweep_cases_whose_arrays_cannot_fit_are_isolated_failures():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tf.SweepWarning)
        res = tf.sweep(
            {"n_elements": [20, HUGE]}, t_span=(0, 1), n_elements=10, initial=B0, execution=tf.SweepExecution(progress=False)
        )
    assert res.n_failed == 1
    assert res.table["error"].iloc[0] in ("", None) or res.table["error"].isna().iloc[0]
    assert "MemoryError" in res.table["error"].iloc[1] and "GiB" in res.table["error"].iloc[1]


def test_coupled_count_that_overflows_usize_is_an_error_not_a_panic():
    with pytest.raises(ValueError, match="^n_elements: 18446744073709551616 elements are more than any array can index"):
        tf.solve_coupled(PAPER, t_span=(0, 5), n_elements=2**64, boundary=B0)
    with pytest.raises(ValueError, match="too many to resolve"):
        coupled(k=np.ones((2, 2)), n=2**62)


# ---- arrays --------------------------------------------------------------------------------


COORDINATE_ENTRY_POINTS = {
    "free_response": lambda v: tf.free_response(PAPER, (0, 1), 200, initial=(v, [0.0, 0.0])),
    "free_response-coupled": lambda v: tf.free_response(PAPER, (0, 1), 200, boundary=([0.0, 0.0], v), decoupling="coupled"),
    "solve_coupled": lambda v: tf.solve_coupled(PAPER, t_span=(0, 1), n_elements=200, boundary=([0.0, 0.0], v)),
    "compare_decoupling": lambda v: tf.compare_decoupling(PAPER, (0, 1), 200, boundary=(v, [0.0, 0.0])),
    "sweep": lambda v: tf.sweep(
        {"k1": [7500.0]}, t_span=(0, 1), n_elements=200, initial=(v, [0.0, 0.0]), execution=tf.SweepExecution(progress=False)
    ),
}


@pytest.mark.parametrize("entry", sorted(COORDINATE_ENTRY_POINTS))
@pytest.mark.parametrize(
    "value, exc, match",
    [
        ([np.nan, 0.0], ValueError, "values must be finite"),
        ([0.0, np.inf], ValueError, "values must be finite"),
        ([0.1, 0.2, 0.3], ValueError, "expected 2 values"),
        ([[0.1, 0.2]], ValueError, "expected 2 values"),
        ([], ValueError, "expected 2 values"),
        ("ab", TypeError, "expected 2 numbers"),
        (np.array([1j, 0]), TypeError, "got complex"),
        (np.array([True, False]), TypeError, "got dtype bool"),
        ([[0.1], [0.2, 0.3]], ValueError, "expected 2 values"),
    ],
    ids=["nan", "inf", "long", "2d", "empty", "str", "complex", "bool", "ragged"],
)
def test_bad_coordinate_vectors_name_the_argument(entry, value, exc, match):
    with pytest.raises(exc, match=r"^(initial|boundary)\[[01]\]: .*" + match):
        COORDINATE_ENTRY_POINTS[entry](value)


@pytest.mark.filterwarnings("ignore::tractor_fem.errors.DecouplingWarning")  # the paper model, Rayleigh: checked elsewhere
@pytest.mark.parametrize("entry", ["free_response", "solve_coupled", "free_response-coupled"])
def test_dtypes_layouts_and_read_only_inputs_give_the_float64_answer_and_are_not_mutated(entry):
    fn = COORDINATE_ENTRY_POINTS[entry]
    want = fn(np.array([0.05, 0.02])).x
    variants = {
        "int": np.array([5, 2]),
        "float32": np.array([0.05, 0.02], dtype=np.float32),
        "strided": np.array([0.05, 9.0, 0.02, 9.0])[::2],
        "read-only": readonly([0.05, 0.02]),
        "list": [0.05, 0.02],
        "tuple": (0.05, 0.02),
    }
    for name, v in variants.items():
        before = np.array(v, copy=True)
        got = fn(v).x
        scale = np.asarray(v, dtype=float)[0] / 0.05
        np.testing.assert_allclose(
            got, want * scale, rtol=1e-6 if name == "float32" else 1e-13, atol=1e-8 if name == "float32" else 1e-18, err_msg=name
        )
        np.testing.assert_array_equal(np.asarray(v), before, err_msg=f"{name} was mutated")


def test_fortran_order_non_contiguous_read_only_model_matrices():
    m = np.asfortranarray(np.array([[425.0, 1.0], [1.0, 225.0]]))
    big = np.zeros((4, 4))
    big[::2, ::2] = PAPER.stiffness
    k = big[::2, ::2]
    b = readonly(PAPER.damping)
    copies = [a.copy() for a in (m, b, k)]
    model = tf.SuspensionModel(m, b, k)
    ref = tf.SuspensionModel(np.ascontiguousarray(m), PAPER.damping.copy(), PAPER.stiffness.copy())
    np.testing.assert_array_equal(tf.modal_analysis(model).omega, tf.modal_analysis(ref).omega)
    np.testing.assert_array_equal(
        tf.solve_coupled(model, t_span=(0, 1), n_elements=100, initial=B0).x,
        tf.solve_coupled(ref, t_span=(0, 1), n_elements=100, initial=B0).x,
    )
    for a, c in zip((m, b, k), copies):
        np.testing.assert_array_equal(a, c)


@coarse_by_design
def test_batch_per_system_arrays_of_the_wrong_length_name_the_argument():
    with pytest.raises(ValueError, match=r"damping: expected one value or 3 \(one per system"):
        tf.solve_modal_batch(
            omega2=[1.0, 2.0, 3.0], damping=[0.1, 0.2], t_span=(0, 1), n_elements=10, initial=([1, 1, 1], [0, 0, 0])
        )
    with pytest.raises(ValueError, match="mass: expected one value or 2"):
        tf.solve_modal_batch(
            omega2=[1.0, 2.0], damping=0.1, mass=[1.0, 1.0, 1.0], t_span=(0, 1), n_elements=10, initial=([1, 1], [0, 0])
        )
    with pytest.raises(ValueError, match="damping: entry 0 is not finite"):
        tf.solve_modal_batch(omega2=[1.0, 2.0], damping=np.nan, t_span=(0, 1), n_elements=10, initial=([1, 1], [0, 0]))
    k, c = readonly([1.0, 4.0]), np.array([0.1, 0.2])[::1]
    tf.solve_modal_batch(omega2=k, damping=c, t_span=(0, 1), n_elements=10, initial=([1, 1], [0, 0]))
    assert c.tolist() == [0.1, 0.2]


# ---- under/overflow ------------------------------------------------------------------------


@coarse_by_design
@pytest.mark.filterwarnings("ignore::tractor_fem.errors.DecouplingWarning")  # the paper model, Rayleigh: checked elsewhere
@pytest.mark.parametrize("scale", [1e-300, 1e300])
def test_extreme_but_representable_initial_values_scale_exactly(scale):
    base = tf.free_response(PAPER, (0, 5), 1000, initial=([1.0, 1.0], [0.0, 0.0]))
    r = tf.free_response(PAPER, (0, 5), 1000, initial=([scale, scale], [0.0, 0.0]))
    for name in ("x", "v", "a"):
        np.testing.assert_allclose(
            getattr(r, name) / scale, getattr(base, name), rtol=1e-12, atol=1e-12 * np.abs(getattr(base, name)).max()
        )
    c0 = tf.solve_coupled(PAPER, t_span=(0, 5), n_elements=1000, boundary=([1.0, 1.0], [0.0, 0.0]))
    c = tf.solve_coupled(PAPER, t_span=(0, 5), n_elements=1000, boundary=([scale, scale], [0.0, 0.0]))
    np.testing.assert_allclose(c.x / scale, c0.x, rtol=1e-12, atol=1e-14)


def test_tiny_masses_give_the_same_motion_as_unit_masses():
    """M, B, K all scaled by 1e-200: the same equation. (Not under the paper's "rayleigh"
    quotient, which is taken against the identity and so depends on the unit of mass.)"""
    tiny = tf.SuspensionModel(PAPER.mass * 1e-200, PAPER.damping * 1e-200, PAPER.stiffness * 1e-200)
    for decoupling in ("diagonal", "coupled"):
        a = tf.free_response(tiny, (0, 5), 2000, initial=B0, decoupling=decoupling)
        b = tf.free_response(PAPER, (0, 5), 2000, initial=B0, decoupling=decoupling)
        np.testing.assert_allclose(a.x, b.x, rtol=1e-10, atol=1e-15)
    np.testing.assert_allclose(tf.modal_analysis(tiny).omega, tf.modal_analysis(PAPER).omega, rtol=1e-13)


def test_a_representable_acceleration_is_returned_when_k_x_alone_is_not():
    """x0 = (1e306, 1e306): K x0 overflows float64 (its terms reach 1.3e310) but the
    acceleration -(M^-1 K) x0 = (-1.26e307, 0) does not; the coupled path forms it from M^-1 K
    and returns it, to rounding of its largest term (eps times 3.3e307)."""
    x0 = np.array([1e306, 1e306])
    r = tf.free_response(PAPER, (0, 5), 1000, initial=(x0, [0, 0]), decoupling="coupled")
    expected = -np.linalg.solve(PAPER.mass, PAPER.stiffness) @ x0
    assert np.all(np.isfinite(r.a))
    np.testing.assert_allclose(r.a[0], expected, rtol=0, atol=1e-14 * 3.4e307)


@pytest.mark.parametrize(
    "call",
    [
        lambda: tf.free_response(PAPER, (0, 5), 1000, initial=([1e308, 1e308], [0, 0])),  # Phi^T M x overflows
        lambda: tf.free_response(PAPER, (0, 5), 1000, initial=([1e306, 1e306], [0, 0])),  # acceleration overflows
        # the acceleration itself, -(M^-1 K) x0 = 2.0e308 in its second coordinate, overflows
        lambda: tf.free_response(PAPER, (0, 5), 1000, initial=([3e306, -3e306], [0, 0]), decoupling="coupled"),
        lambda: tf.solve_coupled(PAPER, t_span=(0, 5), n_elements=1000, initial=([1e308, 1e308], [0, 0])),
        lambda: tf.solve_coupled(PAPER, t_span=(0, 5), n_elements=1000, boundary=([1e308, 1e308], [0, 0])),
        lambda: tf.solve_modal(omega2=4.0, damping=0.1, t_span=(0, 5), n_elements=1000, initial=(1e308, 0.0)),
        lambda: tf.solve_modal(omega2=4.0, damping=0.1, t_span=(0, 5), n_elements=1000, boundary=(1e308, 0.0)),
        lambda: tf.solve_tridiagonal([0, 0], [1e-300, 1e-300], [0, 0], [1e300, 1e300]),
        lambda: tf.solve_tridiagonal([0, 0], [1e-300, 1e-300], [0, 0], [1e300, 1e300], method="pivoted"),
        lambda: tf.element_matrix(1.0, 0.1, 1.0, 1e-320),
        lambda: tf.element_matrix(1e300, 0.0, 1.0, 1e-300),
        lambda: tf.element_matrix(1.0, 0.0, 1e300, 1e300),
    ],
    ids=[
        "proj",
        "accel",
        "accel-coupled",
        "coupled-ivp",
        "coupled-bvp",
        "modal-ivp",
        "modal-bvp",
        "tridiag-thomas",
        "tridiag-pivoted",
        "elem-h",
        "elem-m",
        "elem-k",
    ],
)
@coarse_by_design
def test_results_that_float64_cannot_hold_raise_solution_overflow_error(call):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # and no RuntimeWarning from NumPy on the way
        warnings.filterwarnings("ignore", "mesh too coarse for the horizon", tf.CoarseMeshWarning)  # coarse by design
        warnings.filterwarnings("ignore", ".*mesh too coarse for the horizon", tf.CoarseMeshWarning)
        with pytest.raises(tf.SolutionOverflowError, match="representable|overflow|not finite"):
            call()


def test_batch_system_whose_derivatives_overflow_is_isolated():
    b = tf.solve_modal_batch(omega2=[4.0, 4.0], damping=0.0, t_span=(0, 1), n_elements=100, initial=([1e308, 1.0], [0, 0]))
    assert isinstance(b.errors[0], tf.SolutionOverflowError) and "not representable" in str(b.errors[0])
    assert b.errors[1] is None and np.isfinite(b.eta_ddot[1]).all()


# ---- the bindings never panic --------------------------------------------------------------

Z2, O2 = np.zeros(2), np.ones(2)
B, I = _core.ConditionKind.BOUNDARY, _core.ConditionKind.INITIAL
E4 = np.eye(2)


def mesh(t1=0.0, t2=1.0, n=10, nodes=None):
    return _core.Mesh(t1=t1, t2=t2, n_elements=n, nodes=nodes)


def opts(method=_core.Method.AUTO, derivatives=_core.Derivatives.CENTRAL, threads=None):
    return _core.Options(
        method=method, pivoting=_core.Pivoting.AUTO, derivatives=derivatives, check_residual=True, threads=threads
    )


def copts(method=_core.CoupledMethod.AUTO, threads=None):
    return _core.CoupledOptions(method=method, check_residual=True, threads=threads)


def coupled(m=E4, b=0 * E4, k=E4, kind=I, first=Z2, second=Z2, method=_core.CoupledMethod.AUTO, **mkw):
    conds = _core.ArrayConditions(kind=kind, first=first, second=second)
    return _core.solve_coupled(mass=m, damping=b, stiffness=k, mesh=mesh(**mkw), conditions=conds, options=copts(method))


def coupled_batch(first=Z2, second=Z2, threads=None, m=E4):
    conds = _core.ArrayConditions(kind=I, first=first, second=second)
    return _core.solve_coupled_batch(
        mass=m, damping=0 * m, stiffness=m, mesh=mesh(), conditions=conds, options=copts(threads=threads)
    )


def batch(m=O2, c=O2, k=O2, load=None, nodes=None, options=None):
    conds = _core.ArrayConditions(kind=I, first=O2, second=O2)
    msh = mesh(nodes=nodes) if nodes is None else _core.Mesh(t1=0.0, t2=1.0, n_elements=nodes.size - 1, nodes=nodes)
    return _core.solve_modal_batch(
        mass=m, damping=c, omega2=k, mesh=msh, conditions=conds, load=load, order=1, options=options or opts()
    )


def modal(m=1.0, c=0.0, kind=I, n=4, nodes=None, load=None, order=1, **mkw):
    conds = _core.Conditions(kind=kind, first=1.0, second=0.0)
    return _core.solve_modal(
        mass=m,
        damping=c,
        omega2=1.0,
        mesh=mesh(n=n, nodes=nodes, **mkw),
        conditions=conds,
        load=load,
        order=order,
        options=opts(),
    )


def tridiag(lo, d, up, rhs, method=_core.TridiagonalMethod.AUTO):
    return _core.solve_tridiagonal(lower=lo, diag=d, upper=up, rhs=rhs, method=method)


CORE_CALLS = {
    "coupled dof=0": lambda: coupled(m=np.zeros((0, 0)), b=np.zeros((0, 0)), k=np.zeros((0, 0))),
    "coupled mass shape": lambda: coupled(m=np.ones((2, 3))),
    "coupled mass 1-D": lambda: coupled(m=np.ones(4)),
    "coupled n=0": lambda: coupled(kind=B, n=0),
    "coupled initial length": lambda: coupled(first=np.zeros(1)),
    "coupled kind": lambda: _core.ArrayConditions(kind="sideways", first=Z2, second=Z2),
    "coupled method": lambda: copts(method="magic"),
    "coupled reversed": lambda: coupled(t1=1.0, t2=0.0),
    "coupled nan span": lambda: coupled(t2=np.nan),
    "coupled nan mass": lambda: coupled(m=np.full((2, 2), np.nan)),
    "coupled singular mass": lambda: coupled(
        m=np.zeros((2, 2)), k=np.ones((2, 2)), kind=B, method=_core.CoupledMethod.BLOCK_THOMAS
    ),
    "coupled singular mass ivp": lambda: coupled(m=np.zeros((2, 2)), k=np.ones((2, 2)), second=O2),
    "coupled nodes inconsistent with n_elements": lambda: _core.solve_coupled(
        mass=E4,
        damping=E4,
        stiffness=E4,
        mesh=_core.Mesh(t1=0.0, t2=1.0, n_elements=5, nodes=np.array([0.0, 0.3, 1.0])),
        conditions=_core.ArrayConditions(kind=I, first=Z2, second=Z2),
        options=copts(),
    ),
    "coupled nodes not increasing": lambda: _core.solve_coupled(
        mass=E4,
        damping=E4,
        stiffness=E4,
        mesh=_core.Mesh(t1=0.0, t2=1.0, n_elements=2, nodes=np.array([0.0, 1.3, 1.0])),
        conditions=_core.ArrayConditions(kind=I, first=Z2, second=Z2),
        options=copts(),
    ),
    "coupled batch ragged": lambda: _core.ArrayConditions(kind=I, first=np.zeros(3), second=np.zeros(4)),
    "coupled batch not whole sets": lambda: coupled_batch(first=np.zeros(3), second=np.zeros(3)),
    "coupled batch dof=0": lambda: coupled_batch(m=np.zeros((0, 0))),
    "coupled batch threads=0": lambda: copts(threads=0),
    "options threads=2**64": lambda: opts(threads=2**64),
    "options threads huge": lambda: opts(threads=10**6),
    "batch lengths": lambda: batch(c=np.ones(1)),
    "batch loads": lambda: batch(load=np.zeros(3)),
    "batch nodes": lambda: batch(nodes=np.array([0.0, 1.0, 0.5])),
    "batch threads=0": lambda: opts(threads=0),
    "batch derivatives": lambda: opts(derivatives="sideways"),
    "batch mass": lambda: batch(m=np.array([1.0, -1.0])),
    "modal n=0": lambda: modal(n=0),
    "modal nodes": lambda: _core.Mesh(t1=0.0, t2=1.0, n_elements=2, nodes=np.array([0.0, 2.0, 1.0])),
    "modal nodes length": lambda: _core.Mesh(t1=0.0, t2=1.0, n_elements=7, nodes=np.array([0.0, 0.5, 1.0])),
    "modal nodes int": lambda: _core.Mesh(t1=0.0, t2=1.0, n_elements=2, nodes=np.array([0, 1, 2])),
    "modal load": lambda: modal(load=np.zeros(2)),
    "modal mass": lambda: modal(m=-1.0),
    "modal order": lambda: modal(order=9),
    "modal nan": lambda: modal(c=np.nan, kind=B),
    "modal nan conditions": lambda: _core.Conditions(kind=B, first=np.nan, second=0.0),
    "modal huge": lambda: modal(n=2**62),
    "modal positional": lambda: _core.solve_modal(1.0, 0.0, 1.0),
    "tridiag lengths": lambda: tridiag(np.ones(3), O2, O2, O2),
    "tridiag empty": lambda: tridiag(np.ones(0), np.ones(0), np.ones(0), np.ones(0), _core.TridiagonalMethod.PIVOTED),
    "tridiag thomas rhs": lambda: tridiag(O2, O2, O2, np.ones(1), _core.TridiagonalMethod.THOMAS),
    "tridiag method": lambda: tridiag(O2, O2, O2, O2, "magic"),
    "tridiag nan": lambda: tridiag(O2, np.array([np.nan, 1.0]), O2, O2, _core.TridiagonalMethod.THOMAS),
    "element h=0": lambda: _core.element_matrix(mass=1.0, damping=0.0, omega2=1.0, h=0.0),
    "element nan": lambda: _core.element_matrix(mass=np.nan, damping=0.0, omega2=1.0, h=1.0),
    "element inf": lambda: _core.element_matrix(mass=1.0, damping=0.0, omega2=np.inf, h=1.0),
}


@pytest.mark.parametrize("order", [1, 2, 3])
def test_coupled_binding_solves_non_uniform_nodes_like_the_scalar_core(order):
    # Two uncoupled copies of x'' + c x' + x = 0 (M = I, B = c I, K = I) on explicit nodes: each
    # coordinate is the scalar core's solution on the same nodes (a separate code path), to
    # rounding, and close to the closed form to the discretisation error.
    c = 0.3
    nodes = np.sort(np.concatenate([[0.0, 4.0], np.random.default_rng(5).uniform(0.0, 4.0, 79)]))
    msh = _core.Mesh(t1=0.0, t2=4.0, n_elements=nodes.size - 1, nodes=nodes)
    x, rep, _, _ = _core.solve_coupled(
        mass=E4, damping=c * E4, stiffness=E4, mesh=msh, order=order,
        conditions=_core.ArrayConditions(kind=I, first=np.array([1.0, -2.0]), second=Z2), options=copts(),
    )  # fmt: skip
    eta, _, _, _ = _core.solve_modal(
        mass=1.0, damping=c, omega2=1.0, mesh=msh, conditions=_core.Conditions(kind=I, first=1.0, second=0.0),
        load=None, order=order, options=opts(),
    )  # fmt: skip
    x = x.reshape(-1, 2)
    assert rep.solver == "marching"
    np.testing.assert_allclose(x[:, 0], eta, rtol=0, atol=1e-13)
    np.testing.assert_allclose(x[:, 1], -2.0 * eta, rtol=0, atol=2e-13)
    wd = np.sqrt(1.0 - c**2 / 4)
    exact = np.exp(-c * nodes / 2) * (np.cos(wd * nodes) + c / (2 * wd) * np.sin(wd * nodes))
    # Nodal error of degree-p elements: the local errors (omega h_e)^(2p+1) times the error
    # constant of the diagonal Pade approximant of exp, (p!)^4 / ((2p)!^2 (2p + 1)), add up.
    p = order
    bound = math.factorial(p) ** 4 / (math.factorial(2 * p) ** 2 * (2 * p + 1)) * float(np.sum(np.diff(nodes) ** (2 * p + 1)))
    assert float(np.max(np.abs(x[:, 0] - exact))) < bound


@pytest.mark.parametrize("name", sorted(CORE_CALLS))
def test_bindings_refuse_inconsistent_arguments_with_documented_errors(name):
    try:
        out = CORE_CALLS[name]()
    except DOCUMENTED:
        return
    # Per-system failures of a batch come back as exception objects in the results list.
    assert name.startswith("batch"), f"{name} returned {out!r}"
    eta, _, _, results = out
    rows = eta.reshape(len(results), -1)
    assert any(isinstance(r, DOCUMENTED) for r in results), results
    for r, row in zip(results, rows):
        if isinstance(r, BaseException):
            assert isinstance(r, DOCUMENTED) and np.isnan(row).all()
        else:
            assert isinstance(r, _core.ModalReport) and np.isfinite(row).all()


@DETERMINISTIC
@given(
    d=st.integers(1, 3),
    n=st.integers(1, 40),
    vals=st.lists(st.floats(allow_nan=True, allow_infinity=True, width=64), min_size=27, max_size=27),
    kind=st.sampled_from(["boundary", "initial"]),
    method=st.sampled_from(["auto", "shooting", "block_thomas", "sparse_lu"]),
    t2=st.floats(1e-6, 1e3),
)
def test_coupled_core_never_panics(d, n, vals, kind, method, t2):
    """Arbitrary (even non-finite, non-symmetric, singular) blocks straight into the binding."""
    v = np.array(vals)
    m, b, k = v[: d * d], v[9 : 9 + d * d], v[18 : 18 + d * d]
    first, second = v[:d] / 7.0, v[d : 2 * d] / 3.0
    with np.errstate(all="ignore"):
        try:
            conds = _core.ArrayConditions(kind=B if kind == "boundary" else I, first=first, second=second)
            method_enum = {
                "auto": _core.CoupledMethod.AUTO,
                "shooting": _core.CoupledMethod.SHOOTING,
                "block_thomas": _core.CoupledMethod.BLOCK_THOMAS,
                "sparse_lu": _core.CoupledMethod.SPARSE_LU,
            }[method]
            x, _rep = _core.solve_coupled(
                mass=m.reshape(d, d),
                damping=b.reshape(d, d),
                stiffness=k.reshape(d, d),
                mesh=mesh(0.0, t2, n),
                conditions=conds,
                options=copts(method_enum),
            )
        except DOCUMENTED:
            return
    assert x.shape == ((n + 1) * d,) and np.isfinite(x).all()


@DETERMINISTIC
@given(
    masses=st.lists(st.floats(1e-3, 1e3), min_size=1, max_size=3),
    springs=st.lists(st.floats(0.0, 1e4), min_size=3, max_size=3),
    dampers=st.lists(st.floats(0.0, 1e2), min_size=3, max_size=3),
    n=st.integers(1, 300),
    x0=st.floats(-1e3, 1e3),
    kind=st.sampled_from(["boundary", "initial"]),
    decoupling=st.sampled_from(["rayleigh", "diagonal", "coupled"]),
)
def test_free_response_on_random_chains_is_finite_or_a_documented_error(masses, springs, dampers, n, x0, kind, decoupling):
    d = len(masses)
    model = tf.SuspensionModel.chain(masses, springs[: d - 1], dampers[: d - 1], springs[:d], dampers[:d])
    cond = (np.full(d, x0), np.zeros(d))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tf.TractorFemWarning)
        try:
            r = tf.free_response(model, (0.0, 2.0), n, decoupling=decoupling, **{kind: cond})
        except (tf.SingularSystemError, tf.SolutionOverflowError, tf.UnstableMeshError):
            return
    assert np.isfinite(r.x).all() and np.isfinite(r.v).all() and np.isfinite(r.a).all()
    np.testing.assert_allclose(r.x[0], cond[0], rtol=1e-9, atol=1e-9)


# ---- acceptance ratios: tridiagonal solves -------------------------------------------------


def _dense(lower, diag, upper):
    n = diag.size
    return np.diag(diag) + np.diag(lower[1:], -1) + np.diag(upper[:-1], 1) if n > 1 else np.diag(diag)


def _ratios(a, x, xhat, b, cond=None):
    """``cond`` defaults to cond_inf(A); pass the condition number of the row-equilibrated
    matrix for graded rows (the solvers are invariant under row scaling, the normwise bound
    is not)."""
    r = np.linalg.norm(b - a @ xhat, np.inf)
    na = np.linalg.norm(a, np.inf)
    nx, nxh = np.linalg.norm(x, np.inf), np.linalg.norm(xhat, np.inf)
    scaled = r / (na * nxh * EPS)
    backward = r / ((na * nxh + np.linalg.norm(b, np.inf)) * EPS)
    cond = np.linalg.cond(a, np.inf) if cond is None else cond
    forward = np.linalg.norm(x - xhat, np.inf) / (nx * cond * EPS)
    return scaled, backward, forward


_TRIDIAGONAL_CASES = [
    (n, kind, method)
    for n in (1, 2, 3, 10, 200)
    for kind in ("dominant", "general", "graded", "tiny-pivot")
    for method in ("auto", "pivoted", "thomas")
    # Thomas without pivoting is only promised for dominant (and graded dominant) matrices;
    # a tridiagonal matrix with a (near) zero diagonal of odd order > 1 is (near) singular.
    if not (method == "thomas" and kind in ("general", "tiny-pivot")) and not (kind == "tiny-pivot" and n > 1 and n % 2 == 1)
]


def _tridiagonal_draw(n, kind, seed):
    rng = np.random.default_rng(seed)
    lo, up = rng.uniform(-1, 1, n), rng.uniform(-1, 1, n)
    if kind == "dominant":
        d = 2.5 + rng.uniform(0, 1, n)
    elif kind == "general":
        d = rng.uniform(-1, 1, n)
    elif kind == "graded":  # rows scaled over 40 orders of magnitude
        s = 10.0 ** np.linspace(-20, 20, n)
        lo, d, up = lo * s, (2.5 + rng.uniform(0, 1, n)) * s, up * s
    else:  # forces interchanges
        d = np.full(n, 1e-14)
    x = rng.uniform(-1, 1, n) * 10.0 ** rng.integers(-3, 4, n)
    return lo, d, up, x


@pytest.mark.parametrize("n, kind, method", _TRIDIAGONAL_CASES)
def test_tridiagonal_acceptance_ratios_on_manufactured_solutions(n, kind, method):
    # The ratios are meaningful for systems whose (row-equilibrated) condition number leaves
    # digits to check: draw again, deterministically, past the rare near-singular draw.
    for seed in range(1000 * n + len(kind), 1000 * n + len(kind) + 50):
        lo, d, up, x = _tridiagonal_draw(n, kind, seed)
        a = _dense(lo, d, up)
        cond = np.linalg.cond(a / np.abs(a).max(axis=1, keepdims=True), np.inf)
        if cond <= 1e12:
            break
    else:
        raise AssertionError("no well-conditioned draw in 50 seeds")
    b = a @ x
    sol = tf.solve_tridiagonal(lo, d, up, b, method=method)
    if kind == "graded" and sol.method == "pivoted" and n > 1:
        # Partial pivoting is not invariant under row scaling (LAPACK's dgtsv neither): hold
        # it to LAPACK's own forward error on the same system.
        from scipy.linalg.lapack import dgtsv

        *_, x_lapack, info = dgtsv(lo[1:].copy(), d.copy(), up[:-1].copy(), b.copy())
        assert info == 0
        err, err_lapack = np.abs(sol.x - x).max(), np.abs(x_lapack - x).max()
        assert err <= THRESH * max(err_lapack, EPS * np.abs(x).max()), (err, err_lapack)
        return
    scaled, backward, forward = _ratios(a, x, sol.x, b, cond)
    assert scaled < THRESH and backward < THRESH and forward < THRESH, (scaled, backward, forward, sol.method)
    assert sol.scaled_residual < THRESH


# ---- acceptance ratios: the modal solve against the exact discrete solution -----------------


def _modal_matrix(m, c, k, h, n):
    e = tf.element_matrix(m, c, k, h)
    a = np.zeros((n + 1, n + 1))
    for j in range(n):
        a[j : j + 2, j : j + 2] += e
    a[0, :], a[n, :] = 0.0, 0.0
    a[0, 0] = a[n, n] = 1.0
    return a


def _exact_discrete(m, c, k, h, n, start, end):
    """Nodal values solving the assembled recurrence exactly (mpmath, 50 digits):
    x_j = c1 r1^j + c2 r2^j with r the roots of K12 r^2 + (K11 + K22) r + K21 = 0."""
    with mpmath.workdps(50):
        m_, c_, k_, h_ = (mpmath.mpf(v) for v in (m, c, k, h))
        k11 = m_ / h_ + c_ / 2 - k_ * h_ / 3
        k12 = -m_ / h_ - c_ / 2 - k_ * h_ / 6
        k21 = -m_ / h_ + c_ / 2 - k_ * h_ / 6
        k22 = m_ / h_ - c_ / 2 - k_ * h_ / 3
        disc = mpmath.sqrt(mpmath.mpc((k11 + k22) ** 2 - 4 * k12 * k21))
        if disc == 0:  # double root 1 (rigid mode): a straight line
            return np.array([float(mpmath.mpf(start) + (mpmath.mpf(end) - start) * j / n) for j in range(n + 1)])
        r1, r2 = (-(k11 + k22) + disc) / (2 * k12), (-(k11 + k22) - disc) / (2 * k12)
        a_, b_ = mpmath.mpf(start), mpmath.mpf(end)
        det = r2**n - r1**n
        c1 = (a_ * r2**n - b_) / det
        c2 = (b_ - a_ * r1**n) / det
        return np.array([float(mpmath.re(c1 * r1**j + c2 * r2**j)) for j in range(n + 1)])


@pytest.mark.parametrize(
    "m, c, k, method",
    [
        (1.0, 0.0, 4.0, "auto"),  # undamped, oscillatory
        (1.0, 0.5, 4.0, "auto"),
        (1.0, 0.5, 4.0, "elimination"),
        (1.0, 10.0, 1.0, "auto"),  # overdamped (Thomas from the far end)
        (1.0, -0.3, 4.0, "auto"),  # negative damping: growing
        (2.0, 0.1, 56.0, "shooting"),
        (1e-200, 1e-200, 4e-200, "auto"),
        (1.0, 0.0, 0.0, "auto"),  # rigid mode: a straight line
    ],
)
@coarse_by_design
def test_modal_solve_acceptance_ratios_against_the_exact_discrete_solution(m, c, k, method):
    n, t2, start, end = 200, 5.0, 1.0, -0.5
    h = t2 / n
    sol = tf.solve_modal(omega2=k, damping=c, mass=m, t_span=(0.0, t2), n_elements=n, boundary=(start, end), method=method)
    x = _exact_discrete(m, c, k, h, n, start, end)
    a = _modal_matrix(m, c, k, h, n)
    b = np.zeros(n + 1)
    b[0], b[n] = start, end
    scaled, backward, forward = _ratios(a, x, sol.eta, b)
    assert scaled < THRESH and backward < THRESH and forward < THRESH, (scaled, backward, forward, sol.solver)


# ---- files are never truncated -------------------------------------------------------------


def test_atomic_write_keeps_the_old_file_when_writing_fails(tmp_path):
    target = tmp_path / "result.csv"
    target.write_text("old result\n")

    def failing(tmp: Path) -> None:
        tmp.write_text("half a ")
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError):
        _atomic_write(target, failing)
    assert target.read_text() == "old result\n"
    assert [p.name for p in tmp_path.iterdir()] == ["result.csv"]  # no temporary left behind


@pytest.mark.filterwarnings("ignore::tractor_fem.errors.DecouplingWarning")  # the paper model, Rayleigh: checked elsewhere
@coarse_by_design
def test_sweep_tables_survive_a_failing_rewrite(tmp_path, monkeypatch):
    res = tf.sweep(
        {"k1": [7000.0, 8000.0]}, t_span=(0, 1), n_elements=100, initial=B0, execution=tf.SweepExecution(progress=False)
    )
    path = res.to_csv(tmp_path / "s.csv")
    before = path.read_bytes()
    import pandas as pd

    def boom(self, *a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(pd.DataFrame, "to_csv", boom)
    with pytest.raises(OSError):
        res.to_csv(path)
    assert path.read_bytes() == before


def cli(*args):
    return subprocess.run([sys.executable, "-m", "tractor_fem.cli", *args], capture_output=True, text=True, timeout=300)


SCENARIO = '[model]\npreset = "paper"\n[scenario]\nt_span = [0, 1]\nn_elements = {n}\ninitial = {{ displacement = [0.05, 0.02], velocity = [0, 0] }}\n[output]\nstem = "r"\nplots = false\n'


def test_cli_run_failure_after_a_good_run_leaves_the_result_intact_and_warnings_are_one_line(tmp_path):
    cfg = tmp_path / "a.toml"
    cfg.write_text(SCENARIO.format(n=20))  # coarse: the fast mode warns
    res = cli("run", str(cfg), "--out", str(tmp_path))
    assert res.returncode == 0, res.stderr
    lines = res.stderr.strip().splitlines()
    # the coarse fast mode, and the paper's Rayleigh decoupling of the scenario's default
    assert any(line.startswith("warning: CoarseMeshWarning: ") for line in lines), res.stderr
    assert any(line.startswith("warning: DecouplingWarning: decoupling='rayleigh'") for line in lines), res.stderr
    assert all(line.startswith(("warning: CoarseMeshWarning: ", "warning: DecouplingWarning: ")) for line in lines), res.stderr
    before = (tmp_path / "r.csv").read_bytes()
    cfg.write_text(SCENARIO.format(n=HUGE))
    res = cli("run", str(cfg), "--out", str(tmp_path), "--force")
    assert res.returncode == 2 and res.stderr.strip().splitlines() == [res.stderr.strip()]
    assert "MemoryError" not in res.stderr and "GiB but only" in res.stderr
    assert ": scenario.n_elements: " in res.stderr
    assert (tmp_path / "r.csv").read_bytes() == before


@pytest.mark.parametrize(
    "text, key",
    [
        (
            SCENARIO.format(n=10).replace("t_span = [0, 1]", "t_span = [1, 0]"),
            "scenario.t_span: must satisfy t1 < t2, got [1.0, 0.0]",
        ),
        (
            SCENARIO.format(n=10).replace("velocity = [0, 0]", "velocity = [0, -inf]"),
            "scenario.initial.velocity[1]: must be finite",
        ),
        (SCENARIO.format(n="true"), "scenario.n_elements"),
        (SCENARIO.format(n=10) + "extra = 1\n", "output.extra: unknown key"),
        (
            SCENARIO.format(n=10).replace(
                'preset = "paper"',
                "mass = [[1.0, 0.0], [0.0, nan]]\ndamping = [[0.0, 0.0], [0.0, 0.0]]\nstiffness = [[1.0, 0.0], [0.0, 1.0]]",
            ),
            "model.mass[1][1]: must be finite",
        ),
        # errors of the solve that come from a key (they had no file or key before)
        (
            SCENARIO.format(n=10).replace("t_span = [0, 1]", "t_span = [-1.7e308, 1.7e308]"),
            "scenario.t_span: the horizon t2 - t1 of [-1.7e+308, 1.7e+308] is beyond float64",
        ),
        (SCENARIO.format(n=10**19), "scenario.n_elements: 10000000000000000000 elements are more than any array can index"),
        (
            SCENARIO.format(n=2**64) + '[excitation]\nload = "loads.csv"\n',  # a load is formed on the nodes first
            "scenario.n_elements: 18446744073709551616 elements are more than any array can index",
        ),
        (SCENARIO.format(n=10).replace('stem = "r"', 'stem = "a\\u0000b"'), "output.stem: expected a plain file name stem"),
        (SCENARIO.format(n=10).replace('stem = "r"', 'stem = "a\\nb"'), "output.stem: expected a plain file name stem"),
    ],
)
def test_cli_run_bad_configs_name_file_and_key(tmp_path, text, key):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(text)
    res = cli("run", str(cfg), "--out", str(tmp_path))
    assert (res.returncode == 2 and res.stderr.strip() == f"error: {cfg}: {key}") or (
        res.returncode == 2 and res.stderr.strip().startswith(f"error: {cfg}: {key}")
    ), res.stderr


def test_cli_run_unstable_mesh_names_the_element_count(tmp_path):
    # two elements of 1 s: the fast mode's march would grow; the refusal had no file or key
    head = "eigenvalues -0.06748 +/- 7.489i 1/s: mesh too coarse to be stable"
    cfg = tmp_path / "few.toml"
    cfg.write_text(SCENARIO.format(n=2).replace("[0, 1]", "[0, 2]").replace("[output]", 'decoupling = "coupled"\n[output]'))
    res = cli("run", str(cfg), "--out", str(tmp_path / "out"))
    assert res.returncode == 2, res.stderr
    last = res.stderr.strip().splitlines()[-1]
    assert last.startswith(f"error: {cfg}: scenario.n_elements: {head}"), res.stderr
    assert all(line.startswith("warning: ") for line in res.stderr.strip().splitlines()[:-1]), res.stderr
    assert not (tmp_path / "out").exists()


def test_cli_paper_and_sweep_unwritable_out_exit_2_one_line(tmp_path):
    blocker = tmp_path / "blocker"
    blocker.write_text("x")
    res = cli("paper", "--out", str(blocker / "sub"))
    why = f"error: {blocker / 'sub'}: cannot be the output folder: {blocker} is not a folder"
    assert res.returncode == 2 and res.stderr.strip() == why, res.stderr
    cfg = tmp_path / "s.toml"
    cfg.write_text(
        SCENARIO.format(n=200).replace('[output]\nstem = "r"\nplots = false\n', '[sweep]\nk1 = [7000.0]\n[output]\nstem = "s"\n')
    )
    res = cli("sweep", str(cfg), "--out", str(blocker / "sub"), "--no-progress")
    assert res.returncode == 2, res.stderr
    assert [line for line in res.stderr.splitlines() if not line.startswith("warning: ")] == [why], res.stderr
    assert blocker.read_text() == "x"


# ---- memory limits: MemoryError, never a PanicException or an abort --------------------------

_UNDER_LIMIT = r"""
import resource, sys
limit = 3 * 2**30
resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
import numpy as np
import tractor_fem as tf
from tractor_fem import _core

def outcome(fn):
    try:
        fn()
    except MemoryError as exc:
        return "MemoryError: " + str(exc)
    except BaseException as exc:
        return f"{type(exc).__module__}.{type(exc).__name__}: {exc}"
    return "returned"

n = 2 * 10**8
I = _core.ConditionKind.INITIAL
opts = _core.Options(method=_core.Method.AUTO, pivoting=_core.Pivoting.AUTO, derivatives=_core.Derivatives.CENTRAL,
                     check_residual=True, threads=None)
mesh = _core.Mesh(t1=0.0, t2=1.0, n_elements=n)
one = np.ones(2)
cases = {
    "solve_modal": lambda: tf.solve_modal(omega2=4.0, damping=0.1, t_span=(0, 1), n_elements=n, initial=(1.0, 0.0)),
    "solve_modal_batch": lambda: tf.solve_modal_batch(omega2=[4.0], t_span=(0, 1), n_elements=n, initial=(1.0, 0.0)),
    "solve_coupled": lambda: tf.solve_coupled(tf.SuspensionModel.paper(), t_span=(0, 1), n_elements=n, initial=([1, 1], [0, 0])),
    # straight into the bindings, past the Python memory check: the allocations themselves fail
    "_core.solve_modal": lambda: _core.solve_modal(mass=1.0, damping=0.1, omega2=4.0, mesh=mesh,
        conditions=_core.Conditions(kind=I, first=1.0, second=0.0), load=None, order=1, options=opts),
    "_core.solve_modal_batch": lambda: _core.solve_modal_batch(mass=one, damping=one, omega2=one, mesh=mesh,
        conditions=_core.ArrayConditions(kind=I, first=one, second=one), load=None, order=1, options=opts),
    "_core.solve_coupled_batch": lambda: _core.solve_coupled_batch(mass=np.eye(2), damping=np.eye(2), stiffness=np.eye(2),
        mesh=mesh, conditions=_core.ArrayConditions(kind=I, first=np.ones(4), second=np.ones(4)),
        options=_core.CoupledOptions(method=_core.CoupledMethod.AUTO, check_residual=True, threads=None)),
}
for name, fn in cases.items():
    print(name, "->", outcome(fn), flush=True)
"""


def test_solves_under_an_address_space_limit_raise_memory_error():
    """``RLIMIT_AS`` of 3 GiB, 2e8 elements (1.6 GB per array): every entry point, and every
    binding called past the Python-side check, ends in MemoryError in a process that survives."""
    proc = subprocess.run([sys.executable, "-c", _UNDER_LIMIT], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = dict(line.split(" -> ", 1) for line in proc.stdout.splitlines() if " -> " in line)
    assert len(lines) == 6, proc.stdout
    for name, result in lines.items():
        assert result.startswith("MemoryError"), f"{name}: {result}"
    from tractor_fem import _validation

    if (_validation._mem_available() or 0) > 4 * 2**30 and (_validation._cgroup_left() or 2**62) > 4 * 2**30:
        for name in ("solve_modal", "solve_modal_batch", "solve_coupled"):
            assert "RLIMIT_AS" in lines[name], lines[name]  # the Python check names the limit it met


def test_check_memory_reads_the_process_limits(monkeypatch):
    from tractor_fem import _validation

    monkeypatch.setattr(_validation, "_mem_available", lambda: 64 * 2**30)
    monkeypatch.setattr(_validation, "_address_space_left", lambda: 2 * 2**30)
    monkeypatch.setattr(_validation, "_cgroup_left", lambda: 1 * 2**30)
    with pytest.raises(MemoryError, match=r"needs 1\.5 GiB but only 1\.0 GiB .*cgroup memory\.max"):
        _validation.check_memory("x", 3 * 2**26)
    _validation.check_memory("x", 2**27 - 1)  # 1 GiB - 8 B fits
    monkeypatch.setattr(_validation, "_cgroup_left", lambda: None)
    with pytest.raises(MemoryError, match="RLIMIT_AS"):
        _validation.check_memory("x", 3 * 2**28)


def test_coupled_batch_conditions_not_whole_sets_name_first():
    with pytest.raises(ValueError, match=r"conditions\.first: length 3 is not a whole number of condition sets of 2"):
        CORE_CALLS["coupled batch not whole sets"]()


# ---- explicit nodes nearly equal, horizons beyond float64 ------------------------------------


def test_nodes_closer_than_float64_resolves_are_refused_as_the_uniform_mesh_refuses_them():
    # merging two grids with np.unique leaves 0.1 * 3 and linspace's 0.3 one spacing apart
    nodes = np.unique(np.concatenate([np.linspace(0.0, 3.0, 3001), [0.1 * k for k in range(31)]]))
    for decoupling in ("rayleigh", "coupled"):
        with pytest.raises(ValueError, match=r"^nodes: entries \d+ and \d+ .* float64 spacings apart: .* merge them$"):
            tf.free_response(PAPER, None, None, nodes=nodes, initial=B0, decoupling=decoupling)
    with pytest.raises(ValueError, match=r"^nodes: entries"):
        tf.solve_modal(omega2=1.0, nodes=nodes, initial=(1.0, 0.0))


@pytest.mark.parametrize("decoupling", ["diagonal", "coupled"])
def test_an_element_a_few_spacings_long_is_reported_and_its_error_stays_within_the_note(decoupling):
    # The rounding near an element of h = k float64 spacings of its times is bounded by about
    # 1 / k relative (the note's figure); elements of 2**20 spacings or more are not reported.
    base = tf.free_response(PAPER, (0.0, 3.0), 3000, initial=B0, order=3, decoupling=decoupling)
    for h, noted in ((1e-15, True), (1e-6, False)):
        nodes = np.sort(np.r_[base.t, 1.0 + h])
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            r = tf.free_response(PAPER, None, None, nodes=nodes, initial=B0, order=3, decoupling=decoupling)
        notes = [str(w.message) for w in caught if str(w.message).startswith("nodes: element")]
        assert len(notes) == (1 if noted else 0)
        spacings = float(nodes[np.searchsorted(nodes, 1.0 + h)] - 1.0) / (np.finfo(float).eps * (1.0 + h))
        keep = np.searchsorted(r.t, base.t)
        assert np.array_equal(r.t[keep], base.t)
        for a, b in ((r.x[keep], base.x), (r.v[keep], base.v)):
            assert np.max(np.abs(a - b)) / np.max(np.abs(b)) <= 1.0 / spacings
        if noted:
            assert f"up to about {1.0 / spacings:.1g} relative" in notes[0]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", tf.TractorFemWarning)
                sol = tf.solve_coupled(PAPER, nodes=nodes, initial=B0, order=3)
            assert notes[0] in sol.warnings  # and on the solution, as every degraded result


@pytest.mark.parametrize(
    "call",
    [
        lambda span: tf.free_response(PAPER, span, 100, initial=B0),
        lambda span: tf.free_response(PAPER, span, 100, initial=B0, decoupling="coupled"),
        lambda span: tf.solve_modal(omega2=7.0, damping=1.0, t_span=span, n_elements=100, initial=(1.0, 0.0)),
        lambda span: tf.solve_coupled(PAPER, t_span=span, n_elements=100, initial=B0),
    ],
)
def test_horizons_beyond_float64_are_named_errors_or_warned_results(call):
    with pytest.raises(ValueError, match=r"^t_span: the horizon t2 - t1 of .* is beyond float64$"):
        call((-1e308, 1e308))
    # 1e300 s in 100 elements: no accuracy at all, said so (never a bare OverflowError)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            call((0.0, 1e300))
        except tf.TractorFemError:
            return
    assert any(issubclass(w.category, tf.CoarseMeshWarning) for w in caught)


@pytest.mark.filterwarnings("ignore:mesh too coarse:tractor_fem.CoarseMeshWarning")  # the refused meshes
def test_an_element_system_coefficient_is_judged_against_its_own_element():
    # upper = -(m/h + k h/6) - c/2 vanishes for c = -2 m/h (k = 0): refused, naming how the
    # mesh was given ...
    for kw in ({"t_span": (0.0, 1.0), "n_elements": 100}, {"nodes": np.linspace(0.0, 1.0, 101)}):
        key = "n_elements" if "n_elements" in kw else "nodes"
        with pytest.raises(ValueError, match=rf"^{key}: the upper coefficient of the element system vanishes"):
            tf.solve_modal(omega2=0.0, damping=-200.0, initial=(1.0, 0.0), **kw)
    # ... but a 1e-15 s first element (at t = 0, exactly representable) does not make the
    # 1e-3 s elements after it look vanishing: the modal path solves it as the coupled one does,
    # and both agree with the uniform mesh it shifts by 1e-15 s.
    nodes = np.r_[0.0, 1e-15 + np.linspace(0.0, 2.0, 2001)]
    for decoupling in ("diagonal", "coupled"):
        shifted = tf.free_response(PAPER, None, None, nodes=nodes, initial=B0, decoupling=decoupling)
        uniform = tf.free_response(PAPER, (0.0, 2.0), 2000, initial=B0, decoupling=decoupling)
        assert np.max(np.abs(shifted.x[1:] - uniform.x)) <= 1e-12 * np.max(np.abs(uniform.x))


@pytest.mark.parametrize("scale", [1e-300, 1e300])
@pytest.mark.parametrize("decoupling", ["diagonal", "coupled"])
def test_a_model_scaled_to_the_ends_of_float64_moves_as_the_unscaled_one(scale, decoupling):
    # M, B, K all times s leave the equations of motion unchanged, so x, v, a must not change
    # beyond rounding: the scaled and unscaled runs round differently in each of the 5000 steps,
    # by about eps each, and the march keeps its sums compensated, so 1e-13 of the motion.
    # Before, the checks' Frobenius norms and rates overflowed their squares: RuntimeWarnings
    # from numpy, and (c / 2m)^2 raised a bare OverflowError on tiny masses. The paper's
    # Rayleigh quotient is left out: it is not invariant under this scaling (B_i grows with s).
    scaled = tf.SuspensionModel(PAPER.mass * scale, PAPER.damping * scale, PAPER.stiffness * scale)
    run = lambda model: tf.free_response(model, (0.0, 5.0), 5000, initial=([0.01, 0.0], [0.0, 0.0]), decoupling=decoupling)
    ref = run(PAPER)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        got = run(scaled)
    for q in ("x", "v", "a"):
        np.testing.assert_allclose(getattr(got, q), getattr(ref, q), rtol=0.0, atol=1e-13 * np.abs(getattr(ref, q)).max())


def test_time_deltas_are_refused_not_read_without_their_unit():
    # numpy.timedelta64 is an integer subtype: milliseconds were run as seconds (a 5 s mesh
    # as 5000 s), and scalars failed inside float() naming nothing.
    ms = np.arange(0, 5001, 50).astype("timedelta64[ms]")
    with pytest.raises(TypeError, match=r"^nodes: expected real numbers, got dtype timedelta64\[ms\]$"):
        tf.free_response(PAPER, nodes=ms, initial=B0, decoupling="coupled")
    with pytest.raises(TypeError, match=r"^t_span\[0\]: expected a real number, got timedelta64$"):
        tf.free_response(PAPER, (np.timedelta64(0, "s"), np.timedelta64(5, "s")), 100, initial=B0)
    with pytest.raises(TypeError, match=r"^n_elements: expected an integer, got timedelta64"):
        tf.free_response(PAPER, (0.0, 5.0), np.timedelta64(100), initial=B0)
    with pytest.raises(TypeError, match=r"^frequencies: expected real numbers, got dtype timedelta64\[s\]$"):
        tf.frequency_response(PAPER, np.array([1, 2], dtype="m8[s]"))


class _HugeGround:
    """Finite ground heights whose products with the ground springs overflow float64."""

    def displacement(self, t):
        return np.full(t.size, 1e306)

    def velocity(self, t):
        return np.zeros(t.size)


@pytest.mark.parametrize("decoupling", ["rayleigh", "coupled"])
@pytest.mark.parametrize("with_load", [False, True])
def test_a_ground_load_beyond_float64_names_the_ground(decoupling, with_load):
    # Before: "load: entry 0 (flat) is not finite" with an all-zero load beside it, and a
    # transfer-map overflow without one.
    kw = {"load": np.zeros((1001, 2))} if with_load else {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tf.DecouplingWarning)
        with pytest.raises(ValueError, match=r"^ground: the ground load G_k z \+ G_b z' is beyond float64"):
            tf.forced_response(PAPER, (0, 1), 1000, initial=([0, 0], [0, 0]), ground=_HugeGround(), decoupling=decoupling, **kw)


def test_callables_see_read_only_times_and_the_result_keeps_its_own_load():
    # A callable that shifted its argument in place moved Response.t (the solve kept the mesh);
    # a load array given was the result's own, so editing it changed a frozen result.
    class Shifting:
        def displacement(self, t):
            t -= 0.5
            return np.zeros(t.size)

        def velocity(self, t):
            return np.zeros(t.size)

    with pytest.raises(ValueError, match=r"^ground\.displacement: the callable raised ValueError: .*read-only"):
        tf.forced_response(PAPER, (0, 1), 10, initial=([0, 0], [0, 0]), ground=Shifting(), decoupling="coupled")
    load = np.ones((2001, 2))
    resp = tf.forced_response(PAPER, (0, 2), 2000, initial=([0, 0], [0, 0]), load=load, decoupling="coupled")
    load[:] = 99.0
    np.testing.assert_array_equal(resp.load, np.ones((2001, 2)))
    kept = np.ones((2001, 2))
    resp = tf.forced_response(
        PAPER,
        (0, 2),
        2000,
        initial=([0, 0], [0, 0]),
        load=lambda t: kept if t.size == 2001 else np.ones((t.size, 2)),
        decoupling="coupled",
    )
    kept[:] = 99.0
    np.testing.assert_array_equal(resp.load, np.ones((2001, 2)))


def test_steady_state_names_a_non_finite_amplitude():
    with pytest.raises(ValueError, match=r"^amplitude: entry 0 is not finite \(nan"):
        tf.steady_state(PAPER, 1.0, np.nan, [0.0])
    with pytest.raises(ValueError, match=r"^amplitude: expected 1 value, got shape \(2,\)$"):
        tf.steady_state(PAPER, 1.0, [1.0, 2.0], [0.0])


def test_road_coverage_errors_name_the_input_and_solver_warnings_the_callers_line():
    # Before: "t: the road profile ..." (an argument the caller never passed), and the
    # CoarseMeshWarnings of a response attributed to response.py.
    front = tf.Road.from_arrays([0, 1, 2, 3], [0, 0.01, 0, 0.01], speed=1.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", tf.road.CoarseProfileWarning)
        with pytest.raises(ValueError, match=r"^ground\[1\]\[0\]: the road profile reaches s = 3 m"):
            tf.forced_response(PAPER, (0, 6), 100, initial=([0, 0], [0, 0]), ground=(np.eye(2), [front, front.at_offset(1.0)]))
    # a speed history that ends before the run: named by the input too (it said "t: ...")
    history = tf.Road.harmonic(0.01, 2.0, speed=([0.0, 4.0], [1.0, 2.0]))
    with pytest.raises(ValueError, match=r"^ground: 6\.0 s is outside the speed history \(0\.0 s to 4\.0 s\)$"):
        tf.forced_response(PAPER, (0, 6), 100, initial=([0, 0], [0, 0]), ground=history)
    for decoupling in ("diagonal", "coupled"):
        with pytest.warns(tf.CoarseMeshWarning) as record:
            tf.free_response(PAPER, (0, 50), 200, initial=([0.05, 0.02], [0, 0]), decoupling=decoupling)
        assert {Path(w.filename).resolve() for w in record} == {Path(__file__).resolve()}


@pytest.mark.parametrize(
    "entry",
    [
        tf.modal_analysis,
        tf.stability,
        lambda m: tf.free_response(m, (0.0, 1.0), 100, initial=([0.01], [0.0])),
        lambda m: tf.solve_coupled(m, t_span=(0.0, 1.0), n_elements=100, initial=([0.01], [0.0])),
        lambda m: tf.ride.ride_estimate(m, "D", 3.0, coordinate=0),
        lambda m: tf.ride.default_warmup(m),
        lambda m: tf.ride.ride_day(m, tf.Road.iso8608("D", speed=3.0, length=300.0), 10.0, coordinate=0, warmup=0.0),
    ],
)
def test_a_model_whose_rates_overflow_is_refused_by_name(entry):
    # each entry is finite, so the model is accepted; k / m = 1e400 was a SciPy "array must not
    # contain infs or NaNs" from deep inside the eigen-solvers
    with pytest.raises(ValueError, match=r"^model: M\^-1 K or M\^-1 B is beyond float64"):
        entry(tf.SuspensionModel(1e-200, 0.0, 1e200))


@pytest.mark.parametrize(
    "entry",
    [tf.modal_analysis, tf.stability, lambda m: tf.free_response(m, (0.0, 1.0), 100, initial=([0.01, 0.0], [0.0, 0.0]))],
)
def test_a_stiffness_matrix_whose_norm_overflows_is_refused_by_name(entry):
    """k1 = 1e308 N/m on the paper's masses: each k / m is finite, but the norm of K (2e308) is
    not, so the rounding tolerance of the modes was inf and every mode was 0 Hz, silently (a
    sweep's row: frequency_hz_1 = frequency_hz_2 = 0, damping ratio inf)."""
    model = tf.SuspensionModel.two_dof(m1=425.0, m2=225.0, k1=1e308, k2=5350.0, b1=20.0, b2=1.0)
    with pytest.raises(ValueError, match=r"^model: the norm of the stiffness matrix \(largest entry 1e\+308 N/m\) is beyond"):
        entry(model)


def test_cli_configs_name_a_model_whose_rates_overflow(tmp_path):
    model = "mass = [[1e-200]]\ndamping = [[0.0]]\nstiffness = [[1e200]]"
    cfg = tmp_path / "m.toml"
    cfg.write_text(
        SCENARIO.format(n=10).replace('preset = "paper"', model).replace("[0.05, 0.02]", "[0.05]").replace("[0, 0]", "[0]")
    )
    res = cli("run", str(cfg), "--out", str(tmp_path / "out"))
    assert res.returncode == 2 and res.stderr.strip() == (
        f"error: {cfg}: model: M^-1 K or M^-1 B is beyond float64 (the squared frequencies k/m and the damping rates b/m "
        "of this model): express it in other units"
    ), res.stderr


@pytest.mark.filterwarnings("ignore::tractor_fem.IllConditionedWarning")
def test_symmetric_parts_near_the_float64_range_stay_finite():
    # (A + A^T) / 2 overflowed where the entries are near 1.8e308: the stability check's M + B K^-1 B
    # / 4 was SciPy's "array must not contain infs or NaNs", the diagonal decoupling's damping inf.
    # Re(lambda) = -b / 2m = -5e-309 1/s, below the eigenvalues' rounding: the energy function
    # proves the decay. SciPy's matrix_balance no longer leaks a RuntimeWarning (a NaN cast).
    assert tf.stability(tf.SuspensionModel(1e308, 1.0, 1.0)).verdict == "exponentially stable"
    assert tf.modal_analysis(tf.SuspensionModel(1.0, 1.5e308, 1.0), "diagonal").modal_damping[0] == 1.5e308


def test_a_model_damped_past_float64_is_refused_by_its_stability_check():
    # b^2 / k = 1e450: the Lyapunov bound's M + B K^-1 B / 4 overflows, the rates do not
    model = tf.SuspensionModel(1e-150, 1e150, 1e-150)
    assert tf.modal_analysis(model).n_modes == 1
    with pytest.raises(ValueError, match=r"^model: M \+ B K\^-1 B / 4 is beyond float64"):
        tf.stability(model)


@pytest.mark.parametrize(
    ("call", "error", "match"),
    [
        # each was a "could not convert string to float" naming nothing, or was accepted
        (lambda: tf.SuspensionModel.chain(["a"], [], []), TypeError, r"^masses: expected real numbers"),
        (
            lambda: tf.SuspensionModel.chain([True, True], [1.0], [1.0]),
            TypeError,
            r"^masses: expected real numbers, got dtype bool",
        ),
        (lambda: tf.SuspensionModel.chain([1.0, 2.0], [1j], [1.0]), TypeError, r"^springs: expected real numbers, got complex"),
        (lambda: tf.modal_analysis(PAPER).decoupling_error("5"), TypeError, r"^horizon: expected a time in s, got str '5'"),
        (lambda: tf.Road.bump(1.0, 0.4, 0.03, speed=3.0).displacement("a"), TypeError, r"^t: expected times in s, got str"),
        (lambda: tf.weighting("Wk").magnitude("a"), TypeError, r"^f: expected frequencies in Hz, got str"),
        (
            lambda: tf.Road.bump(1.0, 0.4, 0.03, speed=3.0).displacement([[0.1, 0.2], [0.3]]),
            ValueError,
            r"^t: expected times in s",
        ),
        (lambda: tf.modal_analysis(PAPER).decoupling_error(10**400), ValueError, r"^horizon: expected a finite time > 0 s"),
        (lambda: tf.SuspensionModel.chain([10**400, 1.0], [1.0], [0.0]), ValueError, r"^masses\[0\]: must be finite"),
    ],
)
def test_arguments_of_the_wrong_type_are_refused_by_name(call, error, match):
    with pytest.raises(error, match=match):
        call()


def test_a_chain_takes_python_integers_past_int64():
    # read entry by entry (NumPy holds 10**20 as an object array, which the type check refuses)
    model = tf.SuspensionModel.chain([10**20, 1], [1.0], [0.0])
    assert model.mass[0, 0] == 1e20 and model.mass[1, 1] == 1.0


def test_a_streamed_table_under_a_file_is_refused_by_name(tmp_path):
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    target = blocker / "sub" / "m.csv"
    with pytest.raises(ValueError, match=r"^to\[0\]: .*afile' is a file, not a folder$"):  # was FileExistsError
        tf.stream_sweep({"k1": [5000.0]}, target, t_span=(0, 1), n_elements=50, initial=B0)
    assert blocker.read_text() == "x"


def _in_a_forked_child(n: int) -> list[float]:
    x0 = (np.array([0.1, 0.0]), np.zeros(2))
    out = []
    for decoupling in ("rayleigh", "coupled"):
        r = tf.free_response(tf.SuspensionModel.paper(), (0.0, 5.0), n, initial=x0, decoupling=decoupling)
        out += [float(r.x[-1, 0]), float(r.a[n // 2, 1])]
    return out


@pytest.mark.skipif(sys.platform != "linux", reason="the fork start method")
@pytest.mark.filterwarnings("ignore:.*multi-threaded.*:DeprecationWarning")  # Python 3.12+ on fork after threads
@pytest.mark.filterwarnings("ignore::tractor_fem.errors.DecouplingWarning")
def test_a_child_forked_after_a_parallel_solve_solves_too():
    # A child forked after the parent's solves ran on rayon's global pool inherits that pool
    # without its threads: its first parallel solve waited forever (multiprocessing or
    # ProcessPoolExecutor with "fork", Linux's default before Python 3.14). The child now runs on
    # its own pool, with the same results (they do not depend on the threads).
    import multiprocessing

    n = 200_000  # above the core's threshold for parallel work
    here = _in_a_forked_child(n)
    with multiprocessing.get_context("fork").Pool(1) as pool:
        there = pool.apply_async(_in_a_forked_child, (n,)).get(timeout=120)
    assert there == here


def test_a_coordinate_far_lighter_than_the_others_keeps_the_slow_roots_or_is_refused():
    # The mesh checks took the roots from the state matrix M^-1 [K B], which for a 1e-20 kg
    # coordinate beside 1 kg loses every digit of the slow roots (-19.97 came out as 0); the
    # checks then passed a coupled solve whose x grew from 0.05 m to 98 m. As the light mass
    # goes to 0 the slow roots tend to those of (0.1 s + 2)(s^2 + 0.1 s + 1) - 1 = 0, the
    # equations with the light coordinate massless: at 1e-14 kg they differ from them by
    # about 1e-14 relative, and the pencil of M, B, K gives them to rounding of its entries.
    from tractor_fem import diagnostics

    stiffness, damping = np.array([[2.0, -1.0], [-1.0, 1.0]]), np.diag([0.1, 0.1])
    by_imag = lambda z: (z.imag, z.real)  # conjugates apart, whatever the rounding of their real parts
    limit = sorted(np.roots([0.1, 2.01, 0.3, 1.0]), key=by_imag)
    light = np.diag([1e-14, 1.0])
    roots = diagnostics._state_roots(light, damping, stiffness)
    roots = roots[np.argsort(np.abs(roots))]
    np.testing.assert_allclose(sorted(roots[:3], key=by_imag), limit, rtol=1e-10)
    assert roots[3].real == pytest.approx(-0.1 / 1e-14, rel=0.05)  # -B11 / m1, to the pencil's rounding of m1
    too_light = tf.SuspensionModel(mass=np.diag([1e-20, 1.0]), damping=damping, stiffness=stiffness)
    with pytest.raises(ValueError, match=r"^mass: a coordinate is too light beside the others for float64"):
        tf.free_response(too_light, (0.0, 2.0), 200, initial=([0.05, 0.0], [0.0, 0.0]), decoupling="coupled")
