"""The disturbance of a scenario: ``~/reset_to`` with its states added to the state at ``at``
(``faults.initial_disturbance``; at t = 0 the run starts from them: a θ kick at rest).

At t = 0 the request goes out once the first run has published a state after step 0; at a later
``at`` (lockstep), once it has published one after that step, whose true state (``/gear/state_true``
with a sensor model on) is kept: the new run starts there, at that step, from that state plus
the disturbance, so the evaluated run is the first run up to the kick and the new one from it.
Why after that step: the gear has then taken the controller's answer to the state of the kick's
step, and a controller's answers arrive in the order it sent them, so no answer of the first run
can be taken for one of the new run (stamped alike). The evaluated run is the one the reply names
(``run_id``); a state of a newer run than the one the request went out in names it too: the
reply itself can be lost (a service response goes out before the server has matched the
client's response reader, which a busy machine delays), the states cannot (reliable, recorded).
"""

from __future__ import annotations

import math

from ..nodes.interfaces import STATE_TOPIC, TRUE_STATE_TOPIC
from ..scenario.schema import Scenario

RESET_SERVICE = "/gear_dynamics/reset_to"
SENSOR_PARAMETERS = ("sensor_noise", "sensor_quantisation", "sensor_delay")


class Disturbance:
    def __init__(self, node, s: Scenario) -> None:  # type: ignore[no-untyped-def]
        from nlg_msgs.msg import GearState
        from nlg_msgs.srv import ResetTo
        from rclpy.qos import QoSProfile

        from ..nodes.gear.polled_intake import PolledSubscription
        from ..nodes.gear.reset_request import RESET_TO_STATE

        self.s, self.fields, self._request_type, self._state_type = s, RESET_TO_STATE, ResetTo.Request, GearState
        self.at_step = round(s.disturbance_at / s.dt)
        self.client = node.create_client(ResetTo, RESET_SERVICE)
        sensed = any(s.gear_parameters.get(k) for k in SENSOR_PARAMETERS)
        self._states = PolledSubscription(node, GearState, TRUE_STATE_TOPIC if sensed else STATE_TOPIC,
                                          QoSProfile(depth=1000)) if self.at_step else None
        self.base = None if self.at_step else GearState()  # the state the disturbance is added to (rest at 0)
        self.future = None
        self.run_id: int | None = None  # the evaluated run's; -1: refused
        self.refused = ""
        self.run_before: int | None = None  # the run_id of the states when the request went out

    def _capture(self, run_id: int) -> None:
        from rclpy.serialization import deserialize_message

        from ..nodes.wire import parse_state_progress

        for data in self._states.take(raw=True) if self._states is not None else ():
            if self.base is not None:
                continue  # drained: the queue is not needed any more
            progress = parse_state_progress(bytes(data))
            msg = deserialize_message(bytes(data), self._state_type) if progress is None else None
            run, step = (progress.run_id, progress.step) if progress is not None else (msg.run_id, msg.step)
            if run == run_id and step == self.at_step:
                self.base = msg or deserialize_message(bytes(data), self._state_type)

    def advance(self, last) -> int:  # type: ignore[no-untyped-def]
        """Call once ready; the run id the reply names once there (-1 before, and when refused)."""
        if self.future is None and last is not None:
            self._capture(int(last.run_id))
            if last.step > self.at_step and self.base is None:
                self.refused = f"the state of step {self.at_step} (the kick's) was not received"
                self.run_id = -1
            elif last.step > self.at_step and self.client.service_is_ready():
                self.future = self.client.call_async(self._request())
                self.run_before = int(last.run_id)
        if self.future is not None and not self.future.done() and last is not None and self.run_before is not None \
                and int(last.run_id) > self.run_before:
            self.run_id = int(last.run_id)
        elif self.future is not None and self.future.done():
            reply = self.future.result()
            if reply.success:
                self.run_id = int(reply.run_id)
            else:
                self.refused = reply.message
                self.run_id = -1
        return -1 if self.run_id is None else self.run_id

    def _request(self):  # type: ignore[no-untyped-def]
        return self._request_type(**{k: float(getattr(self.base, k)) + float(self.s.disturbance.get(k, 0.0))
                                     for k in self.fields}, start_time=self.at_step * self.s.dt, distance=math.nan)

    @property
    def earlier(self) -> tuple[int, int] | None:
        """(run_id, step): the first run's states before that step belong to the evaluated run (a later kick)."""
        return (self.run_before, self.at_step) if self.at_step and self.run_before is not None else None

    def close(self) -> None:
        if self._states is not None:
            self._states.destroy()
