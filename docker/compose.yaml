# Plant, observer and controller of Example 2 as three services on one network and ROS domain.
#   docker compose -f docker/compose.yaml up --build
# Discovery must cross containers here, so the range is SUBNET (the image default is LOCALHOST).
x-node: &node
  build:
    context: ..
    dockerfile: docker/Dockerfile
  image: pt_control:latest
  environment:
    ROS_DOMAIN_ID: "42"
    ROS_AUTOMATIC_DISCOVERY_RANGE: SUBNET
  networks: [ros]

services:
  controller:
    <<: *node
    command: >-
      ros2 run pt_controller controller_node --ros-args
      --params-file /ws/install/pt_bringup/share/pt_bringup/config/example2_output_feedback.yaml
  observer:
    <<: *node
    command: >-
      ros2 run pt_observer observer_node --ros-args
      --params-file /ws/install/pt_bringup/share/pt_bringup/config/example2_output_feedback.yaml
  plant:
    <<: *node
    depends_on: [controller, observer]
    command: >-
      ros2 run pt_plant_sim plant_node --ros-args
      --params-file /ws/install/pt_bringup/share/pt_bringup/config/example2_output_feedback.yaml

networks:
  ros: {}
