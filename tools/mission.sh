#!/usr/bin/env bash
# The main job: the headless simulated mission. Called by './pegasus mission [name:=value ...]' inside the
# workspace environment: simulated drones (PX4 + camera stand-ins) with their commanders and image servers, the
# GCS (planner, controller, image clients, the live map) and pegasus_mission playing the operator, all on a master
# of its own (pegasus_ros/launch/mission_sim.launch); then the report. The map: with the live map (the default)
# pegasus_live_map builds it during the flight and pegasus_mission waits for its final map before the launch ends;
# with live_map:=false (or when the live map left no final map) pegasus_map_builder builds it after the flight.
#
# The arguments are checked first (the launch file's own <arg>s, plus verbose:=true): a wrong one ends here with
# the reason and exit status 2, before anything starts. roslaunch's output and every node's log go to
# <output>/logs/ while pegasus_console shows the stages, the plan's figures and one live line per drone;
# verbose:=true shows roslaunch's output instead. Outputs in output/mission (PEGASUS_OUTPUT, or output_dir:=).
# Exit status: 0 when the mission completed (and the map was built), 1 otherwise, 2 for a bad argument, 130 when
# interrupted (Ctrl-C: the launch is shut down, the report still written).
set -eo pipefail
ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
LAUNCH=$ROOT/pegasus_ros/launch/mission_sim.launch
START=$(date +%s.%N)

checked=$(mktemp)
trap 'rm -f "$checked"' EXIT
python3 -m pegasus_ros.console.cli check "$LAUNCH" --output "${PEGASUS_OUTPUT:-$ROOT/output/mission}" \
  --shell "$checked" -- "$@" || exit $?
# PEGASUS_OUT, PEGASUS_VERBOSE, PEGASUS_NETWORK, PEGASUS_ORIGIN and PEGASUS_ARGS (the roslaunch arguments)
source "$checked"
OUT=$PEGASUS_OUT

# Each run starts with an empty output folder; the previous run's is kept as <folder>.previous.
if [ -d "$OUT" ] && [ -n "$(ls -A "$OUT")" ]; then
  rm -rf "$OUT.previous"
  mv "$OUT" "$OUT.previous"
fi
mkdir -p "$OUT/logs"

# A master of its own on a free port, so the mission never joins (or collides with) another roscore.
PORT=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
export ROS_MASTER_URI=http://127.0.0.1:$PORT
export ROS_LOG_DIR=$OUT/logs

stage() {  # a stage line as pegasus_console prints them: [mm:ss since the start] text
  printf '[%02d:%02d] %s\n' $((SECONDS / 60)) $((SECONDS % 60)) "$*"
}

status=0
interrupted=0
launch_args=(-p "$PORT" pegasus_ros mission_sim.launch output_dir:="$OUT" "${PEGASUS_ARGS[@]}")
if [ "$PEGASUS_VERBOSE" = true ]; then
  roslaunch "${launch_args[@]}" || status=$?
else
  roslaunch "${launch_args[@]}" > "$OUT/logs/roslaunch-screen.log" 2>&1 &
  launch=$!
  # Ctrl-C reaches this script and the console; roslaunch runs in the background, so pass it on
  trap 'interrupted=1; kill -INT "$launch" 2>/dev/null || true' INT TERM
  console=0
  rosrun pegasus_ros pegasus_console.py __name:=pegasus_console _network:="$PEGASUS_NETWORK" \
    _launch_pid:="$launch" _started:="$START" || console=$?
  if [ "$console" = 130 ]; then  # Ctrl-C, which the console caught (so the trap above may not have run)
    interrupted=1
    kill -INT "$launch" 2>/dev/null || true
  fi
  while :; do  # a trapped signal interrupts wait: wait again until roslaunch has shut everything down
    if wait "$launch"; then status=0; else status=$?; fi
    kill -0 "$launch" 2>/dev/null || break
  done
  trap - INT TERM
  if [ "$interrupted" = 1 ]; then
    stage "interrupted: the launch is shut down; logs in $OUT/logs"
  fi
fi

if [ -f "$OUT/mission_report.json" ]; then
  result=$(python3 -c 'import json, sys; print(json.load(open(sys.argv[1])).get("result"))' "$OUT/mission_report.json")
  status=0
  [ "$result" = completed ] || status=1
  python3 -c 'import json, sys; from pegasus_ros.console.format import links_lines
print("\n".join(links_lines(json.load(open(sys.argv[1])).get("links"))))' "$OUT/mission_report.json" || true
  # The map (thesis 3.3.5): the live map's, finished when the mission ended; otherwise structure from motion on
  # the mission's images, after the flight (PEGASUS_MAP=0 skips it).
  live_map_ok=0
  if [ "$PEGASUS_LIVE_MAP" = true ] && [ -f "$OUT/map/map_report.json" ]; then
    live_map_ok=1
    stage "map: the live map's, finished as the mission ended (pegasus_live_map; log in logs/latest/)"
    python3 - "$OUT/mission_report.json" <<'PY' || true
import json, sys
m = json.load(open(sys.argv[1])).get('live_map') or {}
print('        %s; ready %.1f s after the mission ended' % (m.get('message', 'final map written'), m.get('seconds') or 0.0))
PY
  elif [ "$PEGASUS_LIVE_MAP" = true ] && [ $status = 0 ] && [ "$interrupted" = 0 ]; then
    stage "map: the live map left no final map (see logs/latest/pegasus_live_map*.log): building it after the flight"
  fi
  if [ $status = 0 ] && [ "$interrupted" = 0 ] && [ "${PEGASUS_MAP:-1}" != 0 ] && [ "$live_map_ok" = 0 ]; then
    images=$(find "$OUT/images" -maxdepth 1 -name '*.jpeg' 2>/dev/null | wc -l)
    stage "map: structure from motion on the $images images (pegasus_map_builder, sfm engine; log in logs/map_builder.log)"
    map_command=(rosrun pegasus_ros pegasus_map_builder.py "$OUT/images" --out "$OUT/map"
                 --camera-file "$(rospack find pegasus_uav_ros)/calibration/sim_camera.yaml" --origin "$PEGASUS_ORIGIN")
    "${map_command[@]}" > "$OUT/logs/map_builder.log" 2>&1 &
    map_pid=$!
    trap 'kill -TERM "$map_pid" 2>/dev/null || true' INT TERM
    python3 -m pegasus_ros.console.cli follow "$OUT/logs/map_builder.log" --pid "$map_pid" --label map || true
    if wait "$map_pid"; then map_ok=0; else map_ok=$?; fi
    trap - INT TERM
    if [ "$map_ok" != 0 ]; then
      stage "map: building failed, see $OUT/logs/map_builder.log"
      status=1
    fi
  fi
  if [ -f "$OUT/map/map_report.json" ] && [ "${PEGASUS_MAP:-1}" != 0 ]; then
      python3 - "$OUT/map/map_report.json" <<'PY' || true
import json, sys
r = json.load(open(sys.argv[1]))
print('        %s of %s images registered, %s points, reprojection error %.2f px, %.1f cm/px'
      % (r.get('images_registered'), r.get('images_total'), r.get('points'),
         r.get('mean_reprojection_error_px') or 0.0, 100.0 * (r.get('ground_sampling_distance_m') or 0.0)))
PY
  fi
  stage "report: plan and flight figures, tracks for Google Earth and QGIS"
  rosrun pegasus_ros pegasus_report.py "$OUT" || status=1
  summary="mission $result"
  [ -f "$OUT/map/orthophoto.tif" ] && summary="$summary; map $OUT/map/orthophoto.tif"
  [ -f "$OUT/report/index.html" ] && summary="$summary; report $OUT/report/index.html"
  stage "$summary"
else
  stage "no mission report was written: see $OUT/logs (roslaunch-screen.log, latest/)"
  status=1
fi
[ "$interrupted" = 1 ] && status=130
exit $status
