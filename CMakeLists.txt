# Ocellus: camera appliance firmware for robot compute boards.
cmake_minimum_required(VERSION 3.25)
project(ocellus VERSION 0.1.0 DESCRIPTION "Vision firmware for robot camera appliances" LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

# ---- options: every optional part is an explicit switch, nothing is auto-detected -------------------
option(OCELLUS_WITH_LIBCAMERA "Build the libcamera capture backend" ON)
option(OCELLUS_WITH_GPIOD "Build the libgpiod GPIO backend" ON)
option(OCELLUS_WITH_SYSTEMD "Link libsystemd for sd_notify" ON)
option(OCELLUS_BUILD_TESTS "Build the unit, replay and system tests" ON)
option(OCELLUS_BUILD_FUZZERS "Build the libFuzzer targets (needs clang)" OFF)
set(OCELLUS_SANITIZE "" CACHE STRING "Sanitizers for project code: '', 'address,undefined' or 'thread'")
set_property(CACHE OCELLUS_SANITIZE PROPERTY STRINGS "" "address,undefined" "thread")

# ---- dependencies -------------------------------------------------------------------------------------
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs videoio features2d calib3d video objdetect)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(tomlplusplus 3 REQUIRED)
find_package(Threads REQUIRED)
find_package(PkgConfig REQUIRED)
if(OCELLUS_WITH_LIBCAMERA)
    pkg_check_modules(LIBCAMERA REQUIRED IMPORTED_TARGET libcamera)
endif()
if(OCELLUS_WITH_GPIOD)
    pkg_check_modules(GPIODCXX REQUIRED IMPORTED_TARGET libgpiodcxx)
endif()
if(OCELLUS_WITH_SYSTEMD)
    pkg_check_modules(SYSTEMD REQUIRED IMPORTED_TARGET libsystemd)
endif()
if(OCELLUS_BUILD_TESTS)
    find_package(doctest 2.4 REQUIRED)
endif()

# ---- project-wide compile settings ----------------------------------------------------------------------
add_library(ocellus_options INTERFACE)
target_compile_options(ocellus_options INTERFACE -Wall -Wextra -Werror -Wshadow -Wnon-virtual-dtor)
if(OCELLUS_SANITIZE)
    target_compile_options(ocellus_options INTERFACE -fsanitize=${OCELLUS_SANITIZE} -fno-omit-frame-pointer
                                                     -fno-sanitize-recover=all)
    target_link_options(ocellus_options INTERFACE -fsanitize=${OCELLUS_SANITIZE})
endif()
if(OCELLUS_BUILD_FUZZERS)
    # Coverage instrumentation for everything the fuzz targets reach; the targets add the fuzzer main.
    target_compile_options(ocellus_options INTERFACE -fsanitize=fuzzer-no-link,address,undefined)
    target_link_options(ocellus_options INTERFACE -fsanitize=address,undefined)
endif()

# Version and build facts for `ocellus version`.
execute_process(COMMAND git -C ${CMAKE_SOURCE_DIR} rev-parse --short=12 HEAD
                OUTPUT_VARIABLE OCELLUS_GIT_HASH OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT OCELLUS_GIT_HASH)
    set(OCELLUS_GIT_HASH "unknown")
endif()

# ---- the three rooms ------------------------------------------------------------------------------------
# algorithms/ links only the standard library, OpenCV and Eigen; drivers/ adds the device libraries;
# app/ links both. Each room's include root is its own folder, so a header of another room is simply
# not found unless the target links that room (tests/layering proves it).
add_subdirectory(algorithms)
add_subdirectory(drivers)
add_subdirectory(app)

if(OCELLUS_BUILD_TESTS OR OCELLUS_BUILD_FUZZERS)
    include(CTest)
    add_subdirectory(tests)
endif()

# ---- install and packaging ------------------------------------------------------------------------------
# The layout of the Debian package (toolchains/packaging.cmake): prefix /usr, so the config goes to /etc and
# the unit's ExecStart=/usr/bin/ocellus matches. Another prefix (--prefix /usr/local) gives a staging copy
# whose unit still names /usr/bin.
if(CMAKE_INSTALL_PREFIX_INITIALIZED_TO_DEFAULT)
    set(CMAKE_INSTALL_PREFIX /usr CACHE PATH "Install prefix (the package installs into /usr)" FORCE)
endif()
include(GNUInstallDirs)
set(OCELLUS_INSTALL_DATADIR ${CMAKE_INSTALL_DATADIR}/ocellus)
# The path the installed configs name; the package's, whatever the build dir's prefix.
set(OCELLUS_INSTALL_RECORDINGS /usr/${CMAKE_INSTALL_DATADIR}/ocellus/recordings)

# Installed configs: the source configs name their recordings as ../tests/data/recordings/<name>; the
# installed copies name ${OCELLUS_INSTALL_RECORDINGS}/<name>. Generated at build time from config/.
set(OCELLUS_EXAMPLE_CONFIGS sar agv head slam mot)
set(_ocellus_installed_configs)
foreach(_cfg IN ITEMS ocellus ${OCELLUS_EXAMPLE_CONFIGS})
    set(_out ${CMAKE_BINARY_DIR}/packaging/config/${_cfg}.toml)
    set(_require OFF)
    if(_cfg STREQUAL "ocellus")
        set(_require ON)
    endif()
    add_custom_command(OUTPUT ${_out}
        COMMAND ${CMAKE_COMMAND} -DIN=${CMAKE_SOURCE_DIR}/config/${_cfg}.toml -DOUT=${_out}
                -DRECORDINGS=${OCELLUS_INSTALL_RECORDINGS} -DREQUIRE_RECORDING=${_require}
                -P ${CMAKE_SOURCE_DIR}/toolchains/install-config.cmake
        DEPENDS ${CMAKE_SOURCE_DIR}/config/${_cfg}.toml ${CMAKE_SOURCE_DIR}/toolchains/install-config.cmake
        COMMENT "Installed copy of config/${_cfg}.toml"
        VERBATIM)
    list(APPEND _ocellus_installed_configs ${_out})
endforeach()
add_custom_target(ocellus_installed_configs ALL DEPENDS ${_ocellus_installed_configs})

install(TARGETS ocellus RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# /etc/ocellus for the prefixes /usr (the package) and /, <prefix>/etc/ocellus for any other. Decided at
# install time, so that cpack, which always installs with prefix /usr, gives /etc in every build dir, also
# one whose cache still says /usr/local.
install(CODE [[
    if(CMAKE_INSTALL_PREFIX STREQUAL "/usr" OR CMAKE_INSTALL_PREFIX STREQUAL "/")
        set(_ocellus_etc /etc/ocellus)
    else()
        set(_ocellus_etc "${CMAKE_INSTALL_PREFIX}/etc/ocellus")
    endif()
]])
install(CODE "file(INSTALL DESTINATION \"\${_ocellus_etc}\" TYPE FILE
                   FILES \"${CMAKE_BINARY_DIR}/packaging/config/ocellus.toml\")")
foreach(_cfg IN LISTS OCELLUS_EXAMPLE_CONFIGS)
    install(FILES ${CMAKE_BINARY_DIR}/packaging/config/${_cfg}.toml DESTINATION ${OCELLUS_INSTALL_DATADIR}/examples)
endforeach()
install(FILES systemd/80-ocellus-can0.network DESTINATION ${OCELLUS_INSTALL_DATADIR}/examples)
# The bundled recordings that the installed configs name (default: ocellus and head; agv; sar; slam).
foreach(_rec default agv sar slam)
    install(DIRECTORY tests/data/recordings/${_rec}/ DESTINATION ${OCELLUS_INSTALL_DATADIR}/recordings/${_rec})
endforeach()
install(FILES systemd/ocellus.service DESTINATION lib/systemd/system)
install(FILES systemd/ocellus.sysusers RENAME ocellus.conf DESTINATION lib/sysusers.d)
install(FILES systemd/60-ocellus-gpio.rules DESTINATION lib/udev/rules.d)
include(toolchains/packaging.cmake)
