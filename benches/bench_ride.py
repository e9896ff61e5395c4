"""Speed of the ride computations: the frequency-domain screening estimate per case, and the
chunked working day (elements per second) beside one solve of the same horizon.

    python -m pytest benches/bench_ride.py --benchmark-enable

The paper's model with the typical seat on a class-D road at 3 m/s. ``extra_info`` holds the
throughput (``elements_per_s``) of the time-domain runs. Without ``--benchmark-enable`` (the
default) each runs once as a smoke test. Peak memory of a whole day: ``benches/ride_memory_probe.py``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import tractor_fem as tf
from tractor_fem.ride import PeriodicGround, ride_day, ride_estimate
from tractor_fem.road import Road
from tractor_fem.seat import add_seat

# These tests measure their own error against exact references, also on the deliberately coarse
# meshes of convergence fits; the predicted-error warning itself is tested in test_error_bounds.py.
# The "rayleigh" days time the paper's decoupling on request; that it warns is tested in test_ride.py.
pytestmark = [
    pytest.mark.filterwarnings("ignore::tractor_fem.errors.CoarseMeshWarning"),
    pytest.mark.filterwarnings("ignore::tractor_fem.errors.DecouplingWarning"),
]


MODEL = add_seat(tf.SuspensionModel.paper(), 1)
SPEED = 3.0
HORIZON = 60.0  # s, 6e4 elements at 1 kHz
ROUNDS = {"rounds": 3, "iterations": 1, "warmup_rounds": 0}


def _road() -> PeriodicGround:
    # the default length for the model and speed (2549 m), which rides as its class: ride_day
    # checks that it does (a ShortRoadWarning otherwise), and that check is part of its time
    length = tf.ride.default_road_length(MODEL, SPEED)
    return PeriodicGround.of(Road.iso8608("D", speed=SPEED, length=length, seed=1))


def _record(benchmark: Any, n: int) -> None:
    stats = getattr(benchmark, "stats", None)
    if stats is not None and getattr(stats, "stats", None) is not None:
        benchmark.extra_info["elements_per_s"] = n / stats.stats.mean


@pytest.mark.parametrize("decoupling", [None, "rayleigh"])
def test_estimate(benchmark: Any, decoupling: str | None) -> None:
    benchmark.group = "ride estimate (one case)"
    benchmark.pedantic(ride_estimate, args=(MODEL, "D", SPEED), kwargs={"floor": 1, "decoupling": decoupling}, **ROUNDS)


@pytest.mark.parametrize("chunk_seconds", [10.0, 60.0])
def test_day_chunked(benchmark: Any, chunk_seconds: float) -> None:
    benchmark.group = "ride day 60 s at 1 kHz"
    road = _road()
    kwargs = {"floor": 1, "chunk_seconds": chunk_seconds, "warmup": 0.0}  # the exact (coupled) default solve
    benchmark.pedantic(ride_day, args=(MODEL, road, HORIZON), kwargs=kwargs, **ROUNDS)
    _record(benchmark, int(HORIZON * 1000))


@pytest.mark.parametrize("decoupling", ["coupled", "rayleigh"])
def test_day_one_solve(benchmark: Any, decoupling: str) -> None:
    benchmark.group = "ride day 60 s at 1 kHz"
    road = _road()
    n = int(HORIZON * 1000)

    def run() -> Any:
        x0 = np.full(MODEL.n_dof, road.displacement(np.zeros(1))[0])  # at rest on the ground, as ride_day starts
        v0 = np.zeros(MODEL.n_dof)
        return tf.forced_response(
            MODEL, (0.0, HORIZON), n, initial=(x0, v0), ground=road, derivatives="flux", decoupling=decoupling
        ).a

    benchmark.pedantic(run, **ROUNDS)
    _record(benchmark, n)
