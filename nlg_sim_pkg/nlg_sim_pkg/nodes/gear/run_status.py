"""The level and message of gear_dynamics' /diagnostics status, without ROS (docs/nodes.md, "/diagnostics").

One rule decides them (:func:`run_status`), in this order (the first that holds): diverged (ERROR); the excitation lost
(realtime, fast: WARN, ERROR once lost for stall_error_timeout); a lockstep stall (WARN after
stall_timeout, ERROR after stall_error_timeout, naming the wait); not started (WARN, naming what
step 0 waits for); armed and holding at the first step (WARN); the steering torque stale (WARN);
more than one steering torque publisher (WARN); else OK "running". So a run that does not move
is never reported OK. :func:`status_values` writes the key-value pairs the status carries.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ..interfaces import EXCITATION_TOPIC, TORQUE_TOPIC
from .lockstep_gate import STALL_ERROR as ERROR
from .lockstep_gate import STALL_OK as OK
from .lockstep_gate import STALL_WARN as WARN

__all__ = ["ERROR", "OK", "WARN", "RunFigures", "RunView", "run_status", "status_values"]


@dataclass(frozen=True)
class RunView:
    """What the status is decided from: a snapshot of the node's run."""

    lockstep: bool
    started: bool
    diverged: str | None = None
    excitation_lost: bool = False
    excitation_age_s: float = 0.0
    excitation_loss_policy: str = "hold"
    stall_level: str = OK  # lockstep_gate.StallWatch.level: ok, warn, error
    waiting_for: str = ""  # the current wait (empty: none)
    waited_s: float = 0.0
    holding: bool = False
    torque_stale: bool = False
    torque_publishers: int = 0
    error_after_s: float = 10.0  # stall_error_timeout


def run_status(v: RunView) -> tuple[str, str]:
    """(level, message): "ok", "warn" or "error", and one line."""
    if v.diverged is not None:
        return ERROR, f"diverged: {v.diverged}"
    if v.excitation_lost:
        level = ERROR if v.excitation_age_s >= v.error_after_s else WARN
        return level, f"runway excitation lost for {v.excitation_age_s:.1f} s (excitation_loss: {v.excitation_loss_policy})"
    if v.lockstep and v.stall_level in (WARN, ERROR) and v.waiting_for:
        return v.stall_level, f"stalled for {v.waited_s:.1f} s: waiting for {v.waiting_for}"
    if not v.started:
        return WARN, f"waiting for {v.waiting_for or EXCITATION_TOPIC}"
    if v.holding:
        return WARN, f"armed, holding at t = 0: waiting for {v.waiting_for}"
    if v.torque_stale:
        return WARN, "steering torque stale, using 0 N m"
    if v.torque_publishers > 1:
        return WARN, f"{v.torque_publishers} publishers on {TORQUE_TOPIC}: each one's torques are taken, any may override"
    return OK, "running"


@dataclass(frozen=True)
class RunFigures:
    """The figures of a diagnostics window (beside the RunView the level is decided from)."""

    clock_mode: str
    step: int
    dt: float  # s
    real_time_factor: float
    counts: Mapping[str, int]  # the node's counters (rejected inputs, late ticks, re-offers, ...)
    lateness_s: Sequence[float] = ()  # realtime: each tick's lateness in this window
    run_lateness_p99_s: float = float("nan")  # since start/reset
    run_lateness_max_s: float = float("nan")
    pacer_scheduling: str | None = None  # realtime: what the pacing thread obtained
    shows_wait: bool = False  # lockstep, or armed: the current wait is reported
    controller_in_loop: bool = False


def status_values(v: RunView, f: RunFigures) -> dict[str, str]:
    """The key-value pairs of the status (docs/nodes.md, "/diagnostics"): strings, "nan" where a
    figure does not apply (no tick yet, lockstep)."""
    late = np.asarray(f.lateness_s, dtype=float) * 1e3

    def ms(q: float) -> str:
        return f"{np.percentile(late, q):.4f}" if late.size else "nan"

    values = {
        "clock_mode": f.clock_mode, "sim_time_s": f"{f.step * f.dt:.6f}", "steps": str(f.step),
        "real_time_factor": f"{f.real_time_factor:.4f}", "late_ticks": str(f.counts.get("late_ticks", 0)),
        "tick_lateness_p50_ms": ms(50), "tick_lateness_p99_ms": ms(99),
        "tick_lateness_max_ms": f"{late.max():.4f}" if late.size else "nan",
        "tick_lateness_run_p99_ms": f"{f.run_lateness_p99_s * 1e3:.3f}",  # since start/reset, to 5 us
        "tick_lateness_run_max_ms": f"{f.run_lateness_max_s * 1e3:.4f}",
        "diverged": v.diverged or "",
        **{k: str(n) for k, n in f.counts.items() if k != "late_ticks"},
        "steering_torque_stale": str(v.torque_stale),
        "steering_torque_publishers": str(v.torque_publishers),
        "excitation_age_s": f"{v.excitation_age_s:.3f}" if v.started and not v.lockstep else "nan",
    }
    if f.pacer_scheduling is not None:
        values["pacer_scheduling"] = f.pacer_scheduling
    if f.shows_wait:
        values["waiting_for"] = v.waiting_for
        values["waiting_s"] = f"{v.waited_s:.3f}"  # how long the current wait has lasted
        values["controller_in_loop"] = str(f.controller_in_loop)
    return values
