"""Local vs Dask LocalCluster on one sweep: wall time, throughput, and that the tables are equal.

    python benches/sweep_compare.py [--cases 200] [--elements 100000] [--workers 2]

Prints a Markdown table (the command line is in its first line). The Dask run starts its own
LocalCluster (processes, one thread each); cluster start-up is reported, not counted.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--cases", type=int, default=200)
    p.add_argument("--elements", type=int, default=100_000)
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args()

    import pandas as pd
    import tractor_fem as tf
    from distributed import Client, LocalCluster

    grid = {"k1": list(np.linspace(4000.0, 28000.0, args.cases // 4)), "b1": [10.0, 20.0, 40.0, 80.0]}
    kw = dict(t_span=(0.0, 20.0), n_elements=args.elements, initial=([0.05, 0.02], [0.0, 0.0]))
    n_cases = len(grid["k1"]) * len(grid["b1"])
    rows = []
    local = tf.sweep(grid, execution=tf.SweepExecution(progress=False), **kw)
    rows.append(("local (executor=None: thread pool, one chunk per thread)", local.wall_time, local.chunk_size, ""))
    t0 = time.perf_counter()
    with (
        LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster,
        Client(cluster) as client,
    ):
        startup = time.perf_counter() - t0
        remote = tf.sweep(grid, execution=tf.SweepExecution(executor=client, progress=False), **kw)
    rows.append(
        (
            f"Dask LocalCluster ({args.workers} workers x 1 thread)",
            remote.wall_time,
            remote.chunk_size,
            f"cluster start {startup:.1f} s",
        )
    )
    same = remote.table.equals(local.table)
    pd.testing.assert_frame_equal(remote.table, local.table, check_exact=True)

    print(f"`python {' '.join(sys.argv)}`: {n_cases} cases x {args.elements} elements\n")
    print("| runner | wall time (s) | cases x elements / s | chunk | note |")
    print("|---|---:|---:|---:|---|")
    for name, wall, chunk, note in rows:
        print(f"| {name} | {wall:.2f} | {n_cases * args.elements / wall:.3g} | {chunk} | {note} |")
    print(f"\ntables identical (exact): {same}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
