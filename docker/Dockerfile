# pt_control on the official ROS 2 Jazzy image: builds the colcon workspace and runs any node.
#   docker build -f docker/Dockerfile -t pt_control .
#   docker run --rm pt_control ros2 launch pt_bringup pt_control.launch.py example:=1
#   docker run --rm pt_control ros2 run pt_controller controller_node --ros-args \
#       --params-file /ws/install/pt_bringup/share/pt_bringup/config/example1_ntv.yaml
# (Not built in this repository's CI: its machines have no Docker engine.)
FROM ros:jazzy-ros-base

SHELL ["/bin/bash", "-c"]
WORKDIR /ws
COPY src/ src/
COPY requirements-python.txt /tmp/requirements-python.txt

# Every dependency that package.xml declares, the ROS way.  The keys skipped here are not in
# the rosdep database for Ubuntu 24.04 (python3-rosbags-pip, mcap-ros2-support): they and the
# lint tool come from pip, at requirements-python.txt's versions.
RUN apt-get update \
 && apt-get install -y --no-install-recommends python3-pip \
 && rosdep update --rosdistro jazzy \
 && rosdep install --from-paths src --ignore-src -y --rosdistro jazzy \
      --skip-keys "python3-rosbags-pip mcap-ros2-support" \
 && grep -E '^(rosbags|mcap|mcap-ros2-support|ruff)[=<> ]' /tmp/requirements-python.txt \
      | sed 's/ *#.*//' | xargs pip3 install --no-cache-dir --break-system-packages \
 && rm -rf /var/lib/apt/lists/*

RUN source /opt/ros/jazzy/setup.bash \
 && colcon build --event-handlers console_direct- \
 && rm -rf build log

COPY docker/entrypoint.sh /entrypoint.sh
ENV ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
ENTRYPOINT ["/entrypoint.sh"]
CMD ["bash"]
