"""Time the default calls of issue 12 at one size beside numpy.copy (medians): python benches/default_calls.py 1e7 ref"""

import sys
import time

import numpy as np
import tractor_fem as tf

n = int(float(sys.argv[1])) if len(sys.argv) > 1 else 10**7
K, C, T = 7.4789, 1.0061, 5.0


def med(f, r=5):
    ts = []
    for _ in range(r):
        t = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t)
    return sorted(ts)[len(ts) // 2]


a = np.ones(n + 1)
base = {"omega2": K, "damping": C, "t_span": (0.0, T), "n_elements": n}
cases = {
    "copy": lambda: np.copy(a),
    "none_default_B": lambda: tf.solve_modal(boundary=(1.0, 0.0), derivatives="none", **base),
    "none_default_I": lambda: tf.solve_modal(initial=(1.0, 0.0), derivatives="none", **base),
    "none_nores_B": lambda: tf.solve_modal(boundary=(1.0, 0.0), derivatives="none", check_residual=False, **base),
    "all_default_B": lambda: tf.solve_modal(boundary=(1.0, 0.0), **base),
    "all_default_I": lambda: tf.solve_modal(initial=(1.0, 0.0), **base),
}
if "ref" in sys.argv:
    cases["numpy_ref_B"] = lambda: tf.solve_modal(boundary=(1.0, 0.0), backend="numpy", **base)
res = {k: med(f, 3 if k.startswith("numpy") else 7) for k, f in cases.items()}
c = res["copy"]
for k, v in res.items():
    print(f"{k:16s} {v * 1e3:8.2f} ms  {v / c:6.2f}x copy")
