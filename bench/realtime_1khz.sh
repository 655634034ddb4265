#!/usr/bin/env bash
# The node pair in real time at 1 kHz for DURATION seconds (default 60), inside a loopback-only
# network namespace: the controller's state age at its step and response time (p50/p99/max), gaps,
# and CPU % and peak RSS of each node (from /proc). Tracking: bench/realtime_tracking.sh.
#   bench/realtime_1khz.sh [DURATION_S=60] [ROS_ARGS...]   (ROS_ARGS go to both nodes, e.g.
#   --params-file launch_scripts/params/realtime.yaml)
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
if [ "${RODR_IN_NETNS:-}" != 1 ]; then exec "$root/launch_scripts/netns.sh" "$0" "$@"; fi
dur="${1:-60}"
shift || true
extra=("$@")
bin="$root/target/release"
tmp="$(mktemp -d)"
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$tmp"' EXIT
export ROS_DOMAIN_ID=78 ROS_LOCALHOST_ONLY=1
"$bin/rodr_controller" --ros-args "${extra[@]}" >"$tmp/ctl.out" 2>"$tmp/ctl.err" &
ctl=$!
"$bin/arm_plant_sim" --ros-args -p "duration_s:=$dur" "${extra[@]}" >"$tmp/plant.out" 2>"$tmp/plant.err" &
plant=$!
hz=$(getconf CLK_TCK)
cpu() { awk '{print $14 + $15}' "/proc/$1/stat" 2>/dev/null || echo 0; }
rss() { awk '/VmRSS/ {print $2}' "/proc/$1/status" 2>/dev/null || echo 0; }
sleep 2 # let both start; the CPU window below covers the steady state
c0=$(cpu $ctl); p0=$(cpu $plant); t0=$(date +%s.%N)
max_c=0; max_p=0
while kill -0 $plant 2>/dev/null; do
  c=$(rss $ctl); p=$(rss $plant)
  [ "${c:-0}" -gt "$max_c" ] && max_c=$c
  [ "${p:-0}" -gt "$max_p" ] && max_p=$p
  c1=$(cpu $ctl); p1=$(cpu $plant); t1=$(date +%s.%N)
  sleep 1
done
kill -INT $ctl; wait $ctl || true
wait $plant || true
python3 - "$hz" "$c0" "$c1" "$p0" "$p1" "$t0" "$t1" "$max_c" "$max_p" "$(tail -n 1 "$tmp/ctl.out")" "$(tail -n 1 "$tmp/plant.out")" <<'PY'
import json, sys
hz, c0, c1, p0, p1, t0, t1 = map(float, sys.argv[1:8])
max_c, max_p = int(sys.argv[8]), int(sys.argv[9])
ctl, plant = json.loads(sys.argv[10]), json.loads(sys.argv[11])
wall = t1 - t0
print(json.dumps({
    "duration_s": plant.get("wall_time_s"), "controller_received": ctl["received"], "commanded": ctl["commanded"],
    "state_age": ctl["state_age"], "response": ctl["response"], "gaps": ctl["gaps"],
    "missed_samples": ctl["missed_samples"], "stale_commands": ctl["stale_commands"],
    "controller_cpu_percent": round(100 * (c1 - c0) / hz / wall, 1),
    "plant_cpu_percent": round(100 * (p1 - p0) / hz / wall, 1),
    "controller_rss_mb": round(max_c / 1024, 1), "plant_rss_mb": round(max_p / 1024, 1),
    "plant_commands_received": plant["commands_received"], "plant_watchdog_substeps": plant["watchdog_substeps"]}))
PY
