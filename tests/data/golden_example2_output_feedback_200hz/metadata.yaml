rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    golden: Example 2 (Lemma 2 observer + Theorem 2) at 200 Hz for 6 s with guard.freeze_before 0.05 s for observer and controller; output, control and state_estimate, every sample (the observer is stateful)
    golden_decimation: every sample of output, state_estimate, control
    golden_params: golden_example2_output_feedback_200hz.yaml
    golden_tool: tools/make_golden_bags.py
    recorder: pt_bringup.record_node
  duration:
    nanoseconds: 2948428111
  files:
  - duration:
      nanoseconds: 2948428111
    message_count: 3603
    path: golden_example2_output_feedback_200hz.mcap
    starting_time:
      nanoseconds_since_epoch: 1797149054289238292
  message_count: 3603
  relative_file_paths:
  - golden_example2_output_feedback_200hz.mcap
  ros_distro: jazzy
  starting_time:
    nanoseconds_since_epoch: 1797149054289238292
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 1201
    topic_metadata:
      name: /output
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
  - message_count: 1201
    topic_metadata:
      name: /state_estimate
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
  - message_count: 1201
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
