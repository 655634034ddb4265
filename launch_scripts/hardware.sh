#!/usr/bin/env bash
# The RODR controller alone, in real time, for an arm driven by a hardware driver that speaks the
# driver contract of the README (/joint_states in, /motor_voltages out).
#
#   launch_scripts/hardware.sh --params-file FILE [--record DIR] [-- EXTRA_ROS_ARGS...]
#
# FILE is a ROS 2 params file with a `rodr_controller:` section (joint_names, nominal model,
# trajectory, voltage_limit_v, state_timeout_s); see launch_scripts/params/hardware-example.yaml.
# Uses the host network (a driver is another process or machine); ROS_DOMAIN_ID and
# ROS_LOCALHOST_ONLY / ROS_AUTOMATIC_DISCOVERY_RANGE are taken from the environment.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/.." && pwd)"
bin="${RODR_BIN:-$root/target/release}"
params=""; record=""; extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    --params-file) params="$2"; shift 2 ;;
    --record) record="$2"; shift 2 ;;
    --) shift; extra=("$@"); break ;;
    -h|--help) sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "hardware.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
[ -n "$params" ] || { echo "hardware.sh: --params-file FILE is required" >&2; exit 2; }
[ -f "$params" ] || { echo "hardware.sh: $params not found" >&2; exit 2; }
[ -x "$bin/rodr_controller" ] || { echo "hardware.sh: build first: cargo build --release --workspace" >&2; exit 2; }
rec_pid=""
cleanup() { [ -n "$rec_pid" ] && kill -INT "$rec_pid" 2>/dev/null && wait "$rec_pid" 2>/dev/null; true; }
trap cleanup EXIT
if [ -n "$record" ]; then
  mkdir -p "$record"
  "$bin/rodr-bag" --quiet record -o "$record/$(date +%Y%m%d-%H%M%S)-hardware.mcap" &
  rec_pid=$!
fi
"$bin/rodr_controller" --ros-args --params-file "$params" -p use_sim_time:=false "${extra[@]}"
