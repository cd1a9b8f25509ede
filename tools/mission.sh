#!/usr/bin/env bash
# The main job: the headless simulated mission. Called by './pegasus mission' inside the workspace
# environment. The mission stack (planner, simulated drones, controller, images, map) lands issue by
# issue; until the flight layers exist this runs what there is and says so.
set -eo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
OUT=${PEGASUS_OUTPUT:-$ROOT/output/mission}
mkdir -p "$OUT"

# A master of its own on a free port, so the mission never joins (or collides with) another roscore.
PORT=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
export ROS_MASTER_URI=http://127.0.0.1:$PORT

echo "[pegasus mission] not yet a flight: the simulation and mission layers have not landed."
echo "[pegasus mission] running what exists: pegasus_fov for the simulated camera at 30 m."
roslaunch -p "$PORT" pegasus_uav_ros fov.launch camera_file:="$ROOT/calibration/sim_camera.yaml" height:=30 \
  2>&1 | tee "$OUT/fov.log"
echo "[pegasus mission] outputs in $OUT"
