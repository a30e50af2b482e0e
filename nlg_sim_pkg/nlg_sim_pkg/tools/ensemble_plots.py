"""The ensemble summary PNG: mean peak |y''| against speed with the p5-p95 band, per runway class,
one line style per model (Figs 13/16 as statistics over realisations instead of one draw)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.ensemble import PeakStatistics, statistics
from ..ensemble_run.shard_store import read_store
from .plots import _save, plt

#: (model, runway classes, speeds [km/h], statistics) of one ensemble
Bands = tuple[str, tuple[str, ...], np.ndarray, PeakStatistics]
_STYLES = {"linear": "-", "free-play": "--"}


def bands_from_store(directory: Path) -> Bands:
    """The bands of a stored ensemble (every realisation found in its shards)."""
    model, runways, speeds_mps, peaks, diverged = read_store(directory)
    return model, runways, np.asarray(speeds_mps) * 3.6, statistics(peaks, diverged)


def band_plot(curves: list[Bands], path: Path, title: str) -> None:
    fig, ax = plt.subplots(figsize=(9, 5.5))
    colours: dict[str, str] = {}
    for model, runways, speeds_kmh, stats in curves:
        for r, name in enumerate(runways):
            colour = colours.setdefault(name, f"C{len(colours)}")
            ax.fill_between(speeds_kmh, stats.p5[r], stats.p95[r], color=colour, alpha=0.18, lw=0)
            ax.plot(speeds_kmh, stats.mean[r], _STYLES.get(model, ":"), color=colour, lw=1.4,
                    label=f"{name}, {model}: mean, p5-p95")
    ax.set_yscale("log")
    ax.set_xlabel("V [km/h]")
    ax.set_ylabel("peak |ÿ| [m/s²]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    _save(fig, path, title)
