#!/usr/bin/env bash
# Runs a command in a private network namespace that has only loopback, so no DDS packet can leave
# this machine.
#
#   launch_scripts/netns.sh COMMAND [ARGS...]   (needs root, or unprivileged user namespaces)
#
# e.g. launch_scripts/netns.sh cargo test --release --offline -p system_tests (build outside it first:
# cargo cannot reach the registry from inside).
set -euo pipefail
if [ $# -eq 0 ] || [ "$1" = -h ] || [ "$1" = --help ]; then
  awk 'NR == 1 { next } /^#/ { sub(/^# ?/, ""); print; next } { exit }' "$0"
  [ $# -eq 0 ] && exit 2
  exit 0
fi
if [ "${RODR_IN_NETNS:-}" = 1 ]; then exec "$@"; fi
if [ "$(id -u)" -eq 0 ]; then UNSHARE=(unshare -n); else UNSHARE=(unshare -rn); fi
if ! "${UNSHARE[@]}" true 2>/dev/null; then
  echo "netns.sh: cannot create a network namespace here (needs root with CAP_SYS_ADMIN, or" >&2
  echo "unprivileged user namespaces; containers often allow neither). Run with the host network" >&2
  echo "instead, e.g. launch_scripts/paper_sim.sh --host-network (discovery stays on loopback)." >&2
  exit 2
fi
exec "${UNSHARE[@]}" env RODR_IN_NETNS=1 bash -c '
  ip link set lo up
  ip link set lo multicast on
  ip route add 224.0.0.0/4 dev lo 2>/dev/null || true
  exec "$@"' netns "$@"
