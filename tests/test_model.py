"""SuspensionModel: construction, validation (errors name the argument), copies."""

import numpy as np
import pytest
from tractor_fem import SuspensionModel

M = np.diag([425.0, 225.0])
B = np.array([[21.0, -20.0], [-20.0, 20.0]])
K = np.array([[12850.0, -7500.0], [-7500.0, 7500.0]])


def test_paper_layout_matches_section_1():
    model = SuspensionModel.paper()
    np.testing.assert_array_equal(model.mass, M)
    np.testing.assert_array_equal(model.damping, B)
    np.testing.assert_array_equal(model.stiffness, K)
    assert model.n_dof == 2
    for a in (model.mass, model.damping, model.stiffness):
        assert a.dtype == np.float64 and not a.flags.writeable


def test_two_dof_layout():
    model = SuspensionModel.two_dof(m1=1.0, m2=2.0, k1=3.0, k2=4.0, b1=5.0, b2=6.0)
    np.testing.assert_array_equal(model.mass, np.diag([1.0, 2.0]))
    np.testing.assert_array_equal(model.damping, [[11.0, -5.0], [-5.0, 5.0]])
    np.testing.assert_array_equal(model.stiffness, [[7.0, -3.0], [-3.0, 3.0]])


def test_inputs_are_copied_not_mutated():
    m, b, k = M.copy(), B.copy(), K.copy()
    model = SuspensionModel(m, b, k)
    m[0, 0] = -1.0
    assert model.mass[0, 0] == 425.0
    np.testing.assert_array_equal(b, B)
    with pytest.raises(ValueError):
        model.mass[0, 0] = 1.0


def test_lists_and_integers_accepted():
    model = SuspensionModel([[2, 0], [0, 3]], [[0, 0], [0, 0]], [[1, 0], [0, 1]])
    assert model.mass.dtype == np.float64


def test_with_damping_and_undamped():
    model = SuspensionModel.paper()
    und = model.undamped()
    assert np.all(und.damping == 0.0)
    np.testing.assert_array_equal(und.stiffness, model.stiffness)
    other = model.with_damping(2.0 * B)
    np.testing.assert_array_equal(other.damping, 2.0 * B)
    np.testing.assert_array_equal(model.damping, B)  # original unchanged
    with pytest.raises(ValueError, match="damping"):
        model.with_damping(-B)


@pytest.mark.parametrize(
    ("kwargs", "exc", "name"),
    [
        ({"mass": np.array([[1.0, 0.1], [0.0, 1.0]])}, ValueError, "mass"),  # non-symmetric
        ({"stiffness": np.array([[1.0, 2.0], [0.0, 1.0]])}, ValueError, "stiffness"),
        ({"mass": np.diag([1.0, -1.0])}, ValueError, "mass"),  # not positive definite
        ({"mass": np.zeros((2, 2))}, ValueError, "mass"),
        ({"stiffness": np.diag([1.0, -5.0])}, ValueError, "stiffness"),  # negative spring
        ({"damping": np.diag([-1.0, 0.0])}, ValueError, "damping"),
        ({"mass": np.ones((2, 3))}, ValueError, "mass"),  # not square
        ({"damping": np.eye(3)}, ValueError, "damping"),  # wrong size
        ({"stiffness": np.array([[np.nan, 0.0], [0.0, 1.0]])}, ValueError, "stiffness"),
        ({"damping": np.array([[np.inf, 0.0], [0.0, 1.0]])}, ValueError, "damping"),
        ({"mass": "abc"}, TypeError, "mass"),
        ({"mass": np.eye(2, dtype=complex)}, TypeError, "mass"),
        ({"stiffness": np.eye(2, dtype=bool)}, TypeError, "stiffness"),
    ],
)
def test_validation_names_the_argument(kwargs, exc, name):
    args = {"mass": M, "damping": B, "stiffness": K, **kwargs}
    with pytest.raises(exc, match=name):
        SuspensionModel(args["mass"], args["damping"], args["stiffness"])


def test_negative_spring_in_two_dof():
    with pytest.raises(ValueError, match="k1"):
        SuspensionModel.two_dof(m1=1.0, m2=1.0, k1=-1.0, k2=1.0, b1=0.0, b2=0.0)
    with pytest.raises(ValueError, match="m2"):
        SuspensionModel.two_dof(m1=1.0, m2=0.0, k1=1.0, k2=1.0, b1=0.0, b2=0.0)


def test_allow_indefinite_admits_negative_damping_but_not_bad_mass():
    model = SuspensionModel(M, -B, K, allow_indefinite=True)
    np.testing.assert_array_equal(model.damping, -B)
    with pytest.raises(ValueError, match="mass"):
        SuspensionModel(-M, B, K, allow_indefinite=True)
    with pytest.raises(ValueError, match="damping"):  # symmetry is still required
        SuspensionModel(M, np.array([[1.0, 2.0], [0.0, 1.0]]), K, allow_indefinite=True)


def test_symmetry_tolerance_is_relative():
    k = K.copy()
    k[0, 1] *= 1.0 + 1e-15  # round-off sized asymmetry is accepted (and symmetrized)
    model = SuspensionModel(M, B, k)
    np.testing.assert_array_equal(model.stiffness, model.stiffness.T)
    k[0, 1] *= 1.0 + 1e-9
    with pytest.raises(ValueError, match="stiffness.*symmetric"):
        SuspensionModel(M, B, k)


def test_frozen():
    model = SuspensionModel.paper()
    with pytest.raises(AttributeError):
        model.mass = M  # type: ignore[misc]


def test_integers_beyond_float64_are_refused_by_name():
    # 10**400 has no float64: a ValueError naming the argument, not an OverflowError from float()
    with pytest.raises(ValueError, match=r"^m1: must be finite, got an integer of 401 digits$"):
        SuspensionModel.two_dof(m1=10**400, m2=225.0, k1=7500.0, k2=5350.0, b1=20.0, b2=1.0)
    with pytest.raises(ValueError, match=r"^k2: must be finite"):
        SuspensionModel.two_dof(m1=425.0, m2=225.0, k1=7500.0, k2=-(10**400), b1=20.0, b2=1.0)


def test_entries_near_the_float64_range_stay_finite():
    # symmetrizing (A + A^T) / 2 overflowed past the finite check: a 1e308 kg mass was stored as inf
    model = SuspensionModel(1e308, 0.0, 1.0)
    assert model.mass[0, 0] == 1e308
    big = SuspensionModel([[1.0, 0.0], [0.0, 1.7e308]], np.zeros((2, 2)), [[2.0, -1.0], [-1.0, 1.5e308]])
    assert np.all(np.isfinite(big.mass)) and np.all(np.isfinite(big.stiffness))
    assert big.stiffness[1, 1] == 1.5e308 and big.stiffness[0, 1] == big.stiffness[1, 0] == -1.0


def test_one_condition_and_the_shared_matrix_check():
    from tractor_fem._validation import SYMMETRY_RTOL, as_symmetric_matrix, one_condition

    assert one_condition((1, 0), None) == ("boundary", (1, 0))
    assert one_condition(None, (1, 0)) == ("initial", (1, 0))
    for both in (((1, 0), (1, 0)), (None, None)):
        with pytest.raises(ValueError, match=r"^exactly one of boundary=\(x_a, x_b\) and initial=\(x0, v0\) must be given$"):
            one_condition(*both)
    with pytest.raises(ValueError, match=r"^exactly one of boundary=A and initial=B must be given$"):
        one_condition(None, None, ("A", "B"))
    # the model's matrices go through the one shared check: same array, same read-only flag
    a = as_symmetric_matrix("stiffness", K)
    np.testing.assert_array_equal(a, SuspensionModel(M, B, K).stiffness)
    assert not a.flags.writeable and SYMMETRY_RTOL == 1e-12
    assert as_symmetric_matrix("mass", 3.0).shape == (1, 1)


def test_links_are_the_pairs_joined_by_a_spring_or_a_damper():
    assert SuspensionModel.paper().links == ((0, 1),)
    assert SuspensionModel.chain([1.0] * 4, [1.0] * 3, [0.5] * 3, [1.0, 0, 0, 0]).links == ((0, 1), (1, 2), (2, 3))
    # a body on two wheels: (1, 2) is not a link; a damper alone makes one
    k = np.array([[2.0, -1.0, -1.0], [-1.0, 3.0, 0.0], [-1.0, 0.0, 3.0]])
    b = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, -0.5], [0.0, -0.5, 1.0]])
    assert SuspensionModel(np.eye(3), np.zeros((3, 3)), k).links == ((0, 1), (0, 2))
    assert SuspensionModel(np.eye(3), b, k).links == ((0, 1), (0, 2), (1, 2))
    assert SuspensionModel(np.eye(2), np.eye(2), np.eye(2)).links == ()
