#!/usr/bin/env bash
# Ocellus developer entry point, for a Debian 12 machine (as root, or with sudo for the setup step).
#
#   toolchains/dev.sh run     install what is needed, build the release preset and run the embedded
#                             default (the bundled recording, simulated CAN bus and GPIO)
#   toolchains/dev.sh test    install what is needed, build and pass every test: unit, replay and
#                             system tests under ASan+UBSan, threaded tests under TSan, the fuzz
#                             smoke runs, clang-tidy on the product code, and the aarch64 cross
#                             build with its unit tests under qemu-user
#   toolchains/dev.sh setup   only install the Debian packages
#
# Caches live outside the tree: ${OCELLUS_CACHE:-/var/cache/ocellus} holds ccache and the cross
# sysroots; each is rebuilt when absent.
set -euo pipefail
cd "$(dirname "$0")/.."

export OCELLUS_CACHE=${OCELLUS_CACHE:-/var/cache/ocellus}
export CCACHE_DIR=${CCACHE_DIR:-$OCELLUS_CACHE/ccache}
export CCACHE_MAXSIZE=${CCACHE_MAXSIZE:-5G}
# Relative paths in the cache key, so a fresh clone in another folder hits the same cache.
export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$PWD}
export CCACHE_NOHASHDIR=${CCACHE_NOHASHDIR:-true}
mkdir -p "$CCACHE_DIR"

packages=(
    # build
    cmake ninja-build ccache pkg-config g++ clang libclang-rt-14-dev git file python3
    # libraries (see README: Dependencies)
    libopencv-dev libeigen3-dev libgpiod-dev libcamera-dev libsystemd-dev doctest-dev libhwy-dev
    libtomlplusplus-dev nlohmann-json3-dev libturbojpeg0-dev libdrm-dev
    # operator surface (app/http) and its browser, Prometheus and load tests
    libcpp-httplib-dev chromium prometheus wrk
    # test data: Middlebury aloe, chessboards, graf, vtest.avi ...
    opencv-doc
    # service and packaging checks
    systemd dpkg-dev
    # CAN tests: can-utils' log2asc, candump, cansend and canplayer as independent peers
    can-utils
    # cross builds
    mmdebstrap qemu-user-static g++-aarch64-linux-gnu g++-arm-linux-gnueabihf
    # real-kernel tests (tests/vm): Debian's kernel in QEMU with a busybox initramfs
    qemu-system-x86 qemu-system-arm busybox-static kmod cpio
)

setup() {
    local missing=()
    for p in "${packages[@]}"; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
    done
    if [ ${#missing[@]} -eq 0 ]; then
        return
    fi
    echo "installing: ${missing[*]}"
    local sudo=""
    [ "$(id -u)" = 0 ] || sudo=sudo
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
}

step() {
    local name=$1
    shift
    local t0=$SECONDS
    echo "=== $name"
    "$@"
    echo "=== $name: $((SECONDS - t0)) s"
}

run() {
    setup
    cmake --preset release >/dev/null
    cmake --build --preset release
    build/release/bin/ocellus run --config config/ocellus.toml --report build/release/default-run.json
    echo "report: build/release/default-run.json"
}

# Configures, builds and tests a preset (its workflow), running any failed test once more on its own.
workflow() {
    cmake --preset "$1" >/dev/null
    cmake --build --preset "$1"
    ctest_again --preset "$1"
}

# ctest with the given arguments. The tests that fail are run once more, one at a time on an otherwise
# idle machine: a test whose assertion depends on timing (latencies, timeouts, emulated guests) can fail
# on a loaded host. One that passes then is named in a warning at the end; one that fails again fails
# the step.
again=()
ctest_again() {
    if ctest "$@"; then
        return
    fi
    local dir=$2
    [ "$1" = --test-dir ] || dir=build/$2
    local failed
    failed=$(sed 's/^[0-9]*://' "$dir/Testing/Temporary/LastTestsFailed.log" | tr '\n' ' ')
    echo "=== failed: $failed; running them again, one at a time"
    ctest "$@" --rerun-failed -j1 --output-on-failure
    again+=("$failed")
}

fuzz() {
    cmake --workflow --preset fuzz
    ctest_again --test-dir build/fuzz -L fuzz -j2 --output-on-failure
}

test_all() {
    setup
    local t0=$SECONDS
    step "debug: unit, replay, system tests under ASan+UBSan" workflow debug
    step "tidy: clang-tidy on the product code (cached by preprocessed source)" \
        python3 toolchains/tidy.py build/debug
    step "vm: V4L2 and other drivers on Debian's kernel in QEMU (debug build)" \
        ctest_again --test-dir build/debug -L vm --output-on-failure
    step "tsan: threaded tests under ThreadSanitizer" workflow tsan
    step "fuzz: libFuzzer smoke runs" fuzz
    step "aarch64: cross build, unit tests under qemu-user" workflow aarch64
    step "vm-arm64: the same real-kernel tests, cross-built, on Debian's arm64 kernel in QEMU" \
        ctest_again --test-dir build/aarch64 -L vm --output-on-failure
    if [ ${#again[@]} -gt 0 ]; then
        echo "WARNING: passed only when run again: ${again[*]}"
    fi
    echo "all tests passed in $((SECONDS - t0)) s"
}

case "${1:-}" in
    setup) setup ;;
    run) run ;;
    test) test_all ;;
    *) echo "usage: toolchains/dev.sh run|test|setup" >&2; exit 2 ;;
esac
