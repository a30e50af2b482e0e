"""PNG figures of the analysis CLI (matplotlib, headless Agg backend)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def time_histories(series: dict[str, np.ndarray], path: Path, title: str) -> None:
    """y, theta, Delta and the lateral acceleration against time (the panels of Figs 12/14)."""
    t = series["time"]
    panels = [("y", "y [mm]", 1e3), ("theta", "θ [mrad]", 1e3), ("Delta", "Δ [mm]", 1e3),
              ("lateral_acceleration", "ÿ [m/s²]", 1.0), ("speed", "V [km/h]", 3.6)]
    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(9, 9))
    for ax, (key, label, scale) in zip(axes, panels):
        ax.plot(t, series[key] * scale, lw=0.7)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    unloaded = series["wheel_unloaded"]
    if unloaded.any():
        axes[0].plot(t[unloaded], np.zeros(int(unloaded.sum())), "r|", ms=6, label="wheel unloaded (N' ≤ 0)")
        axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def profile_and_psd(x: np.ndarray, left: np.ndarray, right: np.ndarray, freq: np.ndarray, measured: np.ndarray,
                    model: np.ndarray, path: Path, title: str) -> None:
    """A stretch of both tracks and their periodogram against Eq. 1."""
    fig, (a, b) = plt.subplots(2, 1, figsize=(9, 7))
    a.plot(x, left * 1e3, lw=0.7, label="left track Z_i")
    a.plot(x, right * 1e3, lw=0.7, label="right track Z_k")
    a.set_xlabel("x [m]")
    a.set_ylabel("Z [mm]")
    a.legend(fontsize=8)
    a.grid(alpha=0.3)
    keep = freq > 0
    b.loglog(freq[keep], measured[keep], lw=0.8, label="periodogram (Welch)")
    b.loglog(freq[keep], np.where(model[keep] > 0, model[keep], np.nan), "k--", label="Eq. 1")
    b.set_xlabel("spatial frequency ω [cycle/m]")
    b.set_ylabel("P [m²/(cycle/m)]")
    b.legend(fontsize=8)
    b.grid(alpha=0.3, which="both")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def peak_sweep(speeds_kmh: np.ndarray, runways: tuple[str, ...], peaks: np.ndarray, unloaded: np.ndarray,
               path: Path, title: str) -> None:
    """Peak lateral acceleration against speed per runway (Figs 13/16), with Eq. 4 validity."""
    fig, (a, b) = plt.subplots(2, 1, sharex=True, figsize=(9, 7), gridspec_kw={"height_ratios": [3, 1]})
    for name, row, frac in zip(runways, peaks, unloaded):
        a.semilogy(speeds_kmh, row, lw=1.0, label=name)
        b.plot(speeds_kmh, frac * 100, lw=1.0)
    a.set_ylabel("peak |ÿ| [m/s²]")
    a.legend(fontsize=8)
    a.grid(alpha=0.3, which="both")
    b.set_ylabel("wheel unloaded [%]")
    b.set_xlabel("V [km/h]")
    b.grid(alpha=0.3)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
