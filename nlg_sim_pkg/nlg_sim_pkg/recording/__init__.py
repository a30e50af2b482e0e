"""Recording to rosbag2-compatible MCAP bags, without rosbag2 (not on PyPI).

* :mod:`.message_definitions`: the ``ros2msg`` schema text of a type with its dependencies,
  concatenated as rosbag2's ``LocalMessageDefinitionSource`` does, and its RIHS01 type hash.
* :mod:`.bag_metadata`: the ``metadata.yaml`` rosbag2 Jazzy writes (version 9).
* :mod:`.bag_writer`: a bag directory: ``<name>_0.mcap`` (profile ``ros2``, chunked, flushed at a
  bounded interval) and its ``metadata.yaml``; no ROS needed.
* :mod:`.message_cache`: the double buffer (bounded in bytes) between the subscription callbacks
  and the writer thread, after rosbag2_cpp's ``MessageCache``.
* :mod:`.cache_consumer`: the writer thread: takes the cache's buffer, writes it into the bag.
* :mod:`.sequence_gaps`: messages lost before the recorder, as gaps in each publisher's sequence.
* :mod:`.errors`: :class:`~.errors.BagError`, raised by the writer and by the replay's reader.
* :mod:`.bag_files`: the ``.mcap`` files of a bag directory or a bare file.
* :mod:`.mcap_scan`: one pass over an MCAP file's records, summary or not (what a crash left).
* :mod:`.recover`: rebuild the summary, indexes and ``metadata.yaml`` of an unfinalised bag.
* :mod:`.finalise`: finish in place the file a failed write (a full disk) left: the end
  :mod:`.recover` writes, appended after the chunks already there.
* :mod:`.bag_info`: what a bag holds (``nlg-bag info``).
* :mod:`.cdr_layout`: the CDR layout of a fixed-layout type as a numpy dtype (vectorised decoding).

The ROS side (raw subscriptions, graph discovery, clock, diagnostics) is
:mod:`nlg_sim_pkg.nodes.recorder`.
"""
