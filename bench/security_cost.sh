#!/usr/bin/env bash
# What SROS2 security costs the lockstep node pair: the same paper-sim1 run unsecured and secured
# (make_keystore.sh's keystore: RTPS messages encrypted, payload protection NONE; Enforce), N runs
# each alternating, inside a loopback-only network namespace.
#   bench/security_cost.sh [SIMULATED_SECONDS=10] [RUNS=3]
# Prints one JSON line per run: mode, samples/s, round trip p50/p99 (plant), plant and controller
# CPU seconds, and the time from start to the plant's first sample (discovery + handshake).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
if [ "${RODR_IN_NETNS:-}" != 1 ]; then exec "$root/launch_scripts/netns.sh" "$0" "$@"; fi
sim_s="${1:-10}"; runs="${2:-3}"
bin="$root/target/release"
tmp="$(mktemp -d)"
trap 'kill $(jobs -p) 2>/dev/null || true; rm -rf "$tmp"' EXIT
"$root/launch_scripts/make_keystore.sh" "$tmp/ks" >/dev/null
export ROS_DOMAIN_ID=78 ROS_LOCALHOST_ONLY=1
cpu_s() { awk '{print ($14 + $15) / 100}' "/proc/$1/stat"; }
one() { # mode: unsecured | secured
  local sec=() ctl_enc=() plant_enc=()
  if [ "$1" = secured ]; then
    sec=(ROS_SECURITY_ENABLE=true ROS_SECURITY_STRATEGY=Enforce "ROS_SECURITY_KEYSTORE=$tmp/ks")
    ctl_enc=(--enclave /rodr/rodr_controller); plant_enc=(--enclave /rodr/arm_plant_sim)
  fi
  env "${sec[@]}" "$bin/rodr_controller" --ros-args -p use_sim_time:=true "${ctl_enc[@]}" \
    >"$tmp/ctl.out" 2>"$tmp/ctl.err" &
  local ctl=$! t0; t0=$(date +%s.%N)
  env "${sec[@]}" "$bin/arm_plant_sim" --ros-args -p use_sim_time:=true -p "duration_s:=$sim_s" \
    "${plant_enc[@]}" >"$tmp/plant.out" 2>"$tmp/plant.err" &
  local plant=$! pcpu=0
  while kill -0 $plant 2>/dev/null; do pcpu=$(cpu_s $plant 2>/dev/null || echo "$pcpu"); sleep 0.05; done
  wait $plant
  local ccpu; ccpu=$(cpu_s $ctl)
  kill -INT $ctl; wait $ctl || true
  local first; first=$(grep -m1 'starting at sample 0' "$tmp/plant.err" | sed -E 's/^\[[A-Z]+\] \[([0-9.]+)\].*/\1/')
  python3 - "$1" "$(tail -n 1 "$tmp/plant.out")" "$pcpu" "$ccpu" "$t0" "${first:-0}" <<'PY'
import json, sys
mode, p, pcpu, ccpu, t0, first = sys.argv[1], json.loads(sys.argv[2]), *map(float, sys.argv[3:])
print(json.dumps({"mode": mode, "samples": p["samples"], "samples_per_s": p["samples_per_s"],
    "round_trip_p50_us": p["round_trip"]["p50_us"], "round_trip_p99_us": p["round_trip"]["p99_us"],
    "plant_cpu_s": round(pcpu, 2), "controller_cpu_s": round(ccpu, 2),
    "start_to_first_sample_s": round(first - t0, 2) if first else None}))
PY
}
for _ in $(seq "$runs"); do one unsecured; one secured; done
