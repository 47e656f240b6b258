#!/usr/bin/env bash
# ankled's footprint on the simulated device (bench/README.md): CPU per thread over a window
# idle and over a window of a running session, and RSS / locked memory, read from /proc.
# Loopback only, in a private network namespace, bounded in time (about 60 s).
#   bench/footprint.sh [SECONDS]     (after scripts/build.sh; SECONDS per window, default 20;
#                                     ANKLED=path/to/ankled measures another build)
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "${ANKLE_IN_NETNS:-}" != 1 ]; then
  exec env ANKLE_IN_NETNS=1 scripts/netns.sh "$0" "$@"
fi
secs=${1:-20}
bin=${ANKLED:-build/bin/ankled}  # ANKLED=path: another build, for a before/after
data=$(mktemp -d)
trap 'kill $pid 2>/dev/null || true; rm -rf "$data"' EXIT
echo 'bench-pass-1' | "$bin" user add bench --role therapist --password-stdin --data-dir "$data" >/dev/null
"$bin" --data-dir "$data" --listen 127.0.0.1:18182 >"$data/out" 2>"$data/err" &
pid=$!
A=http://127.0.0.1:18182/api/v1
for _ in $(seq 100); do curl -sf $A/health >/dev/null && break; sleep 0.1; done
tck=$(getconf CLK_TCK)
# Per thread: name and utime+stime in clock ticks (fields 14 and 15 of stat).
snapshot() {
  for t in /proc/$pid/task/*; do
    printf '%s %s %s\n' "$(basename "$t")" "$(tr ' ' _ <"$t/comm")" \
      "$(awk '{print $14+$15}' "$t/stat")"
  done | sort
}
window() {  # $1: label
  local a b ta tb
  a=$(snapshot); ta=$(awk '{print $14+$15}' /proc/$pid/stat)
  sleep "$secs"
  b=$(snapshot); tb=$(awk '{print $14+$15}' /proc/$pid/stat)
  awk -v l="$1" -v d=$((tb - ta)) -v t="$tck" -v s="$secs" \
    'BEGIN {printf "%s: %.2f %% of a core\n", l, d * 100 / (t * s)}'
  join <(echo "$a") <(echo "$b") | awk -v t="$tck" -v s="$secs" \
    '{d = $5 - $3; if (d > 0) u[$2] += d} END {for (n in u) printf "  %-16s %5.2f %%\n", n, u[n] * 100 / (t * s)}' | sort
}
sleep 3
window "idle (no session, no client), ${secs} s"
T=$(curl -sf -X POST $A/auth/login -d '{"username":"bench","password":"bench-pass-1"}' | /usr/bin/python3 -c 'import sys,json;print(json.load(sys.stdin)["token"])')
H="Authorization: Bearer $T"
curl -sf -X POST -H "$H" $A/device/reset >/dev/null
curl -sf -X POST -H "$H" $A/device/home >/dev/null
sleep 2
curl -sf -X POST -H "$H" $A/patients -d '{"pseudonym":"BENCH"}' >/dev/null
curl -sf -X POST -H "$H" $A/sessions -d '{"patient_id":1,"plan":{"profile":"blended","amplitude_deg":25.78,"omega_max_deg_s":5.16,"ramp_s":2,"cycles":3}}' >/dev/null
curl -sf -X POST -H "$H" $A/sessions/1/start >/dev/null
# The dead-man wants a keep-alive from the controlling client: one a second, as a tablet does.
( while sleep 1; do curl -sf -X POST -H "$H" $A/device/keepalive >/dev/null || true; done ) &
keepalive=$!
sleep 1
window "in a session (keep-alive once a second, no other client), ${secs} s"
kill $keepalive
echo "session state: $(curl -sf -H "$H" $A/sessions/1 | /usr/bin/python3 -c 'import sys,json;print(json.load(sys.stdin)["state"])')"
grep -E '^(VmRSS|VmLck|RssAnon|RssFile|Threads)' /proc/$pid/status
