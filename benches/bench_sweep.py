"""Sweep throughput (cases x elements per second): ``tf.sweep`` locally and on a Dask
LocalCluster, against a plain Python loop over ``solve_modal`` (Rust) and over the NumPy
reference backend (``backend="numpy"``), every runner computing the same metrics.

    python -m pytest benches/bench_sweep.py --benchmark-enable [--benchmark-columns=mean,rounds]

The throughput of each run is in the benchmark's ``extra_info`` (``--benchmark-json``). Sizes are
small so that the default (``--benchmark-disable``) run smoke-tests every group in seconds;
docs/sweeps.md has the numbers of a larger run.
"""

from __future__ import annotations

import numpy as np
import pytest
import tractor_fem as tf

# The paper's model under the paper's Rayleigh decoupling: runs and sweeps warn (DecouplingWarning,
# checked in tests/test_response.py and tests/test_sweep.py), which is not what these check.
pytestmark = pytest.mark.filterwarnings("ignore::tractor_fem.errors.DecouplingWarning")

pytest.importorskip("pandas")
pytest.importorskip("distributed")

X0 = ([0.05, 0.02], [0.0, 0.0])
T_SPAN = (0.0, 10.0)
SIZES = [10_000, 100_000]
N_CASES = 16
GRID = {"k1": list(np.linspace(5000.0, 12500.0, N_CASES // 2)), "b1": [10.0, 40.0]}
METRICS = ["peak_x", "peak_a"]


def _cases():
    return [{"k1": k, "b1": b} for k in GRID["k1"] for b in GRID["b1"]]


def loop(n: int, backend: str) -> list[tuple[float, ...]]:
    """The plain loop: per case, modal analysis, one solve_modal per mode, superposition, peaks."""
    rows = []
    for case in _cases():
        model = tf.SuspensionModel.two_dof(m1=425.0, m2=225.0, k1=case["k1"], k2=5350.0, b1=case["b1"], b2=1.0)
        modes = tf.modal_analysis(model)
        eta0, deta0 = modes.to_modal(np.asarray(X0[0])), modes.to_modal(np.asarray(X0[1]))
        sols = [
            tf.solve_modal(omega2=w2, damping=b, t_span=T_SPAN, n_elements=n, initial=(e, d), backend=backend)
            for w2, b, e, d in zip(modes.omega2, modes.modal_damping, eta0, deta0)
        ]
        x = modes.to_physical(np.column_stack([s.eta for s in sols]))
        a = modes.to_physical(np.column_stack([s.eta_ddot for s in sols]))
        rows.append(tuple(np.abs(x).max(axis=0)) + tuple(np.abs(a).max(axis=0)))
    return rows


@pytest.fixture(scope="module")
def dask_client():
    from distributed import Client, LocalCluster

    with (
        LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster,
        Client(cluster) as client,
    ):
        yield client


def _record(benchmark, n: int) -> None:
    stats = getattr(benchmark, "stats", None)
    if stats is not None and getattr(stats, "stats", None) is not None:
        benchmark.extra_info["cases_x_elements_per_s"] = N_CASES * n / stats.stats.mean


@pytest.mark.parametrize("n", SIZES)
def test_sweep_local(benchmark, n):
    benchmark.group = f"sweep of {N_CASES} cases x {n} elements"
    res = benchmark(
        tf.sweep, GRID, t_span=T_SPAN, n_elements=n, initial=X0, metrics=METRICS, execution=tf.SweepExecution(progress=False)
    )
    assert res.n_failed == 0 and len(res.table) == N_CASES
    _record(benchmark, n)


@pytest.mark.parametrize("n", SIZES)
def test_sweep_dask_local_cluster(benchmark, n, dask_client):
    benchmark.group = f"sweep of {N_CASES} cases x {n} elements"
    res = benchmark(
        tf.sweep,
        GRID,
        t_span=T_SPAN,
        n_elements=n,
        initial=X0,
        metrics=METRICS,
        execution=tf.SweepExecution(progress=False, executor=dask_client),
    )
    assert res.n_failed == 0 and len(res.table) == N_CASES
    _record(benchmark, n)


@pytest.mark.parametrize("n", SIZES)
@pytest.mark.parametrize("backend", ["rust", "numpy"])
def test_loop_over_solve_modal(benchmark, n, backend):
    benchmark.group = f"sweep of {N_CASES} cases x {n} elements"
    rows = benchmark(loop, n, backend)
    ref = tf.sweep(
        GRID, t_span=T_SPAN, n_elements=n, initial=X0, metrics=METRICS, execution=tf.SweepExecution(progress=False)
    ).table
    cols = ["peak_x_1", "peak_x_2", "peak_a_1", "peak_a_2"]
    np.testing.assert_allclose(np.array(rows), ref[cols].to_numpy(), rtol=1e-12 if backend == "rust" else 1e-3)
    _record(benchmark, n)
