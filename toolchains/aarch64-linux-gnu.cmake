# Cross toolchain for 64-bit Arm boards (Debian arm64). See debian-cross.cmake for the sysroot rules.
#   cmake -S . -B build/aarch64 -G Ninja --toolchain toolchains/aarch64-linux-gnu.cmake
set(OCELLUS_CROSS_TRIPLET aarch64-linux-gnu)
set(OCELLUS_CROSS_PROCESSOR aarch64)
set(OCELLUS_DEBIAN_ARCH arm64)
set(OCELLUS_QEMU qemu-aarch64-static)
include(${CMAKE_CURRENT_LIST_DIR}/debian-cross.cmake)
