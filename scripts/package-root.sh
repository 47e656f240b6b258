#!/usr/bin/env bash
# Makes the fresh Debian root the package tests install the .deb into (tests/package):
# `debootstrap --variant=minbase bookworm`, once, cached in build/package-root/ (about 25 s and
# 200 MB; it needs Debian's mirror). The tests never change it: each mounts a throw-away overlay
# on it (tests/package/in_root.sh). Idempotent: a complete root is kept.
#   ANKLE_DEBIAN_MIRROR (default http://deb.debian.org/debian)
set -euo pipefail
cd "$(dirname "$0")/.."
base="$PWD/build/package-root"
root="$base/bookworm"
stamp="$root/.ankled-test-root"
if [ -f "$stamp" ]; then
  echo "package-root: $root is ready"
  exit 0
fi
command -v debootstrap >/dev/null || { echo "package-root: debootstrap is missing (scripts/install-deps.sh)" >&2; exit 1; }
mirror="${ANKLE_DEBIAN_MIRROR:-http://deb.debian.org/debian}"
rm -rf "$root"
mkdir -p "$root" "$base/archives/partial"
start=$(date +%s)
debootstrap --variant=minbase bookworm "$root" "$mirror" >"$base/debootstrap.log" 2>&1 ||
  { tail -20 "$base/debootstrap.log" >&2; echo "package-root: debootstrap failed (log: $base/debootstrap.log)" >&2; exit 1; }
# The package lists, so that `apt-get install ./ankled.deb` in the tests can fetch its
# dependencies; nothing is installed beyond debootstrap's own.
cp /etc/resolv.conf "$root/etc/resolv.conf"
printf 'deb %s bookworm main\n' "$mirror" >"$root/etc/apt/sources.list"
chroot "$root" apt-get update -qq >>"$base/debootstrap.log" 2>&1 ||
  { tail -20 "$base/debootstrap.log" >&2; echo "package-root: apt-get update in the root failed" >&2; exit 1; }
chroot "$root" apt-get clean
touch "$stamp"
echo "package-root: $root made in $(( $(date +%s) - start )) s"
