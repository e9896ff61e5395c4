"""Speed of the Galerkin time-element solve, each group with its baselines side by side.

    python -m pytest benches/bench_solvers.py --benchmark-enable --benchmark-json=bench.json
    python benches/report.py bench.json > docs/performance.md

``--bench-large`` adds n = 1e8. Without ``--benchmark-enable`` (the default) every benchmark
runs once as a smoke test.

The ``defaults`` groups time the calls as a user makes them (every argument at its default),
``numpy.copy`` of as many float64 beside them; the ``peers`` groups time python-control's and
SciPy's exact propagation of the paper's model next to ``free_response``, each with its error
against the eigen-decomposition solution. Groups named ``non-default`` time faster
configurations that nobody gets without asking (``check_residual=False``).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg
import scipy.signal
import tractor_fem as tf
from scipy.integrate import solve_bvp, solve_ivp

# The default calls time the paper's Rayleigh decoupling on purpose; on these models it warns
# (DecouplingWarning, checked in tests/test_response.py), which is not what is measured here.
pytestmark = pytest.mark.filterwarnings("ignore::tractor_fem.errors.DecouplingWarning")

# The paper's first mode: omega2 = 7.4789 (rad/s)^2, B = 1.0061 1/s, on a 5 s horizon.
K, C, T = 7.4789, 1.0061, 5.0


def sizes(config) -> list[int]:
    return [10**5, 10**6, 10**7] + ([10**8] if config.getoption("--bench-large") else [])


def pytest_generate_tests(metafunc):
    if "n" in metafunc.fixturenames:
        metafunc.parametrize("n", sizes(metafunc.config), ids=lambda n: f"1e{int(math.log10(n))}")


@pytest.fixture(scope="module")
def arrays():
    cache = {}

    def get(n):
        if n not in cache:
            cache.clear()
            cache[n] = np.ones(n + 1)
        return cache[n]

    return get


def _rounds(benchmark, n):
    benchmark.extra_info["n"] = n
    return {"rounds": 3 if n > 10**7 else 7, "iterations": 1, "warmup_rounds": 1}


# -- groups: the default calls, end to end from Python ------------------------------------------


def _defaults(benchmark, n, arrays_returned):
    benchmark.group = f"defaults n={n:.0e}"
    benchmark.extra_info["arrays"] = arrays_returned
    return _rounds(benchmark, n)


def test_defaults_copy(benchmark, n, arrays):
    """The yardstick: numpy.copy of n + 1 float64 (allocating its output)."""
    a = arrays(n)
    benchmark.pedantic(np.copy, args=(a,), **_defaults(benchmark, n, 1))


@pytest.mark.parametrize("problem", ["boundary", "initial"])
def test_defaults_solve_modal(benchmark, n, problem):
    """``solve_modal`` with every default: eta, eta_dot, eta_ddot and the scaled residual."""
    kw = dict(omega2=K, damping=C, t_span=(0.0, T), n_elements=n, **{problem: (1.0, 0.0)})
    benchmark.pedantic(lambda: tf.solve_modal(**kw), **_defaults(benchmark, n, 3))


@pytest.mark.parametrize("problem", ["boundary", "initial"])
def test_defaults_eta_only(benchmark, n, problem):
    """``derivatives="none"``, every other argument at its default (the residual is checked)."""
    kw = dict(omega2=K, damping=C, t_span=(0.0, T), n_elements=n, derivatives="none", **{problem: (1.0, 0.0)})
    benchmark.pedantic(lambda: tf.solve_modal(**kw), **_defaults(benchmark, n, 1))


def test_defaults_numpy_reference(benchmark, n):
    """The NumPy/LAPACK reference backend, every other argument at its default."""
    if n > 10**7:
        pytest.skip("the reference backend needs ~10 arrays of n floats")
    kw = {"omega2": K, "damping": C, "t_span": (0.0, T), "n_elements": n, "boundary": (1.0, 0.0), "backend": "numpy"}
    benchmark.pedantic(lambda: tf.solve_modal(**kw), **_defaults(benchmark, n, 3))


PAPER = tf.SuspensionModel.paper()
X0 = (np.array([0.1, 0.0]), np.zeros(2))


@pytest.mark.parametrize("decoupling", ["rayleigh", "coupled"])
def test_defaults_free_response(benchmark, n, decoupling):
    """``free_response`` of the paper's model: t and x, v, a, eta, eta_dot, eta_ddot of two columns
    each, 13 arrays of n + 1 float64 (the unit the copy yardstick is taken in), for the modal
    decoupling; t and x, v, a (7 arrays) for ``"coupled"``, whose modal coordinates are
    projections formed when read (not read here)."""
    if n > 10**7:
        pytest.skip("seven arrays of 2 n floats at 1e8")
    kw = {} if decoupling == "rayleigh" else {"decoupling": "coupled"}
    per_column = 6 if decoupling == "rayleigh" else 3
    benchmark.pedantic(
        lambda: tf.free_response(PAPER, (0.0, T), n, initial=X0, **kw),
        **_defaults(benchmark, n, 1 + per_column * PAPER.n_dof),
    )


class _StoredGround:
    """A ground input of stored values, evaluated ahead at the nodes and at the Gauss points of
    the default elements (order 1), so that the call's time is the package's, not the input's:
    three harmonics of 2 cm, 1 cm and 0.5 cm at 1.1, 2.7 and 6.3 Hz (any values serve)."""

    def __init__(self, n: int) -> None:
        t = tf.galerkin.node_times(0.0, T, n)
        self.n_nodes = t.size
        self.nodes, self.gauss = self._wave(t), self._wave(tf.galerkin.gauss_times(t, 1).reshape(-1))

    @staticmethod
    def _wave(t):
        z, dz = np.zeros_like(t), np.zeros_like(t)
        for a, f in ((0.02, 1.1), (0.01, 2.7), (0.005, 6.3)):
            w = 2 * np.pi * f
            z += a * np.sin(w * t)
            dz += a * w * np.cos(w * t)
        return z, dz

    def displacement(self, t):
        return self.nodes[0] if t.size == self.n_nodes else self.gauss[0]

    def velocity(self, t):
        return self.nodes[1] if t.size == self.n_nodes else self.gauss[1]


@pytest.mark.parametrize("decoupling", ["rayleigh", "coupled"])
def test_defaults_forced_response(benchmark, n, decoupling):
    """``forced_response`` of the paper's model driven over the road (``ground=``), every other
    argument at its default: what ``free_response`` returns (13 or 7 arrays of n + 1 float64),
    and the two ground input columns and the suspension and tyre deflections (4 more)."""
    if n > 10**7:
        pytest.skip("eleven arrays of 2 n floats at 1e8")
    g = _StoredGround(n)
    kw = {} if decoupling == "rayleigh" else {"decoupling": "coupled"}
    per_column = 6 if decoupling == "rayleigh" else 3
    benchmark.pedantic(
        lambda: tf.forced_response(PAPER, (0.0, T), n, initial=X0, ground=g, **kw),
        **_defaults(benchmark, n, 1 + per_column * PAPER.n_dof + 4),
    )


# -- groups: exact propagation (python-control, SciPy) beside free_response -------------------


def _state_matrix(model):
    m_inv = np.linalg.inv(model.mass)
    d = model.n_dof
    return np.block([[np.zeros((d, d)), np.eye(d)], [-m_inv @ model.stiffness, -m_inv @ model.damping]])


def _exact_positions(model, t, x0, v0):
    """x(t) = Re(V exp(Lambda t) V^-1 z0), evaluated at each time directly (no stepping), checked
    against scipy.linalg.expm at a few times."""
    a = _state_matrix(model)
    lam, vec = np.linalg.eig(a)
    z0 = np.concatenate([x0, v0])
    coef = np.linalg.solve(vec, z0)
    d = model.n_dof
    x = (np.exp(np.outer(t, lam)) * coef) @ vec[:d].T
    for i in np.linspace(0, t.size - 1, 5).astype(int):
        check = scipy.linalg.expm(a * t[i]) @ z0
        assert np.max(np.abs(check[:d] - x[i].real)) < 1e-13
    return x.real


def _chain10():
    """A 10-mass chain on one ground spring and damper (as in tests/test_forced.py's chain)."""
    rng = np.random.default_rng(7)
    masses = rng.uniform(80.0, 200.0, 10)
    springs = rng.uniform(1.0e4, 3.0e4, 9)
    dampers = rng.uniform(50.0, 300.0, 9)
    ground_k, ground_b = np.zeros(10), np.zeros(10)
    ground_k[-1], ground_b[-1] = 1.5e5, 800.0
    return tf.SuspensionModel.chain(masses, springs, dampers, ground_k, ground_b)


#: The peers' models, each released from rest at a displacement.
PEER_MODELS = {
    "paper": (PAPER, X0),
    "chain10": (_chain10(), (np.linspace(0.01, 0.02, 10), np.zeros(10))),
}


@pytest.fixture(scope="module")
def exact_cache():
    return {}


def _peer_setup(benchmark, points, model_name, exact_cache):
    model, x0 = PEER_MODELS[model_name]
    benchmark.group = f"peers: {model_name} model free response, {points:.0e} output points"
    t = np.linspace(0.0, T, points)
    key = (model_name, points)
    if key not in exact_cache:
        exact_cache.clear()
        exact_cache[key] = _exact_positions(model, t, *x0)
    benchmark.extra_info["points"] = points
    benchmark.extra_info["model"] = model_name
    return model, x0, t, exact_cache[key]


PEER_POINTS = pytest.mark.parametrize("points", [10**5, 10**6], ids=["1e5", "1e6"])


def _peer_rounds(points: int) -> dict[str, int]:
    """Rounds of a peers group: 11 at 1e5 points, where a call takes milliseconds and the median of
    three swings with the machine's noise, 3 at 1e6 (a peer takes seconds there)."""
    return {"rounds": 11 if points <= 10**5 else 3, "iterations": 1, "warmup_rounds": 1}


PEER_MODEL = pytest.mark.parametrize("model_name", list(PEER_MODELS))


def _state_space(model):
    d2 = 2 * model.n_dof
    return _state_matrix(model), np.zeros((d2, 1)), np.eye(d2), np.zeros((d2, 1))


@PEER_MODEL
@PEER_POINTS
def test_peer_control_initial_response(benchmark, points, model_name, exact_cache):
    """python-control: exact discretisation (matrix exponential) of the state space model."""
    import control

    model, x0, t, exact = _peer_setup(benchmark, points, model_name, exact_cache)
    sys = control.ss(*_state_space(model))
    z0 = np.concatenate(x0)
    res = benchmark.pedantic(lambda: control.initial_response(sys, t, z0), **_peer_rounds(points))
    benchmark.extra_info["error"] = float(np.max(np.abs(res.outputs[: model.n_dof].T - exact)))


@PEER_MODEL
@PEER_POINTS
def test_peer_scipy_lsim(benchmark, points, model_name, exact_cache):
    """scipy.signal.lsim: exact propagation by the matrix exponential of the step."""
    model, x0, t, exact = _peer_setup(benchmark, points, model_name, exact_cache)
    sys = scipy.signal.StateSpace(*_state_space(model))
    z0 = np.concatenate(x0)
    res = benchmark.pedantic(lambda: scipy.signal.lsim(sys, np.zeros(points), t, X0=z0), **_peer_rounds(points))
    benchmark.extra_info["error"] = float(np.max(np.abs(res[1][:, : model.n_dof] - exact)))


@PEER_MODEL
@PEER_POINTS
@pytest.mark.parametrize("decoupling", ["rayleigh", "coupled", "coupled_order3"])
def test_peer_free_response(benchmark, points, model_name, decoupling, exact_cache):
    """``free_response`` on as many nodes as the peers' output points: every default, or
    (``coupled_order3``, a non-default setting) the coupled solve on elements of order 3."""
    model, x0, _t, exact = _peer_setup(benchmark, points, model_name, exact_cache)
    kw = {
        "rayleigh": {},
        "coupled": {"decoupling": "coupled"},
        "coupled_order3": {"decoupling": "coupled", "order": 3},
    }[decoupling]
    res = benchmark.pedantic(lambda: tf.free_response(model, (0.0, T), points - 1, initial=x0, **kw), **_peer_rounds(points))
    benchmark.extra_info["error"] = float(np.max(np.abs(res.x - exact)))


# -- groups: fewer output points than the accuracy needs elements (output decimation) ----------

#: Output points of the crossover groups (t = linspace(0, T, points)).
CROSSOVER_POINTS = pytest.mark.parametrize("points", [101, 1_001, 10_001], ids=["1e2", "1e3", "1e4"])


@pytest.fixture(scope="module")
def crossover_cache():
    return {}


def _crossover_setup(benchmark, points, model_name, cache):
    """The exact positions at the output points, python-control's error there, and the element
    count the coupled order-3 solve needs to match it: the least multiple m (points - 1), m from
    a ladder, whose error at the output points is no larger (decimated with output_every = m)."""
    import control

    model, x0 = PEER_MODELS[model_name]
    benchmark.group = f"crossover: {model_name} model free response, {points - 1:.0e} output intervals"
    key = (model_name, points)
    if key not in cache:
        t = np.linspace(0.0, T, points)
        exact = _exact_positions(model, t, *x0)
        res = control.initial_response(control.ss(*_state_space(model)), t, np.concatenate(x0))
        target = float(np.max(np.abs(res.outputs[: model.n_dof].T - exact)))
        for m in (1, 2, 3, 5, 10, 20, 50, 100, 200, 500):
            r = tf.free_response(
                model, (0.0, T), m * (points - 1), initial=x0, decoupling="coupled", order=3, output_every=m, warn=False
            )
            err = float(np.max(np.abs(r.x - exact)))
            if err <= target:
                break
        cache[key] = (t, target, m, err)
    t, target, m, err = cache[key]
    benchmark.extra_info.update(points=points, model=model_name, control_error=target, every=m, error=err)
    return model, x0, t, m


@PEER_MODEL
@CROSSOVER_POINTS
def test_crossover_control(benchmark, points, model_name, crossover_cache):
    """python-control's initial_response at the output points: its cost grows with them."""
    import control

    model, x0, t, _m = _crossover_setup(benchmark, points, model_name, crossover_cache)
    sys = control.ss(*_state_space(model))
    z0 = np.concatenate(x0)
    benchmark.pedantic(lambda: control.initial_response(sys, t, z0), rounds=5, iterations=1, warmup_rounds=1)
    benchmark.extra_info["error"] = benchmark.extra_info["control_error"]


@PEER_MODEL
@CROSSOVER_POINTS
def test_crossover_free_response(benchmark, points, model_name, crossover_cache):
    """free_response, coupled, order 3 (non-default), on as many elements as python-control's
    accuracy needs, returning only the output points (``output_every``); ``warn=False``, as the
    coarsest meshes of the ladder are warned about (their messages stay in the result)."""
    model, x0, _t, m = _crossover_setup(benchmark, points, model_name, crossover_cache)
    n = m * (points - 1)
    benchmark.pedantic(
        lambda: tf.free_response(model, (0.0, T), n, initial=x0, decoupling="coupled", order=3, output_every=m, warn=False),
        rounds=5,
        iterations=1,
        warmup_rounds=1,
    )


# -- group: one modal system, eta only, end to end from Python ---------------------------------


def test_single_copy(benchmark, n, arrays):
    """The memory-bandwidth floor: numpy.copy of n float64 (allocating its output)."""
    benchmark.group = f"non-default: eta only, check_residual=False, n={n:.0e}"
    a = arrays(n)
    benchmark.pedantic(np.copy, args=(a,), **_rounds(benchmark, n))


@pytest.mark.parametrize("problem", ["boundary", "initial"])
def test_single_rust(benchmark, n, problem):
    benchmark.group = f"non-default: eta only, check_residual=False, n={n:.0e}"
    kw = {"omega2": K, "damping": C, "t_span": (0.0, T), "n_elements": n, "derivatives": "none", "check_residual": False}
    kw[problem] = (1.0, 0.0)
    benchmark.pedantic(lambda: tf.solve_modal(**kw).eta, **_rounds(benchmark, n))


def test_single_rust_overdamped(benchmark, n):
    """The paper's second mode (overdamped) through the same path."""
    benchmark.group = f"non-default: eta only, check_residual=False, n={n:.0e}"
    kw = {
        "omega2": 56.0126,
        "damping": 38.946,
        "t_span": (0.0, T),
        "n_elements": n,
        "derivatives": "none",
        "check_residual": False,
    }
    benchmark.pedantic(lambda: tf.solve_modal(boundary=(1.0, 0.0), **kw).eta, **_rounds(benchmark, n))


def test_single_numpy_reference(benchmark, n):
    if n > 10**7:
        pytest.skip("the reference backend needs ~10 arrays of n floats")
    benchmark.group = f"non-default: eta only, check_residual=False, n={n:.0e}"
    kw = {"omega2": K, "damping": C, "t_span": (0.0, T), "n_elements": n, "derivatives": "none", "check_residual": False}
    benchmark.pedantic(lambda: tf.solve_modal(boundary=(1.0, 0.0), backend="numpy", **kw).eta, **_rounds(benchmark, n))


# -- group: a batch of 8 systems of n = 1e6, 2 threads ------------------------------------------

BATCH = 8
NB = 10**6


def test_batch_copy(benchmark):
    benchmark.group = "non-default: batch 8 x 1e6, check_residual=False"
    a = np.ones(BATCH * (NB + 1))
    benchmark.extra_info["n"] = BATCH * (NB + 1)
    benchmark.pedantic(np.copy, args=(a,), rounds=7, iterations=1, warmup_rounds=1)


def test_batch_rust(benchmark):
    benchmark.group = "non-default: batch 8 x 1e6, check_residual=False"
    rng = np.random.default_rng(0)
    k = rng.uniform(2.0, 60.0, BATCH)
    c = rng.uniform(0.0, 40.0, BATCH)
    benchmark.extra_info["n"] = BATCH * (NB + 1)
    benchmark.pedantic(
        lambda: (
            tf.solve_modal_batch(
                omega2=k,
                damping=c,
                t_span=(0.0, T),
                n_elements=NB,
                boundary=(np.ones(BATCH), np.zeros(BATCH)),
                derivatives="none",
                check_residual=False,
                threads=2,
            ).eta
        ),
        rounds=7,
        iterations=1,
        warmup_rounds=1,
    )


# -- group: time to accuracy, 1e-9 max nodal error on 200 s ------------------------------------

TA_T = 200.0
TA_MODES = {"damped": (K, C), "overdamped": (56.0126, 38.946), "undamped": (K, 0.0)}


def _exact_ivp(t, k, c):
    """eta'' + c eta' + k eta = 0, eta(0) = 1, eta'(0) = 0."""
    a = c / 2
    w2 = k - a * a
    if w2 > 0:
        w = math.sqrt(w2)
        return np.exp(-a * t) * (np.cos(w * t) + a / w * np.sin(w * t))
    r = math.sqrt(-w2)
    l1, l2 = -a + r, -a - r
    return (l2 * np.exp(l1 * t) - l1 * np.exp(l2 * t)) / (l2 - l1)


def _error(t, y, k, c):
    return float(np.max(np.abs(y - _exact_ivp(t, k, c))))


def _galerkin(k, c, n, order):
    return tf.solve_modal(
        omega2=k,
        damping=c,
        t_span=(0.0, TA_T),
        n_elements=n,
        initial=(1.0, 0.0),
        derivatives="none",
        check_residual=False,
        order=order,
    )


def _elements_for(k, c, order: int, target: float) -> int:
    """Smallest element count (to ~10 %) whose max nodal error is below `target`."""
    rate = max(math.sqrt(k), c / 2 + math.sqrt(max(c * c / 4 - k, 0.0)))
    n = max(1000, int(1.5 * rate * TA_T / order) + 1)  # no coarser than rate * h / p < 1
    while True:
        e = _error(np.linspace(0.0, TA_T, n + 1), _galerkin(k, c, n, order).eta, k, c)
        if e <= target:
            return n
        n = int(n * min(8.0, max(1.1, 1.05 * (e / target) ** (1.0 / (2 * order)))))


@pytest.mark.parametrize("mode", list(TA_MODES))
@pytest.mark.parametrize("order", [1, 2, 3])
@pytest.mark.filterwarnings("ignore::tractor_fem.errors.CoarseMeshWarning")  # time to accuracy starts on coarse meshes
def test_accuracy_galerkin(benchmark, order, mode):
    benchmark.group = f"time to 1e-9 on {TA_T:g} s ({mode} mode, IVP)"
    k, c = TA_MODES[mode]
    # A smoke run (benchmarks disabled) only checks that the path works.
    n = 20_000 if benchmark.disabled else _elements_for(k, c, order, 1e-9)
    sol = benchmark.pedantic(lambda: _galerkin(k, c, n, order), rounds=3, iterations=1, warmup_rounds=1)
    benchmark.extra_info.update(n=n, error=_error(np.linspace(0.0, TA_T, n + 1), sol.eta, k, c))


@pytest.mark.parametrize("mode", list(TA_MODES))
@pytest.mark.parametrize("method", ["DOP853", "RK45"])
def test_accuracy_solve_ivp(benchmark, method, mode):
    benchmark.group = f"time to 1e-9 on {TA_T:g} s ({mode} mode, IVP)"
    k, c = TA_MODES[mode]
    t_eval = np.linspace(0.0, TA_T, 20001)
    # Tolerances at which each method reaches about 1e-9 here (its error is then reported).
    rtol = {"DOP853": 1e-12, "RK45": 1e-11}[method]
    if benchmark.disabled:
        rtol = 1e-6

    def rhs(t, y):
        return [y[1], -c * y[1] - k * y[0]]

    run = lambda: solve_ivp(rhs, (0.0, TA_T), [1.0, 0.0], method=method, rtol=rtol, atol=1e-15, t_eval=t_eval)
    sol = benchmark.pedantic(run, rounds=1, iterations=1)
    benchmark.extra_info.update(error=_error(sol.t, sol.y[0], k, c), rtol=rtol, nfev=int(sol.nfev))


@pytest.mark.parametrize("mode", ["damped"])
def test_accuracy_solve_bvp(benchmark, mode):
    benchmark.group = f"time to 1e-9 on {TA_T:g} s ({mode} mode, IVP)"
    k, c = TA_MODES[mode]
    # solve_bvp on the equivalent two-point problem (exact end value): a collocation BVP solver.
    y_end = float(_exact_ivp(np.array([TA_T]), k, c)[0])
    x = np.linspace(0.0, TA_T, 2001 if benchmark.disabled else 20001)

    def bc(ya, yb):
        return np.array([ya[0] - 1.0, yb[0] - y_end])

    def fun(t, y):
        return np.vstack([y[1], -c * y[1] - k * y[0]])

    y0 = np.vstack([_exact_ivp(x, k, c), np.zeros_like(x)])
    tol = 1e-3 if benchmark.disabled else 1e-10
    run = lambda: solve_bvp(fun, bc, x, y0, tol=tol, max_nodes=1_000_000)
    sol = benchmark.pedantic(run, rounds=1, iterations=1)
    benchmark.extra_info.update(error=_error(x, sol.sol(x)[0], k, c), status=int(sol.status))
