# SPDX-License-Identifier: Apache-2.0
# Source this file (bash) to use the workspace by hand:
#   . tools/env.sh
# It activates .venv/ (ROS 2 Jazzy from PyPI wheels), points colcon/CMake at it, and sources the
# built workspace (install/setup.bash) when there is one, with its executables on PATH.
_kinodyn_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
. "$_kinodyn_root/.venv/bin/activate"
# colcon and CMake find the wheels' ament/CMake packages under the venv prefix.
export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
if [ -f "$_kinodyn_root/install/setup.bash" ]; then
  . "$_kinodyn_root/install/setup.bash"
  # the executables (nodes and the kinodyn command), where `ros2 run` would look for them
  export PATH="$_kinodyn_root/install/kinodyn/lib/kinodyn:$PATH"
fi
unset _kinodyn_root
