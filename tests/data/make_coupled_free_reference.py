"""Writes coupled_free_reference.npz: solve_coupled results of commit 0b759ce (before loads, orders
2/3 and nodes= reached the coupled path), which the defaults must still give bit for bit.

The ``chain_auto_*`` entries (two-point shooting) were rewritten when the shooting's reduced system
came to be solved in unknowns scaled by powers of two (so that it keeps float64's range over long
horizons): the scaling changes the pivot order, and those displacements moved by at most 3.3e-16
(0.7 ulp of their 0.47 m maximum); every other entry is still commit 0b759ce's."""

import numpy as np
import tractor_fem as tf
from tractor_fem.coupled import solve_coupled

paper = tf.SuspensionModel.paper()
chain = tf.SuspensionModel.chain(
    [300.0, 120.0, 40.0, 80.0, 500.0],
    [8e3, 2e4, 5e3, 9e3],
    [60.0, 30.0, 10.0, 40.0],
    [2e5, 0, 0, 0, 1e5],
    [300.0, 0, 0, 0, 100.0],
)
out = {}
cases = []
for name, model in (("paper", paper), ("chain", chain)):
    d = model.n_dof
    x0 = 0.01 * np.arange(1, d + 1)
    v0 = -0.02 * np.ones(d)
    cases.append((name, model, {"initial": (x0, v0)}))
    for meth in ("auto", "block_thomas", "sparse_lu"):
        cases.append((name + "_" + meth, model, {"boundary": (x0, -0.5 * x0), "method": meth}))
for key, model, kw in cases:
    for deriv in ("central", "forward", "none"):
        s = solve_coupled(model, t_span=(0.0, 3.0), n_elements=250, derivatives=deriv, **kw)
        out[f"{key}_{deriv}_x"] = s.x
        if s.v is not None:
            out[f"{key}_{deriv}_v"] = s.v
            out[f"{key}_{deriv}_a"] = s.a
        out[f"{key}_{deriv}_res"] = np.array([s.scaled_residual])
b = tf.solve_coupled_batch(
    paper, t_span=(0.0, 2.0), n_elements=500, initial=(np.array([[0.01, 0.0], [0.0, 0.02]]), np.zeros((2, 2)))
)
out["batch_x"] = b.x
np.savez_compressed("tests/data/coupled_free_reference.npz", **out)
print(len(out))
