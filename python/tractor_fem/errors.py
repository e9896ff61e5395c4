"""The exceptions and warnings of tractor_fem.

Bad arguments raise the built-in ``ValueError`` or ``TypeError`` with a message that names the
argument. Numerical failures raise a :class:`TractorFemError`; the singular-system error is also
a :class:`numpy.linalg.LinAlgError`, so existing ``except LinAlgError`` handlers keep working.
Degraded but usable results come with a warning *and* a field on the result object.
"""

from __future__ import annotations

import os
import sys
import types
import warnings

import numpy as np
from scipy.linalg import LinAlgWarning

__all__ = [
    "CoarseMeshWarning",
    "ConfigError",
    "DecouplingWarning",
    "ExcitationWarning",
    "IllConditionedWarning",
    "ShortRoadWarning",
    "SingularSystemError",
    "SolutionOverflowError",
    "TractorFemError",
    "TractorFemWarning",
    "UnstableMeshError",
    "caller_stacklevel",
    "warn_at_caller",
]

_PACKAGE_DIR = os.path.dirname(os.path.abspath(__file__)) + os.sep


class TractorFemError(Exception):
    """Base class of the errors raised by tractor_fem."""


class SingularSystemError(TractorFemError, np.linalg.LinAlgError):
    """The discrete system is singular: for example an undamped two-point problem whose horizon
    is a multiple of half the period."""


class SolutionOverflowError(TractorFemError, FloatingPointError):
    """The solution of the problem is too large to be represented in float64."""


class UnstableMeshError(TractorFemError, ValueError):
    """The time elements are too long for a mode: the discrete equations carry a solution that
    grows where the motion cannot (the elements are stable only up to a limit of ``omega h``,
    ``sqrt(12)`` for linear elements). Refused before the solve, initial value and two-point
    problems alike (end values 1 and 0.5 gave 3.5e14 at omega h = 3.5), naming the elements the
    mode needs."""


class ConfigError(TractorFemError, ValueError):
    """A configuration file is malformed; the message reads ``FILE: key: what is wrong``."""


class TractorFemWarning(UserWarning):
    """Base class of the warnings issued by tractor_fem."""


class IllConditionedWarning(TractorFemWarning, LinAlgWarning):  # type: ignore[misc]  # scipy has no stubs
    """The problem is nearly singular; the result carries fewer correct digits."""


class CoarseMeshWarning(TractorFemWarning):
    """The time elements are too long for the fastest time scale of a mode."""


class DecouplingWarning(TractorFemWarning):
    """A modal decoupling departs from the exact equations by more than 1 % of the motion over
    the run (it drops damping coupling that is not small, or, the paper's Rayleigh quotient,
    misstates a mode's own damping)."""


class ShortRoadWarning(TractorFemWarning):
    """A generated road is too short for the model at its speed: its spectral lines, ``V / L``
    apart, are sparser than the half-power bandwidth of a resonance, so the ride on this road
    (which repeats every ``L / V``) differs by more than 1 % from the ride on its class's
    continuous spectrum. Also a road whose height variance is not its class's (a profile not
    generated for its G_d(n0)) when its ride departs so."""


class ExcitationWarning(TractorFemWarning):
    """An input of the run does not reach the model within its horizon (a contact that never
    meets the bump): that contact sees level ground throughout. Also a part of a road that a
    frequency-domain ride estimate leaves out (a bump on a random road)."""


def _level_outside(frame: types.FrameType | None) -> int:
    """The ``stacklevel`` that a ``warnings.warn`` in a function that ``frame`` called takes to
    point at the first frame outside this package, from ``frame`` on."""
    level = 2
    while frame is not None and os.path.abspath(frame.f_code.co_filename).startswith(_PACKAGE_DIR):
        frame = frame.f_back
        level += 1
    return level


def caller_stacklevel() -> int:
    """The ``stacklevel`` for a function that the caller of this one calls next and that takes
    one "as ``warnings.warn`` would take it" (its warnings attributed to the user's call, as
    :func:`warn_at_caller` attributes them)."""
    return _level_outside(sys._getframe(1))


def warn_at_caller(message: str, category: type[Warning]) -> None:
    """``warnings.warn`` attributed to the first frame outside this package: the user's call,
    however deep in the package the warning arises."""
    warnings.warn(message, category, stacklevel=_level_outside(sys._getframe(1)))
