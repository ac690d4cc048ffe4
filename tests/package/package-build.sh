#!/usr/bin/env bash
# Fixture: build the Debian package from the build tree with CPack into OUTDIR (not the build dir, so
# that a test run never overwrites a package someone made by hand).
#   package-build.sh <cpack> <build-dir> <outdir>
set -euo pipefail
. "$(dirname "$0")/common.sh"
cpack=${1:?cpack}; build=${2:?build dir}; out=${3:?output dir}
need dpkg-deb
rm -rf "$out"
mkdir -p "$out"
"$cpack" -G DEB --config "$build/CPackConfig.cmake" -B "$out" > "$out/cpack.log" 2>&1 ||
    { cat "$out/cpack.log"; fail "cpack failed"; }
deb=$(ls "$out"/ocellus_*.deb)
echo "built $(basename "$deb"): $(stat -c %s "$deb") bytes"
