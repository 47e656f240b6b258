#!/usr/bin/env bash
# Runs a command beside a throw-away copy of the fresh Debian root that scripts/package-root.sh
# cached in BUILD/package-root/bookworm: an overlay on it in a private mount namespace, with
# /proc and /dev, and apt's download cache kept in BUILD/package-root/archives across runs (the
# package's dependencies are fetched once). The cached root is never changed; nothing the
# command does to the copy outlives it.
#   tests/package/in_root.sh BUILD COMMAND [ARGS...]     (COMMAND finds the root in $ANKLE_ROOT)
set -euo pipefail
build="$(cd "$1" && pwd)"
shift
base="$build/package-root"
if [ ! -f "$base/bookworm/.ankled-test-root" ]; then
  echo "in_root: no fresh Debian root in $base/bookworm: scripts/test.sh makes it before ctest" \
    "(scripts/package-root.sh, which needs Debian's mirror)" >&2
  exit 1
fi
if [ -z "${ANKLE_IN_ROOT_NAMESPACE:-}" ]; then
  export ANKLE_IN_ROOT_NAMESPACE=1
  exec unshare --mount --propagation private "$0" "$build" "$@"
fi
mkdir -p "$base/archives/partial"
work="$(mktemp -d "$base/run.XXXXXX")"
root="$work/root"
cleanup() {
  umount -R "$root" 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
mkdir -p "$work/upper" "$work/work" "$root"
mount -t overlay overlay -o "lowerdir=$base/bookworm,upperdir=$work/upper,workdir=$work/work" "$root"
mount -t proc proc "$root/proc"
mount --rbind /dev "$root/dev"
mount --bind "$base/archives" "$root/var/cache/apt/archives"
export ANKLE_ROOT="$root"
# apt locks the download cache, which the roots of tests running at once share: they take turns.
export ANKLE_APT_LOCK="$base/archives.lock"
"$@"
