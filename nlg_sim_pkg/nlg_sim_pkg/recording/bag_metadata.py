"""The ``metadata.yaml`` of a rosbag2 bag directory, version 9 as ROS 2 Jazzy writes it.

Fields and their order follow rosbag2_storage's ``yaml.hpp`` (``convert<BagMetadata>::encode``)
and ``qos.cpp`` (version 9: QoS policies as strings, durations as ``{sec, nsec}``)::

    rosbag2_bagfile_information:
      version: 9
      storage_identifier: mcap
      duration: {nanoseconds: N}
      starting_time: {nanoseconds_since_epoch: N}
      message_count: N
      topics_with_message_count:
        - topic_metadata: {name, type, serialization_format, offered_qos_profiles: [...],
                           type_description_hash}
          message_count: N
      compression_format: ""        # rosbag2 file/message compression; MCAP chunk compression
      compression_mode: ""          #   is inside the file and leaves these empty
      relative_file_paths: [<name>_0.mcap]
      files: [{path, starting_time, duration, message_count}]
      custom_data: {...} or ~
      ros_distro: jazzy

The same document (without the top-level key) is what rosbag2's MCAP plugin stores in the
file's ``rosbag2`` metadata record (key ``serialized_metadata``), and a topic's QoS list,
dumped alone, is its channel's ``offered_qos_profiles`` metadata.  Emitted block style with
indented sequences, as yaml-cpp does; any YAML reader reads it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import yaml

from ..stamps import split_ns

VERSION = 9
ROS_DISTRO = "jazzy"
INFINITE_NS = 2**63 - 1  # RMW_DURATION_INFINITE: {sec: 9223372036, nsec: 854775807}


def duration(ns: int) -> dict[str, int]:
    """An rmw_time_t as rosbag2 encodes it."""
    sec, nsec = split_ns(max(0, int(ns)))
    return {"sec": sec, "nsec": nsec}


def qos_entry(*, history: str = "unknown", depth: int = 0, reliability: str = "reliable",
              durability: str = "volatile", deadline_ns: int = INFINITE_NS, lifespan_ns: int = INFINITE_NS,
              liveliness: str = "automatic", liveliness_lease_duration_ns: int = INFINITE_NS,
              avoid_ros_namespace_conventions: bool = False) -> dict[str, Any]:
    """One offered QoS profile (policy names as rmw's ``*_to_str``: keep_last, best_effort, ...)."""
    return {
        "history": history, "depth": int(depth), "reliability": reliability, "durability": durability,
        "deadline": duration(deadline_ns), "lifespan": duration(lifespan_ns), "liveliness": liveliness,
        "liveliness_lease_duration": duration(liveliness_lease_duration_ns),
        "avoid_ros_namespace_conventions": bool(avoid_ros_namespace_conventions),
    }


@dataclass
class TopicRecord:
    """One topic of the bag as metadata.yaml lists it."""

    name: str
    type: str
    offered_qos_profiles: list[dict[str, Any]] = field(default_factory=list)
    type_description_hash: str = ""
    message_count: int = 0
    serialization_format: str = "cdr"


class _Dumper(yaml.SafeDumper):
    """Block style, sequences indented under their key (yaml-cpp's layout), ``~`` for null."""

    def increase_indent(self, flow: bool = False, indentless: bool = False) -> Any:
        return super().increase_indent(flow, False)


_Dumper.add_representer(type(None), lambda dumper, _: dumper.represent_scalar("tag:yaml.org,2002:null", "~"))


def dump(document: Any) -> str:
    return yaml.dump(document, Dumper=_Dumper, default_flow_style=False, sort_keys=False,
                     allow_unicode=True, width=1000)


def bag_information(*, relative_file: str, topics: list[TopicRecord], starting_time_ns: int,
                    duration_ns: int, custom_data: dict[str, str] | None = None) -> dict[str, Any]:
    """The ``rosbag2_bagfile_information`` mapping of a one-file MCAP bag."""
    count = sum(t.message_count for t in topics)
    return {
        "version": VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": int(duration_ns)},
        "starting_time": {"nanoseconds_since_epoch": int(starting_time_ns)},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {"name": t.name, "type": t.type, "serialization_format": t.serialization_format,
                                "offered_qos_profiles": list(t.offered_qos_profiles),
                                "type_description_hash": t.type_description_hash},
             "message_count": t.message_count}
            for t in topics],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [relative_file],
        "files": [{"path": relative_file, "starting_time": {"nanoseconds_since_epoch": int(starting_time_ns)},
                   "duration": {"nanoseconds": int(duration_ns)}, "message_count": count}],
        "custom_data": dict(custom_data) if custom_data else None,
        "ros_distro": ROS_DISTRO,
    }


def metadata_yaml(information: dict[str, Any]) -> str:
    """The text of metadata.yaml."""
    return dump({"rosbag2_bagfile_information": information})


def qos_yaml(profiles: list[dict[str, Any]]) -> str:
    """A channel's ``offered_qos_profiles`` metadata string ('[]' for none, as yaml-cpp dumps it)."""
    return dump(list(profiles)).strip() if profiles else "[]"
