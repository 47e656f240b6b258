#!/usr/bin/env bash
# ctest package.upgrade: the older package (the same tree as a lower version) installed into a
# fresh Debian root, sessions recorded with it, then the current package installed over it:
# every session still there as it was, the unit still enabled, the configuration file left as
# it was. Then removal keeps the database, and only a purge deletes it. Run through
# tests/package/in_root.sh.
#   tests/package/upgrade_test.sh OLDER.deb CURRENT.deb
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
netns="$here/../../scripts/netns.sh"
root="${ANKLE_ROOT:?run through tests/package/in_root.sh}"
"$here/install_deb.sh" "$1"
record="$(mktemp)"
trap 'rm -f "$record"' EXIT
"$netns" /usr/bin/python3 "$here/installed_ankled.py" make-sessions "$record" 3
conffile_before="$(sha256sum <"$root/etc/ankled/ankled.toml")"
"$here/install_deb.sh" "$2"
[ "$(sha256sum <"$root/etc/ankled/ankled.toml")" = "$conffile_before" ] ||
  { echo "upgrade_test: FAIL: the upgrade changed /etc/ankled/ankled.toml" >&2; exit 1; }
"$netns" /usr/bin/python3 "$here/installed_ankled.py" check-sessions "$record"

fail() { echo "upgrade_test: FAIL: $*" >&2; exit 1; }
chroot "$root" env DEBIAN_FRONTEND=noninteractive apt-get remove -y -q ankled >"$root/tmp/apt.log" 2>&1 ||
  { tail -20 "$root/tmp/apt.log" >&2; fail "apt-get remove ankled"; }
[ -s "$root/var/lib/ankled/ankled.db" ] || fail "apt-get remove deleted the database"
[ "$(systemctl --root="$root" is-enabled ankled.service 2>&1 || true)" != enabled ] ||
  fail "ankled.service still enabled after apt-get remove"
chroot "$root" env DEBIAN_FRONTEND=noninteractive apt-get purge -y -q ankled >"$root/tmp/apt.log" 2>&1 ||
  { tail -20 "$root/tmp/apt.log" >&2; fail "apt-get purge ankled"; }
[ ! -e "$root/var/lib/ankled" ] || fail "apt-get purge left /var/lib/ankled"
[ ! -e "$root/etc/ankled/ankled.toml" ] || fail "apt-get purge left /etc/ankled/ankled.toml"
echo "upgrade_test: removal kept the database, purge deleted it and the configuration"
