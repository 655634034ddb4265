#!/usr/bin/env bash
# A rodr-study study on a Slurm cluster: an array job of N shards (task K runs
# `rodr-study FILE --shard K/N --out OUT/shard-K`) and a merge job that starts once every shard
# has succeeded (afterok; Slurm cancels it if one fails) and writes OUT/merged: the rows, table
# and plots of a single machine's run, byte for byte. FILE, OUT and the rodr-study binary must
# be on a filesystem the nodes share.
#
#   launch_scripts/study_slurm.sh FILE N OUT [sbatch options...]
#   launch_scripts/study_slurm.sh --only K[,K...] FILE N OUT [sbatch options...]
#       submit only shards K (a failed or cancelled task, again) and a new merge of all N
#
# Prints `array JOBID` and `merge JOBID`. RODR_STUDY names the binary (default
# target/release/rodr-study). A bad study file or argument exits 2 before anything is submitted.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
usage() { sed -n '2,13p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }
only=""
if [ "${1:-}" = "--only" ]; then
  [ $# -ge 2 ] || usage
  only="$2"; shift 2
  [[ "$only" =~ ^[0-9]+(,[0-9]+)*$ ]] || { echo "study_slurm.sh: --only $only: use K[,K...]" >&2; exit 2; }
fi
[ $# -ge 3 ] || usage
file="$1" n="$2" out="$3"; shift 3
[[ "$n" =~ ^[1-9][0-9]*$ ]] || { echo "study_slurm.sh: N = $n: a number of shards >= 1" >&2; exit 2; }
[ -f "$file" ] || { echo "study_slurm.sh: $file: no such study file" >&2; exit 2; }
if [ -n "$only" ]; then
  for k in ${only//,/ }; do
    [ "$k" -lt "$n" ] || { echo "study_slurm.sh: --only $k: shards are 0..$((n - 1))" >&2; exit 2; }
  done
fi
bin="${RODR_STUDY:-$root/target/release/rodr-study}"
[ -x "$bin" ] || { echo "study_slurm.sh: $bin: build first (cargo build --release -p rodr_study)" >&2; exit 2; }
command -v sbatch >/dev/null || { echo "study_slurm.sh: sbatch not found (a Slurm client)" >&2; exit 2; }
"$bin" "$file" --check >/dev/null
mkdir -p "$out"
file="$(realpath "$file")" out="$(realpath "$out")" bin="$(realpath "$bin")"
q() { printf '%q' "$1"; }
task="exec $(q "$bin") $(q "$file") --shard \$SLURM_ARRAY_TASK_ID/$n --out $(q "$out")/shard-\$SLURM_ARRAY_TASK_ID --quiet"
array_id="$(sbatch --parsable --job-name=rodr-study --array="${only:-0-$((n - 1))}" \
  -o "$out/shard-%a.log" "$@" --wrap "$task")"
array_id="${array_id%%;*}"
shards=""
for k in $(seq 0 $((n - 1))); do shards+=" $(q "$out/shard-$k")"; done
merge="exec $(q "$bin") merge$shards --out $(q "$out/merged")"
merge_id="$(sbatch --parsable --job-name=rodr-study-merge --dependency="afterok:$array_id" \
  --kill-on-invalid-dep=yes -o "$out/merge.log" "$@" --wrap "$merge")"
echo "array $array_id"
echo "merge ${merge_id%%;*}"
