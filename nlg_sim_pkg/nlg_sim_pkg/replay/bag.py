"""Open a bag and decode every message: a rosbag2 directory (``metadata.yaml`` + ``*.mcap``) or
one ``.mcap`` file; profile ``ros2``, schemas ``ros2msg``, messages ``cdr``.

Reading uses ``mcap``'s reader with ``mcap_ros2``'s decoder factory (which builds a CDR decoder
from the schema text stored in the file), so no ROS installation and no generated message
classes are needed: a bag recorded elsewhere with types this machine does not know replays too.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from ..recording.bag_files import mcap_files
from ..recording.errors import BagError


@dataclass(frozen=True)
class Decoded:
    topic: str
    type_name: str  # schema name, e.g. nlg_msgs/msg/GearState
    log_time_ns: int
    message: Any  # mcap_ros2 dynamic message (attributes per field)


def read(bag: Path) -> Iterator[Decoded]:
    """Every message of every file of ``bag``, decoded, in log-time order within each file."""
    factory = DecoderFactory()
    for path in mcap_files(bag):
        try:
            with open(path, "rb") as stream:
                reader = make_reader(stream, decoder_factories=[factory])
                header = reader.get_header()
                if header.profile not in ("ros2", ""):
                    raise BagError(f"{path}: MCAP profile {header.profile!r}, want 'ros2'")
                for schema, channel, message, decoded in reader.iter_decoded_messages(log_time_order=True):
                    if channel.message_encoding != "cdr" or schema is None or schema.encoding != "ros2msg":
                        raise BagError(f"{path}: topic {channel.topic} is {channel.message_encoding}/"
                                       f"{schema.encoding if schema else 'no schema'}, want cdr/ros2msg")
                    yield Decoded(channel.topic, schema.name, message.log_time, decoded)
        except McapError as exc:
            raise BagError(f"{path}: unreadable MCAP ({type(exc).__name__}: {exc})") from exc
