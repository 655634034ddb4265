#!/usr/bin/env bash
# Soak: the lockstep pair with the recorder for MINUTES of wall time (and a real-time pair beside it
# in another DDS domain), inside launch_scripts/netns.sh. Samples every process's RSS and CPU every
# --interval seconds, then prints each one's RSS after warm-up, at the end and its peak, the growth
# after warm-up (MB and MB/h; and of anonymous memory and file pages apart), its CPU %, the messages recorded and lost, the nodes' resends; then
# runs `rodr-bag report` and `rodr-bag replay` on the bag under /usr/bin/time -v (wall, max RSS).
#
#   bench/soak.sh MINUTES [--interval S=10] [--warmup S=120] [--no-realtime] [--no-recorder]
#                 [--keep DIR] [--ctl ARGS] [--plant ARGS] [--split-recorder BYTES]
#
# --split-recorder BYTES records the same lockstep run a second time, split into files of BYTES
# (`rodr-bag record --max-bag-size`, process recorder_split, bag directory DIR/split): the two
# recorders' RSS side by side show what splitting holds flat.
# --keep DIR keeps the bag, the logs and rss.csv (t_s,process,rss_kb,cpu_ticks,...) in DIR (else a
# temporary folder, removed at the end; a 20 min soak makes a ~0.7 GB bag; rss.csv also has
# anon_kb,file_kb: RssAnon and RssFile). --ctl / --plant add
# ROS arguments to the lockstep controller / plant (e.g. --plant "-p duration_s:=600"). The
# environment passes through (e.g. MALLOC_ARENA_MAX=2 to compare allocator settings).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
if [ "${RODR_IN_NETNS:-}" != 1 ]; then exec "$root/launch_scripts/netns.sh" "$0" "$@"; fi
split_bytes=""; minutes=""; interval=10; warmup=120; realtime=1; recorder=1; keep=""; ctl_extra=""; plant_extra=""
while [ $# -gt 0 ]; do
  case "$1" in
    --interval) interval="$2"; shift 2 ;;
    --warmup) warmup="$2"; shift 2 ;;
    --no-realtime) realtime=0; shift ;;
    --no-recorder) recorder=0; shift ;;
    --keep) keep="$2"; shift 2 ;;
    --ctl) ctl_extra="$2"; shift 2 ;;
    --plant) plant_extra="$2"; shift 2 ;;
    --split-recorder) split_bytes="$2"; shift 2 ;;
    -h|--help) awk 'NR == 1 { next } /^#/ { sub(/^# ?/, ""); print; next } { exit }' "$0"; exit 0 ;;
    -*) echo "soak.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
    *) minutes="$1"; shift ;;
  esac
done
[ -n "$minutes" ] || { echo "soak.sh: MINUTES missing (see --help)" >&2; exit 2; }
[ -x /usr/bin/time ] || { echo "soak.sh: /usr/bin/time missing: apt-get install time" >&2; exit 2; }
bin="$root/target/release"
for b in rodr-bag rodr_controller arm_plant_sim; do
  [ -x "$bin/$b" ] || { echo "soak.sh: target/release/$b missing: cargo build --release --bins" >&2; exit 2; }
done
params="$root/launch_scripts/params/paper-sim1.yaml"
tmp="$(mktemp -d)"
dir="${keep:-$tmp/run}"
mkdir -p "$dir"
export ROS_LOCALHOST_ONLY=1
names=(); pids=()
stop_all() {
  local p
  for p in "${pids[@]}"; do [ -n "$p" ] && kill -TERM "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do [ -n "$p" ] && wait "$p" 2>/dev/null || true; done
}
trap 'stop_all; rm -rf "$tmp"' EXIT
start() { # name, domain, command...: in the background, output into $dir/name.{out,err}
  local name="$1" domain="$2"; shift 2
  ROS_DOMAIN_ID="$domain" "$@" >"$dir/$name.out" 2>"$dir/$name.err" &
  names+=("$name"); pids+=("$!")
}
# shellcheck disable=SC2206 # the extra arguments are split on purpose
ctl_args=(--ros-args --params-file "$params" $ctl_extra)
# shellcheck disable=SC2206
plant_args=(--ros-args --params-file "$params" -p "wait_for_readers:=$((1 + recorder + (${#split_bytes} > 0)))" -p duration_s:=0 $plant_extra)
if [ "$recorder" = 1 ]; then
  start recorder 85 "$bin/rodr-bag" --quiet record -o "$dir/run.mcap" --overwrite --scenario paper-sim1
fi
if [ -n "$split_bytes" ]; then
  rm -rf "$dir/split"
  start recorder_split 85 "$bin/rodr-bag" --quiet record -o "$dir/split" --scenario paper-sim1 \
    --max-bag-size "$split_bytes"
fi
start controller 85 "$bin/rodr_controller" "${ctl_args[@]}"
start plant 85 "$bin/arm_plant_sim" "${plant_args[@]}"
if [ "$realtime" = 1 ]; then
  start rt_controller 86 "$bin/rodr_controller" --ros-args
  start rt_plant 86 "$bin/arm_plant_sim" --ros-args
fi
echo "soak: ${minutes} min, ${names[*]} (lockstep in domain 85$([ "$realtime" = 1 ] && echo ", real time in 86")), into $dir" >&2

csv="$dir/rss.csv"
echo "t_s,process,rss_kb,cpu_ticks,anon_kb,file_kb" >"$csv"
t0=$(date +%s)
end=$((t0 + $(awk -v m="$minutes" 'BEGIN { printf "%d", m * 60 }')))
while :; do
  now=$(date +%s)
  for i in "${!names[@]}"; do
    p="${pids[$i]}"
    if ! kill -0 "$p" 2>/dev/null; then
      echo "soak.sh: ${names[$i]} ended before the soak did; its last lines:" >&2
      tail -n 5 "$dir/${names[$i]}.err" >&2
      exit 1
    fi
    mem=$(awk '/^VmRSS/ { r = $2 } /^RssAnon/ { a = $2 } /^RssFile/ { f = $2 }
      END { printf "%d %d %d", r, a, f }' "/proc/$p/status" 2>/dev/null || echo "0 0 0")
    read -r rss anon file <<<"$mem"
    ticks=$(awk '{ print $14 + $15 }' "/proc/$p/stat" 2>/dev/null || echo 0)
    echo "$((now - t0)),${names[$i]},$rss,$ticks,$anon,$file" >>"$csv"
  done
  [ "$now" -ge "$end" ] && break
  sleep "$interval"
done

# Stop: the plants first (their summaries), then the controllers, then the recorder.
stop_named() {
  local i
  for i in "${!names[@]}"; do
    if [ "${names[$i]}" = "$1" ]; then
      kill -INT "${pids[$i]}" 2>/dev/null || true
      wait "${pids[$i]}" 2>/dev/null || true
      pids[$i]=""
    fi
  done
}
for n in plant rt_plant controller rt_controller recorder recorder_split; do stop_named "$n"; done

python3 - "$csv" "$warmup" "$(getconf CLK_TCK)" "$dir" <<'PY'
import csv, json, os, sys
path, warmup, hz, d = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
rows = {}
for r in csv.DictReader(open(path)):
    rows.setdefault(r["process"], []).append((float(r["t_s"]), int(r["rss_kb"]), int(r["cpu_ticks"]),
                                              int(r["anon_kb"]), int(r["file_kb"])))
print(f"{'process':14} {'RSS@warm-up':>11} {'RSS end':>8} {'peak':>7} {'growth':>8} {'MB/h':>7} {'CPU %':>6}"
      f" {'anon +':>7} {'file +':>7}  (MB; warm-up {warmup:.0f} s; anon/file: growth of RssAnon/RssFile)")
for name, s in rows.items():
    t_end = s[-1][0]
    after = [x for x in s if x[0] >= warmup] or s[-1:]
    w, e = after[0], s[-1]
    peak = max(x[1] for x in s)
    span_h = max(e[0] - w[0], 1) / 3600
    growth = (e[1] - w[1]) / 1024
    cpu = 100 * (e[2] - s[0][2]) / hz / max(t_end - s[0][0], 1)
    print(f"{name:14} {w[1]/1024:11.1f} {e[1]/1024:8.1f} {peak/1024:7.1f} {growth:8.1f} {growth/span_h:7.2f} {cpu:6.1f}"
          f" {(e[3]-w[3])/1024:7.1f} {(e[4]-w[4])/1024:7.1f}")
def last_json(name):
    try:
        lines = [l for l in open(os.path.join(d, name + ".out")) if l.startswith("{")]
        return json.loads(lines[-1]) if lines else None
    except OSError:
        return None
for name in ("recorder", "recorder_split"):
    rec = last_json(name)
    if rec:
        print(f"{name}: {rec.get('messages')} messages in {rec.get('files')} file(s) {json.dumps(rec.get('topics'))}, lost {json.dumps(rec.get('lost'))}, errors {rec.get('errors')}")
for n in ("plant", "controller", "rt_plant", "rt_controller"):
    j = last_json(n)
    if j:
        keep = {k: j[k] for k in ("samples", "samples_per_s", "answered", "received", "commanded",
                                   "resends", "resent", "dropped_duplicates", "refused", "refused_commands",
                                   "publish_failures", "writer_renewals", "gaps", "missed_samples",
                                   "watchdog_substeps") if k in j}
        print(f"{n}: {json.dumps(keep)}")
PY

if [ "$recorder" = 1 ] && [ -s "$dir/run.mcap" ]; then
  echo "bag: $dir/run.mcap ($(du -m "$dir/run.mcap" | cut -f1) MB)"
  for tool in report replay; do
    set +e
    /usr/bin/time -v "$bin/rodr-bag" --quiet "$tool" "$dir/run.mcap" >"$dir/$tool.txt" 2>"$dir/$tool.time"
    status=$?
    set -e
    awk -F': ' -v tool="$tool" -v st="$status" '
      /Elapsed \(wall clock\)/ { n = split($2, p, ":"); s = 0; for (k = 1; k <= n; k++) s = s * 60 + p[k] }
      /Maximum resident set size/ { rss = $2 / 1024 }
      END { printf "rodr-bag %-6s wall %.2f s, max RSS %.1f MB, exit %s\n", tool, s, rss, st }' "$dir/$tool.time"
  done
  grep -E "last period|replay|match|diverg" "$dir/report.txt" "$dir/replay.txt" 2>/dev/null | head -5 || true
fi
if [ -n "$split_bytes" ] && [ -d "$dir/split" ]; then
  echo "split bag: $dir/split ($(du -sm "$dir/split" | cut -f1) MB in $(find "$dir/split" -name '*.mcap' | wc -l) files)"
  set +e
  /usr/bin/time -v "$bin/rodr-bag" --quiet report "$dir/split" >"$dir/report_split.txt" 2>"$dir/report_split.time"
  status=$?
  set -e
  awk -F': ' -v st="$status" '/Maximum resident set size/ { rss = $2 / 1024 }
    END { printf "rodr-bag report on the split bag: max RSS %.1f MB, exit %s\n", rss, st }' "$dir/report_split.time"
  if cmp -s <(grep -v "wall time" "$dir/report.txt") <(grep -v "wall time" "$dir/report_split.txt"); then
    echo "the split bag's report is the single file's (wall time aside)"
  else
    echo "soak.sh: the split bag's report differs from the single file's" >&2
    diff <(grep -v "wall time" "$dir/report.txt") <(grep -v "wall time" "$dir/report_split.txt") >&2 || true
  fi
fi
