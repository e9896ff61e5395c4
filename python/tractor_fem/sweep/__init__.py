"""Parameter sweeps: many variants of a model, solved in batches, reduced to a table of metrics.

:func:`sweep` expands a grid of parameter values into cases, solves the modal equations of a
chunk of cases with *one* :func:`~tractor_fem.solve_modal_batch` call (one call per mesh and
problem kind within the chunk), superposes each case with
:func:`~tractor_fem.response.response_from_batch`, computes the metrics and drops the arrays, so
memory is bounded by the chunk, not by the sweep (unless ``keep_histories=True``).

The package, one concern a module: ``core`` (:func:`sweep`, :func:`stream_sweep`,
:func:`estimate_sweep`), ``options`` (:class:`SweepOptions`, :class:`SweepExecution`; the
solver knobs are the package's :class:`~tractor_fem.SolverOptions`), ``cases`` (the grid and
each case's problem), ``metrics``, ``chunk`` (the task an executor runs), ``runners`` (local
pool, executor, Dask), ``capture`` (per-thread capture of the warnings that build_case and user
metrics raise), ``results`` (:class:`SweepResult`, :class:`StreamedSweep`, files and plots),
``stream`` (rows to Parquet row groups / CSV as they finish), ``estimate``
(:class:`SweepEstimate`). The parameter names and built-in metric names are in
``tractor_fem._sweep_names``.

Parameters a case may vary
--------------------------
============================  ===============================================================
``m1 m2 k1 k2 b1 b2``         the two-degree-of-freedom model is rebuilt with
                              :meth:`SuspensionModel.two_dof` from the base model's parameters
                              (the base must have that layout)
``mass[i,j]`` ...             an entry of ``mass``, ``damping`` or ``stiffness``, set at (i, j)
                              and (j, i): any base model
``t_end`` / ``t_span``        the horizon ``(t1, t_end)`` or the whole pair (s)
``n_elements``                the number of time elements
``x0[i]`` ``v0[i]``           initial displacement (m) / velocity (m/s) of coordinate i
                              (``x0``, ``v0``: the whole vector); initial value problems
``xa[i]`` ``xb[i]``           displacement at t1 / t2 (m); two-point problems
``decoupling``, ``damped``    as in :func:`~tractor_fem.free_response`
============================  ===============================================================

Two keys that set the same quantity are refused (naming both): ``stiffness[0,1]`` and
``stiffness[1,0]``, ``mass[0,0]`` and ``mass[ 0 , 0 ]``, ``x0`` and ``x0[0]``, ``t_span`` and
``t_end``, a two-DOF name and an entry of the matrix it builds (``k1`` and ``stiffness[0,1]``).

Built-in metrics (``metrics=`` names; columns are numbered from 1, modes ascending)
-----------------------------------------------------------------------------------
``frequency_hz``    ``frequency_hz_i``: undamped natural frequency of mode i (Hz)
``damping_ratio``   ``damping_ratio_i``: ``B_i / (2 w_i)`` with the modal damping actually used
                    (0 when ``damped=False``)
``decay_rate``      ``decay_rate``: the slowest decay rate of the decoupled modal equations,
                    ``min_i -Re(lambda_i)`` with ``lambda^2 + B_i lambda + w_i^2 = 0`` (1/s).
                    Taken from the modal damping, not fitted to the response: it is exact for the
                    equations that are solved, and does not depend on the horizon or the mesh.
``peak_x``          ``peak_x_j``: ``max_t |x_j(t)|`` (m)
``peak_a``          ``peak_a_j``: ``max_t |a_j(t)|`` (m/s^2)
``rms_a``           ``rms_a_j``: ``sqrt(1/(t2-t1) int a_j^2 dt)`` by the trapezoidal rule (m/s^2)
``settling_time``   ``settling_time_j``: time from t1 after which ``|x_j|`` stays inside the band
                    ``settling_band * max_t |x_j|`` (default 2 % of the peak, which for a free
                    decay is the initial peak) (s): the node after the last one outside the band,
                    reported only where the motion is shown to stay inside it past t2 too. The
                    nodes alone cannot tell settled motion from motion crossing zero at the end
                    of the horizon (or pinned to ``x(t2)`` by a two-point problem), so the modes'
                    energy at t2 is the evidence: with ``B_i >= 0`` it cannot grow, so
                    ``|x_j(t)| <= sum_i |phi_hat[j, i]| sqrt(eta_i^2 + (eta_i' / w_i)^2)`` at
                    every later t, and this must be inside the band. NaN where it is not (not
                    shown to settle within the horizon; conservative: a few cases that settle just
                    before t2 get NaN), 0 when ``x_j`` is 0 throughout.
==================  ==========================================================================

A user metric is a callable ``f(response) -> float | dict`` (``response`` a
:class:`~tractor_fem.FreeResponse`): a float becomes the column ``f.__name__`` (or the key, when
metrics are given as a dict ``{name: f}``), a dict one column per key. A metric named like a grid
key or ``case``/``error``/``warning`` is refused up front; a dict key that takes such a column
(or another metric's) fails that case.

Failures and interruptions
--------------------------
A case that fails (a bad value such as a negative mass, a singular two-point problem, a metric
that raises) gets its message in the ``error`` column (``"ExceptionType: message"``, the type of
the original exception); the others finish. A chunk whose task fails on an executor (a lost
worker, a crash) is retried once, case by case; a case that fails again gets the task's error.
Warnings of a case (a coarse mesh, a nearly singular problem) go in its ``warning`` column, and
one summary warning is issued at the end; two sweeps in two threads keep their own warnings.
The solver's warnings come from the batch result's typed records (each names its system, so it
goes to the case owning that mode as ``"mode k: ..."``); the solves run with ``warn=False``.
Ctrl-C raises :class:`SweepInterrupted`, a ``KeyboardInterrupt`` whose ``result`` holds the
finished rows (``status="interrupted"``).

Grids too large for memory
--------------------------
:func:`sweep` holds every row; a grid whose rows cannot fit in memory is refused before the
first case (``MemoryError`` with the figures), and so is an ``execution.chunk_size`` whose
chunks, one per local thread, cannot fit while they are solved. :func:`stream_sweep` writes the
rows to Parquet (row groups) and/or CSV as they finish, in grid order, and returns a
:class:`StreamedSweep` (paths and counts, no rows): its memory is the chunks in flight and one
block of rows, not the grid. :func:`estimate_sweep` gives both memory figures and a time extrapolated from a timed
first chunk, before anything runs (``tractor-fem sweep`` prints it, and streams by itself when
the table would take more than its memory budget).
"""

from __future__ import annotations

from .._sweep_names import BUILTIN_METRICS
from .cases import check_parameter, expand_grid
from .core import CHUNK_BYTES, MAX_CHUNK, estimate_sweep, stream_sweep, sweep
from .estimate import SweepEstimate
from .options import SweepExecution, SweepOptions
from .results import StreamedSweep, SweepInterrupted, SweepResult, SweepWarning

__all__ = [
    "BUILTIN_METRICS",
    "CHUNK_BYTES",
    "MAX_CHUNK",
    "StreamedSweep",
    "SweepEstimate",
    "SweepExecution",
    "SweepInterrupted",
    "SweepOptions",
    "SweepResult",
    "SweepWarning",
    "check_parameter",
    "estimate_sweep",
    "expand_grid",
    "stream_sweep",
    "sweep",
]
