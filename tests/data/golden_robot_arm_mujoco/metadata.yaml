rosbag2_bagfile_information:
  compression_format: ''
  compression_mode: ''
  custom_data:
    golden: the two-link MuJoCo arm with computed torque, both joints to their setpoints in tp = 2 s, lockstep at 200 Hz for 3 s; every 2nd sample of each joint's state and control kept (the laws are memoryless within a segment)
    golden_decimation: every 2th sample of joint1/state, joint1/control, joint2/state, joint2/control
    golden_params: golden_robot_arm_mujoco.yaml
    golden_tool: tools/make_golden_bags.py
    recorder: pt_bag.record_node
  duration:
    nanoseconds: 3490163710
  files:
  - duration:
      nanoseconds: 3490163710
    message_count: 1204
    path: golden_robot_arm_mujoco.mcap
    starting_time:
      nanoseconds_since_epoch: 1797506636907296770
  message_count: 1204
  relative_file_paths:
  - golden_robot_arm_mujoco.mcap
  ros_distro: jazzy
  starting_time:
    nanoseconds_since_epoch: 1797506636907296770
  storage_identifier: mcap
  topics_with_message_count:
  - message_count: 301
    topic_metadata:
      name: /joint1/state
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
  - message_count: 301
    topic_metadata:
      name: /joint1/control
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
  - message_count: 301
    topic_metadata:
      name: /joint2/state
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
  - message_count: 301
    topic_metadata:
      name: /joint2/control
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
