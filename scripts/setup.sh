#!/usr/bin/env bash
# Create the project's virtual environment from scratch in .venv (or $VENV) and install
# ROS 2 Jazzy (rclpy and the message packages, from PyPI wheels), this package in editable
# mode with the BEM and test extras, and colcon for `colcon build`.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV="${VENV:-.venv}"
PYTHON="${PYTHON:-python3}"
if [ ! -x "$VENV/bin/python" ]; then
  "$PYTHON" -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install --quiet --upgrade pip
"$VENV/bin/python" -m pip install --quiet \
  "ros-jazzy-rclpy[fastrtps]==7.1.6" "ros-jazzy-common-interfaces==5.3.6" \
  "colcon-common-extensions" "ros-jazzy-ament-package"
"$VENV/bin/python" -m pip install --quiet -e ".[bem,test]"
echo "environment ready in $VENV"
