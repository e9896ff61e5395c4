"""Closing numbers of the coupled solve (issue 6): writes docs/coupled.md.

    python benches/coupled_numbers.py [--out docs/coupled.md]

For the paper's model and its 5 s scenario (x(t1) = (0.05, 0.02) m, x(t2) = (0, 0)):
the max difference of the decoupled responses ("rayleigh", "diagonal") from the coupled one,
the coupled solve's error against DOP853 (rtol 1e-12, atol 1e-14, started from the exact x'(t1)
of the transition matrix) and its wall time at 10^6 elements.
"""

from __future__ import annotations

import argparse
import platform
import time
from pathlib import Path

import numpy as np
import scipy.integrate
import scipy.linalg
import tractor_fem as tf
from tractor_fem.modal import state_matrix

T_SPAN = (0.0, 5.0)
BOUNDARY = (np.array([0.05, 0.02]), np.array([0.0, 0.0]))


def exact_start_rate(model: tf.SuspensionModel) -> np.ndarray:
    d = model.n_dof
    phi = scipy.linalg.expm(state_matrix(model) * (T_SPAN[1] - T_SPAN[0]))
    return np.linalg.solve(phi[:d, d:], BOUNDARY[1] - phi[:d, :d] @ BOUNDARY[0])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="docs/coupled.md")
    args = ap.parse_args()
    model = tf.SuspensionModel.paper()
    a = state_matrix(model)
    v0 = exact_start_rate(model)
    z0 = np.concatenate([BOUNDARY[0], v0])
    lines = [
        "# Coupled solve of the paper's model: decoupling error, accuracy, time",
        "",
        "Written by `python benches/coupled_numbers.py` "
        f"({platform.machine()}, {platform.python_version()}, tractor_fem {tf.__version__}).",
        "Scenario: `SuspensionModel.paper()`, t in [0, 5] s, x(t1) = (0.05, 0.02) m, x(t2) = (0, 0).",
        "",
        "## Decoupling error",
        "",
        "max over nodes and coordinates of |x_decoupled - x_coupled|, absolute and relative to max|x_coupled|:",
        "",
        "| n_elements | rayleigh (m) | rayleigh rel. | diagonal (m) | diagonal rel. | max abs x_coupled (m) |",
        "|---:|---:|---:|---:|---:|---:|",
    ]
    for n in (20_000, 1_000_000):
        c = tf.compare_decoupling(model, T_SPAN, n, boundary=BOUNDARY, derivatives="none")
        lines.append(
            f"| {n:,} | {c.max_abs_difference['rayleigh']:.6e} | {c.max_difference['rayleigh']:.6e} | "
            f"{c.max_abs_difference['diagonal']:.6e} | {c.max_difference['diagonal']:.6e} | {c.scale:.6e} |"
        )
    ma = tf.modal_analysis(model)
    lines += [
        "",
        "The paper's Rayleigh quotient divides by `phi_hat^T phi_hat` (units kg^-1), so its modal",
        f"damping ratios are {ma.zeta[0]:.4f} and {ma.zeta[1]:.4f}; the exact state-space ratios are "
        f"{ma.exact_zeta[0]:.3e} and {ma.exact_zeta[1]:.3e}",
        f"(damped frequencies {ma.damped_frequency[0]:.6f}, {ma.damped_frequency[1]:.6f} rad/s). "
        "The diagonal of B_n is close to exact here because the damping is light.",
        "",
        "## Accuracy and time of the coupled two-point solve",
        "",
        "Reference: DOP853 (rtol 1e-12, atol 1e-14) on the first-order form from x(t1) and the exact",
        "x'(t1) = P12^-1 (x(t2) - P11 x(t1)) of Phi = expm(A T); also expm(A t) z0 directly. Errors at",
        "1,001 evenly spaced nodes, relative to max|x|. Time: median of 3 calls of",
        "`tf.solve_coupled(model, t_span=(0, 5), n_elements=n, boundary=..., derivatives='none', check_residual=False)`.",
        "",
        "| n_elements | solver | segments | error vs DOP853 | error vs expm | wall time (s) |",
        "|---:|---|---:|---:|---:|---:|",
    ]
    for n in (20_000, 100_000, 1_000_000):
        times = []
        for _ in range(3):
            t0 = time.perf_counter()
            sol = tf.solve_coupled(
                model, t_span=T_SPAN, n_elements=n, boundary=BOUNDARY, derivatives="none", check_residual=False
            )
            times.append(time.perf_counter() - t0)
        idx = np.linspace(0, n, 1001).round().astype(int)
        ts = sol.t[idx]
        ref = scipy.integrate.solve_ivp(lambda _t, z: a @ z, T_SPAN, z0, method="DOP853", t_eval=ts, rtol=1e-12, atol=1e-14)
        ex = np.array([scipy.linalg.expm(a * t) @ z0 for t in ts])[:, :2]
        scale = np.max(np.abs(sol.x))
        e_dop = np.max(np.abs(sol.x[idx] - ref.y[:2].T)) / scale
        e_exp = np.max(np.abs(sol.x[idx] - ex)) / scale
        lines.append(f"| {n:,} | {sol.solver} | {sol.segments} | {e_dop:.3e} | {e_exp:.3e} | {np.median(times):.4f} |")
    dop_vs_expm = np.max(np.abs(ref.y[:2].T - ex)) / np.max(np.abs(ex))
    lines += [
        "",
        f"DOP853 itself differs from expm by {dop_vs_expm:.1e} relative: below that, the 'error vs",
        "DOP853' column measures DOP853. The linear elements' error falls as (omega h)^2.",
        "",
    ]
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
