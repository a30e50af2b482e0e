"""runway node: one seeded runway realisation sampled at the distance travelled (Eqs. 1-6).

Publishes ``nlg_msgs/RunwayExcitation`` on /runway/excitation, stamped with the sample's time.
Streaming (realtime, fast): integrates the distance from the speed command and samples at
``rate`` (realtime: every sample of a fixed grid, the late ones made up, sample_grid.py; on
/clock in fast mode). Lockstep: reads the ramp from speed_ramp's parameters and dt
from gear_dynamics', and publishes the samples t_j = j dt ahead of /clock, exactly as
core.scenario computes them. Details and QoS: docs/nodes.md ("runway", "The runway in lockstep").
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import replace

import numpy as np
from nlg_msgs.msg import GearState, RunStart, RunwayExcitation, SpeedCommand
from rcl_interfaces.srv import GetParameters
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import parameter_value_to_python
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock as ClockMsg

from ..core.parameters import Spec
from ..core.runway import (
    RUNWAY_CLASS_NAMES,
    TRACK_CORRELATIONS,
    RunwayProfile,
    SpeedRamp,
    excitation,
    psd_for_class,
)
from ..core.runway_source import runway_from_source
from ..core.sampled_track import EXTENSIONS
from ..core.speed_profile import SpeedProfile
from ..core.vertical_path import VERTICAL_MODELS, TyreSpringPath
from ..stamps import set_stamp, stamp_ns, to_ns, to_seconds
from .entry_point import run
from .interfaces import (
    CLOCK_TOPIC,
    DEPTH,
    EXCITATION_TOPIC,
    GEAR_DT_PARAMETER,
    GEAR_NODE,
    RAMP_PARAMETERS,
    RUN_START_TOPIC,
    RUNWAY_NODE,
    SEGMENTS_PARAMETER,
    SPEED_COMMAND_TOPIC,
    SPEED_PARAMETERS,
    SPEED_RAMP_NODE,
    STATE_TOPIC,
    STREAM_DEPTH,
    describe_schedule,
    lockstep_qos,
    run_start_qos,
    speed_schedule_from_parameters,
)
from .ros_params import StartupError, declare, help_text, load_parameter_set
from .runway_lookahead import CHUNK, Lookahead
from .sample_grid import SampleGrid
from .wire import ExcitationWire, StateProgress, parse_state_progress, state_progress_parser_agrees_with_rclpy

NAME = RUNWAY_NODE
SETUP_RETRY = 1.0  # s: lockstep, a GetParameters request unanswered this long is sent again
# realtime, fast: the gear's distance is taken over when it differs from the runway's by more than
# this (m) plus FOLLOW_LAG (s) of travel: more than the few ms by which a state lags the excitation
FOLLOW_MARGIN, FOLLOW_LAG = 0.5, 0.25
SPECS = (
    Spec("runway", "smooth-correlated", f"a runway class ({', '.join(RUNWAY_CLASS_NAMES)}) or a profile file "
         "(CSV distance_m,left_m,right_m or ERD: config/runways/README.md)"),
    Spec("seed", 1, "class: seed of the runway realisation (same seed, same runway)", "-", 0, 2**31 - 1),
    Spec("tracks", "independent", "class: the two wheel tracks independent (the paper) or of one isotropic "
         "surface (docs/runway.md)", choices=TRACK_CORRELATIONS),
    Spec("units", "", "file: units of unit-less CSV columns (empty: the columns name them)", choices=("", "m", "ft")),
    Spec("extension", "none", "file: past its end none (a run longer than the file is refused at start), "
         "loop or mirror", choices=EXTENSIONS),
    Spec("config_file", "", "parameter YAML (S_y, omega_o, N_ng, K_alpha, N, vertical); empty: shipped baseline.yaml"),
    Spec("vertical_model", "", "vertical path of vertical_force: rigid-eq4 (Eq. 4) or tyre-spring (lift-off, "
         "N' >= 0; wheel_unloaded then flags a tyre off the ground); empty: the config file's",
         choices=("", *VERTICAL_MODELS)),
    Spec("rate", 500.0, "rate of the excitation samples (realtime, fast)", "Hz", 1.0, 5000.0),
    Spec("max_speed", 150.0, "largest speed command accepted", "m/s", 0.0, 1000.0, read_only=False),
    Spec("clock_mode", "realtime", "streaming (realtime, fast) or ahead of /clock (lockstep)",
         choices=("realtime", "fast", "lockstep")),
    Spec("lookahead", 50, "lockstep: samples published ahead of /clock", "samples", 1, 500),
    Spec("ramp_node", SPEED_RAMP_NODE, "lockstep: node whose ramp parameters define the speed"),
    Spec("gear_node", GEAR_NODE, "lockstep: node whose dt is the sample spacing"),
)


class RunwayNode(Node):
    def __init__(self) -> None:
        super().__init__(NAME)
        self.params = declare(self, SPECS)
        pset = load_parameter_set(self.params["config_file"])
        self.gear, r = pset.gear, pset.runway
        p = self.params
        try:  # the same source and arguments as `nlg-analyze simulate --runway`: the same profile
            runway = runway_from_source(p["runway"], r.omega_o, r.S_y, p["seed"], tracks=p["tracks"],
                                        units=p["units"] or None, extension=p["extension"])
        except (OSError, ValueError) as exc:
            raise StartupError(f"parameter runway {p['runway']!r}: {exc}") from None
        # "none": a flat runway (zero excitation), as before
        self.runway = runway if runway is not None else RunwayProfile.from_seed(psd_for_class("none", r.omega_o),
                                                                                r.S_y, p["seed"])
        self._past_end = False  # a measured profile without extension: the run went past its end
        self.nose_load = r.N_ng
        # the vertical path: tyre-spring replaces Eq. 4's vertical_force by the tyres' (core/vertical_path.py), fed
        # every sample once in time order (a run that starts over starts it over, at rest on its first sample)
        vertical = pset.vertical if not p["vertical_model"] else replace(pset.vertical, vertical_model=p["vertical_model"])
        try:
            self._tyres = TyreSpringPath(vertical) if vertical.vertical_model == "tyre-spring" else None
        except ValueError as exc:
            raise StartupError(f"parameter vertical_model 'tyre-spring': {exc}") from None
        self._vertical_params = vertical
        self._tyres_next = 0  # lockstep: the next sample index the tyres expect
        self.speed: float | None = None  # latest valid command
        self.acceleration = 0.0
        self.rejected = 0
        self._last_time: int | None = None  # ns of the previous sample
        self._last_speed = 0.0
        self.distance = 0.0
        self.lockstep = self.params["clock_mode"] == "lockstep"
        self._pub = self.create_publisher(RunwayExcitation, EXCITATION_TOPIC,
                                          lockstep_qos() if self.lockstep else STREAM_DEPTH)
        if self.lockstep:
            self.ramp: SpeedRamp | SpeedProfile | None = None
            self.dt: float | None = None
            self.dt_ns = 0
            self._clock_ns = 0  # last /clock seen (before the set-up too)
            self._plan: Lookahead | None = None  # which samples go out when (runway_lookahead.py), once dt is known
            self._chunks: dict[int, list[tuple]] = {}  # the evaluated chunks ahead of /clock, by first index
            self._pending: dict[str, object] = {}
            self._wire: ExcitationWire | None = ExcitationWire()  # header.frame_id "", as the typed message
            if not self._wire.agrees_with_rclpy():
                self._wire = None
                self.get_logger().warning("RunwayExcitation CDR packing disagrees with rclpy here: publishing typed messages")
            self._asked: dict[str, float] = {}  # monotonic s of each request
            self._param_clients = {
                "ramp": self.create_client(GetParameters, f"/{self.params['ramp_node'].lstrip('/')}/get_parameters"),
                "dt": self.create_client(GetParameters, f"/{self.params['gear_node'].lstrip('/')}/get_parameters"),
            }
            self.create_subscription(ClockMsg, CLOCK_TOPIC, self._on_clock, DEPTH)
            # the gear's run starts (runway_lookahead.py: what /clock alone cannot tell); created after the
            # /clock subscription, so that of the two ready at once /clock is taken first (it was sent first)
            self._run_start: tuple[int, int] | None = None  # (run_id, start ns) read before the set-up
            self.create_subscription(RunStart, RUN_START_TOPIC, self._on_run_start, run_start_qos())
            self._setup_timer = self.create_timer(0.05, self._setup, clock=Clock(clock_type=ClockType.STEADY_TIME))
            self.get_logger().info(
                f"runway {self.describe()}, lockstep: reading the ramp "
                f"from /{self.params['ramp_node']} and dt from /{self.params['gear_node']}")
            return
        self.create_subscription(SpeedCommand, SPEED_COMMAND_TOPIC, self._on_speed, DEPTH)
        # the gear's run and distance: a runway (re)started mid-run continues where the gear is, and a
        # ~/reset_to with a distance moves it there (docs/nodes.md, "Restarts"); raw and best effort:
        # only run_id and distance are read, and a lost state is no loss
        self._gear_run: int | None = None
        # read from the bytes only where that reading agrees with rclpy's (checked once, as the gear
        # checks its writer); otherwise each state is deserialised
        self._raw_state = state_progress_parser_agrees_with_rclpy()
        self.distance_takeovers = 0
        self.create_subscription(GearState, STATE_TOPIC, self._on_gear_state,
                                 QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT), raw=True)
        if self.get_parameter("use_sim_time").value:
            # fast mode: sim time only moves when the gear node steps, and a timer on a clock that
            # stands still never fires: the samples follow /clock (one per 1/rate of sim time, from t = 0)
            self._period_ns = int(round(1e9 / self.params["rate"]))
            self.create_subscription(ClockMsg, CLOCK_TOPIC, self._on_sim_clock, DEPTH)
        else:  # realtime: every sample of a fixed grid, the late ones made up (sample_grid.py)
            self._grid = SampleGrid(int(round(1e9 / self.params["rate"])))
            self._skipped_said = 0
            self.create_timer(1.0 / self.params["rate"], self._on_timer)
        self.get_logger().info(f"runway {self.describe()}, {self.params['rate']:g} Hz")

    def describe(self) -> str:
        p, length = self.params, self.runway.length
        if math.isinf(length):
            return f"{p['runway']!r}, seed {p['seed']}, {p['tracks']} tracks"
        return f"{p['runway']!r} ({length:g} m, past its end: {p['extension']})"

    def _beyond_end(self, distance: float) -> bool:
        """A measured profile without extension ends: no excitation is made up past it (said once;
        the gear's excitation_timeout then applies)."""
        if distance <= self.runway.length:
            return False
        if not self._past_end:
            self._past_end = True
            self.get_logger().error(f"the run reached x = {distance:.1f} m, past the end of the runway profile "
                                    f"{self.params['runway']!r} ({self.runway.length:g} m): no excitation is "
                                    "published past it (a longer file, or extension loop/mirror)")
        return True

    # --- streaming (realtime, fast) ------------------------------------------------------
    def _on_speed(self, msg: SpeedCommand) -> None:
        v, a = msg.speed, msg.acceleration
        if not (math.isfinite(v) and 0.0 <= v <= self.params["max_speed"] and math.isfinite(a)):
            self.rejected += 1
            self.get_logger().warning(
                f"speed command rejected (speed {v!r} m/s must be finite in [0, {self.params['max_speed']:g}], "
                f"acceleration {a!r} m/s^2 finite); keeping the last valid one ({self.rejected} rejected)",
                throttle_duration_sec=1.0)
            return
        self.speed, self.acceleration = float(v), float(a)

    def _on_gear_state(self, data: bytes) -> None:
        progress = parse_state_progress(data) if self._raw_state else None
        if progress is None:
            msg = deserialize_message(data, GearState)
            progress = StateProgress(msg.run_id, msg.step, msg.speed, msg.distance)
        new_run = self._gear_run is not None and progress.run_id != self._gear_run
        self._gear_run = progress.run_id
        margin = FOLLOW_MARGIN + FOLLOW_LAG * (self.speed or 0.0)
        # the gear further on than the runway (a state lags the runway's excitation by a few ms, so
        # this runway was restarted; the gear refuses excitations behind it): continue from there;
        # a new run: its start distance (~/reset_to's, 0 after a fast ~/reset, or the runway's own)
        if progress.distance > self.distance + margin or (new_run and abs(progress.distance - self.distance) > margin):
            self.get_logger().info(f"distance {self.distance:.3f} m -> {progress.distance:.3f} m: the gear's, "
                                   f"run {progress.run_id}, step {progress.step}")
            self.distance = progress.distance
            self.distance_takeovers += 1

    def _on_sim_clock(self, msg: ClockMsg) -> None:
        ns = stamp_ns(msg.clock)
        if self._last_time is not None and ns < self._last_time:  # the gear's run starts over: from its
            self._last_time = None  # distance, which its next state says (_on_gear_state)
        # t = 0 repeats until the gear node starts: answer each (the first may precede the match)
        if self._last_time is None or ns == 0 or ns - self._last_time >= self._period_ns:
            self._publish_stream([ns])

    def _on_timer(self) -> None:
        self._publish_stream(self._grid.due(self.get_clock().now().nanoseconds))
        if self._grid.skipped > self._skipped_said:
            self._skipped_said = self._grid.skipped
            self.get_logger().warning(f"{self._grid.skipped} samples skipped so far: the runway got no CPU for "
                                      "more than 0.1 s (those are not made up)", throttle_duration_sec=1.0)

    def _publish_stream(self, stamps: list[int]) -> None:
        """The samples at the given times [ns] (increasing), evaluated in one vectorised call: a burst
        of late samples costs little more than one (the sum of cosines dominates a sample's cost)."""
        if self.speed is None or not stamps:
            return
        distances = []
        for ns in stamps:
            if self._last_time is not None:
                self.distance += 0.5 * (self._last_speed + self.speed) * to_seconds(ns - self._last_time)
            self._last_time, self._last_speed = ns, self.speed
            if self._beyond_end(self.distance):
                break
            distances.append(self.distance)
        if not distances:
            return
        stamps = stamps[: len(distances)]
        e = excitation(self.runway, np.array(distances), self.speed, self.acceleration,
                       roll_stiffness=self.gear.K_alpha, static_load=self.gear.N, nose_load=self.nose_load)
        unloaded, force = e.wheel_unloaded, e.vertical_force
        if self._tyres is not None:
            times = np.array([to_seconds(ns) for ns in stamps])
            if self._tyres.time is not None and not times[0] > self._tyres.time:  # the clock started over (fast: a reset)
                self._tyres = TyreSpringPath(self._vertical_params)
            tyres = self._tyres.advance(times, e.left_elevation, e.right_elevation)
            unloaded, force = tyres.lift_off, tyres.vertical_force
        msg = RunwayExcitation()
        msg.speed, msg.acceleration = self.speed, self.acceleration
        for j, ns in enumerate(stamps):
            set_stamp(msg.header.stamp, ns)
            msg.wheel_unloaded = bool(unloaded[j])
            msg.distance = distances[j]
            msg.left_elevation = float(e.left_elevation[j])
            msg.right_elevation = float(e.right_elevation[j])
            msg.roll_excitation_angle = float(e.roll_excitation_angle[j])
            msg.roll_moment = float(e.roll_moment[j])
            msg.vertical_force = float(force[j])
            self._pub.publish(msg)  # serialised at once: the one message is reused

    # --- lockstep ---------------------------------------------------------------------------
    def _setup(self) -> None:
        """Fetch the ramp and dt (once), then start publishing ahead."""
        names = {"ramp": list(SPEED_PARAMETERS), "dt": [GEAR_DT_PARAMETER]}
        for key, client in self._param_clients.items():
            pending, now = self._pending.get(key), time.monotonic()
            # asked again when unanswered after SETUP_RETRY: a reply can be lost (sent before the
            # server matched this client's response reader: "failed to send response", a busy machine)
            if pending is not None and (pending.done() or now - self._asked[key] < SETUP_RETRY):
                continue
            if not client.service_is_ready():
                continue
            self._asked[key] = now
            self._pending[key] = client.call_async(GetParameters.Request(names=names[key]))
        futures = [self._pending.get(k) for k in self._param_clients]
        if not all(f is not None and f.done() for f in futures):  # type: ignore[union-attr]
            return
        self._setup_timer.cancel()
        ramp_values = [parameter_value_to_python(v) for v in self._pending["ramp"].result().values]  # type: ignore[union-attr]
        (dt,) = [parameter_value_to_python(v) for v in self._pending["dt"].result().values]  # type: ignore[union-attr]
        try:
            # the ramp's numbers as floats; segments: a string, None from a speed_ramp without it
            values = dict(zip(RAMP_PARAMETERS, (float(v) for v in ramp_values[:len(RAMP_PARAMETERS)])))
            values[SEGMENTS_PARAMETER] = ramp_values[len(RAMP_PARAMETERS)] or ""
            self.ramp = speed_schedule_from_parameters(values)
        except (TypeError, ValueError) as exc:
            self.get_logger().error(f"ramp parameters {ramp_values} of /{self.params['ramp_node']} unusable: {exc}")
            return
        self.dt = float(dt)
        self.dt_ns = to_ns(self.dt)
        self._plan = Lookahead(self.dt_ns, int(self.params["lookahead"]))
        self._plan.clock_ns = self._clock_ns
        if self._run_start is not None:
            self._plan.on_run_start(*self._run_start)  # nothing published yet: nothing to forget
        self.get_logger().info(
            f"lockstep: {describe_schedule(self.ramp)}, samples every dt = {self.dt:g} s, {self.params['lookahead']} ahead")
        self._publish_ahead()

    def _on_clock(self, msg: ClockMsg) -> None:
        """/clock read by runway_lookahead's rules: a new run of the gear evaluates its samples again (the
        tyre path started over at rest on its start step, _tyre_samples), a re-offer publishes them again."""
        self._clock_ns = ns = stamp_ns(msg.clock)
        if self._plan is not None:  # else not set up yet: nothing published
            self._follow(*self._plan.on_clock(ns))

    def _on_run_start(self, msg: RunStart) -> None:
        """A run of the gear starts (runway_lookahead.py: applied at its /clock, or at once if that came first)."""
        run_id, start_ns = int(msg.run_id), stamp_ns(msg.header.stamp)
        if self._plan is None:
            self._run_start = (run_id, start_ns)
            return
        self.get_logger().info(f"the gear's run {run_id} starts at t = {to_seconds(start_ns):g} s")
        self._follow(*self._plan.on_run_start(run_id, start_ns))

    def _follow(self, new_run: bool, forgotten: list[int]) -> None:
        """What the plan read: a new run evaluates every sample again, a tyre path included; then the chunks due."""
        if new_run:
            self._chunks.clear()
            self._tyres = None
        for start in forgotten:
            self._chunks.pop(start, None)
        self._publish_ahead()

    def _publish_ahead(self) -> None:
        """The chunks due (runway_lookahead.py: up to ``lookahead`` ahead of /clock once half of it is used),
        each published from one reused message (publish serialises it at once)."""
        if self.ramp is None or self._plan is None:
            return
        for due in self._plan.due():
            self._publish_samples(np.arange(due.start, due.start + CHUNK), skip_before=due.skip_before)

    def _publish_samples(self, index: np.ndarray, skip_before: int) -> None:
        """Evaluate the samples index (one chunk), unless published already (then the same values
        again: a tyre path is not started over by a re-offer), and publish those from skip_before on."""
        rows = self._chunks.get(int(index[0]))
        if rows is None:
            rows = self._chunks[int(index[0])] = self._chunk_rows(index, skip_before)
        publish, dt_ns, wire = self._pub.publish, self.dt_ns, self._wire
        if wire is not None:  # a sample a step: as CDR bytes, not a typed message filled and converted
            for j, *values in rows:
                if j >= skip_before:
                    publish(wire.pack(j * dt_ns, *values))
            return
        msg = RunwayExcitation()
        stamp = msg.header.stamp
        for j, unloaded, v, a, x, left, right, angle, moment, force in rows:
            if j < skip_before:
                continue
            set_stamp(stamp, j * dt_ns)
            msg.wheel_unloaded = unloaded
            msg.speed, msg.acceleration, msg.distance = v, a, x
            msg.left_elevation, msg.right_elevation, msg.roll_excitation_angle = left, right, angle
            msg.roll_moment, msg.vertical_force = moment, force
            publish(msg)

    def _chunk_rows(self, index: np.ndarray, skip_before: int) -> list[tuple]:
        """The samples of one chunk, a tuple of the message's values each (none past a profile's end); a tyre
        path that starts over starts on skip_before (_tyre_samples)."""
        t = index * self.dt  # as core.scenario: k * dt
        speed, acceleration = self.ramp.speed(t), self.ramp.acceleration(t)
        distance = self.ramp.distance(t)
        if self._beyond_end(float(distance[-1])):  # the chunk's samples within the profile, then none
            keep = distance <= self.runway.length
            if not keep.any():
                return []
            index, t, speed, acceleration, distance = (a[keep] for a in (index, t, speed, acceleration, distance))
        if np.any(speed > self.params["max_speed"]):
            self.get_logger().warning(f"ramp speed above max_speed {self.params['max_speed']:g} m/s",
                                      throttle_duration_sec=5.0)
        e = excitation(self.runway, distance, speed, acceleration, roll_stiffness=self.gear.K_alpha,
                       static_load=self.gear.N, nose_load=self.nose_load)
        unloaded, force = e.wheel_unloaded, e.vertical_force
        if self._vertical_params.vertical_model == "tyre-spring":
            unloaded, force = self._tyre_samples(index, t, e.left_elevation, e.right_elevation, skip_before)
        return list(zip(index.tolist(), np.asarray(unloaded, dtype=bool).tolist(), speed.tolist(),
                        acceleration.tolist(), distance.tolist(), *(np.asarray(a, dtype=float).tolist() for a in (
                            e.left_elevation, e.right_elevation, e.roll_excitation_angle, e.roll_moment, force))))

    def _tyre_samples(self, index: np.ndarray, t: np.ndarray, left: np.ndarray, right: np.ndarray,
                      skip_before: int) -> tuple[np.ndarray, np.ndarray]:
        """(lift-off, F_zex) of the tyre-spring path at one chunk's samples: each sample fed once, in order, as
        core.scenario does over the same samples. A run that starts over (~/reset, ~/reset_to, a runway started
        mid-run) starts the path at rest on its first sample, skip_before, as core.scenario does at start_time
        (not on the chunk's first sample: those before skip_before are not published, and a path started there
        differs from the offline run by its transient)."""
        fed = np.ones(index.size, dtype=bool)
        if self._tyres is None or int(index[0]) != self._tyres_next:
            self._tyres = TyreSpringPath(self._vertical_params)
            fed = index >= skip_before
        self._tyres_next = int(index[-1]) + 1
        unloaded, force = np.zeros(index.size, dtype=bool), np.zeros(index.size)
        tyres = self._tyres.advance(t[fed], left[fed], right[fed])
        unloaded[fed], force[fed] = tyres.lift_off, tyres.vertical_force
        return unloaded, force


def main(args: list[str] | None = None) -> int:
    summary = __doc__.strip().splitlines()[0]
    return run(NAME, RunwayNode, help_text(NAME, summary, SPECS), args)


if __name__ == "__main__":
    sys.exit(main())
