"""The start of the evaluated run and the disturbance of a scenario: ``~/reset_to`` with its
states added to the state at ``at`` (``faults.initial_disturbance``; at t = 0 the run starts from
them: a θ kick at rest).

In lockstep the evaluated run is never the first one: the gear starts once its subscribers are
in the graph, which is before DDS has matched them, and the recorder can miss the first states
(seen: 22 of them). So the runner resets the gear (``~/reset``, or ``~/reset_to`` with a
disturbance at t = 0) once the recorder has reported a state of the first run: every state of
the next run reaches it (reliable, a deep queue). In realtime and fast, where a reset would
shift the run against the wall clock or the runway's own distance, only a disturbance resets.

The request goes out once the run before has published a state after step 0; at a later ``at``
(lockstep), once the run started so has published one after that step, whose true state
(``/gear/state_true`` with a sensor model on) is kept: the new run starts there, at that step,
from that state plus the disturbance, so the evaluated run is that run up to the kick and the
new one from it.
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
PLAIN_RESET_SERVICE = "/gear_dynamics/reset"
SENSOR_PARAMETERS = ("sensor_noise", "sensor_quantisation", "sensor_delay")
#: the states kept for the kick's until taken: a lockstep gear does not wait for this reader, and
#: on a loaded machine the runner's loop can stall for seconds (a few kHz of ~200-byte states)
STATES_DEPTH = 20000


def needed(s: Scenario) -> bool:
    """Whether the evaluated run is started by a reset (module docstring)."""
    return bool(s.disturbance) or s.clock_mode == "lockstep"


class Disturbance:
    def __init__(self, node, s: Scenario) -> None:  # type: ignore[no-untyped-def]
        from nlg_msgs.msg import GearState
        from nlg_msgs.srv import ResetTo
        from rclpy.qos import QoSProfile
        from std_srvs.srv import Trigger

        from ..nodes.gear.polled_intake import PolledSubscription
        from ..nodes.gear.reset_request import RESET_TO_STATE

        self._start(s, RESET_TO_STATE, GearState)
        self._request_type = ResetTo.Request
        self.client = node.create_client(ResetTo, RESET_SERVICE)
        # the run before the evaluated one (or before the kick's): a plain ~/reset, the node's own start state
        plain = s.clock_mode == "lockstep" and (not s.disturbance or self.at_step > 0)
        self._first = (node.create_client(Trigger, PLAIN_RESET_SERVICE), Trigger.Request()) if plain else None
        sensed = any(s.gear_parameters.get(k) for k in SENSOR_PARAMETERS)
        self._states = PolledSubscription(node, GearState, TRUE_STATE_TOPIC if sensed else STATE_TOPIC,
                                          QoSProfile(depth=STATES_DEPTH)) if self.at_step else None

    def _start(self, s: Scenario, fields: tuple[str, ...], state_type: type) -> None:
        """The request's state before any state came (no ROS: the unit tests start here)."""
        self.s, self.fields, self._state_type = s, fields, state_type
        self.at_step = round(s.disturbance_at / s.dt)
        self.base = None if self.at_step else state_type()  # the state the disturbance is added to (rest at 0)
        self.future = None
        self.run_id: int | None = None  # the evaluated run's; -1: refused
        self.refused = ""
        self.run_before: int | None = None  # the run_id of the states when the request went out
        self.kicked_run: int | None = None  # a kick after t = 0: the run it was added to
        self._passed = False  # a state of the kicked run after the kick's step has come on self._states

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
            elif run == run_id and step > self.at_step:
                self._passed = True  # one writer's states arrive in order: the kick's is lost if not in by now

    def advance(self, last, recorder_states: int) -> int:  # type: ignore[no-untyped-def]
        """Call once ready; the run id of the evaluated run once known (-1 before, and when refused).
        recorder_states: the recorder's count of states (-1 before its first report)."""
        if self.future is None and last is not None:
            if self._first is not None:  # the plain reset, once the recorder has states
                if last.step > 0 and recorder_states > 0 and self._first[0].service_is_ready():
                    self.future = self._first[0].call_async(self._first[1])
                    self.run_before = int(last.run_id)
                return -1
            ready = last.step > self.at_step and (not self.at_step or int(last.run_id) == self.kicked_run)
            if self.at_step and self.kicked_run is not None:
                self._capture(self.kicked_run)
            if ready and self.base is None:
                # this subscription lags the one `last` comes from (two readers, each in its own
                # time): the kick's state is lost only once this one has a later state of that run
                if self._passed:
                    self.refused = f"the state of step {self.at_step} (the kick's) was not received"
                    self.run_id = -1
            elif ready and (recorder_states > 0 or self.at_step) and self.client.service_is_ready():
                self.future = self.client.call_async(self._request())
                self.run_before = int(last.run_id)
        started = None  # the run the request started: the reply's, or that of a newer state (module docstring)
        if self.future is not None and self.future.done():
            reply = self.future.result()
            if not reply.success:
                self.refused, self.run_id = reply.message, -1
                return -1
            started = int(getattr(reply, "run_id", -1))
        if last is not None and self.run_before is not None and int(last.run_id) > self.run_before:
            started = int(last.run_id) if started is None or started < 0 else started
        if started is None or started < 0:
            return -1 if self.run_id is None else self.run_id
        if self._first is not None and self.at_step:  # the plain reset done: the kick comes on that run
            self._first, self.future, self.kicked_run, self.run_before = None, None, started, None
            return -1
        if self._first is not None:  # the plain reset started the evaluated run
            self._first = None
        self.run_id = started
        return self.run_id

    def _request(self):  # type: ignore[no-untyped-def]
        return self._request_type(**{k: float(getattr(self.base, k)) + float(self.s.disturbance.get(k, 0.0))
                                     for k in self.fields}, start_time=self.at_step * self.s.dt, distance=math.nan)

    @property
    def earlier(self) -> tuple[int, int] | None:
        """(run_id, step): that run's states before that step belong to the evaluated run (a later kick)."""
        return (self.kicked_run, self.at_step) if self.at_step and self.kicked_run is not None else None

    def close(self) -> None:
        if self._states is not None:
            self._states.destroy()
