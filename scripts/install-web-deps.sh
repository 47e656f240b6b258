#!/usr/bin/env bash
# Installs the npm packages pinned by package-lock.json (uPlot for the tablet UI's charts,
# playwright-core for the browser tests, @redocly/cli for the OpenAPI lint) and copies the
# browser code into web/vendor/, which is not committed. No build step: web/ is served as it is. Idempotent.
set -euo pipefail
cd "$(dirname "$0")/.."
command -v npm >/dev/null || { echo "install-web-deps: npm is missing (scripts/install-deps.sh)" >&2; exit 1; }
if [ ! -f node_modules/.package-lock.json ] || [ package-lock.json -nt node_modules/.package-lock.json ]; then
  npm ci --no-audit --no-fund --loglevel=error
fi
mkdir -p web/vendor
for f in uPlot.iife.min.js uPlot.min.css; do
  cmp -s "node_modules/uplot/dist/$f" "web/vendor/$f" || cp "node_modules/uplot/dist/$f" web/vendor/
done
echo "install-web-deps: web/vendor/ holds uPlot $(node -p 'require("./node_modules/uplot/package.json").version')"
