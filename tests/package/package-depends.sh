#!/usr/bin/env bash
# Cross packages cannot use dpkg-shlibdeps, so toolchains/packaging.cmake lists their Depends by hand. On a
# native build dpkg-shlibdeps did run: every package it found must be in the hand-written list, else
# the arm64/armhf packages would miss a dependency.
#   package-depends.sh <deb> <hand-depends.txt>
set -euo pipefail
. "$(dirname "$0")/common.sh"
deb=${1:?}; hand=${2:?}
need dpkg-deb
[ -f "$hand" ] || fail "no $hand"
names() { tr ',' '\n' | sed 's/|.*//; s/(.*//; s/:any//; s/^ *//; s/ *$//' | grep -v '^$' | sort -u; }
found=$(dpkg-deb -f "$deb" Depends | names)
listed=$(names < "$hand")
echo "dpkg-shlibdeps + scripts: $(echo $found)"
echo "hand-written (cross):     $(echo $listed)"
# Sanitizer runtimes appear only in sanitizer builds (debug, tsan), never in a release package.
missing=$(comm -23 <(printf '%s\n' "$found" | grep -vE '^(systemd-sysusers|lib[aut]san[0-9]+|libubsan[0-9]+)$') \
    <(printf '%s\n' "$listed"))
[ -z "$missing" ] || fail "packages missing from OCELLUS_DEBIAN_DEPENDS in toolchains/packaging.cmake: $(echo $missing)"
echo "hand-written Depends cover dpkg-shlibdeps"
