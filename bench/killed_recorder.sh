#!/usr/bin/env bash
# What a recorder killed with SIGKILL costs a lockstep run, inside a loopback-only network
# namespace: the same run unrecorded, then with `rodr-bag record` beside it, killed KILL_AFTER_S
# seconds after the plant started (RustDDS keeps its readers matched for its 50 s lease).
#   [RODR_PLANT_ARGS='-p name:=value ...'] bench/killed_recorder.sh [SIMULATED_SECONDS=40] [KILL_AFTER_S=3]
# Prints one JSON line: each run's wall time (the plant's summary), their ratio, the killed run's
# longest and p99 round trip, its resends and both nodes' writer renewals.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
if [ "${RODR_IN_NETNS:-}" != 1 ]; then exec "$root/launch_scripts/netns.sh" "$0" "$@"; fi
sim_s="${1:-40}"
kill_after="${2:-3}"
bin="$root/target/release"
tmp="$(mktemp -d)"
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$tmp"' EXIT
export ROS_LOCALHOST_ONLY=1

# run NAME DOMAIN RECORD: one lockstep run; RECORD=1 starts a recorder and kills it.
run() {
  local name=$1 record=$3
  export ROS_DOMAIN_ID=$2
  "$bin/rodr_controller" --ros-args -p use_sim_time:=true >"$tmp/$name.ctl.out" 2>"$tmp/$name.ctl.err" &
  local ctl=$! rec=
  local readers=1
  if [ "$record" = 1 ]; then
    "$bin/rodr-bag" --quiet record -o "$tmp/$name.mcap" >"$tmp/$name.rec.out" 2>&1 &
    rec=$!
    readers=2
  fi
  "$bin/arm_plant_sim" --ros-args -p use_sim_time:=true -p "duration_s:=$sim_s" \
    -p "wait_for_readers:=$readers" ${RODR_PLANT_ARGS:-} >"$tmp/$name.plant.out" 2>"$tmp/$name.plant.err" &
  local plant=$!
  if [ -n "$rec" ]; then
    # From the plant's first sample (its log says when it starts), then the kill.
    until grep -q "starting at sample 0" "$tmp/$name.plant.err" 2>/dev/null; do
      kill -0 "$plant" 2>/dev/null || { cat "$tmp/$name.plant.err" >&2; exit 1; }
      sleep 0.05
    done
    sleep "$kill_after"
    kill -KILL "$rec"
  fi
  wait "$plant"
  kill -INT "$ctl"; wait "$ctl" || true
}
run quiet 81 0
run killed 82 1
python3 - "$tmp/quiet.plant.out" "$tmp/killed.plant.out" "$tmp/killed.ctl.out" "$kill_after" <<'PY'
import json, sys
last = lambda p: json.loads(open(p).read().strip().splitlines()[-1])
quiet, killed, ctl = last(sys.argv[1]), last(sys.argv[2]), last(sys.argv[3])
print(json.dumps({
    "simulated_s": killed["simulated_s"], "kill_after_s": float(sys.argv[4]),
    "unrecorded_wall_s": quiet["wall_time_s"], "killed_wall_s": killed["wall_time_s"],
    "wall_ratio": round(killed["wall_time_s"] / quiet["wall_time_s"], 2),
    "killed_round_trip_max_us": killed["round_trip"]["max_us"],
    "killed_round_trip_p99_us": killed["round_trip"]["p99_us"],
    "resends": killed["resends"],
    "writer_renewals": {"plant": killed["writer_renewals"], "controller": ctl["writer_renewals"]}}))
PY
