#!/usr/bin/env bash
# Installs the npm packages pinned by package-lock.json (uPlot for the tablet UI's charts,
# playwright-core for the browser tests, @redocly/cli for the OpenAPI lint, canopen for the
# independent CANopen peers of tests/interop/canopen) and copies the
# browser code into web/vendor/, which is not committed. No build step: web/ is served as it is. Idempotent.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v npm >/dev/null || { echo "install-web-deps: npm is missing (scripts/install-deps.sh)" >&2; exit 1; }
# node-canopen's node-crc is a native addon: node-gyp builds it against this machine's own Node
# headers (nodejs ships them in PREFIX/include/node), never against headers it would download.
node_prefix="$(node -p 'require("path").resolve(process.execPath, "..", "..")')"
if [ ! -f "$node_prefix/include/node/node_api.h" ]; then
  echo "install-web-deps: no Node headers in $node_prefix/include/node (Debian: libnode-dev)" >&2
  exit 1
fi
export npm_config_nodedir="${npm_config_nodedir:-$node_prefix}"
if [ ! -f node_modules/.package-lock.json ] || [ package-lock.json -nt node_modules/.package-lock.json ]; then
  npm ci --no-audit --no-fund --loglevel=error
fi
mkdir -p web/vendor
for f in uPlot.iife.min.js uPlot.min.css; do
  cmp -s "node_modules/uplot/dist/$f" "web/vendor/$f" || cp "node_modules/uplot/dist/$f" web/vendor/
done
echo "install-web-deps: web/vendor/ holds uPlot $(node -p 'require("./node_modules/uplot/package.json").version')"
