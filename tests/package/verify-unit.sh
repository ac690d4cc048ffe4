#!/usr/bin/env bash
# systemd-analyze verify on the service unit. verify insists that ExecStart= exists, so it checks a copy
# of the unit whose ExecStart names the freshly built binary; everything else is the unit as shipped.
#   verify-unit.sh <unit-file> <built-binary>
set -euo pipefail
unit=${1:?unit file}
binary=${2:?built binary}
command -v systemd-analyze >/dev/null || { echo "SKIP: systemd-analyze not installed"; exit 77; }
[ -x "$binary" ] || { echo "FAIL: $binary is not built"; exit 1; }

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
name=$(basename "$unit")
grep -q '^ExecStart=/usr/bin/ocellus ' "$unit" || { echo "FAIL: $unit: ExecStart does not run /usr/bin/ocellus"; exit 1; }
sed "s|^ExecStart=/usr/bin/ocellus |ExecStart=$binary |" "$unit" > "$tmp/$name"

set +e
out=$(SYSTEMD_LOG_COLOR=0 systemd-analyze verify --man=false "$tmp/$name" 2>&1)
rc=$?
set -e
# verify exits 0 on some warnings (unknown keys, bad values): any output counts as a finding.
if [ $rc -ne 0 ] || [ -n "$out" ]; then
    echo "FAIL: systemd-analyze verify $name (rc $rc):"
    printf '%s\n' "$out" | sed "s|$tmp/||g"
    exit 1
fi
echo "systemd-analyze verify $name: clean"
