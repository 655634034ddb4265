#!/usr/bin/env bash
# Builds an SROS2 keystore with openssl alone (no sros2 install), in SROS2's layout:
#   KEYSTORE/public/{identity_ca,permissions_ca}.cert.pem   KEYSTORE/private/{identity_ca,permissions_ca}.key.pem
#   KEYSTORE/enclaves/governance.{xml,p7s}
#   KEYSTORE/enclaves/rodr/<node>/{cert.pem,key.pem,identity_ca.cert.pem,permissions_ca.cert.pem,
#                                  governance.p7s,permissions.xml,permissions.p7s}
# Two ECDSA P-256 CAs (identity, permissions); one identity per enclave (subject CN=<enclave path>);
# governance: no unauthenticated participants, join access control, whole RTPS messages encrypted
# (rtps_protection_kind ENCRYPT), discovery, liveliness and metadata encrypted, read and write access
# control on every topic, payload protection --data-protection (default NONE: the payload is inside the
# encrypted message already; SIGN and ENCRYPT work between the nodes too, README "Security");
# permissions (S/MIME signed by the
# permissions CA, SHA-256, detached, as SROS2 writes them) that let
#   /rodr/rodr_controller  publish rt/motor_voltages, rt/rodr_controller/reference; subscribe rt/joint_states, rt/clock
#   /rodr/arm_plant_sim    publish rt/joint_states, rt/clock; subscribe rt/motor_voltages, rt/rodr_controller/reference
#   /rodr/rodr_bag         subscribe only (every topic above, rt/parameter_events, rt/rosout)
#   /rodr/rodr_view        as /rodr/rodr_bag (rodr-view, node rodr_view), and calling the nodes' parameter services
#   /rodr/rodr_bag_player  publish every topic above (rodr-bag play, node rodr_bag_player: it can
#                          drive the motors, so give it only to who may)
# plus, for each, what every ros2-client node needs: ros_discovery_info, rt/rosout, rt/parameter_events,
# reading rt/clock (ros2-client's spinner always does, and stops if refused)
# and its own parameter services (rq/<node>/*Request in, rr/<node>/*Reply out; a secured node runs no
# Cyclone-mapping bridge, which would need both ways), and calling the others' (the recorder, node
# rodr_bag_recorder, reads the nodes' parameters).
#
# Usage: launch_scripts/make_keystore.sh KEYSTORE [--days N] [--domain-max D] [--data-protection K] [--peer NAME]...
#   --days N             validity of certificates and permissions (default 3650)
#   --domain-max D       the permissions grant domains 0..D (default 232; Cyclone DDS 0.10's
#                        governance parser refuses a domain id above 230)
#   --data-protection K  NONE (default) | SIGN | ENCRYPT: governance's data_protection_kind
#   --peer NAME          also an enclave /rodr/NAME for a plain DDS peer that only subscribes:
#                        rt/joint_states, rt/motor_voltages, rt/rodr_controller/reference, rt/clock,
#                        rt/rosout, rt/parameter_events; it publishes nothing (interop/secure_peer)
# Exit 2 on bad arguments or an existing KEYSTORE/enclaves; 1 if openssl fails.
set -euo pipefail

usage() { sed -n '2,33p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }
[ $# -ge 1 ] || usage
ks="$1"; shift
days=3650
domain_max=232
data_protection=NONE
peers=()
while [ $# -gt 0 ]; do
  case "$1" in
    --days) days="${2:?--days needs a value}"; shift 2 ;;
    --domain-max) domain_max="${2:?--domain-max needs a value}"; shift 2 ;;
    --data-protection) data_protection="${2:?--data-protection needs a value}"; shift 2 ;;
    --peer) peers+=("${2:?--peer needs a name}"); shift 2 ;;
    *) echo "make_keystore.sh: unknown argument $1" >&2; usage ;;
  esac
done
case "$days" in ''|*[!0-9]*) echo "make_keystore.sh: --days $days: a positive integer" >&2; exit 2 ;; esac
case "$domain_max" in ''|*[!0-9]*) echo "make_keystore.sh: --domain-max $domain_max: 0-232" >&2; exit 2 ;; esac
case "$data_protection" in NONE|SIGN|ENCRYPT) ;; *) echo "make_keystore.sh: --data-protection $data_protection: NONE, SIGN or ENCRYPT" >&2; exit 2 ;; esac
for p in ${peers[@]+"${peers[@]}"}; do
  case "$p" in
    ''|*[!A-Za-z0-9_]*) echo "make_keystore.sh: --peer $p: letters, digits and _ only" >&2; exit 2 ;;
    rodr_controller|arm_plant_sim|rodr_bag|rodr_view|rodr_bag_player) echo "make_keystore.sh: --peer $p: that enclave is the node's" >&2; exit 2 ;;
  esac
done
if [ "$days" -lt 1 ] || [ "$domain_max" -gt 232 ]; then
  echo "make_keystore.sh: --days >= 1, --domain-max <= 232" >&2; exit 2
fi
if [ -e "$ks/enclaves" ]; then
  echo "make_keystore.sh: $ks/enclaves exists: choose a new keystore directory" >&2; exit 2
fi
command -v openssl >/dev/null || { echo "make_keystore.sh: openssl not found" >&2; exit 1; }

mkdir -p "$ks/public" "$ks/private" "$ks/enclaves"
umask 077
now=$(date -u +%Y-%m-%dT%H:%M:%S)
until=$(date -u -d "+$days days" +%Y-%m-%dT%H:%M:%S)

errlog=$(mktemp)
trap 'rm -f "$errlog"' EXIT
ossl() { # openssl ARGS..., quiet unless it fails (then its messages and exit 1)
  if ! openssl "$@" 2>"$errlog"; then
    echo "make_keystore.sh: openssl $1 failed:" >&2; cat "$errlog" >&2; exit 1
  fi
}
new_key() { ossl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1"; }

# The two certificate authorities (self-signed).
for ca in identity_ca permissions_ca; do
  new_key "$ks/private/$ca.key.pem"
  ossl req -new -x509 -sha256 -days "$days" -key "$ks/private/$ca.key.pem" \
    -subj "/CN=rodr ${ca/_/ } CA" -out "$ks/public/$ca.cert.pem" \
    -addext "basicConstraints=critical,CA:TRUE"
done

sign() { # sign IN OUT: S/MIME, detached, text, SHA-256, by the permissions CA
  ossl smime -sign -text -md sha256 -in "$1" -out "$2" \
    -signer "$ks/public/permissions_ca.cert.pem" -inkey "$ks/private/permissions_ca.key.pem"
}

cat > "$ks/enclaves/governance.xml" <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>$domain_max</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>ENCRYPT</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>$data_protection</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
sign "$ks/enclaves/governance.xml" "$ks/enclaves/governance.p7s"

topics_xml() { for t in "$@"; do printf '            <topic>%s</topic>\n' "$t"; done; }

# What every ros2-client node publishes and reads besides its own topics.
common_pub=(ros_discovery_info rt/rosout rt/parameter_events)
# rt/clock: ros2-client's spinner always reads /clock (and stops if it may not).
common_sub=(ros_discovery_info rt/parameter_events rt/clock)
services() { # services NODE: its parameter services, served (sub requests, pub replies)
  for s in describe_parameters get_parameter_types get_parameters list_parameters set_parameters set_parameters_atomically; do
    echo "$1/$s"
  done
}

enclave() { # enclave NAME "PUB TOPICS" "SUB TOPICS" "SERVICES CALLED (node names)" [NODE] [bare]
  # NODE: the node's name if not NAME (its own parameter services are rq/NODE/..., rr/NODE/...).
  # bare: not a ros2-client node: exactly the topics given (no common ones, no parameter services).
  local name="$1" path="/rodr/$1" dir="$ks/enclaves/rodr/$1" node_name="${5:-$1}"
  local -a pubs subs
  read -r -a pubs <<<"$2"; read -r -a subs <<<"$3"
  if [ "${6:-}" != bare ]; then
    pubs+=("${common_pub[@]}"); subs+=("${common_sub[@]}")
    for s in $(services "$node_name"); do subs+=("rq/${s}Request"); pubs+=("rr/${s}Reply"); done
  fi
  for node in $4; do
    for s in $(services "$node"); do pubs+=("rq/${s}Request"); subs+=("rr/${s}Reply"); done
  done
  mkdir -p "$dir"
  new_key "$dir/key.pem"
  # A '/' inside an openssl -subj value must be escaped.
  ossl req -new -sha256 -key "$dir/key.pem" -subj "/CN=${path//\//\\/}" -out "$dir/req.csr"
  ossl x509 -req -sha256 -days "$days" -in "$dir/req.csr" -CA "$ks/public/identity_ca.cert.pem" \
    -CAkey "$ks/private/identity_ca.key.pem" -CAcreateserial -out "$dir/cert.pem"
  rm -f "$dir/req.csr"
  cp "$ks/public/identity_ca.cert.pem" "$ks/public/permissions_ca.cert.pem" "$dir/"
  cp "$ks/enclaves/governance.p7s" "$dir/"
  {
    echo '<?xml version="1.0" encoding="UTF-8"?>'
    echo '<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">'
    echo '  <permissions>'
    echo "    <grant name=\"$path\">"
    echo "      <subject_name>CN=$path</subject_name>"
    echo "      <validity><not_before>$now</not_before><not_after>$until</not_after></validity>"
    echo '      <allow_rule>'
    echo "        <domains><id_range><min>0</min><max>$domain_max</max></id_range></domains>"
    if [ "${#pubs[@]}" -gt 0 ]; then
      echo '        <publish>'; echo '          <topics>'; topics_xml "${pubs[@]}"; echo '          </topics>'; echo '        </publish>'
    fi
    echo '        <subscribe>'; echo '          <topics>'; topics_xml "${subs[@]}"; echo '          </topics>'; echo '        </subscribe>'
    echo '      </allow_rule>'
    echo '      <default>DENY</default>'
    echo '    </grant>'
    echo '  </permissions>'
    echo '</dds>'
  } > "$dir/permissions.xml"
  sign "$dir/permissions.xml" "$dir/permissions.p7s"
}

enclave rodr_controller "rt/motor_voltages rt/rodr_controller/reference" "rt/joint_states rt/clock" ""
enclave arm_plant_sim "rt/joint_states rt/clock" "rt/motor_voltages rt/rodr_controller/reference" ""
# The recorder (node rodr_bag_recorder) publishes nothing but what every node needs; it calls the
# nodes' parameter services.
enclave rodr_bag "" "rt/joint_states rt/clock rt/motor_voltages rt/rodr_controller/reference rt/rosout" \
  "rodr_controller arm_plant_sim" rodr_bag_recorder
# The live view (rodr-view, node rodr_view) reads what the recorder reads and calls the nodes'
# parameter services (the viewer's parameter panel sets the controller's).
enclave rodr_view "" "rt/joint_states rt/clock rt/motor_voltages rt/rodr_controller/reference rt/rosout" \
  "rodr_controller arm_plant_sim"
# The player publishes what it plays.
enclave rodr_bag_player "rt/joint_states rt/clock rt/motor_voltages rt/rodr_controller/reference" "" ""
# Plain DDS peers (--peer): subscribe only, no ros2-client topics.
extra=""
for p in ${peers[@]+"${peers[@]}"}; do
  enclave "$p" "" "rt/joint_states rt/motor_voltages rt/rodr_controller/reference rt/clock rt/rosout rt/parameter_events" "" "" bare
  extra="$extra, /rodr/$p"
done
echo "keystore ready: $ks (enclaves /rodr/rodr_controller, /rodr/arm_plant_sim, /rodr/rodr_bag, /rodr/rodr_view, /rodr/rodr_bag_player$extra)"
