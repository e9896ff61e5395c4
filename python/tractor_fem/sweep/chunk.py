"""One chunk of a sweep: build its cases, solve them with one batch call per mesh and problem
kind, superpose and reduce each case to its row. This is the task an executor runs."""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from ..errors import DecouplingWarning
from ..galerkin import BatchWarning, solve_modal_batch
from ..response import DECOUPLING_WARNING_LEVEL, FreeResponse, decoupling_warning_head, response_from_batch
from .capture import capture_warnings
from .cases import Base, Case, build_case, case_decoupling_error
from .metrics import MetricError, evaluate

__all__ = ["ChunkResult", "describe", "run_chunk", "warnings_by_case"]

#: ``(case index, row, history or None)`` per case of a chunk.
ChunkResult = list[tuple[int, dict[str, Any], FreeResponse | None]]


def describe(exc: BaseException) -> str:
    """The ``error`` column of a failed case: ``"TypeName: message"`` of the original exception
    (for a failed metric, the metric's own exception, its message prefixed by ``metric NAME:``)."""
    if isinstance(exc, MetricError):
        return exc.describe()
    return f"{type(exc).__name__}: {exc}"


def warnings_by_case(
    records: Sequence[BatchWarning], offsets: npt.NDArray[np.int64], cases: Sequence[int]
) -> dict[int, list[str]]:
    """Route the warnings of one batch call to the cases that own the systems.

    The batch solves the modes of ``cases[p]`` as systems ``offsets[p] .. offsets[p+1]-1``; a
    warning about system ``i`` goes to its case as ``"mode k: ..."`` (k counted from 1 within the
    case); a warning about no particular system goes to every case. Read from the typed
    ``BatchSolution.records``, in the order the batch issued them.
    """
    out: dict[int, list[str]] = {c: [] for c in cases}
    for rec in records:
        if rec.system is None:
            for c in cases:
                out[c].append(rec.message)
        else:
            pos = int(np.searchsorted(offsets, rec.system, side="right")) - 1
            out[cases[pos]].append(f"mode {rec.system - int(offsets[pos]) + 1}: {rec.message}")
    return out


def run_chunk(base: Base, chunk: Sequence[tuple[int, dict[str, Any]]]) -> ChunkResult:
    """Solve and reduce the cases ``chunk`` (pairs ``(index, params)``): one batch call per mesh
    and problem kind. Returns ``(index, row, history)`` per case; never raises for a bad case."""
    results: dict[int, tuple[dict[str, Any], FreeResponse | None]] = {}
    notes: dict[int, list[str]] = {}
    groups: dict[tuple[tuple[float, float], int, str], list[tuple[int, Case]]] = {}
    for index, params in chunk:
        with capture_warnings() as caught:
            try:
                case = build_case(base, params)
                gap = case_decoupling_error(case, DECOUPLING_WARNING_LEVEL) if base.check_decoupling and case.damped else None
            except Exception as exc:
                results[index] = ({"error": describe(exc)}, None)
                continue
            if gap is not None:
                warnings.warn(
                    f"{decoupling_warning_head(case.decoupling, 'this case')}: over its {case.t_span[1] - case.t_span[0]:.6g} s "
                    f"horizon the decoupled equations can move its motion by {100.0 * gap:.3g} % of its size "
                    "(ModalAnalysis.decoupling_error)",
                    DecouplingWarning,
                    stacklevel=1,
                )
        notes[index] = caught
        groups.setdefault((case.t_span, case.n_elements, case.problem), []).append((index, case))

    for (t_span, n, problem), members in groups.items():
        offsets = np.cumsum([0] + [c.modal.n_modes for _, c in members])
        cond = (np.concatenate([c.eta_a for _, c in members]), np.concatenate([c.eta_b for _, c in members]))
        # warn=False: the batch's warnings come back typed (``records``); anything else raised
        # while it runs (nothing the solver itself issues) still reaches every case of the group.
        with capture_warnings() as caught:
            try:
                batch = solve_modal_batch(
                    omega2=np.concatenate([c.modal.omega2 for _, c in members]),
                    damping=np.concatenate([c.modal_damping for _, c in members]),
                    t_span=t_span,
                    n_elements=n,
                    boundary=cond if problem == "boundary" else None,
                    initial=cond if problem == "initial" else None,
                    options=base.solver,
                )
            except Exception as exc:  # the whole call failed (e.g. MemoryError): every case of the group
                for index, _ in members:
                    results[index] = ({"error": describe(exc)}, None)
                continue
        routed = warnings_by_case(batch.records, offsets, [i for i, _ in members])
        for index, texts in routed.items():
            notes[index].extend([*caught, *texts])
        for pos, (index, case) in enumerate(members):
            rows = slice(int(offsets[pos]), int(offsets[pos + 1]))
            errs = [(i, e) for i, e in enumerate(batch.errors[rows]) if e is not None]
            if errs:
                i, e = errs[0]
                results[index] = ({"error": f"mode {i + 1}: {describe(e)}"}, None)
                continue
            resp = response_from_batch(
                case.modal, batch, rows, modal_damping=case.modal_damping, decoupling=case.decoupling, damped=case.damped
            )
            try:
                row = evaluate(base.metrics, base.settling_band, resp, base.parameters)
            except Exception as exc:
                results[index] = ({"error": describe(exc)}, None)
                continue
            row["error"] = ""
            results[index] = (row, resp if base.keep_histories else None)
        del batch
    out: ChunkResult = []
    for index, _ in chunk:
        row, hist = results[index]
        row["warning"] = "; ".join(notes.get(index, []))
        out.append((index, row, hist))
    return out
