#!/usr/bin/env bash
# One-time (idempotent) set-up of hil-fault-lab on a fresh machine.
#  - Python 3.12 venv in .venv (pyenv's 3.12 here, else python3.12 on PATH; with /opt/ros/jazzy
#    present the venv sees the system packages and ROS comes from there instead of wheels)
#  - pinned ROS 2 Jazzy wheels + Python deps (requirements/)
#  - repairs the CMake exports of the wheels that hard-code the build container's include paths
#  - colcon build of the workspace (install/)
# A second run with nothing changed only checks stamps and rebuilds incrementally (< 30 s).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
VENV="$ROOT/.venv"
log() { printf '[setup] %s\n' "$*"; }

use_system_ros=""
if [ -f /opt/ros/jazzy/setup.bash ] && [ -z "${HIL_USE_WHEELS:-}" ]; then use_system_ros=1; fi

find_python() {
  if [ -n "${HIL_PYTHON:-}" ]; then echo "$HIL_PYTHON"; return; fi
  if [ -n "$use_system_ros" ] && command -v python3 >/dev/null && python3 -c 'import sys; sys.exit(sys.version_info[:2] != (3, 12))'; then
    command -v python3; return
  fi
  if command -v pyenv >/dev/null 2>&1; then
    for v in $(pyenv versions --bare 2>/dev/null | grep -E '^3\.12(\.|$)' | sort -V -r); do
      p="$(pyenv root)/versions/$v/bin/python3.12"; [ -x "$p" ] && { echo "$p"; return; }
    done
  fi
  for p in "$HOME"/.pyenv/versions/3.12*/bin/python3.12 /root/.pyenv/versions/3.12*/bin/python3.12; do
    [ -x "$p" ] && { echo "$p"; return; }
  done
  command -v python3.12 2>/dev/null && return
  echo "no CPython 3.12 found: ROS 2 Jazzy needs it (install python3.12 or set HIL_PYTHON)" >&2
  exit 1
}

if [ ! -x "$VENV/bin/python" ]; then
  PY="$(find_python)"
  log "creating venv with $PY"
  if [ -n "$use_system_ros" ]; then "$PY" -m venv --system-site-packages "$VENV"; else "$PY" -m venv "$VENV"; fi
fi
PIP=("$VENV/bin/python" -m pip --disable-pip-version-check -q)

# -- dependencies, keyed on the requirement files
req_files=(requirements/*.txt)
for f in src/*/requirements.txt; do [ -f "$f" ] && req_files+=("$f"); done
req_hash="$(cat "${req_files[@]}" | sha256sum | cut -c1-16)${use_system_ros:+-system}"
stamp="$VENV/.hil-deps-$req_hash"
if [ ! -f "$stamp" ]; then
  log "installing Python dependencies (pinned)"
  if [ -z "$use_system_ros" ]; then
    "${PIP[@]}" install -c requirements/ros-jazzy-lock.txt -r requirements/ros-jazzy.txt
  fi
  extra=()
  for f in src/*/requirements.txt; do if [ -f "$f" ]; then extra+=(-r "$f"); fi; done
  "${PIP[@]}" install -r requirements/python.txt ${extra[@]+"${extra[@]}"}
  if [ -z "$use_system_ros" ]; then
    # The wheels' rosidl_generator_py exports name /opt/python/cp312-cp312/...: point them here.
    pyinc="$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')"
    npinc="$("$VENV/bin/python" -c 'import numpy; print(numpy.get_include())')"
    n=0
    for f in "$VENV"/share/*/cmake/*rosidl_generator_pyExport.cmake; do
      [ -f "$f" ] || continue
      if grep -q '/opt/python/cp312-cp312' "$f"; then
        sed -i -E "s#/opt/python/cp312-cp312/include/python3\.12#${pyinc}#g; s#/opt/python/cp312-cp312/lib/python3\.12/site-packages/numpy/_core/include#${npinc}#g" "$f"
        n=$((n + 1))
      fi
    done
    log "repaired $n CMake export files"
    if grep -lq '/opt/python/cp312-cp312' "$VENV"/share/*/cmake/*.cmake 2>/dev/null; then
      echo "[setup] CMake files still name /opt/python/cp312-cp312:" >&2
      grep -l '/opt/python/cp312-cp312' "$VENV"/share/*/cmake/*.cmake >&2; exit 1
    fi
  fi
  rm -f "$VENV"/.hil-deps-*
  touch "$stamp"
fi

# -- workspace build (colcon is incremental)
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
log "colcon build"
mkdir -p "$ROOT/log"
# src/compat/tf2_msgs stands in for tf2_msgs only where none is installed (the wheels have none)
skip=()
if python -c 'import tf2_msgs.msg' 2>/dev/null && [ ! -d "$ROOT/install/tf2_msgs" ]; then skip=(--packages-skip tf2_msgs); fi
colcon --log-base "$ROOT/log/colcon" build --base-paths src --symlink-install ${skip[@]+"${skip[@]}"} \
  --event-handlers console_cohesion- status- summary- \
  --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$VENV/bin/python" >"$ROOT/log/colcon-build.log" 2>&1 \
  || { tail -40 "$ROOT/log/colcon-build.log" >&2; echo "[setup] colcon build failed (log/colcon-build.log)" >&2; exit 1; }
bash -c 'source "$1/scripts/env.sh" && python -c "from hil_msgs.srv import InjectFault"' _ "$ROOT" \
  || { echo "[setup] hil_msgs does not import after the build" >&2; exit 1; }
log "ready: source scripts/env.sh"
