#!/usr/bin/env bash
# Lockstep throughput of the node pair over DDS, measured in the same run as Cyclone DDS's own
# ddsperf ping/pong (the anchor), inside a loopback-only network namespace.
#   [RODR_SPIN_US=0] bench/lockstep_throughput.sh [SIMULATED_SECONDS=20]
# RODR_SPIN_US: both nodes' realtime.spin_us (in lockstep: a yielding spin for the answer after
# each publish). Prints one JSON line: ddsperf round trips/s and median, our samples/s, ratio, and
# the round trip and its hops as p50/p99/max µs, each measured over the same run's samples: the
# joint state from its publication to the controller's take, the take to the answer's
# publication, the command from its publication to the plant's take (DDS source timestamps; one
# clock), and the plant's whole round trip (its publish to its take).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
if [ "${RODR_IN_NETNS:-}" != 1 ]; then exec "$root/launch_scripts/netns.sh" "$0" "$@"; fi
sim_s="${1:-20}"
spin_us="${RODR_SPIN_US:-0}"
bin="$root/target/release"
tmp="$(mktemp -d)"
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$tmp"' EXIT
command -v ddsperf >/dev/null || { echo "ddsperf missing: apt-get install cyclonedds-tools" >&2; exit 2; }
export CYCLONEDDS_URI='<General><Interfaces><NetworkInterface name="lo" multicast="true"/></Interfaces></General>'
ddsperf -D 12 pong >"$tmp/pong" 2>&1 &
ddsperf -D 10 ping >"$tmp/ping" 2>&1
wait
# ddsperf prints one line per second: "... 50% 45.6us ... cnt N"; skip the first (discovery) second.
dds=$(grep -E ' cnt [0-9]+' "$tmp/ping" | tail -n +2 | sed -E 's/.* 50% ([0-9.]+)us.* cnt ([0-9]+).*/\1 \2/' |
  awk '{m+=$1; c+=$2; n++} END {if (n) printf "%.0f %.1f", c/n, m/n; else print "0 0"}')
dds_rate=${dds% *}; dds_median=${dds#* }
export ROS_DOMAIN_ID=77 ROS_LOCALHOST_ONLY=1
"$bin/rodr_controller" --ros-args -p use_sim_time:=true -p "realtime.spin_us:=$spin_us" \
  >"$tmp/ctl.out" 2>"$tmp/ctl.err" &
ctl=$!
"$bin/arm_plant_sim" --ros-args -p use_sim_time:=true -p "duration_s:=$sim_s" \
  -p "realtime.spin_us:=$spin_us" >"$tmp/plant.out" 2>"$tmp/plant.err"
kill -INT $ctl; wait $ctl || true
ours=$(tail -n 1 "$tmp/plant.out")
ctl_summary=$(tail -n 1 "$tmp/ctl.out")
python3 - "$dds_rate" "$dds_median" "$ours" "$ctl_summary" "$spin_us" <<'PY'
import json, sys
dds_rate, dds_median = float(sys.argv[1]), float(sys.argv[2])
ours, ctl, spin_us = json.loads(sys.argv[3]), json.loads(sys.argv[4]), int(sys.argv[5])
hop = lambda h: h and [h["p50_us"], h["p99_us"], h["max_us"]]  # None: a build without the hop
print(json.dumps({
    "spin_us": spin_us,
    "ddsperf_roundtrips_per_s": dds_rate, "ddsperf_median_us": dds_median,
    "lockstep_samples_per_s": ours["samples_per_s"], "samples": ours["samples"],
    "ratio_to_ddsperf": round(ours["samples_per_s"] / dds_rate, 3) if dds_rate else None,
    "round_trip_us": hop(ours["round_trip"]), "state_hop_us": hop(ctl.get("state_hop")),
    "answer_us": hop(ctl.get("answer")), "command_hop_us": hop(ours.get("command_hop"))}))
PY
