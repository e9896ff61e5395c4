"""Peak memory and throughput of a working day with metrics only (``keep_histories=False``),
each horizon in a fresh child process.

    python benches/ride_memory_probe.py [HOURS ...]       # default 1 8; one JSON line per horizon

The paper's model with the typical seat (tractor_fem.seat.add_seat on coordinate 1), class-D
road at 3 m/s generated over 1500 m and repeated periodically, 1000 elements per second, chunks
of 60 s. Peak RSS is ``resource.getrusage(RUSAGE_CHILDREN).ru_maxrss`` of the child (KiB on
Linux) of an intermediate process whose only child is the run, read after it exits; the child
prints its a_w, A(8) and the solve time.
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys

CHILD = """
import json, sys, time
import tractor_fem as tf
from tractor_fem.ride import PeriodicGround, ride_day
from tractor_fem.road import Road
from tractor_fem.seat import add_seat
hours = float(sys.argv[1])
model = add_seat(tf.SuspensionModel.paper(), 1)
road = PeriodicGround.of(Road.iso8608("D", speed=3.0, length=1500.0, seed=1))
t0 = time.perf_counter()
day = ride_day(model, road, hours * 3600.0, floor=1, exposure_time=8 * 3600.0, chunk_seconds=60.0)
wall = time.perf_counter() - t0
print(json.dumps({"a_w": day.metrics.a_w, "a8": day.exposure.a8, "elements": day.n_elements, "chunks": day.n_chunks,
                  "solve_s": day.elapsed, "wall_s": wall}))
"""


def run(hours: float) -> dict[str, float]:
    res = subprocess.run([sys.executable, "-c", CHILD, str(hours)], capture_output=True, text=True, check=True)
    out: dict[str, float] = json.loads(res.stdout.strip().splitlines()[-1])
    out["hours"] = hours
    out["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024.0
    out["elements_per_s"] = out["elements"] / out["solve_s"]
    return out


def main() -> None:
    if len(sys.argv) == 3 and sys.argv[1] == "--one":
        print(json.dumps(run(float(sys.argv[2]))), flush=True)
        return
    hours = [float(h) for h in sys.argv[1:]] or [1.0, 8.0]
    # RUSAGE_CHILDREN is the maximum over every child waited for: each horizon is measured by
    # its own intermediate process, which has exactly one child.
    for h in hours:
        res = subprocess.run([sys.executable, __file__, "--one", str(h)], capture_output=True, text=True, check=True)
        print(res.stdout.strip(), flush=True)


if __name__ == "__main__":
    main()
