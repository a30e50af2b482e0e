"""Open a bag for replay: a rosbag2 directory (``metadata.yaml`` + ``*.mcap``) or one ``.mcap``
file; profile ``ros2``, schemas ``ros2msg``, messages ``cdr``.

Every file is read from its start, record by record (:mod:`..recording.mcap_scan`), so a bag
that was never finalised (a recorder killed, the power lost, the disk full) replays up to its
last complete chunk, with a one-line warning that says so and how to repair it (``nlg-bag
recover``).  Messages are decoded from the schema text stored in the file (:mod:`.columns`), so
no ROS installation and no generated message classes are needed.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from ..recording.bag_files import mcap_files
from ..recording.errors import BagError
from ..recording.mcap_scan import Batch, Scan, scan


def unfinalised(s: Scan) -> str:
    """Why a scanned file is not finalised ('' if it is)."""
    return "" if s.finalised else s.stop or "no summary"


def open_scans(bag: Path, warn: Callable[[str], None] | None = None,
               on_chunk: Callable[[Scan, Batch], None] | None = None) -> list[Scan]:
    """The scans of every file of ``bag``; BagError for what cannot replay at all.  ``on_chunk``:
    each chunk's messages as the scan reads it (see ``mcap_scan.scan``)."""
    bag = Path(bag)
    scans: list[Scan] = []
    try:
        for path in mcap_files(bag):
            s = scan(path, on_chunk)
            scans.append(s)
            profile = s.header.profile if s.header else ""
            if profile not in ("ros2", ""):
                raise BagError(f"{path}: MCAP profile {profile!r}, want 'ros2'")
            for channel in s.channels.values():
                schema = s.schemas.get(channel.schema_id)
                if channel.schema_id == 0:  # no schema (e.g. nlg-bag recover's placeholder for a lost definition)
                    if warn is not None:
                        warn(f"{path}: topic {channel.topic} has no schema: not replayed")
                    continue
                if channel.message_encoding != "cdr" or schema is None or schema.encoding != "ros2msg":
                    raise BagError(f"{path}: topic {channel.topic} is {channel.message_encoding}/"
                                   f"{schema.encoding if schema else 'no schema'}, want cdr/ros2msg")
            why = unfinalised(s)
            if why and warn is not None:
                warn(f"{path} is not finalised ({why}): read by a streaming scan up to its last complete "
                     f"chunk ({len(s.chunks)} chunks); 'nlg-bag recover {bag}' rebuilds its index")
            if s.damaged and warn is not None:
                warn(f"{path}: {s.damage()}; the other chunks are read")
    except BaseException:
        for s in scans:
            s.close()
        raise
    return scans
