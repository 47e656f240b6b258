#!/usr/bin/env bash
# The SocketCAN path on a real Linux CAN stack (docs/can.md): boots Debian's own
# kernel (linux-image-amd64, fetched with apt-get download, unpacked with dpkg -x, never
# installed) under qemu with TCG, makes vcan0 in a busybox initramfs that carries the
# host-built ankled and ankle-sim and can-utils, runs the scenarios of tests/vcan/guest.sh,
# and checks can-utils' candump traces and the programs' reports on the host
# (tests/vcan/check_vcan.py). Fails, never skips, when something it needs is missing.
#   scripts/vcan-test.sh [BUILD_DIR]        (default: build)
#   scripts/vcan-test.sh --kernel-only [BUILD_DIR]: only fetch and unpack the kernel into the
#     cache (scripts/test.sh does it beside the build, so the serial test does not wait on the mirror)
# Environment: VCAN_SCENARIOS (default "session flood masterloss linkdown daemon"), VCAN_TIMEOUT_S (160).
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
kernel_only=false
if [ "${1:-}" = --kernel-only ]; then
  kernel_only=true
  shift
fi
mkdir -p "${1:-$repo/build}"
build=$(cd "${1:-$repo/build}" && pwd)
work=$build/vcan
scenarios=${VCAN_SCENARIOS:-session flood masterloss linkdown daemon}
guest_timeout_s=${VCAN_TIMEOUT_S:-160}

# Settings of the emulated run (docs/can.md says why): TCG runs the guest several times
# slower than the host, and on a busy host it stalls one vCPU for up to ~120 ms (measured:
# the simulator's TPDOs up to 116 ms after their SYNC), so the loop runs at 100 Hz (the lowest
# the daemon allows) and a drive's feedback may be missing for 200 ms (20 cycles) before the
# session stops. The defaults (500 Hz, 10 ms) are untouched.
RATE_HZ=100
FEEDBACK_TIMEOUT_MS=200
# For the same reason the nodes wait 300 ms (6 of the master's heartbeat periods) instead of
# 150 ms for the master's heartbeat before they protect themselves.
MASTER_CONSUMER_MS=300
# The sessions' plan (3 deg, peak 3 deg/s) is gentle: a guest stall makes the measured speed
# jump (positions from after the stall against cycle times from before it) and the drives'
# positions stale (tracking error), and neither limit (30 deg/s, 3 mm) must be the one that
# gives way.
AMPLITUDE_DEG=3
OMEGA_DEG_S=3
# The emulator gets the host's CPU when it asks for it: on a busy host (other real-time test
# loops, compilers) a vCPU thread that waits for its turn stalls the guest for hundreds of
# milliseconds, longer than the nodes wait for the master's heartbeat. So qemu runs
# SCHED_RR at the lowest real-time priority (the host's real-time throttling still leaves 5 %
# to the rest); the guest idles most of the time (about half a CPU on average). Without the
# permission, nice -15.
if chrt -r 1 true 2>/dev/null; then
  qemu_priority=(chrt -r 1)
else
  qemu_priority=(nice -n -15)
fi

fail() {
  echo "vcan-test: FAIL: $*" >&2
  exit 1
}
say() { echo "vcan-test: $*"; }
started=$(date +%s.%N)

# --- what the test needs on the host -------------------------------------------------------
need() {
  command -v "$1" >/dev/null 2>&1 || fail "$1 is missing: $2 (scripts/install-deps.sh installs it)"
}
need apt-get "Debian's apt"
need dpkg-deb "Debian's dpkg"
need xz "package xz-utils"

# --- Debian's kernel, cached under build/vcan/kernel -----------------------------------------
kernel=$work/kernel
mkdir -p "$kernel"
if [ ! -f "$kernel/ready" ]; then
  (
    cd "$kernel"
    rm -rf root ./*.deb vmlinux
    say "fetching linux-image-amd64 with apt-get download"
    timeout 300 apt-get download linux-image-amd64 >apt.log 2>&1 ||
      fail "apt-get download linux-image-amd64 failed (no package lists? run apt-get update): $(tail -3 apt.log)"
    meta=$(ls linux-image-amd64_*.deb)
    # The metapackage depends on the versioned image package, which holds the kernel.
    image=$(dpkg-deb -f "$meta" Depends | sed 's/[,|]/\n/g' | sed -n 's/^ *\(linux-image-[0-9][^ ]*\).*/\1/p' | head -1)
    [ -n "$image" ] || fail "$meta names no linux-image package in Depends"
    timeout 300 apt-get download "$image" >>apt.log 2>&1 ||
      fail "apt-get download $image failed: $(tail -3 apt.log)"
    deb=$(ls "$image"_*.deb)
    dpkg -x "$deb" root
    vmlinuz=$(ls root/boot/vmlinuz-*)
    # Boot the uncompressed ELF (qemu's PVH entry): decompressing the bzImage under TCG
    # costs ~5 s per boot. The kernel's payload is the first xz stream in the bzImage.
    offset=$(LC_ALL=C grep -obUaP '\xfd7zXZ\x00' "$vmlinuz" | head -1 | cut -d: -f1)
    [ -n "$offset" ] || fail "no xz payload in $vmlinuz"
    tail -c +$((offset + 1)) "$vmlinuz" >payload.xz
    xz -dc --single-stream payload.xz >vmlinux || fail "cannot decompress $vmlinuz"
    rm payload.xz
    basename "$deb" >ready
  ) || exit 1
fi
if $kernel_only; then
  say "kernel $(cat "$kernel/ready") cached in $kernel"
  exit 0
fi
need qemu-system-x86_64 "package qemu-system-x86"
need candump "package can-utils"
need cangen "package can-utils"
need cansend "package can-utils"
need chrt "package util-linux"
need python3 "package python3"
busybox=/bin/busybox
[ -x $busybox ] || fail "$busybox is missing: package busybox-static"
if ldd $busybox >/dev/null 2>&1; then
  fail "$busybox is dynamically linked: the guest needs package busybox-static"
fi
for b in ankled ankle-sim; do
  [ -x "$build/bin/$b" ] || fail "$build/bin/$b is missing: cmake --build $build --target ankled ankle-sim"
done

release=$(ls "$kernel/root/lib/modules")
moddir=$kernel/root/lib/modules/$release/kernel
say "kernel $(cat "$kernel/ready") ($release)"

# Modules in dependency order (their .modinfo depends= lines): the 9p share, then CAN.
declare -A modpath=() loaded=()
while IFS= read -r -d '' ko; do
  name=${ko##*/}
  name=${name%.ko}
  modpath[$name]=$ko
  modpath[${name//-/_}]=$ko
done < <(find "$moddir" -name '*.ko' -print0)
order=()
add_module() {
  local name=$1 dep
  [ -n "${loaded[$name]:-}" ] && return 0
  local ko=${modpath[$name]:-}
  [ -n "$ko" ] || fail "kernel module $name is not in $(cat "$kernel/ready")"
  for dep in $(strings -a "$ko" | sed -n 's/^depends=//p' | tr ',' ' '); do
    add_module "$dep"
  done
  loaded[$name]=1
  ko=${ko##*/}
  order+=("${ko%.ko}")
}
for m in virtio_pci 9pnet_virtio 9p can can-raw can-dev vcan; do
  add_module "$m"
done

# --- the initramfs ---------------------------------------------------------------------------
guest=$work/guest
rm -rf "$guest"
mkdir -p "$guest"/{bin,usr/local/bin,lib/modules,etc/vcan,proc,sys,dev,run,tmp,out}
cp $busybox "$guest/bin/busybox"
for applet in $($busybox --list); do
  [ "$applet" = busybox ] || ln -s busybox "$guest/bin/$applet"
done
for m in "${order[@]}"; do
  cp "${modpath[$m]}" "$guest/lib/modules/"
done
printf '%s\n' "${order[@]}" >"$guest/etc/vcan/modules"
cat >"$guest/etc/vcan/settings" <<EOF
RATE_HZ=$RATE_HZ
FEEDBACK_TIMEOUT_MS=$FEEDBACK_TIMEOUT_MS
OMEGA_DEG_S=$OMEGA_DEG_S
AMPLITUDE_DEG=$AMPLITUDE_DEG
MASTER_CONSUMER_MS=$MASTER_CONSUMER_MS
SCENARIOS="$scenarios"
EOF
programs=("$build/bin/ankled" "$build/bin/ankle-sim" "$(command -v candump)" "$(command -v cangen)" "$(command -v cansend)"
  "$(command -v chrt)")
for p in "${programs[@]}"; do
  strip -o "$guest/usr/local/bin/$(basename "$p")" "$p"
  # Every library at the path the dynamic loader looks for it.
  for lib in $(ldd "$p" | awk '/=> \//{print $3} /^\t\/lib/{print $1}'); do
    real=$(readlink -f "$lib")
    mkdir -p "$guest$(dirname "$lib")"
    [ -e "$guest$lib" ] || cp "$real" "$guest$lib"
  done
done
cp "$repo/tests/vcan/guest.sh" "$guest/init"
chmod +x "$guest/init"
(cd "$guest" && find . | $busybox cpio -o -H newc 2>/dev/null) >"$work/initramfs.cpio"
say "initramfs $(du -m "$work/initramfs.cpio" | cut -f1) MiB: ${order[*]}"

# --- boot ------------------------------------------------------------------------------------
out=$work/out
rm -rf "$out"
mkdir -p "$out"
say "booting under qemu (TCG, 2 CPUs, host priority: ${qemu_priority[*]}), scenarios: $scenarios"
qemu_rc=0
timeout --kill-after=5 "$guest_timeout_s" "${qemu_priority[@]}" qemu-system-x86_64 \
  -accel tcg,thread=multi -cpu max -smp 2 -m 1024 \
  -nodefaults -no-user-config -display none -monitor none -no-reboot \
  -serial "file:$out/console.log" \
  -kernel "$kernel/vmlinux" -initrd "$work/initramfs.cpio" \
  -append "console=ttyS0 quiet panic=-1 tsc=reliable ${VCAN_APPEND:-}" \
  -virtfs "local,path=$out,mount_tag=out,security_model=none,id=out" || qemu_rc=$?
booted=$(date +%s.%N)
grep '^guest:' "$out/console.log" || true
if [ $qemu_rc -eq 124 ] || [ $qemu_rc -eq 137 ]; then
  fail "the guest did not finish within ${guest_timeout_s} s (console: $out/console.log)"
fi
[ $qemu_rc -eq 0 ] || fail "qemu exited with $qemu_rc: $(tail -5 "$out/console.log")"
[ -f "$out/guest-errors" ] && fail "in the guest: $(cat "$out/guest-errors")"
[ -f "$out/done" ] || fail "the guest stopped before the end of its scenarios: $(tail -5 "$out/console.log")"
say "guest ran $(awk -v a="$started" -v b="$booted" 'BEGIN{printf "%.1f", b - a}') s since the start"

# --- checks on the host ----------------------------------------------------------------------
python3 "$repo/tests/vcan/check_vcan.py" --out "$out" --rate-hz $RATE_HZ \
  --master-consumer-ms $MASTER_CONSUMER_MS --scenarios "$scenarios"
say "PASS in $(awk -v a="$started" -v b="$(date +%s.%N)" 'BEGIN{printf "%.1f", b - a}') s"
