"""Convergence of the forced response over a bump whose edges fall inside elements, against
the same run with nodes on the edges (the README's paragraph on events).

``python benches/event_edges.py``: the 5-DOF ``tractor_chain`` driven from rest over
``Road.bump(1.0, 0.4, 0.03, speed=3.0)`` for 3 s, coupled path. The reference is order 3 on
60,000 elements with nodes at the bump's edges (t = 1/3 s and 1.4/3 s), where the ground
velocity jumps; errors are max |x - x_ref| (m) at the shared nodes.
"""

from __future__ import annotations

import warnings

import numpy as np
import tractor_fem as tf

T = 3.0
EDGES = (1.0 / 3.0, 1.4 / 3.0)


def edge_nodes(n: int) -> np.ndarray:
    """``n`` equal elements on [0, T] with the two nearest nodes moved onto the bump's edges."""
    t = np.linspace(0.0, T, n + 1)
    for e in EDGES:
        t[int(np.argmin(np.abs(t - e)))] = e
    return t


def main() -> None:
    warnings.simplefilter("ignore", tf.CoarseMeshWarning)
    model = tf.SuspensionModel.tractor_chain()
    d = model.n_dof
    road = tf.Road.bump(1.0, 0.4, 0.03, speed=3.0)
    kw = {"initial": (np.zeros(d), np.zeros(d)), "ground": road, "decoupling": "coupled"}
    n_ref = 60_000
    ref = tf.forced_response(model, nodes=edge_nodes(n_ref), order=3, **kw)
    print("| elements | order 1, uniform | order 3, uniform | order 3, nodes on the edges |")
    print("|---:|---:|---:|---:|")
    for n in (3_000, 30_000):
        k = n_ref // n
        errs = []
        for order, nodes in ((1, None), (3, None), (3, edge_nodes(n))):
            if nodes is None:
                r = tf.forced_response(model, (0.0, T), n, order=order, **kw)
            else:
                r = tf.forced_response(model, nodes=nodes, order=order, **kw)
            # every k-th node of the reference is a node of the run, but the ones moved onto the
            # edges (compared elsewhere)
            keep = np.abs(r.t[:, None] - np.asarray(EDGES)[None, :]).min(axis=1) > T / n
            assert np.allclose(r.t[keep], ref.t[::k][keep], rtol=0.0, atol=1e-12)
            errs.append(float(np.max(np.abs(r.x[keep] - ref.x[::k][keep]))))
        print(f"| {n:,} | " + " | ".join(f"{e:.2g}" for e in errs) + " |")


if __name__ == "__main__":
    main()
