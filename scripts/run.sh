#!/usr/bin/env bash
# Installs what is needed, builds, and starts ankled on the built-in simulated device; it
# prints the URL of the tablet UI. The first start creates an admin account with a random
# password (printed once) in the data directory, so the UI can be used at once.
#   ANKLED_DATA_DIR (default: ~/.local/state/ankled), ANKLED_LISTEN (default 127.0.0.1:8080)
set -euo pipefail
cd "$(dirname "$0")/.."

scripts/install-deps.sh
scripts/build.sh
data_dir="${ANKLED_DATA_DIR:-${XDG_STATE_HOME:-$HOME/.local/state}/ankled}"
listen="${ANKLED_LISTEN:-127.0.0.1:8080}"
mkdir -p "$data_dir"
if [ ! -s "$data_dir/ankled.db" ] || [ "$(sqlite3 "$data_dir/ankled.db" 'SELECT COUNT(*) FROM users' 2>/dev/null || echo 0)" = "0" ]; then
  password="$(head -c 12 /dev/urandom | base64 | tr -d '/+=' | head -c 16)"
  echo "$password" | build/bin/ankled user add admin --role admin --password-stdin --data-dir "$data_dir"
  echo "run.sh: first start: log in as 'admin' with password '$password' (shown only now)"
fi
exec build/bin/ankled --simulate --data-dir "$data_dir" --listen "$listen"
