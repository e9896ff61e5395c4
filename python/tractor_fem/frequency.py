"""Frequency response of ``M x'' + B x' + K x = F(t)``: transfer functions, harmonic steady
states and the response PSD to a random ISO 8608 road.

With ``F = F(w) U e^{i w t}`` the steady state is ``x = X e^{i w t}``,
``X = (K - w^2 M + i w B)^{-1} F(w) U`` (exact, coupled: one batched LU solve per frequency).
Inputs ``U`` are

- ground displacements ``z`` (m) under the contacts: ``F(w) = K_g + i w B_g`` with the ground
  attachment of each contact (``inputs="ground"``: one contact under all ground springs and
  dampers, ``K_g = K r``, ``B_g = B r`` with ``r = 1``; an influence matrix ``R``: ``K R``,
  ``B R``; or the pair ``(K_g, B_g)`` given directly, one column per contact);
- forces (N) on coordinates (an index or indices): ``F = e_j``.

Deflections follow :func:`~tractor_fem.forced_response`: a suspension deflection of the pair
``(i, j)`` is ``x_i - x_j`` (its ``suspension_deflection``, ``x_i - x_{i+1}`` for the links of a
chain), a tyre deflection ``x_c - z_k`` (its ``tyre_deflection``), so that the transfer function
of a deflection is the Fourier counterpart of the time-domain deflection of the same name.

The modal approximations (``decoupling="rayleigh"`` or ``"diagonal"``) replace the inverse by
``Phi diag(1 / (w_i^2 - w^2 + i w B_i)) Phi^T`` with the mass-normalized modes ``Phi`` and the
decoupled modal damping ``B_i`` of :func:`~tractor_fem.modal_analysis`; the physical forcing
``F(w)`` is projected unchanged. For classical damping (``Phi^T B Phi`` diagonal, e.g.
``B = a M + b K``) ``"diagonal"`` equals the exact result to rounding. ``"rayleigh"`` does not:
the paper's quotient ``phi_i^T B phi_i / phi_i^T phi_i`` is taken against the identity, not
the mass, so it is the diagonal's ``B_i`` divided by ``phi_i^T phi_i`` (``(a + b w_i^2) /
phi_i^T phi_i`` for ``B = a M + b K``): exact only where every mass-normalized mode has
``phi_i^T phi_i = 1``, as for ``M = I`` (``M = m I`` gives ``m`` times the modal damping).

Frequencies so high that ``K - w^2 M + i w B`` or the forcing cannot be formed in float64 are
refused (``ValueError``); below that limit the solve is scaled by a power of two, so that it
keeps full accuracy up to the limit.

Ground inputs through ``r = 1`` or an influence matrix ``R`` are also solved relative to the
ground: ``X = R + (K - w^2 M + i w B)^{-1} w^2 M R``. Per frequency and contact the form with
the smaller solution is kept (its rounding is the smaller), the ground's part added to each
output as a whole: below the resonances ``X`` is ``R`` to within ``w^2 / w_n^2``, and a
deflection ``x_i - x_j`` taken from the absolute ``X`` would cancel to rounding noise (at
1e-4 Hz on ``tractor_chain``: off by 1e-6 of itself, and 30 % at 1e-7 Hz). The pair
``(K_g, B_g)`` has no ``R`` and is solved in absolute terms only. The modal decouplings do
the same with their decoupled dynamic stiffness, so that ``"diagonal"`` stays exact for
classical damping at every frequency. A deflection that is itself of higher order in ``w``
than the relative motion (an ``R`` that is not a rigid motion of the links, e.g. one
coordinate alone) still cancels in part: its error is relative to the relative motion.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ._validation import as_float, as_vector, one_of
from .errors import DecouplingWarning, SingularSystemError, warn_at_caller
from .modal import modal_analysis
from .model import SuspensionModel
from .road import ISO8608_BAND, ConstantSpeed, Road, as_band, g0_of, iso8608_psd

__all__ = [
    "FrequencyResponse",
    "ResponsePSD",
    "frequency_response",
    "magnitude_db",
    "phase_deg",
    "response_psd",
    "rms_from_psd",
    "steady_state",
    "track_transfer",
]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]

_QUANTITIES = {"x": 0, "v": 1, "a": 2}


def _readonly(a: Any, dtype: Any = np.float64) -> Any:
    arr = np.array(a, dtype=dtype, order="C", copy=True)
    arr.setflags(write=False)
    return arr


def magnitude_db(h: Any) -> FloatArray:
    """``20 log10 |H|`` (dB re 1 in the units of H); ``-inf`` where ``H = 0``."""
    with np.errstate(divide="ignore"):
        out: FloatArray = 20.0 * np.log10(np.abs(np.asarray(h)))
    return out


def phase_deg(h: Any, *, unwrap: bool = True, axis: int = 0) -> FloatArray:
    """Phase of ``H`` in degrees, unwrapped along ``axis`` (the frequency axis) by default."""
    ph = np.angle(np.asarray(h))
    if unwrap:
        ph = np.unwrap(ph, axis=axis)
    out: FloatArray = np.degrees(ph)
    return out


@dataclass(frozen=True, eq=False)  # arrays inside: equal when identical
class FrequencyResponse:
    """Transfer functions ``H[f, output, input]`` (complex).

    ``frequency`` (n_f,) Hz; ``H`` (n_f, n_out, n_in): output per unit input: m/m, (m/s)/m,
    (m/s^2)/m for ground inputs, m/N etc. for forces; ``outputs`` and ``inputs`` are labels
    (``"x0"``, ``"a1"``, ``"x0-x1"`` suspension deflection, ``"x0-z0"`` tyre deflection;
    ``"z0"`` ground input, ``"F1"`` force on coordinate 1); ``decoupling`` None for the exact
    coupled result, else the modal approximation used.
    """

    frequency: FloatArray
    H: ComplexArray
    outputs: tuple[str, ...]
    inputs: tuple[str, ...]
    decoupling: str | None
    ground: bool

    @property
    def omega(self) -> FloatArray:
        """``2 pi f`` (rad/s)."""
        out: FloatArray = 2.0 * np.pi * self.frequency
        return out

    def magnitude_db(self) -> FloatArray:
        """``20 log10 |H|`` (dB), shape of ``H``."""
        return magnitude_db(self.H)

    def phase_deg(self, *, unwrap: bool = True) -> FloatArray:
        """Phase of ``H`` (degrees), unwrapped along frequency."""
        return phase_deg(self.H, unwrap=unwrap, axis=0)

    def output_index(self, label: str) -> int:
        """The row of ``H`` for an output label."""
        try:
            return self.outputs.index(label)
        except ValueError:
            raise ValueError(f"label: no output {label!r}; outputs are {', '.join(self.outputs)}") from None


# --------------------------------------------------------------------------------------------
# inputs and outputs


def _inputs(
    model: SuspensionModel, inputs: Any
) -> tuple[FloatArray, FloatArray, tuple[str, ...], bool, float, FloatArray | None]:
    """``(F_k, F_b, labels, ground, scale, R)``: ``F(w) = F_k + i w F_b``, shape (n, n_in);
    ``scale`` the largest influence entry (1 without a matrix R), for
    :meth:`SuspensionModel.contacts`; ``R`` the influence matrix where ``F_k = K R`` and
    ``F_b = B R`` (``"ground"`` and a matrix R), else None.

    A string is ``"ground"``; a tuple of two items that are not both indices is ``(K_g, B_g)``;
    an array of 2 or more dimensions, or a list holding sequences, is an influence matrix;
    anything else is coordinate indices."""
    n = model.n_dof
    k, b = model.stiffness, model.damping
    if isinstance(inputs, str):
        if inputs != "ground":
            raise ValueError(f"inputs: expected 'ground', coordinate indices, an influence matrix or (K_g, B_g), got {inputs!r}")
        r = np.ones((n, 1))
        return k @ r, b @ r, ("z0",), True, 1.0, r
    if isinstance(inputs, tuple) and len(inputs) == 2 and not all(_is_scalar(x) for x in inputs):
        kg = _real_matrix("K_g", inputs[0], n)
        bg = _real_matrix("B_g", inputs[1], n)
        if kg.shape != bg.shape:
            raise ValueError(f"inputs: (K_g, B_g) must both have shape ({n}, n_contacts), got {kg.shape} and {bg.shape}")
        return kg, bg, tuple(f"z{j}" for j in range(kg.shape[1])), True, 1.0, None
    if (isinstance(inputs, np.ndarray) and inputs.ndim >= 2) or (
        isinstance(inputs, list) and not all(_is_scalar(x) for x in inputs)
    ):
        r = _real_matrix("the influence matrix R", inputs, n)
        scale = float(np.max(np.abs(r), initial=0.0))
        return k @ r, b @ r, tuple(f"z{j}" for j in range(r.shape[1])), True, scale, r
    if isinstance(inputs, tuple) and not all(_is_scalar(x) for x in inputs):
        raise TypeError(
            f"inputs: expected coordinate indices, an influence matrix R of shape ({n}, n_contacts) (an array or a list "
            f"of rows) or (K_g, B_g) of that shape, got a {type(inputs).__name__} of {len(inputs)} sequences"
        )
    idx = _indices("inputs", inputs, n)
    eye = np.eye(n)[:, idx]
    return eye, np.zeros_like(eye), tuple(f"F{i}" for i in idx), False, 1.0, None


def _is_scalar(x: Any) -> bool:
    """Not a list, a tuple or an array of one or more dimensions (a string counts as a scalar)."""
    if isinstance(x, (list, tuple)):
        return False
    return isinstance(x, (str, bytes)) or np.ndim(x) == 0


def _listed(value: Any) -> Any:
    """A number as a list of one, anything else as it is (a ragged list is judged by the caller)."""
    return [value] if _is_scalar(value) and not isinstance(value, (str, bytes)) else value


def _real_matrix(what: str, value: Any, n: int) -> FloatArray:
    """``value`` as a finite real float64 matrix of shape (n, m), m >= 1, or a one-line error
    naming ``inputs`` and ``what``: complex, boolean and non-numeric values are refused, not
    cast."""
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError):
        raise ValueError(f"inputs: {what} must have shape ({n}, n_contacts), got a ragged nested sequence") from None
    if np.iscomplexobj(arr):
        raise TypeError(f"inputs: {what} must be real, got complex values (dtype {arr.dtype})")
    if arr.dtype == bool or not np.issubdtype(arr.dtype, np.number):
        raise TypeError(f"inputs: {what} must hold real numbers, got dtype {arr.dtype}")
    if arr.ndim != 2 or arr.shape[0] != n or arr.shape[1] == 0:
        raise ValueError(f"inputs: {what} must have shape ({n}, n_contacts), got {arr.shape}")
    out = np.asarray(arr, dtype=np.float64)
    if not np.all(np.isfinite(out)):
        raise ValueError(f"inputs: {what} must be finite")
    return out


def _indices(name: str, value: Any, n: int) -> list[int]:
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    seq = [value] if isinstance(value, (int, np.integer)) and not isinstance(value, bool) else value
    if isinstance(seq, (str, bytes)) or not isinstance(seq, (Sequence, np.ndarray)) or len(seq) == 0:
        raise TypeError(f"{name}: expected a coordinate index or a non-empty sequence of them, got {value!r}")
    out = []
    for i in seq:
        if isinstance(i, bool) or not isinstance(i, (int, np.integer)):
            raise TypeError(f"{name}: coordinate indices must be integers, got {i!r}")
        if not 0 <= int(i) < n:
            raise ValueError(f"{name}: coordinate index {int(i)} is out of range for {n} coordinates")
        out.append(int(i))
    return out


_Solved = tuple[ComplexArray, "FloatArray | None"]  # X = x + base: base the ground's part R (or None)


@dataclass(frozen=True)
class _OutputRows:
    power: NDArray[np.int64]  # (n_out,) 0 x, 1 v, 2 a
    cx: FloatArray  # (n_out, n)
    cz: FloatArray  # (n_out, n_in)
    labels: tuple[str, ...]

    def form(self, omega: FloatArray, solved: _Solved) -> ComplexArray:
        """The outputs ``(n_f, n_out, n_in)`` at ``omega`` (rad/s) of the coordinates' transfer
        functions ``solved`` (``x`` (n_f, n, n_in) plus its ground part); an overflow is left
        as inf/NaN for the caller."""
        x, base = solved
        with np.errstate(over="ignore", invalid="ignore"):
            fixed = self.cz[None, :, :] if base is None else np.einsum("on,fnc->foc", self.cx, base) + self.cz[None, :, :]
            y: ComplexArray = np.einsum("on,fnc->foc", self.cx, x) + fixed
            y *= ((1j * omega[:, None]) ** self.power[None, :])[:, :, None]
        return y


def _outputs(
    model: SuspensionModel, outputs: Any, fk: FloatArray, fb: FloatArray, ground: bool, scale: float = 1.0
) -> _OutputRows:
    """Outputs ``y = (i w)^p (C_x X + C_z U)``.

    ``outputs`` is one item or a list of items: ``"x"``, ``"v"``, ``"a"`` (every coordinate),
    ``("x"|"v"|"a", i)``, ``"deflection"`` (every link ``i < j`` of K or B: ``x_i - x_j``),
    ``("deflection", i, j)`` (``x_i - x_j``, ``i != j``), ``"tyre"`` (every ground attachment:
    ``x_i - z_c``), ``("tyre", i[, c])`` (``x_i - z_c``, contact c = 0 by default): the
    conventions of ``suspension_deflection`` and ``tyre_deflection`` of ``forced_response``.
    """
    n = model.n_dof
    n_in = fk.shape[1]
    items = [outputs] if isinstance(outputs, (str, tuple)) else outputs
    if not isinstance(items, (list, Sequence)) or isinstance(items, str) or len(items) == 0:
        raise TypeError(f"outputs: expected an output or a non-empty list of outputs, got {outputs!r}")
    power: list[int] = []
    cx: list[FloatArray] = []
    cz: list[FloatArray] = []
    labels: list[str] = []

    def add(p: int, row_x: FloatArray, row_z: FloatArray, label: str) -> None:
        power.append(p)
        cx.append(row_x)
        cz.append(row_z)
        labels.append(label)

    eye = np.eye(n)
    zero_z = np.zeros(n_in)

    def tyre(i: int, c: int) -> None:
        if not ground:
            raise ValueError("outputs: a tyre deflection x_i - z needs a ground input (inputs='ground' or contacts)")
        if not 0 <= c < n_in:
            raise ValueError(f"outputs: contact {c} is out of range for {n_in} ground inputs")
        rz = np.zeros(n_in)
        rz[c] = -1.0
        add(0, eye[i], rz, f"x{i}-z{c}")

    for item in items:
        if isinstance(item, str):
            if item in _QUANTITIES:
                for i in range(n):
                    add(_QUANTITIES[item], eye[i], zero_z, f"{item}{i}")
            elif item == "deflection":
                links = model.links
                if not links:
                    raise ValueError("outputs: 'deflection': the model has no links between coordinates")
                for i, j in links:
                    add(0, eye[i] - eye[j], zero_z, f"x{i}-x{j}")
            elif item == "tyre":
                if not ground:
                    raise ValueError("outputs: a tyre deflection x_i - z needs a ground input (inputs='ground' or contacts)")
                attachments = sorted(model.contacts(fk, fb, scale), key=lambda p: (p[1], p[0]))
                if not attachments:
                    raise ValueError(
                        "outputs: 'tyre': no coordinate is attached to the ground input (its ground springs and dampers "
                        "are zero); name one as ('tyre', i[, c])"
                    )
                for attached, c in attachments:
                    tyre(attached, c)
            else:
                raise ValueError(f"outputs: expected 'x', 'v', 'a', 'deflection', 'tyre' or a tuple, got {item!r}")
        elif isinstance(item, tuple) and item and isinstance(item[0], str):
            kind, *args = item
            if kind in _QUANTITIES and len(args) == 1:
                (i,) = _indices("outputs", args, n)
                add(_QUANTITIES[kind], eye[i], zero_z, f"{kind}{i}")
            elif kind == "deflection" and len(args) == 2:
                i, j = _indices("outputs", args, n)
                if i == j:
                    raise ValueError(f"outputs: ('deflection', {i}, {j}) must be two different coordinates in 0..{n - 1}")
                add(0, eye[i] - eye[j], zero_z, f"x{i}-x{j}")
            elif kind == "tyre" and len(args) in (1, 2):
                (i,) = _indices("outputs", args[:1], n)
                c = args[1] if len(args) == 2 else 0
                if isinstance(c, bool) or not isinstance(c, (int, np.integer)):
                    raise TypeError(f"outputs: a contact index must be an integer, got {c!r}")
                tyre(i, int(c))
            else:
                raise ValueError(f"outputs: cannot read {item!r} (('x'|'v'|'a', i), ('deflection', i, j), ('tyre', i[, c]))")
        else:
            raise TypeError(f"outputs: expected a string or a tuple, got {item!r}")
    return _OutputRows(np.asarray(power, dtype=np.int64), np.asarray(cx), np.asarray(cz), tuple(labels))


def _frequencies(value: Any) -> FloatArray:
    f = as_vector("frequencies", _listed(value))
    if f.size == 0:
        raise ValueError("frequencies: expected at least one frequency")
    if np.any(f < 0.0):
        raise ValueError(f"frequencies: must be >= 0 Hz, got {float(np.min(f))}")
    return f


def _highest_frequency(model: SuspensionModel, fb: FloatArray) -> float:
    """The highest frequency (Hz) at which ``w^2``, ``K - w^2 M + i w B`` and the forcing
    ``F_k + i w F_b`` can all be formed in float64: every entry is formed on its own, so it is
    the smallest ``w`` of ``max|K| + w^2 max|M|``, ``w max|B|``, ``w max|F_b|`` and ``w^2``
    reaching the largest double, less a few roundings (each product is rounded)."""
    big = float(np.finfo(np.float64).max)
    k_max, m_max = float(np.max(np.abs(model.stiffness))), float(np.max(np.abs(model.mass)))
    w_max = min(math.sqrt(big), math.sqrt(big - k_max) / math.sqrt(m_max))  # M is positive definite: m_max > 0
    for coefficient in (float(np.max(np.abs(model.damping))), float(np.max(np.abs(fb)))):
        if coefficient > 0.0:
            w_max = min(w_max, big / coefficient)
    return w_max * (1.0 - 8.0 * float(np.finfo(np.float64).eps)) / (2.0 * math.pi)


def highest_frequency(model: SuspensionModel, inputs: Any = "ground") -> float:
    """The highest frequency (Hz) at which :func:`frequency_response` can form the response of
    ``model`` to ``inputs`` in float64 (beyond it, it refuses the frequency)."""
    return _highest_frequency(model, _inputs(model, inputs)[1])


def _too_high(f: float, detail: str) -> ValueError:
    return ValueError(f"frequencies: {f:.6g} Hz is too high: {detail}")


def _exponents(a: ComplexArray, axis: int | tuple[int, int] = (1, 2)) -> NDArray[np.int64]:
    """Per frequency (first axis; per column too with ``axis=1``), the binary exponent ``e`` of
    the largest real or imaginary part: ``2^-e a`` has parts of size at most 1 (``e`` kept within
    +-1000, so that ``2^-e`` is a normal double and the scaling exact)."""
    peak = np.maximum(np.max(np.abs(a.real), axis=axis), np.max(np.abs(a.imag), axis=axis))
    out: NDArray[np.int64] = np.clip(np.frexp(peak)[1], -1000, 1000).astype(np.int64)
    return out


def _solve(
    model: SuspensionModel,
    omega: FloatArray,
    force: ComplexArray,
    decoupling: str | None,
    f: FloatArray,
    r: FloatArray | None = None,
) -> _Solved:
    """``X`` (n_f, n, n_in) for ``force`` (n_f, n, n_in), as ``(x, base)`` with ``X = x + base``.

    With the influence matrix ``r`` of a ground input (``force = (K + i w B) r``) and no
    decoupling, each frequency and contact whose relative solution ``D^-1 w^2 M r`` is smaller
    than the absolute one takes ``x`` = that and ``base`` = ``r`` (else ``base`` 0): the
    rounding of a solve is relative to the size of its solution. A modal decoupling does the
    same with its own decoupled dynamic stiffness."""
    m, b, k = model.mass, model.damping, model.stiffness
    eps = np.finfo(float).eps
    if decoupling is None:
        with np.errstate(over="ignore", invalid="ignore"):  # near the limit: judged by the caller
            relative = None if r is None else (omega**2)[:, None, None] * (m @ r)[None, :, :]
        return _direct(m, b, k, omega, force, f, relative, r, "K - w^2 M + i w B")
    ma = modal_analysis(model, decoupling=decoupling)
    phi = ma.phi_hat
    with np.errstate(over="ignore", invalid="ignore"):
        den = ma.omega2[None, :] - (omega**2)[:, None] + 1j * omega[:, None] * ma.modal_damping[None, :]
        scale = np.maximum(ma.omega2[None, :], (omega**2)[:, None]) + np.abs(omega[:, None] * ma.modal_damping[None, :])
    unformed = ~np.all(np.isfinite(den) & np.isfinite(scale), axis=1)
    if np.any(unformed):  # w B_i beyond float64: B_i exceeds max|B| where M is small
        raise _too_high(
            float(f[int(np.flatnonzero(unformed)[0])]), f"w_i^2 - w^2 + i w B_i of the {decoupling} decoupling overflows float64"
        )
    bad_modes = np.abs(den) <= 1e2 * eps * np.maximum(scale, np.finfo(float).tiny)
    if np.any(bad_modes):
        i, j = (int(v) for v in np.argwhere(bad_modes)[0])
        raise SingularSystemError(
            f"frequencies: mode {j + 1} of the {decoupling} decoupling is undamped and resonant at f = {f[i]:.6g} Hz"
        )
    # The decoupled model is K - w^2 M + i w B_d with B_d = M Phi diag(B_i) Phi^T M: solved as the
    # exact one is (its LU's rounding relative to the solution), not as the sum of the modes'
    # responses, which cancels where the response falls faster than 1 / w^2 (tractor_chain's x0
    # under classical damping: 5e-6 off at 300 Hz, 6.5e-4 at 1 kHz, 0.47 at 10 kHz). B_d is B less
    # what the decoupling drops, M Phi (B_n - diag(B_i)) Phi^T M, whose entries within the
    # rounding of phi_i^T B phi_j are 0: classical damping then solves B itself, as exact.
    mphi = m @ phi
    size = np.abs(phi.T) @ np.abs(b) @ np.abs(phi)
    dropped = ma.generalized_damping - np.diag(ma.modal_damping)
    dropped[np.abs(dropped) <= 4 * phi.shape[0] * eps * (size + np.diag(np.abs(ma.modal_damping)))] = 0.0
    if np.any(dropped):
        b_d = b - mphi @ dropped @ mphi.T
        b_d = 0.5 * (b_d + b_d.T)
    else:
        b_d = b
    relative = None
    if r is not None:
        # relative to the ground: F - D_d R = w^2 M R + i w (B - B_d) R
        with np.errstate(over="ignore", invalid="ignore"):
            relative = (omega**2)[:, None, None] * (m @ r)[None, :, :] + 1j * omega[:, None, None] * (
                mphi @ (dropped @ (mphi.T @ r))
            )[None, :, :]
    return _direct(m, b_d, k, omega, force, f, relative, r, f"K - w^2 M + i w B_d of the {decoupling} decoupling")


def _direct(
    m: FloatArray,
    b: FloatArray,
    k: FloatArray,
    omega: FloatArray,
    force: ComplexArray,
    f: FloatArray,
    relative: ComplexArray | None,
    r: FloatArray | None,
    what: str,
) -> _Solved:
    """``(K - w^2 M + i w B)^-1 force`` per frequency (and the relative right-hand side beside
    it, one LU for both), as :func:`_solve` returns it; ``what`` names the matrix where it is
    singular."""
    eps = np.finfo(float).eps
    dyn: ComplexArray = np.asarray(
        k[None, :, :] - (omega**2)[:, None, None] * m[None, :, :] + 1j * omega[:, None, None] * b[None, :, :], dtype=np.complex128
    )
    n_in = force.shape[2]
    if relative is not None:  # the relative right-hand side beside the absolute one, one LU for both
        force = np.concatenate([force, np.asarray(relative, dtype=np.complex128)], axis=2)
    # D and F scaled by powers of two (exact) to entries of size 1, so that neither the SVD
    # nor the LU overflows near the largest double: (2^-d D) Y = 2^-e F, X = 2^(e - d) Y.
    d_exp, f_exp = _exponents(dyn), _exponents(force, axis=1)
    dyn *= np.ldexp(1.0, -d_exp)[:, None, None]
    # Reciprocal condition numbers (2-norm) decide singularity before LAPACK is trusted.
    cond = np.linalg.cond(dyn)
    bad = ~(cond * eps < 1e-2) | ~np.isfinite(cond)
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        raise SingularSystemError(
            f"frequencies: {what} is singular at f = {f[i]:.6g} Hz (condition number {cond[i]:.3g}): "
            "an undamped resonance, or 0 Hz for a model with a rigid-body mode"
        )
    with np.errstate(invalid="ignore"):  # a relative column beyond float64 (near the limit, |R| > 1) is NaN: not kept
        y = np.linalg.solve(dyn, force * np.ldexp(1.0, -f_exp)[:, None, :])
    with np.errstate(over="ignore", invalid="ignore"):  # beyond float64: reported by the caller
        x: ComplexArray = np.asarray(
            y * np.ldexp(1.0, np.clip(f_exp - d_exp[:, None], -1074, 1023))[:, None, :], dtype=np.complex128
        )
    return (x, None) if r is None else _smaller(x[:, :, :n_in], x[:, :, n_in:], r)


def _smaller(absolute: ComplexArray, relative: ComplexArray, r: FloatArray) -> _Solved:
    """Per frequency and contact the smaller of the absolute solution and the one relative to
    the ground (``X = r + relative``): a solve's rounding is relative to its solution's size."""
    with np.errstate(invalid="ignore"):
        use = np.max(np.abs(relative), axis=1) < np.max(np.abs(absolute), axis=1)  # (n_f, n_in); False for NaN
    chosen: ComplexArray = np.where(use[:, None, :], relative, absolute)
    return chosen, np.where(use[:, None, :], r[None, :, :], 0.0)


def frequency_response(
    model: SuspensionModel,
    frequencies: Any,
    *,
    inputs: Any = "ground",
    outputs: Any = "x",
    decoupling: str | None = None,
) -> FrequencyResponse:
    """Transfer functions ``H(f)`` (see the module docstring).

    Parameters
    ----------
    model : SuspensionModel
    frequencies : array_like
        Frequencies f (Hz, >= 0).
    inputs : "ground", int or sequence of int, (n, m) influence matrix, or (K_g, B_g)
        Ground displacement under all ground attachments (``r = 1``), forces on these
        coordinates, ground inputs through a real influence matrix ``R`` (``K R``, ``B R``; an
        array or a list of rows), or the tuple of the real ground-attachment stiffness and
        damping (n, m) of m contacts. "ground" and R are solved relative to the ground where
        that is the smaller solution (see the module docstring); the tuple has no R and is
        solved in absolute terms only, so its deflections far below the resonances keep an
        error of eps cond(D) |R| (at 1e-5 Hz on ``tractor_chain``, 8e-4 of themselves): give R
        where one exists.
    outputs : str, tuple or list of them
        ``"x"``, ``"v"``, ``"a"`` (absolute displacement, velocity, acceleration of every
        coordinate), ``("x"|"v"|"a", i)``, ``"deflection"`` (``x_i - x_j`` over every link
        ``i < j`` of K or B), ``("deflection", i, j)`` (``x_i - x_j``, ``i != j``), ``"tyre"``
        (``x_i - z_c`` at every ground attachment), ``("tyre", i[, c])``: the signs of
        ``suspension_deflection`` and ``tyre_deflection`` of :func:`~tractor_fem.forced_response`.
    decoupling : None, "rayleigh" or "diagonal"
        None: exact (coupled). Otherwise the modal approximation.

    Raises
    ------
    SingularSystemError
        At a frequency where the dynamic stiffness is singular to working precision.
    ValueError
        At a frequency so high that ``(2 pi f)^2 M``, ``K - w^2 M + i w B`` or the forcing
        overflows float64 (the message gives the model's limit), and for bad arguments.
    TypeError
        For complex or non-numeric matrices in ``inputs``, and for arguments of the wrong type.
    """
    if not isinstance(model, SuspensionModel):
        raise TypeError(f"model: expected a SuspensionModel, got {type(model).__name__}")
    if decoupling is not None:
        decoupling = one_of("decoupling", decoupling, ("rayleigh", "diagonal"))
    f = _frequencies(frequencies)
    fk, fb, in_labels, ground, scale, r = _inputs(model, inputs)
    rows = _outputs(model, outputs, fk, fb, ground, scale)
    f_max = _highest_frequency(model, fb)
    if np.any(f > f_max):
        raise _too_high(
            float(f[int(np.flatnonzero(f > f_max)[0])]),
            f"(2 pi f)^2 M, K - w^2 M + i w B or the forcing overflows float64 above {f_max:.4g} Hz for this model",
        )
    omega = 2.0 * np.pi * f
    force = np.asarray(fk[None, :, :] + 1j * omega[:, None, None] * fb[None, :, :], dtype=np.complex128)
    y = rows.form(omega, _solve(model, omega, force, decoupling, f, r))
    unfinite = ~np.all(np.isfinite(y), axis=(1, 2))
    if np.any(unfinite):
        raise _too_high(float(f[int(np.flatnonzero(unfinite)[0])]), "the response overflows float64")
    if decoupling is not None:
        _check_decoupled(model, omega, force, rows, y, decoupling, f, r)
    return FrequencyResponse(
        frequency=_readonly(f),
        H=_readonly(y, np.complex128),
        outputs=rows.labels,
        inputs=in_labels,
        decoupling=decoupling,
        ground=ground,
    )


def _check_decoupled(
    model: SuspensionModel,
    omega: FloatArray,
    force: ComplexArray,
    rows: _OutputRows,
    y: ComplexArray,
    decoupling: str,
    f: FloatArray,
    r: FloatArray | None,
) -> None:
    """A :class:`~tractor_fem.DecouplingWarning` where the decoupled transfer functions ``y``
    depart from the exact ones at these frequencies by more than the level of a time run
    (``DECOUPLING_WARNING_LEVEL`` of their largest exact magnitude)."""
    from .response import DECOUPLING_WARNING_LEVEL, decoupling_warning_head

    try:
        exact = rows.form(omega, _solve(model, omega, force, None, f, r))
    except SingularSystemError:  # an undamped resonance among the frequencies: no exact reference
        return
    with np.errstate(over="ignore", invalid="ignore"):
        peak = float(np.max(np.abs(exact))) if exact.size else 0.0
        gap = np.abs(y - exact)
    if not (peak > 0.0 and np.all(np.isfinite(gap))):
        return
    worst = float(np.max(gap)) / peak
    if worst > DECOUPLING_WARNING_LEVEL:
        at = float(f[int(np.unravel_index(int(np.argmax(gap)), gap.shape)[0])])
        warn_at_caller(
            f"{decoupling_warning_head(decoupling, 'this model')}: over these frequencies its transfer functions differ "
            f"from the exact ones by up to {100.0 * worst:.3g} % of their largest magnitude (at {at:.4g} Hz); "
            "decoupling=None gives the exact ones",
            DecouplingWarning,
        )


def steady_state(
    model: SuspensionModel,
    frequency: float,
    amplitude: Any,
    t: Any,
    *,
    inputs: Any = "ground",
    outputs: Any = "x",
    decoupling: str | None = None,
) -> FloatArray:
    """The harmonic steady state ``y(t) = Re(H(f) U e^{i w t})``, shape (len(t), n_out), for the
    inputs ``u(t) = Re(U e^{i w t})``: ``amplitude`` U is a (complex) number or one per input
    (m for ground inputs, N for forces; a real U is the cosine ``U cos(w t)``), ``t`` in s."""
    fr = frequency_response(
        model, [as_float("frequency", frequency, nonnegative=True)], inputs=inputs, outputs=outputs, decoupling=decoupling
    )
    n_in = len(fr.inputs)
    try:
        u = np.atleast_1d(np.asarray(amplitude))
    except (TypeError, ValueError):
        raise ValueError(f"amplitude: expected 1 value or one per input ({n_in}), got a ragged nested sequence") from None
    if u.dtype == bool or not np.issubdtype(u.dtype, np.number) or np.issubdtype(u.dtype, np.timedelta64):
        raise TypeError(f"amplitude: expected numbers, got dtype {u.dtype}")
    u = u.astype(np.complex128)
    if u.size == 1:
        u = np.full(n_in, u[0])
    if u.shape != (n_in,):
        want = "1 value" if n_in == 1 else f"1 or {n_in} values (one per input)"
        raise ValueError(f"amplitude: expected {want}, got shape {u.shape}")
    if not np.all(np.isfinite(u)):
        bad = int(np.flatnonzero(~np.isfinite(u))[0])
        v = u[bad]
        raise ValueError(f"amplitude: entry {bad} is not finite ({v.real if v.imag == 0 else v})")
    tt = as_vector("t", _listed(t))
    with np.errstate(over="ignore", invalid="ignore"):
        y = fr.H[0] @ u
        out: FloatArray = np.real(y[None, :] * np.exp(1j * fr.omega[0] * tt)[:, None])
    if not np.all(np.isfinite(out)):
        raise ValueError("amplitude: the steady state H(f) U overflows float64")
    return out


# --------------------------------------------------------------------------------------------
# Random road response


@dataclass(frozen=True, eq=False)  # arrays inside: equal when identical
class ResponsePSD:
    """One-sided output PSDs for a random road at constant speed.

    ``frequency`` (n_f,) Hz; ``S`` (n_f, n_out) in (output unit)^2/Hz; ``S_z`` (n_f,) the road's
    temporal PSD ``G_d(f/V)/V`` (m^2/Hz, 0 outside the band); ``H`` (n_f, n_out) the combined
    transfer function ``sum_c H_c e^{-i w offset_c / V}``; ``outputs`` labels; ``speed`` m/s.
    """

    frequency: FloatArray
    S: FloatArray
    S_z: FloatArray
    H: ComplexArray
    outputs: tuple[str, ...]
    speed: float

    def rms(self, weight: Any = None) -> FloatArray:
        """r.m.s. of every output (see :func:`rms_from_psd`)."""
        out: FloatArray = np.atleast_1d(rms_from_psd(self.frequency, self.S, weight))
        return out


def track_transfer(
    model: SuspensionModel,
    frequencies: Any,
    speed: float,
    *,
    outputs: Any = "x",
    inputs: Any = "ground",
    offsets: Any = None,
    decoupling: str | None = None,
) -> tuple[FrequencyResponse, ComplexArray]:
    """The transfer functions ``(n_f, n_out)`` from the height of one track, driven at ``speed``
    (m/s), to the outputs: ``H = sum_c H_c e^{-i w offset_c / V}`` over the ground contacts
    (``inputs`` and ``offsets`` as in :func:`response_psd`), with the
    :class:`FrequencyResponse` they come from."""
    speed = as_float("speed", speed, positive=True)
    fr = frequency_response(model, frequencies, inputs=inputs, outputs=outputs, decoupling=decoupling)
    n_in = len(fr.inputs)
    if not fr.ground:
        raise ValueError("inputs: a road PSD needs ground inputs, not forces")
    if offsets is None:
        if n_in != 1:
            raise ValueError(f"offsets: {n_in} contacts need {n_in} offsets (m behind the first contact)")
        off = np.zeros(1)
    else:
        off = as_vector("offsets", np.atleast_1d(np.asarray(offsets)), length=n_in)
    delay = np.exp(-1j * fr.omega[:, None] * off[None, :] / speed)  # (n_f, n_in)
    h_total: ComplexArray = np.einsum("foc,fc->fo", fr.H, delay)
    return fr, h_total


def response_psd(
    model: SuspensionModel,
    road: str | float | Road,
    speed: float | None,
    frequencies: Any,
    *,
    outputs: Any = "x",
    inputs: Any = "ground",
    offsets: Any = None,
    waviness: float | None = None,
    band: tuple[float, float] | None = None,
    decoupling: str | None = None,
) -> ResponsePSD:
    """``S_y(f) = |H(f)|^2 S_z(f)`` with ``S_z(f) = G_d(f / V) / V`` (one-sided, m^2/Hz).

    ``road`` is an ISO 8608 class letter, ``G_d(n0)`` (m^3), or an ISO 8608 :class:`Road`
    (its ``G_d(n0)``, waviness, band and, if ``speed`` is None, constant speed are used).
    ``waviness`` w of a class letter or ``G_d(n0)`` (default ISO 8608's 2); a Road carries its
    own, and a different one given here is refused (``band`` narrows a Road's band).
    ``speed`` V in m/s. ``band`` ``(n_min, n_max)`` cycles/m: ``S_z = 0`` outside (default ISO
    8608's 0.011-2.83, the band of generated roads). Several contacts on one track (``inputs``
    with m columns) need ``offsets``: the distance (m) of each contact behind the first
    (``(0, wheelbase)``); the rear sees the front's input delayed by ``offset / V``, so
    ``H = sum_c H_c e^{-i w offset_c / V}`` (fully coherent inputs).
    """
    if isinstance(road, Road):
        rnd = road.spectral_part()
        g0, w, lo_hi = rnd.g0, rnd.waviness, rnd.narrowed_band(band)
        if waviness is not None and as_float("waviness", waviness, positive=True) != w:
            raise ValueError(
                f"waviness: the road was generated with waviness {w:g}, got {waviness:g}; give the waviness to "
                "Road.iso8608, or pass the road's G_d(n0) instead of the road"
            )
        if speed is None:
            if not isinstance(road.speed, ConstantSpeed):
                raise TypeError("speed: the road has a speed history; give a constant speed")
            speed = road.speed.value
    else:
        g0, _ = g0_of("road", road)
        w = 2.0 if waviness is None else as_float("waviness", waviness, positive=True)
        lo_hi = as_band("band", ISO8608_BAND if band is None else band)
    if speed is None:
        raise TypeError("speed: expected a speed in m/s")
    v = as_float("speed", speed, positive=True)
    if not v >= np.finfo(np.float64).tiny:  # n = f / V of a subnormal speed overflows
        raise ValueError(f"speed: {v:g} m/s is below the normal float64 range")
    fr, h_total = track_transfer(model, frequencies, v, outputs=outputs, inputs=inputs, offsets=offsets, decoupling=decoupling)
    n = fr.frequency / v
    inside = (n >= lo_hi[0]) & (n <= lo_hi[1])
    s_z = np.zeros_like(n)
    with np.errstate(over="ignore", invalid="ignore"):
        if np.any(inside):
            s_z[inside] = iso8608_psd(n[inside], g0, w) / v
        s = np.abs(h_total) ** 2 * s_z[:, None]
    unfinite = ~np.all(np.isfinite(s), axis=1)
    if np.any(unfinite):
        i = int(np.flatnonzero(unfinite)[0])
        raise ValueError(
            f"road: the response PSD at {fr.frequency[i]:.4g} Hz ({n[i]:.4g} cycles/m) is beyond float64 (the road's "
            f"{s_z[i]:.3g} m^2/Hz from G_d(n0) = {g0:g} m^3, waviness {w:g}); narrow the band"
        )
    return ResponsePSD(
        frequency=fr.frequency,
        S=_readonly(s),
        S_z=_readonly(s_z),
        H=_readonly(h_total, np.complex128),
        outputs=fr.outputs,
        speed=v,
    )


def rms_from_psd(frequency: Any, psd: Any, weight: Any = None) -> float | FloatArray:
    """``sqrt(int W(f) S(f) df)`` by the composite trapezoidal rule on the given grid.

    ``frequency`` (n_f,) Hz, strictly increasing; ``psd`` (n_f,) or (n_f, n_out) one-sided;
    ``weight`` (n_f,) an optional power weighting (``|W(f)|^2`` of a frequency weighting). The
    rule's error is ``-(1/12) sum h^3 (W S)''``: second order in the spacing, the caller's grid
    must resolve the resonance peaks (a few points per half-power bandwidth ``2 zeta f_n``).
    Returns a float for 1-D ``psd``, else one value per column.
    """
    f = as_vector("frequency", frequency)
    if f.size < 2 or not np.all(np.diff(f) > 0.0):
        raise ValueError("frequency: expected at least 2 strictly increasing frequencies")
    s = np.asarray(psd, dtype=np.float64)
    if s.shape[:1] != (f.size,) or s.ndim > 2:
        raise ValueError(f"psd: expected shape ({f.size},) or ({f.size}, n_out), got {s.shape}")
    if not np.all(np.isfinite(s)) or np.any(s < 0.0):
        raise ValueError("psd: values must be finite and >= 0")
    if weight is not None:
        wt = as_vector("weight", weight, length=f.size)
        if np.any(wt < 0.0):
            raise ValueError("weight: a power weighting must be >= 0")
        s = s * (wt[:, None] if s.ndim == 2 else wt)
    area = np.trapezoid(s, f, axis=0)
    if s.ndim == 1:
        return float(np.sqrt(area))
    out: FloatArray = np.sqrt(area)
    return out
