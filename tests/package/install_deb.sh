#!/usr/bin/env bash
# Installs (or upgrades to) a .deb inside $ANKLE_ROOT the way an administrator would, with apt
# (its dependencies from Debian's mirror), and checks what the package promises at once: the
# unit enabled for boot (`systemctl --root`, no systemd runs in the root), the system user, the
# state directory ankled's only; the clinic records service's unit shipped but not enabled (only
# a records host runs it), its user, its configuration file.
#   tests/package/install_deb.sh FILE.deb
set -euo pipefail
root="${ANKLE_ROOT:?run through tests/package/in_root.sh}"
deb="$1"
fail() { echo "install_deb: FAIL: $*" >&2; exit 1; }
cp "$deb" "$root/tmp/"
name="$(basename "$deb")"
# dpkg without fsync in this throw-away root: its fsync storm stalls every other writer on the
# disk (ext4's journal) for tens of milliseconds, and the suite's CAN rigs beside this test write
# their bus traces in the simulator's own thread (3 missed readings are a quick stop).
mkdir -p "$root/etc/dpkg/dpkg.cfg.d"
echo force-unsafe-io >"$root/etc/dpkg/dpkg.cfg.d/ankle-test-unsafe-io"
flock "${ANKLE_APT_LOCK:?}" chroot "$root" env DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends \
  "/tmp/$name" >"$root/tmp/apt.log" 2>&1 || { tail -30 "$root/tmp/apt.log" >&2; fail "apt-get install ./$name"; }
version="$(dpkg-deb -f "$deb" Version)"
installed="$(chroot "$root" dpkg-query -W -f='${Status} ${Version}' ankled)"
[ "$installed" = "install ok installed $version" ] || fail "dpkg says '$installed', not version $version installed"
enabled="$(systemctl --root="$root" is-enabled ankled.service 2>&1 || true)"
[ "$enabled" = enabled ] || fail "systemctl --root is-enabled ankled says '$enabled'"
chroot "$root" getent passwd ankled >/dev/null || fail "no user ankled"
owner="$(chroot "$root" stat -c "%U:%G %a" /var/lib/ankled)"
[ "$owner" = "ankled:ankled 750" ] || fail "/var/lib/ankled is '$owner', not ankled:ankled 750"
records="$(systemctl --root="$root" is-enabled ankle-records.service 2>&1 || true)"
[ "$records" = disabled ] || fail "systemctl --root is-enabled ankle-records says '$records', not disabled"
chroot "$root" getent passwd ankle-records >/dev/null || fail "no user ankle-records"
# The shipped configuration file is one the installed service reads (unknown keys are refused,
# exit 2); no database here, so it stops at the connection (exit 1) and says so.
set +e
out="$(chroot "$root" runuser -u ankle-records -- /usr/bin/ankle-records \
  --config /etc/ankle-records/ankle-records.toml --migrate-only 2>&1)"
status=$?
set -e
[ "$status" = 1 ] && echo "$out" | grep -q "cannot connect to the records database" ||
  fail "ankle-records with the shipped configuration: exit $status, $out"
echo "install_deb: $name installed, ankled.service $enabled, ankle-records.service $records, /var/lib/ankled $owner"
