# pt_control on the official ROS 2 Jazzy image: builds the colcon workspace and runs any node.
#   docker build -f docker/Dockerfile -t pt_control .
#   docker run --rm pt_control ros2 run pt_controller controller_node --ros-args \
#       --params-file /ws/install/pt_bringup/share/pt_bringup/config/example1_ntv.yaml
# (Not built in this repository's CI: its machines have no Docker engine.)
FROM ros:jazzy-ros-base

SHELL ["/bin/bash", "-c"]
RUN apt-get update \
 && apt-get install -y --no-install-recommends \
      python3-numpy python3-scipy python3-yaml python3-matplotlib python3-pip \
 && rm -rf /var/lib/apt/lists/*
# rosbags (pure Python, for pt_bag: record_node and the bag tools) is not packaged for Ubuntu
# 24.04; the range is requirements-python.txt's
RUN pip3 install --no-cache-dir --break-system-packages "rosbags>=0.11.6,<0.12"

WORKDIR /ws
COPY src/ src/
RUN source /opt/ros/jazzy/setup.bash \
 && colcon build --event-handlers console_direct- \
 && rm -rf build log

COPY docker/entrypoint.sh /entrypoint.sh
ENV ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
ENTRYPOINT ["/entrypoint.sh"]
CMD ["bash"]
