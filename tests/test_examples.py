"""Every script in examples/ runs as a user would run it, and prints the numbers the library
computes; the example configurations load and (the small one) give the table they describe."""

from __future__ import annotations

import math
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
import tractor_fem as tf
from tractor_fem.config import load_scenario, load_sweep

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = sorted((ROOT / "examples").glob("*.py"))


def _run(script: Path, cwd: Path) -> str:
    res = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, cwd=cwd, timeout=300)
    assert res.returncode == 0, res.stderr
    assert res.stderr == "", res.stderr  # no warning either
    return res.stdout


def _numbers(line: str) -> list[float]:
    return [float(x) for x in re.findall(r"-?\d+\.\d+(?:e[-+]?\d+)?", line)]


def test_there_are_examples():
    assert [p.name for p in EXAMPLES] == ["quickstart.py", "ride_sweep.py"]


def test_quickstart_prints_what_the_library_computes(tmp_path):
    lines = {line.split(":")[0]: line for line in _run(ROOT / "examples" / "quickstart.py", tmp_path).splitlines()}
    model = tf.SuspensionModel.paper()
    modes = tf.modal_analysis(model)
    # printed with np.round(..., 4): equal to the rounded values
    freq = _numbers(lines["natural frequencies"])
    np.testing.assert_array_equal(freq, np.concatenate([np.round(modes.omega, 4), np.round(modes.frequency_hz, 4)]))
    damp = _numbers(lines["modal damping (Rayleigh, paper)"])
    np.testing.assert_array_equal(damp[:2], np.round(modes.modal_damping, 4))
    np.testing.assert_allclose(damp[2:], np.round(modes.zeta, 4), atol=0)
    assert _numbers(lines["decoupling error of the Rayleigh quotient over 5 s"]) == [round(modes.decoupling_error(5.0), 4)]
    resp = tf.free_response(model, (0.0, 5.0), 20_000, boundary=([0.05, 0.02], [0.0, 0.0]), decoupling="coupled")
    # numpy prints 8 digits after the point: equal to half a unit in the last digit
    half = 0.5e-8 * (1 + 1e-9)
    np.testing.assert_allclose(_numbers(lines["peak |x| per coordinate (m)"]), np.abs(resp.x).max(axis=0), rtol=0, atol=half)
    np.testing.assert_allclose(_numbers(lines["peak |a| per coordinate (m/s^2)"]), np.abs(resp.a).max(axis=0), rtol=0, atol=half)
    one = tf.solve_modal(omega2=7.4789, damping=1.0061, t_span=(0.0, 5.0), n_elements=100_000, initial=(1.0, 0.0))
    assert lines["one modal equation"] == f"one modal equation: solver {one.solver}, scaled residual {one.scaled_residual:.2f}"
    assert lines["stability"] == f"stability: {tf.stability(model).verdict}" == "stability: exponentially stable"


def test_example_configs_load_as_documented():
    sc = load_scenario(ROOT / "examples" / "paper_scenario.toml")
    assert sc.model == sc.model and np.array_equal(sc.model.mass, tf.SuspensionModel.paper().mass)
    big = load_sweep(ROOT / "examples" / "sweep_1000.toml")
    assert isinstance(big.grid, dict) and math.prod(len(v) for v in big.grid.values()) == 1000
    assert big.scenario.n_elements == 1_000_000


def test_sweep_small_gives_the_table_it_describes(tmp_path):
    pd = pytest.importorskip("pandas")
    path = ROOT / "examples" / "sweep_small.toml"
    raw = tomllib.loads(path.read_text())
    res = subprocess.run(
        [sys.executable, "-m", "tractor_fem.cli", "sweep", str(path), "--out", str(tmp_path), "--no-progress"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    tab = pd.read_parquet(tmp_path / "sweep_small.parquet")
    k1, b1 = raw["sweep"]["k1"], raw["sweep"]["b1"]
    assert tab[["k1", "b1"]].to_numpy().tolist() == [[k, b] for k in k1 for b in b1]  # product order, last key fastest
    assert (tab["error"] == "").all() and (tab["warning"] == "").all()
    metrics = [c for c in tab.columns if c not in ("k1", "b1", "error", "warning")]
    assert len(metrics) == 2 + 2 + 1 + 2 + 2 + 2 + 2  # every built-in metric, 2 modes / 2 coordinates
    settle = [c for c in metrics if c.startswith("settling_time")]
    assert np.isfinite(tab[[c for c in metrics if c not in settle]].to_numpy(dtype=float)).all()
    # settling time: within the 10 s horizon, or NaN (documented: not settled within it)
    s = tab[settle].to_numpy(dtype=float)
    assert np.all(np.isnan(s) | ((s > 0) & (s <= 10.0))) and np.isfinite(s).any()
    # one row against the library directly
    p = {"m1": 425.0, "m2": 225.0, "k1": k1[-1], "k2": 5350.0, "b1": b1[0], "b2": 1.0}
    modes = tf.modal_analysis(tf.SuspensionModel.two_dof(**p))
    row = tab[(tab.k1 == k1[-1]) & (tab.b1 == b1[0])].iloc[0]
    np.testing.assert_array_equal(row[["frequency_hz_1", "frequency_hz_2"]].to_numpy(dtype=float), modes.frequency_hz)
