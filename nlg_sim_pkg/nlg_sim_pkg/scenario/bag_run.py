"""The evaluated run as the bag holds it (no ROS: rosbags' reader over the recorder's bag).

The GearStates of one ``run_id`` (the true state, /gear/state_true, when the bag holds it: with a
sensor model on, /gear/state is what the controller saw, noisy, quantised or late) (a run reset by the initial disturbance leaves the first run's
states in the bag too), their float64 fields as arrays over t = step dt, their raw CDR bytes (the
state stream the repeatability test compares), and the gear's divergence message from
/diagnostics (``diverged: ...``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..nodes.interfaces import DIAGNOSTICS_TOPIC, GEAR_NODE, STATE_TOPIC, statuses_of
from .schema import FIELD_UNITS
from .verdict import Run

# the gear's true state when its sensor model is on (nodes/interfaces.TRUE_STATE_TOPIC with it)
TRUE_STATE_TOPIC = "/gear/state_true"


@dataclass(frozen=True)
class BagRun:
    run: Run
    raw_states: list[bytes]  # the CDR bytes of each GearState of the run, in step order
    topic: str  # the topic they were read from
    other_runs: int  # states of other run_ids in the bag
    missing: int  # states of the run's publication grid between its first and last that the bag lacks


def read(bag: Path, run_id: int, dt: float, publish_every: int, until: float = float("inf"),
         earlier: tuple[int, int] | None = None, first_step: int | None = None) -> BagRun:
    """The states of run_id up to sim time ``until`` [s] (the run goes on past its duration until
    the runner stops it; what the recorder missed after it does not count); with ``earlier`` =
    (run, step), a kick after t = 0, the states of that run before that step come first. Missing:
    the states of the grid between the first and the last the bag holds, or from ``first_step``
    (where the run starts: states the recorder missed at the start count too)."""
    from rosbags.highlevel import AnyReader

    states, raw, other, diverged = [], [], 0, ""
    with AnyReader([Path(bag)]) as reader:
        topics = {c.topic for c in reader.connections}
        state_topic = TRUE_STATE_TOPIC if TRUE_STATE_TOPIC in topics else STATE_TOPIC
        wanted = [c for c in reader.connections if c.topic in (state_topic, DIAGNOSTICS_TOPIC)]
        for connection, _t, data in reader.messages(connections=wanted):
            msg = reader.deserialize(data, connection.msgtype)
            if connection.topic == DIAGNOSTICS_TOPIC:
                for status in statuses_of(GEAR_NODE, msg):
                    if status.message.startswith("diverged") and not diverged:
                        diverged = status.message
            elif int(msg.run_id) == run_id or (earlier is not None and int(msg.run_id) == earlier[0]
                                                and int(msg.step) < earlier[1]):
                states.append(msg)
                raw.append(bytes(data))
            else:
                other += 1
    order = sorted(range(len(states)), key=lambda i: int(states[i].step))
    keep, seen = [], set()
    last_step = until / dt + 1e-6
    for i in order:  # a lockstep re-offer sends a state twice: once each
        if int(states[i].step) not in seen and int(states[i].step) <= last_step:
            seen.add(int(states[i].step))
            keep.append(i)
    time = np.array([int(states[i].step) * dt for i in keep])
    fields = {name: np.array([float(getattr(states[i], name, np.nan)) for i in keep]) for name in FIELD_UNITS}
    steps = [int(states[i].step) for i in keep]
    first = steps[0] if first_step is None or not steps else min(first_step, steps[0])
    missing = (steps[-1] - first) // publish_every + 1 - len(steps) if steps else 0
    return BagRun(Run(time=time, fields=fields, diverged=diverged), [raw[i] for i in keep], state_topic, other, missing)
