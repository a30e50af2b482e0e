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
    max_cache_size: 104857600  # [bytes] memory of the cache between the subscriptions and the writer thread
                            #         (100 MiB; a message counts as its payload + 240 B);
                            #         past it messages are "dropped by the recorder's queue" (counted, logged)
    queue_depth: 10000      # [messages] KEEP_LAST depth of each subscription: what DDS holds for the recorder
                            #         while its executor is busy (depth / rate: 10 s at 1 kHz)
    discovery_period: 0.2   # [s]     graph check: publishers of new topics, their count and their types
    use_sim_time: false     # true: log time from /clock (gear_dynamics clock_mode: fast publishes it)
