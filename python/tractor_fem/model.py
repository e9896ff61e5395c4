"""Step 1 of the pipeline: the linear suspension model ``M x'' + B x' + K x = 0`` (paper
section 1, Eq. 1-3).

Units: masses in kg, damping in N s/m, stiffness in N/m, displacements in m, time in s.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._validation import SYMMETRY_RTOL, as_float, as_real_array, as_symmetric_matrix, frobenius

__all__ = ["DEFINITENESS_RTOL", "SYMMETRY_RTOL", "TWO_DOF_PARAMETERS", "SuspensionModel"]

#: The parameters of :meth:`SuspensionModel.two_dof`, in its keyword order (also the names a sweep
#: and a config file use for them).
TWO_DOF_PARAMETERS = ("m1", "m2", "k1", "k2", "b1", "b2")

#: Relative tolerance (of the matrix norm) for the semi-definiteness checks; the symmetry
#: tolerance is ``_validation.SYMMETRY_RTOL``.
DEFINITENESS_RTOL = 1e-12


def _check_psd(name: str, a: np.ndarray) -> None:
    scale = frobenius(a)
    if scale == 0.0:
        return
    lam_min = float(np.linalg.eigvalsh(a)[0])
    if lam_min < -DEFINITENESS_RTOL * scale:
        raise ValueError(
            f"{name}: must be positive semi-definite (smallest eigenvalue {lam_min:.6g}); "
            "pass allow_indefinite=True for unstable or negative-damping studies"
        )


def _nonnegative_vector(name: str, value: Any, n: int | None, *, positive: bool = False) -> np.ndarray:
    # strings, bools, complex numbers and ragged sequences are refused by name, not cast; a list
    # of Python numbers is read entry by entry (an int past int64, 10**20 kg, is a float here)
    if isinstance(value, (list, tuple)) and all(
        isinstance(x, (numbers.Real, np.integer, np.floating)) and not isinstance(x, (bool, np.bool_)) for x in value
    ):
        arr = np.array([as_float(f"{name}[{i}]", x) for i, x in enumerate(value)], dtype=np.float64)
    else:
        arr = np.atleast_1d(as_real_array(name, value, "a sequence of numbers"))
    if arr.ndim != 1 or (arr.size != n if n is not None else arr.size == 0):
        want = "a non-empty vector" if n is None else f"{n} values"
        raise ValueError(f"{name}: expected {want}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: values must be finite")
    if positive and not np.all(arr > 0):
        raise ValueError(f"{name}: values must be > 0")
    if not np.all(arr >= 0):
        raise ValueError(f"{name}: values must be >= 0")
    return arr


@dataclass(frozen=True)
class SuspensionModel:
    """The matrices of ``M x'' + B x' + K x = 0``.

    Parameters
    ----------
    mass : (n, n) array_like
        Mass matrix M in kg; symmetric positive definite.
    damping : (n, n) array_like
        Damping matrix B in N s/m; symmetric positive semi-definite.
    stiffness : (n, n) array_like
        Stiffness matrix K in N/m; symmetric positive semi-definite (singular for free-free
        models with rigid-body modes).
    allow_indefinite : bool, keyword-only
        Skip the semi-definiteness checks of ``damping`` and ``stiffness`` (negative damping,
        unstable studies). M must always be positive definite.

    The arrays are stored as read-only float64 copies (exactly symmetrized); the inputs are never
    modified. Symmetry is checked to ``1e-12`` of the Frobenius norm, semi-definiteness as
    ``eigvalsh >= -1e-12 ||A||_F``.
    """

    mass: np.ndarray
    damping: np.ndarray
    stiffness: np.ndarray
    allow_indefinite: bool = field(default=False, kw_only=True)

    def __post_init__(self) -> None:
        if not isinstance(self.allow_indefinite, (bool, np.bool_)):
            raise TypeError(f"allow_indefinite: expected a bool, got {type(self.allow_indefinite).__name__}")
        m = as_symmetric_matrix("mass", self.mass)
        b = as_symmetric_matrix("damping", self.damping)
        k = as_symmetric_matrix("stiffness", self.stiffness)
        n = m.shape[0]
        for name, a in (("damping", b), ("stiffness", k)):
            if a.shape != (n, n):
                raise ValueError(f"{name}: expected shape {(n, n)} like mass, got {a.shape}")
        try:
            np.linalg.cholesky(m)
        except np.linalg.LinAlgError:
            lam = float(np.linalg.eigvalsh(m)[0])
            raise ValueError(f"mass: must be positive definite (smallest eigenvalue {lam:.6g})") from None
        if not self.allow_indefinite:
            _check_psd("damping", b)
            _check_psd("stiffness", k)
        object.__setattr__(self, "mass", m)
        object.__setattr__(self, "damping", b)
        object.__setattr__(self, "stiffness", k)
        object.__setattr__(self, "allow_indefinite", bool(self.allow_indefinite))

    @property
    def n_dof(self) -> int:
        """Number of degrees of freedom n."""
        return int(self.mass.shape[0])

    @property
    def links(self) -> tuple[tuple[int, int], ...]:
        """Every pair ``(i, j)``, ``i < j``, of coordinates joined by a spring or a damper
        (``K[i, j]`` or ``B[i, j]`` above rounding, as in :meth:`contacts`), in row order: the
        default suspension deflections ``x_i - x_j`` of :func:`~tractor_fem.forced_response`,
        :func:`~tractor_fem.frequency_response` and the ride functions (``(0, 1), (1, 2), ...``
        for a chain)."""
        k, b, n = self.stiffness, self.damping, self.n_dof
        tol_k, tol_b = self._rounding(1.0)  # a K formed by products can hold 1e-12 noise
        return tuple((i, j) for i in range(n) for j in range(i + 1, n) if abs(k[i, j]) > tol_k or abs(b[i, j]) > tol_b)

    def _rounding(self, scale: float) -> tuple[float, float]:
        """Entries of K (and of maps formed from it) at or below ``1e-12`` of its largest absolute
        row sum times ``max(1, scale)`` are rounding, not springs; the same for B."""
        big = max(1.0, float(scale))
        k, b = (1e-12 * float(np.max(np.abs(a).sum(axis=1))) * big for a in (self.stiffness, self.damping))
        return k, b

    def contacts(self, ground_k: np.ndarray, ground_b: np.ndarray, scale: float = 1.0) -> tuple[tuple[int, int], ...]:
        """The pairs ``(c, j)`` where ground input ``j`` acts on coordinate ``c``: entries of its
        stiffness map ``ground_k[:, j]`` (``K R``, N/m) or damping map ``ground_b[:, j]`` (``B R``)
        above rounding, ``1e-12`` of the largest absolute row sum of K (or B) times ``scale``
        (the largest influence entry, at least 1). So a coordinate whose row of K sums to
        rounding noise (no ground spring: ``K @ 1`` of 3.6e-12) is no contact; ``tyre_deflection``
        of :func:`~tractor_fem.forced_response` and the ``"tyre"`` outputs of
        :func:`~tractor_fem.frequency_response` take these pairs."""
        tol_k, tol_b = self._rounding(scale)
        d, m = ground_k.shape
        return tuple((c, j) for j in range(m) for c in range(d) if abs(ground_k[c, j]) > tol_k or abs(ground_b[c, j]) > tol_b)

    @classmethod
    def two_dof(cls, *, m1: float, m2: float, k1: float, k2: float, b1: float, b2: float) -> SuspensionModel:
        """The two-degree-of-freedom tractor model of paper section 1.

        ``m1`` (kg) and ``m2`` (kg) are the two masses; ``k1`` (N/m) and ``b1`` (N s/m) join them;
        ``k2`` and ``b2`` tie coordinate 1 to the ground (the layout that reproduces Table 3)::

            M = diag(m1, m2)   B = [[b1+b2, -b1], [-b1, b1]]   K = [[k1+k2, -k1], [-k1, k1]]
        """
        m1 = as_float("m1", m1, positive=True)
        m2 = as_float("m2", m2, positive=True)
        k1 = as_float("k1", k1, nonnegative=True)
        k2 = as_float("k2", k2, nonnegative=True)
        b1 = as_float("b1", b1, nonnegative=True)
        b2 = as_float("b2", b2, nonnegative=True)
        return cls(
            np.diag([m1, m2]),
            np.array([[b1 + b2, -b1], [-b1, b1]]),
            np.array([[k1 + k2, -k1], [-k1, k1]]),
        )

    @classmethod
    def paper(cls) -> SuspensionModel:
        """The paper's tractor: m1 = 425 kg, m2 = 225 kg, k1 = 7500 N/m, k2 = 5350 N/m,
        b1 = 20 N s/m, b2 = 1 N s/m.

        The paper prints no parameters; these (a rounded least-squares fit of Table 3) reproduce
        every entry of Table 3 within 1.6 %.
        """
        return cls.two_dof(m1=425.0, m2=225.0, k1=7500.0, k2=5350.0, b1=20.0, b2=1.0)

    @classmethod
    def chain(
        cls,
        masses: Any,
        springs: Any,
        dampers: Any,
        ground_springs: Any = None,
        ground_dampers: Any = None,
    ) -> SuspensionModel:
        """A chain of lumped masses, coordinate i = vertical displacement of mass i (m).

        ``masses`` (n,) kg; ``springs`` (n-1,) N/m and ``dampers`` (n-1,) N s/m join mass i to
        mass i+1; ``ground_springs`` and ``ground_dampers`` (n,) tie mass i to the ground (zero
        where absent; both default to all zeros, which gives a free-free chain with a rigid-body
        mode). Every value must be finite and >= 0 (masses > 0)::

            K[i, i] += k_i, K[i+1, i+1] += k_i, K[i, i+1] = K[i+1, i] -= k_i;  K[i, i] += kg_i
            (B likewise from the dampers).

        ``chain([m1, m2], [k1], [b1], [k2, 0], [b2, 0])`` is :meth:`two_dof`.
        """
        m = _nonnegative_vector("masses", masses, None, positive=True)
        n = m.size
        k = _nonnegative_vector("springs", springs, n - 1)
        b = _nonnegative_vector("dampers", dampers, n - 1)
        kg = np.zeros(n) if ground_springs is None else _nonnegative_vector("ground_springs", ground_springs, n)
        bg = np.zeros(n) if ground_dampers is None else _nonnegative_vector("ground_dampers", ground_dampers, n)

        def assemble(link: np.ndarray, ground: np.ndarray) -> np.ndarray:
            a = np.diag(ground.astype(float))
            for i, v in enumerate(link):
                a[i, i] += v
                a[i + 1, i + 1] += v
                a[i, i + 1] -= v
                a[i + 1, i] -= v
            return a

        return cls(np.diag(m), assemble(b, bg), assemble(k, kg))

    @classmethod
    def quarter_car(cls) -> SuspensionModel:
        """A passenger-car quarter model: coordinate 0 the sprung (body) mass, 1 the unsprung
        (wheel, axle) mass.

        ``m_s = 300 kg``, ``m_u = 40 kg``, suspension ``k_s = 20 kN/m``, ``b_s = 1500 N s/m``,
        tyre ``k_t = 200 kN/m`` (tyre damping neglected).

        Reasoning: the two-mass quarter car of Wong, *Theory of Ground Vehicles* (ch. 7), and
        Gillespie, *Fundamentals of Vehicle Dynamics* (ch. 5), with values in their typical
        ranges: unsprung/sprung mass ratio ~0.13, tyre about ten times stiffer than the
        suspension, body bounce near 1.2 Hz (Gillespie's 1-1.5 Hz for good ride), wheel hop near
        12 Hz (his 10-12 Hz) and suspension damping ratio ~0.3 (0.2-0.4). A representative
        vehicle, not a particular one.
        """
        return cls.chain([300.0, 40.0], [20_000.0], [1_500.0], [0.0, 200_000.0], [0.0, 0.0])

    @classmethod
    def tractor_chain(cls) -> SuspensionModel:
        """A four-mass vertical model of a farm tractor: coordinates 0 seat + operator,
        1 cab, 2 chassis (body, engine, transmission), 3 rear axle with wheels.

        ================  ===========  ================  ================
        mass (kg)         link to next  k (N/m)           b (N s/m)
        ================  ===========  ================  ================
        seat 100          seat - cab    6 000             400
        cab 500           cab - chassis 2.0e5 (mounts)    3 000
        chassis 2 500     chassis-axle  1.0e6 (stiff)     4 000
        axle 800          axle-ground   6.0e5 (tyres)     3 000
        ================  ===========  ================  ================

        Reasoning, not a fitted vehicle: farm tractors have no axle suspension, so the tyres
        are the primary spring (rear-tyre vertical stiffness a few 100 kN/m each; ride
        resonances of unsuspended tractors at 2-4 Hz, Crolla 1981, and Scarlett, Price &
        Stayner 2007, J. Terramechanics 44); the chassis-axle link is nearly rigid; cab mounts
        tuned to a few Hz; a suspended seat near 1.2 Hz with damping ratio ~0.25 (the range of
        ISO 7096-tested seats). The masses are those of a ~4 t mid-size tractor.
        """
        return cls.chain(
            [100.0, 500.0, 2_500.0, 800.0],
            [6_000.0, 2.0e5, 1.0e6],
            [400.0, 3_000.0, 4_000.0],
            [0.0, 0.0, 0.0, 6.0e5],
            [0.0, 0.0, 0.0, 3_000.0],
        )

    def with_damping(self, damping: Any) -> SuspensionModel:
        """A copy with the damping matrix (N s/m) replaced; M and K are shared (read-only)."""
        return type(self)(self.mass, damping, self.stiffness, allow_indefinite=self.allow_indefinite)

    def undamped(self) -> SuspensionModel:
        """A copy with B = 0."""
        return self.with_damping(np.zeros_like(self.mass))
