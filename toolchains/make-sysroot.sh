#!/usr/bin/env bash
# Builds a Debian 12 sysroot for cross-compiling Ocellus from Debian's own packages.
#
#   toolchains/make-sysroot.sh arm64|armhf [DIR]
#
# DIR defaults to ${OCELLUS_CACHE:-/var/cache/ocellus}/sysroot-<arch>. The script is idempotent: a stamp
# file records the package list, and an existing sysroot with the same list is reused as is.
# mmdebstrap's "extract" variant runs no maintainer scripts, so the alternatives links that
# libopencv_core needs (liblapack.so.3, libblas.so.3) are created here by hand.
set -euo pipefail

arch=${1:?usage: make-sysroot.sh arm64|armhf [DIR]}
case "$arch" in
    arm64) triplet=aarch64-linux-gnu ;;
    armhf) triplet=arm-linux-gnueabihf ;;
    *) echo "make-sysroot.sh: unknown architecture '$arch' (want arm64 or armhf)" >&2; exit 2 ;;
esac
cache=${OCELLUS_CACHE:-/var/cache/ocellus}
dir=${2:-$cache/sysroot-$arch}

packages=(
    libc6-dev libstdc++-12-dev
    libopencv-dev libeigen3-dev libhwy-dev
    libgpiod-dev libcamera-dev libsystemd-dev
    doctest-dev libtomlplusplus-dev nlohmann-json3-dev libturbojpeg0-dev
    libdrm-dev
    libcpp-httplib-dev
)
want=$(printf '%s\n' "${packages[@]}" | sort | tr '\n' ' ')

up_to_date() { [ -f "$dir/.ocellus-sysroot" ] && [ "$(cat "$dir/.ocellus-sysroot")" = "$want" ]; }
if up_to_date; then
    echo "sysroot $dir is up to date"
    exit 0
fi

# Two configures on a fresh machine (a preset and a hand-made build dir) must not both build it.
mkdir -p "$(dirname "$dir")"
exec 9>"$dir.lock"
flock 9
if up_to_date; then
    echo "sysroot $dir is up to date"
    exit 0
fi

command -v mmdebstrap >/dev/null || { echo "make-sysroot.sh: mmdebstrap is not installed" >&2; exit 1; }

tmp="$dir.tmp"
rm -rf "$tmp"
mkdir -p "$(dirname "$dir")"
include=$(IFS=,; echo "${packages[*]}")
mmdebstrap --quiet --variant=extract --architectures="$arch" --include="$include" bookworm "$tmp"

# Alternatives that the extract variant leaves out.
libdir="$tmp/usr/lib/$triplet"
for lib in blas lapack; do
    for so in lib$lib.so.3 lib$lib.so; do
        if [ ! -e "$libdir/$so" ] && [ -e "$libdir/$lib/$so" ]; then
            ln -s "$lib/$so" "$libdir/$so"
        fi
    done
done
# Absolute symlinks inside the sysroot would point into the host: make them relative.
find "$tmp" -xtype l -lname '/*' | while read -r link; do
    target=$(readlink "$link")
    if [ -e "$tmp$target" ]; then
        ln -sfn "$(realpath --relative-to="$(dirname "$link")" "$tmp$target")" "$link"
    fi
done

printf '%s' "$want" > "$tmp/.ocellus-sysroot"
rm -rf "$dir"
mv "$tmp" "$dir"
echo "sysroot $dir ready"
