#!/bin/bash
# Source ROS 2 Jazzy and the pt_control workspace, then run the command.
set -e
source /opt/ros/jazzy/setup.bash
source /ws/install/setup.bash
exec "$@"
