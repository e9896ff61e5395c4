"""Sweep the paper's body-axle spring k1 and damper b1 on a class-D road at three speeds and print
the combination with the lowest A(8) (8 h exposure, frequency-domain screening estimate; the
worst of the three speeds counts for a design). A softer spring lowers A(8) at the price of
suspension travel, printed beside it; the damper has an optimum (too much locks the suspension).

    python examples/ride_sweep.py                  # in this process
    python examples/ride_sweep.py --dask 2         # on a local Dask cluster of 2 worker processes
    python examples/ride_sweep.py --scheduler tcp://host:8786
"""

from __future__ import annotations

import argparse

import numpy as np
from tractor_fem.ride import ride_sweep


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--dask", type=int, default=0, help="run on a LocalCluster of N worker processes")
    parser.add_argument("--scheduler", default=None, help="address of a running Dask scheduler")
    parser.add_argument("--n", type=int, default=5, help="values per parameter")
    ns = parser.parse_args()
    grid = {"k1": np.geomspace(3000.0, 15000.0, ns.n).tolist(), "b1": np.geomspace(200.0, 8000.0, ns.n + 1).tolist()}
    speeds = [2.0, 3.5, 5.0]
    if ns.dask or ns.scheduler:
        from distributed import Client, LocalCluster  # type: ignore[import-untyped, unused-ignore]

        cluster = None if ns.scheduler else LocalCluster(n_workers=ns.dask, threads_per_worker=1, dashboard_address=":0")  # type: ignore[no-untyped-call]
        with Client(ns.scheduler or cluster) as client:  # type: ignore[no-untyped-call]
            res = ride_sweep(grid, road_class="D", speeds=speeds, executor=client)
        if cluster is not None:
            cluster.close()
    else:
        res = ride_sweep(grid, road_class="D", speeds=speeds)
    # the design to compare is one (k1, b1) over all three speeds: its worst A(8)
    worst = res.table.groupby(["k1", "b1"])[["a8", "travel_peak"]].max().reset_index()
    best = worst.loc[worst["a8"].idxmin()]
    print(f"{len(res.table)} cases in {res.elapsed:.3g} s ({res.runner})")
    print(
        f"lowest A(8) over speeds {speeds} m/s: k1 = {best.k1:.6g} N/m, b1 = {best.b1:.6g} N s/m, "
        f"A(8) = {best.a8:.4g} m/s^2 (expected peak suspension travel {1000 * best.travel_peak:.3g} mm)"
    )
    row = res.best("a8")
    print(
        f"lowest single case: k1 = {row['k1']:.6g} N/m, b1 = {row['b1']:.6g} N s/m at {row['speed']:g} m/s, A(8) = {row['a8']:.4g} m/s^2"
    )


if __name__ == "__main__":
    main()
