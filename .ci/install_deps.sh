#!/usr/bin/env bash
# Installs what building and testing rodr needs on a fresh Debian machine with a Rust toolchain:
# system packages (apt), then the Python venv of independent implementations (.ci/setup_venv.sh).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
# iproute2 + util-linux: the loopback-only network namespace (ip, unshare); nftables: packet loss on
# the two-host link (tests, bench); fonts-dejavu-core: plot text; openssl: the SROS2 keystore script;
# libssl-dev + pkg-config: the openssl crate (RustDDS's DDS Security, rodr_ros's keystore checks);
# libfastrtps-dev + fastddsgen + g++ + default-jre-headless (fastddsgen is Java but does not depend
# on a runtime): interop/secure_peer, the secured Fast DDS 2.9 peer that
# system_tests/tests/dds_security_peer.rs builds (Debian's Fast DDS has the DDS Security plugins); gdb: the
# threads of a test's process that hangs, in the test's failure message; slurmctld + slurmd + munge +
# slurm-client: the one-host Slurm of system_tests/tests/slurm_study.rs; nodejs + npm (where the
# machine has none): Foxglove's own npm packages, the independent client of rodr-view's tests.
pkgs=(python3-venv iproute2 util-linux nftables fonts-dejavu-core openssl libssl-dev pkg-config
  libfastrtps-dev fastddsgen g++ default-jre-headless gdb slurmctld slurmd munge slurm-client)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
command -v npm >/dev/null 2>&1 || missing+=(nodejs npm)
if [ "${#missing[@]}" -gt 0 ]; then
  if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; else SUDO=; fi
  echo "installing: ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >/dev/null
fi
# --system-only: just the system packages (the main job needs no Python).
if [ "${1:-}" != "--system-only" ]; then
  "$root/.ci/setup_venv.sh"
  # @foxglove/ws-protocol, @foxglove/rosmsg, @foxglove/rosmsg2-serialization and ws, at the
  # versions of interop/foxglove/package-lock.json.
  npm ci --prefix "$root/interop/foxglove" --no-audit --no-fund --loglevel=error
fi
