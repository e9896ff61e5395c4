"""Peak memory of one solve beyond the array it returns, measured in a fresh process.

python benches/memory_probe.py [N]      # default N = 1e8; prints one JSON line
"""

from __future__ import annotations

import json
import resource
import sys


def rss_now_kib() -> int:
    with open("/proc/self/status", encoding="ascii") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    return 0


def main() -> None:
    n = int(float(sys.argv[1])) if len(sys.argv) > 1 else 10**8
    import tractor_fem as tf

    base = rss_now_kib()
    sol = tf.solve_modal(
        omega2=7.4789,
        damping=1.0061,
        t_span=(0.0, 5.0),
        n_elements=n,
        boundary=(1.0, 0.0),
        derivatives="none",
        check_residual=False,
    )
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
    out_bytes = sol.eta.nbytes
    extra = peak * 1024 - base * 1024 - out_bytes
    print(
        json.dumps(
            {
                "n": n,
                "baseline_bytes": base * 1024,
                "peak_bytes": peak * 1024,
                "output_bytes": out_bytes,
                "extra_bytes": extra,
                "limit_bytes": 2 * 8 * n,
                "solver": sol.solver,
            }
        )
    )


if __name__ == "__main__":
    main()
