#!/usr/bin/env bash
# systemd-analyze security --offline on the service unit: print the overall exposure, fail above a limit.
#   security-unit.sh <unit-file> <max-exposure>
set -euo pipefail
unit=${1:?unit file}
max=${2:?maximum exposure, e.g. 2.5}
command -v systemd-analyze >/dev/null || { echo "SKIP: systemd-analyze not installed"; exit 77; }
if ! grep -q -- '--offline' <<<"$(systemd-analyze --help)"; then
    echo "SKIP: this systemd-analyze has no --offline (systemd < 250)"; exit 77
fi

set +e
out=$(SYSTEMD_LOG_COLOR=0 SYSTEMD_COLORS=0 systemd-analyze security --offline=true --no-pager "$unit" 2>&1)
set -e
line=$(printf '%s\n' "$out" | grep 'Overall exposure level' || true)
exposure=$(printf '%s\n' "$line" | sed -n 's/.*: \([0-9][0-9]*\.[0-9]\).*/\1/p')
if [ -z "$exposure" ]; then
    echo "FAIL: no overall exposure in the output of systemd-analyze security:"
    printf '%s\n' "$out"
    exit 1
fi
# The items that still cost exposure, for the log.
printf '%s\n' "$out" | grep '✗' | sed 's/  */ /g' || true
echo "exposure of $(basename "$unit"): $exposure (limit $max)"
if awk -v e="$exposure" -v m="$max" 'BEGIN { exit !(e > m) }'; then
    echo "FAIL: exposure $exposure is above $max"
    exit 1
fi
