#!/usr/bin/env bash
# Run a command inside the project environment:
#   tools/with_env.sh VENV_DIR COMMAND [ARGS...]
# activates the venv, sources /opt/ros/jazzy (if present) and the colcon install tree
# ros2_ws/install (if built), and puts the packages' executables on PATH, e.g.
#   tools/with_env.sh .venv pt-sim --params-file src/pt_bringup/config/example1_ntv.yaml --out runs/ex1
set -eo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
venv=$1; shift
# shellcheck disable=SC1091
[ -f /opt/ros/jazzy/setup.bash ] && source /opt/ros/jazzy/setup.bash
# shellcheck disable=SC1090,SC1091
source "$venv/bin/activate"
# the upstream ros2 CLI kit (../shared/ros2cli/install.sh), when installed into this venv
# shellcheck disable=SC1090,SC1091
[ -f "$venv/ros2cli_env.sh" ] && [ ! -f /opt/ros/jazzy/setup.bash ] && . "$venv/ros2cli_env.sh"
if [ -f "$root/ros2_ws/install/setup.sh" ]; then
  # shellcheck disable=SC1091
  COLCON_CURRENT_PREFIX="$root/ros2_ws/install" . "$root/ros2_ws/install/setup.sh"
  # the packages' executables (what `ros2 run` would find): pt-sim, pt-record, plant_node, ...
  for d in "$root"/ros2_ws/install/*/lib/pt_*; do PATH="$d:$PATH"; done
  export PATH
fi
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
exec "$@"
