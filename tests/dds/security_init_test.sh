#!/usr/bin/env bash
# scripts/dds-security-init.sh checked with OpenSSL and an XML parser (ctest dds.security_init):
# the certificates chain to the identity CA and not to the permissions CA, the documents verify
# against the permissions CA and say what docs/dds.md says (encryption, no unauthenticated
# participant, the grants of each role with the certificate's subject), the keys are private,
# and bad options or an existing directory write nothing. Ends with "N passed, N failed".
set -uo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
init="$root/scripts/dds-security-init.sh"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
passed=0
failed=0
check() {  # check "what" command...
  local what=$1
  shift
  if "$@" >/dev/null 2>&1; then passed=$((passed + 1)); else failed=$((failed + 1)); echo "FAIL $what"; fi
}
refuses() { ! "$@"; }

d="$tmp/sec"
check "the script runs" "$init" "$d" --domain 7 --days 30 --device-id ankle-ward-3
for role in device logger records monitor; do
  check "$role: certificate chains to the identity CA" \
    openssl verify -CAfile "$d/identity_ca.pem" "$d/$role/cert.pem"
  check "$role: certificate does not chain to the permissions CA" \
    refuses openssl verify -CAfile "$d/permissions_ca.pem" "$d/$role/cert.pem"
  check "$role: key matches the certificate" sh -c \
    "[ \"\$(openssl pkey -in '$d/$role/key.pem' -pubout)\" = \"\$(openssl x509 -in '$d/$role/cert.pem' -noout -pubkey)\" ]"
  check "$role: key is owner-only" sh -c "[ \"\$(stat -c %a '$d/$role/key.pem')\" = 600 ]"
  check "$role: permissions verify against the permissions CA and are the file" sh -c \
    "openssl smime -verify -text -in '$d/$role/permissions.p7s' -CAfile '$d/permissions_ca.pem' 2>/dev/null | tr -d '\r' | cmp -s - '$d/$role/permissions.xml'"
  check "$role: permissions do not verify against the identity CA" \
    refuses openssl smime -verify -text -in "$d/$role/permissions.p7s" -CAfile "$d/identity_ca.pem" -out /dev/null
  subject=$(openssl x509 -in "$d/$role/cert.pem" -noout -subject -nameopt RFC2253 | sed 's/^subject=//')
  check "$role: the grant names the certificate's subject" \
    grep -qF "<subject_name>$subject</subject_name>" "$d/$role/permissions.xml"
  check "$role: its directory is all it needs, and holds no CA key" sh -c \
    "cmp -s '$d/identity_ca.pem' '$d/$role/identity_ca.pem' && cmp -s '$d/permissions_ca.pem' '$d/$role/permissions_ca.pem' && cmp -s '$d/governance.p7s' '$d/$role/governance.p7s' && ! ls '$d/$role' | grep -q '\.key\$'"
  check "$role: the certificate is valid for 30 days, not more" sh -c \
    "openssl x509 -in '$d/$role/cert.pem' -noout -checkend $((29 * 86400)) && ! openssl x509 -in '$d/$role/cert.pem' -noout -checkend $((31 * 86400))"
done
check "CA keys are owner-only" sh -c "[ \"\$(stat -c %a '$d/identity_ca.key')\" = 600 ] && [ \"\$(stat -c %a '$d/permissions_ca.key')\" = 600 ]"
check "the directory is owner-only" sh -c "[ \"\$(stat -c %a '$d')\" = 700 ]"
check "governance verifies against the permissions CA and is the file" sh -c \
  "openssl smime -verify -text -in '$d/governance.p7s' -CAfile '$d/permissions_ca.pem' 2>/dev/null | tr -d '\r' | cmp -s - '$d/governance.xml'"
sed 's/ENCRYPT/NONE/' "$d/governance.p7s" >"$tmp/tampered.p7s"
check "a governance changed after signing does not verify" \
  refuses openssl smime -verify -text -in "$tmp/tampered.p7s" -CAfile "$d/permissions_ca.pem" -out /dev/null
check "the device's subject carries its id" grep -q "CN=ankle-ward-3" "$d/device/permissions.xml"

# (S/MIME signs the text with CRLF line ends; the files keep LF.)
# What the documents say, read with an XML parser.
check "the documents say what docs/dds.md says" python3 - "$d" <<'PY'
import sys, xml.etree.ElementTree as ET
d = sys.argv[1]
g = ET.parse(f"{d}/governance.xml").getroot()
rule = g.find("domain_access_rules/domain_rule")
assert rule.find("domains/id").text == "7"
assert rule.find("allow_unauthenticated_participants").text == "false"
assert rule.find("enable_join_access_control").text == "true"
assert rule.find("discovery_protection_kind").text == "ENCRYPT"
assert rule.find("liveliness_protection_kind").text == "ENCRYPT"
topics = rule.findall("topic_access_rules/topic_rule")
assert [t.find("topic_expression").text for t in topics] == ["ankle_rehab_*"]
for k in ("metadata_protection_kind", "data_protection_kind"):
    assert topics[0].find(k).text == "ENCRYPT", k
for k in ("enable_read_access_control", "enable_write_access_control"):
    assert topics[0].find(k).text == "true", k

def grant(role):
    p = ET.parse(f"{d}/{role}/permissions.xml").getroot()
    grants = p.findall("permissions/grant")
    assert len(grants) == 1
    g = grants[0]
    assert g.find("default").text == "DENY"
    allow = g.findall("allow_rule")
    assert len(allow) == 1 and allow[0].find("domains/id").text == "7"
    pub = [t.text for t in allow[0].findall("publish/topics/topic")]
    sub = [t.text for t in allow[0].findall("subscribe/topics/topic")]
    deny = g.findall("deny_rule")
    denied = [t.text for r in deny for t in r.findall("publish/topics/topic")]
    # A deny rule decides only when it comes first (the first rule naming a topic wins).
    assert not deny or list(g).index(deny[0]) < list(g).index(allow[0])
    assert not any(r.findall("subscribe") for r in deny)
    return pub, sub, denied

# The device publishes all but the records service's two topics (the acknowledgement of its
# outbox and the clinic's patients), which are all it reads.
records_own = ["ankle_rehab_OutboxAck", "ankle_rehab_ClinicPatient"]
assert grant("device") == (["ankle_rehab_*"], records_own, records_own)
pub, sub, denied = grant("logger")
assert pub == [] and denied == [] and sorted(sub) == sorted(["ankle_rehab_SessionState", "ankle_rehab_RepetitionReport",
    "ankle_rehab_SessionSummary", "ankle_rehab_Assessment", "ankle_rehab_StrengthReport",
    "ankle_rehab_SafetyEvent",
    "ankle_rehab_DeviceState"]), sub
assert "ankle_rehab_Telemetry" not in sub and not any("*" in t for t in sub)
assert grant("monitor") == ([], ["ankle_rehab_*"], [])
pub, records_sub, denied = grant("records")
assert pub == records_own and denied == []
assert sorted(records_sub) == sorted(sub + ["ankle_rehab_Heartbeat",
    "ankle_rehab_DeviceIdentity2", "ankle_rehab_OutboxRecord"]), records_sub
PY

# A second run into the same directory writes nothing; --force replaces everything.
before=$(md5sum "$d/identity_ca.pem")
check "an existing directory is refused" refuses "$init" "$d"
check "and left as it was" sh -c "[ \"\$(md5sum '$d/identity_ca.pem')\" = \"$before\" ]"
check "--force replaces it" "$init" "$d" --force
check "with a new CA" sh -c "[ \"\$(md5sum '$d/identity_ca.pem')\" != \"$before\" ]"
check "and no leftover work directory" sh -c "! ls -A '$tmp' | grep -q '^\\.dds-security'"
for bad in "--domain 233" "--domain x" "--days 0" "--device-id a/b" "--bogus"; do
  # shellcheck disable=SC2086
  check "bad option $bad is refused" refuses "$init" "$tmp/bad" $bad
  check "and writes nothing ($bad)" sh -c "[ ! -e '$tmp/bad' ]"
done

echo "$passed passed, $failed failed"
[ "$failed" -eq 0 ]
