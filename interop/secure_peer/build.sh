#!/usr/bin/env bash
# Builds secure_peer (secure_peer.cpp, on Debian's Fast DDS 2.9 with its DDS Security plugins):
# fastddsgen turns ros_msgs.idl into the C++ types, g++ links against libfastrtps and libfastcdr.
#
#   interop/secure_peer/build.sh [OUTDIR]   (default: <workspace>/target/secure_peer)
#
# Prints the binary's path (OUTDIR/secure_peer) as its last line; does nothing but that when the
# binary is newer than its sources. Needs the Debian packages libfastrtps-dev, fastddsgen and g++
# (.ci/install_deps.sh installs them): exit 3 naming what is missing; 1 if the build fails.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
out="${1:-$here/../../target/secure_peer}"
missing=()
command -v fastddsgen >/dev/null || missing+=(fastddsgen)
command -v g++ >/dev/null || missing+=(g++)
[ -f /usr/include/fastdds/dds/domain/DomainParticipant.hpp ] || missing+=(libfastrtps-dev)
if [ "${#missing[@]}" -gt 0 ]; then
  echo "secure_peer/build.sh: missing Debian packages: ${missing[*]} (apt-get install ${missing[*]}, or .ci/install_deps.sh)" >&2
  exit 3
fi
mkdir -p "$out"
out="$(cd "$out" && pwd)"
bin="$out/secure_peer"
if [ -x "$bin" ] && [ "$bin" -nt "$here/secure_peer.cpp" ] && [ "$bin" -nt "$here/ros_msgs.idl" ] \
  && [ "$bin" -nt "$here/build.sh" ]; then
  echo "$bin"
  exit 0
fi
gen="$out/gen"
rm -rf "$gen"
mkdir -p "$gen"
if ! fastddsgen -replace -d "$gen" "$here/ros_msgs.idl" >"$out/fastddsgen.log" 2>&1; then
  echo "secure_peer/build.sh: fastddsgen failed:" >&2; cat "$out/fastddsgen.log" >&2; exit 1
fi
if ! g++ -O2 -std=c++14 -Wall -Wno-unused-parameter -I "$gen" "$here/secure_peer.cpp" "$gen/ros_msgs.cxx" \
  "$gen/ros_msgsPubSubTypes.cxx" -o "$bin.tmp.$$" -lfastrtps -lfastcdr -pthread; then
  rm -f "$bin.tmp.$$"
  echo "secure_peer/build.sh: g++ failed" >&2; exit 1
fi
mv -f "$bin.tmp.$$" "$bin"
echo "$bin"
