"""Drive the public entry points through adversarial inputs and record what the user sees.

    python benches/reliability_cases.py [--out docs/reliability.md]

Every case is run in this process (the CLI ones in a subprocess); the outcome column is the
exception type and its message, or a short summary of the result. ``tests/test_reliability.py``
asserts the behaviour; this script only writes the table of ``docs/reliability.md``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np
import tractor_fem as tf
from tractor_fem import _core

PAPER = tf.SuspensionModel.paper()
B0 = ([0.05, 0.02], [0.0, 0.0])
HUGE = 10**15


def ro(a):
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def _summary(value) -> str:
    if isinstance(value, str):  # a CLI row, already described
        return value
    if isinstance(value, tf.FreeResponse):
        return f"ok: x shape {value.x.shape}, finite={bool(np.all(np.isfinite(value.x)))}, solvers {value.solvers}"
    if isinstance(value, tf.ModalSolution):
        return f"ok: eta shape {value.eta.shape}, solver {value.solver}, max|eta| {float(np.max(np.abs(value.eta))):.3g}"
    if isinstance(value, tf.CoupledSolution):
        return f"ok: x shape {value.x.shape}, solver {value.solver}, finite={bool(np.all(np.isfinite(value.x)))}"
    if isinstance(value, tf.BatchSolution):
        errs = [type(e).__name__ for e in value.errors if e is not None]
        return f"ok: eta shape {value.eta.shape}, errors {errs or 'none'}"
    if isinstance(value, tf.TridiagonalSolution):
        return f"ok: x = {np.array2string(value.x, precision=4)}, method {value.method}"
    if isinstance(value, tf.ModalAnalysis):
        return f"ok: omega = {np.array2string(value.omega, precision=6)} rad/s"
    if isinstance(value, tf.StabilityResult):
        return f"ok: verdict '{value.verdict}'"
    if isinstance(value, tf.WholeDomainSolution):
        return f"ok: cond {value.condition_number:.3g}"
    if isinstance(value, tf.DecouplingComparison):
        return f"ok: max_difference { ({k: f'{v:.3g}' for k, v in value.max_difference.items()}) }"
    if isinstance(value, tf.SweepResult):
        return f"ok: {len(value.table)} rows, {value.n_failed} failed"
    if isinstance(value, tf.StreamedSweep):
        names = ", ".join(p.name for p in value.paths)
        return f"ok: {value.n_rows} rows streamed to {names} in {value.row_groups} row groups, {value.n_failed} failed"
    if isinstance(value, tf.SweepEstimate):
        return f"ok: {value.text()}"
    if isinstance(value, tf.SuspensionModel):
        return "ok: model accepted"
    if isinstance(value, np.ndarray):
        return f"ok: {np.array2string(value, precision=4)}"
    return f"ok: {value!r}"[:200]


def run_case(fn) -> str:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            out = _summary(fn())
        except BaseException as exc:
            if isinstance(exc, (KeyboardInterrupt, SystemExit)):
                raise
            out = f"{type(exc).__name__}: {exc}"
    for w in caught:
        out += f" [warning {w.category.__name__}: {str(w.message)[:160]}]"
    return out


def model_cases():
    yield "SuspensionModel(mass=0)", lambda: tf.SuspensionModel([[0.0]], [[0.0]], [[1.0]])
    yield "two_dof(m1=-1)", lambda: tf.SuspensionModel.two_dof(m1=-1, m2=1, k1=1, k2=1, b1=0, b2=0)
    yield "mass [[1,2],[2,1]] (not PD)", lambda: tf.SuspensionModel([[1, 2], [2, 1]], np.zeros((2, 2)), np.eye(2))
    yield "stiffness non-symmetric", lambda: tf.SuspensionModel(np.eye(2), np.zeros((2, 2)), [[2, -1], [0, 1]])
    yield "stiffness negative spring", lambda: tf.SuspensionModel(np.eye(1), [[0.0]], [[-1.0]])
    yield "chain springs [-1]", lambda: tf.SuspensionModel.chain([1, 1], [-1.0], [0.0])
    neg = tf.SuspensionModel(np.eye(1), [[0.0]], [[-1.0]], allow_indefinite=True)
    yield "stability(negative spring, allow_indefinite)", lambda: tf.stability(neg)
    negb = tf.SuspensionModel(np.eye(1), [[-0.1]], [[1.0]], allow_indefinite=True)
    yield "stability(negative damper, allow_indefinite)", lambda: tf.stability(negb)
    yield "modal_analysis(negative spring)", lambda: tf.modal_analysis(neg)
    yield "free_response(negative spring, initial)", lambda: tf.free_response(neg, (0, 1), 10, initial=([1.0], [0.0]))
    ff = tf.SuspensionModel.chain([1.0, 2.0], [100.0], [1.0])
    yield "modal_analysis(free-free chain)", lambda: tf.modal_analysis(ff)
    yield "stability(free-free chain)", lambda: tf.stability(ff)
    yield "free_response(free-free, initial)", lambda: tf.free_response(ff, (0, 1), 100, initial=([0.1, 0.0], [0.0, 0.0]))
    yield "free_response(free-free, boundary)", lambda: tf.free_response(ff, (0, 1), 100, boundary=([0.1, 0.0], [0.0, 0.0]))
    yield (
        "free_response(free-free, coupled)",
        lambda: tf.free_response(ff, (0, 1), 100, initial=([0.1, 0.0], [0.0, 0.0]), decoupling="coupled"),
    )
    rep = tf.SuspensionModel(np.eye(2), 0.1 * np.eye(2), 4.0 * np.eye(2))
    yield "modal_analysis(repeated frequencies)", lambda: tf.modal_analysis(rep)
    yield "free_response(repeated frequencies)", lambda: tf.free_response(rep, (0, 1), 100, initial=([1.0, 2.0], [0.0, 0.0]))
    big = tf.SuspensionModel.two_dof(m1=1.0, m2=1e12, k1=1.0, k2=1e12, b1=0.0, b2=0.0)
    yield "modal_analysis(ratios 1e12)", lambda: tf.modal_analysis(big)
    yield "free_response(ratios 1e12)", lambda: tf.free_response(big, (0, 1), 1000, initial=([1.0, 1.0], [0.0, 0.0]))
    yield (
        "solve_coupled(ratios 1e12)",
        lambda: tf.solve_coupled(big, t_span=(0, 1), n_elements=1000, initial=([1.0, 1.0], [0.0, 0.0])),
    )
    tiny = tf.SuspensionModel([[1e-200]], [[0.0]], [[1e-200]])
    yield "free_response(mass 1e-200, k 1e-200)", lambda: tf.free_response(tiny, (0, 1), 100, initial=([1.0], [0.0]))


def size_cases():
    for n in (0, 1, 2):
        yield f"free_response(n_elements={n}, boundary)", lambda n=n: tf.free_response(PAPER, (0, 5), n, boundary=B0)
        yield f"free_response(n_elements={n}, initial)", lambda n=n: tf.free_response(PAPER, (0, 5), n, initial=B0)
        yield (
            f"solve_coupled(n_elements={n}, boundary)",
            lambda n=n: tf.solve_coupled(PAPER, t_span=(0, 5), n_elements=n, boundary=B0),
        )
        yield (
            f"solve_coupled(n_elements={n}, initial)",
            lambda n=n: tf.solve_coupled(PAPER, t_span=(0, 5), n_elements=n, initial=B0),
        )
        yield (
            f"solve_modal_batch(n_elements={n})",
            lambda n=n: tf.solve_modal_batch(
                omega2=[1.0, 4.0], damping=[0.1, 0.1], t_span=(0, 1), n_elements=n, initial=([1, 1], [0, 0])
            ),
        )
        yield f"solve_tridiagonal(size {n})", lambda n=n: tf.solve_tridiagonal(np.ones(n), 4 * np.ones(n), np.ones(n), np.ones(n))
        yield (
            f"solve_whole_domain(n_terms={n})",
            lambda n=n: tf.solve_whole_domain(omega2=1.0, damping=0.1, t_span=(0, 1), n_terms=n, boundary=(1, 0)),
        )
    yield (
        "solve_modal_batch(omega2=[]) (zero systems)",
        lambda: tf.solve_modal_batch(omega2=[], damping=[], t_span=(0, 1), n_elements=10, initial=([], [])),
    )
    yield "compare_decoupling(n_elements=1)", lambda: tf.compare_decoupling(PAPER, (0, 5), 1, boundary=B0)
    yield (
        "sweep({'k1': []})",
        lambda: tf.sweep({"k1": []}, t_span=(0, 1), n_elements=10, initial=B0, execution=tf.SweepExecution(progress=False)),
    )
    yield (
        "sweep(n_elements=0)",
        lambda: tf.sweep({"k1": [1.0]}, t_span=(0, 1), n_elements=0, initial=B0, execution=tf.SweepExecution(progress=False)),
    )
    yield (
        "sweep({'n_elements': [0]})",
        lambda: tf.sweep(
            {"n_elements": [0, 10]}, t_span=(0, 1), n_elements=10, initial=B0, execution=tf.SweepExecution(progress=False)
        ),
    )
    for bad in (2.0, -3, True, "10", None):
        yield f"free_response(n_elements={bad!r})", lambda bad=bad: tf.free_response(PAPER, (0, 5), bad, initial=B0)
        yield (
            f"solve_coupled(n_elements={bad!r})",
            lambda bad=bad: tf.solve_coupled(PAPER, t_span=(0, 5), n_elements=bad, initial=B0),
        )
    yield (
        "solve_whole_domain(n_terms=5.0)",
        lambda: tf.solve_whole_domain(omega2=1.0, damping=0.1, t_span=(0, 1), n_terms=5.0, boundary=(1, 0)),
    )


def memory_cases():
    yield f"free_response(n_elements={HUGE})", lambda: tf.free_response(PAPER, (0, 5), HUGE, initial=B0)
    yield (
        f"free_response(n_elements={HUGE}, coupled)",
        lambda: tf.free_response(PAPER, (0, 5), HUGE, initial=B0, decoupling="coupled"),
    )
    yield f"solve_coupled(n_elements={HUGE})", lambda: tf.solve_coupled(PAPER, t_span=(0, 5), n_elements=HUGE, boundary=B0)
    yield "solve_coupled(n_elements=2**64)", lambda: tf.solve_coupled(PAPER, t_span=(0, 5), n_elements=2**64, boundary=B0)
    yield f"compare_decoupling(n_elements={HUGE})", lambda: tf.compare_decoupling(PAPER, (0, 5), HUGE, boundary=B0)
    yield (
        f"solve_modal_batch(n_elements={HUGE})",
        lambda: tf.solve_modal_batch(
            omega2=[1.0, 4.0], damping=[0.1, 0.1], t_span=(0, 1), n_elements=HUGE, initial=([1, 1], [0, 0])
        ),
    )
    yield (
        f"sweep(n_elements={HUGE})",
        lambda: tf.sweep({"k1": [1.0]}, t_span=(0, 5), n_elements=HUGE, initial=B0, execution=tf.SweepExecution(progress=False)),
    )
    yield (
        "solve_whole_domain(n_terms=10**6)",
        lambda: tf.solve_whole_domain(omega2=1.0, damping=0.1, t_span=(0, 1), n_terms=10**6, boundary=(1, 0)),
    )
    yield (
        "solve_whole_domain(t_eval of 10**12 points)",
        lambda: tf.solve_whole_domain(
            omega2=1.0, damping=0.1, t_span=(0, 1), n_terms=5, boundary=(1, 0), t_eval=np.broadcast_to(0.5, (10**12,))
        ),
    )


def array_cases():
    for label, val in (
        ("NaN", [np.nan, 0.0]),
        ("inf", [np.inf, 0.0]),
        ("wrong length", [0.1, 0.2, 0.3]),
        ("int dtype", np.array([1, 0])),
        ("float32", np.array([0.05, 0.02], dtype=np.float32)),
        ("strided", np.array([0.05, 9, 0.02, 9])[::2]),
        ("read-only", ro([0.05, 0.02])),
        ("list", [0.05, 0.02]),
        ("string", "ab"),
        ("complex", np.array([1j, 0])),
    ):
        yield f"free_response(initial[0]={label})", lambda v=val: tf.free_response(PAPER, (0, 5), 100, initial=(v, [0, 0]))
        yield (
            f"solve_coupled(boundary[1]={label})",
            lambda v=val: tf.solve_coupled(PAPER, t_span=(0, 5), n_elements=100, boundary=([0, 0], v)),
        )
    for span in ((1.0, 0.0), (1.0, 1.0), (0, np.nan), (0,), None):
        yield f"free_response(t_span={span!r})", lambda s=span: tf.free_response(PAPER, s, 10, initial=B0)
        yield f"solve_coupled(t_span={span!r})", lambda s=span: tf.solve_coupled(PAPER, t_span=s, n_elements=10, initial=B0)
    yield "free_response(boundary and initial)", lambda: tf.free_response(PAPER, (0, 5), 10, boundary=B0, initial=B0)
    yield "solve_coupled(neither)", lambda: tf.solve_coupled(PAPER, t_span=(0, 5), n_elements=10)
    F = np.asfortranarray(np.array([[425.0, 1.0], [1.0, 225.0]]))
    yield "SuspensionModel(Fortran-order mass)", lambda: tf.SuspensionModel(F, PAPER.damping, PAPER.stiffness)
    yield "solve_tridiagonal(NaN in diag)", lambda: tf.solve_tridiagonal([0, 1], [np.nan, 2], [1, 0], [1, 1])
    yield "solve_tridiagonal(int lists)", lambda: tf.solve_tridiagonal([0, 1], [4, 4], [1, 0], [1, 2])
    yield "solve_tridiagonal(rhs wrong length)", lambda: tf.solve_tridiagonal([0, 1], [4, 4], [1, 0], [1, 2, 3])
    yield "solve_tridiagonal(singular [[0,0],[0,0]])", lambda: tf.solve_tridiagonal([0, 0], [0, 0], [0, 0], [1, 1])
    yield "solve_tridiagonal(2-D diag)", lambda: tf.solve_tridiagonal([0, 1], [[4, 4]], [1, 0], [1, 2])
    yield "element_matrix(h=0)", lambda: tf.element_matrix(1.0, 0.1, 1.0, 0.0)
    yield "element_matrix(mass=nan)", lambda: tf.element_matrix(np.nan, 0.1, 1.0, 0.1)
    yield "element_matrix(h=1e-320)", lambda: tf.element_matrix(1.0, 0.1, 1.0, 1e-320)
    yield "element_matrix(mass=1e300, h=1e-300)", lambda: tf.element_matrix(1e300, 0.1, 1.0, 1e-300)
    yield "element_matrix(True, ...)", lambda: tf.element_matrix(True, 0.1, 1.0, 0.1)
    yield (
        "solve_modal_batch(omega2 with NaN)",
        lambda: tf.solve_modal_batch(omega2=[1.0, np.nan], damping=0.0, t_span=(0, 1), n_elements=10, initial=([1, 1], [0, 0])),
    )
    yield (
        "solve_modal_batch(mass=0)",
        lambda: tf.solve_modal_batch(omega2=[1.0], damping=0.0, mass=0.0, t_span=(0, 1), n_elements=10, initial=([1], [0])),
    )
    yield (
        "solve_modal_batch(damping wrong length)",
        lambda: tf.solve_modal_batch(
            omega2=[1.0, 2.0, 3.0], damping=[0.1, 0.2], t_span=(0, 1), n_elements=10, initial=([1, 1, 1], [0, 0, 0])
        ),
    )
    yield (
        "solve_modal_batch(load wrong shape)",
        lambda: tf.solve_modal_batch(
            omega2=[1.0], damping=[0.1], t_span=(0, 1), n_elements=10, initial=([1], [0]), load=np.zeros((1, 5))
        ),
    )


def scale_cases():
    for v in (1e-300, 1e300, 1e308):
        yield f"free_response(initial x0={v:g})", lambda v=v: tf.free_response(PAPER, (0, 5), 1000, initial=([v, v], [0, 0]))
        yield (
            f"solve_coupled(initial x0={v:g})",
            lambda v=v: tf.solve_coupled(PAPER, t_span=(0, 5), n_elements=1000, initial=([v, v], [0, 0])),
        )
        yield (
            f"solve_coupled(boundary xa={v:g})",
            lambda v=v: tf.solve_coupled(PAPER, t_span=(0, 5), n_elements=1000, boundary=([v, v], [0, 0])),
        )
        yield (
            f"solve_modal(initial={v:g})",
            lambda v=v: tf.solve_modal(omega2=4.0, damping=0.1, t_span=(0, 5), n_elements=1000, initial=(v, 0.0)),
        )
    yield (
        "solve_tridiagonal(entries 1e-300)",
        lambda: tf.solve_tridiagonal(*(1e-300 * np.array(a) for a in ([0, 1, 1], [4, 4, 4], [1, 1, 0], [1, 2, 3]))),
    )
    yield (
        "solve_tridiagonal(entries 1e300, rhs 1e300)",
        lambda: tf.solve_tridiagonal([0, 1e300, 1e300], [4e300, 4e300, 4e300], [1e300, 1e300, 0], [1e300, 2e300, 3e300]),
    )
    yield (
        "solve_tridiagonal(diag 1e-300, rhs 1e300)",
        lambda: tf.solve_tridiagonal([0, 0], [1e-300, 1e-300], [0, 0], [1e300, 1e300]),
    )


def core_cases():
    """The bindings called directly with the typed problem objects (``_core.Mesh`` etc.)."""
    z, o, e = np.zeros(2), np.ones(2), np.eye(2)
    B, I = _core.ConditionKind.BOUNDARY, _core.ConditionKind.INITIAL
    copts = _core.CoupledOptions(method=_core.CoupledMethod.AUTO, check_residual=True, threads=None)
    opts = _core.Options(
        method=_core.Method.AUTO,
        pivoting=_core.Pivoting.AUTO,
        derivatives=_core.Derivatives.CENTRAL,
        check_residual=True,
        threads=None,
    )

    def mesh(n=10, t1=0.0, t2=1.0, nodes=None):
        return _core.Mesh(t1=t1, t2=t2, n_elements=n, nodes=nodes)

    def coupled(m=e, kind=I, first=z, n=10, t1=0.0, t2=1.0, options=copts, batch=False):
        conds = _core.ArrayConditions(kind=kind, first=first, second=np.zeros(first.size))
        fn = _core.solve_coupled_batch if batch else _core.solve_coupled
        return fn(mass=m, damping=0 * e, stiffness=e, mesh=mesh(n, t1, t2), conditions=conds, options=options)

    def batch(c=o, load=None, nodes=None, order=1, threads=None, **inputs):
        msh = mesh() if nodes is None else _core.Mesh(t1=0.0, t2=1.0, n_elements=nodes.size - 1, nodes=nodes)
        options = (
            opts
            if threads is None
            else _core.Options(
                method=_core.Method.AUTO,
                pivoting=_core.Pivoting.AUTO,
                derivatives=_core.Derivatives.CENTRAL,
                check_residual=True,
                threads=threads,
            )
        )
        return _core.solve_modal_batch(
            mass=o,
            damping=c,
            omega2=o,
            mesh=msh,
            conditions=_core.ArrayConditions(kind=I, first=o, second=o),
            load=load,
            order=order,
            options=options,
            **inputs,
        )

    def modal(m=1.0, n=4, load=None):
        return _core.solve_modal(
            mass=m,
            damping=0.0,
            omega2=1.0,
            mesh=mesh(n),
            conditions=_core.Conditions(kind=I, first=1.0, second=0.0),
            load=load,
            order=1,
            options=opts,
        )

    def tri(lo, d, up, rhs, method=_core.TridiagonalMethod.AUTO):
        return _core.solve_tridiagonal(lower=lo, diag=d, upper=up, rhs=rhs, method=method)

    yield "_core.solve_coupled(dof=0)", lambda: coupled(m=np.zeros((0, 0)))
    yield "_core.solve_coupled(mass of wrong shape)", lambda: coupled(m=np.ones((2, 3)))
    yield "_core.solve_coupled(n=0)", lambda: coupled(kind=B, n=0)
    yield "_core.solve_coupled(initial of wrong length)", lambda: coupled(first=np.zeros(1))
    yield "_core.ConditionKind('sideways')", lambda: _core.ArrayConditions(kind="sideways", first=z, second=z)
    yield "_core.solve_coupled(huge n)", lambda: coupled(n=2**62)
    yield "_core.solve_coupled(t2 < t1)", lambda: coupled(t1=1.0, t2=0.0)
    yield (
        "_core.solve_coupled(singular mass)",
        lambda: coupled(
            m=np.zeros((2, 2)),
            kind=B,
            options=_core.CoupledOptions(method=_core.CoupledMethod.BLOCK_THOMAS, check_residual=True, threads=None),
        ),
    )
    yield "_core.solve_coupled_batch(ragged)", lambda: coupled(first=np.zeros(3), batch=True)
    yield "_core.solve_modal_batch(lengths 2/1)", lambda: batch(c=np.ones(1))
    yield "_core.solve_modal_batch(load too short)", lambda: batch(load=np.zeros(3))
    yield "_core.Mesh(nodes too short)", lambda: _core.Mesh(t1=0.0, t2=1.0, n_elements=10, nodes=np.array([0.0, 1.0]))
    yield "_core.solve_modal_batch(order=7)", lambda: batch(order=7)
    u20, u11 = [np.ones(20), np.ones(20)], [np.ones(11), np.ones(11)]

    def first_error(out):
        """A batch's per-system results: the first system's exception raised, as the Python layer does."""
        for r in out[3]:
            if isinstance(r, BaseException):
                raise r
        return out

    yield "_core.solve_modal_batch(load_inputs_gauss, no weights)", lambda: batch(load_inputs_gauss=u20)
    yield (
        "_core.solve_modal_batch(load_inputs_gauss, 3 weights for 2 systems x 2 inputs)",
        lambda: batch(load_inputs_gauss=u20, load_inputs_nodal=u11, load_weights=np.ones(3)),
    )
    yield (
        "_core.solve_modal_batch(load_inputs_gauss of 19 values)",
        lambda: first_error(batch(load_inputs_gauss=[np.ones(20), np.ones(19)], load_inputs_nodal=u11, load_weights=np.ones(4))),
    )
    yield (
        "_core.solve_modal_batch(load_inputs_nodal missing, derivatives)",
        lambda: first_error(batch(load_inputs_gauss=u20, load_weights=np.ones(4))),
    )
    yield "_core.Options(threads=0)", lambda: batch(threads=0)
    yield "_core.solve_modal(n=0)", lambda: modal(n=0)
    yield "_core.Mesh(nodes decreasing)", lambda: _core.Mesh(t1=0.0, t2=1.0, n_elements=2, nodes=np.array([0.0, 2.0, 1.0]))
    yield "_core.solve_modal(load too short)", lambda: modal(load=np.zeros(2))
    yield "_core.solve_modal(mass=-1)", lambda: modal(m=-1.0)
    yield "_core.solve_tridiagonal(lengths 3/2/2/2)", lambda: tri(np.ones(3), o, o, o)
    yield (
        "_core.solve_tridiagonal(empty)",
        lambda: tri(np.ones(0), np.ones(0), np.ones(0), np.ones(0), _core.TridiagonalMethod.PIVOTED),
    )
    yield "_core.solve_tridiagonal(lengths 2/2/2/1, thomas)", lambda: tri(o, o, o, np.ones(1), _core.TridiagonalMethod.THOMAS)
    yield "_core.element_matrix(h=0)", lambda: _core.element_matrix(mass=1.0, damping=0.0, omega2=1.0, h=0.0)
    yield "_core.element_matrix(nan)", lambda: _core.element_matrix(mass=np.nan, damping=0.0, omega2=1.0, h=1.0)


CONFIG_BASE = '[model]\npreset = "paper"\n[scenario]\nt_span = [0, 1]\nn_elements = 10\ninitial = {{ displacement = [0.05, 0.02], velocity = [0, 0] }}\n{extra}'
SWEEP_BASE = '[model]\npreset = "paper"\n[scenario]\nt_span = [0, 1]\nn_elements = 10\ninitial = {{ displacement = [0.05, 0.02], velocity = [0, 0] }}\n[sweep]\n{sweep}\n[output]\nstem = "s"\n'

CLI_RUN = {
    "n_elements = 0": CONFIG_BASE.replace("n_elements = 10", "n_elements = 0").format(extra=""),
    "n_elements = -5": CONFIG_BASE.replace("n_elements = 10", "n_elements = -5").format(extra=""),
    "n_elements = 10.0": CONFIG_BASE.replace("n_elements = 10", "n_elements = 10.0").format(extra=""),
    "n_elements = true": CONFIG_BASE.replace("n_elements = 10", "n_elements = true").format(extra=""),
    "n_elements = 10**15": CONFIG_BASE.replace("n_elements = 10", "n_elements = 1000000000000000").format(extra=""),
    "t_span = [0, nan]": CONFIG_BASE.replace("t_span = [0, 1]", "t_span = [0, nan]").format(extra=""),
    "t_span = [1, 0]": CONFIG_BASE.replace("t_span = [0, 1]", "t_span = [1, 0]").format(extra=""),
    "velocity = [inf, 0]": CONFIG_BASE.replace("velocity = [0, 0]", "velocity = [inf, 0]").format(extra=""),
    "damped = 1": CONFIG_BASE.format(extra="damped = 1\n"),
    "decoupling = 3": CONFIG_BASE.format(extra="decoupling = 3\n"),
    "[output] format = 'xls'": CONFIG_BASE.format(extra='[output]\nformat = "xls"\n'),
    "[output] stem = '../x'": CONFIG_BASE.format(extra='[output]\nstem = "../x"\n'),
    "[output] colour = 1": CONFIG_BASE.format(extra="[output]\ncolour = 1\n"),
    "[extra] section": CONFIG_BASE.format(extra="[extra]\na = 1\n"),
    "[model] m1 = -1 (no preset)": "[model]\nm1 = -1.0\nm2 = 1.0\nk1 = 1.0\nk2 = 1.0\nb1 = 0.0\nb2 = 0.0\n[scenario]\nt_span = [0, 1]\nn_elements = 10\ninitial = { displacement = [0, 0], velocity = [0, 0] }\n",
    "[model] mass = [[1, 2], [2, 1]]": "[model]\nmass = [[1.0, 2.0], [2.0, 1.0]]\ndamping = [[0.0, 0.0], [0.0, 0.0]]\nstiffness = [[1.0, 0.0], [0.0, 1.0]]\n[scenario]\nt_span = [0, 1]\nn_elements = 10\ninitial = { displacement = [0, 0], velocity = [0, 0] }\n",
    "[model] stiffness = [[1, nan], [nan, 1]]": "[model]\nmass = [[1.0, 0.0], [0.0, 1.0]]\ndamping = [[0.0, 0.0], [0.0, 0.0]]\nstiffness = [[1.0, nan], [nan, 1.0]]\n[scenario]\nt_span = [0, 1]\nn_elements = 10\ninitial = { displacement = [0, 0], velocity = [0, 0] }\n",
    "[model] missing": "[scenario]\nt_span = [0, 1]\nn_elements = 10\ninitial = { displacement = [0, 0], velocity = [0, 0] }\n",
    "empty file": "",
    "binary garbage": "\x00\x01\x02",
}
CLI_SWEEP = {
    "k1 = [nan]": "k1 = [nan]",
    "k1 = []": "k1 = []",
    "k1 = 5": "k1 = 5",
    "colour = [1]": "colour = [1.0]",
    "n_elements = [0]": "n_elements = [0]",
    "n_elements = [1000000000000000]": "n_elements = [1000000000000000]",
    "k1 = [-1.0, 7500.0] (one failing case)": "k1 = [-1.0, 7500.0]",
    "chunk_size = 0": "k1 = [1.0]\nchunk_size = 0",
    "settling_band = inf": "k1 = [1.0]\nsettling_band = inf",
}


def cli(*args, cwd=None):
    res = subprocess.run([sys.executable, "-m", "tractor_fem.cli", *args], capture_output=True, text=True, cwd=cwd, timeout=600)
    err = res.stderr.strip().splitlines()
    tail = err[-1] if err else ""
    return f"exit {res.returncode}; stderr ({len(err)} line{'s' if len(err) != 1 else ''}): {tail}"


def cli_out(*args):
    """A CLI run that succeeds: the exit status and its first two stdout lines (the estimate, the summary)."""
    res = subprocess.run([sys.executable, "-m", "tractor_fem.cli", *args], capture_output=True, text=True, timeout=600)
    lines = res.stdout.strip().splitlines()
    return f"exit {res.returncode}; stdout: " + " / ".join(lines[:2])


def cli_cases(tmp: Path):
    for label, text in CLI_RUN.items():
        p = tmp / "run.toml"
        yield f"run: {label}", lambda text=text, p=p: (p.write_text(text), cli("run", str(p), "--out", str(tmp / "o")))[1]
    for i, (label, text) in enumerate(CLI_SWEEP.items()):
        p = tmp / "sweep.toml"
        out = tmp / f"sweep{i}"  # a folder of its own: a case that writes leaves nothing for the next
        yield (
            f"sweep: {label}",
            lambda text=text, p=p, out=out: (
                p.write_text(SWEEP_BASE.format(sweep=text)),
                cli("sweep", str(p), "--out", str(out), "--no-progress"),
            )[1],
        )
    blocker = tmp / "blocker"
    blocker.write_text("x")
    good = tmp / "good.toml"
    good.write_text(CONFIG_BASE.format(extra=""))
    gsweep = tmp / "gsweep.toml"
    gsweep.write_text(SWEEP_BASE.format(sweep="k1 = [1.0]"))
    yield "run --out under a regular file", lambda: cli("run", str(good), "--out", str(blocker / "sub"))
    yield "sweep --out under a regular file", lambda: cli("sweep", str(gsweep), "--out", str(blocker / "sub"), "--no-progress")
    yield "paper --out under a regular file", lambda: cli("paper", "--out", str(blocker / "sub"))
    if os.geteuid() != 0:  # root writes into a mode-555 folder anyway
        ro_dir = tmp / "readonly"
        ro_dir.mkdir()
        ro_dir.chmod(0o555)
        yield "run --out read-only folder", lambda: cli("run", str(good), "--out", str(ro_dir))
        yield "paper --out read-only folder", lambda: cli("paper", "--out", str(ro_dir))
    ssweep = tmp / "ssweep.toml"
    ssweep.write_text(SWEEP_BASE.format(sweep="k1 = [5000.0, 7500.0]\nb1 = [10.0, 40.0]"))
    yield (
        "sweep --memory-budget 0.001 (streams)",
        lambda: cli_out("sweep", str(ssweep), "--out", str(tmp / "so"), "--no-progress", "--memory-budget", "0.001"),
    )
    yield "sweep --memory-budget -1", lambda: cli("sweep", str(ssweep), "--out", str(tmp / "so2"), "--memory-budget", "-1")
    yield "run missing.toml", lambda: cli("run", str(tmp / "missing.toml"))
    yield "run CONFIG is a folder", lambda: cli("run", str(tmp))


def resonance_cases():
    import math

    w1 = float(tf.modal_analysis(PAPER).omega[0])
    yield (
        "solve_modal(omega2=1, t_span=(0, pi), boundary=(1, 0))",
        lambda: tf.solve_modal(omega2=1.0, damping=0.0, t_span=(0, math.pi), n_elements=1000, boundary=(1, 0)),
    )
    yield (
        "free_response(paper undamped, (0, pi/omega_1), boundary)",
        lambda: tf.free_response(PAPER, (0, math.pi / w1), 1000, boundary=B0, damped=False),
    )
    yield (
        "free_response(paper undamped, (0, pi/omega_1), boundary, coupled)",
        lambda: tf.free_response(PAPER, (0, math.pi / w1), 1000, boundary=B0, damped=False, decoupling="coupled"),
    )
    yield (
        "solve_modal(damped, omega_d T = 2 pi)",
        lambda: tf.solve_modal(omega2=9.09, damping=0.6, t_span=(0, 2 * math.pi / 3.0), n_elements=4000, boundary=(1, 0.5)),
    )
    yield (
        "solve_modal(omega T / pi = 1 + 1e-5, boundary)",
        lambda: tf.solve_modal(omega2=(1 + 1e-5) ** 2, t_span=(0, math.pi), n_elements=200000, boundary=(1, 0)),
    )
    yield (
        "solve_modal(omega T / pi = 1 + 1e-4, 100 elements)",
        lambda: tf.solve_modal(omega2=(1 + 1e-4) ** 2, t_span=(0, math.pi), n_elements=100, boundary=(1, 0)),
    )
    yield (
        "solve_modal_batch(omega2=[1, 4.3], (0, pi), boundary)",
        lambda: tf.solve_modal_batch(
            omega2=[1.0, 4.3], damping=0.0, t_span=(0, math.pi), n_elements=1000, boundary=([1.0, 1.0], [0.0, 0.0])
        ),
    )
    yield (
        "solve_modal(omega2=56.0126, (0, 1000), 20000, initial)",
        lambda: tf.solve_modal(omega2=56.0126, t_span=(0, 1000), n_elements=20000, initial=(1, 0)),
    )
    yield (
        "solve_coupled(paper undamped, (0, 500), 20000, initial)",
        lambda: tf.solve_coupled(PAPER.undamped(), t_span=(0, 500), n_elements=20000, initial=B0),
    )
    yield (
        "stability(chain([1,1],[1e6],[0],[1,0],[0,0]))",
        lambda: tf.stability(tf.SuspensionModel.chain([1.0, 1.0], [1e6], [0.0], [1.0, 0.0], [0.0, 0.0])),
    )
    yield (
        "stability(free-free chain, springs [1e12], undamped)",
        lambda: tf.stability(tf.SuspensionModel.chain([1.0, 1.0], [1e12], [0.0])),
    )
    yield (
        "solve_whole_domain(t_span=(100, 105), n_terms=25, monomial)",
        lambda: tf.solve_whole_domain(omega2=4.0, damping=0.3, t_span=(100, 105), n_terms=25, boundary=(1, 0.3)),
    )
    yield (
        "solve_whole_domain(t_span=(100, 105), n_terms=25, legendre)",
        lambda: tf.solve_whole_domain(
            omega2=4.0, damping=0.3, t_span=(100, 105), n_terms=25, boundary=(1, 0.3), basis="legendre"
        ),
    )


def long_horizon_cases():
    """Two-point problems over many decay times (docs/coupled.md, "Long horizons")."""
    crit = dict(omega2=1.0, damping=2.0, n_elements=100_000, order=3)
    yield "solve_modal(critical, (0, 1000), boundary=(1, 0))", lambda: tf.solve_modal(t_span=(0, 1000), boundary=(1, 0), **crit)
    m1 = tf.SuspensionModel(mass=[[1.0]], damping=[[2.0]], stiffness=[[1.0]])
    yield (
        "free_response(1 dof critical, (0, 1000), boundary, coupled)",
        lambda: tf.free_response(m1, (0, 1000), 100_000, boundary=([1.0], [0.0]), decoupling="coupled", order=3),
    )
    # three modes decaying at 0.31, 1.50, 3.49 1/s (benches/coupled_long_horizon.py)
    mm = np.diag([2.0, 1.0, 1.5])
    kk = np.array([[300.0, -100.0, 0.0], [-100.0, 250.0, -150.0], [0.0, -150.0, 150.0]])
    three = tf.SuspensionModel(mass=mm, damping=0.2 * mm + 0.02 * kk, stiffness=kk)
    xa = ([0.01, -0.02, 0.03], [0.0, 0.0, 0.0])
    for horizon in (8.0, 20.0):
        yield (
            f"solve_coupled(3 dof, (0, {horizon:g}), x(T) = 0)",
            lambda h=horizon: tf.solve_coupled(three, t_span=(0, h), n_elements=40_000, boundary=xa, order=3),
        )
    # a constant load whose steady state is given as the far value: met by cancellation
    f = 0.3
    for horizon in (30.0, 40.0, 100.0):
        yield (
            f"solve_modal(critical, load {f}, (0, {horizon:g}), boundary=(1, {f}))",
            lambda h=horizon: tf.solve_modal(t_span=(0, h), boundary=(1.0, f), load=np.full(100_001, f), **crit),
        )
    for how in ("diagonal", "coupled"):
        yield (
            f"forced_response(1 dof critical, load {f}, (0, 40), boundary, {how})",
            lambda how=how: tf.forced_response(
                m1, (0, 40), 100_000, boundary=([1.0], [f]), load=np.full((100_001, 1), f), decoupling=how, order=3
            ),
        )


FORCED = dict(t_span=(0.0, 1.0), n_elements=10, initial=([0.0, 0.0], [0.0, 0.0]))
EXCITATION_RUN = CONFIG_BASE.replace(
    "initial = {{ displacement = [0.05, 0.02], velocity = [0, 0] }}", "initial = {{ displacement = [0, 0], velocity = [0, 0] }}"
)


def forcing_cases(tmp: Path):
    """Bad forces, ground inputs, roads and profiles (``forced_response``, ``frequency_response``,
    ``Road``, ``[excitation]``): one line naming the argument or key, nothing written half."""
    nodes = 11
    for dec in ("rayleigh", "coupled"):
        yield (
            f"forced_response(load shape (11, 3), {dec})",
            lambda d=dec: tf.forced_response(PAPER, **FORCED, load=np.zeros((nodes, 3)), decoupling=d),
        )
        bad = np.zeros((nodes, 2))
        bad[4, 1] = np.nan
        yield (
            f"forced_response(load NaN at (4, 1), {dec})",
            lambda d=dec, b=bad: tf.forced_response(PAPER, **FORCED, load=b, decoupling=d),
        )
        yield (
            f"forced_response(load callable raises, {dec})",
            lambda d=dec: tf.forced_response(PAPER, **FORCED, load=lambda t: 1 / 0, decoupling=d),
        )
        yield (
            f"forced_response(load callable shape (len(t),), {dec})",
            lambda d=dec: tf.forced_response(PAPER, **FORCED, load=lambda t: np.zeros(t.size), decoupling=d),
        )
        yield (
            f"forced_response(load callable inf at the Gauss points, {dec})",
            lambda d=dec: tf.forced_response(
                PAPER, **FORCED, load=lambda t: np.full((t.size, 2), np.inf if t.size != nodes else 0.0), decoupling=d
            ),
        )
        yield (
            f"forced_response(ground 5 nodal values, {dec})",
            lambda d=dec: tf.forced_response(PAPER, **FORCED, ground=np.zeros(5), decoupling=d),
        )
        zn = np.zeros(nodes)
        zn[7] = np.inf
        yield (
            f"forced_response(ground inf at node 7, {dec})",
            lambda d=dec, z=zn: tf.forced_response(PAPER, **FORCED, ground=z, decoupling=d),
        )

    class NanVelocity:
        def displacement(self, t):
            return np.zeros_like(t)

        def velocity(self, t):
            out = np.zeros_like(t)
            out[-1] = np.nan if t.size != nodes else 0.0
            return out

    yield (
        "forced_response(GroundInput velocity NaN at the last Gauss point)",
        lambda: tf.forced_response(PAPER, **FORCED, ground=NanVelocity()),
    )
    yield "forced_response(ground 'road')", lambda: tf.forced_response(PAPER, **FORCED, ground="road")
    yield (
        "forced_response(ground=(R (2, 2), one input))",
        lambda: tf.forced_response(PAPER, **FORCED, ground=(np.eye(2), [np.zeros(nodes)])),
    )
    yield (
        "forced_response(ground=(R (3, 1), [z]))",
        lambda: tf.forced_response(PAPER, **FORCED, ground=(np.ones((3, 1)), [np.zeros(nodes)])),
    )
    yield "Road.iso8608('Z')", lambda: tf.Road.iso8608("Z", speed=3.0, length=100.0, seed=1)
    yield "Road.iso8608('D', speed=0)", lambda: tf.Road.iso8608("D", speed=0.0, length=100.0, seed=1)
    yield "Road.iso8608('D', speed=-3)", lambda: tf.Road.iso8608("D", speed=-3.0, length=100.0, seed=1)
    yield "Road.iso8608('D', length=0)", lambda: tf.Road.iso8608("D", speed=3.0, length=0.0, seed=1)
    yield "Road.bump(speed=([0, 1], [2, 2, 2]))", lambda: tf.Road.bump(5.0, 0.5, 0.05, speed=([0.0, 1.0], [2.0, 2.0, 2.0]))
    yield (
        "Road.bump(speed=([0, 1, 1], [2, 2, 2]))",
        lambda: tf.Road.bump(5.0, 0.5, 0.05, speed=([0.0, 1.0, 1.0], [2.0, 2.0, 2.0])),
    )
    empty = tmp / "empty.csv"
    empty.write_text("")
    yield "Road.from_file(empty CSV)", lambda: tf.Road.from_file(empty, speed=3.0)
    backwards = tmp / "backwards.csv"
    backwards.write_text("distance,height\n0,0\n2,0.01\n1,0.02\n")
    yield "Road.from_file(distance 0, 2, 1)", lambda: tf.Road.from_file(backwards, speed=3.0)
    yield "Road.from_file(missing.csv)", lambda: tf.Road.from_file(tmp / "missing.csv", speed=3.0)
    short = tf.Road.from_arrays(np.linspace(0.0, 20.0, 2001), np.zeros(2001), speed=10.0)
    yield (
        "forced_response(20 m profile at 10 m/s for 5 s)",
        lambda: tf.forced_response(PAPER, (0.0, 5.0), 100, initial=FORCED["initial"], ground=short),
    )
    coarse = tf.Road.from_arrays(np.linspace(0.0, 100.0, 11), np.zeros(11), speed=10.0)
    yield (
        "forced_response(profile every 10 m at 10 m/s, 1000 elements over 5 s)",
        lambda: tf.forced_response(PAPER, (0.0, 5.0), 1000, initial=FORCED["initial"], ground=coarse),
    )
    yield "frequency_response(frequencies [1, nan])", lambda: tf.frequency_response(PAPER, [1.0, np.nan])
    yield "frequency_response(frequencies [-1, 2])", lambda: tf.frequency_response(PAPER, [-1.0, 2.0])
    yield "frequency_response(outputs='jerk')", lambda: tf.frequency_response(PAPER, [1.0, 2.0], outputs="jerk")
    yield "frequency_response(inputs=[5])", lambda: tf.frequency_response(PAPER, [1.0, 2.0], inputs=[5])
    for label, extra in (
        ("road = 'Z'", '[excitation]\nroad = "Z"\nspeed = 3.0\n'),
        ("speed = -3", '[excitation]\nroad = "D"\nspeed = -3.0\n'),
        ("road and bump", '[excitation]\nroad = "D"\nbump = { height = 0.05, length = 0.5, at = 1.0 }\nspeed = 3.0\n'),
        ("road without speed", '[excitation]\nroad = "D"\n'),
        ("profile = 'missing.csv'", '[excitation]\nprofile = "missing.csv"\nspeed = 3.0\n'),
        ("load with speed", '[excitation]\nload = "forces.csv"\nspeed = 3.0\n'),
    ):
        p = tmp / "excitation.toml"
        yield (
            f"run [excitation] {label}",
            lambda extra=extra, p=p: (
                p.write_text(EXCITATION_RUN.format(extra=extra)),
                cli("run", str(p), "--out", str(tmp / "ex")),
            )[1],
        )


SECTIONS = [
    ("Models", model_cases),
    ("Sizes and element counts", size_cases),
    ("Memory: counts whose arrays cannot fit", memory_cases),
    ("Arrays, spans and conditions", array_cases),
    ("Scaling near under/overflow", scale_cases),
    ("The Rust bindings called directly with inconsistent arguments (no PanicException)", core_cases),
    ("Resonance, accumulated phase error, stiff stability, whole-domain window (the continuous problem judged)", resonance_cases),
    (
        "Two-point problems over many decay times: float64's range, spread decay rates, far values met by cancellation",
        long_horizon_cases,
    ),
]


HEADER = """# Reliability: what the user sees for each bad input

Written by `python benches/reliability_cases.py --out docs/reliability.md` (run as root in the
development container, so a read-only folder is still writable and that case is not shown);
every row is an actual call of the public API (CLI rows: a subprocess, the exit status and the
last line of stderr). `tests/test_reliability.py` asserts the behaviour; this file records the
messages. `ok:` rows are accepted inputs with a summary of the result; `[warning ...]` lists the
warnings issued on the way.

Property-based examples per `python -m pytest` run (deterministic profiles, counted with
`--hypothesis-show-statistics`): `tests/test_properties.py` 3 x 300 = 900,
`tests/test_reliability.py` 2 x 200 = 400, `tests/test_error_bounds.py` 100 (every answer within
its predicted error bound or warned), so 1400 Hypothesis examples; plus the Rust proptest
`never_panics_and_residual_is_small` (rust/src/modal_solver.rs) with 256 cases per `cargo test`:
1656 in all. What is not fixed is listed at the end.

"""


NOT_FIXED = """### Not fixed (behaviour as documented, or out of scope)

- `modal_analysis` sets an `omega2` below the round-off level of `eigh` to exactly 0: in the
  1e12-ratio model the soft mode (true omega2 about 1e-12, far below `eps ||M^-1 K||` = 1e-4)
  is reported as a rigid mode. The eigen-residual ratio still passes (the value is below the
  accuracy `eigh` can promise).
- The paper's `"rayleigh"` quotient is taken against the identity, so it depends on the unit of
  mass: scaling M, B, K all by 1e-200 changes the modal damping (`"diagonal"` and `"coupled"`
  are invariant; tested).
- The predicted error behind `CoarseMeshWarning` (`tractor_fem.diagnostics.predicted_error`)
  does not look at the boundary or initial data: it is the worst case over them, so a mode
  that the data hardly excite can warn while its actual error is far smaller.
- `stability` on models with stiffness ratios of 1e12: eigenvalues closer to the imaginary axis
  (or to each other) than rounding on `||A||` can resolve are judged conservatively (on the
  axis; a near pair at 0 as a Jordan block), and the Lyapunov step may warn.
- Partial pivoting on rows graded over 40 orders of magnitude is only as accurate as LAPACK's
  `dgtsv` (the normwise bound does not apply); Thomas, chosen by `method="auto"` for those
  row-dominant matrices, meets the equilibrated bound.
"""


MODAL = dict(omega2=4.0, t_span=(0.0, 1.0), n_elements=10)
BATCH = dict(omega2=[4.0, 9.0], t_span=(0.0, 1.0), n_elements=10)


def typed_boundary_cases():
    """Wrong types and shapes stopped by ``problem.build_problem`` (one line, naming the argument)."""
    yield "solve_modal(boundary=1.0)", lambda: tf.solve_modal(**MODAL, boundary=1.0)
    yield "solve_modal(boundary=(1, 0), initial=(0, 0))", lambda: tf.solve_modal(**MODAL, boundary=(1, 0), initial=(0, 0))
    yield "solve_modal(boundary=('a', 0))", lambda: tf.solve_modal(**MODAL, boundary=("a", 0))
    yield "solve_modal(method='fast')", lambda: tf.solve_modal(**MODAL, boundary=(1, 0), method="fast")
    yield "solve_modal(derivatives=3)", lambda: tf.solve_modal(**MODAL, boundary=(1, 0), derivatives=3)
    yield "solve_modal(check_residual='yes')", lambda: tf.solve_modal(**MODAL, boundary=(1, 0), check_residual="yes")
    yield "solve_modal(threads=2.5)", lambda: tf.solve_modal(**MODAL, boundary=(1, 0), threads=2.5)
    yield "solve_modal(threads=10**6)", lambda: tf.solve_modal(**MODAL, boundary=(1, 0), threads=10**6)
    yield "solve_modal(order=4)", lambda: tf.solve_modal(**MODAL, boundary=(1, 0), order=4)
    yield "solve_modal(options='fast')", lambda: tf.solve_modal(**MODAL, boundary=(1, 0), options="fast")
    yield "solve_modal(bogus=1)", lambda: tf.solve_modal(**MODAL, boundary=(1, 0), bogus=1)
    yield (
        "solve_modal(nodes=[0, 1, 0.5])",
        lambda: tf.solve_modal(omega2=4.0, nodes=[0.0, 1.0, 0.5], boundary=(1, 0)),
    )
    yield (
        "solve_modal_batch(boundary=np.array([[1, 0], [2, 0]]))",
        lambda: tf.solve_modal_batch(**BATCH, boundary=np.array([[1.0, 0.0], [2.0, 0.0]])),
    )
    yield "solve_modal_batch(boundary=[[1, 2], [0, 0]])", lambda: tf.solve_modal_batch(**BATCH, boundary=[[1.0, 2.0], [0.0, 0.0]])
    yield "solve_modal_batch(boundary=([1, 2, 3], 0))", lambda: tf.solve_modal_batch(**BATCH, boundary=([1.0, 2.0, 3.0], 0.0))
    yield (
        "solve_modal_batch(boundary_rows=np.zeros((3, 2)))",
        lambda: tf.solve_modal_batch(**BATCH, boundary_rows=np.zeros((3, 2))),
    )
    yield "solve_modal_batch(backend='numpy')", lambda: tf.solve_modal_batch(**BATCH, boundary=(1.0, 0.0), backend="numpy")
    yield (
        "solve_modal_batch(options=SolverOptions(pivoting='always'))",
        lambda: tf.solve_modal_batch(**BATCH, boundary=(1.0, 0.0), options=tf.SolverOptions(pivoting="always")),
    )
    yield (
        "solve_modal_batch(options=SolverOptions(threads=0))",
        lambda: tf.solve_modal_batch(**BATCH, boundary=(1.0, 0.0), options=tf.SolverOptions(threads=0)),
    )
    yield (
        "SweepOptions(solver=SolverOptions(derivatives='none'))",
        lambda: tf.SweepOptions(solver=tf.SolverOptions(derivatives="none")),
    )
    yield "SweepOptions(solver=SolverOptions(method='fast'))", lambda: tf.SweepOptions(solver=tf.SolverOptions(method="fast"))
    yield "SweepOptions(solver={'threads': 1})", lambda: tf.SweepOptions(solver={"threads": 1})


def stream_cases(tmp: Path):
    """Sweeps too large for memory: the estimate, the in-memory refusal, streaming and its refusals."""
    quiet = tf.SweepExecution(progress=False)
    big = {"k1": list(np.linspace(5000.0, 9000.0, 10_000)), "b1": list(np.linspace(1.0, 50.0, 10_000))}
    grid7 = {"k1": list(np.linspace(5000.0, 9000.0, 10_000)), "b1": list(np.linspace(1.0, 50.0, 1_000))}
    small = {"k1": [5000.0, 7500.0, 10000.0], "b1": [10.0, 40.0]}
    base = dict(t_span=(0.0, 2.0), n_elements=400, initial=B0)
    yield "sweep(10^8 cases)", lambda: tf.sweep(big, **base, execution=quiet)
    yield "estimate_sweep(10^7 cases, 400 elements)", lambda: tf.estimate_sweep(grid7, **base, execution=quiet)
    yield (
        "stream_sweep(6 cases, to=[.parquet, .csv])",
        lambda: tf.stream_sweep(
            small, [tmp / "s.parquet", tmp / "s.csv"], **base, execution=tf.SweepExecution(progress=False, rows_per_group=4)
        ),
    )
    yield "stream_sweep(to='t.txt')", lambda: tf.stream_sweep(small, "t.txt", **base, execution=quiet)
    yield (
        "stream_sweep(to=[t.csv, t.csv])",
        lambda: tf.stream_sweep(small, [tmp / "t.csv", tmp / "t.csv"], **base, execution=quiet),
    )
    yield "stream_sweep(to=42)", lambda: tf.stream_sweep(small, 42, **base, execution=quiet)
    yield (
        "stream_sweep(keep_histories=True)",
        lambda: tf.stream_sweep(small, tmp / "t.csv", **base, execution=tf.SweepExecution(progress=False, keep_histories=True)),
    )
    yield (
        "stream_sweep(10^8 cases, chunk_size=10^7)",
        lambda: tf.stream_sweep(big, tmp / "t.csv", **base, execution=tf.SweepExecution(progress=False, chunk_size=10**7)),
    )
    yield "SweepExecution(rows_per_group=0)", lambda: tf.SweepExecution(rows_per_group=0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=None)
    ap.add_argument("--no-cli", action="store_true")
    args = ap.parse_args(argv)
    lines = []
    with tempfile.TemporaryDirectory() as tmpd:
        sections = list(SECTIONS)
        sections.append(("The typed boundary: wrong types and shapes refused by `problem.build_problem`", typed_boundary_cases))
        sections.append(("Sweeps that cannot fit: estimate, refusal, streaming", lambda: stream_cases(Path(tmpd))))
        sections.append(
            ("Forced vibration: loads, ground inputs, roads, profiles and `[excitation]`", lambda: forcing_cases(Path(tmpd)))
        )
        if not args.no_cli:
            sections.append(("Command line (exit status and the last stderr line)", lambda: cli_cases(Path(tmpd))))
        for title, gen in sections:
            lines += [f"### {title}", "", "| case | what the user sees |", "|---|---|"]
            for label, fn in gen():
                out = run_case(fn).replace("|", "\\|").replace("\n", " ")
                lines.append(f"| `{label}` | {out} |")
                print(f"{label}: {out}", flush=True)
            lines.append("")
        Path(tmpd, "readonly").chmod(0o755) if Path(tmpd, "readonly").exists() else None
    if args.out:
        Path(args.out).write_text(HEADER + "\n".join(lines) + "\n" + NOT_FIXED)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
