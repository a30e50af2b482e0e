"""The parameters of gear_dynamics (declared with their descriptions and ranges, config/nodes.yaml)."""

from __future__ import annotations

from ...core.parameters import Spec
from ..interfaces import GEAR_DT_PARAMETER
from ..state_fields import STATE_DOUBLES
from .sensor_model import field_values

SPECS = (
    Spec("config_file", "", "gear/runway parameter YAML; empty: the shipped baseline.yaml"),
    Spec("torsion", "linear", "strut torsion law", choices=("linear", "free-play")),
    Spec("wheels", "dual", "wheel configuration", choices=("dual", "single")),
    Spec(GEAR_DT_PARAMETER, 0.001, "fixed physics step", "s", 1e-5, 0.01),
    Spec("integrator", "exact", "stepper: exact (the exact response to the inputs held over each step, "
         "core/exact_stepper.py) or newmark (the paper's Newmark-beta, second order in dt)",
         choices=("exact", "newmark")),
    # 1: a state every step (1 kHz at dt 1 ms). The torsion mode's response peaks at 74-79 Hz (90-150 km/h):
    # a state every 10 steps (100 Hz, the old default) showed it as a false 15-25 Hz peak (no filter is applied
    # before the decimation: a larger publish_every aliases what lies above half its rate)
    Spec("publish_every", 1, "physics steps per published GearState (no low-pass filter before the decimation: "
         "keep 1 / (dt publish_every) above twice the highest frequency of interest, ~160 Hz)", "steps", 1, 100000),
    Spec("clock_period", 0.01, "fast, lockstep: /clock with a published state once this much sim time has passed "
         "since the last /clock (0: with every state), and whenever the node waits for an excitation; each /clock "
         "costs every use_sim_time node a callback", "s", 0.0, 1.0),
    Spec("clock_mode", "realtime", "time base of the stepping", choices=("realtime", "fast", "lockstep")),
    Spec("controller_in_loop", False, "lockstep: wait for the steering torque answering each published state"),
    Spec("wait_for_controller", False, "realtime, fast: once a steering torque publisher is there, publish state 0 "
         "and hold at t = 0 until the first torque arrives (no step runs uncontrolled)"),
    Spec("min_subscribers", 0, "step 0 waits until /gear/state has this many reliable subscribers (every clock mode)",
         "-", 0, 100),
    Spec("initial_yaw_angle", 0.0, "yaw angle theta at t = 0 (a disturbance to start from)", "rad", -0.5, 0.5),
    Spec("realtime_priority", 50, "realtime: SCHED_FIFO priority of the pacing thread (needs CAP_SYS_NICE or "
         "RLIMIT_RTPRIO; refused, or if the pacer cannot keep up: realtime_slice; 0: ordinary scheduling)",
         "-", 0, 98),
    Spec("realtime_slice", 1e-4, "realtime, when not SCHED_FIFO: scheduler slice asked for the pacing thread "
         "(Linux >= 6.12 EEVDF, no privilege needed; a short slice lets it preempt on wake-up; 0: the kernel "
         "default)", "s", 0.0, 0.1),
    Spec("steering_timeout", 0.1, "a steering torque older than this falls back to 0 (0: never)", "s",
         0.0, 60.0, read_only=False),
    Spec("max_steering_torque", 5000.0, "largest |steering torque| accepted", "N m", 0.0, 1e6,
         read_only=False),
    Spec("torque_stamp_tolerance", 0.05, "realtime, fast: a steering torque stamped later than now plus this is "
         "refused (clock offset allowed between controller and gear)", "s", 0.0, 10.0, read_only=False),
    Spec("excitation_timeout", 1.0, "realtime, fast: no valid excitation for this long is a loss, WARN, and "
         "excitation_loss applies (0: never)", "s", 0.0, 3600.0, read_only=False),
    Spec("excitation_loss", "hold", "realtime, fast: on a lost excitation hold the last one, zero its roll "
         "moment and vertical force (speed kept), or stop stepping until it is back",
         choices=("hold", "zero", "stop"), read_only=False),
    Spec("torque_limit_mode", "reject", "a steering torque with |T| > max_steering_torque is refused (the last "
         "valid one held) or saturated to +/- max_steering_torque, as a real actuator clips",
         choices=("reject", "saturate"), read_only=False),
    Spec("actuator_delay", 0.0, "steering actuator: transport delay of the command (whole steps)", "s", 0.0, 1.0),
    Spec("actuator_bandwidth", 0.0, "steering actuator: first-order lag bandwidth (0: none)", "Hz", 0.0, 1e4),
    Spec("torque_rate_limit", 0.0, "steering actuator: largest |dT/dt| (0: none)", "N m/s", 0.0, 1e9),
    Spec("sensor_noise", "", "sensor model on /gear/state: 'field=sigma, ...' Gaussian noise per GearState float64 "
         "field, in the field's unit (empty: none); the true state then on /gear/state_true"),
    Spec("sensor_quantisation", "", "sensor model: 'field=step, ...' rounding per GearState float64 field "
         "(empty: none)"),
    Spec("sensor_delay", 0.0, "sensor model: the published values are this old (whole publication periods)",
         "s", 0.0, 1.0),
    Spec("sensor_seed", 1, "sensor model: seed of the noise (with run_id: every run repeatable)", "-", 0, 2**31 - 1),
    Spec("stall_timeout", 2.0, "lockstep: a wait for one input longer than this is a stall, WARN on /diagnostics",
         "s", 0.1, 3600.0, read_only=False),
    Spec("stall_error_timeout", 10.0, "lockstep: a stall longer than this is an ERROR on /diagnostics "
         "(at least stall_timeout)", "s", 0.1, 3600.0, read_only=False),
)


def stall_refusal(values: dict) -> str | None:
    """The checks across parameters (declare's extra_check): the ERROR comes after the WARN; the
    sensor model's field lists name GearState float64 fields with non-negative values."""
    if values["stall_error_timeout"] < values["stall_timeout"]:
        return (f"stall_error_timeout = {values['stall_error_timeout']!r} s is below stall_timeout = "
                f"{values['stall_timeout']!r} s (the ERROR comes after the WARN)")
    try:
        sensor_fields(values)
    except ValueError as exc:
        return str(exc)
    return None


def sensor_fields(values: dict) -> tuple[dict[str, float], dict[str, float]]:
    """(noise sigma, quantisation step) per field from sensor_noise and sensor_quantisation."""
    return (field_values(values["sensor_noise"], STATE_DOUBLES, "sensor_noise", "sigma in the field's unit"),
            field_values(values["sensor_quantisation"], STATE_DOUBLES, "sensor_quantisation",
                         "step in the field's unit"))
