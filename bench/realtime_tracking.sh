#!/usr/bin/env bash
# Real-time tracking of the simulated pair, measured from the ground truth (`rodr-bag report` of a
# recording: every plant joint state against q_d at its stamp), RUNS runs of DURATION seconds.
# Prints one JSON line per run (tracking, voltages, the plant's watchdog, the controller's
# lateness and state age, sample-to-actuation delay) and keeps each run's bag and logs.
#
#   bench/realtime_tracking.sh [--runs N=3] [--duration S=60] [--busy] [--two-hosts [--loss-permille P=5]]
#                              [--ctl 'ARGS'] [--plant 'ARGS'] [--out DIR] [--secure]
#
#   --busy        a busy loop on one core beside the pair (a loaded machine)
#   --two-hosts   controller (with the recorder) and plant in two network namespaces joined by a
#                 veth pair (198.18.0.1 and .2, the benchmarking range; nothing leaves them), with
#                 P per mille random packet loss in each direction (nftables)
#   --ctl, --plant  extra `-p name:=value` words for the controller's / plant's --ros-args
#   --chrt PRIO   run both nodes' every thread (DDS's included) under SCHED_FIFO PRIO
#   --secure      SROS2 security on every process (Enforce; their enclaves of a keystore that
#                 launch_scripts/make_keystore.sh builds in OUT/keystore)
# Without --two-hosts everything runs in one loopback-only namespace (launch_scripts/netns.sh).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
runs=3 dur=60 busy=0 two=0 loss=5 ctl_args="" plant_args="" out="" chrt=() secure=0
orig=("$@")
while [ $# -gt 0 ]; do
  case "$1" in
    --runs) runs="$2"; shift 2 ;;
    --duration) dur="$2"; shift 2 ;;
    --busy) busy=1; shift ;;
    --two-hosts) two=1; shift ;;
    --loss-permille) loss="$2"; shift 2 ;;
    --ctl) ctl_args="$2"; shift 2 ;;
    --plant) plant_args="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --chrt) chrt=(chrt -f "$2"); shift 2 ;;
    --secure) secure=1; shift ;;
    -h|--help) sed -n '2,19p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "realtime_tracking.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
if [ "$two" = 0 ] && [ "${RODR_IN_NETNS:-}" != 1 ]; then
  exec "$root/launch_scripts/netns.sh" "$0" "${orig[@]}"
fi
bin="$root/target/release"
for b in rodr_controller arm_plant_sim rodr-bag; do
  [ -x "$bin/$b" ] || { echo "build first: cargo build --release --workspace ($b missing)" >&2; exit 2; }
done
out="${out:-$(mktemp -d /tmp/rodr-rt-XXXXXX)}"
mkdir -p "$out"
# enclave NAME: the --ros-args words giving a process its enclave (none unless --secure).
enclave() { [ "$secure" = 1 ] && echo "--enclave /rodr/$1" || true; }
if [ "$secure" = 1 ]; then
  [ -d "$out/keystore/enclaves" ] || "$root/launch_scripts/make_keystore.sh" "$out/keystore" >/dev/null
  export ROS_SECURITY_ENABLE=true ROS_SECURITY_STRATEGY=Enforce ROS_SECURITY_KEYSTORE="$out/keystore"
fi
nsA="rodr-plant-$$" nsB="rodr-ctl-$$"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
  if [ "$two" = 1 ]; then ip netns del "$nsA" 2>/dev/null || true; ip netns del "$nsB" 2>/dev/null || true; fi
}
trap cleanup EXIT
trap 'exit 130' INT TERM

two_hosts_up() {
  ip netns add "$nsA"; ip netns add "$nsB"
  ip link add "va$$" type veth peer name "vb$$"
  ip link set "va$$" netns "$nsA"; ip link set "vb$$" netns "$nsB"
  local ns dev addr
  for ns in "$nsA:va$$:198.18.0.1" "$nsB:vb$$:198.18.0.2"; do
    IFS=: read -r ns dev addr <<<"$ns"
    ip -n "$ns" link set lo up
    ip -n "$ns" addr add "$addr/30" dev "$dev"
    ip -n "$ns" link set "$dev" up multicast on
    ip -n "$ns" route add 224.0.0.0/4 dev "$dev"
    if [ "$loss" -gt 0 ]; then
      ip netns exec "$ns" nft add table inet rodr_lossy
      ip netns exec "$ns" nft add chain inet rodr_lossy out '{ type filter hook output priority 0; }'
      ip netns exec "$ns" nft add rule inet rodr_lossy out oifname "$dev" numgen random mod 1000 "< $loss" drop
    fi
  done
}
# in_ns plant|ctl CMD...: replaces the (sub)shell with CMD on that "host" (signals reach CMD).
in_ns() {
  local host="$1"; shift
  if [ "$two" = 1 ]; then
    local ns="$nsB"; [ "$host" = plant ] && ns="$nsA"
    exec ip netns exec "$ns" "$@"
  else
    exec "$@"
  fi
}

one_run() {
  local i="$1" dir="$out/run$1"
  mkdir -p "$dir"
  local domain=$((60 + i))
  if [ "$two" = 1 ]; then export -n ROS_LOCALHOST_ONLY 2>/dev/null || true; unset ROS_LOCALHOST_ONLY
  else export ROS_LOCALHOST_ONLY=1; fi
  export ROS_DOMAIN_ID=$domain
  # shellcheck disable=SC2046
  in_ns ctl "$bin/rodr-bag" --quiet record -o "$dir/run.mcap" --scenario realtime \
    $( [ "$secure" = 1 ] && echo "--ros-args $(enclave rodr_bag)" ) >"$dir/rec.out" 2>"$dir/rec.err" &
  local rec=$!; pids+=("$rec")
  # shellcheck disable=SC2086
  in_ns ctl "${chrt[@]}" "$bin/rodr_controller" --ros-args $ctl_args $(enclave rodr_controller) >"$dir/ctl.out" 2>"$dir/ctl.err" &
  local ctl=$!; pids+=("$ctl")
  local busy_pid=""
  if [ "$busy" = 1 ]; then (while :; do :; done) & busy_pid=$!; pids+=("$busy_pid"); fi
  # shellcheck disable=SC2086
  (in_ns plant "${chrt[@]}" "$bin/arm_plant_sim" --ros-args -p "duration_s:=$dur" $plant_args $(enclave arm_plant_sim) >"$dir/plant.out" 2>"$dir/plant.err") || true
  [ -n "$busy_pid" ] && kill "$busy_pid" 2>/dev/null || true
  kill -INT "$ctl" "$rec" 2>/dev/null || true
  wait "$ctl" || true
  wait "$rec" || true
  "$bin/rodr-bag" --quiet report --json "$dir/run.mcap" >"$dir/summary.json" 2>"$dir/report.err" || true
  python3 "$root/bench/run_row.py" "$dir" "$i"
}

[ "$two" = 1 ] && two_hosts_up
for i in $(seq 1 "$runs"); do one_run "$i"; done
