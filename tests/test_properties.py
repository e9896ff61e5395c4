"""Property tests over the public entry points (Hypothesis, deterministic profile): whatever the
input, the result is accurate or the call fails with a clear Python exception -- never a Rust
panic (PanicException derives from BaseException, so ``except Exception`` would miss it)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import tractor_fem as tf
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

settings.register_profile(
    "deterministic", derandomize=True, max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile("deterministic")

ALLOWED = (ValueError, TypeError, MemoryError, tf.TractorFemError)

numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.floats(-1e4, 1e4),
    st.integers(-5, 5),
    st.just(0.0),
)


@given(
    omega2=numbers,
    damping=numbers,
    mass=numbers,
    t2=numbers,
    n=st.one_of(st.integers(-2, 3000), st.floats(0, 10), st.booleans()),
    a=numbers,
    b=numbers,
    kind=st.sampled_from(["boundary", "initial"]),
    order=st.integers(0, 4),
    method=st.sampled_from(["auto", "elimination", "shooting"]),
)
def test_solve_modal_never_panics(omega2, damping, mass, t2, n, a, b, kind, order, method):
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            sol = tf.solve_modal(
                omega2=omega2,
                damping=damping,
                mass=mass,
                t_span=(0.0, t2),
                n_elements=n,
                order=order,
                method=method,
                **{kind: (a, b)},
            )
    except ALLOWED:
        return
    assert np.all(np.isfinite(sol.eta))
    assert sol.eta.shape == (sol.n_elements + 1,)
    if kind == "boundary" and sol.condition_estimate < 1e6 and np.max(np.abs(sol.eta)) > 0:
        assert sol.scaled_residual < 30
        assert sol.eta[0] == float(a) and sol.eta[-1] == float(b)


@given(
    k=st.lists(st.floats(-100, 100), min_size=0, max_size=6),
    c=st.floats(-10, 50),
    n=st.integers(1, 2000),
    threads=st.one_of(st.none(), st.integers(0, 3)),
)
def test_batch_never_panics(k, c, n, threads):
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = tf.solve_modal_batch(
                omega2=np.array(k, dtype=float),
                damping=c,
                t_span=(0.0, 3.0),
                n_elements=n,
                boundary=(np.ones(len(k)), np.zeros(len(k))),
                threads=threads,
            )
    except ALLOWED:
        return
    for i, err in enumerate(res.errors):
        if err is None:
            assert np.all(np.isfinite(res.eta[i]))
        else:
            assert isinstance(err, ALLOWED)
            assert np.all(np.isnan(res.eta[i]))


@given(
    lower=st.lists(st.floats(-1e3, 1e3), min_size=1, max_size=40),
    data=st.data(),
    method=st.sampled_from(["auto", "thomas", "pivoted"]),
)
def test_tridiagonal_never_panics(lower, data, method):
    n = len(lower)
    diag = data.draw(st.lists(st.floats(-1e3, 1e3), min_size=n, max_size=n))
    upper = data.draw(st.lists(st.floats(-1e3, 1e3), min_size=n, max_size=n))
    rhs = data.draw(st.lists(st.floats(-1e3, 1e3), min_size=n, max_size=n))
    try:
        sol = tf.solve_tridiagonal(lower, diag, upper, rhs, method=method)
    except ALLOWED:
        return
    assert np.all(np.isfinite(sol.x))
    if sol.method == "pivoted" and math.isfinite(sol.scaled_residual):
        # GEPP on a tridiagonal matrix is backward stable (growth <= 2 per step bound is loose;
        # LAPACK's test threshold is 30).
        assert sol.scaled_residual < 30 or np.linalg.cond(_dense(lower, diag, upper)) > 1e12


def _dense(lower, diag, upper):
    n = len(diag)
    a = np.diag(np.asarray(diag, float))
    for i in range(1, n):
        a[i, i - 1] = lower[i]
        a[i - 1, i] = upper[i - 1]
    return a
