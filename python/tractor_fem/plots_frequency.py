"""Figures of the frequency domain, written as PNG files with matplotlib: transmissibility
(magnitude in dB and phase against frequency) and a road profile's PSD against its ISO 8608
class band."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from .frequency import FrequencyResponse
from .road import ISO8608_BAND, ISO8608_CLASSES, N0, Road, iso8608_psd, profile_psd

__all__ = ["plot_road_psd", "plot_transmissibility"]


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, plt: Any, path: str | Path) -> Path:
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(out)  # never a half-written figure under the final name
    return out


def plot_transmissibility(
    response: FrequencyResponse,
    path: str | Path,
    *,
    input: int = 0,
    outputs: Any = None,
    title: str | None = None,
) -> Path:
    """Magnitude ``20 log10 |H|`` (dB) and unwrapped phase (degrees) against frequency (Hz,
    logarithmic) for one input column and the chosen outputs (labels or row indices; default
    all)."""
    if not isinstance(response, FrequencyResponse):
        raise TypeError(f"response: expected a FrequencyResponse, got {type(response).__name__}")
    if isinstance(input, bool) or not isinstance(input, (int, np.integer)) or not 0 <= int(input) < len(response.inputs):
        raise ValueError(f"input: expected an input index 0..{len(response.inputs) - 1}, got {input!r}")
    if outputs is None:
        rows = list(range(len(response.outputs)))
    else:
        items = [outputs] if isinstance(outputs, (str, int)) else list(outputs)
        rows = [response.output_index(o) if isinstance(o, str) else int(o) for o in items]
        for r in rows:
            if not 0 <= r < len(response.outputs):
                raise ValueError(f"outputs: row {r} is out of range for {len(response.outputs)} outputs")
    f = response.frequency
    positive = f > 0
    plt = _pyplot()
    fig, (ax_m, ax_p) = plt.subplots(2, 1, figsize=(7.5, 6.5), sharex=True, constrained_layout=True)
    mag = response.magnitude_db()[:, :, int(input)]
    phase = response.phase_deg()[:, :, int(input)]
    for r in rows:
        label = f"{response.outputs[r]} / {response.inputs[int(input)]}"
        ax_m.plot(f[positive], mag[positive, r], lw=1.2, label=label)
        ax_p.plot(f[positive], phase[positive, r], lw=1.2, label=label)
    ax_m.set_xscale("log")
    ax_m.set_ylabel("magnitude (dB)")
    ax_p.set_ylabel("phase (deg)")
    ax_p.set_xlabel("frequency f (Hz)")
    for ax in (ax_m, ax_p):
        ax.grid(True, which="both", alpha=0.3)
    ax_m.legend(loc="best", fontsize=8)
    kind = "exact (coupled)" if response.decoupling is None else f"{response.decoupling} decoupling"
    fig.suptitle(title or f"Transmissibility, {kind}")
    return _save(fig, plt, path)


def plot_road_psd(
    road: Road,
    path: str | Path,
    *,
    road_class: str | None = None,
    segment_length: float | None = None,
    title: str | None = None,
) -> Path:
    """The Welch PSD (m^3) of a sampled road profile against spatial frequency (cycles/m,
    log-log), with the ISO 8608 class band (the classes' limits, shaded) and, for a generated
    road, its target ``G_d(n)``. ``road_class`` names the class to draw for a measured profile."""
    if not isinstance(road, Road):
        raise TypeError(f"road: expected a Road, got {type(road).__name__}")
    try:
        n, g = profile_psd(road, segment_length=segment_length)
    except ValueError as exc:  # a profile of too few samples: the classes alone, and why
        if "at least 16" not in str(exc):
            raise
        n, g = np.zeros(0), np.zeros(0)
    keep = n > 0
    n, g = n[keep], g[keep]
    target = None
    try:
        lo_band, hi_band = road.band
        shown = (n >= lo_band / 2.0) & (n <= 2.0 * hi_band)  # the band and an octave either side
        n, g = n[shown], g[shown]
        target = road.psd(n)
        letter = road.road_class if road_class is None else road_class
        waviness = road._random().waviness
    except ValueError:
        letter, waviness = road_class, 2.0
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 5.0), constrained_layout=True)
    # a profile too short for two positive frequencies is drawn against ISO 8608's band
    grid = np.geomspace(float(n[0]), float(n[-1]), 200) if n.size >= 2 else np.geomspace(*ISO8608_BAND, 200)
    shape = (grid / N0) ** (-waviness)
    for name, (lo, _, _hi) in ISO8608_CLASSES.items():
        if lo > 0:
            ax.plot(grid, lo * shape, color="0.75", lw=0.6)
        ax.text(float(grid[-1]), float(ISO8608_CLASSES[name][1] * shape[-1]), f" {name}", color="0.4", fontsize=8, va="center")
    if letter is not None:
        lo, mean, hi = ISO8608_CLASSES[letter.upper()]
        upper = hi if np.isfinite(hi) else 2.0 * mean
        ax.fill_between(grid, lo * shape, upper * shape, color="tab:orange", alpha=0.2, label=f"class {letter.upper()} band")
        ax.plot(
            grid, iso8608_psd(grid, letter, waviness), color="tab:orange", lw=1.0, ls="--", label=f"class {letter.upper()} mean"
        )
    positive = g[g > 0]
    if positive.size:
        ax.loglog(n[g > 0], positive, lw=1.0, color="tab:blue", label="profile (Welch)")
        low, high = max(float(np.min(positive)), ISO8608_CLASSES["A"][1] * float(shape[-1])), float(np.max(positive))
    else:  # a level profile, or one too short for a PSD: the classes alone, and why
        why = "a level profile: its PSD is 0" if n.size else "the profile has too few samples for a PSD"
        ax.text(0.5, 0.5, why, transform=ax.transAxes, ha="center", color="tab:blue")
        ax.set_xscale("log")
        ax.set_yscale("log")
        low, high = ISO8608_CLASSES["A"][1] * float(shape[-1]), ISO8608_CLASSES["H"][1] * float(shape[0])
    if target is not None:
        inside = target > 0
        ax.loglog(n[inside], target[inside], lw=1.2, color="k", ls=":", label="target G_d(n)")
    ax.set_ylim(low / 10.0, high * 10.0)
    ax.set_xlabel("spatial frequency n (cycles/m)")
    ax.set_ylabel("displacement PSD G_d (m^3)")
    ax.grid(True, which="both", alpha=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="lower left", fontsize=8)
    fig.suptitle(title or "Road profile PSD (ISO 8608)")
    return _save(fig, plt, path)
