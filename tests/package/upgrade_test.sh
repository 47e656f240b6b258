#!/usr/bin/env bash
# ctest package.upgrade: the older package (the same tree as a lower version) installed into a
# fresh Debian root, sessions recorded with it, then the current package installed over it:
# every session still there as it was, the unit still enabled, the configuration file left as
# it was. Run through tests/package/in_root.sh.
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
