#!/usr/bin/env bash
# Unpack the package into an empty root with dpkg. `--unpack` runs no maintainer script (the package has no
# preinst: package-contents checks that), so nothing runs against the host, and it works without root
# (--force-not-root), without the dependencies (--force-depends) and for a cross package
# (--force-architecture: package-install.sh build/aarch64/.../ocellus_<v>_arm64.deb /tmp/x works too).
#   package-install.sh <deb> <workdir>
set -euo pipefail
. "$(dirname "$0")/common.sh"
deb=${1:?}; work=${2:?}
need dpkg
root=$work/root
make_root "$root"
dpkg --root="$root" --force-not-root --force-depends --force-architecture --force-unsafe-io --unpack "$deb" > "$work/dpkg.log" 2>&1 ||
    { cat "$work/dpkg.log"; fail "dpkg --unpack failed"; }
# A conffile stays <name>.dpkg-new until configure (which package-maintscripts runs).
for f in usr/bin/ocellus usr/lib/systemd/system/ocellus.service usr/lib/sysusers.d/ocellus.conf \
         etc/ocellus/ocellus.toml.dpkg-new usr/lib/udev/rules.d/60-ocellus-gpio.rules; do
    [ -f "$root/$f" ] || fail "/$f did not land in $root"
done
[ -x "$root/usr/bin/ocellus" ] || fail "/usr/bin/ocellus is not executable"
[ -d "$root/usr/share/ocellus/recordings/default" ] || fail "the recording did not land"
status=$(dpkg --root="$root" -s ocellus | sed -n 's/^Status: //p')
[ "$status" = "install ok unpacked" ] || fail "dpkg status: $status"
# Capture the list first: with pipefail, grep -q closing the pipe early would fail dpkg with SIGPIPE.
listed=$(dpkg --root="$root" -L ocellus)
grep -qx /usr/bin/ocellus <<<"$listed" || fail "dpkg -L does not list /usr/bin/ocellus"
echo "unpacked into $root: $(find "$root" -path "$root/var/lib/dpkg" -prune -o -type f -print | wc -l) files"
