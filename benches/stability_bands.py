"""Where the time elements carry a growing solution of a mode that cannot grow.

    python benches/stability_bands.py

For degrees 1 to 3 and damping ratios 0 to 200, the intervals of ``omega h`` (``omega =
sqrt(k / m)``) in 0.5-40 where :func:`tractor_fem.diagnostics.element_growth` is above 1, each
with its largest factor per element, on a grid of step 0.0025 (the edges are good to that
step). The README's and ``element_growth``'s figures come from this table.
"""

from __future__ import annotations

import numpy as np
from tractor_fem.diagnostics import element_growth

STEP = 0.0025
GRID = np.arange(0.5, 40.0 + STEP / 2, STEP)


def bands(order: int, zeta: float) -> list[tuple[float, float, float]]:
    growth = np.array([element_growth(1.0, 2.0 * zeta * x, x * x, 1.0, order) for x in GRID])
    # 1e-9: the roots of an element with no growth (k = 0, or on the unit circle) round to
    # 1 + 3e-11 at most
    grows = growth > 1.0 + 1e-9
    edges = np.flatnonzero(np.diff(np.r_[0, grows.astype(int), 0]))
    return [(GRID[a], GRID[b - 1], float(growth[a:b].max())) for a, b in zip(edges[::2], edges[1::2])]


def main() -> None:
    print("| degree | zeta | omega h with growth (largest factor per element) |")
    print("|---:|---:|---|")
    for order in (1, 2, 3):
        for zeta in (0.0, 0.01, 0.05, 0.5, 1.0, 5.0, 200.0):
            found = bands(order, zeta)
            text = ", ".join(
                f"{a:.3f}-{b:.3f} ({g:.4g})" if b < GRID[-1] else f"from {a:.3f} ({g:.4g} by 40)" for a, b, g in found
            )
            print(f"| {order} | {zeta:g} | {text or 'none'} |")


if __name__ == "__main__":
    main()
