"""The initial disturbance of a scenario: ``~/reset_to`` with its states at t = 0 (a θ kick).

The request goes out once the first run has published a state after step 0: by then the gear
has taken the controller's answer to state 0 of that run, so no such answer can still be in
flight when the new run publishes its own state 0, stamped 0 as well (a lockstep gear could not
tell the two apart). The evaluated run is the one the reply names (``run_id``); a state of a
newer run than the one the request went out in names it too: the reply itself can be lost (a
service response goes out before the server has matched the client's response reader, which a
busy machine delays), the states cannot (reliable, recorded).
"""

from __future__ import annotations

import math

from ..scenario.schema import Scenario

RESET_SERVICE = "/gear_dynamics/reset_to"


class Disturbance:
    def __init__(self, node, s: Scenario) -> None:  # type: ignore[no-untyped-def]
        from nlg_msgs.srv import ResetTo

        from ..nodes.gear.reset_request import RESET_TO_STATE

        self.request = ResetTo.Request(**{k: float(s.disturbance.get(k, 0.0)) for k in RESET_TO_STATE},
                                       start_time=0.0, distance=math.nan)
        self.client = node.create_client(ResetTo, RESET_SERVICE)
        self.future = None
        self.run_id: int | None = None  # the evaluated run's; -1: refused
        self.refused = ""
        self._run_before: int | None = None  # the run_id of the states when the request went out

    def advance(self, last) -> int:  # type: ignore[no-untyped-def]
        """Call once ready; the run id the reply names once there (-1 before, and when refused)."""
        if self.future is None and last is not None and last.step > 0 and self.client.service_is_ready():
            self.future = self.client.call_async(self.request)
            self._run_before = int(last.run_id)
        if self.future is not None and not self.future.done() and last is not None and self._run_before is not None \
                and int(last.run_id) > self._run_before:
            self.run_id = int(last.run_id)
        elif self.future is not None and self.future.done():
            reply = self.future.result()
            if reply.success:
                self.run_id = int(reply.run_id)
            else:
                self.refused = reply.message
                self.run_id = -1
        return -1 if self.run_id is None else self.run_id
