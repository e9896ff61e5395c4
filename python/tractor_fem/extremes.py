"""Expected largest values of a stationary Gaussian response over a record of ``horizon`` s: the
largest running mean square (the MTVV of ISO 2631-1, 6.3.1) and the largest ``|x|`` (the peak
suspension travel). Used by :func:`~tractor_fem.ride.ride_estimate`.

The spectrum is given as lines: frequencies ``f`` (Hz) and powers ``p`` (the mean square is
``sum p``); a continuous one-sided PSD ``S`` enters as ``p = S df`` with the quadrature weights of
its grid. ``bandwidth`` is its statistical bandwidth ``B_s = (int S df)^2 / int S^2 df`` (Hz).

Both estimates follow the value from where it starts, ``u_0`` drawn from its own distribution,
to the first excursion above a level u, and take ``P(max < u) = E[exp(-T / t(u_0, u)); u_0 <
u]``. The mean time ``t`` to the excursion puts two bounds in series:

- ``1 / nu(u)``, Rice's mean time between upcrossings of u, which counts every crossing. It is
  the time between excursions for a broad-band signal, but a narrow-band one's slow envelope
  lingers near a level for many cycles (or windows) at a time and crosses it in clumps;
- the mean first passage of the envelope from ``u_0`` to u, the envelope taken as a diffusion
  with the value's own distribution and decorrelation rate. For a lightly damped mode driven by
  a broad-band input the squared envelope is such a diffusion exactly (a Cox-Ingersoll-Ross
  process, the squared modulus of an Ornstein-Uhlenbeck amplitude): from 0 to ``v = u^2 / (2
  sigma^2)`` it takes ``Ein(v) / (2 B_s)``. A broad-band signal's envelope decorrelates within a
  window or a cycle, and the passage adds little to Rice's time.

The running mean square ``y(t) = (1/tau) int_{t-tau}^t a^2`` is followed through the mean square
``e(t)`` of the complex envelope over the same window, which has no carrier. The window's
complex covariance (Hermitian Toeplitz, sampled at 4 points per period of the highest line that
carries more than 1e-9 of the power, at most :data:`WINDOW_POINTS`) gives ``e = sum lambda_k
E_k``, ``E_k`` exponential; its density and distribution come from the saddlepoint
approximation (normalised). Given the level, ``Var(de/dt)`` is taken in proportion to it, with
the mean ``2 (sigma^4 - |R_c(tau)|^2) / tau^2`` (``R_c`` the complex autocorrelation). The
diffusion has ``E[e] = sigma^2``, ``Var(e) = sum lambda^2`` and the integral correlation time
``sigma^4 / (2 B_s Var(e))``. A window shorter than the period of a narrow-band signal sees ``y``
swing about ``e`` with its carrier: the largest ``y`` is ``e`` times ``2 lambda_1^real /
lambda_1^complex`` (1 for a broad-band signal), the largest eigenvalues of the window's real
and complex covariances.

Accuracy against Monte Carlo of Gaussian records with the exact spectra of the paper's model
(with and without a seat, its damping scaled 1 to 100 times), the quarter car and the tractor
chain, 100 s to 8 h, windows of 0.5 to 8 s (``python benches/ride_extremes.py``, table in
``docs/ride.md``): the MTVV within 6.5 % in all 31 cases, the travel peak within 6.2 % wherever
the record holds two envelope correlation times (``B_s T >= 2``) and low below, by 8.4 % at
``B_s T = 1.8`` and 14 % at 0.18, where one record's largest value scatters by 35 % about its
mean. The levels' quadrature adds under 0.2 %.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: The most points the window's covariance is sampled at (4 per period of the highest line
#: below it): 1024 holds a 1 s window to 256 Hz.
WINDOW_POINTS = 1024

#: Points of the level grids the expectations are integrated on.
_LEVELS = 200

#: Spacing (in r.m.s.) of the levels of the largest |x|.
_TRAVEL_STEP = 0.06

#: The window is sampled for the lines below the highest ones that carry this share of the
#: mean square (an interpolated road's images far above its band, say).
_NEGLIGIBLE_POWER = 1e-9


def largest_running_rms(f: FloatArray, p: FloatArray, tau: float, horizon: float, bandwidth: float) -> float:
    """The expected largest running r.m.s. (linear, window ``tau`` s) over ``horizon`` s of a
    Gaussian signal with lines ``f`` (Hz), powers ``p`` and statistical bandwidth ``bandwidth``
    (Hz): see the module's docstring. Never below the signal's r.m.s. ``sqrt(sum p)`` (the
    largest mean square of windows tiling a record is at least the record's); that r.m.s. itself
    for a horizon no longer than the window or a signal without power."""
    mean_square = float(np.sum(p))
    rms = math.sqrt(mean_square)
    if not mean_square > 0.0 or horizon <= tau:
        return rms
    unit = p / mean_square  # the mean square 1: the result scales with sqrt(sum p)
    order = np.argsort(f)
    above = np.cumsum(unit[order][::-1])[::-1]  # the power at and above each line
    f_top = float(f[order][np.flatnonzero(above > _NEGLIGIBLE_POWER)[-1]])
    n = int(min(WINDOW_POINTS, max(16, math.ceil(4.0 * f_top * tau))))
    r_c = _complex_correlation(f, unit, n, tau / n)  # R_c(0) = 1, ..., R_c(tau)
    from scipy import integrate, linalg  # type: ignore[import-untyped, unused-ignore]

    lam_c = np.linalg.eigvalsh(linalg.toeplitz(r_c[:n])) / n  # Hermitian: the first row conj(R_c)
    lam_r = np.linalg.eigvalsh(linalg.toeplitz(r_c[:n].real)) / n
    lam_c = lam_c[lam_c > 1e-14 * float(lam_c[-1])]
    var_e = float(np.sum(lam_c * lam_c))
    var_rate = 2.0 * max(1.0 - abs(complex(r_c[n])) ** 2, 0.0) / (tau * tau)  # Var(de/dt)
    decorrelation = bandwidth * var_e  # 1 / (2 x the integral correlation time) of e
    u, pdf, cdf = _level_distribution(lam_c)
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        rice = np.sqrt(var_rate * u / (2.0 * math.pi)) * pdf
        diffusion = 4.0 * decorrelation * var_e * u  # the squared-envelope diffusion's variance rate
        passage = integrate.cumulative_trapezoid(np.where(pdf > 0.0, 2.0 * cdf / (diffusion * pdf), np.inf), u, initial=0.0)
        inv_rice = 1.0 / rice
    below = _below(np.diff(cdf, prepend=0.0), inv_rice, passage, horizon)
    boost = max(1.0, 2.0 * float(lam_r[-1]) / float(lam_c[-1]))
    largest = _mean_of_largest(np.sqrt(u), below)
    return rms * max(1.0, math.sqrt(boost) * largest)


def largest_magnitude(f: FloatArray, p: FloatArray, horizon: float, bandwidth: float) -> float:
    """The expected largest ``|x|`` over ``horizon`` s of a Gaussian ``x`` with lines ``f`` (Hz),
    powers ``p`` and statistical bandwidth ``bandwidth`` (Hz): with ``sigma^2 = sum p``,
    ``nu0 = sqrt(sum f^2 p / sum p)`` and ``v = u^2 / (2 sigma^2)``, Rice's rate of crossings of
    either sign ``2 nu0 e^-v``, the Rayleigh envelope at the start (``v_0`` exponential) and its
    mean first passage from ``v_0`` to ``v``, ``(Ein(v) - Ein(v_0)) / (2 B_s)``; never below
    ``sigma``. A broad-band signal (``B_s`` to inf) has the Poisson mean that Davenport's ``sigma
    (r + gamma_E / r)``, ``r = sqrt(2 ln(2 nu0 T))``, expands for ``2 nu0 T`` large."""
    mean_square = float(np.sum(p))
    sigma = math.sqrt(mean_square)
    if not mean_square > 0.0:
        return sigma
    nu0 = math.sqrt(float(np.sum(f * f * p)) / mean_square)
    n_cross = 2.0 * nu0 * horizon
    if not n_cross > 1.0:
        return sigma
    top = math.sqrt(2.0 * math.log(n_cross)) + 12.0  # past any level reached
    # levels on a lattice that a longer record extends: the largest value grows with the record
    r: FloatArray = _TRAVEL_STEP * np.arange(1, math.ceil(top / _TRAVEL_STEP) + 1, dtype=np.float64)
    v = 0.5 * r * r
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        inv_rice = 1.0 / (2.0 * nu0 * np.exp(-v))
        passage = _ein(v) / (2.0 * bandwidth) if math.isfinite(bandwidth) else np.zeros_like(v)
    start = np.diff(-np.expm1(-v), prepend=0.0)  # the envelope's level at the start: v exponential
    below = _below(start, inv_rice, passage, horizon)
    return sigma * max(1.0, _mean_of_largest(r, below))


def _complex_correlation(f: FloatArray, p: FloatArray, n: int, step: float) -> NDArray[np.complex128]:
    """``R_c(j step) = sum p_k e^{2 pi i f_k j step}`` for ``j = 0..n``: with ``j = b q + r``, the
    sum over the lines of ``p e^{2 pi i f b q step}`` times ``e^{2 pi i f r step}``, a matrix
    product of two tables of about ``sqrt(n)`` exponentials per line (in chunks of lines)."""
    b = max(1, math.isqrt(n + 1))
    m = n // b + 1  # b m >= n + 1
    out = np.zeros(b * m, dtype=np.complex128)
    chunk = max(1, 4_000_000 // (b + m))
    for lo in range(0, f.size, chunk):
        fk, pk = f[lo : lo + chunk], p[lo : lo + chunk]
        inner = np.exp((2j * math.pi * step) * np.outer(np.arange(b), fk))
        outer = np.exp((2j * math.pi * step * b) * np.outer(np.arange(m), fk)) * pk
        out += (outer @ inner.T).reshape(-1)  # [q, r] -> j = b q + r
    return out[: n + 1]


def _level_distribution(lam: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Levels ``u``, density and distribution of ``e = sum lam_k E_k`` (``E_k`` independent
    exponentials of mean 1): the saddlepoint density ``exp(K - z u) / sqrt(2 pi K'')`` of the
    cumulant function ``K(z) = -sum log(1 - z lam)`` along ``z = (1 - e^-s) / lam_max``, its
    distribution by the trapezoidal rule, both normalised to a total of 1."""
    from scipy import integrate  # type: ignore[import-untyped, unused-ignore]

    top = float(lam[-1])
    s = np.linspace(-14.0, 7.0, _LEVELS)
    z = -np.expm1(-s) / top
    one = 1.0 - np.outer(z, lam)
    log_k = -np.sum(np.log(one), axis=1)
    u = np.sum(lam / one, axis=1)
    k2 = np.sum((lam / one) ** 2, axis=1)
    with np.errstate(under="ignore"):
        pdf = np.exp(log_k - z * u) / np.sqrt(2.0 * math.pi * k2)
    cdf = integrate.cumulative_trapezoid(pdf, u, initial=0.0) + pdf[0] * u[0]  # the part below the first level: e near 0 is rare
    total = float(cdf[-1])
    return u, pdf / total, np.minimum(cdf / total, 1.0)


def _below(start: FloatArray, inv_rice: FloatArray, passage: FloatArray, horizon: float) -> FloatArray:
    """``P(max < u_i)`` over ``horizon`` s on a grid of levels: the value starts between
    ``u_{j-1}`` and ``u_j <= u_i`` with probability ``start[j]`` and then stays below ``u_i``
    with probability ``exp(-T / t)``, ``t = 1 / nu(u_i) + passage[i] - passage_j`` the mean time
    to its first excursion above ``u_i``: Rice's mean time between upcrossings and the
    diffusion's mean first passage from the cell's middle (``passage`` from the lowest level) in
    series."""
    mid = 0.5 * (passage + np.concatenate(([0.0], passage[:-1])))
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        wait = (inv_rice + passage)[:, None] - mid[None, :]  # [i, j]; j > i is not a start below
        stay = np.exp(-horizon / wait)
    stay[~np.isfinite(wait)] = 1.0  # no crossing of a level beyond the tail's reach
    out: FloatArray = np.tril(stay) @ start
    return np.minimum(out, 1.0)


def trapezoid_weights(x: FloatArray) -> FloatArray:
    """The trapezoidal rule's weights on the grid ``x``: ``sum w y = np.trapezoid(y, x)``."""
    w = np.zeros_like(x)
    if x.size > 1:
        h = np.diff(x)
        w[:-1] += 0.5 * h
        w[1:] += 0.5 * h
    return w


def _mean_of_largest(r: FloatArray, below: FloatArray) -> float:
    """``E[max] = int_0^inf P(max > r) dr`` from ``P(max < r)`` on the grid ``r`` (1 below it)."""
    return float(r[0] + np.trapezoid(1.0 - below, r))


def _ein(v: FloatArray) -> FloatArray:
    """``Ein(v) = int_0^v (e^y - 1) / y dy``: its series below 1, ``Ei(v) - ln v - gamma_E``
    above (inf past float64)."""
    from scipy import special  # type: ignore[import-untyped, unused-ignore]

    out = np.empty_like(v)
    small = v < 1.0
    vs = v[small]
    term, total = vs.copy(), vs.copy()
    for k in range(2, 30):  # v^k / (k k!): below 1e-17 of the sum at k = 20 for v < 1
        term = term * vs * (k - 1) / (k * k)
        total += term
    out[small] = total
    with np.errstate(over="ignore"):
        out[~small] = special.expi(v[~small]) - np.log(v[~small]) - np.euler_gamma
    return out
