#!/usr/bin/env bash
# ctest package.install: the .deb installed into a fresh Debian root, then the unit's command run
# from the installed files as the user ankled (--simulate, loopback only) and a session run
# through REST. Run through tests/package/in_root.sh.
#   tests/package/install_test.sh FILE.deb
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
"$here/install_deb.sh" "$1"
"$here/../../scripts/netns.sh" /usr/bin/python3 "$here/installed_ankled.py" session
