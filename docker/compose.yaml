# Example 2 (output feedback, lockstep) as four services, one container each, on one network
# and one ROS domain: the recorder, the controller, the observer and the plant.
#   docker compose -f docker/compose.yaml up --build     # Ctrl-C ends it; the bag is in runs/
#   PT_BASE_IMAGE=debian:bookworm docker compose -f docker/compose.yaml up --build
#                                                         # the plain base (PyPI wheels)
# The plant starts the episode once the recorder is subscribed (wait_for_node), so the bag
# holds every sample from t = 0.  The commands are the packages' executables, which the
# image's entrypoint puts on PATH (with either base; `ros2 run PKG EXE` needs a Jazzy base).
# Discovery must cross containers here: SUBNET (the image's default is LOCALHOST).
x-node: &node
  build:
    context: ..
    dockerfile: docker/Dockerfile
    args:
      BASE_IMAGE: ${PT_BASE_IMAGE:-ros:jazzy-ros-base}
  image: pt_control:latest
  environment:
    ROS_DOMAIN_ID: "42"
    ROS_AUTOMATIC_DISCOVERY_RANGE: SUBNET
  networks: [ros]
  stop_signal: SIGINT   # the nodes end cleanly on SIGINT; the recorder closes its bag

services:
  recorder:
    <<: *node
    working_dir: /ws/runs
    volumes: ["../runs:/ws/runs"]
    command: >-
      record_node --ros-args -p require_topics:=[/state,/control,/state_estimate]
      -p match_timeout:=60.0
  controller:
    <<: *node
    command: >-
      controller_node --ros-args
      --params-file /ws/install/pt_bringup/share/pt_bringup/config/example2_output_feedback.yaml
  observer:
    <<: *node
    command: >-
      observer_node --ros-args
      --params-file /ws/install/pt_bringup/share/pt_bringup/config/example2_output_feedback.yaml
  plant:
    <<: *node
    depends_on: [recorder, controller, observer]
    command: >-
      plant_node --ros-args
      --params-file /ws/install/pt_bringup/share/pt_bringup/config/example2_output_feedback.yaml
      -p wait_for_node:=/record_node

networks:
  ros: {}
