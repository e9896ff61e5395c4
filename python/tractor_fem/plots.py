"""Figures of responses (the paper's Fig. 2-5) with matplotlib, written as PNG files."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from ._figures import pyplot, save_png

if TYPE_CHECKING:  # pragma: no cover
    from .response import FreeResponse

__all__ = ["plot_forced", "plot_modal", "plot_physical", "plot_response"]


def _three_panels(
    t: npt.NDArray[np.float64],
    series: Sequence[npt.NDArray[np.float64] | None],
    names: str,
    ylabels: Sequence[str],
    title: str,
    path: str | os.PathLike[str],
) -> Path:
    plt = pyplot()
    sl = _downsample(t)
    t = t[sl]
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 8.0), sharex=True, constrained_layout=True)
    for ax, data, ylabel in zip(axes, series, ylabels, strict=True):
        if data is None:
            ax.text(0.5, 0.5, "not computed", transform=ax.transAxes, ha="center")
            continue
        for j in range(data.shape[1]):
            ax.plot(t, data[sl, j], lw=1.2, label=f"{names}{j + 1}")
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time t (s)")
    fig.suptitle(title)
    return save_png(fig, path)


def plot_modal(response: FreeResponse, path: str | os.PathLike[str], title: str | None = None) -> Path:
    """Modal displacement, velocity and acceleration (paper Fig. 2 and 4). With mass-normalised
    modes, eta has units of m kg^(1/2)."""
    kind = "damped" if response.damped else "undamped"
    return _three_panels(
        response.t,
        [response.eta, response.eta_dot, response.eta_ddot],
        "eta_",
        ["eta (m kg^0.5)", "d eta/dt (m kg^0.5 / s)", "d2 eta/dt2 (m kg^0.5 / s^2)"],
        title or f"Modal responses, {kind}",
        path,
    )


def plot_physical(response: FreeResponse, path: str | os.PathLike[str], title: str | None = None) -> Path:
    """Physical displacement, velocity and acceleration (paper Fig. 3 and 5)."""
    kind = "damped" if response.damped else "undamped"
    return _three_panels(
        response.t,
        [response.x, response.v, response.a],
        "x_",
        ["x (m)", "dx/dt (m/s)", "d2x/dt2 (m/s^2)"],
        title or f"Physical responses, {kind}",
        path,
    )


def plot_forced(response: FreeResponse, path: str | os.PathLike[str], title: str | None = None) -> Path:
    """A forced run (:func:`tractor_fem.forced_response`): the input on top (the ground
    displacement z, m, or the load, N), the displacements x (m) below, and the suspension and
    tyre deflections (m) at the bottom."""
    if response.ground is None and response.load is None:
        raise ValueError("response: not a forced response (it has neither ground input nor load)")
    plt = pyplot()
    sl = _downsample(response.t)
    t = response.t[sl]
    fig, axes = plt.subplots(3, 1, figsize=(7.5, 8.0), sharex=True, constrained_layout=True)
    inputs: list[tuple[npt.NDArray[np.float64] | None, str, str]] = [
        (response.ground, "z_", "ground z (m)"),
        (response.load, "f_", "load f (N)"),
    ]
    shown = [(data, name, label) for data, name, label in inputs if data is not None]
    ax = axes[0]
    for k, (data, name, label) in enumerate(shown):
        target = ax if k == 0 else ax.twinx()
        for j in range(data.shape[1]):
            target.plot(t, data[sl, j], lw=1.0, ls="-" if k == 0 else "--", label=f"{name}{j + 1}")
        target.set_ylabel(label)
        target.legend(loc="upper right" if k == 0 else "lower right", fontsize=8)
    ax.grid(True, alpha=0.3)
    for j in range(response.x.shape[1]):
        axes[1].plot(t, response.x[sl, j], lw=1.2, label=f"x_{j + 1}")
    axes[1].set_ylabel("x (m)")
    deflections = [
        (response.suspension_deflection, [f"x_{i + 1} - x_{k + 1}" for i, k in response.suspension_pairs]),
        (response.tyre_deflection, [f"x_{c + 1} - z_{k + 1}" for c, k in response.contacts]),
    ]
    for values, labels in deflections:
        if values is not None:
            for j, label in enumerate(labels):
                axes[2].plot(t, values[sl, j], lw=1.2, label=label)
    axes[2].set_ylabel("deflection (m)")
    for a in axes[1:]:
        a.grid(True, alpha=0.3)
        if a.get_legend_handles_labels()[0]:
            a.legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time t (s)")
    fig.suptitle(title or "Forced response")
    return save_png(fig, path)


def plot_response(response: FreeResponse, out_dir: str | os.PathLike[str], stem: str = "response") -> list[Path]:
    """Both figures, as ``STEM_modal.png`` and ``STEM_physical.png`` in ``out_dir``."""
    out = Path(out_dir)
    return [plot_modal(response, out / f"{stem}_modal.png"), plot_physical(response, out / f"{stem}_physical.png")]


def _downsample(t: npt.NDArray[np.float64], max_points: int = 20000) -> slice:
    """Plot at most about ``max_points`` points (a line plot cannot show more)."""
    step = max(1, t.size // max_points)
    return slice(None, None, step)
