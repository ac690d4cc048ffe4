# Shared helpers of the package tests (sourced).
fail() { echo "FAIL: $*"; exit 1; }
need() { command -v "$1" >/dev/null || { echo "SKIP: $1 not installed"; exit 77; }; }
# An empty dpkg root: just the admin directory.
make_root() {
    local root=$1
    rm -rf "$root"
    mkdir -p "$root/var/lib/dpkg/info" "$root/var/lib/dpkg/updates" "$root/var/lib/dpkg/triggers"
    : > "$root/var/lib/dpkg/status"
    : > "$root/var/lib/dpkg/available"
}
# dpkg wants ldconfig and start-stop-daemon in PATH, even for --root; they live in sbin.
export PATH="$PATH:/usr/sbin:/sbin"
