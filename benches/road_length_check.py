"""The numbers of docs/ride.md on the length of a generated road (its lines against its class).

    PYTHONPATH=python python benches/road_length_check.py      # from the repository root

1. The estimate of a road is the ride on it: the paper's model with the typical seat, class D,
   3 m/s, roads of 600 to 6000 m (seed 1): the estimate of the road (its line sum), the class's
   continuous figure, and ``ride_day`` over one whole period of the road after the default
   warm-up.
2. The resolving length: for three models at 3 and 10 m/s, the largest departure of a_w and of
   the travel r.m.s. from the class's over 25 road lengths from ``resolving_length`` to 1.05
   times it, and the departure at a third of it.
3. Time of ``ride_estimate`` of a road against the class letter, paper's model at 10 m/s, and
   the road's a_w against the class's (2000 m: the old default road of a time-domain sweep).
4. The interpolation's loss: a chain of four masses at 0.46 m/s on its default road and on one
   ten times as long.
"""

from __future__ import annotations

import time
import warnings

import numpy as np
import tractor_fem as tf
from tractor_fem import ride
from tractor_fem.road import Road
from tractor_fem.seat import add_seat

SEATED = add_seat(tf.SuspensionModel.paper(), 1)
CHAIN4 = tf.SuspensionModel.chain([500.0] * 4, [2e5] * 3, [30.0] * 3, [4e5, 0, 0, 0], [50.0, 0, 0, 0])


def main() -> None:
    warnings.simplefilter("ignore", tf.ShortRoadWarning)
    cls = ride.ride_estimate(SEATED, "D", 3.0)
    for length in (600.0, 1200.0, 3000.0, 6000.0):
        road = Road.iso8608("D", speed=3.0, length=length, seed=1)
        est = ride.ride_estimate(SEATED, road)
        day = ride.ride_day(SEATED, ride.PeriodicGround.of(road), length / 3.0)
        print(
            f"1. L = {length:g} m (T_p {length / 3.0:g} s): estimate of the road {est.a_w:.5f}, class {cls.a_w:.5f} "
            f"({est.a_w / cls.a_w - 1:+.2%}), day over one period {day.metrics.a_w:.5f} ({day.metrics.a_w / est.a_w - 1:+.1e} "
            "against the road's estimate)"
        )
    for model, name in ((SEATED, "paper + seat"), (tf.SuspensionModel.paper(), "paper"), (CHAIN4, "chain of 4")):
        for v in (3.0, 10.0):
            need = ride.resolving_length(model, v)
            ref = ride.ride_estimate(model, "D", v)
            worst_a = worst_t = 0.0
            for length in np.linspace(need, 1.05 * need, 25):
                est = ride.ride_estimate(model, Road.iso8608("D", speed=v, length=float(length), seed=1))
                worst_a = max(worst_a, abs(est.a_w / ref.a_w - 1.0))
                worst_t = max([worst_t] + [abs(a / b - 1.0) for a, b in zip(est.travel_rms, ref.travel_rms, strict=True)])
            third = ride.ride_estimate(model, Road.iso8608("D", speed=v, length=need / 3.0, seed=1))
            print(
                f"2. {name}, {v:g} m/s: resolving length {need:.1f} m; largest |a_w / class - 1| {worst_a:.2e}, travel "
                f"{worst_t:.2e} over 25 lengths to 1.05 times it; at a third of it a_w {third.a_w / ref.a_w - 1:+.2%}"
            )
    paper = tf.SuspensionModel.paper()
    for length in (2000.0, ride.resolving_length(paper, 10.0), ride.MAX_ROAD_LENGTH):
        road = Road.iso8608("D", speed=10.0, length=length, seed=1)
        times = []
        for _ in range(3):
            t = time.perf_counter()
            ride.ride_estimate(paper, road)
            times.append(time.perf_counter() - t)
        t = time.perf_counter()
        cls = ride.ride_estimate(paper, "D", 10.0)
        t_cls = time.perf_counter() - t
        est = ride.ride_estimate(paper, road)
        print(
            f"3. paper, 10 m/s, a road of {length:.0f} m: {min(times) * 1e3:.0f} ms (best of 3), the class letter "
            f"{t_cls * 1e3:.0f} ms; a_w on the road {est.a_w:.4g} against {cls.a_w:.4g} for the class ({est.a_w / cls.a_w - 1:+.1%})"
        )
    speed = 0.4598
    need = ride.default_road_length(CHAIN4, speed)
    for length in (need, 10 * need):
        est = ride.ride_estimate(CHAIN4, Road.iso8608("D", speed=speed, length=length, seed=1))
        print(
            f"4. chain of 4, {speed:g} m/s, a road of {length:.1f} m: a_w {est.a_w:.4g} against the class's "
            f"{est.a_w_class:.4g} ({est.a_w / est.a_w_class - 1:+.2%}; the interpolation's loss, no warning)"
        )


if __name__ == "__main__":
    main()
