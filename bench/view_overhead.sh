#!/usr/bin/env bash
# What rodr-view costs the pair, and what it costs itself, inside a loopback-only namespace.
#
#   bench/view_overhead.sh lockstep plain|view [SIMULATED_SECONDS=20]
#   bench/view_overhead.sh realtime [SECONDS=20]
#   bench/view_overhead.sh bag BAG [SPEED=20]
#
# lockstep plain: the pair alone for SIMULATED_SECONDS of paper-sim1; lockstep record: the same with
# rodr-bag record (what any reader of the run costs the pair, for comparison); lockstep view: the
# same with rodr-view at its defaults (best-effort readers, 200 Hz per channel, 1024 messages per
# client; VIEW_ARGS adds options, e.g. --reliable) and three clients of
# Foxglove's npm packages: one that reads everything, one that subscribes to everything and never
# reads again, one that sends garbage and huge frames (VIEW_CLIENTS="read stall garbage", the
# default, names which). One JSON line: the pair's samples/s (the
# plant's own count), and for the view its peak RSS (VmHWM), its CPU seconds and what the reading
# client received.
# realtime: the real-time pair (paper-sim1 with launch_scripts/params/realtime.yaml) and the view
# at its defaults with one reading client: the latency from a joint state's stamp (the plant's
# sample time, when it is published) to the client's receipt, p50/p99/max over the run, and the
# view's CPU share of one core.
# bag: rodr-view serving BAG at SPEED with a reading client to the end: its peak RSS (a long bag
# and a short one give the memory whatever the length).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
if [ "${RODR_IN_NETNS:-}" != 1 ] && [ "${1:-}" != bag ]; then
  exec "$root/launch_scripts/netns.sh" "$0" "$@"
fi
bin="$root/target/release"
fox="$root/interop/foxglove"
[ -d "$fox/node_modules" ] || { echo "view_overhead.sh: npm ci --prefix interop/foxglove first" >&2; exit 2; }
tmp="$(mktemp -d)"
trap 'kill $(jobs -p) 2>/dev/null || true; wait 2>/dev/null || true; rm -rf "$tmp"' EXIT
export ROS_DOMAIN_ID=78 ROS_LOCALHOST_ONLY=1
port=18765
params="$root/launch_scripts/params/paper-sim1.yaml"

hwm_kb() { awk '/^VmHWM/ {print $2}' "/proc/$1/status"; }
cpu_s() { awk -v t="$(getconf CLK_TCK)" '{print ($14 + $15) / t}' "/proc/$1/stat"; }

start_view() { # extra args: the view, serving once it says so
  "$bin/rodr-view" --address "127.0.0.1:$port" "$@" >"$tmp/view.out" 2>"$tmp/view.err" &
  view=$!
  for _ in $(seq 300); do grep -q 'serving ' "$tmp/view.err" && return 0; sleep 0.1; done
  echo "view_overhead.sh: the view did not start: $(cat "$tmp/view.err")" >&2; exit 1
}

wait_matched() { # the view's readers of the controller's topics
  for _ in $(seq 600); do
    if grep -q '^/motor_voltages: [1-9]' "$tmp/view.err" \
      && grep -q '^/rodr_controller/reference: [1-9]' "$tmp/view.err"; then return 0; fi
    sleep 0.1
  done
  echo "view_overhead.sh: the view did not match the controller" >&2; exit 1
}

case "${1:-}" in
  lockstep)
    mode="${2:-plain}"; sim_s="${3:-20}"
    readers=1
    "$bin/rodr_controller" --ros-args --params-file "$params" -p use_sim_time:=true >"$tmp/ctl.out" 2>"$tmp/ctl.err" &
    ctl=$!
    if [ "$mode" = view ]; then
      # shellcheck disable=SC2086
      start_view ${VIEW_ARGS:-}
      wait_matched
      client=""
      for c in ${VIEW_CLIENTS-read stall garbage}; do
        case "$c" in
          read)
            node "$fox/client.mjs" --url "ws://127.0.0.1:$port" --until-quiet 3 --seconds 600 >"$tmp/client.out" 2>&1 &
            client=$! ;;
          stall|garbage) node "$fox/bad_client.mjs" "ws://127.0.0.1:$port" "$c" >"$tmp/$c.out" 2>&1 & ;;
        esac
      done
      sleep 1
      readers=2
    elif [ "$mode" = record ]; then
      "$bin/rodr-bag" --quiet record -o "$tmp/run.mcap" >"$tmp/rec.out" 2>"$tmp/rec.err" &
      rec=$!
      for _ in $(seq 600); do
        grep -q '^/motor_voltages: [1-9]' "$tmp/rec.err" && grep -q '^/rodr_controller/reference: [1-9]' "$tmp/rec.err" && break
        sleep 0.1
      done
      readers=2
    fi
    "$bin/arm_plant_sim" --ros-args --params-file "$params" -p use_sim_time:=true \
      -p "duration_s:=$sim_s" -p "wait_for_readers:=$readers" >"$tmp/plant.out" 2>"$tmp/plant.err"
    kill -INT $ctl; wait $ctl || true
    if [ "$mode" = view ]; then
      [ -n "$client" ] && { wait "$client" || true; }
      hwm=$(hwm_kb "$view"); cpu=$(cpu_s "$view")
      kill -INT "$view"; wait "$view" || true
      received=$(tail -n 1 "$tmp/client.out" 2>/dev/null || echo '{}')
    else
      hwm=0; cpu=0; received='{}'
      if [ "$mode" = record ]; then kill -INT "$rec"; wait "$rec" || true; fi
    fi
    python3 - "$mode" "$(tail -n 1 "$tmp/plant.out")" "$hwm" "$cpu" "$received" <<'PY'
import json, sys
mode, plant, hwm, cpu, got = sys.argv[1], json.loads(sys.argv[2]), int(sys.argv[3]), float(sys.argv[4]), json.loads(sys.argv[5])
row = {"mode": mode, "samples": plant["samples"], "samples_per_s": plant["samples_per_s"]}
if mode == "view":
    row.update({"view_peak_rss_mb": round(hwm / 1024, 1), "view_cpu_s": round(cpu, 2),
                "client_received": got.get("counts", {})})
print(json.dumps(row))
PY
    ;;
  realtime)
    secs="${2:-20}"
    rt="$root/launch_scripts/params/realtime.yaml"
    "$bin/rodr_controller" --ros-args --params-file "$params" --params-file "$rt" -p use_sim_time:=false >"$tmp/ctl.out" 2>"$tmp/ctl.err" &
    ctl=$!
    start_view
    wait_matched
    node "$fox/client.mjs" --url "ws://127.0.0.1:$port" --dump /joint_states --until-quiet 3 --seconds 600 >"$tmp/client.out" 2>&1 &
    client=$!
    sleep 1
    cpu0=$(cpu_s "$view"); t0=$(date +%s.%N)
    "$bin/arm_plant_sim" --ros-args --params-file "$params" --params-file "$rt" -p use_sim_time:=false \
      -p "duration_s:=$secs" -p wait_for_readers:=2 >"$tmp/plant.out" 2>"$tmp/plant.err"
    cpu1=$(cpu_s "$view"); t1=$(date +%s.%N)
    kill -INT $ctl; wait $ctl || true
    wait "$client" || true
    kill -INT "$view"; wait "$view" || true
    python3 - "$tmp/client.out" "$cpu0" "$cpu1" "$t0" "$t1" <<'PY'
import json, sys
lat = []
for line in open(sys.argv[1]):
    m = json.loads(line)
    if m.get("ev") != "msg":
        continue
    s = m["msg"]["header"]["stamp"]
    lat.append(m["recv_us"] - (s["sec"] * 1e6 + s["nanosec"] / 1e3))
lat.sort()
q = lambda p: round(lat[min(len(lat) - 1, int(p * len(lat)))], 1)
cpu = (float(sys.argv[3]) - float(sys.argv[2])) / (float(sys.argv[5]) - float(sys.argv[4]))
print(json.dumps({"mode": "realtime", "states_received": len(lat), "latency_p50_us": q(0.5),
                  "latency_p99_us": q(0.99), "latency_max_us": round(lat[-1], 1),
                  "view_cpu_share_of_a_core": round(cpu, 3)}))
PY
    ;;
  bag)
    bag="${2:?bag file}"; speed="${3:-20}"
    # Paused until the client, subscribed, asks for play at SPEED.
    start_view "$bag"
    node "$fox/client.mjs" --url "ws://127.0.0.1:$port" --play "$speed" --until-ended --seconds 3000 >"$tmp/client.out" 2>&1
    hwm=$(hwm_kb "$view")
    kill -INT "$view"; wait "$view" || true
    echo "{\"mode\": \"bag\", \"bag_mb\": $(( $(du -sk "$bag" | cut -f1) / 1024 )), \"view_peak_rss_mb\": $(( hwm / 1024 )), \"client\": $(tail -n 1 "$tmp/client.out")}"
    ;;
  *) awk 'NR == 1 { next } /^#/ { sub(/^# ?/, ""); print; next } { exit }' "$0"; exit 2 ;;
esac
