"""Parameter sweeps: against a plain loop over free_response, on a real Dask LocalCluster, with
failing cases, a lost worker, Ctrl-C, custom metrics, files and the command line."""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
import warnings
from concurrent.futures import ThreadPoolExecutor
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
import tractor_fem as tf
from tractor_fem import SolverOptions

# These tests run the modal decouplings on models with non-proportional damping (the paper's
# among them) to check other things; that such runs warn is checked in test_response.py.
pytestmark = pytest.mark.filterwarnings("ignore::tractor_fem.errors.DecouplingWarning")

pd = pytest.importorskip("pandas")  # the sweep extra (in the test extra too)
distributed = pytest.importorskip("distributed")

ROOT = Path(__file__).resolve().parent.parent
SMALL = ROOT / "examples" / "sweep_small.toml"

X0 = ([0.05, 0.02], [0.0, 0.0])
GRID = {"k1": [5000.0, 7500.0, 10000.0], "b1": [10.0, 40.0]}
KW = dict(t_span=(0.0, 6.0), n_elements=6000, initial=X0, execution=tf.SweepExecution(progress=False))


def run(**execution):
    """The execution options with no progress bar."""
    return tf.SweepExecution(progress=False, **execution)


def loop_reference(cases, t_span=KW["t_span"], n=KW["n_elements"], model=None, boundary=None, initial=X0):
    """The metrics by hand: one free_response per case."""
    rows = []
    for params in cases:
        p = {"m1": 425.0, "m2": 225.0, "k1": 7500.0, "k2": 5350.0, "b1": 20.0, "b2": 1.0}
        p.update({k: v for k, v in params.items() if k in p})
        mdl = model or tf.SuspensionModel.two_dof(**p)
        r = tf.free_response(mdl, t_span, n, boundary=boundary, initial=initial)
        row = {}
        for j in range(2):
            row[f"frequency_hz_{j + 1}"] = r.modal.frequency_hz[j]
            row[f"damping_ratio_{j + 1}"] = r.modal_damping[j] / (2 * r.modal.omega[j])
            row[f"peak_x_{j + 1}"] = np.abs(r.x[:, j]).max()
            row[f"peak_a_{j + 1}"] = np.abs(r.a[:, j]).max()
            row[f"rms_a_{j + 1}"] = math.sqrt(np.trapezoid(r.a[:, j] ** 2, r.t) / (r.t[-1] - r.t[0]))
            ax = np.abs(r.x[:, j])
            last = np.flatnonzero(ax > 0.02 * ax.max())[-1]
            row[f"settling_time_{j + 1}"] = r.t[last + 1] - r.t[0] if last < r.t.size - 1 else math.nan
        b, w2 = r.modal_damping, r.modal.omega2
        rates = [bi / 2 if bi * bi < 4 * wi else (bi - math.sqrt(bi * bi - 4 * wi)) / 2 for bi, wi in zip(b, w2)]
        row["decay_rate"] = min(rates)
        rows.append(row)
    return pd.DataFrame(rows)


def test_local_sweep_matches_a_loop_over_free_response():
    res = tf.sweep(GRID, **KW)
    cases = [{"k1": k, "b1": b} for k in GRID["k1"] for b in GRID["b1"]]  # product order
    tab = res.table
    assert list(tab.index) == list(range(6)) and tab.index.name == "case"
    assert tab[["k1", "b1"]].to_dict("records") == cases
    assert (tab["error"] == "").all() and (tab["warning"] == "").all()
    ref = loop_reference(cases)
    for col in ref.columns:
        # Same batch solve and superposition as free_response: the same numbers; the trapezoid
        # of rms_a is summed in another order.
        rtol = 1e-13 if col.startswith("rms_a") else 0.0
        np.testing.assert_allclose(tab[col].to_numpy(), ref[col].to_numpy(), rtol=rtol, atol=0, err_msg=col)
    assert res.status == "complete" and res.n_cases == 6 and res.n_failed == 0 and res.wall_time > 0
    # the physics moves the right way: a stiffer body spring raises both frequencies
    assert np.all(np.diff(tab[tab.b1 == 10.0]["frequency_hz_1"]) > 0)


def test_a_sweep_warns_once_where_the_base_models_decoupling_error_is_large():
    horizon = KW["t_span"][1] - KW["t_span"][0]
    paper = tf.SuspensionModel.paper()
    rayleigh = tf.modal_analysis(paper).decoupling_error(horizon)
    diagonal = tf.modal_analysis(paper, decoupling="diagonal").decoupling_error(horizon)
    assert rayleigh > 1.0 and diagonal < 0.01  # the paper's model: far off, and under the level
    with pytest.warns(tf.DecouplingWarning) as rec:
        tf.sweep(GRID, **KW)
    texts = [str(w.message) for w in rec if issubclass(w.category, tf.DecouplingWarning)]
    assert texts == [
        "decoupling='rayleigh' (the paper's Rayleigh quotient: it drops the damping coupling, and gives each mode's own "
        f"damping right only for 1 kg masses) departs from the exact equations for the base model: over the {horizon:.6g} s "
        f"horizon the decoupled equations can move its motion by {100 * rayleigh:.3g} % of its size "
        f"(ModalAnalysis.decoupling_error); decoupling='diagonal' moves it by {100 * diagonal:.3g} %"
    ]
    assert rec[0].filename == __file__
    # the diagonal of B_n: under the level for the base model, so nothing for the sweep; each case
    # is checked instead, and one (k1 = 5000, b1 = 40) is above it
    with warnings.catch_warnings():
        warnings.simplefilter("error", tf.DecouplingWarning)
        with pytest.warns(tf.SweepWarning, match=r"^1 of 6 cases raised warnings \(case 1: decoupling='diagonal' drops"):
            res = tf.sweep(GRID, **KW, options=tf.SweepOptions(decoupling="diagonal"))
    case = tf.SuspensionModel.two_dof(m1=425.0, m2=225.0, k1=5000.0, k2=5350.0, b1=40.0, b2=1.0)
    gap = tf.modal_analysis(case, decoupling="diagonal").decoupling_error(horizon)
    assert gap > 0.01 and f"move its motion by {100 * gap:.3g} % of its size" in res.table.warning.iloc[1]
    assert (res.table.warning != "").sum() == 1
    # on request, not checked (the numbers are the same)
    quiet = tf.sweep(GRID, **KW, options=tf.SweepOptions(decoupling="diagonal", check_decoupling=False))
    assert (quiet.table.warning == "").all()
    pd.testing.assert_frame_equal(quiet.table.drop(columns="warning"), res.table.drop(columns="warning"), check_exact=True)
    with pytest.raises(TypeError, match="^check_decoupling: "):
        tf.SweepOptions(check_decoupling=1)


def test_each_case_is_checked_where_the_base_model_decouples_well():
    # A base with proportional damping (B = 0.002 K: the diagonal of B_n is exact) warns nothing;
    # before, the cases that make the damping non-proportional were not checked either. Each is
    # now, in its warning column, by the decoupling error of its own modes.
    k = np.array([[12850.0, -7500.0], [-7500.0, 7500.0]])
    base = tf.SuspensionModel([[425.0, 0.0], [0.0, 225.0]], 0.002 * k, k)
    horizon = KW["t_span"][1] - KW["t_span"][0]
    grid = {"damping[0,0]": [0.002 * 12850.0, 400.0]}
    with pytest.warns(tf.SweepWarning, match=r"1 of 2 cases"):
        res = tf.sweep(grid, model=base, **KW, options=tf.SweepOptions(decoupling="diagonal"))
    tab = res.table
    assert tab.warning.iloc[0] == ""
    damping = base.damping.copy()
    damping[0, 0] = 400.0
    gap = tf.modal_analysis(tf.SuspensionModel(base.mass, damping, k), decoupling="diagonal").decoupling_error(horizon)
    assert gap > 0.01
    assert tab.warning.iloc[1] == (
        "decoupling='diagonal' drops damping coupling that is not small for this case: over its "
        f"{horizon:.6g} s horizon the decoupled equations can move its motion by {100 * gap:.3g} % of its size "
        "(ModalAnalysis.decoupling_error)"
    )


def test_the_decoupling_bound_of_a_case_bounds_its_error():
    # T ||B_n - B_dec||_2 >= the decoupling error where both transitions contract (every omega >= 1/T,
    # B_n and the decoupled damping positive semidefinite): random 3-DOF models, both decouplings
    from tractor_fem.sweep.cases import Case, case_decoupling_error

    rng = np.random.default_rng(5)
    for _ in range(20):
        a = rng.normal(size=(3, 3))
        c = a @ a.T * rng.uniform(1.0, 50.0)
        b = rng.normal(size=(3, 3))
        model = tf.SuspensionModel(np.diag(rng.uniform(50, 500, 3)), c, 1e3 * (b @ b.T + np.eye(3)))
        for dec in ("diagonal", "rayleigh"):
            modal = tf.modal_analysis(model, decoupling=dec)
            case = Case(model, modal, (0.0, 3.0), 10, "initial", np.zeros(3), np.zeros(3), modal.modal_damping, dec, True)
            if not np.all(modal.modal_damping >= 0.0):
                continue
            gap = modal.decoupling_error(3.0)
            bound = 3.0 * np.linalg.norm(modal.generalized_damping - np.diag(modal.modal_damping), 2)
            assert gap <= bound * (1 + 1e-9)
            assert case_decoupling_error(case, 0.01) == (gap if gap > 0.01 else None)


def test_chunking_and_threads_do_not_change_the_numbers():
    a = tf.sweep(GRID, **KW)
    b = tf.sweep(GRID, **{**KW, "execution": run(chunk_size=1)}, options=tf.SweepOptions(solver=SolverOptions(threads=1)))
    pd.testing.assert_frame_equal(a.table, b.table, check_exact=True)


def test_histories_kept_on_request_and_equal_free_response():
    res = tf.sweep({"k1": [6000.0]}, **{**KW, "execution": run(keep_histories=True)})
    ref = tf.free_response(tf.SuspensionModel.two_dof(m1=425, m2=225, k1=6000, k2=5350, b1=20, b2=1), (0, 6), 6000, initial=X0)
    (h,) = res.histories
    np.testing.assert_array_equal(h.x, ref.x)
    np.testing.assert_array_equal(h.a, ref.a)
    assert tf.sweep({"k1": [6000.0]}, **KW).histories is None


def test_matrix_entries_boundary_values_and_explicit_cases():
    base = tf.SuspensionModel(
        mass=np.diag([425.0, 225.0]), damping=[[21.0, -20.0], [-20.0, 20.0]], stiffness=[[12850.0, -7500.0], [-7500.0, 7500.0]]
    )
    cases = [{"stiffness[0,1]": -7000.0, "xa[1]": 0.0}, {"stiffness[0,1]": -8000.0, "t_end": 4.0}]
    res = tf.sweep(cases, model=base, t_span=(0, 5), n_elements=4000, boundary=([0.05, 0.02], [0.0, 0.0]), execution=run())
    assert res.parameters == ("stiffness[0,1]", "xa[1]", "t_end")
    k = np.array(base.stiffness)
    k[0, 1] = k[1, 0] = -7000.0
    r0 = tf.free_response(
        tf.SuspensionModel(mass=base.mass, damping=base.damping, stiffness=k), (0, 5), 4000, boundary=([0.05, 0.0], [0, 0])
    )
    assert res.table.loc[0, "peak_a_2"] == np.abs(r0.a[:, 1]).max()
    k[0, 1] = k[1, 0] = -8000.0
    r1 = tf.free_response(
        tf.SuspensionModel(mass=base.mass, damping=base.damping, stiffness=k), (0, 4), 4000, boundary=([0.05, 0.02], [0, 0])
    )
    assert res.table.loc[1, "peak_x_2"] == np.abs(r1.x[:, 1]).max()
    assert res.table.loc[1, "xa[1]"] == 0.02  # not set by the case: the base value it ran with
    with pytest.raises(ValueError, match="two_dof layout"):
        tf.sweep(
            {"k1": [1.0]},
            model=tf.SuspensionModel(mass=[[2.0]], damping=[[0.1]], stiffness=[[3.0]]),
            t_span=(0, 1),
            n_elements=10,
            initial=([0.1], [0.0]),
            execution=run(),
        )
    with pytest.raises(ValueError, match="unknown parameter"):
        tf.sweep({"k9": [1.0]}, **KW)
    with pytest.raises(ValueError, match="boundary problem"):
        tf.sweep({"xa[0]": [1.0]}, **KW)


def test_failing_cases_are_recorded_and_the_others_finish():
    grid = [{"m1": 425.0}, {"m1": -1.0}, {"n_elements": 0}, {"b2": -3.0}, {"m1": 500.0}]
    res = tf.sweep(grid, **{**KW, "execution": run(chunk_size=5)})
    err = res.table["error"]
    assert err[0] == "" and err[4] == ""
    assert err[1] == "ValueError: m1: must be > 0, got -1.0"
    assert err[2].startswith("ValueError: n_elements: must be >= 1")
    assert err[3].startswith("ValueError: b2: must be >= 0")
    assert res.n_failed == 3
    assert res.table.loc[[1, 2, 3], "peak_x_1"].isna().all()
    ref = loop_reference([{"m1": 425.0}, {"m1": 500.0}])
    np.testing.assert_array_equal(res.table.loc[[0, 4], "peak_a_1"].to_numpy(), ref["peak_a_1"].to_numpy())


def test_custom_callable_metrics_float_dict_and_failure():
    def energy_ratio(r):
        return float(np.abs(r.x[-1]).sum() / np.abs(r.x[0]).sum())

    def picky(r):
        if r.modal.model.stiffness[1, 1] > 9000:
            raise RuntimeError("too stiff")
        return {"x1_end": r.x[-1, 0], "solver_1": r.solvers[0]}

    res = tf.sweep({"k1": [5000.0, 10000.0]}, metrics=["peak_x", energy_ratio, picky], **KW)
    tab = res.table
    assert list(tab.columns) == ["k1", "peak_x_1", "peak_x_2", "energy_ratio", "x1_end", "solver_1", "error", "warning"]
    r = tf.free_response(tf.SuspensionModel.two_dof(m1=425, m2=225, k1=5000, k2=5350, b1=20, b2=1), (0, 6), 6000, initial=X0)
    assert tab.loc[0, "energy_ratio"] == energy_ratio(r)
    assert tab.loc[0, "x1_end"] == r.x[-1, 0] and tab.loc[0, "solver_1"] == "marching"
    assert tab.loc[1, "error"] == "RuntimeError: metric picky: too stiff"
    named = tf.sweep({"k1": [5000.0]}, metrics={"ratio": energy_ratio}, **KW)
    assert named.metrics == ("ratio",)
    with pytest.raises(ValueError, match="unknown metric"):
        tf.sweep(GRID, metrics=["peak_q"], **KW)


def test_ctrl_c_keeps_the_finished_rows():
    def stop_at_third(r):
        if r.modal.model.stiffness[1, 1] == 10000.0:
            raise KeyboardInterrupt
        return 0.0

    with pytest.raises(KeyboardInterrupt) as info:
        tf.sweep(
            {"k1": [5000.0, 7500.0, 10000.0, 12500.0]},
            metrics=["peak_x", stop_at_third],
            **{**KW, "execution": run(chunk_size=1)},
        )
    assert isinstance(info.value, tf.SweepInterrupted)
    part = info.value.result
    assert part.status == "interrupted" and part.n_cases == 4
    # cases 0 and 1 finished (before, or while the pool wound down); case 2 never does
    assert {0, 1} <= set(part.table.index) <= {0, 1, 3}
    assert part.table.loc[[0, 1], "k1"].tolist() == [5000.0, 7500.0]
    assert (part.table["error"] == "").all() and not part.table["peak_x_1"].isna().any()


def test_warnings_go_to_the_warning_column_and_one_summary():
    modes = tf.modal_analysis(tf.SuspensionModel.paper())
    # undamped two-point problem just past half the period: nearly singular (exactly at it the
    # continuous problem is singular and the case fails)
    near = math.pi / modes.omega[0] * (1 + 1e-5)
    with pytest.warns(tf.SweepWarning, match="1 of 2 cases raised warnings"):
        res = tf.sweep(
            {"t_end": [1.0, near]},
            t_span=(0, 5),
            n_elements=2000,
            boundary=X0,
            options=tf.SweepOptions(damped=False),
            execution=run(),
        )
    assert res.table.loc[0, "warning"] == ""
    assert res.table.loc[1, "warning"].startswith("mode 1: two-point problem nearly singular")


def test_csv_and_parquet_round_trip_and_plots(tmp_path):
    res = tf.sweep([{"k1": 5000.0}, {"k1": 7500.0}, {"m1": -1.0}], **KW)
    csv = res.to_csv(tmp_path / "out" / "t.csv")
    assert csv.read_text().splitlines()[3].endswith(',NaN,NaN,"ValueError: m1: must be > 0, got -1.0",')
    back = pd.read_csv(csv, index_col="case", keep_default_na=False, na_values=["NaN"])
    pd.testing.assert_frame_equal(back, res.table, check_exact=True)
    pq = res.to_parquet(tmp_path / "out" / "t.parquet")
    pd.testing.assert_frame_equal(pd.read_parquet(pq), res.table, check_exact=True)
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["t.csv", "t.parquet"]  # no temporary files left
    two = tf.sweep(GRID, metrics=["rms_a"], **KW)
    for p in (
        two.plot_line("rms_a_1", "k1", tmp_path / "line.png"),
        two.plot_heatmap("rms_a_1", "k1", "b1", tmp_path / "heat.png"),
    ):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 5000
    with pytest.raises(ValueError, match="not a grid key"):
        two.plot_line("rms_a_1", "m1", tmp_path / "x.png")


def test_concurrent_futures_executor_same_table():
    with ThreadPoolExecutor(max_workers=2) as ex:
        res = tf.sweep(GRID, **{**KW, "execution": run(executor=ex)})
    assert res.runner == "executor:ThreadPoolExecutor"
    pd.testing.assert_frame_equal(res.table, tf.sweep(GRID, **KW).table, check_exact=True)


def test_dask_local_cluster_identical_to_local(tmp_path):
    from distributed import Client, LocalCluster

    grid = {"k1": [5000.0, 7500.0, 10000.0, 12500.0], "b1": [10.0, 40.0], "m1": [425.0, -1.0]}
    local = tf.sweep(grid, **KW)
    grid2 = {**grid, "b2": [1.0, 2.0]}  # 32 one-case chunks: more than the 16 tasks a stream keeps in flight
    local2 = tf.sweep(grid2, **KW)
    with (
        LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster,
        Client(cluster) as client,
    ):
        remote = tf.sweep(grid, **{**KW, "execution": run(executor=client, chunk_size=3)})
        assert set(client.run(os.getpid).values()).isdisjoint({os.getpid()})  # really other processes
        streamed = tf.stream_sweep(
            grid2, tmp_path / "d.parquet", **{**KW, "execution": run(executor=client, chunk_size=1, rows_per_group=3)}
        )
    assert remote.runner == "dask:Client"
    pd.testing.assert_frame_equal(remote.table, local.table, check_exact=True)  # same order, same bits
    assert remote.n_failed == 8
    assert streamed.runner == "dask:Client" and streamed.row_groups == math.ceil(32 / 3)
    pd.testing.assert_frame_equal(streamed.read_table(), local2.table, check_exact=True)


def _kill_worker_at_k1_10000(r):
    if r.modal.model.stiffness[1, 1] == 10000.0:
        os._exit(3)  # the worker process dies mid-task
    return 1.0


def test_dask_lost_worker_loses_only_its_case():
    import dask
    from distributed import Client, LocalCluster

    grid = {"k1": [5000.0, 7500.0, 10000.0, 12500.0, 15000.0, 17500.0]}
    with (
        dask.config.set({"distributed.scheduler.allowed-failures": 0}),
        LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster,
        Client(cluster) as client,
    ):
        res = tf.sweep(
            grid, metrics=["peak_x", _kill_worker_at_k1_10000], **{**KW, "execution": run(executor=client, chunk_size=2)}
        )
    tab = res.table
    assert list(tab.index) == list(range(6))
    failed = tab.index[tab["error"] != ""].tolist()
    assert failed == [2], tab["error"].tolist()
    assert "KilledWorker" in tab.loc[2, "error"] and "retry" in tab.loc[2, "error"]
    # case 3 shared the lost chunk: retried on its own, and equal to the local run
    local = tf.sweep(grid, metrics=["peak_x"], **KW)
    np.testing.assert_array_equal(tab.loc[[0, 1, 3, 4, 5], "peak_x_2"], local.table.loc[[0, 1, 3, 4, 5], "peak_x_2"])


def run_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "tractor_fem.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=300)


def test_cli_sweep_small_example(tmp_path):
    res = run_cli("sweep", str(SMALL), "--out", str(tmp_path), "--no-progress")
    assert res.returncode == 0, res.stderr
    assert "12 of 12 cases" in res.stdout and "0 failed" in res.stdout
    tab = pd.read_parquet(tmp_path / "sweep_small.parquet")
    assert len(tab) == 12 and list(tab.columns[:2]) == ["k1", "b1"] and (tab["error"] == "").all()
    assert tab[["k1", "b1"]].iloc[1].tolist() == [5000.0, 20.0]
    csv = pd.read_csv(tmp_path / "sweep_small.csv", index_col="case")
    np.testing.assert_array_equal(csv["rms_a_1"].to_numpy(), tab["rms_a_1"].to_numpy())
    direct = tf.sweep({"k1": [5000.0], "b1": [20.0]}, t_span=(0, 10), n_elements=20000, initial=X0, execution=run())
    assert tab.loc[1, "settling_time_1"] == direct.table.loc[0, "settling_time_1"]
    for m in ("rms_a_1", "settling_time_1"):
        assert (tmp_path / f"sweep_small_{m}.png").stat().st_size > 5000


def test_cli_sweep_on_a_dask_scheduler(tmp_path):
    from distributed import LocalCluster

    local = run_cli("sweep", str(SMALL), "--out", str(tmp_path / "local"), "--no-progress")
    assert local.returncode == 0, local.stderr
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        res = run_cli(
            "sweep", str(SMALL), "--out", str(tmp_path / "dask"), "--no-progress", "--scheduler", cluster.scheduler_address
        )
    assert res.returncode == 0, res.stderr
    assert "dask:Client" in res.stdout
    pd.testing.assert_frame_equal(
        pd.read_parquet(tmp_path / "dask" / "sweep_small.parquet"),
        pd.read_parquet(tmp_path / "local" / "sweep_small.parquet"),
        check_exact=True,
    )
    bad = run_cli("sweep", str(SMALL), "--out", str(tmp_path / "x"), "--scheduler", "nonsense://scheduler")
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "--scheduler: cannot connect" in bad.stderr, bad.stderr


BAD_SWEEPS = {
    "no_sweep.toml": ("", "sweep: missing table"),
    "unknown_param.toml": ("[sweep]\nk9 = [1.0, 2.0]\n", "sweep.k9: unknown parameter"),
    "not_array.toml": ("[sweep]\nk1 = 5000.0\n", "sweep.k1: expected a non-empty array"),
    "bad_metric.toml": ('[sweep]\nk1 = [5000.0]\nmetrics = ["peak_q"]\n', "sweep.metrics[0]: expected one of"),
    "twice_metric.toml": (
        '[sweep]\nk1 = [5000.0]\nmetrics = ["peak_x", "peak_x"]\n',
        "sweep.metrics[1]: 'peak_x' is listed twice",
    ),
    "both.toml": ("[sweep]\nk1 = [5000.0]\ncases = [{ b1 = 1.0 }]\n", "sweep.k1: give either cases"),
    "wrong_problem.toml": ("[sweep]\nxa = [[0.0, 0.0]]\n", "sweep.xa: applies to the boundary problem"),
    # values refused before solving: the type, a choice, a count, a length, a horizon
    "k1_text.toml": ('[sweep]\nk1 = ["a"]\n', "sweep.k1[0]: expected a real number, got str"),
    "k1_bool.toml": ("[sweep]\nk1 = [5000.0, true]\n", "sweep.k1[1]: expected a real number, got bool"),
    "entry_text.toml": ('[sweep]\n"stiffness[0,1]" = ["stiff"]\n', "sweep.stiffness[0,1][0]: expected a real number"),
    "n_float.toml": ("[sweep]\nn_elements = [100.0]\n", "sweep.n_elements[0]: expected an integer, got float 100.0"),
    "n_zero.toml": ("[sweep]\nn_elements = [0]\n", "sweep.n_elements[0]: must be >= 1"),
    "damped_int.toml": ("[sweep]\ndamped = [1, 0]\n", "sweep.damped[0]: expected true or false, got 1"),
    "decoupling_foo.toml": ('[sweep]\ndecoupling = ["foo"]\n', "sweep.decoupling[0]: expected one of 'rayleigh', 'diagonal'"),
    "case_coupled.toml": (
        '[sweep]\ncases = [{ k1 = 5000.0 }, { decoupling = "coupled" }]\n',
        "sweep.cases[1].decoupling: expected one of 'rayleigh', 'diagonal', got 'coupled'",
    ),
    "x0_short.toml": ("[sweep]\nx0 = [[0.1]]\n", "sweep.x0[0]: expected 2 values, got 1"),
    "t_end_early.toml": ("[sweep]\nt_end = [2.0, 0.0]\n", "sweep.t_end[1]: must be after t1 = 0 s"),
    "t_span_backwards.toml": ("[sweep]\nt_span = [[1.0, 0.0]]\n", "sweep.t_span[0]: must satisfy t1 < t2"),
    # a plot's axes take numbers: the sweep ran, then its plot failed and the table was discarded
    "plot_x0.toml": (
        '[sweep]\nx0 = [[0.05, 0.02], [0.1, 0.0]]\n[output]\nplots = ["peak_x_1"]\n',
        "output.plots: a plot needs numbers on its axes, but the sweep gives x0 the value (0.05, 0.02)",
    ),
    "plot_decoupling.toml": (
        '[sweep]\nk1 = [5000.0]\ndecoupling = ["rayleigh", "diagonal"]\n[output]\nplots = ["peak_x_1"]\n',
        "output.plots: a plot needs numbers on its axes, but the sweep gives decoupling the value 'rayleigh'",
    ),
    "plot_damped_case.toml": (
        '[sweep]\ncases = [{ k1 = 5000.0 }, { k1 = 6000.0, damped = false }]\n[output]\nplots = ["peak_x_1"]\n',
        "output.plots: a plot needs numbers on its axes, but the sweep gives damped the value False",
    ),
    # 'none' gave every acceleration metric, as "central"; a count no array can index failed its
    # case after the table was made (exit 1)
    "derivatives_none.toml": (
        'derivatives = "none"\n[sweep]\nk1 = [5000.0]\n',
        "scenario.derivatives: 'none' is not used by sweeps",
    ),
    "n_too_many.toml": (
        "[sweep]\nn_elements = [9223372036854775807]\n",
        "sweep.n_elements[0]: 9223372036854775807 elements are more than any array can index",
    ),
    # the modal batches cannot solve the coupled system: refused with the key, not by SweepOptions
    "scenario_coupled.toml": (
        'decoupling = "coupled"\n[sweep]\nk1 = [5000.0]\n',
        "scenario.decoupling: expected one of 'rayleigh', 'diagonal' in a sweep",
    ),
}
BASE = '[model]\npreset = "paper"\n[scenario]\nt_span = [0, 1]\nn_elements = 10\ninitial = { displacement = [0, 0], velocity = [0, 0] }\n'


@pytest.mark.parametrize("name", sorted(BAD_SWEEPS))
def test_cli_bad_sweep_config_exit_2_one_line(tmp_path, name):
    text, key = BAD_SWEEPS[name]
    cfg = tmp_path / name
    cfg.write_text(BASE + text)
    res = run_cli("sweep", str(cfg), "--out", str(tmp_path / "out"), "--no-progress")
    assert res.returncode == 2, (res.stdout, res.stderr)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith(f"error: {cfg}: ") and key in lines[0], lines[0]
    assert not (tmp_path / "out").exists()


def test_cli_names_a_chunk_size_whose_chunks_cannot_fit(tmp_path):
    """20000 cases of 1e6 elements in one chunk (122 MiB a case, 2.3 TiB): the cases failed one
    by one with a MemoryError once the work had started (2000 in one chunk: after 18 s), exit 1;
    now refused by its key before any case."""
    cfg = tmp_path / "chunks.toml"
    k1 = ", ".join(str(5000.0 + 0.1 * i) for i in range(20000))
    scenario = BASE.replace("n_elements = 10", 'n_elements = 1000000\ndecoupling = "diagonal"')  # diagonal: no warning
    cfg.write_text(scenario + f"[sweep]\nk1 = [{k1}]\nchunk_size = 20000\n")
    res = run_cli("sweep", str(cfg), "--out", str(tmp_path / "out"), "--no-progress")
    assert res.returncode == 2, (res.stdout, res.stderr)
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: {cfg}: sweep.chunk_size: 1 chunk of 20000 cases solved at once"), (
        res.stderr
    )
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("stream", [False, True])
def test_cli_sweep_with_failed_cases_writes_the_table_and_exits_1(tmp_path, capsys, stream):
    from tractor_fem.cli import main

    cfg = tmp_path / "neg.toml"
    cfg.write_text(
        BASE.replace("n_elements = 10", "n_elements = 400").replace("[0, 0], velocity", "[0.05, 0.02], velocity")
        + '[sweep]\nm1 = [-1.0, 425.0, -2.0]\nmetrics = ["peak_x"]\n[output]\nstem = "s"\n'
    )
    out = tmp_path / "out"
    code = main(["sweep", str(cfg), "--out", str(out), "--no-progress", *(["--stream"] if stream else [])])
    err = capsys.readouterr().err
    assert code == 1, err
    assert err == (
        "error: 2 of 3 cases failed (first: case 0: ValueError: m1: must be > 0, got -1.0); "
        f"see the 'error' column of {out / 's.csv'}\n"
    )
    tab = pd.read_parquet(out / "s.parquet")
    assert (tab["error"] != "").tolist() == [True, False, True] and np.isfinite(tab.loc[1, "peak_x_1"])
    assert sorted(p.name for p in out.iterdir()) == ["s.csv", "s.parquet"]


@pytest.mark.parametrize("stream", [False, True])
def test_cli_sweep_whose_every_case_fails_writes_the_table_without_its_plots(tmp_path, capsys, stream):
    # before: the plot found no metric column, and the error (exit 2) discarded the table too
    from tractor_fem.cli import main

    cfg = tmp_path / "neg.toml"
    cfg.write_text(BASE + '[sweep]\nm1 = [-1.0, -2.0]\nmetrics = ["peak_x"]\n[output]\nstem = "s"\nplots = ["peak_x_1"]\n')
    out = tmp_path / "out"
    code = main(["sweep", str(cfg), "--out", str(out), "--no-progress", *(["--stream"] if stream else [])])
    err = capsys.readouterr().err
    assert code == 1, err
    assert err.splitlines()[0] == "note: no plots: every case failed"
    assert err.splitlines()[1].startswith("error: 2 of 2 cases failed (first: case 0: ValueError: m1: must be > 0, got -1.0)")
    assert sorted(p.name for p in out.iterdir()) == ["s.csv", "s.parquet"]
    assert (pd.read_parquet(out / "s.parquet")["error"] != "").all()


# ----------------------------------------------------------------------------- columns that would lie


def _one(r):
    return 1.0


@pytest.mark.parametrize("name", ["k1", "error", "warning", "case"])
def test_metric_named_like_a_parameter_or_a_reserved_column_is_refused(name):
    with pytest.raises(ValueError, match=f"metrics: .*'{name}'"):
        tf.sweep({"k1": [5000.0]}, metrics={name: _one}, **KW)


def test_metric_dict_taking_a_taken_column_fails_the_case():
    def sneaky(r):
        return {"k1": 0.0, "fine": 1.0}

    def clash(r):
        return {"peak_x_1": 0.0}

    res = tf.sweep({"k1": [5000.0]}, metrics=[sneaky], **KW)
    assert res.table.loc[0, "error"] == "ValueError: metric sneaky: column 'k1' is a grid parameter; rename it"
    assert res.table.loc[0, "k1"] == 5000.0  # the parameter column is the parameter
    res = tf.sweep({"k1": [5000.0]}, metrics=["peak_x", clash], **KW)
    assert res.table.loc[0, "error"] == "ValueError: metric clash: column 'peak_x_1' is another metric's column; rename it"


@pytest.mark.parametrize(
    ("a", "b", "va", "vb"),
    [
        ("stiffness[0,1]", "stiffness[1,0]", -7000.0, -8000.0),
        ("mass[0,0]", "mass[ 0 , 0 ]", 400.0, 450.0),
        ("x0", "x0[0]", (0.05, 0.02), 0.01),
        ("t_span", "t_end", (0.0, 5.0), 4.0),
        ("k1", "stiffness[0,1]", 7000.0, -8000.0),
        ("m2", "mass[1,1]", 200.0, 250.0),
    ],
)
def test_two_names_for_one_quantity_are_refused_naming_both(a, b, va, vb):
    for grid in ({a: [va], b: [vb]}, [{a: va, b: vb}], [{a: va}, {b: vb}]):
        with pytest.raises(ValueError, match=rf"'{re.escape(a)}' and '{re.escape(b)}' set the same quantity"):
            tf.sweep(grid, **KW)


def test_distinct_entries_are_not_aliases():
    res = tf.sweep([{"stiffness[0,1]": -7000.0, "stiffness[1,1]": 7000.0, "x0[0]": 0.04, "v0[0]": 0.1}], **KW)
    assert res.n_failed == 0


# ----------------------------------------------------------------------------- errors keep their type


def test_error_column_shows_the_original_exception():
    originals = {
        "calledprocess": subprocess.CalledProcessError(2, ["make", "all"]),
        "unicode": UnicodeDecodeError("utf-8", b"\xff", 0, 1, "invalid start byte"),
        "keyerror": KeyError("rms"),
    }

    def raiser(kind):
        def metric(r):
            raise originals[kind]

        metric.__name__ = kind
        return metric

    for kind, exc in originals.items():
        res = tf.sweep({"k1": [5000.0]}, metrics=[raiser(kind)], **KW)
        assert res.table.loc[0, "error"] == f"{type(exc).__name__}: metric {kind}: {exc}"


def test_metric_error_chains_the_original():
    from tractor_fem.sweep.metrics import MetricError, evaluate

    boom = subprocess.CalledProcessError(1, "x")

    def f(r):
        raise boom

    r = tf.free_response(tf.SuspensionModel.paper(), (0, 1), 1000, initial=X0)
    with pytest.raises(MetricError) as info:
        evaluate((("f", f),), 0.02, r, ())
    assert info.value.__cause__ is boom and info.value.metric == "f"


# ----------------------------------------------------------------------------- sweeps that cannot fit


def test_a_grid_too_large_for_memory_is_refused_before_any_case():
    calls = []

    def count(r):
        calls.append(1)
        return 0.0

    grid = {"k1": list(np.linspace(5000.0, 9000.0, 10_000)), "b1": list(np.linspace(1.0, 50.0, 10_000))}  # 1e8 cases
    with pytest.raises(MemoryError, match=r"sweep of 100000000 cases \(.* kB a case for the table\) needs .* GiB"):
        tf.sweep(grid, metrics=["peak_x", count], **KW)
    assert not calls


def test_memory_estimate_scales_with_rows_and_histories():
    from tractor_fem.sweep.core import ROW_BYTES, ROW_BYTES_PER_COLUMN, estimate_bytes

    assert estimate_bytes(10, 5) == 10 * (ROW_BYTES + 5 * ROW_BYTES_PER_COLUMN)
    assert estimate_bytes(10, 5, 1000) - estimate_bytes(10, 5) == 10 * 8000


@pytest.mark.filterwarnings("ignore::tractor_fem.SweepWarning")  # a coarse mesh on purpose: rows dominate
def test_row_memory_estimate_is_an_upper_bound():
    # tracemalloc peak of a 400-case sweep on a tiny mesh (the rows dominate) stays under the
    # estimate the up-front check uses.
    import tracemalloc

    from tractor_fem.sweep.core import estimate_bytes

    grid = {"k1": list(np.linspace(5000.0, 9000.0, 20)), "b1": list(np.linspace(1.0, 50.0, 20))}
    kw = {**KW, "t_span": (0.0, 0.1), "n_elements": 8, "execution": run(chunk_size=50)}
    tf.sweep({"k1": [5000.0]}, **kw)  # warm-up (imports, caches)
    tracemalloc.start()
    res = tf.sweep(grid, **kw)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < estimate_bytes(400, res.table.shape[1] + 1)


# ----------------------------------------------------------------------------- warnings per thread


def test_two_sweeps_in_two_threads_keep_their_own_warnings():
    import threading
    import warnings

    modes = tf.modal_analysis(tf.SuspensionModel.paper())
    near = math.pi / modes.omega[0] * (1 + 1e-5)  # nearly singular two-point problem (exactly at it: singular)
    barrier = threading.Barrier(2, timeout=60)

    def meet(r):
        barrier.wait()  # both sweeps are inside their capture at the same time
        return 0.0

    out = {}

    def singular():
        out["a"] = tf.sweep(
            {"t_end": [near, 1.0]},
            t_span=(0, 5),
            n_elements=2000,
            boundary=X0,
            metrics=["peak_x", meet],
            options=tf.SweepOptions(damped=False),
            execution=run(chunk_size=1),
        )

    def coarse():
        out["b"] = tf.sweep({"n_elements": [5, 6000]}, metrics=["peak_x", meet], **{**KW, "execution": run(chunk_size=1)})

    shown_before = warnings.showwarning
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        filters_before, inner_before = list(warnings.filters), warnings.showwarning
        threads = [threading.Thread(target=singular), threading.Thread(target=coarse)]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        # the state both sweeps found is the state they leave (no router left installed)
        assert warnings.filters == filters_before
        assert warnings.showwarning is inner_before
    assert warnings.showwarning is shown_before
    a, b = out["a"].table["warning"], out["b"].table["warning"]
    assert a[0].startswith("mode 1: two-point problem nearly singular") and a[1] == ""
    assert "mesh too coarse" in b[0] and "singular" not in b[0] and b[1] == ""
    assert "rate * h" not in a[0]  # the other sweep's coarse-mesh warning stays there
    assert sorted(str(w.message)[:14] for w in caught if w.category is tf.SweepWarning) == ["1 of 2 cases r"] * 2


def test_capture_restores_the_warning_state():
    import warnings

    from tractor_fem.sweep.capture import capture_warnings

    before_show, before_filters = warnings.showwarning, list(warnings.filters)
    with capture_warnings() as notes:
        warnings.warn("inside", UserWarning, stacklevel=1)
    assert notes == ["inside"]
    assert warnings.showwarning is before_show and warnings.filters == before_filters


def test_while_a_thread_captures_the_others_keep_their_filters():
    # The router's own filter entry, first while any thread captures, lets every warning through
    # to it; another thread's warnings must still be ignored, raised or shown once as the filters
    # say. They were all shown, each repeat too, and an "error" filter did not raise.
    import threading
    import warnings

    from tractor_fem.sweep.capture import capture_warnings

    inside, done = threading.Event(), threading.Event()
    held: list[str] = []

    def capturing() -> None:
        with capture_warnings() as notes:
            inside.set()
            warnings.warn("the capturing thread's", UserWarning, stacklevel=1)
            done.wait(30)
        held.extend(notes)

    with warnings.catch_warnings(record=True) as shown:
        warnings.simplefilter("default")
        warnings.filterwarnings("ignore", message="to be ignored")
        warnings.filterwarnings("error", category=DeprecationWarning)
        worker = threading.Thread(target=capturing)
        worker.start()
        assert inside.wait(30)
        try:
            warnings.warn("to be ignored", UserWarning, stacklevel=1)
            for _ in range(3):
                warnings.warn("shown once from this line", RuntimeWarning, stacklevel=1)
            with pytest.raises(DeprecationWarning, match="^raised$"):
                warnings.warn("raised", DeprecationWarning, stacklevel=1)
        finally:
            done.set()
            worker.join()
    assert [(str(w.message), w.category) for w in shown] == [("shown once from this line", RuntimeWarning)]
    assert held == ["the capturing thread's"]


def test_the_router_reads_the_interpreters_own_filters_and_survives_a_block_that_outlives_it():
    # The interpreter's own filter entries hold plain strings, not patterns: a DeprecationWarning
    # in a thread that was not capturing raised AttributeError ('str' object has no attribute
    # 'match') while another thread captured. And a catch_warnings block entered while a capture
    # was open, and left after it closed, put the removed router back: every later warning
    # raised TypeError ('NoneType' object is not callable).
    import threading
    import warnings

    from tractor_fem.sweep.capture import capture_warnings

    inside, go, done = threading.Event(), threading.Event(), threading.Event()

    def capturing() -> None:
        with capture_warnings():
            inside.set()
            go.wait(30)
        done.set()

    with warnings.catch_warnings(record=True) as shown:
        warnings.resetwarnings()
        warnings.filters[:] = [
            ("default", None, DeprecationWarning, "__main__", 0),
            ("ignore", None, DeprecationWarning, None, 0),
        ]  # type: ignore[index]
        warnings.simplefilter("always", UserWarning, append=True)
        worker = threading.Thread(target=capturing)
        worker.start()
        assert inside.wait(30)
        try:
            warnings.warn("ignored here, not __main__", DeprecationWarning, stacklevel=1)
            with warnings.catch_warnings(record=True) as inner:  # outlives the capture
                go.set()
                assert done.wait(30)
        finally:
            go.set()
            worker.join()
        warnings.warn("after the block", UserWarning, stacklevel=1)
    assert [str(w.message) for w in shown] == ["after the block"] and inner == []


def test_a_filters_module_is_found_for_a_file_whose_module_is_loaded_after_its_first_warning(tmp_path, monkeypatch):
    # A filter's module pattern is matched against the module of the file that warned. The first
    # lookup of a file whose module was not loaded yet falls back to the file name; that fallback
    # was kept (an lru_cache), so the module loaded later was never matched by its name.
    import importlib
    import sys

    from tractor_fem import _capture

    path = tmp_path / "late_module_for_router.py"
    path.write_text("VALUE = 1\n")
    assert _capture._module_of(str(path)) == str(path)[:-3]
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.import_module("late_module_for_router")
    try:
        assert _capture._module_of(str(path)) == "late_module_for_router"
    finally:
        sys.modules.pop("late_module_for_router", None)


# ----------------------------------------------------------------------------- streamed sweeps

STREAM_GRID = {"k1": [5000.0, 6500.0, 8000.0, 9500.0], "b1": [10.0, 40.0], "m1": [425.0, -1.0], "n_elements": [40, 400]}
STREAM_KW = dict(t_span=(0.0, 2.0), n_elements=400, initial=X0)


@pytest.mark.parametrize(("chunk_size", "rows"), [(3, 5), (1, 1), (64, 4096)])
def test_streamed_table_is_the_in_memory_table_bit_for_bit(tmp_path, chunk_size, rows):
    import pyarrow.parquet as pq

    with pytest.warns(tf.SweepWarning) as mem_warned:
        mem = tf.sweep(STREAM_GRID, **STREAM_KW, execution=run(chunk_size=chunk_size))
    ref_csv, ref_pq = mem.to_csv(tmp_path / "mem.csv"), mem.to_parquet(tmp_path / "mem.parquet")
    with pytest.warns(tf.SweepWarning) as st_warned:
        res = tf.stream_sweep(
            STREAM_GRID,
            [tmp_path / "s.parquet", tmp_path / "s.csv"],
            **STREAM_KW,
            execution=run(chunk_size=chunk_size, rows_per_group=rows),
        )
    assert res.paths == (tmp_path / "s.parquet", tmp_path / "s.csv") and res.status == "complete"
    back = pd.read_parquet(res.paths[0])
    pd.testing.assert_frame_equal(back, mem.table, check_exact=True)
    pd.testing.assert_frame_equal(back, pd.read_parquet(ref_pq), check_exact=True)
    assert res.paths[1].read_bytes() == ref_csv.read_bytes()
    n = len(mem.table)
    assert pq.ParquetFile(res.paths[0]).metadata.num_row_groups == res.row_groups == math.ceil(n / rows)
    assert (res.n_rows, res.n_failed, res.n_warned) == (n, mem.n_failed, int((mem.table["warning"] != "").sum()))
    assert res.n_failed == n // 2 and res.n_warned > 0  # the m1 = -1 half fails; the 40-element cases warn
    assert res.columns == mem.metrics and res.parameters == mem.parameters
    assert [str(w.message) for w in st_warned] == [str(w.message) for w in mem_warned]  # the same summary
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mem.csv", "mem.parquet", "s.csv", "s.parquet"]


@pytest.mark.filterwarnings("ignore::tractor_fem.SweepWarning")  # coarse cases on purpose
@pytest.mark.parametrize(
    ("grid", "message"),
    [
        ({"k1": [5000.0, "a", 7000.0]}, r"^grid\['k1'\]\[1\]: expected a real number or a sequence of them, got str 'a'$"),
        ({"k1": [True]}, r"^grid\['k1'\]\[0\]: expected a real number .* got bool True$"),
        ({"x0": [[0.05, 0.02], [0.1, "q"]]}, r"^grid\['x0'\]\[1\]: expected a real number .* got list \[0.1, 'q'\]$"),
        ([{"k1": 5000.0}, {"k1": None}], r"^grid\[1\]\['k1'\]: expected a real number .* got NoneType None$"),
        ({"damped": [1.0]}, r"^grid\['damped'\]\[0\]: expected a bool, got float 1.0$"),
        ([{"decoupling": 3}], r"^grid\[0\]\['decoupling'\]: expected a str, got int 3$"),
        ({"k1": [Fraction(5000), 6000.0]}, r"^grid\['k1'\]\[0\]: expected a real number .* got Fraction"),
    ],
)
def test_grid_values_of_the_wrong_type_are_refused_before_any_case(tmp_path, grid, message):
    # a string among the stiffnesses failed its case, and then the table's column could not be
    # written: stream_sweep stopped with pyarrow's ArrowInvalid, SweepResult.to_parquet too
    with pytest.raises(TypeError, match=message):
        tf.sweep(grid, **STREAM_KW, execution=run())
    with pytest.raises(TypeError, match=message):
        tf.stream_sweep(grid, tmp_path / "m.parquet", **STREAM_KW, execution=run())
    assert not list(tmp_path.iterdir())


@pytest.mark.filterwarnings("ignore::tractor_fem.SweepWarning")  # case 2 is coarse on purpose (200 elements)
def test_streamed_explicit_cases_keep_the_whole_grid_column_types(tmp_path):
    # k1 is an int in one case and a float in the others: the whole table's column is float64,
    # while a one-row block of case 0 alone would be int64; every block is written with the
    # grid's types. (A key a case does not set shows the base value: n_elements stays int64.)
    cases = [{"k1": 5000, "n_elements": 300}, {"k1": 6000.0}, {"n_elements": 200, "damped": False}, {"decoupling": "diagonal"}]
    mem = tf.sweep(cases, **STREAM_KW, execution=run(chunk_size=1))
    res = tf.stream_sweep(cases, tmp_path / "c.parquet", **STREAM_KW, execution=run(chunk_size=1, rows_per_group=1))
    pd.testing.assert_frame_equal(pd.read_parquet(res.paths[0]), mem.table, check_exact=True)
    assert mem.table["k1"].dtype == np.float64 and mem.table["n_elements"].dtype == np.int64 and res.row_groups == 4


@pytest.mark.filterwarnings("ignore::tractor_fem.SweepWarning")  # coarse cases on purpose
def test_streamed_sweep_whose_first_cases_fail_still_gets_its_metric_columns(tmp_path):
    grid = {"m1": [-1.0, -2.0, -3.0, 425.0, 500.0]}
    mem = tf.sweep(grid, **STREAM_KW, metrics=["peak_x"], execution=run(chunk_size=1))
    res = tf.stream_sweep(
        grid, tmp_path / "f.parquet", **STREAM_KW, metrics=["peak_x"], execution=run(chunk_size=1, rows_per_group=1)
    )
    assert res.columns == ("peak_x_1", "peak_x_2")
    pd.testing.assert_frame_equal(res.read_table(), mem.table, check_exact=True)


@pytest.mark.filterwarnings("ignore::tractor_fem.SweepWarning")  # coarse cases on purpose
def test_streamed_row_with_a_new_or_mistyped_column_fails_its_case(tmp_path):
    def late(r):
        k = r.modal.model.stiffness[1, 1]
        return {"a": 1.0} if k < 7000 else {"a": 1.0, "b": 2.0} if k < 9000 else {"a": "text"}

    grid = {"k1": [5000.0, 8000.0, 10000.0]}
    res = tf.stream_sweep(
        grid, tmp_path / "l.parquet", **STREAM_KW, metrics=[late], execution=run(chunk_size=1, rows_per_group=1)
    )
    tab = res.read_table()
    assert list(tab.columns) == ["k1", "a", "error", "warning"]
    assert tab.loc[0, "error"] == "" and tab.loc[0, "a"] == 1.0
    assert tab.loc[1, "error"].startswith("ValueError: metric column(s) ['b'] not in the table")
    assert tab.loc[2, "error"].startswith("ValueError: metric column 'a': got str, the column holds float64")
    assert np.isnan(tab.loc[[1, 2], "a"]).all() and res.n_failed == 2


def _peak_bytes(fn):
    import gc
    import tracemalloc

    gc.collect()
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.filterwarnings("ignore::tractor_fem.SweepWarning")  # a coarse mesh on purpose: rows dominate
def test_streamed_sweep_memory_does_not_grow_with_the_grid(tmp_path, monkeypatch):
    import gc

    from tractor_fem.sweep.core import estimate_bytes
    from tractor_fem.sweep.stream import TableStream

    # The interpreter frees cyclic garbage (the solves leave some) only at full collections, which
    # it spaces by the size of the heap, not of the grid; collect it at every chunk so that the
    # peak measures what the sweep holds.
    add = TableStream.add

    def collecting(self, chunk, results):
        gc.collect()
        add(self, chunk, results)

    monkeypatch.setattr(TableStream, "add", collecting)

    chunk, rows, window = 5, 8, 2 * (os.cpu_count() or 1)
    kw = {"t_span": (0.0, 0.1), "n_elements": 8, "initial": X0, "metrics": ["peak_x", "rms_a"]}

    def grid(n):  # three keys: the grid's own value lists stay small
        return {
            "k1": list(np.linspace(5000.0, 9000.0, n // 100)),
            "b1": list(np.linspace(1, 50, 10)),
            "b2": list(np.linspace(0.5, 5, 10)),
        }

    def streamed(n):
        return lambda: tf.stream_sweep(
            grid(n), tmp_path / f"g{n}.parquet", **kw, execution=run(chunk_size=chunk, rows_per_group=rows)
        )

    streamed(100)()  # warm-up (imports, caches)
    small, large = 200, 800
    growth = _peak_bytes(streamed(large)) - _peak_bytes(streamed(small))
    # What a stream holds at once, whatever the grid: the chunks in flight and finished out of
    # turn (window * chunk rows) and one block (rows), each row costing at most the in-memory
    # estimate (row_size). The peak may reach that at any size, so it bounds the growth too;
    # holding the 600 extra rows would cost rows * row_size, more than 20 times that.
    n_columns = 3 + 4 + 2
    held = estimate_bytes(window * chunk + rows, n_columns)
    assert held * 20 < estimate_bytes(large - small, n_columns)
    assert growth < held, (growth, held)
    assert pd.read_parquet(tmp_path / f"g{large}.parquet").shape == (large, n_columns)


def test_interrupted_stream_leaves_a_partial_file_of_whole_row_groups(tmp_path):
    import pyarrow.parquet as pq

    def stop_at_k1_9000(r):
        if r.modal.model.stiffness[1, 1] == 9000.0:
            raise KeyboardInterrupt
        return 0.0

    grid = {"k1": [5000.0 + 500.0 * i for i in range(12)]}  # case 8 raises
    target = tmp_path / "out" / "s.parquet"
    with pytest.raises(tf.SweepInterrupted) as info:
        tf.stream_sweep(
            grid,
            [target, target.with_suffix(".csv")],
            **{**KW, "execution": run(chunk_size=1, rows_per_group=2)},
            metrics=["peak_x", stop_at_k1_9000],
        )
    part = info.value.result
    assert isinstance(part, tf.StreamedSweep) and part.status == "interrupted" and part.n_cases == 12
    partial = tmp_path / "out" / "s.partial.parquet"
    assert part.paths == (partial, tmp_path / "out" / "s.partial.csv")
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["s.partial.csv", "s.partial.parquet"]  # no temporary files
    meta = pq.ParquetFile(partial).metadata
    sizes = [meta.row_group(i).num_rows for i in range(meta.num_row_groups)]
    assert sum(sizes) == part.n_rows and all(s == 2 for s in sizes[:-1]) and sizes[-1] in (1, 2)
    tab = pd.read_parquet(partial)
    # every case before the interrupting one finished; it never does
    assert set(range(8)) <= set(tab.index) and 8 not in tab.index and list(tab.index) == sorted(tab.index)
    ref = tf.sweep({"k1": list(tab["k1"])}, **KW, metrics=["peak_x"]).table
    np.testing.assert_array_equal(tab["peak_x_2"].to_numpy(), ref["peak_x_2"].to_numpy())
    back = pd.read_csv(part.paths[1], index_col="case", keep_default_na=False, na_values=["NaN"])
    pd.testing.assert_frame_equal(back, tab, check_exact=True)


def test_stream_refusals(tmp_path):
    with pytest.raises(ValueError, match=r"to\[0\]: .*\.txt'.*\.parquet or \.csv"):
        tf.stream_sweep(GRID, tmp_path / "t.txt", **KW)
    with pytest.raises(ValueError, match="to: the same file named twice"):
        tf.stream_sweep(GRID, [tmp_path / "t.csv", tmp_path / "t.csv"], **KW)
    with pytest.raises(ValueError, match="execution.keep_histories: a streamed sweep keeps no histories"):
        tf.stream_sweep(GRID, tmp_path / "t.csv", **{**KW, "execution": run(keep_histories=True)})
    with pytest.raises(ValueError, match="rows_per_group: must be >= 1"):
        run(rows_per_group=0)
    with pytest.raises(MemoryError, match=r"streamed sweep \(4 chunks of 10000000 cases in flight\) needs"):
        tf.stream_sweep(
            {"k1": list(np.linspace(5000.0, 9000.0, 10**4)), "b1": list(np.linspace(1, 50, 10**3))},
            tmp_path / "t.csv",
            **{**KW, "execution": run(chunk_size=10**7)},
        )
    assert list(tmp_path.iterdir()) == []


def test_estimate_before_running():
    from tractor_fem.sweep.core import HOLD_GROUPS, PROBE_CASES, estimate_bytes
    from tractor_fem.sweep.estimate import case_bytes

    grid = {"k1": list(np.linspace(5000.0, 9000.0, 10_000)), "b1": list(np.linspace(1.0, 50.0, 1000))}  # 1e7 cases
    est = tf.estimate_sweep(grid, **{**KW, "n_elements": 200, "metrics": ["peak_x"]})
    assert est.n_cases == 10**7 and est.n_columns == 2 + 2 + 2
    assert est.table_bytes == estimate_bytes(10**7, 6)
    # streamed: the chunks in flight (their arrays and rows) and the rows waiting for a block
    flight = est.window * est.chunk_size
    assert est.stream_bytes == flight * case_bytes(201, 2, 2) + estimate_bytes(flight + (HOLD_GROUPS + 1) * 4096, 6)
    assert est.stream_bytes < est.table_bytes / 100
    assert est.seconds > 0 and f"the first {PROBE_CASES} cases timed" in est.basis
    assert est.seconds == pytest.approx(
        float(est.basis.split(" ms a case")[0].split(": ")[-1]) * 1e-3 * 10**7 / est.workers, rel=1e-2
    )
    text = est.text()
    assert text.startswith("10000000 cases, 6 columns: table ") and "GiB in memory" in text
    with pytest.raises(MemoryError, match=r"; stream the rows to a file instead \(tractor_fem.stream_sweep"):
        tf.sweep({**grid, "b2": list(np.linspace(0.5, 5.0, 1000))}, **KW)


# ----------------------------------------------------------------------------- settling time


def _free_decay(x0, omega, zeta, t):
    """x(t), v(t) of x'' + 2 zeta omega x' + omega^2 x = 0 released from rest at x0 (zeta < 1)."""
    sigma, wd = zeta * omega, omega * math.sqrt(1.0 - zeta * zeta)
    decay = np.exp(-sigma * t)
    x = x0 * decay * (np.cos(wd * t) + sigma / wd * np.sin(wd * t))
    v = -x0 * omega * omega / wd * decay * np.sin(wd * t)
    return x, v


def test_settling_time_is_never_a_time_after_which_the_motion_leaves_the_band():
    # One mode in closed form, released from rest (peak |x| = x0 at t = 0). Its true settling
    # time on the nodes t_i = i h: the node after the last one with |x| > band x0, searched up
    # to where the energy bound sqrt(x^2 + (v / omega)^2) (which cannot grow) is inside the band.
    # The horizon T is swept with h fixed: the last nodes of some horizons sit by a zero crossing
    # inside the band, and those were reported as settled (T - 2 h and the like). Now every
    # horizon gives the true time or NaN, and the true time wherever the bound at T is well
    # inside the band. Tolerance one element: the linear elements' nodal error (~1e-4 of the
    # amplitude here) can move a node across the band's edge, not a crossing by an element.
    omega, zeta, x0, band, h = 2.0 * math.pi, 0.1, 0.05, 0.02, 1e-3
    model = tf.SuspensionModel(mass=[[1.0]], damping=[[2.0 * zeta * omega]], stiffness=[[omega * omega]])
    t = np.arange(0, 40_001) * h
    x, v = _free_decay(x0, omega, zeta, t)
    energy = np.hypot(x, v / omega)
    assert energy[-1] < band * x0
    true = t[np.flatnonzero(np.abs(x) > band * x0)[-1] + 1]
    horizons = [round(0.1 * i, 1) for i in range(20, 101)]
    cases = [{"t_end": horizon, "n_elements": round(horizon / h)} for horizon in horizons]
    res = tf.sweep(
        cases,
        model=model,
        t_span=(0.0, 1.0),
        n_elements=1000,
        initial=([x0], [0.0]),
        metrics=["settling_time"],
        options=tf.SweepOptions(decoupling="diagonal", settling_band=band),
        execution=run(),
    )
    got = res.table["settling_time_1"].to_numpy()
    reported = ~np.isnan(got)
    np.testing.assert_allclose(got[reported], true, rtol=0, atol=1.000001 * h)
    certified = np.array([energy[round(horizon / h)] <= 0.5 * band * x0 for horizon in horizons])
    assert certified.sum() > 20 and reported[certified].all()
    # the reviewer's two-mode case: |x_1| is at 76 % of its peak over 3.5..4 s; t_end = 4 s was
    # reported settled at 3.998 s (its last three nodes by a zero crossing)
    init = ([0.05, 0.02], [0.0, 0.0])
    two = tf.SuspensionModel.two_dof(m1=425.0, m2=225.0, k1=7500.0, k2=5350.0, b1=10.0, b2=1.0)
    long = tf.free_response(two, (0.0, 8.0), 4000, initial=init, decoupling="diagonal")
    peak = np.abs(long.x[:, 0]).max()
    assert np.abs(long.x[long.t > 4.0, 0]).max() > band * peak  # not settled by 4 s: NaN is right
    res = tf.sweep(
        {"t_end": [3.9, 4.0, 4.1, 4.2]},
        model=two,
        t_span=(0.0, 4.0),
        n_elements=2000,
        initial=init,
        metrics=["settling_time"],
        options=tf.SweepOptions(decoupling="diagonal", settling_band=band),
        execution=run(),
    )
    assert res.table["settling_time_1"].isna().all()


# ----------------------------------------------------------------------------- review fixes


def test_cases_the_grid_makes_damped_are_checked_on_an_undamped_base():
    # An undamped base run has no decoupling error; the cases that the grid makes damped were not
    # checked at all (no warning, though the paper's model with Rayleigh moves by 153 % over 6 s).
    # Now each is, in its warning column, as on a damped base that does not warn itself.
    horizon = KW["t_span"][1] - KW["t_span"][0]
    paper = tf.SuspensionModel.paper()
    gap = tf.modal_analysis(paper).decoupling_error(horizon)
    assert gap > 0.01
    from tractor_fem.response import decoupling_warning_head

    expected = (
        f"{decoupling_warning_head('rayleigh', 'this case')}: over its {horizon:.6g} s horizon the decoupled "
        f"equations can move its motion by {100.0 * gap:.3g} % of its size (ModalAnalysis.decoupling_error)"
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error", tf.DecouplingWarning)  # the base is undamped: nothing for the sweep
        with pytest.warns(tf.SweepWarning, match=r"^1 of 2 cases raised warnings \(case 1: decoupling='rayleigh'"):
            res = tf.sweep({"damped": [False, True]}, **KW, options=tf.SweepOptions(damped=False))
    assert list(res.table.warning) == ["", expected]
    damped = tf.free_response(paper, KW["t_span"], KW["n_elements"], initial=X0)
    assert res.table.loc[1, "peak_a_1"] == np.abs(damped.a[:, 0]).max()  # the same numbers as before
    quiet = tf.sweep({"damped": [True]}, **KW, options=tf.SweepOptions(damped=False, check_decoupling=False), metrics=["peak_a"])
    assert (quiet.table.warning == "").all()


def test_a_chunk_size_that_cannot_fit_is_refused_before_any_case(monkeypatch):
    # chunk_size=16 held 16 cases of 1e5 elements at once (12.2 MiB a case) against 64 MiB: every
    # case ran and then failed with MemoryError. Now refused up front, naming the option; the
    # memory is a fixed limit here, and one worker thread (threads = every core) solves the chunks.
    from tractor_fem import _validation
    from tractor_fem.sweep.estimate import case_bytes

    limit = 64 * 2**20
    monkeypatch.setattr(_validation, "_available_bytes", lambda: (limit, "test limit"))
    calls = []

    def count(r):
        calls.append(1)
        return 0.0

    n = 100_000
    per_case = case_bytes(n + 1, 2, 2)
    assert 16 * per_case > limit >= 4 * per_case
    kw = {
        **{k: v for k, v in KW.items() if k != "execution"},
        "n_elements": n,
        "metrics": ["peak_x", count],
        "options": tf.SweepOptions(solver=SolverOptions(threads=os.cpu_count())),
    }
    grid = {"k1": list(np.linspace(5000.0, 9000.0, 16))}
    message = (
        rf"^execution\.chunk_size: 1 chunk of 16 cases solved at once \({per_case / 2**20:.1f} MiB a case\) needs "
        rf"{16 * per_case / 2**30:.1f} GiB but only 0\.1 GiB of memory is available \(test limit\); use a smaller chunk_size"
    )
    with pytest.raises(MemoryError, match=message):
        tf.sweep(grid, **kw, execution=run(chunk_size=16))
    with pytest.raises(MemoryError, match=message):  # a larger chunk_size than the grid: its one chunk
        tf.sweep(grid, **kw, execution=run(chunk_size=10**9))
    assert not calls
    res = tf.sweep(grid, **kw, execution=run(chunk_size=4))  # fits: runs
    assert len(calls) == 16 and res.n_failed == 0
    # where not even one case of a grid's mesh fits, the mesh is what is too large: the cases of
    # that mesh fail by themselves (their error column), whatever the chunk size
    assert case_bytes(10 * n + 1, 2, 2) > limit
    res = tf.sweep({"n_elements": [n, 10 * n]}, **kw, execution=run(chunk_size=16))
    assert res.table.loc[0, "error"] == "" and res.table.loc[1, "error"].startswith("MemoryError: ")


def test_grid_values_from_a_generator_are_read_once():
    # A generator as a key's values was spent by the first pass over the grid (counting the
    # cases): the next saw none ("grid['k1']: no values"). Read once, it gives the grid of lists.
    ref = tf.sweep(GRID, **KW)
    for f in (tf.sweep, tf.estimate_sweep):
        grid = {"k1": (k for k in GRID["k1"]), "b1": iter(GRID["b1"])}
        out = f(grid, **KW)
        if f is tf.sweep:
            pd.testing.assert_frame_equal(out.table, ref.table, check_exact=True)
        else:
            assert out.n_cases == 6
    from tractor_fem.sweep import expand_grid

    keys, cases = expand_grid({"k1": (k for k in GRID["k1"])})
    assert keys == ("k1",) and cases == [{"k1": k} for k in GRID["k1"]]
    with pytest.raises(TypeError, match=r"^grid: parameter names must be strings, got 1$"):
        tf.sweep({1: [5000.0]}, **KW)
    with pytest.raises(TypeError, match=r"^grid: parameter names must be strings, got 1$"):
        tf.sweep([{1: 5000.0}], **KW)


def test_a_case_that_does_not_set_a_key_shows_the_base_value_it_ran_with(tmp_path):
    # A list of cases with different keys: a case that does not set a key ran with the base
    # value, but its column showed NaN (and a heatmap over it labelled an axis "nan"). Each case
    # here is also the dict grid of every key set explicitly: the same rows, bit for bit.
    cases = [{"k1": 5000.0}, {"b1": 30.0, "x0[1]": 0.0}, {"n_elements": 3000, "decoupling": "diagonal"}]
    base = {"k1": 7500.0, "b1": 20.0, "x0[1]": 0.02, "n_elements": KW["n_elements"], "decoupling": "rayleigh"}
    res = tf.sweep(cases, **KW)
    full = [{**base, **case} for case in cases]
    assert res.table[list(base)].to_dict("records") == full
    for i, case in enumerate(full):
        one = tf.sweep({k: [v] for k, v in case.items()}, **KW)
        pd.testing.assert_series_equal(
            res.table.drop(columns="warning").iloc[i],
            one.table.drop(columns="warning").iloc[0],
            check_exact=True,
            check_names=False,
        )
    streamed = tf.stream_sweep(cases, tmp_path / "c.parquet", **{**KW, "execution": run(chunk_size=1, rows_per_group=1)})
    pd.testing.assert_frame_equal(streamed.read_table(), res.table, check_exact=True)
    # the whole vector of a two-point problem, a matrix entry, the horizon
    bcases = [{"xa": [0.04, 0.01]}, {"stiffness[0,1]": -7000.0}, {"t_end": 4.0}]
    model = tf.SuspensionModel.paper()
    res = tf.sweep(bcases, model=model, t_span=(0.0, 5.0), n_elements=4000, boundary=([0.05, 0.02], [0.0, 0.0]), execution=run())
    assert res.table.loc[1, "xa"] == (0.05, 0.02) and res.table.loc[0, "t_end"] == 5.0
    assert res.table.loc[2, "stiffness[0,1]"] == model.stiffness[0, 1]


def test_a_chunk_of_several_meshes_is_not_judged_as_if_all_were_the_largest():
    """A convergence study, 19 meshes of 1000-19000 elements and one of 2e7, in one chunk of 20:
    the chunk check took every case at the largest mesh (47.7 GiB) and refused it, where the
    cases hold 2.4 GiB in all and a chunk solves each mesh as its own batch."""
    from tractor_fem.sweep import core

    grid = {"n_elements": [1000 * (i + 1) for i in range(19)] + [20_000_000]}
    plan = core._prepare(grid, None, (0.0, 10.0), 1000, None, X0, None, None, tf.SweepExecution(chunk_size=20))
    core._check_chunks(plan)  # no MemoryError
