rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: 11034125061
  starting_time:
    nanoseconds_since_epoch: 1797183704862019071
  message_count: 2018
  topics_with_message_count:
    - topic_metadata:
        name: /gear/state
        type: nlg_msgs/msg/GearState
        serialization_format: cdr
        offered_qos_profiles:
          - history: unknown
            depth: 0
            reliability: reliable
            durability: volatile
            deadline:
              sec: 9223372036
              nsec: 854775807
            lifespan:
              sec: 9223372036
              nsec: 854775807
            liveliness: automatic
            liveliness_lease_duration:
              sec: 9223372036
              nsec: 854775807
            avoid_ros_namespace_conventions: false
        type_description_hash: RIHS01_33df92d05842f8a48ffdf0b579d41042173050adf6091bc913fe9cd2f14ab7c6
      message_count: 843
    - topic_metadata:
        name: /diagnostics
        type: diagnostic_msgs/msg/DiagnosticArray
        serialization_format: cdr
        offered_qos_profiles:
          - history: unknown
            depth: 0
            reliability: reliable
            durability: volatile
            deadline:
              sec: 9223372036
              nsec: 854775807
            lifespan:
              sec: 9223372036
              nsec: 854775807
            liveliness: automatic
            liveliness_lease_duration:
              sec: 9223372036
              nsec: 854775807
            avoid_ros_namespace_conventions: false
          - history: unknown
            depth: 0
            reliability: reliable
            durability: volatile
            deadline:
              sec: 9223372036
              nsec: 854775807
            lifespan:
              sec: 9223372036
              nsec: 854775807
            liveliness: automatic
            liveliness_lease_duration:
              sec: 9223372036
              nsec: 854775807
            avoid_ros_namespace_conventions: false
        type_description_hash: RIHS01_5a8a36efb05fb25070fa0fb3810290c0e6cd4862b54a8fb975a1ee8dc55a333e
      message_count: 23
    - topic_metadata:
        name: /runway/excitation
        type: nlg_msgs/msg/RunwayExcitation
        serialization_format: cdr
        offered_qos_profiles:
          - history: unknown
            depth: 0
            reliability: reliable
            durability: volatile
            deadline:
              sec: 9223372036
              nsec: 854775807
            lifespan:
              sec: 9223372036
              nsec: 854775807
            liveliness: automatic
            liveliness_lease_duration:
              sec: 9223372036
              nsec: 854775807
            avoid_ros_namespace_conventions: false
        type_description_hash: RIHS01_67c1b0686f4d1e221cf241ed001a713ee4780ba608328529c06a8b7998c072b4
      message_count: 772
    - topic_metadata:
        name: /nlg/speed_command
        type: nlg_msgs/msg/SpeedCommand
        serialization_format: cdr
        offered_qos_profiles:
          - history: unknown
            depth: 0
            reliability: reliable
            durability: volatile
            deadline:
              sec: 9223372036
              nsec: 854775807
            lifespan:
              sec: 9223372036
              nsec: 854775807
            liveliness: automatic
            liveliness_lease_duration:
              sec: 9223372036
              nsec: 854775807
            avoid_ros_namespace_conventions: false
        type_description_hash: RIHS01_c5418c5b3655af539ccd5bb0ebb35ba0f4873d83f78dcebf961cd1f42228f45f
      message_count: 380
  compression_format: ''
  compression_mode: ''
  relative_file_paths:
    - example_0.mcap
  files:
    - path: example_0.mcap
      starting_time:
        nanoseconds_since_epoch: 1797183704862019071
      duration:
        nanoseconds: 11034125061
      message_count: 2018
  custom_data:
    recorder: nlg_sim_pkg recorder
    log_time: ros (system)
    messages_dropped: '0'
  ros_distro: jazzy
