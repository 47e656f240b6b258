#!/usr/bin/env bash
# ctest package.unit_security: the unit's sandbox scored by `systemd-analyze security
# --offline=yes` at "OK" or better (exposure below 5.0; docs/install.md says what each setting
# keeps and why). Prints the settings that still cost exposure.
#   tests/package/unit_security.sh UNIT_FILE
set -euo pipefail
out="$(systemd-analyze security --offline=yes --no-pager "$1" 2>&1)" || true
echo "$out" | grep -E '^✗' || true
line="$(echo "$out" | grep -E 'Overall exposure level' || true)"
echo "$line"
[ -n "$line" ] || { echo "unit_security: FAIL: systemd-analyze gave no score" >&2; echo "$out" >&2; exit 1; }
echo "$line" | grep -Eq ': [0-9.]+ (OK|SAFE|PERFECT)\b' ||
  { echo "unit_security: FAIL: the unit scores worse than OK" >&2; exit 1; }
