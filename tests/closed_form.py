"""Closed-form solutions used as oracles by the tests."""

from __future__ import annotations

import math

import numpy as np


def closed_form(m, c, k, t, *, boundary=None, initial=None, velocity=False):
    """Exact solution of m eta'' + c eta' + k eta = 0 (two-point or initial value problem)."""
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
