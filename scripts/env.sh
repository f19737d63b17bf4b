# Source this file: activates the project's environment (venv + workspace overlay).
# Safe defaults for this lab: DDS discovery stays on loopback unless the caller chose otherwise.
case $- in *u*) _hil_u=1; set +u;; *) _hil_u=;; esac
_hil_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export HIL_ROOT="$_hil_root"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# Under Fast DDS, LOCALHOST is the project's profile (UDP on 127.0.0.1 only, shared memory) with the
# range SYSTEM_DEFAULT, unless the user has a profile of their own: the rule of
# hil_common.rosenv.ensure_loopback_discovery, which says why.
_hil_profile="$_hil_root/config/dds/fastdds_loopback.xml"
if [ "$ROS_AUTOMATIC_DISCOVERY_RANGE" = LOCALHOST ] && [ "$RMW_IMPLEMENTATION" = rmw_fastrtps_cpp ] \
    && [ -f "$_hil_profile" ] \
    && { [ -z "${FASTRTPS_DEFAULT_PROFILES_FILE:-}" ] || [ "$FASTRTPS_DEFAULT_PROFILES_FILE" = "$_hil_profile" ]; } \
    && { [ -z "${FASTDDS_DEFAULT_PROFILES_FILE:-}" ] || [ "$FASTDDS_DEFAULT_PROFILES_FILE" = "$_hil_profile" ]; }; then
  export FASTRTPS_DEFAULT_PROFILES_FILE="$_hil_profile"
  export ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT
fi
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-0}"
# no colour codes and no ROS log files in the user's home unless asked for
export RCUTILS_COLORIZED_OUTPUT="${RCUTILS_COLORIZED_OUTPUT:-0}"
export ROS_LOG_DIR="${ROS_LOG_DIR:-$_hil_root/log/ros}"
if [ -f /opt/ros/jazzy/setup.bash ] && [ -z "${HIL_USE_WHEELS:-}" ]; then
  # shellcheck disable=SC1091
  source /opt/ros/jazzy/setup.bash
fi
if [ -f "$_hil_root/.venv/bin/activate" ]; then
  # shellcheck disable=SC1091
  source "$_hil_root/.venv/bin/activate"
  if [ ! -f /opt/ros/jazzy/setup.bash ] || [ -n "${HIL_USE_WHEELS:-}" ]; then
    export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
    export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
  fi
fi
if [ -f "$_hil_root/install/setup.bash" ]; then
  # shellcheck disable=SC1091
  source "$_hil_root/install/setup.bash"
fi
[ -n "$_hil_u" ] && set -u
unset _hil_root _hil_u _hil_profile
