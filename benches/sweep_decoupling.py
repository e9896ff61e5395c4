"""The cost of checking each sweep case's decoupling error, side by side in one run.

    python benches/sweep_decoupling.py

The paper's model, a 20 x 10 grid of k1 (5000-10000 N/m) and b1 (10-60 N s/m), 6 s on 6000
elements from x0 = (0.02, 0): medians of three sweeps with ``SweepOptions(decoupling=...,
check_decoupling=...)``, and how many cases the check put a warning on. The diagonal decoupling's
base model is under the 1 % level, so its cases are checked; the Rayleigh one's base warns for
the sweep, and its cases are not.
"""

from __future__ import annotations

import time
import warnings

import numpy as np
import tractor_fem as tf

GRID = {"k1": list(np.linspace(5000.0, 10000.0, 20)), "b1": list(np.linspace(10.0, 60.0, 10))}
KW = dict(t_span=(0.0, 6.0), n_elements=6000, initial=([0.02, 0.0], [0.0, 0.0]), execution=tf.SweepExecution(progress=False))


def main() -> None:
    warnings.simplefilter("ignore")
    print("| decoupling | check_decoupling | median of 3 (s) | cases with a warning |")
    print("|---|---|---:|---:|")
    for dec in ("diagonal", "rayleigh"):
        for check in (True, False):
            times = []
            for _ in range(3):
                start = time.perf_counter()
                res = tf.sweep(GRID, **KW, options=tf.SweepOptions(decoupling=dec, check_decoupling=check))
                times.append(time.perf_counter() - start)
            warned = int((res.table.warning != "").sum())
            print(f"| {dec} | {check} | {sorted(times)[1]:.2f} | {warned} of {len(res.table)} |")


if __name__ == "__main__":
    main()
