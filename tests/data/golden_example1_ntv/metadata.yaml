rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    golden: Example 1 (Theorem 1, k = 6, tp = 6) recorded in full at 1 kHz for 10 s, then every 10th sample of state and control kept (the law is memoryless)
    golden_decimation: every 10th sample of state, control
    golden_params: golden_example1_ntv.yaml
    golden_tool: tools/make_golden_bags.py
    recorder: pt_bringup.record_node
  duration:
    nanoseconds: 17023725023
  files:
  - duration:
      nanoseconds: 17023725023
    message_count: 2002
    path: golden_example1_ntv.mcap
    starting_time:
      nanoseconds_since_epoch: 1797148426184420873
  message_count: 2002
  relative_file_paths:
  - golden_example1_ntv.mcap
  ros_distro: jazzy
  starting_time:
    nanoseconds_since_epoch: 1797148426184420873
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 1001
    topic_metadata:
      name: /state
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/Float64MultiArray
      type_description_hash: RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f
  - message_count: 1001
    topic_metadata:
      name: /control
      offered_qos_profiles:
      - avoid_ros_namespace_conventions: false
        deadline:
          nsec: 854775807
          sec: 9223372036
        depth: 0
        durability: volatile
        history: unknown
        lifespan:
          nsec: 854775807
          sec: 9223372036
        liveliness: automatic
        liveliness_lease_duration:
          nsec: 854775807
          sec: 9223372036
        reliability: reliable
      serialization_format: cdr
      type: std_msgs/msg/Float64MultiArray
      type_description_hash: RIHS01_1025ddc6b9552d191f89ef1a8d2f60f3d373e28b283d8891ddcc974e8c55397f
  version: 9
