#!/usr/bin/env bash
# Makes the Debian package from the build tree scripts/build.sh made (no second build):
#   scripts/package.sh                      build/ankled_<version>-1_amd64.deb
#   scripts/package.sh --version V --output DIR   the same tree as version V (the upgrade test's
#                                                 older package), in DIR
#   ... --previous-schema                         with the store's schema one version older
#                                                 (ankled-previous-schema as /usr/bin/ankled)
# Prints the .deb's path, and nothing else, on stdout (`sudo apt install "$(scripts/package.sh)"`).
set -euo pipefail
cd "$(dirname "$0")/.."
version=""
output="$PWD/build"
targets=(ankled ankle-plan ankle-dds-logger ankle-records ankle_package_files)
while [ $# -gt 0 ]; do
  case "$1" in
    --version) version="$2"; shift 2 ;;
    --output) output="$(mkdir -p "$2" && cd "$2" && pwd)"; shift 2 ;;
    --previous-schema) targets+=(ankled-previous-schema); export ANKLE_PACKAGE_PREVIOUS_SCHEMA=1; shift ;;
    *) echo "package.sh: unknown argument $1" >&2; exit 2 ;;
  esac
done
[ -f build/CMakeCache.txt ] || { echo "package.sh: no build tree (run scripts/build.sh)" >&2; exit 1; }
# What the package holds and nothing else: up to date already after scripts/build.sh.
cmake --build build --target "${targets[@]}" >&2
cd build
staging="$(mktemp -d "$PWD/cpack.XXXXXX")"
trap 'rm -rf "$staging"' EXIT
args=(-G DEB -B "$staging")
[ -n "$version" ] && args+=(-R "$version")
cpack "${args[@]}" >"$staging/cpack.log" 2>&1 || { cat "$staging/cpack.log" >&2; exit 1; }
deb="$(find "$staging" -maxdepth 1 -name 'ankled_*.deb' -print -quit)"
[ -n "$deb" ] || { cat "$staging/cpack.log" >&2; echo "package.sh: cpack made no .deb" >&2; exit 1; }
mv -f "$deb" "$output/"
echo "$output/$(basename "$deb")"
