"""A few-second check of an installed tractor_fem: import, the paper's modes, one Rust solve.

Run from outside the source tree: ``python .ci/smoke.py`` (exit status 0 when all is well).
"""

from __future__ import annotations

import math
import sys
from importlib.metadata import version

import numpy as np
import tractor_fem as tf


def main() -> int:
    assert "site-packages" in (tf.__file__ or ""), f"not the installed package: {tf.__file__}"
    assert tf.__version__ == version("tractor_fem"), (tf.__version__, version("tractor_fem"))

    # Table 3 of the paper: natural frequencies 2.735 and 7.489 rad/s (printed to 3 decimals).
    modes = tf.modal_analysis(tf.SuspensionModel.paper())
    np.testing.assert_allclose(modes.omega, [2.735, 7.489], atol=5e-4)

    # eta'' + c eta' + k eta = 0, eta(0) = 1, eta'(0) = 0 against its closed form. Linear elements
    # have nodal error ~ (omega h)^2 omega T / 12 ~ 1e-6 here; 1e-5 leaves room and still fails
    # on any wrong sign or lost term.
    k, c, t2, n = 7.4789, 1.0061, 5.0, 20_000
    sol = tf.solve_modal(omega2=k, damping=c, t_span=(0.0, t2), n_elements=n, initial=(1.0, 0.0))
    a = c / 2.0
    w = math.sqrt(k - a * a)
    t = np.linspace(0.0, t2, n + 1)
    exact = np.exp(-a * t) * (np.cos(w * t) + (a / w) * np.sin(w * t))
    err = float(np.max(np.abs(sol.eta - exact)))
    assert err < 1e-5, f"solve_modal: max nodal error {err:.3g}"

    print(
        f"smoke ok: tractor_fem {tf.__version__}, numpy {np.__version__}, Python {sys.version.split()[0]}, "
        f"omega {modes.omega.round(3).tolist()} rad/s, solve_modal error {err:.1e}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
