"""Peak memory of ``forced_response`` beyond the arrays it returns (issue 10: "no more than the
returned arrays plus O(n_dof^2) per node of temporary state"), each case in a fresh process.

    python benches/forced_memory_probe.py                 # the table: paper model and 10-DOF chain
    python benches/forced_memory_probe.py N MODEL DECOUPLING ORDER   # one case, one JSON line

The ground input is stored ahead (its values at the nodes and at the Gauss points, as in
``benches/bench_solvers.py``), so that its own memory is part of the baseline and the figure is
the package's. The peak is the process's high-water mark (``VmHWM``), reset after the setup by
writing 5 to ``/proc/self/clear_refs``. "Extra" is the peak less the baseline and less every
distinct buffer the response returns (views of one buffer counted once), given in float64 words
per node and against ``n_dof^2``.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from typing import Any

import numpy as np


def _status_kib(key: str) -> int:
    with open("/proc/self/status", encoding="ascii") as fh:
        for line in fh:
            if line.startswith(key + ":"):
                return int(line.split()[1])
    raise RuntimeError(f"{key} not in /proc/self/status")


def _model(name: str) -> Any:
    import tractor_fem as tf

    if name == "paper":
        return tf.SuspensionModel.paper()
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from bench_solvers import PEER_MODELS  # the 10-mass chain of the peers' groups

    return PEER_MODELS[name][0]


class _Stored:
    """Three harmonics of 2, 1 and 0.5 cm at 1.1, 2.7 and 6.3 Hz, at the nodes and the Gauss points."""

    def __init__(self, t: np.ndarray, tg: np.ndarray) -> None:
        self.n_nodes = t.size
        self.nodes, self.gauss = self._wave(t), self._wave(tg)

    @staticmethod
    def _wave(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        z, dz, tmp = np.zeros_like(t), np.zeros_like(t), np.empty_like(t)
        for a, f in ((0.02, 1.1), (0.01, 2.7), (0.005, 6.3)):
            w = 2 * np.pi * f
            np.multiply(t, w, out=tmp)
            np.sin(tmp, out=tmp)
            z += np.multiply(tmp, a, out=tmp)
            np.multiply(t, w, out=tmp)
            np.cos(tmp, out=tmp)
            dz += np.multiply(tmp, a * w, out=tmp)
        return z, dz

    def displacement(self, t: np.ndarray) -> np.ndarray:
        return self.nodes[0] if t.size == self.n_nodes else self.gauss[0]

    def velocity(self, t: np.ndarray) -> np.ndarray:
        return self.nodes[1] if t.size == self.n_nodes else self.gauss[1]


def _returned_bytes(resp: Any) -> int:
    """Bytes of the distinct arrays the response returns: the extent of each view, a view of
    the same buffer at the same address counted once. (The core's arrays are slices of larger,
    aligned allocations whose untouched slack is not resident, so a buffer's own size would
    overstate them.)"""
    seen: dict[int, int] = {}
    for value in vars(resp).values():
        if isinstance(value, np.ndarray) and value.size > 1000:
            address = value.__array_interface__["data"][0]
            seen[address] = max(seen.get(address, 0), value.nbytes)
    return sum(seen.values())


def one(n: int, model_name: str, decoupling: str, order: int) -> dict[str, Any]:
    import tractor_fem as tf

    model = _model(model_name)
    t_end = 5.0
    t = tf.galerkin.node_times(0.0, t_end, n)
    ground = _Stored(t, tf.galerkin.gauss_times(t, order).reshape(-1))
    initial = (np.zeros(model.n_dof), np.zeros(model.n_dof))
    # a small warm call: imports, thread pools and caches are part of the baseline
    t_small = tf.galerkin.node_times(0.0, t_end, 100)
    small = _Stored(t_small, tf.galerkin.gauss_times(t_small, order).reshape(-1))
    tf.forced_response(model, (0.0, t_end), 100, initial=initial, ground=small, decoupling=decoupling, order=order)
    del t
    with open("/proc/self/clear_refs", "w", encoding="ascii") as fh:
        fh.write("5")
    base = _status_kib("VmRSS") * 1024
    resp = tf.forced_response(model, (0.0, t_end), n, initial=initial, ground=ground, decoupling=decoupling, order=order)
    peak = _status_kib("VmHWM") * 1024
    returned = _returned_bytes(resp)
    extra = peak - base - returned
    words = extra / (8 * (n + 1))
    return {
        "n": n,
        "model": model_name,
        "n_dof": model.n_dof,
        "decoupling": decoupling,
        "order": order,
        "baseline_bytes": base,
        "peak_bytes": peak,
        "returned_bytes": returned,
        "returned_words_per_node": round(returned / (8 * (n + 1)), 2),
        "extra_bytes": extra,
        "extra_words_per_node": round(words, 2),
        "extra_per_n_dof_squared": round(words / model.n_dof**2, 2),
    }


CASES = [
    (n, model, dec, order)
    for model, n in (("paper", 10**7), ("chain10", 10**6))
    for dec, order in (("rayleigh", 1), ("coupled", 1), ("coupled", 3))
]


def main() -> None:
    if len(sys.argv) == 5:
        n, model, dec, order = int(float(sys.argv[1])), sys.argv[2], sys.argv[3], int(sys.argv[4])
        print(json.dumps(one(n, model, dec, order)))
        return
    print("| model | n | decoupling | order | returned (words per node) | extra (words per node) | extra / n_dof^2 |")
    print("|---|---:|---|---:|---:|---:|---:|")
    for n, model, dec, order in CASES:
        out = subprocess.run(
            [sys.executable, __file__, str(n), model, dec, str(order)], capture_output=True, text=True, check=True
        )
        r = json.loads(out.stdout.strip().splitlines()[-1])
        print(
            f"| {model} | {n:.0e} | {dec} | {order} | {r['returned_words_per_node']} | {r['extra_words_per_node']} |"
            f" {r['extra_per_n_dof_squared']} |"
        )


if __name__ == "__main__":
    main()
