#!/usr/bin/env bash
# Creates (or updates) the Python virtual environment the interop tests use: implementations we did not write.
#   cyclonedds         Eclipse Cyclone DDS, a second DDS vendor standing in for ROS 2 tools
#   mcap, mcap-ros2-support, rosbags   independent MCAP / rosbag2 readers
#   control, numpy     python-control's dlqr, an independent LQ solution
#   ros-jazzy-rclpy    ROS 2 Jazzy rclpy on rmw_fastrtps_cpp: real ROS 2 (topics, parameters, a simulator, a driver)
# Usage: .ci/setup_venv.sh [VENV_DIR]   (default: .venv at the workspace root)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
venv="${1:-$root/.venv}"
py="${PYTHON:-python3}"
if [ ! -x "$venv/bin/python" ]; then
  "$py" -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check -r "$root/.ci/requirements.txt"
echo "venv ready: $venv"
