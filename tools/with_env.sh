#!/usr/bin/env bash
# Run a command inside the project environment:
#   tools/with_env.sh VENV_DIR COMMAND [ARGS...]
# activates the venv, sources /opt/ros/jazzy (if present) and the colcon install tree
# ros2_ws/install (if built).
set -eo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
venv=$1; shift
# shellcheck disable=SC1091
[ -f /opt/ros/jazzy/setup.bash ] && source /opt/ros/jazzy/setup.bash
# shellcheck disable=SC1090,SC1091
source "$venv/bin/activate"
if [ -f "$root/ros2_ws/install/setup.sh" ]; then
  # shellcheck disable=SC1091
  COLCON_CURRENT_PREFIX="$root/ros2_ws/install" . "$root/ros2_ws/install/setup.sh"
fi
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
exec "$@"
