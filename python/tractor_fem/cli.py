"""The ``tractor-fem`` command line.

``tractor-fem paper [--out DIR]``
    Table 3 of the paper recomputed (ours, paper, relative deviation), the Lyapunov stability
    verdict, and Figures 2-5 as PNG files in DIR (default ``tractor_fem_paper``).
``tractor-fem run CONFIG.toml [--out DIR]``
    A model and scenario from a TOML file; writes the response (CSV or NPZ) and plots.
``tractor-fem sweep CONFIG.toml [--out DIR] [--scheduler ADDRESS] [--no-progress]``
    A parameter sweep from a TOML file (:func:`tractor_fem.config.load_sweep`); writes the
    table as ``STEM.csv`` and ``STEM.parquet`` in DIR, locally or on the Dask scheduler at
    ADDRESS. Ctrl-C writes the finished rows and exits with status 130.

Exit status 0 on success, 2 for bad arguments or configuration (one line on stderr:
``error: FILE: key: what is wrong``), 1 for a numerical failure.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import warnings
from pathlib import Path
from typing import Sequence

import numpy as np

from .errors import ConfigError, TractorFemError

#: Boundary values of the paper figures: body 5 cm and axle 2 cm above rest at t1, at rest at t2.
PAPER_BOUNDARY = (np.array([0.05, 0.02]), np.array([0.0, 0.0]))
PAPER_T_SPAN = (0.0, 5.0)
PAPER_ELEMENTS = 20_000


def _table3_text(analysis) -> str:
    rows = analysis.table3()
    width = max(len(r[0]) for r in rows)
    lines = [f"{'quantity':<{width}}  {'ours':>12}  {'paper':>12}  {'deviation':>9}  unit", "-" * (width + 48)]
    for name, ours, paper, unit in rows:
        dev = abs(ours - paper) / abs(paper) if paper != 0 else float("nan")
        lines.append(f"{name:<{width}}  {ours:12.5g}  {paper:12.5g}  {100 * dev:8.2f}%  {unit}")
    return "\n".join(lines)


def _atomic_write(path: Path, write) -> None:
    """Write through a temporary file in the same folder and rename: an interrupted or failed
    run never leaves a truncated file behind."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    os.close(fd)
    try:
        write(Path(tmp))
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _paper(args: argparse.Namespace) -> int:
    from .modal import modal_analysis
    from .model import SuspensionModel
    from .plots import plot_modal, plot_physical
    from .response import free_response
    from .lyapunov import stability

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
        + ", ".join(f"{w:.4f}" for w in analysis.damped_frequency)
        + " rad/s; exact zeta "
        + ", ".join(f"{z:.4g}" for z in analysis.exact_zeta)
        + " (paper's Rayleigh zeta "
        + ", ".join(f"{z:.4g}" for z in analysis.zeta)
        + ")"
    )
    cmp = compare_decoupling(model, PAPER_T_SPAN, PAPER_ELEMENTS, boundary=PAPER_BOUNDARY)
    print(
        f"decoupling error on the figures' scenario, max over t and coordinates "
        f"(relative to max|x_coupled| = {cmp.scale:.4g} m):"
    )
    print(cmp.text())
    out = Path(args.out)
    written = []
    for damped, (fig_modal, fig_phys) in ((False, (2, 3)), (True, (4, 5))):
        resp = free_response(model, PAPER_T_SPAN, PAPER_ELEMENTS, boundary=PAPER_BOUNDARY, damped=damped)
        kind = "damped" if damped else "undamped"
        written.append(plot_modal(resp, out / f"fig{fig_modal}_modal_{kind}.png", f"Fig. {fig_modal}: modal responses, {kind}"))
        written.append(plot_physical(resp, out / f"fig{fig_phys}_physical_{kind}.png", f"Fig. {fig_phys}: physical responses, {kind}"))
    print(
        f"figures ({PAPER_ELEMENTS} elements on {PAPER_T_SPAN} s; x(t1) = {PAPER_BOUNDARY[0].tolist()} m, "
        f"x(t2) = {PAPER_BOUNDARY[1].tolist()} m):"
    )
    for p in written:
        print(f"  {p}")
    return 0


def _run(args: argparse.Namespace) -> int:
    from .config import load_scenario
    from .plots import plot_modal, plot_physical
    from .response import free_response

    sc = load_scenario(args.config)
    out = Path(args.out)
    try:
        resp = free_response(
            sc.model,
            sc.t_span,
            sc.n_elements,
            boundary=sc.boundary,
            initial=sc.initial,
            decoupling=sc.decoupling,
            damped=sc.damped,
            derivatives=sc.derivatives,
        )
    except MemoryError as exc:
        # The response's arrays are sized by the scenario's element count.
        raise ConfigError(f"{args.config}: scenario.n_elements: {exc}") from None
    nd, nm = resp.x.shape[1], resp.eta.shape[1]
    columns = {"t": resp.t}
    for name, arr, count in (("x", resp.x, nd), ("v", resp.v, nd), ("a", resp.a, nd), ("eta", resp.eta, nm)):
        if arr is not None:
            for j in range(count):
                columns[f"{name}{j + 1}"] = arr[:, j]
    target = out / f"{sc.stem}.{sc.output_format}"
    if sc.output_format == "npz":
        def write(tmp: Path) -> None:
            with open(tmp, "wb") as fh:
                np.savez(fh, **columns)
    else:
        def write(tmp: Path) -> None:
            data = np.column_stack(list(columns.values()))
            np.savetxt(tmp, data, delimiter=",", header=",".join(columns), comments="", fmt="%.17g")

    _atomic_write(target, write)
    print(f"wrote {target} ({resp.t.size} rows; solvers: {', '.join(resp.solvers)})")
    if sc.plots:
        for p in (plot_modal(resp, out / f"{sc.stem}_modal.png"), plot_physical(resp, out / f"{sc.stem}_physical.png")):
            print(f"wrote {p}")
    return 0


def _sweep(args: argparse.Namespace) -> int:
    from .config import load_sweep
    from .sweep import SweepInterrupted, sweep

    cfg = load_sweep(args.config)
    sc = cfg.scenario
    client = None
    if args.scheduler:
        try:
            from distributed import Client
        except ImportError:  # pragma: no cover (dask is in the sweep extra)
            raise ValueError("--scheduler: needs dask.distributed (pip install 'tractor_fem[sweep]')") from None
        try:
            client = Client(args.scheduler, timeout="20s")
        except Exception as exc:  # refused, timed out, or not an address at all
            raise ValueError(f"--scheduler: cannot connect to {args.scheduler} ({type(exc).__name__}: {exc})") from None
    status = 0
    try:
        try:
            result = sweep(
                cfg.grid,
                model=sc.model,
                t_span=sc.t_span,
                n_elements=sc.n_elements,
                boundary=sc.boundary,
                initial=sc.initial,
                metrics=cfg.metrics,
                executor=client,
                progress=not args.no_progress,
                chunk_size=cfg.chunk_size,
                decoupling=sc.decoupling,
                damped=sc.damped,
                derivatives="forward" if sc.derivatives == "forward" else "central",
                settling_band=cfg.settling_band,
            )
        except SweepInterrupted as exc:
            result, status = exc.result, 130
    finally:
        if client is not None:
            client.close()
    out = Path(args.out)
    written = [result.to_csv(out / f"{cfg.stem}.csv"), result.to_parquet(out / f"{cfg.stem}.parquet")]
    params = result.parameters
    for metric in cfg.plots if status == 0 else ():
        target = out / f"{cfg.stem}_{metric}.png"
        if len(params) == 1:
            written.append(result.plot_line(metric, params[0], target))
        else:
            written.append(result.plot_heatmap(metric, params[0], params[1], target))
    state = "interrupted: " if status else ""
    print(
        f"{state}{len(result.table)} of {result.n_cases} cases in {result.wall_time:.1f} s "
        f"({result.n_failed} failed; {result.runner}, chunks of {result.chunk_size})"
    )
    for p in written:
        print(f"wrote {p}")
    return status


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit status 2, no usage dump
        print(f"error: {message}", file=sys.stderr)
        raise SystemExit(2)


def main(argv: Sequence[str] | None = None) -> int:
    parser = _Parser(prog="tractor-fem", description="Galerkin-in-time vibration analysis of suspension models.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    p = sub.add_parser("paper", help="reproduce the paper: Table 3, stability, Figures 2-5")
    p.add_argument("--out", default="tractor_fem_paper", help="folder for the figures")
    r = sub.add_parser("run", help="run a scenario from a TOML file")
    r.add_argument("config", help="scenario file (TOML)")
    r.add_argument("--out", default=".", help="folder for the outputs")
    w = sub.add_parser("sweep", help="run a parameter sweep from a TOML file")
    w.add_argument("config", help="sweep file (TOML)")
    w.add_argument("--out", default=".", help="folder for the table (CSV and Parquet) and plots")
    w.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run on the Dask scheduler at ADDRESS")
    w.add_argument("--no-progress", action="store_true", help="no progress bar")
    args = parser.parse_args(argv)
    shown = warnings.showwarning
    warnings.showwarning = _one_line_warning
    try:
        return {"paper": _paper, "run": _run, "sweep": _sweep}[args.command](args)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except (ValueError, TypeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except PermissionError as exc:
        print(f"error: {exc.filename}: cannot write ({exc.strerror})", file=sys.stderr)
        return 2
    except (OSError,) as exc:
        print(f"error: {getattr(exc, 'filename', '') or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except (TractorFemError, MemoryError, np.linalg.LinAlgError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    finally:
        warnings.showwarning = shown


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Warnings on the command line: one line each, no source excerpt."""
    text = " ".join(str(message).split())
    print(f"warning: {category.__name__}: {text}", file=sys.stderr if file is None else file)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
