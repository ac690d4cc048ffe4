#!/usr/bin/env bash
# Fixture: build the Debian package from the build tree with CPack into OUTDIR (not the build dir, so
# that a test run never overwrites a package someone made by hand). The test package is gzip-compressed:
# its contents are what the tests check, and xz (what a release package uses) takes minutes on a
# sanitizer build's binaries on a busy machine.
#   package-build.sh <cpack> <build-dir> <outdir>
set -euo pipefail
. "$(dirname "$0")/common.sh"
cpack=${1:?cpack}; build=${2:?build dir}; out=${3:?output dir}
need dpkg-deb
rm -rf "$out"
mkdir -p "$out"
"$cpack" -G DEB -D CPACK_DEBIAN_COMPRESSION_TYPE=gzip --config "$build/CPackConfig.cmake" -B "$out" > "$out/cpack.log" 2>&1 ||
    { cat "$out/cpack.log"; fail "cpack failed"; }
deb=$(ls "$out"/ocellus_*.deb)
echo "built $(basename "$deb"): $(stat -c %s "$deb") bytes"
