"""Central velocities of the coupled path on a uniform mesh: the element length itself against the
three-point formula on differences of rounded node times (what the recovery used before), at 1e7
elements of the paper's model released from x0 = (0.1, 0) m: python benches/coupled_velocity_rounding.py"""

import numpy as np
import scipy.linalg
import tractor_fem as tf
from tractor_fem import coupled
from tractor_fem.galerkin import node_times
from tractor_fem.modal import state_matrix

P = tf.SuspensionModel.paper()
n = 10**7
s = coupled.solve_coupled(P, t_span=(0, 5.0), n_elements=n, initial=(np.array([0.1, 0.0]), np.zeros(2)))
x = s.x
t = node_times(0.0, 5.0, n)
d1 = (t[1:-1] - t[:-2])[:, None]
d2 = (t[2:] - t[1:-1])[:, None]
ca = -d2 / (d1 * (d1 + d2))
cb = (d2 - d1) / (d1 * d2)
cc = d1 / (d2 * (d1 + d2))
v_old = ca * x[:-2] + cb * x[1:-1] + cc * x[2:]
h = 5.0 / n
v_new = (x[2:] - x[:-2]) * (0.5 / h)
print("core v vs new formula", np.max(np.abs(s.v[1:-1] - v_new)) / np.max(np.abs(v_new)))
print("old formula vs new", np.max(np.abs(v_old - v_new)) / np.max(np.abs(v_new)))
# against the exact velocity (matrix exponential) at seven nodes
A = state_matrix(P)
z0 = np.r_[0.1, 0.0, 0.0, 0.0]
idx = np.linspace(1, n - 1, 7).astype(int)
ex = np.array([(scipy.linalg.expm(A * t[i]) @ z0)[2:] for i in idx])
vm = np.max(np.abs(v_new))
print(
    "new vs exact at 7 nodes", np.max(np.abs(v_new[idx - 1] - ex)) / vm, " old vs exact", np.max(np.abs(v_old[idx - 1] - ex)) / vm
)
