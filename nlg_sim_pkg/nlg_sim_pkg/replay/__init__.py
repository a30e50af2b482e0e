"""Bag -> Rerun replay (``nlg-replay``), one concept a module, no ROS runtime needed.

- ``bag``: open a rosbag2 directory or an ``.mcap`` file (profile ``ros2``, ``ros2msg`` schemas,
  ``cdr``) with the record scan of ``recording.mcap_scan``, finalised or not.
- ``columns``: decode the messages of each topic into numeric columns (one numpy array per
  field; fixed-layout types vectorised, others with ``mcap_ros2``) and put them on the sim-time
  and log-time timelines.
- ``send``: turn the columns into Rerun entities with ``rr.send_columns`` (one call per field),
  plus the derived views (engineering units, phase plane, runway profile).
- ``blueprint``: the saved layout (``.rbl``) a landing-gear engineer reads at a glance.
- ``screenshot``: the real viewer, headless (Xvfb + Mesa software Vulkan), to a PNG.
- ``synthetic``: bags with known values, for the tests and the benchmark.
"""
