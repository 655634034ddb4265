# Process handling shared by paper_sim.sh and hardware.sh (sourced, not run).
#
# Each child runs in a session of its own (setsid), so a Ctrl-C at the terminal reaches the
# script only; the script then sends each child exactly one SIGTERM (a clean stop for rodr's
# processes, as SIGINT; a second signal makes them exit at once, without finishing the bag), and
# SIGKILL if it has not exited RODR_STOP_GRACE_S seconds (default 10) later. SIGTERM, not SIGINT:
# a shell starts background commands with SIGINT ignored. A script that dies without its traps
# running (SIGKILL: a CI timeout, the OOM killer, kill -9) takes its children with it: each is
# started with Linux's parent-death signal (setpriv --pdeathsig TERM), so it gets the same clean
# SIGTERM the moment the script is gone (the recorder still finishes its bag). A script started
# with SIGINT ignored (a background job of a non-interactive shell) cannot trap it, so Ctrl-C
# cannot stop it: it says so at the start, and SIGTERM still works. Set `script` (the name used
# in messages) before sourcing.
grace_s="${RODR_STOP_GRACE_S:-10}"
pids=(); names=(); outs=()

usage_from_header() { # file: prints the comment block at the top (after the #! line)
  awk 'NR == 1 { next } /^#/ { sub(/^# ?/, ""); print; next } { exit }' "$1"
}

need_value() { # option, number of arguments left
  if [ "$2" -lt 2 ]; then
    echo "$script: $1 needs a value (see --help)" >&2
    exit 2
  fi
}

if ! command -v setpriv >/dev/null 2>&1; then
  echo "$script: setpriv (util-linux) is missing: apt-get install util-linux" >&2
  exit 2
fi
# SIGINT's bit in this process's ignored-signals mask (SigIgn, hex; SIGINT is signal 2).
if [ $(( 0x$(awk '/^SigIgn:/ {print $2}' /proc/$$/status) & 2 )) -ne 0 ]; then
  echo "$script: warning: started with SIGINT ignored (a background job of a non-interactive shell, or a parent that ignores it): Ctrl-C cannot stop this run; SIGTERM does" >&2
fi

start() { # name, log dir, command...: stdout and stderr to <dir>/<name>.out, .err
  local name="$1" dir="$2"; shift 2
  # The parent-death signal belongs to this shell (the child's parent): setsid does not fork here
  # (a background child of a non-interactive shell leads no process group), setpriv sets it and
  # execs the command, which keeps it.
  setsid setpriv --pdeathsig TERM -- "$@" >"$dir/$name.out" 2>"$dir/$name.err" </dev/null &
  pids+=("$!"); names+=("$name"); outs+=("$dir/$name")
}

alive() { kill -0 "${pids[$1]}" 2>/dev/null; }

last_lines() { # index: the child's last stderr lines, for a message
  tail -n 15 "${outs[$1]}.err" >&2 || true
}

wait_for_log() { # index, extended regex, timeout in s, what: until that child's stderr has a
  # matching line; a child that ends meanwhile, or the time running out, exits 1 with its log
  local i="$1" pattern="$2" timeout_s="$3" what="$4" waited=0 j status
  until grep -Eq "$pattern" "${outs[$i]}.err" 2>/dev/null; do
    for j in "${!pids[@]}"; do
      if [ -n "${pids[$j]}" ] && ! alive "$j"; then
        set +e; wait "${pids[$j]}"; status=$?; set -e
        pids[$j]=""
        echo "$script: the ${names[$j]} exited with status $status before $what; its last log lines:" >&2
        last_lines "$j"
        exit 1
      fi
    done
    if [ "$waited" -ge $((timeout_s * 10)) ]; then
      echo "$script: $what did not happen within $timeout_s s; the ${names[$i]}'s last log lines:" >&2
      last_lines "$i"
      exit 1
    fi
    sleep 0.1; waited=$((waited + 1))
  done
}

stop() { # index: one SIGTERM, up to grace_s for the exit, then SIGKILL; sets stop_status
  local i="$1" waited=0
  stop_status=0
  [ -n "${pids[$i]:-}" ] || return 0
  kill -TERM "${pids[$i]}" 2>/dev/null || true
  while alive "$i" && [ "$waited" -lt $((grace_s * 10)) ]; do sleep 0.1; waited=$((waited + 1)); done
  if alive "$i"; then
    echo "$script: ${names[$i]} did not stop within $grace_s s of SIGTERM: killed" >&2
    kill -KILL "${pids[$i]}" 2>/dev/null || true
  fi
  wait "${pids[$i]}" 2>/dev/null || stop_status=$?
  pids[$i]=""
}

stop_all() { # the children still running, the last started first
  local i
  for ((i = ${#pids[@]} - 1; i >= 0; i--)); do stop "$i"; done
}

on_signal() { # exit status: stop everything once (further signals are ignored meanwhile), exit
  trap '' INT TERM
  stop_all
  echo "$script: interrupted" >&2
  exit "$1"
}

trap 'on_signal 130' INT
trap 'on_signal 143' TERM
trap 'stop_all' EXIT
