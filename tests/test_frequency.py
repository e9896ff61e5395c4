"""Frequency response against closed forms, independently built state-space models (SciPy and
python-control), the modal solution for classical damping, and time simulation (scipy lsim)."""

import math
import re
import warnings

import numpy as np
import pytest
import scipy.integrate
import scipy.signal
from tractor_fem import DecouplingWarning, SingularSystemError, SuspensionModel, forced_response, modal_analysis
from tractor_fem.frequency import (
    frequency_response,
    magnitude_db,
    phase_deg,
    response_psd,
    rms_from_psd,
    steady_state,
    track_transfer,
)
from tractor_fem.road import ISO8608_BAND, Road, iso8608_psd, iso8608_variance

EPS = np.finfo(float).eps
M1, C1, K1 = 120.0, 900.0, 4.0e4  # 1-DOF: f_n = 2.91 Hz, zeta = 0.205


def chain10(damping=None):
    masses = np.linspace(100.0, 300.0, 10)
    model = SuspensionModel.chain(
        masses, np.full(9, 2.0e4), np.full(9, 300.0), np.r_[np.zeros(9), 1.0e5], np.r_[np.zeros(9), 500.0]
    )
    return model if damping is None else model.with_damping(damping(model))


def state_space_ground(model):
    """First-order form without input derivative, built here: with y = x' - M^-1 B_g z,
    x' = y + M^-1 B_g z, y' = M^-1 (K_g z - B (y + M^-1 B_g z) - K x); outputs x."""
    m, b, k = model.mass, model.damping, model.stiffness
    n = model.n_dof
    kg, bg = k @ np.ones(n), b @ np.ones(n)
    mi = np.linalg.inv(m)
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-mi @ k, -mi @ b]])
    bs = np.concatenate([mi @ bg, mi @ (kg - b @ mi @ bg)])[:, None]
    c = np.hstack([np.eye(n), np.zeros((n, n))])
    return a, bs, c, np.zeros((n, 1))


# ---- closed forms -----------------------------------------------------------------------------


def test_one_dof_base_excitation_closed_form():
    model = SuspensionModel(M1, C1, K1)
    f = np.geomspace(0.01, 100.0, 301)
    w = 2 * np.pi * f
    fr = frequency_response(model, f, outputs=["x", "v", "a", "tyre"])
    assert fr.outputs == ("x0", "v0", "a0", "x0-z0") and fr.inputs == ("z0",)
    t = (K1 + 1j * C1 * w) / (K1 - M1 * w**2 + 1j * C1 * w)
    # a 1x1 solve: a few rounding errors of the dynamic stiffness, relative to its largest term
    tol = 16 * EPS * (K1 + M1 * w**2 + C1 * w) / np.abs(K1 - M1 * w**2 + 1j * C1 * w)
    np.testing.assert_array_less(np.abs(fr.H[:, 0, 0] / t - 1), tol)
    np.testing.assert_allclose(fr.H[:, 1, 0], 1j * w * fr.H[:, 0, 0], rtol=4 * EPS)
    np.testing.assert_allclose(fr.H[:, 2, 0], -(w**2) * fr.H[:, 0, 0], rtol=4 * EPS)
    np.testing.assert_allclose(fr.H[:, 3, 0], fr.H[:, 0, 0] - 1, atol=4 * EPS * np.max(np.abs(t)))
    # the textbook transmissibility in r = f/f_n and zeta
    r = w / math.sqrt(K1 / M1)
    zeta = C1 / (2 * math.sqrt(K1 * M1))
    mag = np.sqrt((1 + (2 * zeta * r) ** 2) / ((1 - r**2) ** 2 + (2 * zeta * r) ** 2))
    phase = np.degrees(np.arctan(2 * zeta * r) - np.arctan2(2 * zeta * r, 1 - r**2))
    np.testing.assert_allclose(fr.magnitude_db()[:, 0, 0], 20 * np.log10(mag), atol=1e-10)
    np.testing.assert_allclose(fr.phase_deg()[:, 0, 0], phase, atol=1e-9)
    # force input: the receptance 1 / (k - m w^2 + i c w)
    fr_force = frequency_response(model, f, inputs=0)
    assert fr_force.inputs == ("F0",) and not fr_force.ground
    np.testing.assert_allclose(fr_force.H[:, 0, 0], 1 / (K1 - M1 * w**2 + 1j * C1 * w), rtol=1e-13)


def test_magnitude_and_phase_helpers():
    h = np.array([1.0, 10.0j, -0.1, 0.0])
    np.testing.assert_allclose(magnitude_db(h)[:3], [0.0, 20.0, -20.0], atol=1e-12)
    assert magnitude_db(h)[3] == -np.inf
    np.testing.assert_allclose(phase_deg(np.exp(1j * np.linspace(0, 3 * np.pi, 50))), np.degrees(np.linspace(0, 3 * np.pi, 50)))


# ---- state-space oracles ------------------------------------------------------------------------


def test_paper_model_against_scipy_freqresp():
    model = SuspensionModel.paper()
    a, bs, c, d = state_space_ground(model)
    f = np.geomspace(0.02, 50.0, 400)
    s = 2j * np.pi * f
    h = frequency_response(model, f).H[:, :, 0]

    def scale(x):  # coefficients of prod (s + |lambda_j|): the size of the characteristic polynomial's terms
        return np.poly(-np.abs(np.linalg.eigvals(x))).real

    for i in range(model.n_dof):
        sys = scipy.signal.StateSpace(a, bs, c[i : i + 1], d[i : i + 1])
        with warnings.catch_warnings():
            # D = 0: the numerator's leading coefficient is zero up to rounding, and SciPy warns
            # as it trims it (relative degree >= 1, not an ill-conditioned numerator)
            warnings.simplefilter("ignore", scipy.signal.BadCoefficients)
            _, ref = scipy.signal.freqresp(sys, 2 * np.pi * f)
        # freqresp goes through the transfer function's polynomials (ss2tf: char. polynomials of A
        # and A - B C, subtracted for the numerator). First-order bound of its rounding: eps times
        # the size of the coefficients' terms over the polynomial's value, numerator and
        # denominator, times (number of states) x 16 for the accumulation in poly().
        ab = a - bs @ c[i : i + 1]
        num = np.poly(ab) - np.poly(a)
        bound = EPS * (
            np.polyval(scale(ab) + scale(a), np.abs(s)) / np.abs(np.polyval(num, s))
            + np.polyval(scale(a), np.abs(s)) / np.abs(np.polyval(np.poly(a), s))
        )
        np.testing.assert_array_less(np.abs(h[:, i] - ref) / np.abs(ref), 16 * a.shape[0] * bound)


def test_ten_dof_chain_against_python_control_state_space():
    control = pytest.importorskip("control")
    model = chain10()
    a, bs, c, d = state_space_ground(model)
    f = np.geomspace(0.02, 50.0, 80)
    s = 2j * np.pi * f
    h = frequency_response(model, f).H[:, :, 0]
    # python-control evaluates C (sI - A)^-1 B + D by a linear solve. (scipy.signal.freqresp goes
    # through transfer-function polynomials, which at 20 states are ill-conditioned: it warns
    # BadCoefficients and is off by O(1).) Both solves are backward stable: the normwise
    # difference is bounded by a small multiple of n eps cond(sI - A) |H|.
    sys = control.ss(a, bs, c, d)
    for sk, hk in zip(s, h):
        ref = np.asarray(sys(sk))[:, 0]
        cond = np.linalg.cond(sk * np.eye(a.shape[0]) - a)
        assert np.max(np.abs(hk - ref)) <= 8 * a.shape[0] * EPS * cond * np.max(np.abs(ref))


def test_outputs_deflections_and_labels():
    model = SuspensionModel.paper()
    f = np.linspace(0.1, 5.0, 30)
    fr = frequency_response(model, f, outputs=["x", "deflection", ("deflection", 0, 1), "tyre", ("a", 1), ("tyre", 0)])
    # the links as forced_response's suspension pairs: x_i - x_j for i < j
    assert fr.outputs == ("x0", "x1", "x0-x1", "x0-x1", "x0-z0", "a1", "x0-z0")
    x = fr.H[:, :2, 0]
    np.testing.assert_allclose(fr.H[:, 2, 0], x[:, 0] - x[:, 1], rtol=1e-14, atol=1e-15)
    np.testing.assert_array_equal(fr.H[:, 3, 0], fr.H[:, 2, 0])
    np.testing.assert_allclose(fr.H[:, 4, 0], x[:, 0] - 1, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(fr.H[:, 5, 0], -((2 * np.pi * f) ** 2) * x[:, 1], rtol=1e-14)
    assert fr.output_index("x0-x1") == 2
    # the reverse pair is the negative, with its own label
    rev = frequency_response(model, f, outputs=("deflection", 1, 0))
    assert rev.outputs == ("x1-x0",)
    np.testing.assert_array_equal(rev.H[:, 0, 0], -fr.H[:, 2, 0])


class Cosine:
    """Ground input z = Z cos(w t) (a GroundInput: displacement and exact velocity)."""

    def __init__(self, amplitude, omega):
        self.amplitude, self.omega = amplitude, omega

    def displacement(self, t):
        return self.amplitude * np.cos(self.omega * t)

    def velocity(self, t):
        return -self.amplitude * self.omega * np.sin(self.omega * t)


def branched():
    """A body (coordinate 0) on two wheels (1 and 2), each on its tyre: not a chain, so its links
    (0, 1) and (0, 2) are not the consecutive pairs (0, 1), (1, 2)."""
    k, b, kt, bt = 2.0e4, 1.5e3, 2.0e5, 100.0
    link = lambda c, g: np.array([[2 * c, -c, -c], [-c, c + g, 0.0], [-c, 0.0, c + g]])
    return SuspensionModel(np.diag([500.0, 40.0, 45.0]), link(b, bt), link(k, kt))


@pytest.mark.parametrize("name", ["paper", "chain10", "branched"])
def test_deflections_are_the_fourier_counterparts_of_forced_response(name):
    # Harmonic ground input z = Z cos(w t): the steady state of forced_response's deflections
    # (suspension x_i - x_j over its pairs, tyre x_c - z over its contacts) is Re(H Z e^{i w t})
    # with H of the deflection outputs of the same name, in sign and in magnitude; both take the
    # model's links by default (the branched model's are not consecutive coordinates).
    model = {"paper": SuspensionModel.paper, "chain10": chain10, "branched": branched}[name]()
    f, z = 0.8, 0.02
    w, period = 2 * np.pi * f, 1 / f
    # Started on the steady state (the paper's slowest mode decays at 1.7e-3 1/s: no horizon
    # would let a transient die out), 30 periods of 40 cubic elements each (200 for the branched
    # model's 11 Hz wheel modes, h = 6 ms against their 69 1/s).
    per_period = 200 if name == "branched" else 40
    x0, v0 = (steady_state(model, f, z, [0.0], outputs=q)[0] for q in ("x", "v"))
    resp = forced_response(
        model, (0.0, 30 * period), 30 * per_period, initial=(x0, v0), ground=Cosine(z, w), decoupling="coupled", order=3
    )
    chain_links = tuple((i, i + 1) for i in range(model.n_dof - 1))
    assert resp.suspension_pairs == (((0, 1), (0, 2)) if name == "branched" else chain_links)
    contacts = {"paper": ((0, 0),), "chain10": ((model.n_dof - 1, 0),), "branched": ((1, 0), (2, 0))}[name]
    assert resp.contacts == contacts
    last = resp.t >= resp.t[-1] - period * (1 + 1e-12)
    time_domain = np.hstack([resp.suspension_deflection[last], resp.tyre_deflection[last]])
    scale = np.max(np.abs(time_domain), axis=0)
    named = [("deflection", i, j) for i, j in resp.suspension_pairs] + [("tyre", c, k) for c, k in resp.contacts]
    for outputs in (["deflection", "tyre"], named):
        fr = frequency_response(model, f, outputs=outputs)
        assert fr.outputs == tuple(f"x{i}-x{j}" for i, j in resp.suspension_pairs) + tuple(f"x{c}-z{k}" for c, k in resp.contacts)
        steady = np.real(fr.H[0, :, 0][None, :] * z * np.exp(1j * w * resp.t[last])[:, None])
        # nodal superconvergence O(h^6) of the cubic elements at w h = 2 pi / 40: 1e-9 of the
        # amplitude measured; a flipped sign would be off by twice the amplitude
        np.testing.assert_array_less(np.max(np.abs(steady - time_domain), axis=0), 1e-7 * scale)


def test_a_deflection_of_a_coordinate_against_itself_is_refused_like_forced_response():
    model = SuspensionModel.paper()
    with pytest.raises(ValueError, match=r"^outputs: \('deflection', 0, 0\) must be two different coordinates in 0..1$"):
        frequency_response(model, [1.0], outputs=[("deflection", 0, 0)])
    with pytest.raises(ValueError, match=r"^suspension\[0\]: \(0, 0\) must be two different coordinates"):
        forced_response(model, (0.0, 1.0), 10, initial=([0.0, 0.0], [0.0, 0.0]), ground=Cosine(0.01, 1.0), suspension=[(0, 0)])


def test_two_contacts_and_influence_matrix_forms():
    model = SuspensionModel.paper()
    n = model.n_dof
    f = np.linspace(0.0, 4.0, 21)
    one = frequency_response(model, f)
    # the influence-matrix form with r = 1 is "ground"
    np.testing.assert_array_equal(frequency_response(model, f, inputs=np.ones((n, 1))).H, one.H)
    # two columns that split r = 1 sum to the single input (superposition)
    kr, br = model.stiffness @ np.ones(n), model.damping @ np.ones(n)
    kg = np.column_stack([0.3 * kr, 0.7 * kr])
    bg = np.column_stack([0.3 * br, 0.7 * br])
    two = frequency_response(model, f, inputs=(kg, bg))
    np.testing.assert_allclose(two.H.sum(axis=2), one.H[:, :, 0], rtol=1e-13, atol=1e-16)


def _exact_outputs(model, f, fr, r):
    """The outputs of ``fr`` (labels ``xi``, ``xi-xj``, ``xi-zc``) solved in absolute terms in
    40-digit arithmetic, where the cancellation of ``X ~ R`` below the resonances is harmless,
    and per frequency and contact the smaller of ``max |X|`` and ``max |X - R|``."""
    import mpmath as mp

    n = model.n_dof
    rows = []
    for label in fr.outputs:
        cx, cz = np.zeros(n), np.zeros(r.shape[1])
        head, _, tail = label.partition("-")
        cx[int(head[1:])] = 1.0
        if tail.startswith("x"):
            cx[int(tail[1:])] = -1.0
        elif tail.startswith("z"):
            cz[int(tail[1:])] = -1.0
        rows.append((cx, cz))
    out = np.empty((f.size, len(rows), r.shape[1]), dtype=complex)
    smaller = np.empty((f.size, r.shape[1]))
    with mp.workdps(40):
        m, b, k, rr = (mp.matrix(a.tolist()) for a in (model.mass, model.damping, model.stiffness, r))
        for p, fp in enumerate(f):
            if fp == 0.0:  # X = R exactly: no solve (its 40-digit rounding is not what 0 Hz gives)
                smaller[p] = 0.0
                out[p] = [[cx @ r[:, c] + cz[c] for c in range(r.shape[1])] for cx, cz in rows]
                continue
            w = 2 * mp.pi * mp.mpf(float(fp))
            force = (k + 1j * w * b) * rr
            for c in range(r.shape[1]):
                x = mp.lu_solve(k - w**2 * m + 1j * w * b, force.column(c))
                smaller[p, c] = min(max(abs(v) for v in x), max(abs(x[i] - rr[i, c]) for i in range(n)))
                for o, (cx, cz) in enumerate(rows):
                    out[p, o, c] = complex(mp.fsum(cx[i] * x[i] for i in range(n)) + cz[c])
    return out, smaller


@pytest.mark.parametrize("name", ["paper", "quarter_car", "tractor_chain"])
def test_deflections_far_below_the_resonances_keep_their_relative_accuracy(name):
    """Below the resonances X = R + O(w^2 / w_n^2): a deflection taken from the absolute X
    cancels: before, deflections were 100 % off at 1e-8 Hz and 2e-6 at 1e-4 Hz (tractor_chain).
    Solved relative to the ground where that solution is the smaller, every output is within a
    backward-stable solve's normwise error, 2 n eps cond(D) min(max|X|, max|X - R|), plus the
    rounding of its own sum (4 eps of itself), at every frequency, through "ground" and a matrix
    R: a deflection errs relative to the motion against the ground, not to the ground's."""
    model = getattr(SuspensionModel, name)()
    n = model.n_dof
    f = np.r_[0.0, np.logspace(-8, 2, 21)]
    omega = 2 * np.pi * f
    dyn = model.stiffness[None] - omega[:, None, None] ** 2 * model.mass + 1j * omega[:, None, None] * model.damping
    cond = np.linalg.cond(dyn)
    r_split = np.column_stack([0.3 * np.ones(n), 0.7 * np.ones(n)])
    for inputs, r in [("ground", np.ones((n, 1))), (r_split, r_split)]:
        fr = frequency_response(model, f, inputs=inputs, outputs=["deflection", "tyre", "x"])
        exact, smaller = _exact_outputs(model, f, fr, r)
        bound = 2 * n * EPS * cond[:, None, None] * smaller[:, None, :] + 4 * EPS * np.abs(exact)
        assert np.all(np.abs(fr.H - exact) <= bound)  # at f = 0 equal: every deflection exactly 0


def _stiff_chain_on_a_soft_spring():
    """Five masses, stiff links (3e4-3e6 N/m), a soft ground spring (1e2-1e3), B = 0.0131 K: the
    soft mode's B_i = b w_i^2 lies far below the rounding of phi_i^T B phi_i."""
    rng = np.random.default_rng(11)
    masses, links, ground = rng.uniform(50, 3000, 5), rng.uniform(1e4, 1e6, 4) * np.pi, rng.uniform(1e2, 1e3)
    k = np.zeros((5, 5))
    for i, kk in enumerate(links):
        k[i : i + 2, i : i + 2] += kk * np.array([[1.0, -1.0], [-1.0, 1.0]])
    k[-1, -1] += ground
    return SuspensionModel(np.diag(masses), 0.0131 * k, k)


@pytest.mark.parametrize("name", ["tractor_chain", "stiff_chain"])
def test_the_diagonal_decoupling_of_classical_damping_is_exact_far_below_the_resonances_too(name):
    # Phi diag(1 / den) Phi^T F cancelled as the absolute X did: deflections 1e-8 off at 1e-3 Hz,
    # 22 % at 1e-7 Hz (tractor_chain), where the departure was warned of as damping coupling that
    # is not small; the stiff chain's B - B_d, zero but for the rounding of its soft B_i, grew as
    # 1 / f in the relative form before that rounding was allowed for (1e-4 at 1e-10 Hz)
    if name == "tractor_chain":
        base = SuspensionModel.tractor_chain()
        model = base.with_damping(0.3 * base.mass + 1e-3 * base.stiffness)
    else:
        model = _stiff_chain_on_a_soft_spring()
    n = model.n_dof
    f = np.r_[0.0, np.logspace(-10, 2, 25)]
    omega = 2 * np.pi * f
    dyn = model.stiffness[None] - omega[:, None, None] ** 2 * model.mass + 1j * omega[:, None, None] * model.damping
    cond = np.linalg.cond(dyn)
    fr, warned = _decoupled(model, f, "diagonal", outputs=["deflection", "tyre", "x"])
    assert not warned
    exact, smaller = _exact_outputs(model, f, fr, np.ones((n, 1)))
    # eigh and the modal sums, backward stable: as _check_modal_equals_exact allows
    bound = 64 * n * EPS * cond[:, None, None] * smaller[:, None, :] + 4 * EPS * np.abs(exact)
    assert np.all(np.abs(fr.H - exact) <= bound)


# ---- modal approximations -----------------------------------------------------------------------


def _decoupled(model, f, decoupling, **kw):
    """``frequency_response(..., decoupling=)`` and whether it gave a DecouplingWarning."""
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always", DecouplingWarning)
        fr = frequency_response(model, f, decoupling=decoupling, **kw)
    return fr, any(issubclass(w.category, DecouplingWarning) for w in rec)


def _check_modal_equals_exact(model, decoupling):
    f = np.geomspace(0.02, 50.0, 200)
    exact = frequency_response(model, f, outputs=["x", "a"])
    modal, warned = _decoupled(model, f, decoupling, outputs=["x", "a"])
    assert not warned  # a decoupling that drops nothing is not warned about
    assert modal.decoupling == decoupling and exact.decoupling is None
    dyn = model.stiffness[None] - (2 * np.pi * f)[:, None, None] ** 2 * model.mass + 2j * np.pi * f[:, None, None] * model.damping
    cond = np.linalg.cond(dyn)
    # both backward stable (LU vs eigh): normwise within a small multiple of n eps cond |H|
    err = np.max(np.abs(modal.H - exact.H), axis=(1, 2))
    assert np.all(err <= 64 * model.n_dof * EPS * cond * np.max(np.abs(exact.H), axis=(1, 2)))


def test_diagonal_decoupling_equals_exact_for_rayleigh_damping():
    _check_modal_equals_exact(chain10(lambda m: 0.8 * m.mass + 2e-3 * m.stiffness), "diagonal")


def test_rayleigh_quotient_equals_exact_for_rayleigh_damping_and_unit_masses():
    # the paper's quotient phi^T B phi / phi^T phi is the modal damping only where M = I
    model = SuspensionModel.chain(np.ones(10), np.full(9, 200.0), np.zeros(9), np.r_[np.zeros(9), 1e3], np.zeros(10))
    _check_modal_equals_exact(model.with_damping(0.3 * model.mass + 4e-3 * model.stiffness), "rayleigh")
    with pytest.raises(AssertionError):  # and not with the masses of chain10
        _check_modal_equals_exact(chain10(lambda m: 0.8 * m.mass + 2e-3 * m.stiffness), "rayleigh")


def test_classical_damping_diagonal_is_exact_and_rayleigh_only_for_unit_mass():
    # the paper's K, M = diag(425, 225), B = 0.05 M + 0.002 K: Phi^T B Phi is diagonal
    paper = SuspensionModel.paper()
    k = paper.stiffness
    f = np.geomspace(0.02, 50.0, 400)

    def rel_errors(m):
        model = SuspensionModel(m, 0.05 * m + 0.002 * k, k)
        exact = frequency_response(model, f).H
        big = np.max(np.abs(exact))
        out = []
        for d in ("diagonal", "rayleigh"):
            fr, warned = _decoupled(model, f, d)
            err = float(np.max(np.abs(fr.H - exact)) / big)
            assert warned == (err > 0.01)  # the DecouplingWarning's level, 1 % of max|H|
            out.append(err)
        return tuple(out)

    diagonal, rayleigh = rel_errors(np.diag([425.0, 225.0]))
    assert diagonal < 1e-13
    assert rayleigh > 0.99  # the quotient against the identity: 99.7 % of max|H| off
    # M = I: phi^T phi = phi^T M phi = 1, the quotient is the modal damping
    diagonal, rayleigh = rel_errors(np.eye(2))
    assert diagonal < 1e-13 and rayleigh < 1e-13
    # M = 3 I is not enough: phi^T phi = 1/3, the quotient is 3 (a + b w_i^2)
    diagonal, rayleigh = rel_errors(3.0 * np.eye(2))
    assert diagonal < 1e-13 and rayleigh > 0.5
    model = SuspensionModel(3.0 * np.eye(2), 0.15 * np.eye(2) + 0.002 * k, k)
    ma_d, ma_r = (modal_analysis(model, decoupling=d) for d in ("diagonal", "rayleigh"))
    np.testing.assert_allclose(ma_d.modal_damping, 0.05 + 0.002 * ma_d.omega2, rtol=1e-13)
    np.testing.assert_allclose(ma_r.modal_damping, 3.0 * ma_d.modal_damping, rtol=1e-13)


def test_modal_differs_from_exact_for_the_paper_damping():
    # non-proportional damping: the decoupling drops coupling, visibly near the resonances
    model = SuspensionModel.paper()
    f = np.linspace(0.2, 1.5, 200)
    exact = frequency_response(model, f).H
    # before: no warning, though the quotient's peak is 288 times too low
    with pytest.warns(DecouplingWarning, match=r"^decoupling='rayleigh' .* differ from the exact ones by up to 99\.\d % "):
        modal = frequency_response(model, f, decoupling="rayleigh").H
    assert np.max(np.abs(modal - exact)) > 0.1 * np.max(np.abs(exact))


# ---- steady state -------------------------------------------------------------------------------


def test_steady_state_satisfies_the_equation_of_motion():
    model = chain10()
    f, u = 1.7, 0.02 * np.exp(0.4j)
    t = np.linspace(0.0, 2.0, 57)
    x, v, a = (steady_state(model, f, u, t, outputs=q) for q in ("x", "v", "a"))
    w = 2 * np.pi * f
    z = np.real(u * np.exp(1j * w * t))
    zd = np.real(1j * w * u * np.exp(1j * w * t))
    n = model.n_dof
    rhs = np.outer(z, model.stiffness @ np.ones(n)) + np.outer(zd, model.damping @ np.ones(n))
    res = a @ model.mass + v @ model.damping + x @ model.stiffness - rhs
    scale = np.abs(a) @ model.mass + np.abs(v) @ np.abs(model.damping) + np.abs(x) @ np.abs(model.stiffness) + np.abs(rhs)
    cond = np.linalg.cond(model.stiffness - w**2 * model.mass + 1j * w * model.damping)
    assert np.max(np.abs(res) / scale) <= 16 * n * EPS * cond


def test_steady_state_matches_lsim_after_the_transient_for_a_delayed_rear_contact():
    # two contacts on one track (front under mass 0, rear under mass 1, wheelbase L): a
    # harmonic road through Road and Road.at_offset, simulated by lsim from rest.
    m = np.diag([300.0, 400.0])
    kf, kr, bf, br, k12, b12 = 8e4, 9e4, 800.0, 900.0, 3e4, 600.0
    k = np.array([[kf + k12, -k12], [-k12, kr + k12]])
    b = np.array([[bf + b12, -b12], [-b12, br + b12]])
    model = SuspensionModel(m, b, k)
    kg, bg = np.diag([kf, kr]), np.diag([bf, br])
    speed, wavelength, wheelbase = 3.0, 1.9, 2.3
    front = Road.harmonic(0.01, wavelength, speed=speed)
    rear = front.at_offset(wheelbase)
    f = speed / wavelength
    period = 1 / f
    dt = period / 400
    t = np.arange(0.0, 40 * period, dt)  # slowest decay rate here >= 2 1/s: e^-2T_end < 1e-20
    u = np.column_stack([front.displacement(t), rear.displacement(t), front.velocity(t), rear.velocity(t)])
    mi = np.linalg.inv(m)
    a_ss = np.block([[np.zeros((2, 2)), np.eye(2)], [-mi @ k, -mi @ b]])
    b_ss = np.vstack([np.zeros((2, 4)), mi @ np.hstack([kg, bg])])
    _, y, _ = scipy.signal.lsim((a_ss, b_ss, np.hstack([np.eye(2), np.zeros((2, 2))]), np.zeros((2, 4))), u, t)
    # the complex amplitude of the last 5 periods, by least squares on cos and sin
    last = t >= t[-1] - 5 * period
    basis = np.column_stack([np.cos(2 * np.pi * f * t[last]), -np.sin(2 * np.pi * f * t[last])])
    coef = np.linalg.lstsq(basis, y[last], rcond=None)[0]
    amp_lsim = coef[0] + 1j * coef[1]
    psd = response_psd(model, "D", speed, [f], inputs=(kg, bg), offsets=(0.0, wheelbase))
    amp = 0.01 * psd.H[0]
    # lsim holds the input linear between samples: relative error <= (w dt)^2 / 8 = 3.1e-5 of the
    # input, carried through the (bounded, |H| <= 2 here) response
    np.testing.assert_allclose(amp_lsim, amp, rtol=2 * (2 * np.pi / 400) ** 2 / 8 * 4, atol=1e-12)
    # and the direct oracle: steady_state with the delayed phase on the rear input
    ss = steady_state(model, f, [0.01, 0.01 * np.exp(-2j * np.pi * f * wheelbase / speed)], t[last], inputs=(kg, bg))
    np.testing.assert_allclose(ss, y[last], atol=1e-4 * 0.01)


# ---- random-road response ---------------------------------------------------------------------


def test_response_psd_is_h_squared_times_the_temporal_road_psd():
    model = SuspensionModel.paper()
    speed = 10 / 3.6
    f = np.geomspace(0.01, 20.0, 500)
    out = response_psd(model, "D", speed, f, outputs=["x", "a"])
    h = frequency_response(model, f, outputs=["x", "a"]).H[:, :, 0]
    n = f / speed
    inside = (n >= ISO8608_BAND[0]) & (n <= ISO8608_BAND[1])
    s_z = np.where(inside, iso8608_psd(n, "D") / speed, 0.0)
    np.testing.assert_allclose(out.S_z, s_z, rtol=1e-15)
    np.testing.assert_allclose(out.S, np.abs(h) ** 2 * s_z[:, None], rtol=1e-14)
    # S_z(f) df = G_d(n) dn: the temporal PSD integrates to the road's height variance. The
    # integrand is smooth (n^-2) on the band: trapezoid on a fine geometric grid, error
    # ~ (h^2/12) max |S''|/S relative ~ 1e-7.
    fb = np.geomspace(speed * ISO8608_BAND[0], speed * ISO8608_BAND[1], 20001)
    sz = response_psd(model, 1024e-6, speed, fb).S_z
    assert rms_from_psd(fb, sz) ** 2 == pytest.approx(iso8608_variance("D"), rel=1e-6)


def test_response_psd_from_a_generated_road_uses_its_band_and_speed():
    model = SuspensionModel.paper()
    road = Road.iso8608(g0=300e-6, road_class=None, waviness=2.5, band=(0.05, 2.0), speed=2.0, length=500.0, seed=3)
    f = np.linspace(0.05, 5.0, 100)
    a = response_psd(model, road, None, f)
    b = response_psd(model, 300e-6, 2.0, f, waviness=2.5, band=(0.05, 2.0))
    np.testing.assert_array_equal(a.S, b.S)
    np.testing.assert_allclose(a.S_z, road.temporal_psd(f), rtol=1e-15)
    # the road's own waviness may be repeated; another is refused (it was ignored: w = 2 gave
    # the w = 2.5 road's PSD)
    np.testing.assert_array_equal(response_psd(model, road, None, f, waviness=2.5).S, a.S)
    with pytest.raises(ValueError, match=r"^waviness: the road was generated with waviness 2.5, got 2; give"):
        response_psd(model, road, None, f, waviness=2.0)
    # a G_d(n0) takes ISO 8608's waviness 2 by default
    np.testing.assert_array_equal(response_psd(model, 300e-6, 2.0, f).S, response_psd(model, 300e-6, 2.0, f, waviness=2.0).S)
    # a band narrows the road's own: the road has nothing outside its band, which a wider band
    # put back (S_z of the class where the road has none, a_w 58 % high on a quarter car)
    np.testing.assert_array_equal(response_psd(model, road, None, f, band=ISO8608_BAND).S_z, a.S_z)
    narrow = response_psd(model, road, None, f, band=(0.011, 1.0))
    np.testing.assert_array_equal(narrow.S_z, np.where(f / 2.0 <= 1.0, a.S_z, 0.0))
    with pytest.raises(ValueError, match=r"^band: 2\.5-2\.83 cycles/m does not overlap the road's band 0\.05-2 cycles/m"):
        response_psd(model, road, None, f, band=(2.5, 2.83))
    for bad in (0.0, -1.0, math.nan):
        with pytest.raises(ValueError, match=r"^speed: must be"):
            track_transfer(model, f, bad)


def test_rms_from_psd_against_the_white_noise_closed_form():
    # force input of one-sided PSD S0 (N^2/Hz) on a 1-DOF: var x = S0 / (4 k c)
    model = SuspensionModel(M1, C1, K1)
    s0 = 2.0e4
    f_n = math.sqrt(K1 / M1) / (2 * math.pi)
    f = np.linspace(0.0, 40 * f_n, 40001)  # 1000 points per half-power bandwidth
    h = frequency_response(model, f, inputs=0).H[:, 0, 0]
    rms = rms_from_psd(f, np.abs(h) ** 2 * s0)
    tail = scipy.integrate.quad(lambda x: s0 / abs(K1 - M1 * (2 * math.pi * x) ** 2 + 2j * math.pi * x * C1) ** 2, f[-1], np.inf)[
        0
    ]
    # trapezoid: g'(0) = 0 and g'(f_max) ~ 1e-13, so Euler-Maclaurin leaves O(h^4): < 1e-9 here
    assert rms**2 + tail == pytest.approx(s0 / (4 * K1 * C1), rel=1e-8)
    # a power weighting multiplies the integrand; 2-D PSDs give one value per column
    assert rms_from_psd(f, np.abs(h) ** 2 * s0, np.full(f.size, 4.0)) == pytest.approx(2 * rms, rel=1e-14)
    both = rms_from_psd(f, np.column_stack([np.abs(h) ** 2 * s0, np.abs(h) ** 2 * 4 * s0]))
    np.testing.assert_allclose(both, [rms, 2 * rms], rtol=1e-14)


# ---- bad input ----------------------------------------------------------------------------------


def test_bad_input_messages():
    model = SuspensionModel.paper()
    # found by a review: NumPy's own errors for ragged lists, inf/NaN returned with RuntimeWarnings
    with pytest.raises(
        ValueError, match=r"^frequencies: expected a 1-D array of numbers, got a ragged nested sequence \[\[1\], \[1, 2\]\]$"
    ):
        frequency_response(model, [[1], [1, 2]])
    with pytest.raises(ValueError, match="^amplitude: expected 1 value or one per input \\(1\\), got a ragged nested sequence$"):
        steady_state(model, 1.0, [[1], [1, 2]], [0.0])
    with pytest.raises(ValueError, match="^t: expected a 1-D array of numbers, got a ragged nested sequence"):
        steady_state(model, 1.0, 1.0, [[0], [1, 2]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning on the way
        with pytest.raises(ValueError, match="^amplitude: the steady state H\\(f\\) U overflows float64$"):
            steady_state(model, 100.0, 1e308, [0.0], outputs="a")
        with pytest.raises(ValueError, match=r"^road: the response PSD at 0.05 Hz \(0.01667 cycles/m\) is beyond float64"):
            response_psd(model, "D", 3.0, [0.05, 1.0], waviness=1e3)
    with pytest.raises(ValueError, match="^frequencies: must be >= 0"):
        frequency_response(model, [-1.0, 1.0])
    with pytest.raises(ValueError, match="^frequencies: entry 1 is not finite"):
        frequency_response(model, [1.0, np.nan])
    with pytest.raises(ValueError, match="^inputs: coordinate index 5 is out of range"):
        frequency_response(model, [1.0], inputs=5)
    with pytest.raises(ValueError, match="^inputs: expected 'ground'"):
        frequency_response(model, [1.0], inputs="road")
    with pytest.raises(ValueError, match="^outputs: expected 'x'"):
        frequency_response(model, [1.0], outputs="y")
    with pytest.raises(ValueError, match="^outputs: a tyre deflection"):
        frequency_response(model, [1.0], inputs=0, outputs="tyre")
    with pytest.raises(ValueError, match="^decoupling: expected one of"):
        frequency_response(model, [1.0], decoupling="coupled")
    with pytest.raises(TypeError, match="^model: expected a SuspensionModel"):
        frequency_response(model.mass, [1.0])
    with pytest.raises(ValueError, match="^offsets: 2 contacts need 2 offsets"):
        response_psd(model, "D", 3.0, [1.0], inputs=np.eye(2))
    with pytest.raises(ValueError, match="^road: expected one of the ISO 8608 classes"):
        response_psd(model, "J", 3.0, [1.0])
    with pytest.raises(ValueError, match="^speed: must be > 0"):
        response_psd(model, "D", 0.0, [1.0])
    with pytest.raises(ValueError, match="^frequency: expected at least 2 strictly increasing"):
        rms_from_psd([1.0, 1.0], [1.0, 2.0])
    with pytest.raises(ValueError, match=r"^amplitude: expected 1 value, got shape"):
        steady_state(model, 1.0, [1.0, 2.0], [0.0])


def test_complex_and_misshapen_matrix_inputs_are_refused_by_name():
    model = SuspensionModel.paper()
    kg, bg = model.stiffness @ np.ones((2, 1)), model.damping @ np.ones((2, 1))
    with pytest.raises(TypeError, match=r"^inputs: K_g must be real, got complex values \(dtype complex128\)$"):
        frequency_response(model, [1.0], inputs=(kg + 1e3j, bg))
    with pytest.raises(TypeError, match=r"^inputs: B_g must be real, got complex values"):
        frequency_response(model, [1.0], inputs=(kg, [[1.0 + 2j], [0.0]]))
    with pytest.raises(TypeError, match=r"^inputs: the influence matrix R must be real, got complex values"):
        frequency_response(model, [1.0], inputs=[[1.0 + 0j], [1.0]])
    with pytest.raises(TypeError, match=r"^inputs: the influence matrix R must be real"):
        frequency_response(model, [1.0], inputs=np.ones((2, 1), dtype=complex))
    with pytest.raises(TypeError, match=r"^inputs: K_g must hold real numbers, got dtype bool$"):
        frequency_response(model, [1.0], inputs=(kg > 0, bg))
    with pytest.raises(ValueError, match=r"^inputs: K_g must be finite$"):
        frequency_response(model, [1.0], inputs=(kg * np.nan, bg))
    # a list of rows is an influence matrix, as an array is
    f = np.linspace(0.0, 4.0, 9)
    np.testing.assert_array_equal(frequency_response(model, f, inputs=[[1.0], [1.0]]).H, frequency_response(model, f).H)
    np.testing.assert_array_equal(
        frequency_response(model, f, inputs=[[1.0, 0.0], [0.0, 1.0]]).H, frequency_response(model, f, inputs=np.eye(2)).H
    )
    with pytest.raises(ValueError, match=r"^inputs: the influence matrix R must have shape \(2, n_contacts\), got \(1, 2\)$"):
        frequency_response(model, [1.0], inputs=[[1.0, 1.0]])
    with pytest.raises(ValueError, match=r"^inputs: the influence matrix R must have shape \(2, n_contacts\), got a ragged"):
        frequency_response(model, [1.0], inputs=[[1.0], [1.0, 2.0]])
    with pytest.raises(ValueError, match=r"^inputs: the influence matrix R must have shape \(2, n_contacts\), got \(2, 2, 1\)$"):
        frequency_response(model, [1.0], inputs=np.ones((2, 2, 1)))
    with pytest.raises(ValueError, match=r"^inputs: K_g must have shape \(2, n_contacts\), got \(2,\)$"):
        frequency_response(model, [1.0], inputs=(kg[:, 0], bg[:, 0]))
    with pytest.raises(
        ValueError, match=r"^inputs: \(K_g, B_g\) must both have shape \(2, n_contacts\), got \(2, 1\) and \(2, 2\)$"
    ):
        frequency_response(model, [1.0], inputs=(kg, np.hstack([bg, bg])))
    with pytest.raises(
        TypeError, match=r"^inputs: expected coordinate indices, an influence matrix R of shape \(2, n_contacts\)"
    ):
        frequency_response(model, [1.0], inputs=([1.0], [1.0], [1.0]))
    # indices stay indices
    assert frequency_response(model, [1.0], inputs=(0, 1)).inputs == ("F0", "F1")
    assert frequency_response(model, [1.0], inputs=np.array(1)).inputs == ("F1",)


def test_very_high_frequencies_are_exact_up_to_the_float64_limit_and_refused_beyond():
    model = SuspensionModel(M1, C1, K1)
    # the limit: (2 pi f)^2 M1 reaches the largest double at f = sqrt(max / M1) / (2 pi)
    f_limit = math.sqrt(np.finfo(float).max / M1) / (2 * math.pi)
    assert 1.9e152 < f_limit < 2.0e152
    f = np.array([1e100, 1e130, 1e150, 1e152])  # 1e152: (2 pi f)^2 M1 = 4.7e306
    w = 2 * np.pi * f
    den = K1 - M1 * w**2 + 1j * C1 * w
    for decoupling in (None, "rayleigh", "diagonal"):
        force = frequency_response(model, f, inputs=0, outputs=["x", "a"], decoupling=decoupling).H
        np.testing.assert_allclose(force[:, 0, 0], 1 / den, rtol=8 * EPS)
        np.testing.assert_allclose(force[:, 1, 0], -(w**2) / den, rtol=8 * EPS)
        ground = frequency_response(model, f, outputs=["x", "tyre"], decoupling=decoupling).H
        np.testing.assert_allclose(ground[:, 0, 0], (K1 + 1j * C1 * w) / den, rtol=8 * EPS)
        np.testing.assert_allclose(ground[:, 1, 0], (K1 + M1 * w**2) / den, rtol=8 * EPS)  # H - 1
        # the relative right-hand side w^2 M R overflows there for |R| > 1: not kept, and quiet
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            scaled = frequency_response(model, f, inputs=[[1e3]], outputs=["x"], decoupling=decoupling).H
        np.testing.assert_allclose(scaled[:, 0, 0], 1e3 * (K1 + 1j * C1 * w) / den, rtol=8 * EPS)
    # 2-DOF near the limit (1.035e152 Hz for the paper's model), against the closed-form inverse
    # of the 2x2 dynamic stiffness divided by w^2 (entries of the size of M)
    paper = SuspensionModel.paper()
    f2 = np.array([1e100, 1e151])
    w2 = 2 * np.pi * f2
    for wk, hk in zip(w2, frequency_response(paper, f2, inputs=[0, 1]).H):
        d = paper.stiffness / wk**2 - paper.mass + 1j * paper.damping / wk
        inv = np.array([[d[1, 1], -d[0, 1]], [-d[1, 0], d[0, 0]]]) / (d[0, 0] * d[1, 1] - d[0, 1] * d[1, 0])
        np.testing.assert_allclose(hk, inv / wk**2, rtol=16 * EPS)
    for too_high in (2e152, 1e153, 1e160, 1e300, 1.7e308):
        for decoupling in (None, "rayleigh", "diagonal"):
            with pytest.raises(
                ValueError,
                match=rf"^frequencies: {re.escape(f'{too_high:.6g}')} Hz is too high: .* overflows float64 above 1.9\d*e\+152 Hz",
            ):
                frequency_response(model, [1.0, too_high], inputs=0, decoupling=decoupling)
            with pytest.raises(ValueError, match=r"^frequencies: .* is too high"):
                frequency_response(paper, too_high, decoupling=decoupling)
    # a response beyond float64 (the acceleration of a light mass on an enormous ground damper)
    # is refused; its displacement, 8e4 m/m, is exact
    light, huge = SuspensionModel(1e-3, 1.0, 1.0), (np.array([[1.0]]), np.array([[1e155]]))
    wl = 2 * np.pi * 2e152
    x_light = frequency_response(light, 2e152, inputs=huge).H[0, 0, 0]
    np.testing.assert_allclose(x_light, (1 + 1j * wl * 1e155) / (1 - 1e-3 * wl**2 + 1j * wl), rtol=8 * EPS)
    with pytest.raises(ValueError, match=r"^frequencies: 2e\+152 Hz is too high: the response overflows float64$"):
        frequency_response(light, 2e152, inputs=huge, outputs="a")
    # a ground damping far larger than the model's lowers the limit: its forcing i w B_g
    with pytest.raises(ValueError, match=r"^frequencies: 1e\+150 Hz is too high: .* above 2.86\d*e\+147 Hz"):
        frequency_response(model, 1e150, inputs=(np.array([[K1]]), np.array([[1e160]])))


def test_singular_dynamic_stiffness_is_refused():
    free = SuspensionModel.chain([1.0, 2.0], [100.0], [1.0])  # rigid-body mode: singular at 0 Hz
    with pytest.raises(SingularSystemError, match="^frequencies: .* singular at f = 0 Hz"):
        frequency_response(free, [0.0, 1.0], inputs=0)
    undamped = SuspensionModel(1.0, 0.0, (2 * np.pi) ** 2)  # resonance at exactly 1 Hz
    with pytest.raises(SingularSystemError, match="at f = 1 Hz"):
        frequency_response(undamped, [0.5, 1.0], inputs=0)
    with pytest.raises(SingularSystemError, match="mode 1 of the rayleigh decoupling"):
        frequency_response(undamped, [1.0], inputs=0, decoupling="rayleigh")


def test_plot_transmissibility_writes_a_png(tmp_path):
    from tractor_fem.plots_frequency import plot_transmissibility

    fr = frequency_response(SuspensionModel.paper(), np.geomspace(0.05, 20.0, 300), outputs=["x", "deflection", "tyre"])
    out = plot_transmissibility(fr, tmp_path / "fig" / "t.png", outputs=["x0", "x0-x1"])
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in (tmp_path / "fig").iterdir()) == ["t.png"]
    with pytest.raises(ValueError, match="^label: no output 'x7'"):
        plot_transmissibility(fr, tmp_path / "u.png", outputs=["x7"])
    with pytest.raises(ValueError, match="^input: expected an input index 0..0"):
        plot_transmissibility(fr, tmp_path / "u.png", input=1)


def test_time_domain_mean_square_on_a_generated_road_equals_the_frequency_domain_estimate():
    # A generated ISO road is a sum of harmonics of deterministic amplitude with period L: over a
    # full period in the steady state the mean square of a response is sum_k |H(V n_k)|^2 A_k^2/2,
    # without statistical error. The time domain (lsim, exact for the piecewise-linear profile on
    # its own sample times) must give that sum; response_psd's integral differs from it only by
    # the binning of the harmonics (dn = 1/L).
    model = SuspensionModel.quarter_car()
    speed, length = 3.0, 600.0
    road = Road.iso8608("D", speed=speed, length=length, seed=11, band=(0.02, 2.0))
    prof = road.profile
    n_per = prof.distance.size - 1
    dt = prof._dx / speed
    t = dt * np.arange(2 * n_per + 1)  # two periods; the first carries the transient
    z = np.concatenate([prof.heights[:-1], prof.heights[:-1], prof.heights[:1]])
    # state space without input derivative (see state_space_ground), input z only
    a, bs, c, _ = state_space_ground(model)
    c_defl = np.array([[-1.0, 1.0, 0.0, 0.0]])  # x1 - x0
    _, y, _ = scipy.signal.lsim((a, bs, np.vstack([c, c_defl]), np.zeros((3, 1))), z, t)
    y_last = y[n_per : 2 * n_per]
    ms_time = np.mean(y_last**2, axis=0)
    # the realised harmonics of the profile, from its samples
    spec = np.fft.rfft(prof.heights[:-1]) / n_per
    nk = np.fft.rfftfreq(n_per, prof._dx)
    amp2 = 2 * np.abs(spec[1:-1]) ** 2  # A_k^2 / 2 = 2 |c_k|^2
    fk = speed * nk[1:-1]
    use = amp2 > 0
    h = frequency_response(model, fk[use], outputs=["x", "deflection"]).H[:, :, 0]
    ms_sum = np.sum(np.abs(h) ** 2 * amp2[use][:, None], axis=0)
    # slowest decay e^(-zeta w t): the body mode (zeta ~ 0.3 at 1.2 Hz) is gone after one period
    # (200 s). Sampling a sum of harmonics below Nyquist over a full period is exact; what is
    # left is the profile's linear interpolation between samples, which scales the power of the
    # harmonic at n by sinc^4(n dx) (the hat kernel's transfer function squared) and adds images
    # near 1/dx +- n (two orders of magnitude smaller: bounded by a tenth of the deficit).
    deficit = np.sum(np.abs(h) ** 2 * (amp2[use] * (1 - np.sinc(nk[1:-1][use] * prof._dx) ** 4))[:, None], axis=0) / ms_sum
    assert np.all(deficit > 1e-4)  # visible: the comparison below is not vacuous
    np.testing.assert_array_less(np.abs(ms_time / ms_sum - (1 - deficit)), 0.1 * deficit)
    # frequency domain: the trapezoid over a grid fine against the body resonance and the
    # harmonic spacing (df = V / L = 2 mHz) differs by O(df^2 |H|^2'' / 24): < 1e-3 relative
    f = np.linspace(speed * 0.02, speed * 2.0, 60001)
    est = response_psd(model, "D", speed, f, outputs=["x", "deflection"], band=(0.02, 2.0)).rms() ** 2
    np.testing.assert_allclose(est, ms_sum, rtol=1e-3)


def test_tyre_outputs_are_the_contacts_of_forced_response():
    # K @ 1 of this chain is [0, 3.6e-12, 2e5]: rounding noise on the middle mass, which has no
    # ground spring. Both functions take the tyres from SuspensionModel.contacts.
    model = SuspensionModel.chain([100.0, 300.0, 40.0], [12345.6, 23456.7], [400.0, 3000.0], [0, 0, 2e5], [0, 0, 100.0])
    assert (model.stiffness @ np.ones(3))[1] != 0.0
    resp = forced_response(model, (0, 1), 1000, initial=(np.zeros(3),) * 2, ground=np.zeros(1001), decoupling="coupled")
    assert resp.contacts == ((2, 0),)
    assert frequency_response(model, [1.0], outputs="tyre").outputs == ("x2-z0",)


def test_tyre_outputs_of_a_model_on_no_ground_are_refused_by_name():
    # A chain with no ground springs or dampers has no contact: "tyre" named every attachment,
    # found none, and numpy's einsum failed on the empty rows ("too many subscripts"), in
    # frequency_response, steady_state and response_psd alike; in a list it was dropped.
    free = SuspensionModel.chain([100.0, 50.0], [1000.0], [10.0])
    said = r"outputs: 'tyre': no coordinate is attached to the ground input"
    for outputs in ("tyre", ["x", "tyre"]):
        with pytest.raises(ValueError, match=said):
            frequency_response(free, [1.0, 2.0], outputs=outputs)
    with pytest.raises(ValueError, match=said):
        steady_state(free, 1.0, 0.01, [0.0], outputs="tyre")
    with pytest.raises(ValueError, match=said):
        response_psd(free, "D", 3.0, [1.0, 2.0], outputs="tyre")
    named = frequency_response(free, [1.0, 2.0], outputs=[("tyre", 1)])  # x_1 - z, still defined
    assert named.outputs == ("x1-z0",) and np.all(np.isfinite(named.H))


def test_the_diagonal_decoupling_of_classical_damping_is_exact_far_above_the_resonances_too():
    """B = 1e-3 K on tractor_chain: the decoupled model is the exact one, but the sum of the
    modes' responses cancelled where x0 falls faster than 1 / w^2 (5e-6 off at 300 Hz, 6.5e-4 at
    1 kHz, 0.47 at 10 kHz against a 60-digit solve). The decoupled model is now solved as the
    exact one is, and classical damping's B_d is B itself."""
    import mpmath as mp

    base = SuspensionModel.tractor_chain()
    model = base.with_damping(1e-3 * base.stiffness)
    f = np.array([300.0, 1e3, 1e4])
    got = frequency_response(model, f, outputs=[("x", 0)], decoupling="diagonal").H[:, 0, 0]
    exact = frequency_response(model, f, outputs=[("x", 0)]).H[:, 0, 0]
    np.testing.assert_array_equal(got, exact)
    with mp.workdps(60):
        m, b, k = (mp.matrix(a.tolist()) for a in (model.mass, model.damping, model.stiffness))
        ones = mp.matrix([[1]] * model.n_dof)
        for fp, value in zip(f, got, strict=True):
            w = 2 * mp.pi * mp.mpf(float(fp))
            x0 = complex(mp.lu_solve(k - w**2 * m + 1j * w * b, (k + 1j * w * b) * ones)[0])
            assert abs(value - x0) <= 1e-12 * abs(x0), (fp, value, x0)


@pytest.mark.filterwarnings("ignore::tractor_fem.DecouplingWarning")  # the decoupling's departure: not this test's
@pytest.mark.parametrize("decoupling", ["rayleigh", "diagonal"])
def test_a_decoupled_frequency_response_is_its_decoupled_models_exact_one(decoupling):
    """The paper's damping is not classical: the decoupled model is K - w^2 M + i w B_d with
    B_d = M Phi diag(B_i) Phi^T M, under the true ground load (K + i w B) 1. Against that
    model's 40-digit solve, from below the resonances to far above them."""
    import mpmath as mp

    model = SuspensionModel.paper()
    ma = modal_analysis(model, decoupling)
    f = np.array([1e-3, 0.7, 1.1, 5.0, 300.0, 1e4])
    got = frequency_response(model, f, outputs=[("x", 0), ("x", 1)], decoupling=decoupling).H[:, :, 0]
    with mp.workdps(40):
        m, b, k = (mp.matrix(a.tolist()) for a in (model.mass, model.damping, model.stiffness))
        phi = mp.matrix(ma.phi_hat.tolist())
        mphi = m * phi
        b_d = mphi * mp.diag([mp.mpf(float(v)) for v in ma.modal_damping]) * mphi.T
        ones = mp.matrix([[1]] * model.n_dof)
        for p, fp in enumerate(f):
            w = 2 * mp.pi * mp.mpf(float(fp))
            x = mp.lu_solve(k - w**2 * m + 1j * w * b_d, (k + 1j * w * b) * ones)
            for o in range(2):
                assert abs(got[p, o] - complex(x[o])) <= 1e-12 * abs(complex(x[o])), (fp, o, got[p, o], complex(x[o]))
