#!/usr/bin/env bash
# The file rodr-driver-check writes, given to launch_scripts/hardware.sh, with arm_plant_sim in
# real time as "the hardware" (launch_scripts/params/realtime.yaml: SCHED_FIFO 50 and the 150 µs
# busy-wait; the actuation contract chosen here, not the shipped one): first the check excites
# the plant and writes the controller's parameters, then RUNS runs of DURATION s of hardware.sh
# --params-file <that file> --record, each measured from its recording's ground truth
# (`rodr-bag report`: every joint state against q_d at its stamp). Prints the check's reading and
# one JSON line per run; keeps the file, the bags and the logs in OUT.
#
#   bench/driver_check_tracking.sh [--runs N=3] [--duration S=60] [--mode M=fixed_delay]
#                                  [--delay-s D=0.0008] [--out DIR]
#
# Runs inside a loopback-only network namespace (launch_scripts/netns.sh). Compare with the
# lockstep figure of the same contract: rodr-offline --duration S --json --actuation-delay D
# --compensate-delay --lq-design delay_augmented (README, "Real time").
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
runs=3 dur=60 mode=fixed_delay delay=0.0008 out=""
orig=("$@")
while [ $# -gt 0 ]; do
  case "$1" in
    --runs) runs="$2"; shift 2 ;;
    --duration) dur="$2"; shift 2 ;;
    --mode) mode="$2"; shift 2 ;;
    --delay-s) delay="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    -h|--help) sed -n '2,15p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "driver_check_tracking.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
if [ "${RODR_IN_NETNS:-}" != 1 ]; then
  exec "$root/launch_scripts/netns.sh" "$0" "${orig[@]}"
fi
bin="$root/target/release"
for b in rodr_controller arm_plant_sim rodr-bag rodr-driver-check; do
  [ -x "$bin/$b" ] || { echo "build first: cargo build --release --workspace ($b missing)" >&2; exit 2; }
done
out="${out:-$(mktemp -d /tmp/rodr-dc-XXXXXX)}"
mkdir -p "$out"
export ROS_LOCALHOST_ONLY=1
plant=("$bin/arm_plant_sim" --ros-args --params-file "$root/launch_scripts/params/realtime.yaml"
  -p "actuation.mode:=$mode" -p "actuation.delay_s:=$delay")
pids=()
cleanup() { for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null || true; done; }
trap cleanup EXIT
trap 'exit 130' INT TERM

# 1. The check against the plant (exit 1, a warning, is expected: the arm does not rest at 0 V).
export ROS_DOMAIN_ID=70
"${plant[@]}" >"$out/check-plant.out" 2>"$out/check-plant.err" &
pids+=($!)
set +e
"$bin/rodr-driver-check" --excite --json --write-params "$out/written.yaml" \
  --excitation-csv "$out/excitation.csv" >"$out/check.json" 2>"$out/check.err"
rc=$?
set -e
kill -INT "${pids[0]}" 2>/dev/null || true
wait "${pids[0]}" || true
if [ "$rc" -gt 1 ] || [ ! -s "$out/written.yaml" ]; then
  echo "driver_check_tracking.sh: rodr-driver-check exited $rc (see $out/check.err)" >&2
  exit 1
fi
python3 - "$out/check.json" <<'PY'
import json, sys
j = json.loads(open(sys.argv[1]).read().splitlines()[-1])
for i, r in enumerate(j["excited"]["joints"]):
    print(json.dumps({"check_joint": i + 1, "mode": r["mode"], "delay_p50_s": r["delays"]["p50"],
                      "delay_p99_s": r["delays"]["p99"]}))
PY
grep -E '^ +(actuation_delay_s|design|reliability|state_timeout_s):' "$out/written.yaml"

# 2. The runs: hardware.sh with the written file (the plant's priority for the controller too).
for i in $(seq 1 "$runs"); do
  dir="$out/run$i"
  mkdir -p "$dir"
  export ROS_DOMAIN_ID=$((70 + i))
  "$root/launch_scripts/hardware.sh" --params-file "$out/written.yaml" --record "$dir" -- \
    -p realtime.priority:=50 -p realtime.spin_us:=150 >"$dir/hardware.out" 2>"$dir/hardware.err" &
  hw=$!
  pids+=("$hw")
  # The controller starts once the recorder runs (hardware.sh says so).
  for _ in $(seq 1 300); do
    grep -q '^hardware.sh: recording to' "$dir/hardware.out" && break
    sleep 0.2
  done
  ("${plant[@]}" -p "duration_s:=$dur" >"$dir/plant.out" 2>"$dir/plant.err") || true
  kill -TERM "$hw" 2>/dev/null || true
  wait "$hw" || true
  bag="$(ls "$dir"/*.mcap | head -1)"
  "$bin/rodr-bag" --quiet report --json "$bag" >"$dir/summary.json" 2>"$dir/report.err" || true
  python3 "$root/bench/run_row.py" "$dir" "$i" "$dir/hardware.out"
done
