"""Closed-form solutions used as oracles by the tests."""

from __future__ import annotations

import math

import numpy as np


def closed_form(m, c, k, t, *, boundary=None, initial=None, velocity=False):
    """Exact solution of m eta'' + c eta' + k eta = 0 (two-point or initial value problem).

    Where float64 cannot form it (a basis function under- or overflows over a long horizon, so
    that the 2 x 2 system is singular or a product is inf * 0), it is evaluated in 60-digit
    arithmetic and rounded; values beyond float64 come back as +-inf."""
    try:
        with np.errstate(over="raise", invalid="raise", divide="raise"):
            out = _closed_form_float(m, c, k, t, boundary=boundary, initial=initial, velocity=velocity)
        if np.all(np.isfinite(out)):
            return out
    except (np.linalg.LinAlgError, FloatingPointError):
        pass
    return _closed_form_mp(m, c, k, t, boundary=boundary, initial=initial, velocity=velocity)


def _closed_form_mp(m, c, k, t, *, boundary, initial, velocity):
    import mpmath as mp

    t = np.asarray(t, dtype=float)
    with mp.workdps(60):
        mm, cc, kk = mp.mpf(m), mp.mpf(c), mp.mpf(k)
        a = cc / (2 * mm)
        w2 = kk / mm - a * a
        if abs(float(w2)) < 1e-14 * (k / m):
            f = [lambda x: mp.exp(-a * x), lambda x: x * mp.exp(-a * x)]
            d = [lambda x: -a * mp.exp(-a * x), lambda x: mp.exp(-a * x) * (1 - a * x)]
        elif w2 > 0:
            w = mp.sqrt(w2)
            f = [lambda x: mp.exp(-a * x) * mp.cos(w * x), lambda x: mp.exp(-a * x) * mp.sin(w * x)]
            d = [
                lambda x: mp.exp(-a * x) * (-a * mp.cos(w * x) - w * mp.sin(w * x)),
                lambda x: mp.exp(-a * x) * (-a * mp.sin(w * x) + w * mp.cos(w * x)),
            ]
        else:
            r = mp.sqrt(-w2)
            l1, l2 = -a + r, -a - r
            f = [lambda x: mp.exp(l1 * x), lambda x: mp.exp(l2 * x)]
            d = [lambda x: l1 * mp.exp(l1 * x), lambda x: l2 * mp.exp(l2 * x)]
        s = [mp.mpf(float(v)) - mp.mpf(float(t[0])) for v in t]
        zero = mp.mpf(0)
        if initial is not None:
            (p, q), (u, v) = (f[0](zero), f[1](zero)), (d[0](zero), d[1](zero))
            r0, r1 = mp.mpf(initial[0]), mp.mpf(initial[1])
        else:
            (p, q), (u, v) = (f[0](zero), f[1](zero)), (f[0](s[-1]), f[1](s[-1]))
            r0, r1 = mp.mpf(boundary[0]), mp.mpf(boundary[1])
        # Cramer's rule: mpmath's exponent range is unbounded, so tiny entries are no trouble
        det = p * v - q * u
        ca, cb = (r0 * v - q * r1) / det, (p * r1 - u * r0) / det
        x = np.array([float(ca * f[0](v) + cb * f[1](v)) for v in s])
        if velocity:
            return x, np.array([float(ca * d[0](v) + cb * d[1](v)) for v in s])
        return x


def _closed_form_float(m, c, k, t, *, boundary, initial, velocity):
    t = np.asarray(t, dtype=float)
    t0 = t[0]
    s = t - t0
    a = c / (2 * m)
    w2 = k / m - a * a
    if abs(w2) < 1e-14 * (k / m):
        f1, f2 = np.exp(-a * s), s * np.exp(-a * s)
        d1 = lambda x: -a * np.exp(-a * x)
        d2 = lambda x: np.exp(-a * x) * (1 - a * x)
    elif w2 > 0:
        w = math.sqrt(w2)
        f1, f2 = np.exp(-a * s) * np.cos(w * s), np.exp(-a * s) * np.sin(w * s)
        d1 = lambda x: np.exp(-a * x) * (-a * np.cos(w * x) - w * np.sin(w * x))
        d2 = lambda x: np.exp(-a * x) * (-a * np.sin(w * x) + w * np.cos(w * x))
    else:
        r = math.sqrt(-w2)
        l1, l2 = -a + r, -a - r
        f1, f2 = np.exp(l1 * s), np.exp(l2 * s)
        d1 = lambda x: l1 * np.exp(l1 * x)
        d2 = lambda x: l2 * np.exp(l2 * x)
    if initial is not None:
        x0, v0 = initial
        # f1(0) = 1, f2(0) = 0 except for the overdamped basis.
        mat = np.array([[f1[0], f2[0]], [d1(0.0), d2(0.0)]])
        ca, cb = np.linalg.solve(mat, [x0, v0])
    else:
        xa, xb = boundary
        mat = np.array([[f1[0], f2[0]], [f1[-1], f2[-1]]])
        ca, cb = np.linalg.solve(mat, [xa, xb])
    if velocity:
        return ca * f1 + cb * f2, ca * d1(s) + cb * d2(s)
    return ca * f1 + cb * f2
