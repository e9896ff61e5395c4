"""Where the time of ``tf.solve_coupled(order=3, load=callable, derivatives="none")`` goes at 1e6
elements (the load of benches/bench_coupled_forced.py, precomputed): ``python benches/profile_coupled_forced.py``."""

import cProfile
import pstats
import sys

import numpy as np
import tractor_fem as tf

sys.path.insert(0, "benches")
import bench_coupled_forced as B

n = int(float(sys.argv[1])) if len(sys.argv) > 1 else 10**6
t = np.linspace(0, 60, n + 1)
kr = B.PAPER.stiffness @ np.ones(2)
br = B.PAPER.damping @ np.ones(2)
tg = B.gauss_times(t, 3).reshape(-1)
zg, dzg = B.ground(tg)
fg = np.outer(zg, kr) + np.outer(dzg, br)
zn, dzn = B.ground(t)
fn = np.outer(zn, kr) + np.outer(dzn, br)


def f(tt: np.ndarray) -> np.ndarray:
    return fg if tt.size == fg.shape[0] else fn


def run() -> None:
    tf.solve_coupled(B.PAPER, t_span=(0.0, 60.0), n_elements=n, initial=([0, 0], [0, 0]), load=f, order=3, derivatives="none")


run()
pr = cProfile.Profile()
pr.enable()
run()
pr.disable()
pstats.Stats(pr).sort_stats("tottime").print_stats(6)
