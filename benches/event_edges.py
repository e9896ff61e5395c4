"""Convergence of the forced response over a bump whose edges fall inside elements, against
the same run with nodes on the edges (the README's paragraph on events).

``python benches/event_edges.py``: the 5-DOF ``tractor_chain`` driven from rest over
``Road.bump(1.0, 0.4, 0.03, speed=3.0)`` for 3 s, coupled path. The reference is order 3 on
60,000 elements with nodes at the bump's edges (t = 1/3 s and 1.4/3 s), where the ground
velocity jumps; errors are max |x - x_ref| (m) at the shared nodes. The Road gives its edges
(``Road.kinks``), and the elements that hold one integrate the input exactly; the same road
behind a ground input that does not give them shows the Gauss rule across the edges.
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


class WithoutKinks:
    """The road's displacement and velocity alone: a ground input that does not give its kinks."""

    def __init__(self, road: tf.Road) -> None:
        self.road = road

    def displacement(self, t: np.ndarray) -> np.ndarray:
        return self.road.displacement(t)

    def velocity(self, t: np.ndarray) -> np.ndarray:
        return self.road.velocity(t)


def main() -> None:
    warnings.simplefilter("ignore", tf.CoarseMeshWarning)
    warnings.simplefilter("ignore", tf.DecouplingWarning)  # the paper's Rayleigh modes, asked for
    model = tf.SuspensionModel.tractor_chain()
    d = model.n_dof
    road = tf.Road.bump(1.0, 0.4, 0.03, speed=3.0)
    kw = {"initial": (np.zeros(d), np.zeros(d)), "ground": road, "decoupling": "coupled"}
    n_ref = 60_000
    ref = tf.forced_response(model, nodes=edge_nodes(n_ref), order=3, **kw)
    print("| elements | order 1, uniform | order 3, uniform | order 3, uniform, no kinks given | order 3, nodes on the edges |")
    print("|---:|---:|---:|---:|---:|")
    for n in (3_000, 30_000):
        k = n_ref // n
        errs = []
        for order, nodes, ground in ((1, None, road), (3, None, road), (3, None, WithoutKinks(road)), (3, edge_nodes(n), road)):
            run = kw | {"ground": ground}
            if nodes is None:
                r = tf.forced_response(model, (0.0, T), n, order=order, **run)
            else:
                r = tf.forced_response(model, nodes=nodes, order=order, **run)
            # every k-th node of the reference is a node of the run, but the ones moved onto the
            # edges (compared elsewhere)
            keep = np.abs(r.t[:, None] - np.asarray(EDGES)[None, :]).min(axis=1) > T / n
            assert np.allclose(r.t[keep], ref.t[::k][keep], rtol=0.0, atol=1e-12)
            errs.append(float(np.max(np.abs(r.x[keep] - ref.x[::k][keep]))))
        print(f"| {n:,} | " + " | ".join(f"{e:.2g}" for e in errs) + " |")
    short_bump(model, kw)


def short_bump(model: tf.SuspensionModel, kw: dict) -> None:
    """A 3 cm bump of 1 cm at 3 m/s (10 ms at the contact) on 1,200 elements over 3 s: four
    elements across it, the fewest that Road.check_mesh passes without a warning. Errors are
    max |x - x_ref| / max |x_ref| against order 3 on 30,000 elements with nodes on the edges."""
    road = tf.Road.bump(1.0, 0.03, 0.01, speed=3.0)
    t = np.linspace(0.0, T, 30_001)
    ref = tf.forced_response(model, nodes=np.unique(np.concatenate([t, road.kinks(0.0, T)])), order=3, **kw | {"ground": road})
    print()
    print("| 1,200 elements, a 10 ms bump | order 1 | order 2 | order 3 |")
    print("|---|---:|---:|---:|")
    for label, ground in (("the Road (its kinks integrated)", road), ("no kinks given", WithoutKinks(road))):
        errs = []
        for order in (1, 2, 3):
            with warnings.catch_warnings():
                warnings.simplefilter("error", tf.CoarseMeshWarning)  # none: four elements across
                r = tf.forced_response(model, (0.0, T), 1_200, order=order, **kw | {"ground": ground})
            at = np.searchsorted(ref.t, r.t - 1e-9)
            errs.append(float(np.max(np.abs(r.x - ref.x[at]))) / float(np.max(np.abs(ref.x))))
        print(f"| {label} | " + " | ".join(f"{e:.2g}" for e in errs) + " |")
    short_bump_velocities(road)


def short_bump_velocities(road: tf.Road) -> None:
    """The velocities of linear elements on the same 1,200 elements: the default (the element
    equations' flux under a road with kinks) and the three-point differences, asked for by name;
    max |v - v_ref| / max |v_ref| against order 3 on 12,000 elements with nodes on the edges,
    each decoupling against its own equations."""
    print()
    print('| 1,200 linear elements, a 10 ms bump: v | default (flux) | `derivatives="central"` |')
    print("|---|---:|---:|")
    t = np.linspace(0.0, T, 12_001)
    for name, decoupling in (("tractor_chain", "coupled"), ("paper", "rayleigh"), ("paper", "coupled")):
        model = getattr(tf.SuspensionModel, name)()
        d = model.n_dof
        kw = {"initial": (np.zeros(d), np.zeros(d)), "ground": road, "decoupling": decoupling}
        ref = tf.forced_response(model, nodes=np.unique(np.concatenate([t, road.kinks(0.0, T)])), order=3, **kw)
        errs = []
        for extra in ({}, {"derivatives": "central"}):
            r = tf.forced_response(model, (0.0, T), 1_200, **kw, **extra)
            at = np.searchsorted(ref.t, r.t - 1e-9)
            errs.append(float(np.max(np.abs(r.v - ref.v[at]))) / float(np.max(np.abs(ref.v))))
        print(f"| `{name}`, {decoupling} | " + " | ".join(f"{e:.2g}" for e in errs) + " |")


if __name__ == "__main__":
    main()
