#!/usr/bin/env bash
# HTTP and WebSocket load against a real ankled while a session runs (bench/README.md),
# bounded in time, loopback only, inside a private network namespace:
#   - wrk on GET /api/v1/device for 10 s (2 threads, 32 connections), and the control loop's
#     overruns before and after;
#   - 10 WebSocket clients subscribed to telemetry at 50 Hz for 10 s: sample-to-client latency
#     (build/bin/ankle-ws-latency, a C++ client), and the overruns during it;
#   - first, the overruns in 10 s with no load, as the machine's baseline;
#   - last, nginx (one worker, same machine, same run) serving a file of the same bytes as
#     GET /api/v1/device with the same wrk load, and the ratio of the two request rates.
#   bench/http_load.sh            (after scripts/build.sh; needs wrk and nginx: apt-get install
#                                  nginx-light, a benchmark-only package)
set -euo pipefail
cd "$(dirname "$0")/.."
if [ "${ANKLE_IN_NETNS:-}" != 1 ]; then
  exec env ANKLE_IN_NETNS=1 scripts/netns.sh "$0" "$@"
fi
data=$(mktemp -d)
trap 'kill $pid 2>/dev/null || true; rm -rf "$data"' EXIT
echo 'bench-pass-1' | build/bin/ankled user add bench --role therapist --password-stdin --data-dir "$data" >/dev/null
build/bin/ankled --data-dir "$data" --listen 127.0.0.1:18181 >"$data/out" 2>"$data/err" &
pid=$!
A=http://127.0.0.1:18181/api/v1
for _ in $(seq 100); do curl -sf $A/health >/dev/null && break; sleep 0.1; done
T=$(curl -sf -X POST $A/auth/login -d '{"username":"bench","password":"bench-pass-1"}' | /usr/bin/python3 -c 'import sys,json;print(json.load(sys.stdin)["token"])')
H="Authorization: Bearer $T"
curl -sf -X POST -H "$H" $A/device/reset >/dev/null
curl -sf -X POST -H "$H" $A/device/home >/dev/null
sleep 2
curl -sf -X POST -H "$H" $A/patients -d '{"pseudonym":"BENCH"}' >/dev/null
curl -sf -X POST -H "$H" $A/sessions -d '{"patient_id":1,"plan":{"profile":"blended","amplitude_deg":25.78,"omega_max_deg_s":5.16,"ramp_s":2,"cycles":3}}' >/dev/null
curl -sf -X POST -H "$H" $A/sessions/1/start >/dev/null
overruns() { curl -sf -H "$H" $A/metrics | awk '/^ankled_loop_overruns_total/ {print $2}'; }
# The machine's own baseline: overruns in 10 s of the same session with no client load. On a
# VM the host's scheduling alone can make some; a load is judged against this figure.
sleep 1
before=$(overruns)
sleep 10
after=$(overruns)
echo "control-loop overruns in 10 s without load (baseline): $before -> $after"
before=$(overruns)
wrk -t2 -c32 -d10s --latency -H "$H" $A/device | tee "$data/wrk-ankled" | sed -n '1,20p'
after=$(overruns)
echo "control-loop overruns during the wrk run: $before -> $after"
echo "session state: $(curl -sf -H "$H" $A/sessions/1 | /usr/bin/python3 -c 'import sys,json;print(json.load(sys.stdin)["state"])')"
build/bin/ankle-ws-latency --address 127.0.0.1:18181 --token "$T" --clients 10 --rate-hz 50 --seconds 10
before=$after
after=$(overruns)
echo "control-loop overruns during the WebSocket run: $before -> $after"

# nginx beside ankled: the same bytes, the same load, the same machine and run.
if command -v nginx >/dev/null; then
  # nginx's worker runs as www-data: its files in a directory it may read.
  www=$(mktemp -d)
  chmod 755 "$www"
  mkdir -p "$data/nginx"
  curl -sf -H "$H" $A/device >"$www/device"
  chmod 644 "$www/device"
  cat >"$data/nginx.conf" <<CONF
worker_processes 1;
pid $data/nginx/nginx.pid;
error_log $data/nginx/error.log;
events { worker_connections 1024; }
http {
  access_log off;
  client_body_temp_path $data/nginx; proxy_temp_path $data/nginx; fastcgi_temp_path $data/nginx;
  uwsgi_temp_path $data/nginx; scgi_temp_path $data/nginx;
  server { listen 127.0.0.1:18183; root $www; default_type application/json; }
}
CONF
  nginx -c "$data/nginx.conf"
  wrk -t2 -c32 -d10s --latency http://127.0.0.1:18183/device | tee "$data/wrk-nginx" | sed -n '1,12p'
  kill "$(cat "$data/nginx/nginx.pid")" 2>/dev/null || true
  rm -rf "$www"
  if grep -q 'Non-2xx' "$data/wrk-nginx"; then echo "nginx answered errors: no comparison"; exit 1; fi
  rate() { awk '/^Requests\/sec/ {print $2}' "$1"; }
  echo "GET /api/v1/device: ankled $(rate "$data/wrk-ankled") req/s, nginx $(rate "$data/wrk-nginx") req/s," \
    "ratio $(awk -v a="$(rate "$data/wrk-ankled")" -v n="$(rate "$data/wrk-nginx")" 'BEGIN {printf "%.2f", a / n}')"
else
  echo "nginx not installed (apt-get install nginx-light): no comparison"
fi
