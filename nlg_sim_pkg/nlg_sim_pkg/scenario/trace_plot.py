"""The PNG of a scenario run's key traces: yaw angle, lateral acceleration, steering torque
(commanded and applied) and speed against sim time, with the criteria's bounds and the fault
windows drawn in (no ROS; matplotlib's Agg canvas, no display)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .schema import FIELD_UNITS, Scenario
from .verdict import Run

PANELS = ("yaw_angle", "lateral_acceleration", "steering_torque", "speed")


def plot(scenario: Scenario, run: Run, verdict: str, path: Path) -> Path:
    from matplotlib.figure import Figure  # not pyplot: no global state, so runs side by side (--jobs) may plot

    fig = Figure(figsize=(9, 8), constrained_layout=True)
    axes = fig.subplots(len(PANELS), 1, sharex=True)
    for ax, name in zip(axes, PANELS):
        values = run.fields.get(name, np.zeros(0))
        ax.plot(run.time[: values.size], values, lw=0.8, label=name)
        if name == "steering_torque" and "commanded_steering_torque" in run.fields:
            ax.plot(run.time, run.fields["commanded_steering_torque"], lw=0.6, ls="--", label="commanded")
            ax.legend(loc="upper right", fontsize=7)
        for c in scenario.criteria:
            if c.field == name and c.kind in ("max_abs", "settles"):
                start = c.after if c.kind == "settles" else 0.0
                for sign in (1, -1):
                    ax.hlines(sign * c.below, start, scenario.duration, colors="r", linestyles=":", lw=0.8)
        for w in scenario.torque_dropouts:
            ax.axvspan(w.start, w.end, color="orange", alpha=0.2)
        if scenario.runway_loss is not None:
            ax.axvline(scenario.runway_loss.at, color="purple", lw=0.8, ls="--")
        ax.set_ylabel(f"{name}\n[{FIELD_UNITS[name]}]", fontsize=8)
        ax.grid(True, lw=0.3)
    axes[-1].set_xlabel("sim time [s]")
    axes[0].set_title(f"{scenario.name}: {verdict} (expected {scenario.expected_verdict})", fontsize=10)
    fig.savefig(path, dpi=90)
    return path
