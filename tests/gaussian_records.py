"""Monte Carlo oracle of the largest values of a ride: stationary Gaussian records with the exact
spectra of a model on an ISO 8608 class-D road (used by ``test_extremes.py`` and
``benches/ride_extremes.py``)."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
import tractor_fem as tf
from tractor_fem.comfort import weighting

Array = npt.NDArray[np.float64]

G0_D = 1024e-6  # m^3: class D at n0 = 0.1 cycles/m, waviness 2
BAND = (0.011, 2.83)  # cycles/m, the estimate's default road band


def class_d_spectra(
    model: tf.SuspensionModel, coordinate: int, pair: tuple[int, int], speed: float, points: int = 400_001
) -> tuple[Array, Array, Array]:
    """A uniform grid f (Hz) over the road's band at ``speed`` (m/s), the one-sided PSD of the
    Wk-weighted acceleration of ``coordinate`` and that of the travel ``x_i - x_j``, from ``X``
    per unit ground displacement under every contact, by ``numpy.linalg.solve`` of ``K - w^2 M +
    i w B`` against ``(K + i w B) 1``."""
    f = np.linspace(BAND[0] * speed, BAND[1] * speed, points)
    w = 2.0 * np.pi * f
    s_z = G0_D * (f / speed / 0.1) ** -2.0 / speed
    x = np.empty((f.size, model.n_dof), dtype=complex)
    for lo in range(0, f.size, 50_000):
        wk = w[lo : lo + 50_000, None, None]
        dyn = model.stiffness - wk * wk * model.mass + 1j * wk * model.damping
        rhs = (model.stiffness + 1j * wk * model.damping) @ np.ones(model.n_dof)
        x[lo : lo + 50_000] = np.linalg.solve(dyn, rhs[..., None])[..., 0]
    acc = weighting("Wk").magnitude(f) ** 2 * np.abs(w * w * x[:, coordinate]) ** 2 * s_z
    return f, acc, np.abs(x[:, pair[0]] - x[:, pair[1]]) ** 2 * s_z


def largest_values(
    f: Array, acc: Array, travel: Array, *, horizon: float, tau: float, record: float, fs: float, reps: int, seed: int
) -> tuple[float, float, float, float]:
    """Means and standard errors of the largest linear running r.m.s. over ``tau`` s and of the
    largest ``|travel|`` over ``horizon`` s, from ``reps`` records drawn on the FFT lines of
    ``record`` s at ``fs`` Hz (random phases and Rayleigh amplitudes; ``record >= horizon`` long
    enough for its lines to resolve the narrowest resonance)."""
    n = int(record * fs)
    lines = np.fft.rfftfreq(n, 1.0 / fs)
    amp_a = np.sqrt(np.interp(lines, f, acc, left=0.0, right=0.0) / record / 2.0) * n
    amp_x = np.sqrt(np.interp(lines, f, travel, left=0.0, right=0.0) / record / 2.0) * n
    keep, n_tau = int(horizon * fs), round(tau * fs)
    rng = np.random.default_rng(seed)
    mtvv, peak = np.empty(reps), np.empty(reps)
    for k in range(reps):
        z = (rng.standard_normal(lines.size) + 1j * rng.standard_normal(lines.size)) / math.sqrt(2.0)
        a = np.fft.irfft(z * amp_a, n)[:keep]
        sums = np.concatenate(([0.0], np.cumsum(a * a)))
        mtvv[k] = math.sqrt(float(np.max(sums[n_tau:] - sums[:-n_tau])) / n_tau)
        peak[k] = float(np.max(np.abs(np.fft.irfft(z * amp_x, n)[:keep])))
    root = math.sqrt(reps)
    return float(mtvv.mean()), float(mtvv.std(ddof=1)) / root, float(peak.mean()), float(peak.std(ddof=1)) / root
