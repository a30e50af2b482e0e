"""Bags with known values, written with the ``mcap`` + ``mcap_ros2`` writer (no ROS runtime).

``analytic_series`` gives closed-form time histories (a decaying shimmy-like oscillation over a
two-track runway during a speed ramp) in the shape of ``core.scenario`` results, so a test knows
every value it must find again; ``series_from_npz`` reads an ``nlg-analyze simulate --out x.npz``
run instead.  ``write_bag`` writes them as ``nlg_msgs/msg/GearState`` and
``nlg_msgs/msg/RunwayExcitation`` on ``/gear/state`` and ``/runway/excitation`` (one message a
step each) plus ``diagnostic_msgs/msg/DiagnosticArray`` on ``/diagnostics`` at 1 Hz, in a
rosbag2-style directory (``<name>_0.mcap`` + ``metadata.yaml``) or a bare ``.mcap`` file.

Messages are encoded by ``mcap_ros2``'s CDR encoder from the ``ros2msg`` schema text the recorder
writes (``recording.message_definitions``: the ``.msg`` files concatenated as rosbag2 does).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from mcap.writer import CompressionType
from mcap_ros2.writer import Writer

from ..nodes.interfaces import (
    DIAGNOSTICS_TOPIC,
    EXCITATION_TOPIC,
    GEAR_NODE,
    HARDWARE_ID,
    STATE_FRAME_ID,
    STATE_TOPIC,
    status_name,
)
from ..recording.message_definitions import DefinitionSource
from ..stamps import stamp_fields

GEAR_TYPE = "nlg_msgs/msg/GearState"
EXCITATION_TYPE = "nlg_msgs/msg/RunwayExcitation"
DIAG_TYPE = "diagnostic_msgs/msg/DiagnosticArray"
GEAR_TOPIC, DIAG_TOPIC = STATE_TOPIC, DIAGNOSTICS_TOPIC

# GearState field <- series key (scenario.SERIES names); the values a replay must find again.
GEAR_FIELDS = {
    "speed": "speed", "distance": "distance",
    "lateral_deflection": "y", "yaw_angle": "theta", "roll_angle": "alpha",
    "tire_lateral_deflection": "Delta", "tire_twist": "psi",
    "lateral_velocity": "y_dot", "yaw_rate": "theta_dot", "roll_rate": "alpha_dot",
    "lateral_acceleration": "lateral_acceleration", "hub_lateral_acceleration": "hub_lateral_acceleration",
    "torsional_moment": "torsional_moment", "steering_torque": "steering_torque",
    "commanded_steering_torque": "commanded_steering_torque",
    "tire_side_force": "side_force", "vertical_load": "vertical_load",
}
EXCITATION_FIELDS = {
    "speed": "speed", "acceleration": "acceleration", "distance": "distance",
    "left_elevation": "left_elevation", "right_elevation": "right_elevation",
    "roll_excitation_angle": "roll_excitation_angle", "roll_moment": "roll_moment",
    "vertical_force": "vertical_force",
}


def analytic_series(duration: float = 2.0, rate: float = 1000.0) -> dict[str, np.ndarray]:
    """Closed-form histories at ``rate`` Hz for ``duration`` s (n = duration*rate + 1 samples)."""
    t = np.arange(int(round(duration * rate)) + 1) / rate
    speed = 20.0 + 2.0 * t  # m/s, a 2 m/s^2 ramp
    distance = 20.0 * t + t**2
    f, decay = 8.0, 0.4  # Hz, 1/s: a lightly damped shimmy-like mode
    w = 2 * np.pi * f
    env = np.exp(-decay * t)
    y = 2e-3 * env * np.sin(w * t)
    y_dot = 2e-3 * env * (w * np.cos(w * t) - decay * np.sin(w * t))
    y_ddot = 2e-3 * env * ((decay**2 - w**2) * np.sin(w * t) - 2 * decay * w * np.cos(w * t))
    left = 4e-3 * np.sin(2 * np.pi * distance / 7.0) + 1.5e-3 * np.sin(2 * np.pi * distance / 1.3)
    right = 4e-3 * np.sin(2 * np.pi * distance / 7.0 + 0.6) + 1.0e-3 * np.sin(2 * np.pi * distance / 0.9)
    alpha_ex = np.arctan((left - right) / 0.5)
    theta = 0.02 * env * np.sin(w * t - 0.7)
    return {
        "time": t, "speed": speed, "acceleration": np.full_like(t, 2.0), "distance": distance,
        "left_elevation": left, "right_elevation": right, "roll_excitation_angle": alpha_ex,
        "roll_moment": 3.0e5 * alpha_ex, "vertical_force": 800.0 * np.sin(2 * np.pi * distance / 1.3),
        "y": y, "theta": theta, "alpha": 0.004 * env * np.sin(w * t + 0.3),
        "Delta": 4e-3 * env * np.sin(w * t - 1.1), "psi": 0.01 * env * np.sin(w * t - 1.4),
        "y_dot": y_dot, "theta_dot": 0.02 * env * (w * np.cos(w * t - 0.7) - decay * np.sin(w * t - 0.7)),
        "alpha_dot": 0.004 * w * env * np.cos(w * t + 0.3),
        "lateral_acceleration": y_ddot, "hub_lateral_acceleration": 1.3 * y_ddot,
        "torsional_moment": -4.0e4 * theta, "steering_torque": 50.0 * np.sin(2 * np.pi * 0.5 * t),
        "commanded_steering_torque": 55.0 * np.sin(2 * np.pi * 0.5 * t + 0.1),
        "side_force": 9.0e3 * env * np.sin(w * t - 1.1), "vertical_load": 4.0e4 - 800.0 * np.sin(2 * np.pi * distance / 1.3),
        "wheel_unloaded": np.zeros(t.size, dtype=bool),
        "free_play_contact": np.abs(theta) > 0.012,
    }


def series_from_npz(path: Path) -> dict[str, np.ndarray]:
    """An ``nlg-analyze simulate --out run.npz`` result as a series dict for ``write_bag``."""
    with np.load(path) as data:
        series = {k: np.asarray(data[k]) for k in data.files}
    t = series["time"]
    series.setdefault("acceleration", np.gradient(series["speed"], t) if t.size > 1 else np.zeros_like(t))
    series.setdefault("steering_torque", np.zeros_like(t))
    series.setdefault("commanded_steering_torque", series["steering_torque"])
    return series


def write_bag(path: Path, series: dict[str, np.ndarray], *, epoch_ns: int = 0, log_offset_ns: int = 0,
              diagnostics_hz: float = 1.0, diagnostics_stamp_offset_ns: int = 0, compression: str = "zstd",
              bare_mcap: bool = False) -> Path:
    """Write ``series`` as a bag; returns the ``.mcap`` path.

    Header stamps are ``epoch_ns + time``; log times are ``stamp + log_offset_ns`` (a recorder on
    the sim clock: 0; on the wall clock: the start time); ``/diagnostics`` is stamped
    ``diagnostics_stamp_offset_ns`` later (a node that stamps it with the wall clock).  ``bare_mcap``: ``path`` is the
    ``.mcap`` file itself, else a rosbag2-style directory with ``metadata.yaml``.
    """
    path = Path(path)
    if bare_mcap:
        mcap_path = path
        path.parent.mkdir(parents=True, exist_ok=True)
    else:
        path.mkdir(parents=True, exist_ok=False)
        mcap_path = path / f"{path.name}_0.mcap"
    t_ns = np.round(series["time"] * 1e9).astype(np.int64) + epoch_ns
    n = t_ns.size
    counts = {GEAR_TOPIC: 0, EXCITATION_TOPIC: 0, DIAG_TOPIC: 0}
    gear_cols = {f: np.asarray(series[k], dtype=float).tolist() for f, k in GEAR_FIELDS.items()}
    exc_cols = {f: np.asarray(series[k], dtype=float).tolist() for f, k in EXCITATION_FIELDS.items()}
    fp = np.asarray(series["free_play_contact"], dtype=bool).tolist()
    unl = np.asarray(series["wheel_unloaded"], dtype=bool).tolist()
    diag_every = max(1, int(round(1.0 / diagnostics_hz / max(float(np.median(np.diff(series["time"]))), 1e-9)))) if n > 1 else 1
    comp = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4, "none": CompressionType.NONE}[compression]
    with open(mcap_path, "wb") as stream:
        writer = Writer(stream, compression=comp)
        defs = DefinitionSource()
        gear = writer.register_msgdef(GEAR_TYPE, defs.full_text(GEAR_TYPE))
        exc = writer.register_msgdef(EXCITATION_TYPE, defs.full_text(EXCITATION_TYPE))
        diag = writer.register_msgdef(DIAG_TYPE, defs.full_text(DIAG_TYPE))
        for k in range(n):
            ns = int(t_ns[k])
            header = {"stamp": stamp_fields(ns), "frame_id": STATE_FRAME_ID}
            msg = {"header": header, "wheel_unloaded": unl[k], **{f: v[k] for f, v in exc_cols.items()}}
            writer.write_message(EXCITATION_TOPIC, exc, msg, log_time=ns + log_offset_ns)
            msg = {"header": header, "free_play_contact": fp[k], "wheel_unloaded": unl[k], "step": k, "run_id": 0,
                   **{f: v[k] for f, v in gear_cols.items()}}
            writer.write_message(GEAR_TOPIC, gear, msg, log_time=ns + log_offset_ns)
            counts[EXCITATION_TOPIC] += 1
            counts[GEAR_TOPIC] += 1
            if k % diag_every == 0:
                status = {"level": 0, "name": status_name(GEAR_NODE, "simulation"), "message": "running",
                          "hardware_id": HARDWARE_ID,
                          "values": [{"key": "steps", "value": str(k)},
                                     {"key": "real_time_factor", "value": "1.0000"},
                                     {"key": "clock_mode", "value": "fast"}]}
                diag_header = {"stamp": stamp_fields(ns + diagnostics_stamp_offset_ns), "frame_id": ""}
                writer.write_message(DIAG_TOPIC, diag, {"header": diag_header, "status": [status]},
                                     log_time=ns + log_offset_ns)
                counts[DIAG_TOPIC] += 1
        writer.finish()
    if not bare_mcap:
        _write_metadata(path, mcap_path, counts, int(t_ns[0]) + log_offset_ns, int(t_ns[-1] - t_ns[0]), compression)
    return mcap_path


def _write_metadata(directory: Path, mcap_path: Path, counts: dict[str, int], start_ns: int,
                    duration_ns: int, compression: str) -> None:
    types = {GEAR_TOPIC: GEAR_TYPE, EXCITATION_TOPIC: EXCITATION_TYPE, DIAG_TOPIC: DIAG_TYPE}
    topics = "".join(
        f"    - topic_metadata:\n        name: {topic}\n        type: {types[topic]}\n"
        f"        serialization_format: cdr\n        offered_qos_profiles: []\n        type_description_hash: ''\n"
        f"      message_count: {count}\n" for topic, count in counts.items())
    (directory / "metadata.yaml").write_text(
        "rosbag2_bagfile_information:\n  version: 9\n  storage_identifier: mcap\n"
        f"  duration:\n    nanoseconds: {duration_ns}\n  starting_time:\n    nanoseconds_since_epoch: {start_ns}\n"
        f"  message_count: {sum(counts.values())}\n  topics_with_message_count:\n{topics}"
        f"  compression_format: ''\n  compression_mode: ''\n  relative_file_paths:\n    - {mcap_path.name}\n"
        f"  files:\n    - path: {mcap_path.name}\n      starting_time:\n        nanoseconds_since_epoch: {start_ns}\n"
        f"      duration:\n        nanoseconds: {duration_ns}\n      message_count: {sum(counts.values())}\n"
        "  custom_data: ~\n  ros_distro: jazzy\n")
