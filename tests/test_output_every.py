"""Output decimation (``output_every=``): the elements set the accuracy, the outputs the size of
the result. The decimated response must be the full response at the kept nodes, bit for bit
(superposition and the deflections are computed per node, so keeping fewer nodes cannot change
any of them), for every decoupling, free and forced."""

from __future__ import annotations

import numpy as np
import pytest
import tractor_fem as tf

# These tests run the modal decouplings on models with non-proportional damping (the paper's
# among them) to check other things; that such runs warn is checked in test_response.py.
pytestmark = pytest.mark.filterwarnings("ignore::tractor_fem.errors.DecouplingWarning")

PAPER = tf.SuspensionModel.paper()
FIELDS = (
    "x",
    "v",
    "a",
    "eta",
    "eta_dot",
    "eta_ddot",
    "load",
    "ground",
    "ground_velocity",
    "suspension_deflection",
    "tyre_deflection",
)


def _road(t: np.ndarray) -> np.ndarray:
    return 0.01 * np.sin(3.0 * t) + 0.004 * np.sin(11.0 * t)


def _run(decoupling: str, forced: bool, n: int, every: int) -> tf.Response:
    kw: dict[str, object] = {"initial": ([0.01, -0.02], [0.0, 0.1]), "decoupling": decoupling, "order": 2}
    if forced:
        t = np.linspace(0.0, 4.0, n + 1)
        kw["ground"] = _road(t)
        kw["load"] = lambda s: np.stack([50.0 * np.cos(2.0 * s), np.zeros_like(s)], axis=1)
    return tf.forced_response(PAPER, (0.0, 4.0), n, output_every=every, **kw)  # type: ignore[arg-type]


@pytest.mark.parametrize("decoupling", ["rayleigh", "diagonal", "coupled"])
@pytest.mark.parametrize("forced", [False, True])
@pytest.mark.parametrize("every", [1, 7, 10])
def test_decimated_response_is_the_full_response_at_the_kept_nodes(decoupling: str, forced: bool, every: int) -> None:
    n = 700  # a multiple of 7 and 10: the kept nodes are t[::every], the last among them
    full = _run(decoupling, forced, n, 1)
    part = _run(decoupling, forced, n, every)
    np.testing.assert_array_equal(part.t, full.t[::every])
    assert part.t[-1] == 4.0
    for name in FIELDS:
        a, b = getattr(full, name), getattr(part, name)
        assert (a is None) == (b is None), name
        if a is not None:
            np.testing.assert_array_equal(b, a[::every], err_msg=name)
            assert b.flags.c_contiguous or b.ndim == 1 or name.startswith("eta"), name


@pytest.mark.parametrize("decoupling", ["rayleigh", "coupled"])
def test_the_last_node_is_kept_when_the_step_does_not_divide_the_mesh(decoupling: str) -> None:
    full = _run(decoupling, True, 703, 1)
    part = _run(decoupling, True, 703, 10)
    keep = np.append(np.arange(0, 704, 10), 703)
    np.testing.assert_array_equal(part.t, full.t[keep])
    np.testing.assert_array_equal(part.x, full.x[keep])
    np.testing.assert_array_equal(part.tyre_deflection, full.tyre_deflection[keep])
    # a step longer than the mesh keeps both ends, up to steps past any index type
    full = _run(decoupling, False, 400, 1)
    for every in (1000, 2**63, 10**400):
        ends = _run(decoupling, False, 400, every)
        np.testing.assert_array_equal(ends.t, [0.0, 4.0])
        np.testing.assert_array_equal(ends.x, full.x[[0, -1]])


def test_free_response_takes_it_too() -> None:
    full = tf.free_response(PAPER, (0.0, 3.0), 600, boundary=([0.01, 0.02], [0.0, 0.0]))
    part = tf.free_response(PAPER, (0.0, 3.0), 600, boundary=([0.01, 0.02], [0.0, 0.0]), output_every=20)
    np.testing.assert_array_equal(part.x, full.x[::20])
    assert part.x.shape == (31, 2)


@pytest.mark.parametrize(
    ("value", "error", "match"),
    [
        (0, ValueError, r"output_every: must be >= 1, got 0"),
        (-3, ValueError, r"output_every: must be >= 1, got -3"),
        (2.0, TypeError, r"output_every: expected a positive int, got float"),
        (True, TypeError, r"output_every: expected a positive int, got bool"),
        ("5", TypeError, r"output_every: expected a positive int, got str"),
    ],
)
@pytest.mark.parametrize("decoupling", ["rayleigh", "coupled"])
def test_bad_output_every_is_refused_by_name(value: object, error: type[Exception], match: str, decoupling: str) -> None:
    with pytest.raises(error, match=match):
        tf.forced_response(PAPER, (0.0, 1.0), 10, initial=([0.0, 0.0], [0.0, 0.0]), decoupling=decoupling, output_every=value)  # type: ignore[arg-type]
