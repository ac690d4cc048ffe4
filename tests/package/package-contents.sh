#!/usr/bin/env bash
# The package's name, control fields and file list.
#   package-contents.sh <outdir> <version> <arch> <source-recording-dir>
set -euo pipefail
. "$(dirname "$0")/common.sh"
out=${1:?}; version=${2:?}; arch=${3:?}; recording=${4:?}
need dpkg-deb
deb=$out/ocellus_${version}_${arch}.deb
[ -f "$deb" ] || fail "no $deb (files: $(ls "$out"))"

list=$(dpkg-deb -c "$deb" | awk '{print $6}' | sed 's|^\./|/|')
printf '%s\n' "$list"
want=(
    /usr/bin/ocellus
    /usr/lib/systemd/system/ocellus.service
    /usr/lib/sysusers.d/ocellus.conf
    /usr/lib/udev/rules.d/60-ocellus-gpio.rules
    /etc/ocellus/ocellus.toml
    /usr/share/ocellus/examples/80-ocellus-can0.network
    /usr/share/ocellus/recordings/default/
)
for f in "${want[@]}"; do
    grep -qx -- "$f" <<<"$list" || fail "$f is not in the package"
done
# Every file of the bundled recording.
(cd "$recording" && find . -type f | sed 's|^\./||' | sort) | while read -r f; do
    grep -qxF -- "/usr/share/ocellus/recordings/default/$f" <<<"$list" ||
        fail "recording file $f is not in the package"
done
# Nothing from the build or the test tree.
if printf '%s\n' "$list" | grep -E '/(tests|include|lib/cmake)/|\.a$|/ocellus-(eval|bench)$'; then
    fail "the package ships build or test files"
fi

field() { dpkg-deb -f "$deb" "$1"; }
[ "$(field Package)" = ocellus ] || fail "Package: $(field Package)"
[ "$(field Version)" = "$version" ] || fail "Version: $(field Version)"
[ "$(field Architecture)" = "$arch" ] || fail "Architecture: $(field Architecture)"
echo "Depends: $(field Depends)"
grep -q 'systemd-sysusers | adduser' <<<"$(field Depends)" || fail "Depends lacks systemd-sysusers | adduser"

ctl=$(mktemp -d)
trap 'rm -rf "$ctl"' EXIT
dpkg-deb -e "$deb" "$ctl"
[ "$(cat "$ctl/conffiles")" = /etc/ocellus/ocellus.toml ] || fail "conffiles: $(cat "$ctl/conffiles")"
for s in postinst prerm postrm; do
    [ -x "$ctl/$s" ] || fail "no executable $s"
    sh -n "$ctl/$s" || fail "$s: syntax error"
done
[ ! -e "$ctl/preinst" ] || fail "unexpected preinst (the install test relies on unpack running no script)"
if grep -nE 'systemctl[^|]*(enable|start|restart)' "$ctl/postinst" | grep -v try-restart; then
    fail "postinst enables or starts the service on install"
fi

# The installed default config points at the installed recording.
dpkg-deb --fsys-tarfile "$deb" | tar -xOf - ./etc/ocellus/ocellus.toml > "$ctl/ocellus.toml"
grep -q '"/usr/share/ocellus/recordings/default"' "$ctl/ocellus.toml" ||
    fail "installed ocellus.toml does not name /usr/share/ocellus/recordings/default: $(grep -n input "$ctl/ocellus.toml" || true)"
if grep -n 'tests/data' "$ctl/ocellus.toml"; then fail "installed ocellus.toml names the source tree"; fi
# Every recording (and file in one) an installed config (default or example) names is in the package.
dpkg-deb --fsys-tarfile "$deb" | tar -xOf - --wildcards './usr/share/ocellus/examples/*.toml' > "$ctl/examples.toml"
for rec in $(cat "$ctl/ocellus.toml" "$ctl/examples.toml" | grep -o '"/usr/share/ocellus/recordings/[^"]*"' | tr -d '"' | sort -u); do
    if grep -qxF -- "$rec/" <<<"$list"; then
        grep -qxF -- "$rec/cam0/data.csv" <<<"$list" || fail "an installed config names $rec, which has no cam0/data.csv"
    else
        grep -qxF -- "$rec" <<<"$list" || fail "an installed config names $rec, which is not in the package"
    fi
done
echo "package $(basename "$deb"): $(stat -c %s "$deb") bytes, $(printf '%s\n' "$list" | grep -vc '/$') files"
