"""Judging the continuous problem: resonant two-point problems, the accumulated phase error of
the time elements, and far values met by cancellation.

Pure functions of the problem's figures (mass, damping, stiffness, horizon, mesh); nothing here
solves anything. The solvers call :func:`check_modal`, :func:`check_modal_batch` and
:func:`check_coupled` once before they solve, and :func:`modal_far_sensitivity` /
:func:`coupled_far_sensitivity` after a two-point solve, on the answer's two ends (and its
largest value, where those ends leave the verdict open).

Two-point problems
------------------
``m eta'' + c eta' + k eta = 0`` with ``eta(t1), eta(t2)`` given, ``T = t2 - t1``, damped
frequency ``omega_d = sqrt(k/m - (c/2m)^2)``. The homogeneous solution through ``eta(t1) = 0``
is ``e^{-c s / 2m} sin(omega_d s)``, ``s = t - t1``; it vanishes at ``t2`` iff
``omega_d T / pi`` is an integer, whatever the damping: the continuous problem is then singular.
Relative to the damping envelope the two-point solution is

    eta(s) = [eta(t1) e^{-sigma s} sin(omega_d (T - s)) + eta(t2) e^{sigma (T - s)} sin(omega_d s)] / sin(omega_d T),

so the boundary data are amplified by ``1 / |sin(omega_d T)|`` (:func:`amplification`).
Non-oscillatory modes (``omega_d^2 <= 0``) are never singular.

Far values met by cancellation
------------------------------
The value at ``t2`` comes back to ``t1`` amplified up to ``e^(decay T)`` (``decay`` the slowest
homogeneous solution's rate): the solution with ``eta(t1) = 0``, ``eta(t2) = 1`` grows that
large. An answer of that size is well conditioned (rounding is relative to it). An answer much
smaller met its far value by cancellation, typically a load whose response at ``t2`` is the far
value (a steady state given as ``eta(t2)``). A relative error eps in that response then moves
the answer by eps times ``e^(decay T) |eta(t2)| / max |eta|`` (:func:`far_sensitivity`).

Phase error of the time elements
--------------------------------
The nodal values of degree-p elements obey a two-term recurrence whose roots are
``exp(lambda_h h)``; ``lambda_h`` differs from each root ``lambda`` of ``m lambda^2 + c lambda + k``
by ``c_p lambda (lambda h)^(2p)``, ``c_p = (p!)^2 / (2 (2p)! (2p+1)!)``: 1/24, 1/1440, 1/201600
(measured by fitting the recurrence to ``solve_modal`` nodal values:
``tests/test_error_bounds.py::test_phase_error_constants_match_the_element_recurrence``).
For undamped modes that is the frequency shift ``omega_h = omega (1 - c_p (omega h)^(2p))``.
Damping changes the constant a little; :data:`SAFETY` covers it. Over the horizon the shift
accumulates into the error predicted by :func:`predicted_error`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from . import _core
from ._pieces import in_pieces
from .errors import (
    CoarseMeshWarning,
    IllConditionedWarning,
    SingularSystemError,
    TractorFemError,
    UnstableMeshError,
    warn_at_caller,
)
from .modal import state_matrix_of
from .problem import Lengths

__all__ = [
    "ILL_AMPLIFICATION",
    "NEAR_CRITICAL",
    "ORDER_CONSTANTS",
    "SAFETY",
    "SINGULAR_DATA_ERROR",
    "STABLE_OMEGA_H",
    "TARGET_ERROR",
    "UNSTABLE_GROWTH",
    "WARN_ERROR",
    "Lengths",
    "MeshGrowth",
    "ModeCheck",
    "amplification",
    "check_coupled",
    "check_modal",
    "check_modal_batch",
    "check_mode",
    "condition_message",
    "element_growth",
    "input_error",
    "input_omega_h",
    "mesh_growth",
    "predicted_error",
]

#: ``c_p`` of the eigenvalue error ``c_p lambda (lambda h)^(2p)`` for element degree p.
ORDER_CONSTANTS: dict[int, float] = {
    p: math.factorial(p) ** 2 / (2 * math.factorial(2 * p) * math.factorial(2 * p + 1)) for p in (1, 2, 3)
}
#: Factor on the prediction covering damping and the higher-order terms up to ``omega h = 1``:
#: without it, the largest ratio of measured error (closed form) to prediction over 3000 random
#: problems (degrees 1-3, zeta in [-0.1, 5], omega h in [0.003, 1], omega T up to 2000, random
#: data) with a predicted error below WARN_ERROR was 2.6.
SAFETY = 3.0
#: Weight of the term ``c_p (r h)^(2p)`` for the errors of the roots' coefficients.
BASE = 0.2
#: At critical damping the mean of the two discrete roots is off by 4, 6 and 6.4 times
#: ``c_p |lambda|^(2p+1) h^(2p)`` (degrees 1, 2, 3; fitted recurrence, as for c_p); applied for
#: ``|zeta - 1| < 0.3``, the degree-3 value raised to 16 to cover the same 3000 problems.
NEAR_CRITICAL: dict[int, float] = {1: 4.0, 2: 6.0, 3: 16.0}
#: A predicted relative error above this gives a :class:`CoarseMeshWarning`.
WARN_ERROR = 1e-2
#: The warning names the element count that brings the predicted error under this.
TARGET_ERROR = 1e-3
#: What the :class:`CoarseMeshWarning` of a mesh's predicted error says it comes from: the
#: phase error accumulated over the horizon (with the horizon-independent error of the roots'
#: coefficients, :func:`predicted_error`).
PHASE_DRIFT = "from the accumulated phase error"
#: Amplification ``1/|sin(omega_d T)|`` above this gives an :class:`IllConditionedWarning`.
ILL_AMPLIFICATION = 1e3
#: A two-point problem whose float64 data (relative error eps in omega and T) leave the solution
#: with a relative error above this is singular: ``eps * max(1, omega_d T) * amplification``.
SINGULAR_DATA_ERROR = 1e-3

#: A mode whose discrete equations carry a solution that grows by more than this factor over the
#: mesh, where the motion itself cannot grow (``c, k >= 0``), is refused
#: (:class:`~tractor_fem.errors.UnstableMeshError`): the march would return it (by 1e28 for
#: ``omega h = 3.5`` on 400 undamped linear elements).
UNSTABLE_GROWTH = 2.0

#: Below this ``omega h`` (``omega = sqrt(k / m)``) no element of degree 1 to 3 carries a growing
#: solution at any damping ``c >= 0``: the first band of growth starts at 3.142 (degree 3,
#: undamped; degree 2 at 3.162, degree 1 at sqrt(12) = 3.464; ``benches/stability_bands.py``).
#: Elements of explicit ``nodes`` below it are not examined.
STABLE_OMEGA_H = 3.1

#: Relative width of the bins in which the lengths of explicit ``nodes`` past
#: :data:`STABLE_OMEGA_H` share one growth figure (at the bin's longest length); the narrowest
#: band of growth (3.142 to 3.160, degree 3) spans about five.
_LENGTH_BIN = 1e-3

_EPS = float(np.finfo(float).eps)


@dataclass(frozen=True)
class ModeCheck:
    """What :func:`check_mode` found for one mode on one mesh.

    ``predicted_error``: relative error (of max|eta|) expected from the mesh;
    ``elements_needed``: uniform elements for ``predicted_error <= TARGET_ERROR``;
    ``half_periods``: ``omega_d T / pi`` (NaN if not oscillatory); ``nearest``: the nearest
    integer; ``distance``: ``|omega_d T - nearest pi|`` (rad); ``amplification``:
    ``1/|sin(omega_d T)|`` for two-point problems (1 otherwise); ``phase_error``: the mesh's
    phase error accumulated over T (rad); ``data_error``: relative error left by rounding the
    data to float64. ``growth_per_element``: the largest factor per element of the elements'
    fastest solution (:func:`element_growth`); ``growth``: that solution's growth over the
    mesh; ``growing_elements``: how many elements have a factor above 1 (``-1``: every one, a
    uniform mesh); ``split_nodes``: explicit nodes only, the nodes to add inside the elements
    past :data:`STABLE_OMEGA_H` to bring each to ``omega h <= 1``.
    """

    predicted_error: float
    elements_needed: int
    half_periods: float
    nearest: int
    distance: float
    amplification: float
    phase_error: float
    data_error: float
    kind: str
    growth_per_element: float = 1.0
    growth: float = 1.0
    omega_h: float = 0.0
    elements: int = 0
    order: int = 1
    growing_elements: int = -1
    split_nodes: int = 0

    @property
    def unstable(self) -> bool:
        """The elements carry a solution that grows by more than :data:`UNSTABLE_GROWTH` over
        the mesh where the motion cannot grow."""
        return self.growth > UNSTABLE_GROWTH

    @property
    def singular(self) -> bool:
        return self.kind == "boundary" and self.data_error > SINGULAR_DATA_ERROR

    @property
    def ill_conditioned(self) -> bool:
        return self.kind == "boundary" and self.amplification > ILL_AMPLIFICATION

    @property
    def coarse(self) -> bool:
        return self.predicted_error > WARN_ERROR


def _roots(m: float, c: float, k: float) -> tuple[complex, complex]:
    """Roots of ``m lambda^2 + c lambda + k`` (1/s)."""
    a = c / (2.0 * m)
    disc = a * a - k / m
    if disc < 0.0:
        w = math.sqrt(-disc)
        return complex(-a, w), complex(-a, -w)
    r = math.sqrt(disc)
    # Stable form for the small root.
    big = -a - math.copysign(r, a) if a != 0.0 else r
    small = (k / m) / big if big != 0.0 else 0.0
    return complex(big), complex(small)


def fastest_rate(m: float, c: float, k: float) -> float:
    """The fastest time scale (1/s) of the modal equation: oscillation or decay."""
    # In rates (1/s), not in c^2 - 4 m k: the products overflow for masses near 1e300 kg.
    a, w2 = abs(float(c)) / (2.0 * float(m)), float(k) / float(m)
    disc = a * a - w2
    if disc <= 0.0:
        return math.sqrt(max(w2, 0.0)) if disc < 0 else a
    return a + math.sqrt(disc)


def element_growth(m: float, c: float, k: float, h: float, order: int) -> float:
    """The factor per element by which the time elements of degree ``order`` and length ``h``
    carry the fastest solution of one mode's homogeneous equations: the largest ``|z|`` of the
    roots of ``S z^2 + D z + A = 0``, the rows ``A eta_{i-1} + D eta_i + S eta_{i+1}`` of a
    uniform mesh (from :func:`~tractor_fem.element_matrix`, the interior nodes condensed). The
    exact motion has ``exp(Re(lambda) h) <= 1`` for ``c, k >= 0``; linear elements agree for
    ``omega h < sqrt(12)`` (``omega = sqrt(k / m)``, at any damping: an overdamped mode's fast
    root tends to -1, beyond -1 past that limit) and give a root below -1 beyond it. Undamped,
    degree 2 has growing solutions for ``omega h`` in 3.162-3.462 (up to 1.13 per element) and
    from 7.747; degree 3 in 3.142-3.160 (1.01), 6.482-7.745 (1.457) and from 13.045; damping
    narrows the bands (``zeta = 0.01`` closes degree 3's lowest, 0.05 degree 2's). The figures
    are ``python benches/stability_bands.py``.
    The element matrix is taken divided by ``m / h`` (entries ``1``, ``c h / m``, ``k h^2 / m``),
    so any scale of the model is exact; ``inf`` where those overflow."""
    c_h, k_h = c * h / m, k * h * h / m
    if not (math.isfinite(c_h) and math.isfinite(k_h)):
        return math.inf
    e = _core.element_matrix(mass=1.0, damping=c_h, omega2=k_h, h=1.0, order=order)
    lower, upper, diag = e[1][0], e[0][1], e[1][1] + e[0][0]
    scale = max(abs(lower), abs(upper), abs(diag))
    lower, upper, diag = lower / scale, upper / scale, diag / scale
    disc = diag * diag - 4.0 * upper * lower
    if disc < 0.0:  # a complex pair: |z|^2 = z z* = A / S
        return math.sqrt(lower / upper)
    q = -0.5 * (diag + math.copysign(math.sqrt(disc), diag))
    if q == 0.0:
        return 0.0
    return max(abs(q / upper), abs(lower / q))


def _damped_frequency(m: float, c: float, k: float) -> float:
    """``omega_d`` (rad/s), 0 for non-oscillatory modes."""
    a = c / (2.0 * m)
    wd2 = k / m - a * a  # a * a: inf for extreme models, where ** raises OverflowError
    return math.sqrt(wd2) if wd2 > 0.0 else 0.0


def _reach(decay: float, span: float) -> float:
    """``max_{0 <= t <= T} t e^{-decay t}`` bounded by T: how long an error in a root that
    decays at ``decay`` (1/s) accumulates before the root's own decay hides it (s)."""
    if decay * span <= 1.0:
        return span
    return 1.0 / (math.e * decay)


def amplification(omega_d: float, span: float) -> float:
    """``1/|sin(omega_d T)|``: how much a two-point problem amplifies its boundary data
    (relative to the damping envelope); inf at ``omega_d T = k pi``."""
    if omega_d <= 0.0:
        return 1.0
    d = abs(math.remainder(omega_d * span, math.pi))
    s = math.sin(d)
    return math.inf if s == 0.0 else 1.0 / s


def _pow(x: float, p: int) -> float:
    """``x ** p`` of a non-negative ``x``, ``inf`` where it is beyond float64 (Python's float
    power raises there)."""
    try:
        return x**p
    except OverflowError:
        return math.inf


def input_error(omega_h: float, order: int) -> float:
    """Predicted relative error of the response to an input component of angular frequency
    ``omega`` (a harmonic of a road: :attr:`~tractor_fem.road.Profile.content`) on elements of degree
    ``order`` and length ``h``, ``omega_h = omega h``: ``SAFETY c (omega h)^(2p)`` with ``c`` the
    error constant of the roots of a mode at that frequency, ``c_p``, except for degree 1, whose
    velocities carry ``(omega h)^2 / 6 = 4 c_1 (omega h)^2`` of a harmonic (``1 - sin(omega h) /
    (omega h)``: a difference of nodes). ``SAFETY`` covers the share of the model's own modes and
    the higher-order terms, as in :func:`predicted_error`; ``tests/test_road.py`` measures x and v
    within it for the paper's model, the quarter car and the tractor chain. It does not depend on
    the horizon: the phase of a forced response is the input's, not carried from element to
    element."""
    return SAFETY * _input_constant(order) * _pow(omega_h, 2 * order)


def input_omega_h(error: float, order: int) -> float:
    """The ``omega h`` at which :func:`input_error` is ``error``."""
    return float((error / (SAFETY * _input_constant(order))) ** (1.0 / (2 * order)))


def _input_constant(order: int) -> float:
    return 4.0 * ORDER_CONSTANTS[1] if order == 1 else ORDER_CONSTANTS[order]


def predicted_error(m: float, c: float, k: float, span: float, h: float, order: int, kind: str) -> float:
    """Predicted relative error (of max|eta|) of degree-``order`` elements of length ``h`` (s)
    over a horizon ``span`` (s).

    Each root ``lambda`` is off by ``|dlambda| = S c_p |lambda|^(2p+1) h^(2p)``; that error grows
    in time until the root's own decay hides it (:func:`_reach`). In a two-point problem the
    slowest root is pinned at ``t2``, so its error acts over the whole horizon, and an
    oscillatory pair's over the whole horizon times ``1 + |cot(omega_d T)|`` (the sensitivity of
    ``sin(omega_d s) / sin(omega_d T)`` to ``omega_d``). Nearly equal roots (near critical
    damping) are split by the mesh: the discriminant of the discrete roots moves by
    ``delta = 2 c_p w^2 (w h)^(2p)``, ``w = sqrt(k/m)`` (measured at zeta = 1 for p = 1, 2, 3),
    which changes ``t e^{lambda t}``-like solutions by ``min(delta t^2 / 6, delta t / (2 gap))``
    (gap: half the distance of the roots); the larger of this and the slow root's error counts. The coefficients of
    the roots carry ``BASE S c_p (r h)^(2p)`` (r the fastest rate). ``S`` is :data:`SAFETY`; the root errors are
    multiplied by :data:`NEAR_CRITICAL` near critical damping."""
    cp = SAFETY * ORDER_CONSTANTS[order]
    p2 = 2 * order
    slow, fast = sorted(_roots(m, c, k), key=lambda z: -z.real)
    rate = max(abs(slow), abs(fast))
    total = BASE * cp * _pow(rate * h, p2)
    w = math.sqrt(abs(k / m))
    near = NEAR_CRITICAL[order] if k > 0.0 and abs(c / (2.0 * m * w) - 1.0) < 0.3 else 1.0
    d_slow = near * cp * _pow(abs(slow), p2 + 1) * _pow(h, p2)
    d_fast = near * cp * _pow(abs(fast), p2 + 1) * _pow(h, p2)
    delta = 2.0 * cp * w * w * _pow(w * h, p2)
    gap = 0.5 * abs(slow - fast)
    decay = -slow.real
    wd = _damped_frequency(m, c, k)
    if wd > 0.0:
        d_fast = 0.0  # one error for the conjugate pair

    def split(reach: float) -> float:
        return min(delta * reach * reach / 6.0, delta * reach / (2.0 * gap)) if gap > 0.0 else delta * reach * reach / 6.0

    if kind == "initial":
        r_slow = _reach(decay, span)
        return total + max(d_slow * r_slow, split(r_slow)) + d_fast * _reach(-fast.real, span)
    if wd > 0.0:
        amp = amplification(wd, span)
        cot = math.sqrt(max(amp * amp - 1.0, 0.0)) if math.isfinite(amp) else math.inf
        return total + max(d_slow * span, split(span)) * (1.0 + cot)
    return total + max(d_slow * span, split(span)) + d_fast * _reach(-fast.real, span)


@dataclass(frozen=True)
class MeshGrowth:
    """What :func:`mesh_growth` found: ``factor`` the largest factor per element, ``growth`` over
    the mesh, ``growing`` elements with a factor above 1, ``length`` (s) the element with the
    largest factor, ``split`` the nodes to add inside the elements past
    :data:`STABLE_OMEGA_H` to bring every one to ``omega h <= 1``."""

    factor: float = 1.0
    growth: float = 1.0
    growing: int = 0
    length: float = 0.0
    split: int = 0


def mesh_growth(m: float, c: float, k: float, lengths: Lengths, order: int) -> MeshGrowth:
    """One mode's fastest discrete solution on elements of the given lengths. Each element
    past :data:`STABLE_OMEGA_H` carries it by its own :func:`element_growth`; the growth is the
    product of the factors above 1 but the largest (one element alone has no recurrence, as
    the uniform mesh's ``n - 1`` interior rows count). Measured on ``omega = 1``, 1000 elements
    of 0.01 s followed by m elements of ``omega h = 3.6`` (degree 1): max|eta| 6.6, 781 and
    1.05e7 for m = 5, 20 and 50, against 3.6, 412 and 5.5e6 from this figure; one 4 s element
    gives 1.59 and is not refused."""
    none = MeshGrowth(length=lengths.longest)
    if k <= 0.0 or c < 0.0:
        return none
    w = math.sqrt(k / m)
    if not w * lengths.longest > STABLE_OMEGA_H:
        return none
    tail = lengths.above(STABLE_OMEGA_H / w)
    bins = np.floor(np.log(tail) / _LENGTH_BIN)
    last = np.flatnonzero(np.r_[bins[1:] != bins[:-1], True])  # the longest length of each bin
    counts = np.diff(np.r_[-1, last])
    factors = np.array([element_growth(m, c, k, float(h), order) for h in tail[last]])
    # an undamped element's roots lie on the unit circle: 1 + 1e-16, not growth
    logs = np.log(np.where(factors > 1.0 + 1e-9, factors, 1.0))
    top = int(np.argmax(logs))
    if logs[top] <= 0.0:
        return none
    total = float(np.dot(counts, logs)) - float(logs[top])
    split = float(np.sum(np.ceil(w * tail) - 1.0))
    return MeshGrowth(
        float(factors[top]), math.exp(min(total, 700.0)), int(counts[logs > 0.0].sum()), float(tail[last][top]),
        int(min(split, 2.0**62)),
    )  # fmt: skip


def check_mode(
    m: float, c: float, k: float, t1: float, t2: float, h: float, order: int, kind: str, n: int, lengths: Lengths | None = None
) -> ModeCheck:
    """Diagnose one modal equation on ``n`` elements of length at most ``h`` (s): equal ones,
    or the ``lengths`` of explicit nodes."""
    span = t2 - t1
    err = predicted_error(m, c, k, span, h, order, kind)
    if err > TARGET_ERROR and math.isfinite(err):
        need = math.ceil(n * (err / TARGET_ERROR) ** (1.0 / (2 * order)))
    else:
        need = n if math.isfinite(err) else -1
    wd = _damped_frequency(m, c, k)
    if wd > 0.0 and math.isfinite(wd * span):
        half = wd * span / math.pi
        nearest = round(half)
        dist = abs(math.remainder(wd * span, math.pi))
        phase = ORDER_CONSTANTS[order] * wd * _pow(math.sqrt(abs(k / m)) * h, 2 * order) * span
    else:
        half, nearest, dist, phase = math.nan, 0, math.nan, 0.0
    amp = amplification(wd, span) if kind == "boundary" else 1.0
    data_err = _EPS * max(1.0, wd * span) * amp
    rho, growth, growing, split = 1.0, 1.0, -1, 0
    # The march carries the spurious root (initial values: 1e28 at omega h = 3.5 on 400 linear
    # elements; end values 1 and 0.5: 3.5e14 there, 2.8e87 at omega h = 4)
    if c >= 0.0 and k >= 0.0:  # a motion that cannot grow: no root of the elements may
        if lengths is not None:
            found = mesh_growth(m, c, k, lengths, order)
            rho, growth, growing, h, split = found.factor, found.growth, found.growing, found.length, found.split
        else:
            rho = element_growth(m, c, k, h, order)
            # the interior rows: n - 1 steps of the recurrence (one element has none)
            growth = math.exp(min((n - 1) * math.log(rho), 700.0)) if rho > 1.0 else 1.0
    omega_h = math.sqrt(max(k / m, 0.0)) * h  # of the undamped motion (explicit nodes: the fastest-growing element)
    return ModeCheck(err, need, half, nearest, dist, amp, phase, data_err, kind, rho, growth, omega_h, n, order, growing, split)


def _resonance_figures(chk: ModeCheck) -> str:
    return (
        f"omega_d*(t2-t1)/pi = {chk.half_periods:.12g} (nearest integer {chk.nearest}, distance of omega_d*(t2-t1) "
        f"from {chk.nearest}*pi {chk.distance:.3g} rad), amplification 1/|sin(omega_d*(t2-t1))| = {chk.amplification:.3g}, "
        f"mesh phase error {chk.phase_error:.3g} rad over the horizon"
    )


def _messages(
    chk: ModeCheck, label: str, error_label: str | None = None
) -> tuple[TractorFemError | None, list[tuple[type[Warning], str]]]:
    out: list[tuple[type[Warning], str]] = []
    if chk.unstable:
        over = f"{chk.growth:.3g}" if chk.growth < 1e300 else "beyond 1e300"
        head = f"{label if error_label is None else error_label}mesh too coarse to be stable for the mode: "
        if chk.growing_elements < 0:
            needed = math.ceil(chk.elements * max(chk.omega_h, 1.0)) if chk.elements * chk.omega_h < 1e18 else None
            text = (
                f"elements of degree {chk.order} at omega h = {chk.omega_h:.3g} (sqrt(k / m) h) carry a solution that grows "
                f"by {chk.growth_per_element:.3g} per element ({over} over the {chk.elements} elements) where the motion "
                "cannot grow; use more elements (n_elements, or a finer nodes=)"
                + ("" if needed is None else f": about {needed} bring omega h to 1")
            )
        else:
            text = (
                f"{chk.growing_elements} of the {chk.elements} elements of degree {chk.order} (the fastest-growing at "
                f"omega h = {chk.omega_h:.3g}, sqrt(k / m) h) carry a solution that grows by up to "
                f"{chk.growth_per_element:.3g} per element ({over} across them) where the motion cannot grow; split the "
                f"elements of nodes= past omega h = {STABLE_OMEGA_H}: about {chk.split_nodes} more nodes inside them bring "
                "each to omega h <= 1"
            )
        return UnstableMeshError(head + text), out
    if chk.singular:
        return (
            SingularSystemError(
                f"{label if error_label is None else error_label}two-point problem singular: {_resonance_figures(chk)}; the horizon is a multiple of half the damped "  # noqa: E501
                "period, so the boundary values do not determine the solution"
            ),
            out,
        )
    if chk.ill_conditioned:
        out.append(
            (IllConditionedWarning, f"{label}two-point problem nearly singular (continuous problem): {_resonance_figures(chk)}")
        )
    if chk.coarse and not in_pieces():  # a piece of a longer problem: its caller judges the whole horizon
        why = ""
        if chk.kind == "boundary" and chk.phase_error > 0.1 * chk.distance:
            why = (
                f"; the mesh phase error over the horizon ({chk.phase_error:.3g} rad) is comparable to the distance of "
                f"omega_d*(t2-t1) from {chk.nearest}*pi ({chk.distance:.3g} rad)"
            )
        need = f"about {chk.elements_needed} elements bring it under {TARGET_ERROR:g}" if chk.elements_needed > 0 else "refine"
        shown = min(chk.predicted_error, 2.0) if chk.kind == "initial" else chk.predicted_error
        text = f"{label}mesh too coarse for the horizon: predicted relative error {shown:.3g} {PHASE_DRIFT}{why}; {need}"
        out.append((CoarseMeshWarning, text))
    return None, out


def check_modal(
    m: float,
    c: float,
    k: float,
    t1: float,
    t2: float,
    n: int,
    h: float,
    order: int,
    kind: str,
    *,
    label: str = "",
    warn: bool = True,
    lengths: Lengths | None = None,
) -> tuple[str, ...]:
    """Warn about (or raise :class:`SingularSystemError` for) one modal problem before it is
    solved; returns the warning texts for the result's ``warnings`` (``warn=False``: returned
    only). ``lengths``: those of explicit nodes (``h`` their longest)."""
    err, out = _messages(check_mode(m, c, k, t1, t2, h, order, kind, n, lengths), label)
    if err is not None:
        raise err
    if warn:
        for cat, msg in out:
            warn_at_caller(msg, cat)
    return tuple(msg for _, msg in out)


def check_modal_batch(
    m: NDArray[np.float64],
    c: NDArray[np.float64],
    k: NDArray[np.float64],
    t1: float,
    t2: float,
    n: int,
    h: float,
    order: int,
    kind: str,
    lengths: Lengths | None = None,
) -> list[tuple[TractorFemError | None, list[tuple[type[Warning], str]]]]:
    """:func:`check_modal` per system, nothing issued: for each system the error that refuses
    it (``None`` if it is well posed) and its ``(category, message)`` warnings, for the caller
    to route to that system."""
    return [
        _messages(check_mode(float(m[i]), float(c[i]), float(k[i]), t1, t2, h, order, kind, n, lengths), "")
        for i in range(k.size)
    ]


def unstable_mode(
    mass: NDArray[np.float64], damping: NDArray[np.float64], stiffness: NDArray[np.float64], h: float, order: int, n: int
) -> ModeCheck | None:
    """The check (:func:`check_mode`) of the eigenvalue pair of the coupled equations with the
    largest ``omega h`` among those that ``n`` elements of length ``h`` and degree ``order``
    cannot march stably (:attr:`ModeCheck.unstable`), or None: for callers that choose the
    mesh themselves and name their own argument (``elements_per_second``)."""
    found = [
        chk
        for c, k in _coupled_modes(mass, damping, stiffness)
        if (chk := check_mode(1.0, c, k, 0.0, n * h, h, order, "initial", n)).unstable
    ]
    return max(found, key=lambda chk: chk.omega_h, default=None)


#: Condition number of M past which :func:`_state_roots` takes the roots from the pencil of M,
#: B and K instead of the state matrix (``tests/test_reliability.py`` keeps a model of masses
#: 1 and 1e12 accurate on the state matrix).
_MASS_CONDITION = 1e12


def _state_roots(
    mass: NDArray[np.float64], damping: NDArray[np.float64], stiffness: NDArray[np.float64]
) -> NDArray[np.complex128]:
    """The roots of ``det(s^2 M + s B + K) = 0``: the eigenvalues of the state matrix, or for
    masses of a condition number beyond :data:`_MASS_CONDITION`, those of the pencil
    ``([[0, I], [-K, -B]], [[I, 0], [0, M]])`` (QZ), the three matrices divided by ``max|M|``
    (the same roots). The pencil's entries are those of M, B and K, so the slow roots keep their
    digits however light a coordinate is; the state matrix ``M^-1 [K B]`` of a 1e-20 kg
    coordinate beside 1 kg (B = 0.1 I) lost them all (its root -19.97 came out as 0, and the
    mesh checks passed a solve whose x grew from 0.05 to 98 m). A root beyond the pencil's
    rounding (a coordinate lighter than about 1e-16 of the largest mass, with damping or
    stiffness on it) is refused by name."""
    import scipy.linalg  # type: ignore[import-untyped, unused-ignore]

    unit = float(np.max(np.abs(mass)))
    masses = np.linalg.eigvalsh(mass / unit)  # scaled: a model of 1e300 kg overflows inside eigvalsh
    if not masses[-1] > _MASS_CONDITION * masses[0]:
        return np.asarray(np.linalg.eigvals(state_matrix_of(mass, damping, stiffness)), dtype=np.complex128)
    n = mass.shape[0]
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = -stiffness / unit
    a[n:, n:] = -damping / unit
    e = np.eye(2 * n)
    e[n:, n:] = mass / unit
    lam = np.asarray(scipy.linalg.eigvals(a, e), dtype=np.complex128)
    if not np.all(np.isfinite(lam)):
        raise ValueError(
            "mass: a coordinate is too light beside the others for float64: a root of the equations of motion "
            f"(about its damping or stiffness over its mass) is beyond rounding (masses from {float(np.min(np.diag(mass))):.3g} "
            f"to {float(np.max(np.diag(mass))):.3g} kg); model it as massless, or give it a mass within about 1e15 of the largest"
        )
    return lam


def fastest_coupled_rate(mass: NDArray[np.float64], damping: NDArray[np.float64], stiffness: NDArray[np.float64]) -> float:
    """The largest ``|s|`` (1/s) of the roots of ``det(s^2 M + s B + K) = 0``
    (:func:`_state_roots`): the coupled equations' :func:`fastest_rate`."""
    lam = _state_roots(mass, damping, stiffness)
    return float(np.max(np.abs(lam))) if lam.size else 0.0


def _coupled_modes(
    mass: NDArray[np.float64], damping: NDArray[np.float64], stiffness: NDArray[np.float64]
) -> list[tuple[float, float]]:
    """``(c, k)`` of a unit-mass scalar equation per eigenvalue pair of the state matrix: a
    complex pair ``lambda, conj(lambda)`` gives ``c = -2 Re lambda``, ``k = |lambda|^2``; real
    eigenvalues are paired in order of size (each pair has those two roots)."""
    lam = _state_roots(mass, damping, stiffness)
    scale = max(float(np.max(np.abs(lam))), np.finfo(float).tiny) if lam.size else 1.0
    cplx = sorted((z for z in lam if z.imag > 1e-12 * max(abs(z), 1e-300 * scale)), key=lambda z: abs(z))
    real = sorted((float(z.real) for z in lam if abs(z.imag) <= 1e-12 * max(abs(z), 1e-300 * scale)), key=abs)
    modes = [(-2.0 * float(z.real) if abs(z.real) > 1e-12 * abs(z) else 0.0, float(abs(z) ** 2)) for z in cplx]
    for i in range(0, len(real) - 1, 2):
        r1, r2 = real[i], real[i + 1]
        modes.append((-(r1 + r2), r1 * r2))
    if len(real) % 2:
        r = real[-1]
        modes.append((-r, 0.0))
    return modes


#: Secant steps and the largest size of model for which :func:`coupled_singular_horizon` looks
#: for the coupled two-point problem's singular horizon.
_HORIZON_STEPS = 12
_HORIZON_MAX_DOF = 64


def _transition_block_det(state: NDArray[np.float64]) -> Callable[[float], tuple[float, float]] | None:
    """``T -> (sign, log |det P12(T)|)``, ``P12`` the block of ``expm(A T)`` that takes the start velocity to
    the end displacement, from one eigendecomposition of ``A`` (``V e^{Lambda T} V^-1``); None
    for a model larger than :data:`_HORIZON_MAX_DOF` or a defective ``A``."""
    d = state.shape[0] // 2
    if d > _HORIZON_MAX_DOF:
        return None
    lam, vec = np.linalg.eig(state)
    if not np.linalg.cond(vec) < 1e8:  # nearly defective (repeated roots): no reliable basis
        return None
    left, right = vec[:d], np.linalg.inv(vec)[:, d:]

    def det(t: float) -> tuple[float, float]:
        sign, log_abs = np.linalg.slogdet(((left * np.exp(lam * t)) @ right).real)
        return float(sign), float(log_abs)

    return det


def coupled_singular_horizon(det: Callable[[float], tuple[float, float]], guess: float, window: float) -> float | None:
    """The horizon ``T`` nearest ``guess`` (s) at which the coupled two-point problem is singular:
    a zero of ``det`` (:func:`_transition_block_det`). With proportional damping that is
    ``k pi / omega_d`` of a mode; otherwise it moves off it. Secant steps from ``guess`` on the
    determinant relative to its size at ``guess`` (so that long horizons, whose determinant
    leaves float64's range, are judged too); None if they leave ``guess +/- window`` or do not
    settle (the caller then keeps ``guess``)."""
    sign, ref = det(guess)
    if not math.isfinite(ref):
        return guess if sign == 0.0 else None

    def f(t: float) -> float:
        sg, log_abs = det(t)
        return sg * math.exp(min(log_abs - ref, 700.0)) if math.isfinite(log_abs) else 0.0

    a, b = guess, guess * (1.0 + 1e-7)
    fa, fb = sign, f(b)
    for _ in range(_HORIZON_STEPS):
        if fb == fa:
            return b if fb == 0.0 else None
        a, b, fa = b, b - fb * (b - a) / (fb - fa), fb
        if not (math.isfinite(b) and abs(b - guess) <= window):
            return None
        if abs(b - a) <= 4.0 * _EPS * abs(b):
            return b
        fb = f(b)
    return None


def _singular_horizon_near_span(
    det: Callable[[float], tuple[float, float]] | None, span: float, labelled: Sequence[tuple[str, float, float]]
) -> tuple[float, str] | None:
    """The singular horizon nearest the problem's own ``span`` (secant steps from it), and the
    label of the eigenvalue pair it is taken as: the one whose nearest ``k pi / omega_d`` lies
    within a quarter of its period of it, closest in those units. Strong damping can move the
    zero of ``det P12`` further from every ``k pi / omega_d`` than the steps from there reach
    (the quarter car's at 0.30100 s, 0.0107 s from ``7 pi / omega_d`` of its wheel hop), and
    the horizon just past it gave no warning, 1.7 % off at 1e-6 s from it."""
    if det is None:
        return None
    pairs = [(name, _damped_frequency(1.0, c, k)) for name, c, k in labelled]
    pairs = [(name, wd) for name, wd in pairs if wd > 0.0 and math.isfinite(wd * span) and round(wd * span / math.pi) >= 1]
    if not pairs:
        return None
    found = coupled_singular_horizon(det, span, max(0.25 * math.pi / wd for _, wd in pairs))
    if found is None:
        return None
    owner = min(pairs, key=lambda p: abs(found - round(p[1] * found / math.pi) * math.pi / p[1]) * p[1] / math.pi)
    name, wd = owner
    k = round(wd * found / math.pi)
    return (found, name) if k >= 1 and abs(found - k * math.pi / wd) <= 0.25 * math.pi / wd else None


def check_coupled(
    mass: NDArray[np.float64],
    damping: NDArray[np.float64],
    stiffness: NDArray[np.float64],
    t1: float,
    t2: float,
    n: int,
    kind: str,
    *,
    coarse_mesh: float = 1.0,
    warn: bool = True,
    order: int = 1,
    lengths: Lengths | None = None,
) -> tuple[str, ...]:
    """:func:`check_modal` for the coupled equations on ``n`` elements of degree ``order``
    (equal ones, or the ``lengths`` of explicit nodes), one check per eigenvalue pair of the
    state matrix (labelled by its frequency); also the ``rate * h`` check of the modal path."""
    h = (t2 - t1) / n if lengths is None else lengths.longest
    texts: list[str] = []
    span = t2 - t1
    det = _transition_block_det(state_matrix_of(mass, damping, stiffness)) if kind == "boundary" else None
    labelled = coupled_mode_labels(mass, damping, stiffness)
    near_span = _singular_horizon_near_span(det, span, labelled)
    for name, c, k in labelled:
        rate = max(abs(z) for z in _roots(1.0, c, k))
        wd = _damped_frequency(1.0, c, k)
        label = f"{name}: "
        # A two-point problem is singular where det P12(T) = 0; off k pi / omega_d when the
        # damping couples the modes. The pair's figures are measured from that horizon.
        end = t2
        nearest = round(wd * span / math.pi) if wd > 0.0 and math.isfinite(wd * span) else 0
        if det is not None and nearest >= 1:
            guess = nearest * math.pi / wd
            found = coupled_singular_horizon(det, guess, 0.25 * math.pi / wd)
            # the zero nearest the problem's own horizon, where it is this pair's: the steps from
            # k pi / omega_d may settle on another zero (two pairs on one at 0.428 s of
            # tractor_chain, the one at 0.43502 s missed: 6e-4 off at 4e-7 s from it, silent)
            if near_span is not None and near_span[1] == name and (found is None or abs(near_span[0] - span) < abs(found - span)):
                found = near_span[0]
            if found is not None and abs(found - guess) > 4.0 * _EPS * guess:
                end = t2 - (found - guess)
                label = (
                    f"{label[:-2]} (the coupled two-point problem is singular at t2 - t1 = {found:.12g} s, "
                    f"not at {nearest} pi / omega_d; figures from there): "
                )
        if rate * h > coarse_mesh:
            msg = (
                f"{label}mesh too coarse for the mode: fastest rate * h = {rate * h:.3g} > {coarse_mesh} "
                f"(rate {rate:.4g} 1/s, h {h:.3g} s); use more elements"
            )
            if warn:
                warn_at_caller(msg, CoarseMeshWarning)
            texts.append(msg)
        texts.extend(check_modal(1.0, c, k, t1, end, n, h, order, kind, label=label, warn=warn, lengths=lengths))
    return tuple(texts)


def phase_drift(modes: Sequence[tuple[str, float, float]], span: float, rate: float, order: int) -> list[tuple[str, ModeCheck]]:
    """The modes ``(label, c, k)`` (unit-mass equations) whose phase error, accumulated over an
    initial value problem of ``span`` s on uniform elements of degree ``order``, ``rate`` of
    them per second, is past :data:`WARN_ERROR`: the :class:`CoarseMeshWarning` that
    :func:`check_modal` gives for the accumulated phase error, judged for the whole horizon of
    a problem solved in pieces (its verdict depends on the horizon: over a mode's lifetime
    ``1 / (zeta omega)`` the error grows as ``(omega h)^(2p)`` times the time, and a piece
    shorter than the lifetime sees only part of it)."""
    n = max(1, round(span * rate))
    found = []
    for label, c, k in modes:
        chk = check_mode(1.0, c, k, 0.0, span, 1.0 / rate, order, "initial", n)
        if chk.coarse and not chk.unstable:
            found.append((label, chk))
    return found


def coupled_mode_labels(
    mass: NDArray[np.float64], damping: NDArray[np.float64], stiffness: NDArray[np.float64]
) -> list[tuple[str, float, float]]:
    """``(label, c, k)`` of every eigenvalue pair of the coupled equations, labelled as
    :func:`check_coupled` labels them."""
    out = []
    for c, k in _coupled_modes(mass, damping, stiffness):
        wd = _damped_frequency(1.0, c, k)
        roots = _roots(1.0, c, k)
        if wd > 0.0:
            label = f"eigenvalues {-c / 2:.4g} +/- {wd:.4g}i 1/s"
        else:
            label = f"eigenvalues {roots[0].real:.4g}, {roots[1].real:.4g} 1/s"
        out.append((label, c, k))
    return out


#: Condition estimate of the coupled shooting's reduced system (Delta in the units of x) above
#: which its answer gets an :class:`IllConditionedWarning`. Well-posed problems measure 1e1-1e5;
#: measured errors ran 0.001 to 0.1 of eps times the estimate (benches/coupled_long_horizon.py),
#: so 1e8 warns before the relative error passes ~2e-9. The solve refuses at eps times it >= 10.
COUPLED_ILL_CONDITIONED = 1e8


def coupled_condition_message(cond: float) -> str | None:
    """The text of the :class:`IllConditionedWarning` for a coupled two-point solve whose
    reduced system has condition estimate ``cond`` (NaN: not a shooting solve, no warning)."""
    if not cond > COUPLED_ILL_CONDITIONED:
        return None
    return (
        f"two-point problem of the coupled model ill conditioned on this horizon: condition estimate {cond:.3g} > "
        f"{COUPLED_ILL_CONDITIONED:g} (relative error up to ~{_EPS * cond:.1g}); the value at t2 reaches the "
        "fastest-decaying modes only through exponentially small factors: a shorter horizon, an initial value problem "
        "or a modal decoupling avoids it"
    )


#: ``far_sensitivity`` above this gives an :class:`IllConditionedWarning`: rounding (relative
#: eps) in what the far condition balances, amplified that much, relative to the answer.
FAR_SENSITIVITY = 1e6


def slowest_decay(m: float, c: float, k: float) -> float:
    """Decay rate (1/s) of the slowest homogeneous solution of ``m x'' + c x' + k x = 0``,
    forward in time (negative where a solution grows)."""
    a = c / (2.0 * m)
    disc = a * a - k / m
    return a - math.sqrt(disc) if disc > 0.0 else a


def far_sensitivity(decay: float, horizon: float, x_far: float, x_near: float, x_max: Callable[[], float]) -> float:
    """How much a two-point problem amplifies a relative rounding eps of what its far condition
    balances (the continuous problem): ``e^(decay T) |x(t2)| / max |x|``.

    The value at t2 reaches t1 amplified by up to ``e^(decay T)`` (the solution with x(t1) = 0,
    x(t2) = 1 and no load grows that large backwards from t2). Where the answer is that large
    itself (a far value the free motion cannot reach) the ratio is O(1). Where it is not, the far
    value was met by cancellation: a load whose response at t2 equals x(t2) (a steady state given
    as the far value), and a relative error eps in that response (the load's own rounding, or
    the solver's) moves the answer by eps times this figure. ``x_max`` is called (one pass over
    the answer) only where the bound from the two ends exceeds :data:`FAR_SENSITIVITY`.
    """
    if not decay > 0.0 or x_far == 0.0 or not math.isfinite(x_far):
        return 0.0
    exponent = decay * horizon
    far = abs(x_far)
    bound = exponent + math.log(far) - math.log(max(far, abs(x_near)))
    if bound <= math.log(FAR_SENSITIVITY):
        return math.exp(bound)
    peak = x_max()
    if not (peak > 0.0 and math.isfinite(peak)):
        return math.inf if not math.isfinite(peak) else 0.0
    value = exponent + math.log(far) - math.log(peak)
    return math.exp(value) if value < 709.0 else math.inf


def modal_far_sensitivity(m: float, c: float, k: float, horizon: float, eta: NDArray[np.float64]) -> float:
    """:func:`far_sensitivity` of one mode's two-point solution ``eta`` (its nodal values); with
    negative damping the roles of the two ends swap (the solve marches backwards)."""
    if c >= 0.0:
        decay, far, near = slowest_decay(m, c, k), float(eta[-1]), float(eta[0])
    else:
        decay, far, near = slowest_decay(m, -c, k), float(eta[0]), float(eta[-1])
    return far_sensitivity(decay, horizon, far, near, lambda: float(np.max(np.abs(eta))))


def coupled_far_sensitivity(
    mass: NDArray[np.float64],
    damping: NDArray[np.float64],
    stiffness: NDArray[np.float64],
    horizon: float,
    x: NDArray[np.float64],
) -> float:
    """:func:`far_sensitivity` of a coupled two-point solution ``x`` (``(n_t, n_dof)``), with the
    largest amplification over the eigenvalue pairs of the state matrix (damped ones only)."""
    decays = [slowest_decay(1.0, c, k) for c, k in _coupled_modes(mass, damping, stiffness) if c > 0.0]
    if not decays:
        return 0.0
    far, near = float(np.max(np.abs(x[-1]))), float(np.max(np.abs(x[0])))
    return far_sensitivity(max(decays), horizon, far, near, lambda: float(np.max(np.abs(x))))


#: ``eps`` times :func:`far_sensitivity` at or above which a two-point problem is refused: the
#: rounding it amplifies may then be ten times the answer's size (errors measured 1e-3 to 5e-3
#: of eps times the figure, ``tests/test_error_bounds.py``), as the coupled shooting refuses
#: where eps times its condition estimate reaches 10.
FAR_REFUSAL = 10.0


def far_refusal(sensitivity: float, label: str = "") -> SingularSystemError | None:
    """The error a two-point problem is refused with where ``eps`` times its :func:`far_sensitivity`
    is at least :data:`FAR_REFUSAL` (None below)."""
    if not _EPS * sensitivity >= FAR_REFUSAL:
        return None
    return SingularSystemError(
        f"{label}two-point problem too ill conditioned as posed for float64: the value at t2 is met by cancelling a "
        f"response amplified {sensitivity:.3g} times back to t1, so rounding of the load and of the solve may reach "
        f"{_EPS * sensitivity:.2g} times the answer's size; an initial value problem, or a horizon of fewer decay "
        "times, avoids it"
    )


def far_message(sensitivity: float, label: str = "") -> str | None:
    """The text of an :class:`IllConditionedWarning` for :func:`far_sensitivity`."""
    if not sensitivity > FAR_SENSITIVITY:
        return None
    return (
        f"{label}two-point problem ill conditioned (continuous problem): the value at t2 is met by cancelling a "
        f"response amplified {sensitivity:.3g} times back to t1, so rounding of the load and of the solve may be "
        f"amplified that much (relative error up to ~{min(1.0, _EPS * sensitivity):.1g}); an initial value problem, "
        "or a horizon of fewer decay times, avoids it"
    )


def condition_message(cond: float, threshold: float, what: str) -> str | None:
    """The text of an :class:`IllConditionedWarning` for a condition number above ``threshold``."""
    if cond > threshold or not math.isfinite(cond):
        return f"{what} ill conditioned: condition number {cond:.3g} > {threshold:g}; rounding errors may be amplified that much"
    return None
