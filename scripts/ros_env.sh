#!/usr/bin/env bash
# Source this before starting ROS 2 processes of stmot_ros (the node, `stmot replay`, a subscriber of your own):
#   source scripts/ros_env.sh
# It points Fast DDS at config/fastdds_shm.xml (a 64 MB shared-memory segment: large images in ~3 ms instead of
# ~14 ms) unless a profile file is already chosen, and leaves every other ROS variable (ROS_DOMAIN_ID,
# ROS_AUTOMATIC_DISCOVERY_RANGE, ...) as it is.
_stmot_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
if [ -z "${FASTRTPS_DEFAULT_PROFILES_FILE:-}" ] && [ -z "${FASTDDS_DEFAULT_PROFILES_FILE:-}" ]; then
  export FASTRTPS_DEFAULT_PROFILES_FILE="$_stmot_root/config/fastdds_shm.xml"
fi
unset _stmot_root
