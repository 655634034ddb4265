#!/usr/bin/env bash
# Reproducer: Cyclone DDS 0.10.2 (Debian libddsc0debian) and RustDDS 0.15.1 (the rodr nodes) never
# complete a DDS Security handshake. A secured Cyclone participant (repro.c, enclave /rodr/rodr_bag of a
# make_keystore.sh keystore) waits to discover the writers of the secured, waiting lockstep plant
# (rt/joint_states) and controller (rt/motor_voltages); then the handshake errors of both sides print.
#
#   bash repro.sh [--optional-fields] [--data-protection NONE|SIGN|ENCRYPT] [--rtps-protection KIND] [--keep DIR]
#
# --optional-fields: Cyclone's Authentication/IncludeOptionalFields (dh1, hash_c1, hash_c2 in the reply
# and final tokens). --rtps-protection KIND: the governance's rtps_protection_kind edited (ENCRYPT in
# make_keystore.sh) and signed again with the keystore's permissions CA. Needs: apt-get install libddsc0debian cyclonedds-dev, gcc, the rodr release
# binaries (RODR, else the workspace this script is in), root or user namespaces (launch_scripts/netns.sh).
# Exit 0 if the handshake worked (both writers discovered), 1 if not (the expected result).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
# The rodr workspace: RODR, else the one this script is in (interop/secure_peer/cyclone_repro).
if [ -n "${RODR:-}" ]; then rodr="$RODR"
elif [ -f "$here/../../../launch_scripts/make_keystore.sh" ]; then rodr="$(cd "$here/../../.." && pwd)"
else echo "repro.sh: set RODR to the rodr workspace" >&2; exit 2; fi
optional=false; dp=NONE; rtps=""; work=""
while [ $# -gt 0 ]; do
  case "$1" in
    --optional-fields) optional=true; shift ;;
    --data-protection) dp="$2"; shift 2 ;;
    --rtps-protection) rtps="$2"; shift 2 ;;
    --keep) work="$2"; shift 2 ;;
    *) sed -n '2,12p' "$0" >&2; exit 2 ;;
  esac
done
[ -n "$work" ] || work="$(mktemp -d /tmp/secure_repro_run.XXXX)"
mkdir -p "$work"; rm -rf "$work/ks"
plugins="$(pkg-config --variable=libdir CycloneDDS)/libddsc0debian"
gcc -O2 -Wall "$here/repro.c" -o "$work/repro" $(pkg-config --cflags --libs CycloneDDS)
# --domain-max 230: Cyclone 0.10's governance parser refuses domain ids above 230 (the keystore's
# default grant is 0..232: "Can not parse governance file").
bash "$rodr/launch_scripts/make_keystore.sh" "$work/ks" --domain-max 230 --data-protection "$dp" >/dev/null
if [ -n "$rtps" ]; then
  ks="$work/ks"
  sed -i "s|<rtps_protection_kind>[A-Z_]*<|<rtps_protection_kind>$rtps<|" "$ks/enclaves/governance.xml"
  openssl smime -sign -text -md sha256 -in "$ks/enclaves/governance.xml" -out "$ks/enclaves/governance.p7s" \
    -signer "$ks/public/permissions_ca.cert.pem" -inkey "$ks/private/permissions_ca.key.pem"
  for e in "$ks"/enclaves/rodr/*/; do cp "$ks/enclaves/governance.p7s" "$e"; done
fi
sed -e "s|@PLUGINS@|$plugins|g" -e "s|@ENCLAVE@|$work/ks/enclaves/rodr/rodr_bag|g" \
    -e "s|@OPTIONAL@|$optional|" -e "s|@TRACE@|$work/cyclone.trace|" \
    "$here/cyclone_secure.xml.in" > "$work/cyclone_secure.xml"
cat > "$work/inside.sh" <<INNER
#!/usr/bin/env bash
export ROS_DOMAIN_ID=180 ROS_LOCALHOST_ONLY=1 ROS_SECURITY_ENABLE=true ROS_SECURITY_STRATEGY=Enforce ROS_SECURITY_KEYSTORE=$work/ks
B=$rodr/target/release
# The plant waits for 3 readers of /joint_states (never there): its writer stays, nothing is stepped.
RODR_DDS_LOG=warn \$B/arm_plant_sim --ros-args -p use_sim_time:=true -p wait_for_readers:=3 --enclave /rodr/arm_plant_sim >$work/plant.out 2>$work/plant.err &
plant=\$!
RODR_DDS_LOG=warn \$B/rodr_controller --ros-args -p use_sim_time:=true --enclave /rodr/rodr_controller >$work/ctl.out 2>$work/ctl.err &
ctl=\$!
CYCLONEDDS_URI=file://$work/cyclone_secure.xml $work/repro 15 >$work/repro.out 2>&1
rc=\$?
kill -INT \$plant \$ctl; wait \$plant \$ctl 2>/dev/null
exit \$rc
INNER
set +e
bash "$rodr/launch_scripts/netns.sh" bash "$work/inside.sh"
rc=$?
set -e
echo "=== repro (Cyclone 0.10.2, enclave /rodr/rodr_bag, IncludeOptionalFields=$optional, data protection $dp, rtps protection ${rtps:-ENCRYPT}): exit $rc"
cat "$work/repro.out"
for who in plant ctl; do
  echo "=== RustDDS 0.15.1 $who: handshake errors (count, message)"
  grep -E "handshake|kagree|algorithm|dh1 not found|dh2 not found" "$work/$who.err" \
    | sed -E 's/^\[[A-Z]+\] \[[0-9.]+\] //; s/guid prefix: [0-9a-f]+/guid prefix: .../' | sort | uniq -c | sort -rn | head -5
done
echo "=== Cyclone: handshake state machine (first lines per remote) and failures"
grep -E "FSM: (validate_remote_identity|begin_handshake_request|begin_handshake_reply|process_handshake)|handshake (resend|delete|failed)|Begin handshake|Process handshake" \
  "$work/cyclone.trace" | sed -E 's/^[0-9.]+ \[[0-9]+\] +//' | awk '!seen[$0]++' | head -12
echo "(logs, trace and keystore in $work)"
exit $rc
