#!/usr/bin/env bash
# Runs one of the paper's simulations on the node pair (arm_plant_sim + rodr_controller as separate
# processes over DDS), records it with rodr-bag, and writes the summary and the figures beside the
# bag in a new run folder:  bags/<time>-<scenario>/{run.mcap, summary.json, summary.txt, fig*.png, logs/}
#
#   launch_scripts/paper_sim.sh [--scenario paper-sim1|paper-sim2] [--duration S] [--seed N]
#                               [--realtime] [--params-file FILE] [--out DIR] [--lan] [--host-network]
#
# By default everything runs inside a private network namespace with only loopback (DDS cannot
# leave the machine) and with localhost-only discovery. --host-network keeps the host's network
# namespace (so ROS 2 tools on this machine can see the run; discovery stays on loopback), --lan
# also lets DDS use the LAN. ROS_DOMAIN_ID is used if set, else one of the run's own.
# If a process dies, the others are stopped, the script says which one died and why, and exits 1.
set -euo pipefail

here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/.." && pwd)"
scenario=paper-sim1
duration=""
seed=""
realtime=0
params_file=""
out="$root/bags"
lan=0
host_network=0

usage() { sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; }
while [ $# -gt 0 ]; do
  case "$1" in
    --scenario) scenario="$2"; shift 2 ;;
    --duration) duration="$2"; shift 2 ;;
    --seed) seed="$2"; shift 2 ;;
    --realtime) realtime=1; shift ;;
    --params-file) params_file="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --lan) lan=1; host_network=1; shift ;;
    --host-network) host_network=1; shift ;;
    -h|--help) usage; exit 0 ;;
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
  exec "$here/netns.sh" "$0" "${args[@]}"
fi

case "$scenario" in
  paper-sim1|paper-sim2) ;;
  *) echo "paper_sim.sh: unknown scenario $scenario (paper-sim1, paper-sim2)" >&2; exit 2 ;;
esac
bin="${RODR_BIN:-$root/target/release}"
for b in rodr_controller arm_plant_sim rodr-bag; do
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

export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( 100 + $$ % 100 ))}"
if [ "$lan" = 0 ]; then export ROS_LOCALHOST_ONLY=1; fi

run="$out/$(date +%Y%m%d-%H%M%S)-$scenario"
mkdir -p "$run/logs"
bag="$run/run.mcap"

sim_time=true; [ "$realtime" = 1 ] && sim_time=false
common=(--ros-args --params-file "$scenario_params")
[ -n "$params_file" ] && common+=(--params-file "$params_file")
common+=(-p "use_sim_time:=$sim_time")
ctl_args=("${common[@]}")
# Real time over DDS: about 0.3-0.8 ms pass from a sample to its command acting (bench/realtime_1khz.sh);
# tell the time-delay estimate (0 in lockstep: the paper's law, bit-identical to the offline run).
[ "$realtime" = 1 ] && ctl_args+=(-p "actuation_delay_s:=${RODR_ACTUATION_DELAY_S:-0.0008}")
plant_args=("${common[@]}" -p wait_for_readers:=2)
[ -n "$duration" ] && plant_args+=(-p "duration_s:=$duration")
[ -n "$seed" ] && plant_args+=(-p "disturbance.seed:=$seed")

pids=(); names=()
cleanup() {
  for i in "${!pids[@]}"; do
    kill -TERM "${pids[$i]}" 2>/dev/null || true
  done
  for i in "${!pids[@]}"; do
    for _ in $(seq 50); do kill -0 "${pids[$i]}" 2>/dev/null || break; sleep 0.1; done
    kill -KILL "${pids[$i]}" 2>/dev/null || true
    wait "${pids[$i]}" 2>/dev/null || true
  done
  pids=(); names=()
}
trap 'cleanup; echo "paper_sim.sh: interrupted" >&2; exit 130' INT TERM
trap 'cleanup' EXIT

start() { # name, then the command
  local name="$1"; shift
  "$@" >"$run/logs/$name.out" 2>"$run/logs/$name.err" &
  pids+=("$!"); names+=("$name")
}
died() { # index: report the process that ended and stop everything
  local i="$1" status="$2"
  echo "paper_sim.sh: ${names[$i]} exited with status $status before the run ended; its last log lines:" >&2
  tail -n 15 "$run/logs/${names[$i]}.err" >&2 || true
  cleanup
  exit 1
}

echo "run folder: $run (ROS_DOMAIN_ID=$ROS_DOMAIN_ID, $([ "$realtime" = 1 ] && echo real-time || echo lockstep))"
start recorder "$bin/rodr-bag" --quiet record -o "$bag" --scenario "$scenario"
start controller "$bin/rodr_controller" "${ctl_args[@]}"
start plant "$bin/arm_plant_sim" "${plant_args[@]}"
plant_index=2

# Wait for the plant to finish its duration; any earlier exit of another process is a failure.
while kill -0 "${pids[$plant_index]}" 2>/dev/null; do
  for i in 0 1; do
    if ! kill -0 "${pids[$i]}" 2>/dev/null; then
      set +e; wait "${pids[$i]}"; status=$?; set -e
      died "$i" "$status"
    fi
  done
  sleep 0.2
done
set +e; wait "${pids[$plant_index]}"; plant_status=$?; set -e
if [ "$plant_status" != 0 ]; then died "$plant_index" "$plant_status"; fi

# Stop the controller and the recorder cleanly (SIGINT finalizes the bag).
for i in 1 0; do
  kill -INT "${pids[$i]}" 2>/dev/null || true
  set +e
  for _ in $(seq 100); do kill -0 "${pids[$i]}" 2>/dev/null || break; sleep 0.1; done
  wait "${pids[$i]}"; status=$?
  set -e
  if [ "$status" != 0 ]; then
    echo "paper_sim.sh: ${names[$i]} exited with status $status when stopped; its last log lines:" >&2
    tail -n 15 "$run/logs/${names[$i]}.err" >&2 || true
    exit 1
  fi
done
pids=(); names=()

"$bin/rodr-bag" --quiet report "$bag" | tee "$run/summary.txt"
"$bin/rodr-bag" --quiet report --json "$bag" > "$run/summary.json"
"$bin/rodr-bag" --quiet plot "$bag" -o "$run" > "$run/logs/plot.out"
echo
echo "plant:      $(tail -n 1 "$run/logs/plant.out")"
echo "controller: $(tail -n 1 "$run/logs/controller.out")"
echo "bag:        $bag"
echo "summary:    $run/summary.json"
echo "figures:    $(cd "$run" && ls fig*.png | tr '\n' ' ')"
