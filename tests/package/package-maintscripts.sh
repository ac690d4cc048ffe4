#!/usr/bin/env bash
# Install, configure and purge the package in an empty root, maintainer scripts included, without touching
# the host: dpkg --force-script-chrootless runs the scripts with DPKG_ROOT=<root>, which they honour, and
# systemctl/udevadm/adduser are stubs that only log. systemd-sysusers is the real one but a guard refuses
# any call without --root=, so a script that forgot DPKG_ROOT fails instead of creating a host user.
#   package-maintscripts.sh <deb> <workdir>
set -euo pipefail
. "$(dirname "$0")/common.sh"
deb=${1:?}; work=${2:?}
need dpkg
need systemd-sysusers
rm -rf "$work"
mkdir -p "$work/stubs"
root=$work/root
log=$work/calls.log
: > "$log"
make_root "$root"

for cmd in systemctl udevadm adduser deluser useradd groupadd; do
    printf '#!/bin/sh\necho "%s $*" >> "%s"\n' "$cmd" "$log" > "$work/stubs/$cmd"
done
real_sysusers=$(command -v systemd-sysusers)
cat > "$work/stubs/systemd-sysusers" <<STUB
#!/bin/sh
echo "systemd-sysusers \$*" >> "$log"
case "\$1" in --root=?*) exec "$real_sysusers" "\$@" ;; esac
echo "refusing systemd-sysusers without --root" >&2
exit 1
STUB
chmod +x "$work/stubs"/*
export PATH="$work/stubs:$PATH"
dpkg_root() { dpkg --root="$root" --force-not-root --force-depends --force-architecture --force-unsafe-io --force-script-chrootless "$@"; }

dpkg_root -i "$deb" > "$work/install.log" 2>&1 || { cat "$work/install.log" "$log"; fail "dpkg -i failed"; }
echo "--- calls during install:"; cat "$log"
[ "$(dpkg --root="$root" -s ocellus | sed -n 's/^Status: //p')" = "install ok installed" ] || fail "not configured"
grep -qx "systemd-sysusers --root=$root ocellus.conf" "$log" || fail "postinst did not run systemd-sysusers --root"
grep -q '^ocellus:x:[0-9]*:[0-9]*:Ocellus camera firmware:/var/lib/ocellus:/usr/sbin/nologin$' "$root/etc/passwd" ||
    fail "user ocellus not created: $(cat "$root/etc/passwd" 2>/dev/null)"
grep -Eq '^video:x:[0-9]+:(.*,)?ocellus(,.*)?$' "$root/etc/group" || fail "ocellus is not in group video"
if grep -E '^(systemctl|udevadm|adduser)' "$log"; then fail "postinst touched the running system under --root"; fi

# Purge: recordings in the state directory go, the user stays.
mkdir -p "$root/var/lib/ocellus/2024-01-01"
: > "$root/var/lib/ocellus/2024-01-01/frames.bin"
dpkg_root --purge ocellus > "$work/purge.log" 2>&1 || { cat "$work/purge.log"; fail "dpkg --purge failed"; }
[ ! -e "$root/var/lib/ocellus" ] || fail "purge left /var/lib/ocellus"
[ ! -e "$root/usr/bin/ocellus" ] || fail "purge left /usr/bin/ocellus"
[ ! -e "$root/etc/ocellus/ocellus.toml" ] || fail "purge left the conffile"
grep -q '^ocellus:' "$root/etc/passwd" || fail "purge removed the user"
if grep -E '^(systemctl|udevadm|adduser)' "$log"; then fail "prerm/postrm touched the running system under --root"; fi
echo "install, configure and purge under --root: ok"
