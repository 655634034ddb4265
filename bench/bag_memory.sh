#!/usr/bin/env bash
# Wall time and peak memory (max RSS) of the offline bag tools on a long lockstep bag.
#
#   bench/bag_memory.sh [--duration S=2000] [--bag FILE] [--runs N=1] [--bin DIR] [--keep DIR]
#
# Without --bag it first records a lockstep paper-sim1 run of S simulated seconds (recorder,
# controller and plant over DDS inside launch_scripts/netns.sh, as paper_sim.sh starts them; a
# 2000 s run gives ~2 M samples, ~8 M messages, ~380 MB), into --keep DIR if given (else a
# temporary folder, removed at the end). Then it runs `rodr-bag info|report|replay|plot|export`
# on it N times each under /usr/bin/time -v and prints one line per run: wall seconds, max RSS
# in MB and the exit status (report exits 1 on a bag that lost data: record again on a quieter
# machine). --bin DIR takes DIR/rodr-bag for the measured tools (default target/release; e.g.
# an older build for a before/after comparison); the recording always uses target/release.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
duration=2000; bag=""; runs=1; bin="$root/target/release"; keep=""
while [ $# -gt 0 ]; do
  case "$1" in
    --duration) duration="$2"; shift 2 ;;
    --bag) bag="$2"; shift 2 ;;
    --runs) runs="$2"; shift 2 ;;
    --bin) bin="$2"; shift 2 ;;
    --keep) keep="$2"; shift 2 ;;
    -h|--help) awk 'NR == 1 { next } /^#/ { sub(/^# ?/, ""); print; next } { exit }' "$0"; exit 0 ;;
    *) echo "bag_memory.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
  esac
done
[ -x /usr/bin/time ] || { echo "bag_memory.sh: /usr/bin/time missing: apt-get install time" >&2; exit 2; }
[ -x "$bin/rodr-bag" ] || { echo "bag_memory.sh: $bin/rodr-bag missing" >&2; exit 2; }
if [ -z "$bag" ]; then
  for b in rodr-bag rodr_controller arm_plant_sim; do
    [ -x "$root/target/release/$b" ] || {
      echo "bag_memory.sh: target/release/$b missing: cargo build --release --workspace" >&2; exit 2; }
  done
fi
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT

record_bag() { # dir: a lockstep paper-sim1 run of $duration s, recorded to dir/run.mcap
  local dir="$1" rel="$root/target/release" params="$root/launch_scripts/params/paper-sim1.yaml"
  mkdir -p "$dir"
  RODR_IN_NETNS= "$root/launch_scripts/netns.sh" bash -c '
    set -euo pipefail
    dir="$1"; rel="$2"; params="$3"; duration="$4"
    export ROS_DOMAIN_ID=83 ROS_LOCALHOST_ONLY=1
    "$rel/rodr-bag" --quiet record -o "$dir/run.mcap" --overwrite --scenario paper-sim1 \
      >"$dir/recorder.out" 2>"$dir/recorder.err" &
    rec=$!
    "$rel/rodr_controller" --ros-args --params-file "$params" >"$dir/ctl.out" 2>"$dir/ctl.err" &
    ctl=$!
    "$rel/arm_plant_sim" --ros-args --params-file "$params" -p wait_for_readers:=2 \
      -p "duration_s:=$duration" >"$dir/plant.out" 2>"$dir/plant.err"
    kill -TERM "$ctl"; wait "$ctl" || true
    kill -TERM "$rec"; wait "$rec"
    tail -n 1 "$dir/plant.out"' record "$dir" "$rel" "$params" "$duration"
}

if [ -z "$bag" ]; then
  dir="${keep:-$tmp/run}"
  echo "recording a ${duration} s lockstep paper-sim1 run into $dir ..." >&2
  t0=$(date +%s)
  record_bag "$dir" >&2
  echo "recorded in $(( $(date +%s) - t0 )) s" >&2
  bag="$dir/run.mcap"
fi
echo "bag: $bag ($(du -m "$bag" | cut -f1) MB)"

measure() { # name, command...: one line "name run wall_s max_rss_mb status"
  local name="$1"; shift
  local i status
  for ((i = 1; i <= runs; i++)); do
    set +e
    /usr/bin/time -v "$@" >"$tmp/out" 2>"$tmp/time"
    status=$?
    set -e
    local wall rss
    wall=$(awk -F': ' '/Elapsed \(wall clock\)/ { n = split($2, p, ":"); s = 0;
      for (k = 1; k <= n; k++) s = s * 60 + p[k]; printf "%.2f", s }' "$tmp/time")
    rss=$(awk -F': ' '/Maximum resident set size/ { printf "%.1f", $2 / 1024 }' "$tmp/time")
    printf '%-8s run %d  wall %8s s  max RSS %8s MB  exit %s\n' "$name" "$i" "$wall" "$rss" "$status"
  done
}

rb="$bin/rodr-bag"
measure info "$rb" --quiet info "$bag"
measure report "$rb" --quiet report "$bag"
measure replay "$rb" --quiet replay "$bag"
measure plot "$rb" --quiet plot "$bag" -o "$tmp/figs"
measure export "$rb" --quiet export "$bag" --csv "$tmp/csv"
