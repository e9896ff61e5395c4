"""Forced coupled response of the paper's model (and of a 10-DOF chain) to a road input, against
python-control and SciPy.

    python -m pytest benches/bench_coupled_forced.py --benchmark-enable --benchmark-json=forced.json

The input is a smooth class-D ISO 8608-like profile at 10 km/h for 60 s (harmonic superposition,
so that the exact response is known: steady state from ``(K - w^2 M + i w B)^-1`` per harmonic
plus the transient from the eigen-decomposition of the state matrix). It acts on the model as
the ground load ``K r z + B r z'`` (r = ones). ``tf.solve_coupled`` (order 3) gets it as a
callable, evaluated at the Gauss points (the evaluation is done once, outside the timing: the
callable returns the precomputed values); ``control.forced_response`` and ``scipy.signal.lsim``
get its samples at the same output points (their first-order hold is their model of the input).
Each benchmark stores ``max_rel_error`` (max |x - x_exact| / max |x_exact|) in ``extra_info``.
Without ``--benchmark-enable`` every benchmark runs once as a smoke test (at 1e4 points); ``-k 1e6``
or ``-k 1e7`` picks a size.

The ``chain`` group drives the 10-DOF chain of ``bench_solvers.PEER_MODELS`` over the same road
at 1e5 and 1e6 output points: ``forced_response`` (coupled, order 3) against the same two peers
(``-k chain``).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest
import scipy.signal
import tractor_fem as tf
from tractor_fem.galerkin import gauss_times

PAPER = tf.SuspensionModel.paper()
SPEED = 10.0 / 3.6  # m/s
T_END = 60.0
N_HARMONICS = 60
Array = npt.NDArray[np.float64]


def harmonics(seed: int = 3) -> tuple[Array, Array, Array]:
    """Amplitudes (m), angular frequencies (rad/s) and phases of a class-D profile
    (G_d(n0) = 1024e-6 m^3 at n0 = 0.1 cycles/m, waviness 2) seen at SPEED."""
    rng = np.random.default_rng(seed)
    n = np.linspace(0.02, 2.0, N_HARMONICS)  # cycles/m
    amp = np.sqrt(2.0 * 1024e-6 * (n / 0.1) ** -2.0 * (n[1] - n[0]))
    return amp, 2 * np.pi * SPEED * n, rng.uniform(0, 2 * np.pi, n.size)


def ground(t: Array) -> tuple[Array, Array]:
    amp, w, ph = harmonics()
    z = np.zeros_like(t)
    dz = np.zeros_like(t)
    for a, wk, p in zip(amp, w, ph):
        z += a * np.cos(wk * t + p)
        dz -= a * wk * np.sin(wk * t + p)
    return z, dz


def exact(t: Array, model: tf.SuspensionModel = PAPER) -> Array:
    """x(t) from rest: sum of the harmonic steady states plus the transient that cancels them at 0."""
    m, b, k = model.mass, model.damping, model.stiffness
    r = np.ones(model.n_dof)
    amp, w, ph = harmonics()
    xs = np.zeros((t.size, model.n_dof))
    x0 = np.zeros(model.n_dof, dtype=complex)
    v0 = np.zeros(model.n_dof, dtype=complex)
    for a, wk, p in zip(amp, w, ph):
        xk = np.linalg.solve(k - wk**2 * m + 1j * wk * b, (k @ r + 1j * wk * (b @ r)) * a * np.exp(1j * p))
        xs += np.real(np.exp(1j * wk * t)[:, None] * xk[None, :])
        x0 += xk
        v0 += 1j * wk * xk
    d = model.n_dof
    mi = np.linalg.inv(m)
    a_state = np.block([[np.zeros((d, d)), np.eye(d)], [-mi @ k, -mi @ b]])
    lam, vec = np.linalg.eig(a_state)
    c = np.linalg.solve(vec, -np.concatenate([x0.real, v0.real]))
    tr = np.real((np.exp(np.outer(t, lam)) * c[None, :]) @ vec[:d].T)
    out: Array = xs + tr
    return out


def state_space(model: tf.SuspensionModel = PAPER) -> scipy.signal.StateSpace:
    """Input z; states (x, x' - M^-1 B r z), which absorbs z'."""
    d = model.n_dof
    mi = np.linalg.inv(model.mass)
    r = np.ones(d)
    a = np.block([[np.zeros((d, d)), np.eye(d)], [-mi @ model.stiffness, -mi @ model.damping]])
    g = mi @ model.damping @ r
    bb = np.concatenate([g, mi @ (model.stiffness @ r) - mi @ model.damping @ g])[:, None]
    c = np.hstack([np.eye(d), np.zeros((d, d))])
    return scipy.signal.StateSpace(a, bb, c, np.zeros((d, 1)))


def initial_state(case: dict[str, object], model: tf.SuspensionModel = PAPER) -> Array:
    """At rest: x(0) = 0, x'(0) = 0, so the second state starts at -M^-1 B r z(0)."""
    ss = state_space(model)
    z0 = float(case["z"][0])  # type: ignore[index]
    out: Array = np.concatenate([np.zeros(model.n_dof), -ss.B[: model.n_dof, 0] * z0])
    return out


def _size(request: pytest.FixtureRequest, first: int) -> int:
    """The fixture's size, or 1e4 in the smoke run (benchmarks disabled), which runs only the
    group of size ``first``, once."""
    enabled = request.config.getoption("--benchmark-enable")
    if not enabled and request.param != first:
        pytest.skip("the smoke run (benchmarks disabled) runs once, at 1e4")
    return int(request.param) if enabled else 10**4


@pytest.fixture(scope="module", params=[10**6, 10**7], ids=["1e6", "1e7"])
def case(request: pytest.FixtureRequest) -> dict[str, object]:
    n = _size(request, 10**6)
    t = np.linspace(0.0, T_END, n + 1)
    z, _ = ground(t)
    kr = PAPER.stiffness @ np.ones(PAPER.n_dof)
    br = PAPER.damping @ np.ones(PAPER.n_dof)
    tg = gauss_times(t, 3).reshape(-1)
    zg, dzg = ground(tg)
    fg = np.outer(zg, kr) + np.outer(dzg, br)
    zn, dzn = ground(t)
    fn = np.outer(zn, kr) + np.outer(dzn, br)
    return {"n": n, "t": t, "z": z, "fg": fg, "fn": fn, "exact": exact(t)}


def lookup(case: dict[str, object]):  # type: ignore[no-untyped-def]
    """The load as a callable that returns the precomputed values at the Gauss points and nodes."""
    fg, fn = case["fg"], case["fn"]

    def f(t: Array) -> Array:
        return fg if t.size == fg.shape[0] else fn  # type: ignore[return-value,attr-defined]

    return f


def rel_error(x: Array, case: dict[str, object]) -> float:
    ref: Array = case["exact"]  # type: ignore[assignment]
    return float(np.max(np.abs(x - ref)) / np.max(np.abs(ref)))


def _rounds(benchmark, case, peer: bool = False) -> dict[str, int]:  # type: ignore[no-untyped-def]
    """Seven rounds after a warm-up for our calls and the copy (a call of 1-2 s of this machine's
    noise then moves the median little, as it did with three), three for a peer, and one for a
    peer at 1e7, as each takes about a minute, against which the costs of a first call (fresh
    memory, thread pools) do not count. A first call of ours at 1e7 is about a second, and
    those costs do count there."""
    benchmark.group = f"forced coupled, paper model, road 60 s, n={case['n']:.0e}"
    benchmark.extra_info["n"] = case["n"]
    if peer:
        once = case["n"] >= 10**7
        return {"rounds": 1 if once else 3, "iterations": 1, "warmup_rounds": 0 if once else 1}
    return {"rounds": 7, "iterations": 1, "warmup_rounds": 1}


def test_copy_three_arrays(benchmark, case) -> None:  # type: ignore[no-untyped-def]
    """The memory-bandwidth floor: numpy.copy of x, v, a ((n + 1) x 2 float64 each)."""
    a = np.ones((case["n"] + 1, 2))
    benchmark.pedantic(lambda: [np.copy(a) for _ in range(3)], **_rounds(benchmark, case))


def test_galerkin_order3(benchmark, case) -> None:  # type: ignore[no-untyped-def]
    """tf.solve_coupled, order 3, load as a callable at the Gauss points, x, v, a returned."""
    f = lookup(case)
    n = case["n"]
    sol = benchmark.pedantic(
        lambda: tf.solve_coupled(PAPER, t_span=(0.0, T_END), n_elements=n, initial=([0, 0], [0, 0]), load=f, order=3),
        **_rounds(benchmark, case),
    )
    benchmark.extra_info["max_rel_error"] = rel_error(sol.x, case)


def test_galerkin_order3_x_only(benchmark, case) -> None:  # type: ignore[no-untyped-def]
    """The same, derivatives="none" (x only: the quantity the peers return)."""
    f = lookup(case)
    n = case["n"]
    sol = benchmark.pedantic(
        lambda: tf.solve_coupled(
            PAPER, t_span=(0.0, T_END), n_elements=n, initial=([0, 0], [0, 0]), load=f, order=3, derivatives="none"
        ),
        **_rounds(benchmark, case),
    )
    benchmark.extra_info["max_rel_error"] = rel_error(sol.x, case)


class _Lookup:
    """The ground input as a GroundInput returning precomputed z, z' at the nodes and Gauss points."""

    def __init__(self, case: dict[str, object]) -> None:
        t: Array = case["t"]  # type: ignore[assignment]
        tg = gauss_times(t, 3).reshape(-1)
        self.nodes, self.gauss = ground(t), ground(tg)

    def displacement(self, t: Array) -> Array:
        return self.nodes[0] if t.size == self.nodes[0].size else self.gauss[0]

    def velocity(self, t: Array) -> Array:
        return self.nodes[1] if t.size == self.nodes[1].size else self.gauss[1]


def test_forced_response_coupled_ground(benchmark, case) -> None:  # type: ignore[no-untyped-def]
    """tf.forced_response(decoupling="coupled", ground=..., order=3): the public path, with the
    deflections and reported inputs (x, v, a and four single columns; the modal coordinates are
    formed when read, and not read here)."""
    _forced(benchmark, case, PAPER, _rounds(benchmark, case))


def test_control_forced_response(benchmark, case) -> None:  # type: ignore[no-untyped-def]
    _control(benchmark, case, PAPER, _rounds(benchmark, case, peer=True))


def test_scipy_lsim(benchmark, case) -> None:  # type: ignore[no-untyped-def]
    _lsim(benchmark, case, PAPER, _rounds(benchmark, case, peer=True))


def _forced(benchmark, case, model, rounds) -> None:  # type: ignore[no-untyped-def]
    """``forced_response(decoupling="coupled", order=3)`` of ``model`` from rest, the road as a
    GroundInput, on the case's nodes."""
    g = _Lookup(case)
    d = model.n_dof
    resp = benchmark.pedantic(
        lambda: tf.forced_response(
            model, (0.0, T_END), case["n"], initial=(np.zeros(d), np.zeros(d)), ground=g, decoupling="coupled", order=3
        ),
        **rounds,
    )
    benchmark.extra_info["max_rel_error"] = rel_error(resp.x, case)


def _control(benchmark, case, model, rounds) -> None:  # type: ignore[no-untyped-def]
    control = pytest.importorskip("control")
    ss = state_space(model)
    sys = control.ss(ss.A, ss.B, ss.C, ss.D)
    x0 = initial_state(case, model)
    out = benchmark.pedantic(lambda: control.forced_response(sys, T=case["t"], U=case["z"], X0=x0), **rounds)
    benchmark.extra_info["max_rel_error"] = rel_error(out.outputs.T, case)


def _lsim(benchmark, case, model, rounds) -> None:  # type: ignore[no-untyped-def]
    ss = state_space(model)
    x0 = initial_state(case, model)
    _, y, _ = benchmark.pedantic(lambda: scipy.signal.lsim(ss, case["z"], case["t"], X0=x0), **rounds)
    benchmark.extra_info["max_rel_error"] = rel_error(y, case)


# -- group: the 10-DOF chain of the free-response peers, driven over the same road ----------


def _chain10() -> tf.SuspensionModel:
    """The 10-mass chain of ``bench_solvers.PEER_MODELS`` (one ground spring and damper under
    the last mass: ``K r``, ``B r`` with ``r = 1`` are exactly those)."""
    from bench_solvers import PEER_MODELS

    return PEER_MODELS["chain10"][0]


@pytest.fixture(scope="module", params=[10**5, 10**6], ids=["1e5", "1e6"])
def chain_case(request: pytest.FixtureRequest) -> dict[str, object]:
    n = _size(request, 10**5)
    model = _chain10()
    t = np.linspace(0.0, T_END, n + 1)
    z, _ = ground(t)
    return {"n": n, "t": t, "z": z, "model": model, "exact": exact(t, model)}


def _chain_rounds(benchmark, case) -> dict[str, int]:  # type: ignore[no-untyped-def]
    """The rounds of the free-response peers' groups (``bench_solvers._peer_rounds``)."""
    from bench_solvers import _peer_rounds

    benchmark.group = f"forced coupled, chain10 model, road 60 s, n={case['n']:.0e}"
    benchmark.extra_info["n"] = case["n"]
    return _peer_rounds(case["n"])


def test_chain_forced_response(benchmark, chain_case) -> None:  # type: ignore[no-untyped-def]
    """tf.forced_response(decoupling="coupled", ground=..., order=3) (order 3 not the default) with
    the road as a GroundInput (exact z, z' at the Gauss points, precomputed), on as many nodes as
    the peers' output points."""
    _forced(benchmark, chain_case, chain_case["model"], _chain_rounds(benchmark, chain_case))


def test_chain_control_forced_response(benchmark, chain_case) -> None:  # type: ignore[no-untyped-def]
    _control(benchmark, chain_case, chain_case["model"], _chain_rounds(benchmark, chain_case))


def test_chain_scipy_lsim(benchmark, chain_case) -> None:  # type: ignore[no-untyped-def]
    _lsim(benchmark, chain_case, chain_case["model"], _chain_rounds(benchmark, chain_case))
