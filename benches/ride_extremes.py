"""The largest values of `ride_estimate` (MTVV and travel peak) against Monte Carlo of Gaussian
records with the same spectra.

    python benches/ride_extremes.py [--jobs 2] [--reps-scale 1.0] > table.md

For each case the weighted seat (or body) acceleration and the suspension travel of a model on an
ISO 8608 class-D road are drawn as stationary Gaussian records from their exact one-sided PSDs
(``tests/gaussian_records.py``: ``|W|^2 |H|^2 S_z`` and ``|H_i - H_j|^2 / w^4 S_z``, ``H`` by
``numpy.linalg.solve`` of ``K - w^2 M + i w B`` on a uniform grid, random phases and Rayleigh
amplitudes on the FFT lines of a record long enough to resolve the narrowest resonance); each
record gives the largest linear running r.m.s. over ``tau`` and the largest ``|x_i - x_j|``. The table gives their means over the records
(with the standard error of the mean) beside ``ride_estimate``'s ``mtvv`` and ``travel_peak[0]``.
The models: the paper's (its damping scaled 1 to 100 times, with and without a seat on the body),
the quarter car and the tractor chain.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import pathlib
import sys
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import tractor_fem as tf
from tractor_fem.ride import ride_estimate

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "tests"))
from gaussian_records import BAND, class_d_spectra, largest_values


def _paper(scale: float, seat: bool) -> tuple[tf.SuspensionModel, int]:
    base = tf.SuspensionModel.paper()
    model = dataclasses.replace(base, damping=base.damping * scale)
    return (tf.add_seat(model, 1), 2) if seat else (model, 0)


MODELS: dict[str, Callable[[], tuple[tf.SuspensionModel, int]]] = {
    **{f"paper B x{s:g}": (lambda s=s: _paper(s, False)) for s in (1, 3, 10, 30, 100)},
    **{f"paper + seat B x{s:g}": (lambda s=s: _paper(s, True)) for s in (1, 3, 10, 30, 100)},
    "quarter car": lambda: (tf.SuspensionModel.quarter_car(), 0),
    "tractor chain": lambda: (tf.SuspensionModel.tractor_chain(), 0),
}

# (model, speed m/s, exposure s, tau s)
CASES: list[tuple[str, float, float, float]] = [
    *[(f"paper B x{s:g}", 3.0, 1000.0, 1.0) for s in (1, 3, 10, 30, 100)],
    *[(f"paper + seat B x{s:g}", 3.0, 1000.0, 1.0) for s in (1, 3, 10, 30, 100)],
    *[("paper B x1", 3.0, t, 1.0) for t in (100.0, 300.0, 3000.0, 28800.0)],
    ("paper B x1", 8.0, 1000.0, 1.0),
    ("paper B x1", 8.0, 28800.0, 1.0),
    ("paper B x10", 3.0, 28800.0, 1.0),
    ("paper + seat B x1", 3.0, 200.0, 1.0),
    ("paper + seat B x1", 3.0, 28800.0, 1.0),
    ("paper + seat B x1", 10.0, 3600.0, 1.0),
    ("paper + seat B x1", 3.0, 1000.0, 0.5),
    ("paper + seat B x1", 3.0, 1000.0, 8.0),
    ("paper + seat B x30", 3.0, 28800.0, 1.0),
    ("quarter car", 10.0, 30.0, 1.0),
    ("quarter car", 10.0, 600.0, 1.0),
    ("quarter car", 10.0, 28800.0, 1.0),
    ("quarter car", 3.0, 600.0, 1.0),
    ("tractor chain", 3.0, 600.0, 1.0),
    ("tractor chain", 3.0, 3000.0, 1.0),
    ("tractor chain", 3.0, 28800.0, 1.0),
    ("tractor chain", 10.0, 600.0, 1.0),
]


def monte_carlo(case: tuple[str, float, float, float], seed: int, reps_scale: float) -> dict[str, Any]:
    name, speed, horizon, tau = case
    model, coordinate = MODELS[name]()
    est = ride_estimate(model, "D", speed, coordinate=coordinate, exposure_time=horizon, tau=tau)
    f, acc, travel = class_d_spectra(model, coordinate, est.travel_pairs[0], speed)
    fs = 2.0 ** math.ceil(math.log2(4.0 * BAND[1] * speed))  # Hz, 4 samples per period of the band's top
    record = max(horizon, 8000.0)  # s: FFT lines 1.25e-4 Hz apart, 8 per half-power half-width of the paper's body mode
    reps = max(12, int(reps_scale * min(200.0, 1e8 / (record * fs))))
    mtvv, mtvv_se, peak, peak_se = largest_values(
        f, acc, travel, horizon=horizon, tau=tau, record=record, fs=fs, reps=reps, seed=seed
    )
    return {
        "case": case,
        "reps": reps,
        "b_s_t": est.statistical_bandwidth * horizon,
        "mtvv": (mtvv, mtvv_se, est.mtvv),
        "peak": (peak, peak_se, est.travel_peak[0]),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--reps-scale", type=float, default=1.0)
    args = parser.parse_args(argv)
    with ProcessPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(monte_carlo, CASES, range(1000, 1000 + len(CASES)), [args.reps_scale] * len(CASES)))
    print(
        "| model | V (m/s) | T (s) | tau (s) | B_s T | records | MTVV, Monte Carlo | MTVV, estimate | error | travel peak, Monte Carlo (m) | estimate (m) | error |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    worst = {"mtvv": 0.0, "peak": 0.0}
    for row in rows:
        name, speed, horizon, tau = row["case"]
        cells = [name, f"{speed:g}", f"{horizon:g}", f"{tau:g}", f"{row['b_s_t']:.3g}", str(row["reps"])]
        for key in ("mtvv", "peak"):
            mc, se, est = row[key]
            worst[key] = max(worst[key], abs(est / mc - 1.0))
            cells += [f"{mc:.4g} ± {100 * se / mc:.1f} %", f"{est:.4g}", f"{100 * (est / mc - 1):+.1f} %"]
        print("| " + " | ".join(cells) + " |")
    print(f"\nLargest departures: MTVV {100 * worst['mtvv']:.1f} %, travel peak {100 * worst['peak']:.1f} %.")
    return 0


if __name__ == "__main__":
    sys.exit(main())
