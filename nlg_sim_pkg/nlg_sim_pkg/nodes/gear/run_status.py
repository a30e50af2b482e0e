"""The level and message of gear_dynamics' /diagnostics status, without ROS (docs/nodes.md, "/diagnostics").

One rule decides them, in this order (the first that holds): diverged (ERROR); the excitation lost
(realtime, fast: WARN, ERROR once lost for stall_error_timeout); a lockstep stall (WARN after
stall_timeout, ERROR after stall_error_timeout, naming the wait); not started (WARN, naming what
step 0 waits for); armed and holding at the first step (WARN); the steering torque stale (WARN);
more than one steering torque publisher (WARN); else OK "running". So a run that does not move
is never reported OK.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..interfaces import EXCITATION_TOPIC, TORQUE_TOPIC
from .lockstep_gate import STALL_ERROR as ERROR
from .lockstep_gate import STALL_OK as OK
from .lockstep_gate import STALL_WARN as WARN

__all__ = ["ERROR", "OK", "WARN", "RunView", "run_status"]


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
