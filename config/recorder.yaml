# ROS 2 parameters of the recorder (--ros-args --params-file config/recorder.yaml).
# Units in brackets; ranges: `recorder --help`. Values are as the node defaults to; edit a copy for a run.
# Writes <output_dir>/<name>_0.mcap + metadata.yaml, a rosbag2 (Jazzy) bag: `ros2 bag info|play <output_dir>`.

recorder:
  ros__parameters:
    output_dir: ""          # empty: bags/nlg_<YYYY_MM_DD-HH_MM_SS> under the working directory
    overwrite: false        # true: replace an existing output_dir (only one holding nothing but metadata.yaml and *.mcap)
    topics:                 # each is subscribed once a publisher appears (type and QoS from the graph)
      - /nlg/speed_command
      - /runway/excitation
      - /gear/state
      - /gear/state_true    # published only with a sensor model on (gear_dynamics sensor_*)
      - /gear/steering_torque
      - /diagnostics
      - /clock
    # topic_types: ["/gear/state=nlg_msgs/msg/GearState"]  # subscribe at once with this type, no waiting
    compression: zstd       # zstd | lz4 | none (MCAP chunk compression)
    chunk_size: 1048576     # [bytes] uncompressed size at which a chunk is closed
    flush_interval: 1.0     # [s]     a received message is in the file within this time (what SIGKILL can lose)
    queue_depth: 1000       # [messages] history depth of each subscription
    discovery_period: 0.2   # [s]     graph check for publishers of topics not yet subscribed
    use_sim_time: false     # true: log time from /clock (gear_dynamics clock_mode: fast publishes it)
