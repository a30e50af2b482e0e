"""PNG figures of the analysis CLI (matplotlib, headless Agg backend)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np


def _save(fig: plt.Figure, path: Path, title: str | None = None) -> None:
    """Title (if any), tight layout, written at 110 dpi, closed: the end of every figure here."""
    if title is not None:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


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
    _save(fig, path, title)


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
    _save(fig, path, title)


def runway_report(x: np.ndarray, tracks: dict[str, np.ndarray], freq: np.ndarray, measured: np.ndarray,
                  class_density: np.ndarray | None, reference_density: float, fit_band: tuple[float, float],
                  bump_index: dict[str, np.ndarray], path: Path, title: str) -> None:
    """Profile (grade removed), Welch PSD against the class and the ISO 8608 fit, Boeing Bump Index along x."""
    fig, (a, b, c) = plt.subplots(3, 1, figsize=(9, 10))
    grade = np.polyfit(x, tracks["left"], 1)
    for name, z in tracks.items():
        a.plot(x, (z - np.polyval(grade, x)) * 1e3, lw=0.6, label=f"{name} track")
    a.set_xlabel("x [m]")
    a.set_ylabel(f"Z − {grade[0] * 100:.2g} % grade [mm]")
    a.legend(fontsize=8)
    a.grid(alpha=0.3)
    b.loglog(freq, measured, lw=0.8, label="left track (Welch)")
    if class_density is not None:
        b.loglog(freq, np.where(class_density > 0, class_density, np.nan), "k--", label="class PSD")
    band = (freq >= fit_band[0]) & (freq <= fit_band[1])
    b.loglog(freq[band], reference_density * (freq[band] / 0.1) ** -2, "r:", lw=1.5, label="ISO 8608 fit, w = 2")
    b.set_xlabel("spatial frequency n [cycle/m]")
    b.set_ylabel("G [m³]")
    b.legend(fontsize=8)
    b.grid(alpha=0.3, which="both")
    for name, index in bump_index.items():
        c.plot(x, index, lw=0.7, label=f"{name} track")
    c.axhline(1.0, color="r", lw=0.8, ls="--", label="acceptable limit (BBI = 1)")
    c.set_xlabel("x [m]")
    c.set_ylabel("Boeing Bump Index")
    c.legend(fontsize=8)
    c.grid(alpha=0.3)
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
        if not np.all(np.isnan(frac)):
            b.plot(speeds_kmh, frac * 100, lw=1.0)
    a.set_ylabel("peak |ÿ| [m/s²]")
    a.legend(fontsize=8)
    a.grid(alpha=0.3, which="both")
    b.set_ylabel("wheel unloaded [%]")
    b.set_xlabel("V [km/h]")
    b.grid(alpha=0.3)
    _save(fig, path, title)


def fig12(series: dict[tuple[str, float], dict[str, np.ndarray]], path: Path) -> None:
    """y, theta, Delta after a yaw disturbance at 270 and 288 km/h, Table 1 and calibrated."""
    labels = sorted({k[0] for k in series})
    speeds = sorted({k[1] for k in series})
    fig, axes = plt.subplots(3, len(labels), sharex=True, figsize=(10, 7), squeeze=False)
    for j, label in enumerate(labels):
        for v in speeds:
            s = series[(label, v)]
            for i, (key, unit) in enumerate((("y", "y [mm]"), ("theta", "θ [mrad]"), ("Delta", "Δ [mm]"))):
                axes[i, j].plot(s["time"], s[key] * 1e3, lw=0.7, label=f"{v:g} km/h")
                axes[i, j].set_ylabel(unit)
                axes[i, j].grid(alpha=0.3)
        axes[0, j].set_title(label, fontsize=9)
        axes[0, j].legend(fontsize=8)
        axes[-1, j].set_xlabel("t [s]")
    _save(fig, path, "Linear model after a 1 mrad yaw disturbance (Fig. 12 analogue)")


def fig17(speeds_kmh: np.ndarray, amplitude: np.ndarray, diverged: np.ndarray, path: Path,
          in_gap_onset_kmh: float | None) -> None:
    """Steady-state lateral-acceleration amplitude with free play, no runway (Fig. 17 analogue)."""
    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.plot(speeds_kmh, amplitude, "o-", lw=1.0, label="limit-cycle amplitude of ÿ")
    if diverged.any():
        ax.plot(speeds_kmh[diverged], np.zeros(int(diverged.sum())), "rx", label="diverged")
    if in_gap_onset_kmh is not None:
        ax.axvline(in_gap_onset_kmh, color="k", ls="--", lw=0.8, label=f"in-gap onset {in_gap_onset_kmh:.1f} km/h")
    ax.set_xlabel("V [km/h]")
    ax.set_ylabel("|ÿ| [m/s²]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("Free play θ_fp, no runway (Fig. 17 analogue)", fontsize=10)
    _save(fig, path)


def lco_branch(result: dict, df_speeds_kmh: np.ndarray, df_amplitude_over_fp: np.ndarray, path: Path,
               title: str, marks: dict[str, float] | None = None) -> None:
    """Bifurcation diagram: cycle amplitude against speed (stable solid, unstable dashed), folds, the
    equilibrium's stability, the describing-function estimate; max Floquet modulus below. marks:
    labelled speeds [km/h] drawn as vertical lines (e.g. the paper's)."""
    fig, (a, b) = plt.subplots(2, 1, sharex=True, figsize=(9, 7), gridspec_kw={"height_ratios": [3, 1]})
    speeds, amplitude = np.array(result["speeds_kmh"]), np.array(result["theta_amplitude_over_fp"])
    stable, branch = np.array(result["stable"]), np.array(result["branch"])
    modulus, symmetric = np.array(result["max_floquet_modulus"]), np.array(result["symmetric"])
    for i in np.unique(branch):
        on = branch == i
        v, amp, st, mod = speeds[on], amplitude[on], stable[on], modulus[on]
        kind = "" if symmetric[on][0] else " asymmetric"
        for keep, style, label in ((st, "-", "stable"), (~st, "--", "unstable")):
            shown = np.where(keep | np.roll(keep, 1) if style == "-" else keep | np.roll(keep, -1), amp, np.nan)
            a.plot(v, shown, style, color=f"C{i}", lw=1.4,
                   label=f"branch {i}: {label}{kind} cycle" if keep.any() else None)
        b.plot(v, mod, color=f"C{i}", lw=1.0)
    if result["folds_kmh"]:
        a.plot(result["folds_kmh"], result["fold_amplitude_over_fp"], "k^", ms=6, label="fold")
    if result.get("branch_points_kmh"):
        a.plot(result["branch_points_kmh"], result["branch_point_amplitude_over_fp"], "kD", ms=5, mfc="none",
               label="branch point (asymmetric cycles)")
    a.plot(df_speeds_kmh, df_amplitude_over_fp, ":", color="0.4", lw=1.4, label="describing function")
    equilibrium = np.array(result["equilibrium_stable"])
    order = np.argsort(speeds)
    a.plot(speeds[order], np.where(equilibrium[order], 0.0, np.nan), "k-", lw=2, label="rest, stable")
    a.plot(speeds[order], np.where(equilibrium[order], np.nan, 0.0), "k:", lw=2, label="rest, unstable")
    for boundary in result["in_gap_stability_boundaries_kmh"]:
        a.axvline(boundary, color="k", ls="--", lw=0.6)
    for n, (label, speed) in enumerate((marks or {}).items()):
        for axis in (a, b):
            axis.axvline(speed, color=f"C{n + 3}", ls="-.", lw=1.0, label=label if axis is a else None)
    a.axhline(1.0, color="0.6", lw=0.6)
    a.set_ylabel("max |θ| / θ_fp")
    a.grid(alpha=0.3)
    a.legend(fontsize=7, loc="lower right")
    b.axhline(1.0, color="k", lw=0.6)
    b.set_ylabel("max |Floquet μ|")
    b.set_xlabel("V [km/h]")
    b.grid(alpha=0.3)
    _save(fig, path, title)


def stability_map(result: dict, path: Path) -> None:
    """Hopf curves in the (speed, parameter) plane, frequency along them, the nominal value marked."""
    fig, ax = plt.subplots(figsize=(8, 5))
    index = np.array(result["curve_index"], dtype=int)
    speeds, values = np.array(result["speeds_kmh"]), np.array(result["values"])
    frequencies = np.array(result["frequencies_hz"])
    for i in np.unique(index):
        on = index == i
        points = ax.scatter(speeds[on], values[on], c=frequencies[on], s=6, cmap="viridis",
                            vmin=frequencies.min(), vmax=frequencies.max())
        ax.plot(speeds[on], values[on], color="k", lw=0.8, label=result["curve"] if i == 0 else None)
        if i == 0:
            fig.colorbar(points, ax=ax, label="frequency on the curve [Hz]")
    if result.get("fold_speeds_kmh"):
        fold_index = np.array(result["fold_curve_index"], dtype=int)
        fold_v, fold_p = np.array(result["fold_speeds_kmh"]), np.array(result["fold_values"])
        for i in np.unique(fold_index):
            on = fold_index == i
            ax.plot(fold_v[on], fold_p[on], color="C3", lw=1.6, label="fold of cycles" if i == 0 else None)
    ax.axhline(result["y_nominal"], color="r", ls="--", lw=0.8, label=f"nominal {result['y']} = {result['y_nominal']:g}")
    ax.set_xlabel("V [km/h]")
    ax.set_ylabel(f"{result['y']} [{result['y_unit']}]")
    ax.set_ylim(*result["y_range"])
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title(f"stability map, {result['model']} model", fontsize=10)
    _save(fig, path)
