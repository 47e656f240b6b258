#!/usr/bin/env bash
# Runs a command in a private network namespace that has only loopback (docs/dds.md), so no
# server, client or DDS participant of a test can reach beyond this machine.
#   scripts/netns.sh COMMAND [ARGS...]
set -euo pipefail
exec unshare -n sh -c 'ip link set lo up && ip link set lo multicast on &&
  ip route add 224.0.0.0/4 dev lo && exec "$@"' netns "$@"
