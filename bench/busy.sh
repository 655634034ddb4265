#!/usr/bin/env bash
# Runs a command beside N busy loops (default: one per CPU) on the normal scheduler, and stops
# them when it ends: a loaded host for the real-time measurements.
#   bench/busy.sh [-n N] COMMAND...
# e.g. bench/busy.sh env RODR_DDS_TESTS=required launch_scripts/netns.sh \
#        cargo test --release -p system_tests --test e2e_driver_check
set -euo pipefail
n="$(nproc)"
if [ "${1:-}" = "-n" ]; then
  n="$2"
  shift 2
fi
[ "$#" -gt 0 ] || { echo "usage: bench/busy.sh [-n N] COMMAND..." >&2; exit 2; }
pids=()
trap 'kill "${pids[@]}" 2>/dev/null || true' EXIT
for _ in $(seq "$n"); do
  (while :; do :; done) &
  pids+=("$!")
done
"$@"
