#!/usr/bin/env bash
# The RODR controller alone, in real time, for an arm driven by a hardware driver that speaks the
# driver contract of the README (/joint_states in, /motor_voltages out).
#
#   launch_scripts/hardware.sh --params-file FILE [--record DIR] [--view [--view-address HOST:PORT]]
#                              [-- EXTRA_ROS_ARGS...]
#
# FILE is a ROS 2 params file with a `rodr_controller:` section (joint_names, nominal model,
# trajectory, voltage_limit_v, state_timeout_s); see launch_scripts/params/hardware-example.yaml.
# Uses the host network (a driver is another process or machine); ROS_DOMAIN_ID and
# ROS_LOCALHOST_ONLY / ROS_AUTOMATIC_DISCOVERY_RANGE are taken from the environment.
# --record DIR: rodr-bag records into DIR/<time>-hardware.mcap (its log beside it); the
# controller starts only once the recorder runs, and if the recorder dies the controller is
# stopped and the script exits 1. --view: rodr-view serves the run live (default ws://127.0.0.1:8765;
# layout docs/foxglove/rodr.json) from before the controller starts; its address is printed; it
# stops with the controller. Ctrl-C stops both cleanly (exit 130; SIGTERM 143); a process
# that does not stop within 10 s (RODR_STOP_GRACE_S) is killed.
# If the script itself is killed (SIGKILL included), each of its processes gets one SIGTERM at once
# (Linux's parent-death signal) and stops as cleanly; started with SIGINT ignored (a background
# job of a non-interactive shell), it says that Ctrl-C cannot stop it.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/.." && pwd)"
bin="${RODR_BIN:-$root/target/release}"
script=hardware.sh
# shellcheck source=launch_scripts/procs.sh
. "$here/procs.sh"
params=""; record=""; extra=(); view=0; view_address=127.0.0.1:8765
while [ $# -gt 0 ]; do
  case "$1" in
    --params-file|--record|--view-address) need_value "$1" $# ;;
  esac
  case "$1" in
    --params-file) params="$2"; shift 2 ;;
    --record) record="$2"; shift 2 ;;
    --view) view=1; shift ;;
    --view-address) view_address="$2"; shift 2 ;;
    --) shift; extra=("$@"); break ;;
    -h|--help) usage_from_header "$0"; exit 0 ;;
    *) echo "hardware.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
[ -n "$params" ] || { echo "hardware.sh: --params-file FILE is required" >&2; exit 2; }
[ -f "$params" ] || { echo "hardware.sh: $params not found" >&2; exit 2; }
[ -x "$bin/rodr_controller" ] || { echo "hardware.sh: build first: cargo build --release --workspace" >&2; exit 2; }
if [ "$view" = 1 ] && [ ! -x "$bin/rodr-view" ]; then
  echo "hardware.sh: $bin/rodr-view is missing: build first: cargo build --release --workspace" >&2; exit 2
fi

if [ -n "$record" ]; then
  mkdir -p "$record"
  name="$(date +%Y%m%d-%H%M%S)-hardware"
  start recorder "$record" "$bin/rodr-bag" --quiet record -o "$record/$name.mcap"
  # The recorder says "recording ..." once its readers exist.
  wait_for_log 0 '^recording ' 60 "it started"
  echo "hardware.sh: recording to $record/$name.mcap (log: $record/recorder.err)"
fi
logs="$(mktemp -d)"
view_index=""
if [ "$view" = 1 ]; then
  view_index=${#pids[@]}
  start view "$logs" "$bin/rodr-view" --address "$view_address"
  wait_for_log "$view_index" 'serving ' 60 "it served"
  echo "hardware.sh: view: $(grep -Eo 'ws://[^ ]+' "$logs/view.err" | head -n 1) (Foxglove: Open connection → Foxglove WebSocket; layout docs/foxglove/rodr.json; log: $logs/view.err)"
fi
start controller "$logs" "$bin/rodr_controller" --ros-args --params-file "$params" -p use_sim_time:=false "${extra[@]}"
ctl=$(( ${#pids[@]} - 1 ))
tail -f --pid="$$" "$logs/controller.err" >&2 &
tailer=$!
# Until the controller ends; a recorder that dies stops it.
while alive "$ctl"; do
  if [ -n "$record" ] && ! alive 0; then
    set +e; wait "${pids[0]}"; status=$?; set -e
    pids[0]=""
    echo "hardware.sh: the recorder exited with status $status; stopping the controller. Its last log lines:" >&2
    tail -n 15 "$record/recorder.err" >&2 || true
    stop "$ctl"
    kill "$tailer" 2>/dev/null || true
    exit 1
  fi
  sleep 0.2
done
set +e; wait "${pids[$ctl]}"; ctl_status=$?; set -e
pids[$ctl]=""
kill "$tailer" 2>/dev/null || true
cat "$logs/controller.out"
if [ -n "$view_index" ]; then stop "$view_index"; fi
if [ -n "$record" ]; then stop 0; fi
exit "$ctl_status"
