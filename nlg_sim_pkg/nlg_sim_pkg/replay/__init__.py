"""Bag -> Rerun replay (``nlg-replay``), one concept a module, no ROS runtime needed.

- ``bag``: open a rosbag2 directory or an ``.mcap`` file (profile ``ros2``, ``ros2msg`` schemas,
  ``cdr``) with the record scan of ``recording.mcap_scan``, finalised or not.
- ``columns``: decode the messages of each topic into one numeric table a topic (a row a field;
  fixed-layout types vectorised, others with ``mcap_ros2``), chunk by chunk as the scan reads
  them, and put them on the sim-time and log-time timelines.
- ``send``: turn the tables into Rerun entities with ``rr.send_columns`` (a topic one entity, a
  series a field, in slices), plus the derived views (engineering units: a topic's scaled
  series one entity; phase plane, runway profile).
- ``facts``: what the views and the blueprint need to know of a run (Rerun-free).
- ``pacing``, ``arrow_columns``: how the columns reach the SDK (a byte budget between waits;
  Arrow arrays over the replay's own arrays).
- ``readback``: the series of a written ``.rrd`` back, one per field.
- ``heap``: freed buffers given back to the system (the CLI's peak memory).
- ``blueprint``: the saved layout (``.rbl``) a landing-gear engineer reads at a glance.
- ``screenshot``: the real viewer, headless (Xvfb + Mesa software Vulkan), to a PNG.
- ``synthetic``: bags with known values, for the tests and the benchmark.
"""
