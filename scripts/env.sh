# shellcheck shell=bash
# Source this (bash, from any directory) to use ccc_planner without a ROS install:
#     source /path/to/repo/scripts/env.sh
# It puts the .venv made by `make setup` (ROS 2 Jazzy from PyPI wheels), the
# interfaces built into install/ (ccc_planner_msgs) and the ccc_planner package on
# PATH, PYTHONPATH, AMENT_PREFIX_PATH and LD_LIBRARY_PATH. Sourcing it twice is harmless.
# Real ROS 2 Jazzy users do not need it: `source install/setup.bash` after colcon build.

_ccc_src="${BASH_SOURCE[0]:-$0}"
CCC_PLANNER_ROOT="$(cd "$(dirname "$_ccc_src")/.." && pwd -P)"
export CCC_PLANNER_ROOT
unset _ccc_src

_ccc_venv="$CCC_PLANNER_ROOT/.venv"
if [ ! -x "$_ccc_venv/bin/python" ]; then
  echo "scripts/env.sh: $_ccc_venv is missing; run 'make setup' in $CCC_PLANNER_ROOT first" >&2
fi

# prepend DIR to the colon-separated variable NAME unless it is already there
_ccc_prepend() {
  local name="$1" dir="$2" cur
  cur="${!name:-}"
  case ":$cur:" in
    *":$dir:"*) ;;
    *) export "$name=$dir${cur:+:$cur}" ;;
  esac
}

# 1. the virtualenv (like bin/activate, without changing the prompt)
export VIRTUAL_ENV="$_ccc_venv"
_ccc_prepend PATH "$_ccc_venv/bin"
unset PYTHONHOME

# 2. the venv as the underlay ament prefix (what /opt/ros/jazzy is for apt users).
#    rclpy's wheels re-exec python with LD_LIBRARY_PATH set; setting it here too
#    lets non-python programs and ctypes users find the ROS libraries directly.
_ccc_prepend AMENT_PREFIX_PATH "$_ccc_venv"
_ccc_prepend CMAKE_PREFIX_PATH "$_ccc_venv"
for _ccc_libs in "$_ccc_venv"/lib/python3.11/site-packages/ros_*.libs; do
  [ -d "$_ccc_libs" ] && _ccc_prepend LD_LIBRARY_PATH "$_ccc_libs"
done
_ccc_prepend LD_LIBRARY_PATH "$_ccc_venv/lib"
unset _ccc_libs

# 3. the colcon overlay: ccc_planner_msgs and ccc_planner (AMENT_PREFIX_PATH,
#    PYTHONPATH, LD_LIBRARY_PATH, CMAKE_PREFIX_PATH via colcon's own hooks)
if [ -f "$CCC_PLANNER_ROOT/install/local_setup.bash" ]; then
  # colcon's scripts read unset variables: relax `set -u` of a caller while sourcing
  case "$-" in *u*) _ccc_nounset=1; set +u ;; *) _ccc_nounset= ;; esac
  # shellcheck disable=SC1091
  source "$CCC_PLANNER_ROOT/install/local_setup.bash"
  [ -n "$_ccc_nounset" ] && set -u
  unset _ccc_nounset
  # where `ros2 run ccc_planner ...` would look; makes the executables plain commands
  _ccc_prepend PATH "$CCC_PLANNER_ROOT/install/ccc_planner/lib/ccc_planner"
else
  echo "scripts/env.sh: $CCC_PLANNER_ROOT/install is missing; run 'make setup' first" >&2
fi

# 4. DDS defaults for this machine: discovery on loopback only; a domain id that the
#    caller (e.g. .ci/run) may already have chosen is kept.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"

# 5. keep run-time droppings inside the checkout: rcl's log files (default ~/.ros/log),
#    anything else ROS keeps under ROS_HOME (default ~/.ros) and matplotlib's font cache
#    (default ~/.cache/matplotlib); headless plots by default. log/ is gitignored.
export ROS_HOME="${ROS_HOME:-$CCC_PLANNER_ROOT/log/ros_home}"
export ROS_LOG_DIR="${ROS_LOG_DIR:-$CCC_PLANNER_ROOT/log/ros}"
export MPLCONFIGDIR="${MPLCONFIGDIR:-$CCC_PLANNER_ROOT/.cache/matplotlib}"
if [ -z "${DISPLAY:-}" ] && [ -z "${WAYLAND_DISPLAY:-}" ]; then
  export MPLBACKEND="${MPLBACKEND:-Agg}"
fi

unset -f _ccc_prepend
unset _ccc_venv
hash -r 2>/dev/null || true
