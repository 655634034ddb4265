#!/usr/bin/env bash
# Runs one of the paper's simulations on the node pair (arm_plant_sim + rodr_controller as separate
# processes over DDS), records it with rodr-bag, and writes the summary and the figures beside the
# bag in a new run folder:  runs/<time>-<scenario>/{run.mcap, summary.json, summary.txt, fig*.png, logs/}
#
#   launch_scripts/paper_sim.sh [--scenario paper-sim1|paper-sim2|paper-sim3] [--duration S] [--seed N]
#                               [--realtime] [--params-file FILE] [--out DIR] [--lan] [--host-network]
#                               [--secure [--keystore DIR]] [--view [--view-address HOST:PORT]]
#
# By default everything runs inside a private network namespace with only loopback (DDS cannot
# leave the machine) and with localhost-only discovery. --host-network keeps the host's network
# namespace (so ROS 2 tools on this machine can see the run; discovery stays on loopback), --lan
# also lets DDS use the LAN. ROS_DOMAIN_ID is used if set, else one of the run's own (1-101, in the
# range ROS recommends on Linux).
# --secure runs every process with SROS2 security (ROS_SECURITY_ENABLE=true, ROS_SECURITY_STRATEGY=Enforce)
# and its own enclave (/rodr/rodr_controller, /rodr/arm_plant_sim, /rodr/rodr_bag) of a keystore that
# make_keystore.sh builds in a temporary directory (removed at the end), or of --keystore DIR (built
# there if DIR/enclaves does not exist, else used as it is). A process refused by security exits 2.
# --view starts rodr-view beside the pair (the run's live Foxglove view, default ws://127.0.0.1:8765;
# open it with docs/foxglove/rodr.json) and prints its address; it ends with the run. A viewer must
# reach its port, so --view runs in the host's network namespace (as --host-network: discovery stays
# on loopback).
# If a process dies, the others are stopped, the script says which one died and why, and exits 1.
# If the recorder lost samples (its summary or `rodr-bag report` says so), the figures are still
# written and the script exits 1. Ctrl-C stops the run cleanly (the bag is finished) and exits 130,
# SIGTERM 143; a process that does not stop within 10 s (RODR_STOP_GRACE_S) is killed.
# If the script itself is killed (SIGKILL included), each of its processes gets one SIGTERM at once
# (Linux's parent-death signal) and stops as cleanly; started with SIGINT ignored (a background
# job of a non-interactive shell), it says that Ctrl-C cannot stop it.
set -euo pipefail

here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/.." && pwd)"
scenario=paper-sim1
duration=""
seed=""
realtime=0
params_file=""
out="$root/runs"
lan=0
host_network=0
secure=0
keystore=""
view=0
view_address=127.0.0.1:8765

script=paper_sim.sh
# shellcheck source=launch_scripts/procs.sh
. "$here/procs.sh"
while [ $# -gt 0 ]; do
  case "$1" in
    --scenario|--duration|--seed|--params-file|--out|--keystore|--view-address) need_value "$1" $# ;;
  esac
  case "$1" in
    --scenario) scenario="$2"; shift 2 ;;
    --duration) duration="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    --realtime) realtime=1; shift ;;
    --params-file) params_file="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --lan) lan=1; host_network=1; shift ;;
    --host-network) host_network=1; shift ;;
    --secure) secure=1; shift ;;
    --keystore) keystore="$2"; shift 2 ;;
    --view) view=1; host_network=1; shift ;;
    --view-address) view_address="$2"; shift 2 ;;
    -h|--help) usage_from_header "$0"; exit 0 ;;
    *) echo "paper_sim.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done

# Re-run inside a loopback-only network namespace unless asked not to.
if [ "$host_network" = 0 ] && [ "${RODR_IN_NETNS:-}" != 1 ]; then
  args=(--scenario "$scenario" --out "$out")
  [ -n "$duration" ] && args+=(--duration "$duration")
  [ -n "$seed" ] && args+=(--seed "$seed")
  [ "$realtime" = 1 ] && args+=(--realtime)
  [ -n "$params_file" ] && args+=(--params-file "$params_file")
  [ "$secure" = 1 ] && args+=(--secure)
  [ -n "$keystore" ] && args+=(--keystore "$keystore")
  exec "$here/netns.sh" "$0" "${args[@]}"
fi

case "$scenario" in
  paper-sim1|paper-sim2|paper-sim3) ;;
  *) echo "paper_sim.sh: unknown scenario $scenario (paper-sim1, paper-sim2, paper-sim3)" >&2; exit 2 ;;
esac
bin="${RODR_BIN:-$root/target/release}"
tools=(rodr_controller arm_plant_sim rodr-bag)
[ "$view" = 1 ] && tools+=(rodr-view)
for b in "${tools[@]}"; do
  if [ ! -x "$bin/$b" ]; then
    echo "paper_sim.sh: $bin/$b is missing: build with 'cargo build --release --workspace'" >&2
    exit 2
  fi
done
scenario_params="$here/params/$scenario.yaml"
[ -f "$scenario_params" ] || { echo "paper_sim.sh: $scenario_params missing" >&2; exit 2; }
if [ -n "$params_file" ] && [ ! -f "$params_file" ]; then
  echo "paper_sim.sh: params file $params_file not found" >&2; exit 2
fi

if [ -n "$keystore" ] && [ "$secure" = 0 ]; then
  echo "paper_sim.sh: --keystore needs --secure" >&2; exit 2
fi
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( 1 + $$ % 101 ))}"
if [ "$lan" = 0 ]; then export ROS_LOCALHOST_ONLY=1; fi

run="$out/$(date +%Y%m%d-%H%M%S)-$scenario"
mkdir -p "$run/logs"
# The run folder as the user should type it: relative to where the script was started.
shown="$(realpath --relative-to="$PWD" "$run")"
bag="$run/run.mcap"

sim_time=true; [ "$realtime" = 1 ] && sim_time=false
common=(--ros-args --params-file "$scenario_params")
[ -n "$params_file" ] && common+=(--params-file "$params_file")
common+=(-p "use_sim_time:=$sim_time")
# Real time: the measured best configuration (actuation contract, delay-aware law, SCHED_FIFO) of
# params/realtime.yaml, after the scenario's file and before the user's (bench/realtime_tracking.sh).
if [ "$realtime" = 1 ]; then
  rt=(--params-file "$root/launch_scripts/params/realtime.yaml")
  [ -n "$params_file" ] && rt+=(--params-file "$params_file")
  common=(--ros-args --params-file "$scenario_params" "${rt[@]}" -p "use_sim_time:=$sim_time")
fi
ctl_args=("${common[@]}")
# The plant's first sample waits for the controller's and the recorder's /joint_states readers
# (and the view's).
plant_args=("${common[@]}" -p "wait_for_readers:=$((2 + view))")
rec_ros_args=()
view_ros_args=()
if [ "$secure" = 1 ]; then
  if [ -z "$keystore" ]; then
    keystore="$(mktemp -d)/keystore"
    trap 'stop_all; rm -rf "$(dirname "$keystore")"' EXIT
  fi
  if [ ! -e "$keystore/enclaves" ]; then
    "$here/make_keystore.sh" "$keystore" > "$run/logs/keystore.out" || {
      echo "paper_sim.sh: make_keystore.sh $keystore failed" >&2; exit 1; }
  fi
  export ROS_SECURITY_ENABLE=true ROS_SECURITY_STRATEGY=Enforce ROS_SECURITY_KEYSTORE="$keystore"
  ctl_args+=(--enclave /rodr/rodr_controller)
  plant_args+=(--enclave /rodr/arm_plant_sim)
  rec_ros_args=(--ros-args --enclave /rodr/rodr_bag)
  view_ros_args=(--ros-args --enclave /rodr/rodr_view)
fi
[ -n "$duration" ] && plant_args+=(-p "duration_s:=$duration")
[ -n "$seed" ] && plant_args+=(-p "disturbance.seed:=$seed")

died() { # index, status: report the process that ended and stop everything
  echo "$script: ${names[$1]} exited with status $2 before the run ended; its last log lines:" >&2
  last_lines "$1"
  stop_all
  exit 1
}

echo "run folder: $shown (ROS_DOMAIN_ID=$ROS_DOMAIN_ID, $([ "$realtime" = 1 ] && echo real-time || echo lockstep)$([ "$secure" = 1 ] && echo ", SROS2 Enforce, keystore $keystore"))"
start recorder "$run/logs" "$bin/rodr-bag" --quiet record -o "$bag" --scenario "$scenario" \
  "${rec_ros_args[@]}"
wait_for_log 0 '^recording ' 60 "it started"
readers=(0)
if [ "$view" = 1 ]; then
  start view "$run/logs" "$bin/rodr-view" --address "$view_address" "${view_ros_args[@]}"
  wait_for_log 1 'serving ' 60 "it served"
  readers+=(1)
  echo "view:       $(grep -Eo 'ws://[^ ]+' "$run/logs/view.err" | head -n 1) (Foxglove: Open connection → Foxglove WebSocket; layout docs/foxglove/rodr.json)"
fi
ctl_index=${#pids[@]}
start controller "$run/logs" "$bin/rodr_controller" "${ctl_args[@]}"
# The recorder's (and the view's) readers of the controller's topics are matched here, before
# sample 0 (in a secured domain that is a handshake of its own, which can take seconds).
for i in "${readers[@]}"; do
  for topic in /motor_voltages /rodr_controller/reference; do
    wait_for_log "$i" "^$topic: [1-9][0-9]* publishers? matched" 60 "the ${names[$i]} matched the controller's $topic"
  done
done
plant_index=${#pids[@]}
start plant "$run/logs" "$bin/arm_plant_sim" "${plant_args[@]}"

# Wait for the plant to finish its duration; any earlier exit of another process is a failure.
while kill -0 "${pids[$plant_index]}" 2>/dev/null; do
  for ((i = 0; i < plant_index; i++)); do
    if ! kill -0 "${pids[$i]}" 2>/dev/null; then
      set +e; wait "${pids[$i]}"; status=$?; set -e
      pids[$i]=""
      died "$i" "$status"
    fi
  done
  sleep 0.2
done
set +e; wait "${pids[$plant_index]}"; plant_status=$?; set -e
pids[$plant_index]=""
if [ "$plant_status" != 0 ]; then died "$plant_index" "$plant_status"; fi

# Stop the controller, then the view, then the recorder (one SIGTERM each: the recorder finishes
# the bag).
for ((i = ctl_index; i >= 0; i--)); do
  stop "$i"
  if [ "$stop_status" != 0 ]; then
    echo "$script: ${names[$i]} exited with status $stop_status when stopped; its last log lines:" >&2
    last_lines "$i"
    exit 1
  fi
done

# Lost data: the recorder's own count (sequence gaps, errors), then the report's checks.
lost=""
rec_json="$(tail -n 1 "$run/logs/recorder.out")"
case "$rec_json" in
  *'"lost":{}'*'"errors":0,'*) ;;
  *) lost="the recorder reports lost samples or errors: $rec_json" ;;
esac
set +e
"$bin/rodr-bag" --quiet report "$bag" 2>"$run/logs/report.err" | tee "$run/summary.txt"
report_status=${PIPESTATUS[0]}
set -e
cat "$run/logs/report.err" >&2
if [ "$report_status" != 0 ]; then
  lost="${lost:+$lost; }rodr-bag report exited with status $report_status"
fi
"$bin/rodr-bag" --quiet report --json "$bag" > "$run/summary.json" 2>/dev/null || true
"$bin/rodr-bag" --quiet plot "$bag" -o "$run" > "$run/logs/plot.out"
echo
echo "plant:      $(tail -n 1 "$run/logs/plant.out")"
echo "controller: $(tail -n 1 "$run/logs/controller.out")"
echo "bag:        $shown/run.mcap"
echo "summary:    $shown/summary.json"
echo "figures:    $(cd "$run" && ls fig*.png | tr '\n' ' ')"
if [ -n "$lost" ]; then
  echo "$script: the bag lost data, the figures may not be the run's: $lost" >&2
  exit 1
fi
