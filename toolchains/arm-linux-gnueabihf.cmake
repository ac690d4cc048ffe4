# Cross toolchain for 32-bit Arm boards (Debian armhf: ARMv7-A, VFPv3-D16, Thumb-2, hard-float ABI).
# See debian-cross.cmake for the sysroot rules.
#   cmake -S . -B build/armhf -G Ninja --toolchain toolchains/arm-linux-gnueabihf.cmake
set(OCELLUS_CROSS_TRIPLET arm-linux-gnueabihf)
set(OCELLUS_CROSS_PROCESSOR arm)
set(OCELLUS_DEBIAN_ARCH armhf)
set(OCELLUS_QEMU qemu-arm-static)
include(${CMAKE_CURRENT_LIST_DIR}/debian-cross.cmake)
