"""The coupled two-point problem over long horizons: the shooting's condition estimate against
the measured error (the table in docs/coupled.md, "Long horizons").

A 3-DOF model with proportional damping (B = 0.2 M + 0.02 K), so that the exact answer is a sum of
closed-form modal two-point solutions; x(0) = (0.01, -0.02, 0.03) m, x(T) = 0, order-3 elements,
40,000 of them; then the condition estimates of two built-in models. Run:
python benches/coupled_long_horizon.py
"""

from __future__ import annotations

import pathlib
import sys
import warnings

import numpy as np
import scipy.linalg
import tractor_fem as tf

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tests"))
from closed_form import closed_form

M = np.diag([2.0, 1.0, 1.5])
K = np.array([[300.0, -100.0, 0.0], [-100.0, 250.0, -150.0], [0.0, -150.0, 150.0]])
MODEL = tf.SuspensionModel(mass=M, damping=0.2 * M + 0.02 * K, stiffness=K)
XA = np.array([0.01, -0.02, 0.03])


def exact(t: np.ndarray) -> np.ndarray:
    w2, phi = scipy.linalg.eigh(K, M)
    ya = phi.T @ M @ XA
    y = np.stack([closed_form(1.0, 0.2 + 0.02 * w2[i], w2[i], t, boundary=(ya[i], 0.0)) for i in range(3)], axis=1)
    return y @ phi.T


def main() -> None:
    print("| T (s) | condition estimate | warned | max error / max abs x |")
    print("|---:|---:|---|---:|")
    for horizon in (1.0, 3.0, 6.0, 8.0, 11.0, 20.0):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                s = tf.solve_coupled(MODEL, t_span=(0.0, horizon), n_elements=40_000, order=3, boundary=(XA, np.zeros(3)))
            except tf.SingularSystemError:
                print(f"| {horizon:g} | - | refused (SingularSystemError) | - |")
                continue
        ref = exact(s.t)
        err = float(np.max(np.abs(s.x - ref)) / np.max(np.abs(ref)))
        warned = any(issubclass(w.category, tf.IllConditionedWarning) for w in caught)
        print(f"| {horizon:g} | {s.condition_estimate:.2e} | {'yes' if warned else 'no'} | {err:.1e} |")
    print()
    print("| model | T (s) | condition estimate |")
    print("|---|---:|---:|")
    for name, horizons in (("tractor_chain", (1.0, 5.0, 20.0)), ("paper", (60.0, 600.0))):
        model = getattr(tf.SuspensionModel, name)()
        x0 = np.full(model.n_dof, 0.01)
        for horizon in horizons:
            try:
                s = tf.solve_coupled(
                    model, t_span=(0.0, horizon), n_elements=20_000, order=3, boundary=(x0, np.zeros_like(x0)), warn=False
                )
                print(f"| {name} | {horizon:g} | {s.condition_estimate:.2e} |")
            except tf.SingularSystemError:
                print(f"| {name} | {horizon:g} | refused |")


if __name__ == "__main__":
    main()
