# Debian package of the appliance firmware (CPack DEB generator), included at the end of the top
# CMakeLists.txt after the install rules.
#
#   cmake --build <build> && (cd <build> && cpack)        ->  <build>/ocellus_<version>_<arch>.deb
#
# The architecture follows the toolchain: OCELLUS_DEBIAN_ARCH from toolchains/*-linux-gnu*.cmake for the
# cross builds, the host's dpkg architecture for a native build. Dependencies come from dpkg-shlibdeps on
# native builds; it cannot inspect a cross binary (it needs the target architecture's dpkg database, which
# the extract-variant sysroot does not have), so cross builds list them here by hand. The package-test
# `package_depends` checks that this list covers what dpkg-shlibdeps finds on the native build.
#
# Maintainer scripts: postinst creates the `ocellus` user (systemd-sysusers, adduser as fallback), reloads
# systemd and udev. It does NOT enable or start the service on a fresh install: the default configuration
# replays the bundled recording, and the operator first has to say which camera, GPIO lines, CAN bus and
# projector this robot has. Starting an unconfigured appliance that may drive GPIO outputs and a projector
# on unknown wiring is unsafe, and image builders (mmdebstrap, chroots) must not start services at all.
# Enable it with `systemctl enable --now ocellus` after editing /etc/ocellus/ocellus.toml. On upgrade a
# running service is restarted (try-restart) so it does not keep running the replaced binary.
#
# All scripts honour $DPKG_ROOT (dpkg --root with --force-script-chrootless) and touch the running system
# (systemctl, udevadm) only when DPKG_ROOT is empty and systemd is PID 1.

if(DEFINED OCELLUS_DEBIAN_ARCH)
    set(_ocellus_deb_arch ${OCELLUS_DEBIAN_ARCH})
elseif(CMAKE_CROSSCOMPILING)
    message(FATAL_ERROR "packaging.cmake: cross build without OCELLUS_DEBIAN_ARCH; use toolchains/*.cmake "
                        "or set -DOCELLUS_DEBIAN_ARCH=<arm64|armhf|...>")
else()
    find_program(OCELLUS_DPKG dpkg)
    if(OCELLUS_DPKG)
        execute_process(COMMAND ${OCELLUS_DPKG} --print-architecture
                        OUTPUT_VARIABLE _ocellus_deb_arch OUTPUT_STRIP_TRAILING_WHITESPACE)
    elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64)$")
        set(_ocellus_deb_arch amd64)
    elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64)$")
        set(_ocellus_deb_arch arm64)
    else()
        set(_ocellus_deb_arch armhf)
    endif()
endif()

set(CPACK_GENERATOR DEB)
set(CPACK_PACKAGE_NAME ocellus)
set(CPACK_PACKAGE_VERSION ${PROJECT_VERSION})
set(CPACK_PACKAGE_VENDOR "Ocellus")
set(CPACK_PACKAGE_CONTACT "Ocellus firmware team <firmware@ocellus.invalid>")
set(CPACK_PACKAGE_DESCRIPTION_SUMMARY "${PROJECT_DESCRIPTION}")
set(CPACK_PACKAGE_DESCRIPTION
    "Ocellus runs the vision pipeline of a robot camera appliance as a systemd service: capture (V4L2/\n"
    "libcamera), detection and tracking, GPIO triggers, SocketCAN output and a projector display.\n"
    "Recordings are written to /var/lib/ocellus. The service is installed but not enabled.")
string(REPLACE ";" "" CPACK_PACKAGE_DESCRIPTION "${CPACK_PACKAGE_DESCRIPTION}")
# Always /usr, whatever CMAKE_INSTALL_PREFIX says: cpack installs with DESTDIR=<staging> and prefix /usr.
set(CPACK_SET_DESTDIR ON)
set(CPACK_INSTALL_PREFIX /usr)
set(CPACK_PACKAGING_INSTALL_PREFIX /usr)
set(CPACK_STRIP_FILES ON)
set(CPACK_SOURCE_IGNORE_FILES "/build/;/\\\\.git/")

set(CPACK_DEBIAN_FILE_NAME "ocellus_${PROJECT_VERSION}_${_ocellus_deb_arch}.deb")
set(CPACK_DEBIAN_PACKAGE_ARCHITECTURE ${_ocellus_deb_arch})
set(CPACK_DEBIAN_PACKAGE_SECTION misc)
set(CPACK_DEBIAN_PACKAGE_PRIORITY optional)
set(CPACK_DEBIAN_COMPRESSION_TYPE xz)

# Runtime libraries of the Debian 12 packages the binary links (sonames 4.6 / 0.0.3 / .so.1 ...).
# libgpiodcxx.so.1 ships in libgpiod2; libcamera's package carries its soname (libcamera0.0.3).
set(OCELLUS_DEBIAN_DEPENDS
    "libc6 (>= 2.34)" "libstdc++6 (>= 12)" "libgcc-s1 (>= 3.0)"
    libopencv-core406 libopencv-imgproc406 libopencv-imgcodecs406 libopencv-videoio406
    libopencv-features2d406 libopencv-calib3d406 libopencv-video406 libopencv-objdetect406 libopencv-dnn406
    libopencv-flann406 libopencv-stitching406 libopencv-contrib406 libturbojpeg0) # contrib: structured_light
if(OCELLUS_WITH_LIBCAMERA)
    list(APPEND OCELLUS_DEBIAN_DEPENDS libcamera0.0.3)
endif()
if(OCELLUS_WITH_GPIOD)
    list(APPEND OCELLUS_DEBIAN_DEPENDS libgpiod2)
endif()
if(OCELLUS_WITH_SYSTEMD)
    list(APPEND OCELLUS_DEBIAN_DEPENDS libsystemd0)
endif()
list(APPEND OCELLUS_DEBIAN_DEPENDS libtomlplusplus3)
list(APPEND OCELLUS_DEBIAN_DEPENDS libdrm2)
list(APPEND OCELLUS_DEBIAN_DEPENDS libhwy1)
list(APPEND OCELLUS_DEBIAN_DEPENDS libcpp-httplib0.11) # operator surface (app/http)
# Packages the maintainer scripts and the unit need, whatever the binary links.
set(OCELLUS_DEBIAN_SCRIPT_DEPENDS "systemd-sysusers | adduser")

find_program(OCELLUS_DPKG_SHLIBDEPS dpkg-shlibdeps)
if(NOT CMAKE_CROSSCOMPILING AND OCELLUS_DPKG_SHLIBDEPS)
    set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS ON)
    set(CPACK_DEBIAN_PACKAGE_DEPENDS "${OCELLUS_DEBIAN_SCRIPT_DEPENDS}")
else()
    set(CPACK_DEBIAN_PACKAGE_SHLIBDEPS OFF)
    list(APPEND OCELLUS_DEBIAN_DEPENDS "${OCELLUS_DEBIAN_SCRIPT_DEPENDS}")
    list(JOIN OCELLUS_DEBIAN_DEPENDS ", " CPACK_DEBIAN_PACKAGE_DEPENDS)
endif()
set(CPACK_DEBIAN_PACKAGE_RECOMMENDS "systemd")
# opencv-doc holds vtest.avi, the input of the mot example.
set(CPACK_DEBIAN_PACKAGE_SUGGESTS "v4l-utils, can-utils, opencv-doc")

# ---- control files: conffiles and maintainer scripts ------------------------------------------------
set(_ocellus_ctl ${CMAKE_BINARY_DIR}/packaging/debian)
set(_ocellus_etc /etc/ocellus)

file(WRITE ${_ocellus_ctl}/conffiles "${_ocellus_etc}/ocellus.toml\n")

file(WRITE ${_ocellus_ctl}/postinst [=[#!/bin/sh
# ocellus postinst: create the service user, reload systemd and udev. The service is not enabled or
# started on a fresh install (see toolchains/packaging.cmake); a running one is restarted on upgrade.
set -e
root="${DPKG_ROOT:-}"
live() { [ -z "$root" ] && [ -d /run/systemd/system ]; }

if [ "$1" = configure ]; then
    if command -v systemd-sysusers >/dev/null 2>&1; then
        if [ -n "$root" ]; then
            systemd-sysusers --root="$root" ocellus.conf
        else
            systemd-sysusers ocellus.conf
        fi
    elif [ -z "$root" ]; then
        if ! getent passwd ocellus >/dev/null; then
            adduser --quiet --system --group --home /var/lib/ocellus --no-create-home \
                    --shell /usr/sbin/nologin --gecos "Ocellus camera firmware" ocellus
        fi
        adduser --quiet ocellus video
    else
        echo "ocellus postinst: no systemd-sysusers to create user ocellus under $root" >&2
    fi
    if live; then
        systemctl daemon-reload || true
        if command -v udevadm >/dev/null 2>&1; then
            udevadm control --reload-rules || true
            udevadm trigger --subsystem-match=gpio --action=add || true
        fi
        if [ -n "$2" ]; then
            systemctl try-restart ocellus.service || true
        fi
    fi
fi
exit 0
]=])

file(WRITE ${_ocellus_ctl}/prerm [=[#!/bin/sh
# ocellus prerm: stop the service before its files go away (not on upgrade: postinst restarts it).
set -e
if [ "$1" = remove ] && [ -z "${DPKG_ROOT:-}" ] && [ -d /run/systemd/system ]; then
    systemctl stop ocellus.service || true
fi
exit 0
]=])

file(WRITE ${_ocellus_ctl}/postrm [=[#!/bin/sh
# ocellus postrm: forget the unit; on purge also drop its enablement links and the recordings in
# /var/lib/ocellus. The ocellus user is kept (Debian policy: files it owned may remain elsewhere).
set -e
root="${DPKG_ROOT:-}"
case "$1" in
    remove|purge)
        if [ -z "$root" ] && [ -d /run/systemd/system ]; then
            systemctl daemon-reload || true
        fi
        ;;
esac
if [ "$1" = purge ]; then
    rm -f "$root/etc/systemd/system/multi-user.target.wants/ocellus.service"
    rm -rf "$root/var/lib/ocellus"
    rmdir "$root/etc/ocellus" 2>/dev/null || true
fi
exit 0
]=])
foreach(_script postinst prerm postrm)
    file(CHMOD ${_ocellus_ctl}/${_script} PERMISSIONS OWNER_READ OWNER_WRITE OWNER_EXECUTE
         GROUP_READ GROUP_EXECUTE WORLD_READ WORLD_EXECUTE)
endforeach()
set(CPACK_DEBIAN_PACKAGE_CONTROL_EXTRA
    ${_ocellus_ctl}/conffiles ${_ocellus_ctl}/postinst ${_ocellus_ctl}/prerm ${_ocellus_ctl}/postrm)
set(CPACK_DEBIAN_PACKAGE_CONTROL_STRICT_PERMISSION ON)

# For tests/package: the hand-written list, checked against dpkg-shlibdeps on native builds.
string(REPLACE ";" "\n" _ocellus_deps_text "${OCELLUS_DEBIAN_DEPENDS}")
file(WRITE ${_ocellus_ctl}/hand-depends.txt "${_ocellus_deps_text}\n")

include(CPack)
unset(_ocellus_deb_arch)
