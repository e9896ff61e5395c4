"""The time-domain a_w of one realization against the frequency-domain estimate, per horizon:
the statistical error ``sigma`` of a record of T s of a period-T_p road and the r.m.s. difference
over four seeds (the table of docs/ride.md), the paper's Rayleigh decoupling on both sides (a check
of the time-domain machinery on a model whose modal damping the road's lines resolve).

    PYTHONPATH=python python benches/ride_horizon_table.py      # from the repository root
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

import tractor_fem as tf
from test_ride import _periodic  # type: ignore[import-not-found]
from tractor_fem.ride import ride_day, ride_estimate


def main() -> None:
    model, period = tf.SuspensionModel.paper(), 200.0
    for road_class, speed in (("C", 2.0), ("E", 5.0)):
        est = ride_estimate(model, road_class, speed, coordinate=1, decoupling="rayleigh")
        print(f"class {road_class}, {speed} m/s: estimate a_w = {est.a_w:.5g} m/s^2, B_s = {est.statistical_bandwidth:.3g} Hz")
        for horizon in (12.5, 25.0, 50.0, 100.0, 200.0):
            diffs = []
            for seed in range(4):
                g = _periodic(road_class, speed, period, 100 + seed)
                d = ride_day(model, g, horizon, coordinate=1, warmup=20.0, decoupling="rayleigh")
                diffs.append(d.metrics.a_w / est.a_w - 1.0)
            rms = math.sqrt(float(np.mean(np.square(diffs))))
            print(
                f"  T = {horizon:6.1f} s: sigma = {est.statistical_error(horizon, period=period):.2e}, "
                f"r.m.s. difference over 4 seeds = {rms:.2e}, differences {', '.join(f'{x:+.1e}' for x in diffs)}"
            )


if __name__ == "__main__":
    main()
