#!/usr/bin/env bash
# The controlling tablet's WebSocket keep-alive round trip while a session runs and 24 threads
# flood the login with changing user names, each from its own loopback address (bench/README.md),
# bounded in time, loopback only, inside a private network namespace:
#   bench/login_flood.sh [SECONDS]    (after scripts/build.sh; default 10 s)
# Prints ankle-login-flood's JSON line (keep-alive p50/p99/max, the flood's answers) and the
# session's state after it (still "running": the dead-man never went off).
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "${ANKLE_IN_NETNS:-}" != 1 ]; then
  exec env ANKLE_IN_NETNS=1 scripts/netns.sh "$0" "$@"
fi
seconds=${1:-10}
ankled=${ANKLED_BIN:-build/bin/ankled}  # another build of the daemon, for a before/after
data=$(mktemp -d)
trap 'kill $pid 2>/dev/null || true; rm -rf "$data"' EXIT
echo 'bench-pass-1' | "$ankled" user add bench --role therapist --password-stdin --data-dir "$data" >/dev/null
"$ankled" --data-dir "$data" --listen 127.0.0.1:18185 >"$data/out" 2>"$data/err" &
pid=$!
A=http://127.0.0.1:18185/api/v1
for _ in $(seq 100); do curl -sf $A/health >/dev/null && break; sleep 0.1; done
T=$(curl -sf -X POST $A/auth/login -d '{"username":"bench","password":"bench-pass-1"}' | /usr/bin/python3 -c 'import sys,json;print(json.load(sys.stdin)["token"])')
H="Authorization: Bearer $T"
curl -sf -X POST -H "$H" $A/device/reset >/dev/null
curl -sf -X POST -H "$H" $A/device/home >/dev/null
for _ in $(seq 100); do
  curl -sf -H "$H" $A/device | grep -q '"state":"ready"' && break
  sleep 0.1
done
curl -sf -X POST -H "$H" $A/patients -d '{"pseudonym":"BENCH"}' >/dev/null
# Long enough to outlast the flood (the paper preset's amplitude and speed, 20 cycles).
curl -sf -X POST -H "$H" $A/sessions -d '{"patient_id":1,"plan":{"profile":"blended","amplitude_deg":25.78,"omega_max_deg_s":5.16,"ramp_s":2,"cycles":20}}' >/dev/null
curl -sf -X POST -H "$H" $A/sessions/1/start >/dev/null
build/bin/ankle-login-flood --address 127.0.0.1:18185 --token "$T" --threads 24 --seconds "$seconds"
echo "session state after the flood: $(curl -sf -H "$H" $A/sessions/1 | /usr/bin/python3 -c 'import sys,json;print(json.load(sys.stdin)["state"])')"
