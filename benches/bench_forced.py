"""Speed of the forced response through the modal path, beside the memory-bandwidth floor.

    python -m pytest benches/bench_forced.py --benchmark-enable

The paper's model driven by a harmonic ground input (an object with displacement/velocity) on
1e6 linear time elements, against ``numpy.copy`` of one array of the size of ``x``
((n + 1) x n_dof float64). Without ``--benchmark-enable`` (the default) each runs once as a
smoke test.
"""

from __future__ import annotations

import numpy as np
import pytest
import tractor_fem as tf

# The default calls time the paper's Rayleigh decoupling on purpose; on these models it warns
# (DecouplingWarning, checked in tests/test_response.py), which is not what is measured here.
pytestmark = pytest.mark.filterwarnings("ignore::tractor_fem.errors.DecouplingWarning")

N = 10**6
MODEL = tf.SuspensionModel.paper()


class Harmonic:
    def __init__(self, amplitude: float, omega: float) -> None:
        self.amplitude, self.omega = amplitude, omega

    def displacement(self, t: np.ndarray) -> np.ndarray:
        return self.amplitude * np.cos(self.omega * t)

    def velocity(self, t: np.ndarray) -> np.ndarray:
        return -self.amplitude * self.omega * np.sin(self.omega * t)


ROUNDS = {"rounds": 5, "iterations": 1, "warmup_rounds": 1}


def test_forced_copy(benchmark: pytest.FixtureRequest) -> None:
    benchmark.group = "forced paper n=1e6"  # type: ignore[attr-defined]
    a = np.ones((N + 1, MODEL.n_dof))
    benchmark.pedantic(np.copy, args=(a,), **ROUNDS)  # type: ignore[operator]


@pytest.mark.parametrize("derivatives", ["auto", "none"])
def test_forced_ground(benchmark: pytest.FixtureRequest, derivatives: str) -> None:
    benchmark.group = "forced paper n=1e6"  # type: ignore[attr-defined]
    ground = Harmonic(0.02, 2 * np.pi * 1.0)

    def run() -> np.ndarray:
        return tf.forced_response(
            MODEL, (0.0, 10.0), N, initial=([0.0, 0.0], [0.0, 0.0]), ground=ground, derivatives=derivatives
        ).x

    benchmark.pedantic(run, **ROUNDS)  # type: ignore[operator]
