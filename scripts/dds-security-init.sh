#!/usr/bin/env bash
# Creates the files a DDS Security 1.1 domain of this device needs (docs/dds.md, "Securing the
# domain"), with OpenSSL only, into a directory an administrator can inspect:
#   identity_ca.pem / .key        the CA that vouches for every participant's certificate
#   permissions_ca.pem / .key     the CA that signs governance and permissions documents
#   governance.xml / .p7s         the domain's rules, S/MIME-signed by the permissions CA
#   <role>/cert.pem, key.pem      a participant's identity, signed by the identity CA
#   <role>/permissions.xml / .p7s what it may publish and read, signed by the permissions CA
#   <role>/identity_ca.pem, permissions_ca.pem, governance.p7s: copies, so that each role's
#                                 directory is all that participant needs (no CA key in it)
# for the roles device (publishes the ankle_rehab_* topics but OutboxAck and ClinicPatient, reads
# only those two), logger (reads the session topics, not Telemetry), records (the clinic records
# service, ankle-records: reads the session topics, Heartbeat, DeviceIdentity2 and OutboxRecord,
# and alone publishes OutboxAck and ClinicPatient, docs/clinic.md) and monitor (reads every topic).
# A hospital with its own CAs replaces the two CA files and signs with its own keys.
#   scripts/dds-security-init.sh DIR [--domain N] [--days N] [--device-id ID] [--force]
set -euo pipefail

usage() {
  sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}
dir=""
domain=0
days=365
device_id="ankle-rehab-1"
force=0
while [ $# -gt 0 ]; do
  case "$1" in
    --domain) domain=${2:?--domain needs a number}; shift 2 ;;
    --days) days=${2:?--days needs a number}; shift 2 ;;
    --device-id) device_id=${2:?--device-id needs a name}; shift 2 ;;
    --force) force=1; shift ;;
    -h|--help) usage ;;
    -*) echo "dds-security-init: unknown option $1" >&2; usage ;;
    *) [ -z "$dir" ] || usage; dir=$1; shift ;;
  esac
done
[ -n "$dir" ] || usage
case "$domain" in ''|*[!0-9]*) echo "dds-security-init: --domain must be 0..232, got '$domain'" >&2; exit 2 ;; esac
[ "$domain" -le 232 ] || { echo "dds-security-init: --domain must be 0..232, got $domain" >&2; exit 2; }
case "$days" in ''|*[!0-9]*|0) echo "dds-security-init: --days must be a whole number of days, at least 1, got '$days'" >&2; exit 2 ;; esac
case "$device_id" in *[!A-Za-z0-9._-]*|'') echo "dds-security-init: --device-id may hold letters, digits, '.', '_' and '-' only" >&2; exit 2 ;; esac
command -v openssl >/dev/null || { echo "dds-security-init: openssl is not installed" >&2; exit 1; }
if [ -e "$dir" ] && [ -n "$(ls -A "$dir" 2>/dev/null)" ]; then
  if [ "$force" = 1 ]; then
    rm -rf "$dir"
  else
    echo "dds-security-init: $dir exists and is not empty: nothing written (--force replaces it)" >&2
    exit 1
  fi
fi
umask 077
mkdir -p "$dir"
# Build in a sibling directory, then move into place: an interrupted run leaves no half set.
work=$(mktemp -d "$(dirname "$dir")/.dds-security.XXXXXX")
trap 'rm -rf "$work"' EXIT

org="O=Ankle Rehabilitation Device"
ec_key() { openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:prime256v1 -out "$1" 2>/dev/null; }
# digitalSignature too: the permissions CA signs the documents itself (S/MIME checks it).
ca() {  # ca NAME "CN": a self-signed CA certificate and its key
  ec_key "$work/$1.key"
  openssl req -new -x509 -sha256 -key "$work/$1.key" -days "$days" -subj "/$org/CN=$2" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign,digitalSignature" \
    -out "$work/$1.pem" 2>/dev/null
}
ca identity_ca "Ankle DDS Identity CA"
ca permissions_ca "Ankle DDS Permissions CA"

# UTC validity of the grants, as the certificates'.
not_before=$(date -u +%Y-%m-%dT%H:%M:%S)
not_after=$(date -u -d "+$days days" +%Y-%m-%dT%H:%M:%S)
sign() {  # sign FILE: FILE.p7s, S/MIME (multipart/signed, the signer's certificate inside)
  openssl smime -sign -text -in "$1" -out "${1%.xml}.p7s" -signer "$work/permissions_ca.pem" \
    -inkey "$work/permissions_ca.key" -md sha256 2>/dev/null
}
domains="<domains><id>$domain</id></domains>"
xsd=http://www.omg.org/spec/DDS-SECURITY/20170901

cat >"$work/governance.xml" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<!-- Domain $domain of the ankle rehabilitation device: nobody without a certificate of the
     identity CA joins; discovery, liveliness and every ankle_rehab_* topic are encrypted
     (data and metadata), and reading and writing need a grant in a signed permissions file. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="$xsd/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      $domains
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>ankle_rehab_*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
XML
sign "$work/governance.xml"

session_topics="<topic>ankle_rehab_SessionState</topic><topic>ankle_rehab_RepetitionReport</topic><topic>ankle_rehab_SessionSummary</topic><topic>ankle_rehab_Assessment</topic><topic>ankle_rehab_StrengthReport</topic><topic>ankle_rehab_SafetyEvent</topic><topic>ankle_rehab_DeviceState</topic>"
participant() {  # participant ROLE "CN" RULE [DENY]: certificate, key and signed permissions
  local role=$1 cn=$2 rule=$3 deny=${4:-}
  mkdir -p "$work/$role"
  ec_key "$work/$role/key.pem"
  openssl req -new -sha256 -key "$work/$role/key.pem" -subj "/$org/CN=$cn" -out "$work/$role/req.csr" 2>/dev/null
  openssl x509 -req -sha256 -in "$work/$role/req.csr" -CA "$work/identity_ca.pem" \
    -CAkey "$work/identity_ca.key" -CAcreateserial -CAserial "$work/identity_ca.srl" -days "$days" \
    -extfile <(printf 'basicConstraints=critical,CA:FALSE\nkeyUsage=critical,digitalSignature,keyAgreement\n') \
    -out "$work/$role/cert.pem" 2>/dev/null
  rm -f "$work/$role/req.csr"
  # The grant names the certificate's subject as the plugins compare it (RFC 2253).
  local subject
  subject=$(openssl x509 -in "$work/$role/cert.pem" -noout -subject -nameopt RFC2253 | sed 's/^subject=//')
  cat >"$work/$role/permissions.xml" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<!-- What the $role may do on domain $domain; everything else is denied. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="$xsd/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="ankle_$role">
      <subject_name>$subject</subject_name>
      <validity>
        <not_before>$not_before</not_before>
        <not_after>$not_after</not_after>
      </validity>
${deny:+      <deny_rule>
        $domains
        $deny
      </deny_rule>
}      <allow_rule>
        $domains
        $rule
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
XML
  sign "$work/$role/permissions.xml"
  cp "$work/identity_ca.pem" "$work/permissions_ca.pem" "$work/governance.p7s" "$work/$role/"
}
# The device's subscriptions are the records service's: the acknowledgement of its outbox and
# the clinic's patients (docs/clinic.md); it may publish every topic but those two (the first
# rule that names a topic decides), so no robot can acknowledge another's records nor make a
# clinic patient.
ack="<topics><topic>ankle_rehab_OutboxAck</topic><topic>ankle_rehab_ClinicPatient</topic></topics>"
participant device "$device_id" \
  "<publish><topics><topic>ankle_rehab_*</topic></topics></publish><subscribe>$ack</subscribe>" \
  "<publish>$ack</publish>"
participant logger "hospital logger" "<subscribe><topics>$session_topics</topics></subscribe>"
# The records service meets each robot by its identity and shows whether it is live; it reads
# the robots' outbox records and alone acknowledges them and publishes the clinic's patients.
records_topics="$session_topics<topic>ankle_rehab_Heartbeat</topic><topic>ankle_rehab_DeviceIdentity2</topic><topic>ankle_rehab_OutboxRecord</topic>"
participant records "clinic records" "<publish>$ack</publish><subscribe><topics>$records_topics</topics></subscribe>"
participant monitor "monitor" "<subscribe><topics><topic>ankle_rehab_*</topic></topics></subscribe>"
rm -f "$work/identity_ca.srl"

mv "$work"/* "$dir"/
chmod 700 "$dir" "$dir"/*/
chmod 600 "$dir"/*.key "$dir"/*/key.pem
chmod 644 "$dir"/*.pem "$dir"/*.xml "$dir"/*.p7s "$dir"/*/cert.pem "$dir"/*/permissions.* \
  "$dir"/*/identity_ca.pem "$dir"/*/permissions_ca.pem "$dir"/*/governance.p7s
echo "dds-security-init: domain $domain, valid $days days, into $dir:"
(cd "$dir" && find . -type f | sort | sed 's/^\.\//  /')
