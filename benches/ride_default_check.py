"""The numbers of docs/ride.md on the default (exact, coupled) working day.

    PYTHONPATH=python python benches/ride_default_check.py      # from the repository root

1. Chunks against one solve: the paper's model with the typical seat, class D, 3 m/s, 60 s at
   1 kHz in chunks of 7 s (no warm-up) against one ``forced_response`` of the 60 s from the same
   start, for the default "coupled" and the paper's "rayleigh".
2. The default day against the exact estimate: the same model on a 1500 m class-D road at
   3 m/s (period 500 s), one whole period measured after the default warm-up; the steady-state
   line sum of the driven profile; the paper's Rayleigh decoupling for comparison.
3. The start: a class-E road of period 100 s at 3 and 15 m/s, 60 s after the default warm-up
   against 60 s after eight more periods (the same stretch of road).
4. Speed of the exact solve: 1e7 elements (10 000 s at 1 kHz, no warm-up) of the seated model on
   the 1500 m class-D road, coupled against the Rayleigh modal path, one run each.
"""

from __future__ import annotations

import math
import sys
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

import tractor_fem as tf
from test_ride import SEATED, _line_sum, _periodic  # type: ignore[import-not-found]
from tractor_fem.ride import default_warmup, ride_day, ride_estimate


def main() -> None:
    warnings.simplefilter("ignore", tf.errors.CoarseMeshWarning)  # the Rayleigh modes' own mesh warning
    ground = _periodic("D", 3.0, 100.0, 5)
    z0 = float(ground.displacement(np.zeros(1))[0])
    for dec in ("coupled", "rayleigh"):
        day = ride_day(SEATED, ground, 60.0, floor=1, chunk_seconds=7.0, keep_histories=True, warmup=0.0, decoupling=dec)
        one = tf.forced_response(
            SEATED, (0.0, 60.0), 60_000, initial=(np.full(3, z0), np.zeros(3)), ground=ground, derivatives="flux", decoupling=dec
        )
        errs = [
            float(np.max(np.abs(m - r))) / float(np.max(np.abs(r))) for m, r in ((day.x, one.x), (day.v, one.v), (day.a, one.a))
        ]
        print(f"1. chunks vs one solve, {dec}: x {errs[0]:.2g}, v {errs[1]:.2g}, a {errs[2]:.2g}")
    print(
        f"   default warm-up: paper {default_warmup(tf.SuspensionModel.paper()):.1f} s, with the typical seat {default_warmup(SEATED):.1f} s"
    )
    g = _periodic("D", 3.0, 500.0, 1)
    est = ride_estimate(SEATED, "D", 3.0, floor=1)
    lines = math.sqrt(_line_sum(SEATED, 2, g, "Wk", None))
    day = ride_day(SEATED, g, 500.0, floor=1)
    ray = ride_day(SEATED, g, 500.0, floor=1, decoupling="rayleigh")
    ray_est = ride_estimate(SEATED, "D", 3.0, floor=1, decoupling="rayleigh")
    diag_est = ride_estimate(SEATED, "D", 3.0, floor=1, decoupling="diagonal")
    print(
        f"2. class D 3 m/s, T = T_p = 500 s: estimate (exact) {est.a_w:.4g}, line sum {lines:.4g}, default day {day.metrics.a_w:.4g} "
        f"(warm-up {day.warmup:.6g} s, {day.n_elements} elements in {day.elapsed:.2g} s; day / lines - 1 = {day.metrics.a_w / lines - 1:+.2g}, "
        f"lines / estimate - 1 = {lines / est.a_w - 1:+.2g}); rayleigh: day {ray.metrics.a_w:.4g}, estimate {ray_est.a_w:.4g}; diagonal estimate {diag_est.a_w:.4g}"
    )
    for speed, seed in ((3.0, 1), (15.0, 2)):
        g = _periodic("E", speed, 100.0, seed)
        a = ride_day(SEATED, g, 60.0, floor=1)
        b = ride_day(SEATED, g, 60.0, floor=1, warmup=a.warmup + 800.0)
        print(
            f"3. class E {speed:g} m/s: a_w {a.metrics.a_w:.4g} vs {b.metrics.a_w:.4g} ({a.metrics.a_w / b.metrics.a_w - 1:+.2g}), "
            f"VDV {a.metrics.vdv:.4g} vs {b.metrics.vdv:.4g} ({a.metrics.vdv / b.metrics.vdv - 1:+.2g})"
        )
    g = _periodic("D", 3.0, 500.0, 1)
    for dec in ("coupled", "rayleigh"):
        d = ride_day(SEATED, g, 10_000.0, floor=1, warmup=0.0, decoupling=dec, exposure_time=28_800.0)
        print(f"4. {dec}: {d.n_elements} elements in {d.elapsed:.3g} s ({d.n_elements / d.elapsed:.3g} elements/s)")


if __name__ == "__main__":
    main()
