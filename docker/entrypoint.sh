#!/bin/bash
# The environment of every command run in the image, then the command:
# ROS 2 Jazzy (a Jazzy base's /opt/ros/jazzy; the PyPI wheels of a plain base need no setup
# file) and the pt_control workspace, both sourced the usual way.  The packages' executables
# go on PATH as well (what `ros2 run PKG EXE` starts; a plain base has no ros2 CLI).
set -e
if [ -f /opt/ros/jazzy/setup.bash ]; then source /opt/ros/jazzy/setup.bash; fi
# absent only while the image is being built
if [ -f /ws/install/setup.bash ]; then
  source /ws/install/setup.bash
  for d in /ws/install/*/lib/pt_*; do
    if [ -d "$d" ]; then PATH="$d:$PATH"; fi
  done
  export PATH
fi
exec "$@"
