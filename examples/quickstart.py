"""The README's short example: the paper's model from modes to response."""

import numpy as np
import tractor_fem as tf

model = tf.SuspensionModel.paper()
modes = tf.modal_analysis(model)
print("natural frequencies:", np.round(modes.omega, 4), "rad/s =", np.round(modes.frequency_hz, 4), "Hz")
print("modal damping (Rayleigh, paper):", np.round(modes.modal_damping, 4), "1/s; zeta:", np.round(modes.zeta, 4))

print("decoupling error of the Rayleigh quotient over 5 s:", round(modes.decoupling_error(5.0), 4))

# The exact equations: the paper's Rayleigh decoupling (the default) is far off for this model,
# and says so with a DecouplingWarning.
resp = tf.free_response(model, (0.0, 5.0), 20_000, boundary=([0.05, 0.02], [0.0, 0.0]), decoupling="coupled")
print("peak |x| per coordinate (m):", np.abs(resp.x).max(axis=0))
print("peak |a| per coordinate (m/s^2):", np.abs(resp.a).max(axis=0))

one = tf.solve_modal(omega2=7.4789, damping=1.0061, t_span=(0.0, 5.0), n_elements=100_000, initial=(1.0, 0.0))
print(f"one modal equation: solver {one.solver}, scaled residual {one.scaled_residual:.2f}")
print("stability:", tf.stability(model).verdict)
