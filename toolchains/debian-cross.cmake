# Shared part of the Ocellus cross toolchain files: a Debian 12 sysroot, the Debian cross compilers and
# qemu-user for running the tests. Included by aarch64-linux-gnu.cmake and arm-linux-gnueabihf.cmake, which
# set these first:
#
#   OCELLUS_CROSS_TRIPLET      GNU triplet, also the multiarch directory (aarch64-linux-gnu)
#   OCELLUS_CROSS_PROCESSOR    CMAKE_SYSTEM_PROCESSOR (aarch64, arm)
#   OCELLUS_DEBIAN_ARCH        Debian architecture (arm64, armhf); also read by toolchains/packaging.cmake
#   OCELLUS_QEMU               qemu-user binary that runs the target's programs (qemu-aarch64-static)
#
# The sysroot is ${OCELLUS_SYSROOT} (cache variable or environment) if set, else
# ${OCELLUS_CACHE:-/var/cache/ocellus}/sysroot-<debian-arch>. If it is missing, toolchains/make-sysroot.sh
# builds it (mmdebstrap, needs the Debian archive), so `cmake --workflow --preset aarch64` works on a fresh
# machine. Everything target-side (headers, libraries, CMake packages, pkg-config files, glibc, the dynamic
# loader that qemu uses) comes from that sysroot, never from the host or from /usr/<triplet>.

set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR ${OCELLUS_CROSS_PROCESSOR})
set(CMAKE_LIBRARY_ARCHITECTURE ${OCELLUS_CROSS_TRIPLET})

set(CMAKE_C_COMPILER ${OCELLUS_CROSS_TRIPLET}-gcc)
set(CMAKE_CXX_COMPILER ${OCELLUS_CROSS_TRIPLET}-g++)

# ---- locate (or make) the sysroot ------------------------------------------------------------------
if(DEFINED OCELLUS_SYSROOT AND NOT OCELLUS_SYSROOT STREQUAL "")
    set(_ocellus_sysroot "${OCELLUS_SYSROOT}")
elseif(DEFINED ENV{OCELLUS_SYSROOT} AND NOT "$ENV{OCELLUS_SYSROOT}" STREQUAL "")
    set(_ocellus_sysroot "$ENV{OCELLUS_SYSROOT}")
else()
    if(DEFINED ENV{OCELLUS_CACHE} AND NOT "$ENV{OCELLUS_CACHE}" STREQUAL "")
        set(_ocellus_cache "$ENV{OCELLUS_CACHE}")
    else()
        set(_ocellus_cache /var/cache/ocellus)
    endif()
    set(_ocellus_sysroot "${_ocellus_cache}/sysroot-${OCELLUS_DEBIAN_ARCH}")
endif()
# Remember it, so that re-runs and try_compile projects (which re-read this file) see the same sysroot.
set(OCELLUS_SYSROOT "${_ocellus_sysroot}" CACHE PATH "Debian sysroot for the ${OCELLUS_DEBIAN_ARCH} cross build")
list(APPEND CMAKE_TRY_COMPILE_PLATFORM_VARIABLES OCELLUS_SYSROOT)

# Make or refresh it with toolchains/make-sysroot.sh: once per configure of the top project, never inside
# try_compile. The script returns at once when the sysroot's stamp matches its package list, so this also
# picks up packages added to the script. A user-supplied sysroot (one without the script's stamp) is used
# as is; a stale stamped one is kept, with a warning, when the refresh fails (no archive reachable).
set(_ocellus_stamp "${_ocellus_sysroot}/.ocellus-sysroot")
set(_ocellus_foreign FALSE)
if(EXISTS "${_ocellus_sysroot}/usr/lib/${OCELLUS_CROSS_TRIPLET}/libc.so" AND NOT EXISTS "${_ocellus_stamp}")
    set(_ocellus_foreign TRUE)
endif()
if(NOT CMAKE_IN_TRY_COMPILE AND NOT _ocellus_foreign)
    if(NOT EXISTS "${_ocellus_stamp}")
        message(STATUS "Ocellus: no ${OCELLUS_DEBIAN_ARCH} sysroot at ${_ocellus_sysroot}; building it with "
                       "toolchains/make-sysroot.sh (mmdebstrap, a few minutes)")
    endif()
    execute_process(
        COMMAND bash "${CMAKE_CURRENT_LIST_DIR}/make-sysroot.sh" ${OCELLUS_DEBIAN_ARCH} "${_ocellus_sysroot}"
        RESULT_VARIABLE _ocellus_rc OUTPUT_VARIABLE _ocellus_out ERROR_VARIABLE _ocellus_out)
    if(NOT _ocellus_rc EQUAL 0)
        set(_ocellus_msg
            "toolchains/make-sysroot.sh ${OCELLUS_DEBIAN_ARCH} ${_ocellus_sysroot} failed (${_ocellus_rc}):\n"
            "${_ocellus_out}\nIt needs mmdebstrap, write access to the cache directory and the Debian "
            "archive. Run that command by hand, or point -DOCELLUS_SYSROOT=<dir> at an existing Debian 12 "
            "${OCELLUS_DEBIAN_ARCH} sysroot.")
        if(EXISTS "${_ocellus_stamp}")
            message(WARNING "Ocellus: keeping the existing, possibly outdated sysroot. " ${_ocellus_msg})
        else()
            message(FATAL_ERROR "Ocellus: " ${_ocellus_msg})
        endif()
    elseif(NOT _ocellus_out MATCHES "is up to date")
        message(STATUS "Ocellus: ${_ocellus_out}")
    endif()
endif()
if(NOT EXISTS "${_ocellus_sysroot}/usr/lib/${OCELLUS_CROSS_TRIPLET}/libc.so")
    message(FATAL_ERROR "Ocellus: ${_ocellus_sysroot} is not a ${OCELLUS_DEBIAN_ARCH} sysroot "
                        "(no usr/lib/${OCELLUS_CROSS_TRIPLET}/libc.so)")
endif()

set(CMAKE_SYSROOT "${_ocellus_sysroot}")

# ---- search only the sysroot for target things, only the host for programs -------------------------
set(CMAKE_FIND_ROOT_PATH "${_ocellus_sysroot}")
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)

# The host pkg-config, reading only the sysroot's .pc files and prefixing their paths with it. Without
# PKG_CONFIG_LIBDIR it falls back to the host's .pc files and links host libraries.
set(ENV{PKG_CONFIG_SYSROOT_DIR} "${_ocellus_sysroot}")
set(ENV{PKG_CONFIG_LIBDIR}
    "${_ocellus_sysroot}/usr/lib/${OCELLUS_CROSS_TRIPLET}/pkgconfig:${_ocellus_sysroot}/usr/share/pkgconfig")
set(ENV{PKG_CONFIG_PATH} "")

# Indirect dependencies of the sysroot's shared libraries (OpenCV pulls in dozens: gdal, ffmpeg, lapack...)
# must also come from the sysroot. Debian's cross binutils already search "=/usr/lib/<triplet>" (sysroot-
# relative) so this is belt and braces there, but it keeps other linkers (lld, vendor toolchains) from
# resolving them on the host or failing with "warning: libX.so.N, needed by ..., not found".
set(_ocellus_rpath_link
    "-Wl,-rpath-link,${_ocellus_sysroot}/lib/${OCELLUS_CROSS_TRIPLET}:${_ocellus_sysroot}/usr/lib/${OCELLUS_CROSS_TRIPLET}")
foreach(_kind EXE SHARED MODULE)
    set(CMAKE_${_kind}_LINKER_FLAGS_INIT "${_ocellus_rpath_link}")
endforeach()

# ---- running target programs (tests, generators) under qemu-user against the sysroot's glibc ----------
find_program(OCELLUS_QEMU_PROGRAM NAMES ${OCELLUS_QEMU} NO_CMAKE_FIND_ROOT_PATH)
if(OCELLUS_QEMU_PROGRAM)
    set(CMAKE_CROSSCOMPILING_EMULATOR "${OCELLUS_QEMU_PROGRAM};-L;${_ocellus_sysroot}")
elseif(NOT CMAKE_IN_TRY_COMPILE)
    message(WARNING "Ocellus: ${OCELLUS_QEMU} not found (apt-get install qemu-user-static); "
                    "the cross-built tests cannot run on this host")
endif()

unset(_ocellus_cache)
unset(_ocellus_rc)
unset(_ocellus_out)
unset(_ocellus_msg)
unset(_ocellus_foreign)
unset(_ocellus_stamp)
