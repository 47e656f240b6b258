#!/usr/bin/env bash
# Installs what is needed, builds, and runs the whole test suite under ctest
# (unit, integration, CLI, format check, sanitizer builds, benchmark smoke runs, the Debian
# package).
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/install-deps.sh
# The fresh Debian root the package tests install into (tests/package), made once and cached in
# build/: debootstrap mostly waits on Debian's mirror, so it runs beside the build. When it cannot
# be made the run goes on, and package.install and package.upgrade fail saying why.
scripts/package-root.sh &
package_root=$!
# Debian's kernel for vcan.qemu, fetched from the mirror and unpacked into build/vcan/kernel the
# same way: the test runs alone on the machine (RUN_SERIAL), where waiting on the mirror (6 s to
# fetch, 3 s to unpack in the fresh clone's run; more on a slow mirror) holds every other test up.
# When it fails here, the test fetches it itself and says why it cannot.
scripts/vcan-test.sh --kernel-only build >/dev/null &
vcan_kernel=$!
scripts/build.sh
wait "$package_root" || echo "test.sh: no Debian root for the package tests (scripts/package-root.sh failed, above)" >&2
wait "$vcan_kernel" || echo "test.sh: no kernel for vcan.qemu yet (scripts/vcan-test.sh --kernel-only failed, above)" >&2
cd build
# A ctest slot is half a core (cmake/AnkleTargets.cmake): the suites that mostly wait on real time
# take one, the tests that keep a core busy two. ctest's own closing line ("N% tests passed, N
# tests failed out of M") ends the run.
ctest --output-on-failure --parallel "$((2 * $(nproc)))" --timeout 600
