"""The ``tractor-fem`` command line.

``tractor-fem paper [--out DIR] [--force]``
    Table 3 of the paper recomputed (ours, paper, relative deviation), the Lyapunov stability
    verdict, and Figures 2-5 as PNG files in DIR (default ``tractor_fem_paper``).
``tractor-fem run CONFIG.toml [--out DIR] [--force]``
    A model and scenario from a TOML file; writes the response (CSV or NPZ) and plots. With
    an ``[excitation]`` table (``examples/field_run.toml``) the run is a forced response: the
    input (``z1`` or ``f1..``) and the deflections (``suspension1..``, ``tyre1..``) are further
    columns, and ``STEM_forced.png`` shows the input above the response. With two contacts
    (``wheelbase``, ``contacts``) the inputs are ``z1`` (front) and ``z2`` (rear), and ``tyre1``,
    ``tyre2`` the tyre deflections of the front and the rear contact (``x_c - z_k``).
``tractor-fem ride CONFIG.toml [--out DIR] [--force]``
    A ride-comfort report of a working day (:mod:`tractor_fem.ride_report`): the files of
    ``REPORT_FILES`` in DIR (default the config's stem + ``_ride``).
``tractor-fem sweep CONFIG.toml [--out DIR] [--force] [--scheduler ADDRESS] [--no-progress] [--stream] [--memory-budget MB]``
    A parameter sweep from a TOML file (:func:`tractor_fem.config.load_sweep`); writes the
    table as ``STEM.csv`` and ``STEM.parquet`` in DIR, locally or on the Dask scheduler at
    ADDRESS. It first prints an estimate (:func:`tractor_fem.estimate_sweep`: the table's
    memory, the streamed run's memory, and the time extrapolated from a timed first chunk).
    When the table would take more than the memory budget (``--memory-budget`` MB; default half
    the memory available), or with ``--stream``, the rows are streamed to the two files as they
    finish (:func:`tractor_fem.stream_sweep`: Parquet row groups, CSV appends) instead of held.
    Ctrl-C writes the finished rows as ``STEM.partial.csv`` and ``STEM.partial.parquet``
    (replacing an older partial table, never the complete one) and exits with status 130.

Outputs, the same for every command: nothing is computed when an output file already exists,
unless ``--force`` is given (then the old files are replaced). The outputs of one run are
written into a hidden folder in DIR and renamed into place together once all of them are
written, so a failure leaves the previous outputs as they were; files get the umask's mode.
SIGTERM stops the run like Ctrl-C and removes the temporary files (exit status 143).

Before anything is computed, DIR is checked to be a folder that can be made and written (the
check leaves nothing behind). Only the files a command writes are replaced; other files in DIR
are left alone. A folder made for the outputs is removed again if the command leaves it empty
(a failure, Ctrl-C, SIGTERM).

Exit status 0 on success, 2 for bad arguments or configuration (one line on stderr:
``error: FILE: key: what is wrong``), 1 for a numerical failure, and for a sweep in which some
cases failed (the table is written, each failure in its ``error`` column; stderr says how many
failed and gives the first), 130 on Ctrl-C (one line, ``error: interrupted``; a sweep writes
its partial table), 143 on SIGTERM.
"""

from __future__ import annotations

import argparse
import signal
import sys
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING, Any, TextIO

import numpy as np
import numpy.typing as npt

from ._atomic import StagedOutputs, probe_folder
from ._version import __version__
from .errors import (
    ConfigError,
    DecouplingWarning,
    ExcitationWarning,
    SingularSystemError,
    SolutionOverflowError,
    TractorFemError,
    UnstableMeshError,
)

if TYPE_CHECKING:  # pragma: no cover
    from .sweep import StreamedSweep, SweepResult

#: Boundary values of the paper figures: body 5 cm and axle 2 cm above rest at t1, at rest at t2.
PAPER_BOUNDARY = (np.array([0.05, 0.02]), np.array([0.0, 0.0]))
PAPER_T_SPAN = (0.0, 5.0)
PAPER_ELEMENTS = 20_000

FORCE_HELP = "replace outputs that exist (without it nothing is computed when one does)"


def _table3_text(analysis: Any) -> str:
    rows = analysis.table3()
    width = max(len(r[0]) for r in rows)
    lines = [f"{'quantity':<{width}}  {'ours':>12}  {'paper':>12}  {'deviation':>9}  unit", "-" * (width + 48)]
    for name, ours, paper, unit in rows:
        dev = abs(ours - paper) / abs(paper) if paper != 0 else float("nan")
        lines.append(f"{name:<{width}}  {ours:12.5g}  {paper:12.5g}  {100 * dev:8.2f}%  {unit}")
    return "\n".join(lines)


def _listed(values: npt.NDArray[np.float64] | None) -> list[float]:
    return [] if values is None else [float(v) for v in values]


def _check_outputs(folder: Path, names: Sequence[str], force: bool) -> None:
    """Before anything is computed: ValueError naming the first output that exists, unless
    ``force``; the OSError of :func:`~tractor_fem._atomic.probe_folder` when ``folder`` cannot
    be made or written (nothing is left behind by the check)."""
    if not force:
        for name in names:
            path = folder / name
            if path.exists():
                raise ValueError(f"{path}: exists; pass --force to replace it")
    probe_folder(folder)


def _paper(args: argparse.Namespace) -> int:
    from .lyapunov import stability
    from .modal import modal_analysis
    from .model import SuspensionModel
    from .plots import plot_modal, plot_physical
    from .response import free_response

    out = Path(args.out)
    figures = [
        (damped, fig, f"fig{fig}_{part}_{'damped' if damped else 'undamped'}.png")
        for damped, figs in ((False, (2, 3)), (True, (4, 5)))
        for fig, part in zip(figs, ("modal", "physical"), strict=True)
    ]
    _check_outputs(out, [name for _, _, name in figures], args.force)
    model = SuspensionModel.paper()
    analysis = modal_analysis(model, decoupling="rayleigh")
    print("Table 3 (Shamshiri & Wan Ismail 2014), recomputed; m1=425 kg, m2=225 kg, k1=7500 N/m,")
    print("k2=5350 N/m, b1=20 N s/m, b2=1 N s/m. The paper's 'Hz' column is rad/s.")
    print(_table3_text(analysis))
    print(f"natural frequencies: {', '.join(f'{f:.4f} Hz' for f in analysis.frequency_hz)}")
    print(
        f"damping coupling dropped by the decoupling: max|offdiag B_n| / max|diag B_n| = {analysis.coupling_ratio:.3g}; "
        f"commutation residual {analysis.commutation_residual:.3g}"
    )
    st = stability(model)
    print(f"Lyapunov stability: {st.verdict} (max Re(lambda) = {np.max(st.eigenvalues.real):.4g} 1/s)")
    eps_range = getattr(st, "eps_range", None)
    if eps_range is not None:
        print(f"energy function V + eps x^T M x': V' negative definite for eps in ({eps_range[0]:.3g}, {eps_range[1]:.3g})")
    from .decoupling import compare_decoupling

    print(
        "exact (state-space) modes: damped frequency "
        + ", ".join(f"{w:.4f}" for w in _listed(analysis.damped_frequency))
        + " rad/s; exact zeta "
        + ", ".join(f"{z:.4g}" for z in _listed(analysis.exact_zeta))
        + " (paper's Rayleigh zeta "
        + ", ".join(f"{z:.4g}" for z in analysis.zeta)
        + ")"
    )
    cmp = compare_decoupling(model, PAPER_T_SPAN, PAPER_ELEMENTS, boundary=PAPER_BOUNDARY)
    print(
        f"decoupling error on the figures' scenario, max over t and coordinates (relative to max|x_coupled| = {cmp.scale:.4g} m):"
    )
    print(cmp.text())
    horizon = PAPER_T_SPAN[1] - PAPER_T_SPAN[0]
    bounds = {name: modal_analysis(model, decoupling=name).decoupling_error(horizon) for name in ("rayleigh", "diagonal")}
    print(
        f"decoupling error over {horizon:g} s from any start (energy norm, ModalAnalysis.decoupling_error): "
        + ", ".join(f"{name} {value:.3g}" for name, value in bounds.items())
    )
    with StagedOutputs(out, "paper") as staged, warnings.catch_warnings():
        # the figures are the paper's (its Rayleigh decoupling); the lines above say how far off
        warnings.filterwarnings("ignore", category=DecouplingWarning)
        for damped in (False, True):
            resp = free_response(model, PAPER_T_SPAN, PAPER_ELEMENTS, boundary=PAPER_BOUNDARY, damped=damped)
            kind = "damped" if damped else "undamped"
            for d, fig, name in figures:
                if d == damped:
                    plot = plot_modal if "modal" in name else plot_physical
                    part = "modal" if "modal" in name else "physical"
                    plot(resp, staged.path(name), f"Fig. {fig}: {part} responses, {kind}")
        written = staged.commit()
    print(
        f"figures ({PAPER_ELEMENTS} elements on {PAPER_T_SPAN} s; x(t1) = {PAPER_BOUNDARY[0].tolist()} m, "
        f"x(t2) = {PAPER_BOUNDARY[1].tolist()} m):"
    )
    for p in written:
        print(f"  {p}")
    return 0


def _run(args: argparse.Namespace) -> int:
    from .config import load_scenario, solve_error_key
    from .plots import plot_forced, plot_modal, plot_physical
    from .response import forced_response

    sc = load_scenario(args.config)
    out = Path(args.out)
    ex = sc.excitation
    names = [f"{sc.stem}.{sc.output_format}"] + ([f"{sc.stem}_modal.png", f"{sc.stem}_physical.png"] if sc.plots else [])
    if ex is not None and sc.plots:
        names.append(f"{sc.stem}_forced.png")
    _check_outputs(out, names, args.force)
    try:
        load, ground = None, None
        if ex is not None:
            from .galerkin import node_times

            load = ex.load_input(node_times(sc.t_span[0], sc.t_span[1], sc.n_elements))
            ground = ex.ground_input
        # without load or ground input this is free_response, bit for bit
        with warnings.catch_warnings():
            # which contacts meet the config's bump was judged when it was read, naming
            # the file and key (config._check_bump_met): not again per input here
            warnings.filterwarnings("ignore", category=ExcitationWarning)
            resp = forced_response(
                sc.model,
                sc.t_span,
                sc.n_elements,
                boundary=sc.boundary,
                initial=sc.initial,
                load=load,
                ground=ground,
                decoupling=sc.decoupling,
                damped=sc.damped,
                derivatives=sc.derivatives,
                order=sc.order,
                output_every=sc.output_every,
            )
    except MemoryError as exc:
        # The response's arrays are sized by the scenario's element count.
        raise ConfigError(f"{args.config}: scenario.n_elements: {exc}") from None
    except UnstableMeshError as exc:
        # too few elements for a mode to march stably: the scenario's element count sets them
        raise ConfigError(f"{args.config}: scenario.n_elements: {exc}") from None
    except ValueError as exc:
        # an argument the scenario gives as it is (its horizon, its element count) named by its key
        name = str(exc).split(":", 1)[0]
        if name in ("t_span", "n_elements"):
            raise ConfigError(f"{args.config}: scenario.{exc}") from None
        # the model's matrices or the excitation's input, refused by the solve: named by their part
        key = solve_error_key(exc, None if ex is None else f"excitation.{ex.kind}")
        if key is not None:
            raise ConfigError(f"{args.config}: {key}: {exc}") from None
        raise
    columns: dict[str, npt.NDArray[np.float64]] = {"t": resp.t}
    for name, arr in (
        ("x", resp.x),
        ("v", resp.v),
        ("a", resp.a),
        ("eta", resp.eta),
        ("f", resp.load),
        ("z", resp.ground),
        ("suspension", resp.suspension_deflection),
        ("tyre", resp.tyre_deflection),
    ):
        if arr is not None:
            for j in range(arr.shape[1]):
                columns[f"{name}{j + 1}"] = arr[:, j]
    with StagedOutputs(out, sc.stem) as staged:
        tmp = staged.path(names[0])
        if sc.output_format == "npz":
            with open(tmp, "wb") as fh:
                np.savez(fh, **columns)  # type: ignore[arg-type]
        else:
            data = np.column_stack(list(columns.values()))
            np.savetxt(tmp, data, delimiter=",", header=",".join(columns), comments="", fmt="%.17g")
        if sc.plots:
            plot_modal(resp, staged.path(names[1]))
            plot_physical(resp, staged.path(names[2]))
            if ex is not None:
                plot_forced(resp, staged.path(names[3]), f"Forced response: {ex.source}")
        written = staged.commit()
    print(f"wrote {written[0]} ({resp.t.size} rows; solvers: {', '.join(resp.solvers)})")
    for p in written[1:]:
        print(f"wrote {p}")
    return 0


def _streams(args: argparse.Namespace, table_bytes: int) -> bool:
    """Whether ``tractor-fem sweep`` streams: ``--stream``, or a table larger than the budget
    (``--memory-budget`` MB, default half the memory available)."""
    from ._validation import check_memory

    if args.stream:
        return True
    if args.memory_budget is not None:
        return bool(table_bytes > args.memory_budget * 2**20)
    try:
        check_memory("the sweep's table, twice", 2 * table_bytes // 8)
    except MemoryError:
        return True
    return False


def _memory_budget(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of MB, got {text!r}") from None
    if not (value > 0 and np.isfinite(value)):
        raise argparse.ArgumentTypeError(f"must be a positive number of MB, got {text!r}")
    return value


def _sweep(args: argparse.Namespace) -> int:
    from .config import load_sweep
    from .problem import SolverOptions
    from .sweep import (
        StreamedSweep,
        SweepExecution,
        SweepInterrupted,
        SweepOptions,
        SweepResult,
        estimate_sweep,
        stream_sweep,
        sweep,
    )

    cfg = load_sweep(args.config)
    sc = cfg.scenario
    out = Path(args.out)
    names = [f"{cfg.stem}.csv", f"{cfg.stem}.parquet"] + [f"{cfg.stem}_{metric}.png" for metric in cfg.plots]
    _check_outputs(out, names, args.force)
    options = SweepOptions(
        decoupling=sc.decoupling,
        damped=sc.damped,
        settling_band=cfg.settling_band,
        solver=SolverOptions(derivatives="forward" if sc.derivatives == "forward" else "central"),
    )
    client: Any = None
    if args.scheduler:
        try:
            from distributed import Client
        except ImportError:  # pragma: no cover (dask is in the sweep extra)
            raise ValueError("--scheduler: needs dask.distributed (pip install 'tractor_fem[sweep]')") from None
        try:
            connect: Callable[..., Any] = Client
            client = connect(args.scheduler, timeout="20s")
        except Exception as exc:  # refused, timed out, or not an address at all
            raise ValueError(f"--scheduler: cannot connect to {args.scheduler} ({type(exc).__name__}: {exc})") from None
    status = 0
    result: SweepResult | StreamedSweep
    try:
        kwargs: dict[str, Any] = dict(
            model=sc.model,
            t_span=sc.t_span,
            n_elements=sc.n_elements,
            boundary=sc.boundary,
            initial=sc.initial,
            metrics=cfg.metrics,
            options=options,
            execution=SweepExecution(executor=client, progress=not args.no_progress, chunk_size=cfg.chunk_size),
        )
        with warnings.catch_warnings():  # the sweep below gives the base model's warning itself: once
            warnings.filterwarnings("ignore", category=DecouplingWarning)
            estimate = estimate_sweep(cfg.grid, **kwargs)
        streaming = _streams(args, estimate.table_bytes)
        print(f"estimate: {estimate.text()}; {'streaming the rows to the files' if streaming else 'table held in memory'}")
        with StagedOutputs(out, cfg.stem) as staged:
            targets = [staged.path(f"{cfg.stem}.csv"), staged.path(f"{cfg.stem}.parquet")]
            try:
                result = stream_sweep(cfg.grid, targets, **kwargs) if streaming else sweep(cfg.grid, **kwargs)
            except SweepInterrupted as exc:
                result, status = exc.result, 130
            except MemoryError as exc:  # the file's chunk size, refused before any case
                if not str(exc).startswith("execution.chunk_size: "):
                    raise
                raise ConfigError(f"{args.config}: sweep.{str(exc).removeprefix('execution.')}") from None
            if isinstance(result, SweepResult):
                stem = cfg.stem if status == 0 else f"{cfg.stem}.partial"
                result.to_csv(staged.path(f"{stem}.csv") if status else targets[0])
                result.to_parquet(staged.path(f"{stem}.parquet") if status else targets[1])
                table: SweepResult | None = result
            else:
                for p in result.paths if status else ():
                    staged.path(p.name)  # the partial files the stream left in the staging folder
                table = None
            params = result.parameters
            # a sweep whose every case failed has no metric columns to plot: its table is still
            # written (the error column says why), and the exit status below is 1
            plotted = cfg.plots if status == 0 and result.n_failed < result.n_rows else ()
            if cfg.plots and status == 0 and not plotted:
                print("note: no plots: every case failed", file=sys.stderr)
            for metric in plotted:
                shown = table or _streamed_columns(targets[1], params, metric, result.n_cases)
                target = staged.path(f"{cfg.stem}_{metric}.png")
                if len(params) == 1:
                    shown.plot_line(metric, params[0], target)
                else:
                    shown.plot_heatmap(metric, params[0], params[1], target)
            written = staged.commit()
    finally:
        if client is not None:
            client.close()
    state = "interrupted: " if status else ""
    streamed = f"; streamed in {result.row_groups} row groups" if isinstance(result, StreamedSweep) else ""
    print(
        f"{state}{result.n_rows} of {result.n_cases} cases in {result.wall_time:.1f} s "
        f"({result.n_failed} failed; {result.runner}, chunks of {result.chunk_size}{streamed})"
    )
    for p in written:
        print(f"wrote {p}")
    failed = ""
    if result.n_failed:
        # The table holds them (docs/sweeps.md); the exit status says that not every case ran.
        table_path = next((p for p in written if p.suffix == ".csv"), None)
        where = f"; see the 'error' column of {table_path}" if table_path is not None else ""
        failed = f"{result.n_failed} of {result.n_rows} cases failed{_first_failure(result, written)}{where}"
    if status == 130:  # one line, as for a Ctrl-C anywhere else
        print(f"error: interrupted{f' ({failed})' if failed else ''}", file=sys.stderr)
    elif failed:
        print(f"error: {failed}", file=sys.stderr)
        status = 1
    return status


def _first_failure(result: SweepResult | StreamedSweep, written: Sequence[Path]) -> str:
    """`` (first: case I: MESSAGE)`` of a sweep with failed cases (read back from the Parquet
    file of a streamed one, its error column only); empty when it cannot be told."""
    from .sweep import SweepResult

    if isinstance(result, SweepResult):
        errors = result.table["error"]
    else:
        parquet = next((p for p in written if p.suffix == ".parquet"), None)
        if parquet is None:
            return ""
        import pandas as pd

        errors = pd.read_parquet(parquet, columns=["error"])["error"]
    failed = errors[errors != ""]
    if failed.empty:
        return ""
    return f" (first: case {failed.index[0]}: {' '.join(str(failed.iloc[0]).split())})"


def _streamed_columns(parquet: Path, params: tuple[str, ...], metric: str, n_cases: int) -> SweepResult:
    """The columns a plot needs, read back from a streamed table (only those columns)."""
    import pandas as pd

    from .sweep import SweepResult

    table = pd.read_parquet(parquet, columns=[*params, metric, "error"])
    return SweepResult(table=table, parameters=params, metrics=(metric,), n_cases=n_cases, wall_time=0.0)


def _ride(args: argparse.Namespace) -> int:
    from .ride_report import REPORT_FILES, load_ride_config, write_ride

    cfg = load_ride_config(args.config)
    out = Path(args.out if args.out is not None else Path(args.config).stem + "_ride")
    _check_outputs(out, REPORT_FILES, args.force)
    rep = write_ride(cfg, out)
    print(f"{rep.out_dir}: A(8) = {rep.day.exposure.a8:.4g} m/s^2, {rep.day.exposure.verdict}")
    return 0


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> Any:  # one line, exit status 2, no usage dump
        print(f"error: {message}", file=sys.stderr)
        raise SystemExit(2)


def main(argv: Sequence[str] | None = None) -> int:
    """The command line: the exit status of the command (the module docstring)."""
    try:
        return _main(argv)
    except KeyboardInterrupt:  # Ctrl-C outside a sweep's own handling (it writes its partial table)
        print("error: interrupted", file=sys.stderr)
        return 130


def _main(argv: Sequence[str] | None) -> int:
    parser = _Parser(prog="tractor-fem", description="Galerkin-in-time vibration analysis of suspension models.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    p = sub.add_parser("paper", help="reproduce the paper: Table 3, stability, Figures 2-5")
    p.add_argument("--out", default="tractor_fem_paper", help="folder for the figures")
    p.add_argument("--force", action="store_true", help=FORCE_HELP)
    r = sub.add_parser("run", help="run a scenario from a TOML file")
    r.add_argument("config", help="scenario file (TOML)")
    r.add_argument("--out", default=".", help="folder for the outputs")
    r.add_argument("--force", action="store_true", help=FORCE_HELP)
    w = sub.add_parser("sweep", help="run a parameter sweep from a TOML file")
    w.add_argument("config", help="sweep file (TOML)")
    w.add_argument("--out", default=".", help="folder for the table (CSV and Parquet) and plots")
    w.add_argument("--force", action="store_true", help=FORCE_HELP)
    w.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run on the Dask scheduler at ADDRESS")
    w.add_argument("--no-progress", action="store_true", help="no progress bar")
    w.add_argument("--stream", action="store_true", help="stream the rows to the files as they finish, whatever the grid's size")
    w.add_argument(
        "--memory-budget",
        type=_memory_budget,
        default=None,
        metavar="MB",
        help="stream when the table would take more than MB megabytes (default: half the available memory)",
    )
    d = sub.add_parser("ride", help="ride comfort and daily vibration exposure (ISO 2631-1, 2002/44/EC) of a working day")
    d.add_argument("config", help="ride configuration (TOML), e.g. examples/ride_day.toml")
    d.add_argument("--out", default=None, help="folder for the report (default: the config's stem + '_ride')")
    d.add_argument("--force", action="store_true", help=FORCE_HELP)
    args = parser.parse_args(argv)
    commands: dict[str, Callable[[argparse.Namespace], int]] = {"paper": _paper, "run": _run, "sweep": _sweep, "ride": _ride}
    shown = warnings.showwarning
    # a run or a ride is one computation: its warnings are shown once it has a result, and a bad
    # value it meets on the way is the one line of its error (n_elements = 2 over a bump gave four
    # mesh warnings first); a sweep shows them as its cases go
    held: list[str] | None = [] if args.command in ("run", "ride") else None
    warnings.showwarning = _one_line_warnings(held)
    terminate = _on_sigterm()
    try:
        status = commands[args.command](args)
        _show_held(held)
        return status
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (SingularSystemError, SolutionOverflowError, np.linalg.LinAlgError) as exc:  # numerical (LinAlgError is a ValueError)
        _show_held(held)  # a numerical failure: what was warned on the way may say why
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except (ValueError, TypeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except PermissionError as exc:
        print(f"error: {exc.filename}: cannot write ({exc.strerror})", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"error: {getattr(exc, 'filename', '') or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except (TractorFemError, MemoryError) as exc:
        _show_held(held)
        print(f"error: {exc}", file=sys.stderr)
        return 1
    finally:
        warnings.showwarning = shown
        if terminate is not None:
            signal.signal(signal.SIGTERM, terminate)


def _on_sigterm() -> Any:
    """SIGTERM raises ``SystemExit(143)`` so that the ``finally`` blocks remove the temporary
    files; returns the previous handler (``None`` outside the main thread)."""

    def stop(signum: int, frame: FrameType | None) -> None:
        raise SystemExit(128 + signum)

    try:
        return signal.signal(signal.SIGTERM, stop)
    except ValueError:  # not the main thread
        return None


def _one_line_warnings(held: list[str] | None) -> Callable[..., None]:
    """``warnings.showwarning`` for the command line: one line each, no source excerpt; on
    stderr as they come, or kept in ``held`` until the command has its result."""

    def show(
        message: Warning | str,
        category: type[Warning],
        filename: str,
        lineno: int,
        file: TextIO | None = None,
        line: str | None = None,
    ) -> None:
        text = f"warning: {category.__name__}: {' '.join(str(message).split())}"
        if held is None:
            print(text, file=sys.stderr if file is None else file)
        else:
            held.append(text)

    return show


def _show_held(held: list[str] | None) -> None:
    """The held warnings, on stderr, each once (in the order they came)."""
    for text in dict.fromkeys(held or ()):
        print(text, file=sys.stderr)
    if held:
        held.clear()


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())


def ride_main(args: Sequence[str] | None = None) -> int:
    """``tractor-fem ride CONFIG.toml [--out DIR] [--force]`` alone (the ``ride`` command of
    :func:`main`): exit status 0, 2 for a bad configuration or an existing output (one line on
    stderr), 1 for a numerical failure, 130 when interrupted."""
    return main(["ride", *(sys.argv[1:] if args is None else args)])
