# System tests of the shipped artefacts: the systemd unit and the Debian package. Host builds only (the
# package tests run dpkg on the build host). Each test is a script here; 77 means skipped.
set(_pkg ${CMAKE_CURRENT_SOURCE_DIR})
set(_unit ${CMAKE_SOURCE_DIR}/systemd/ocellus.service)
set(OCELLUS_MAX_EXPOSURE 2.5 CACHE STRING "Highest systemd-analyze security exposure accepted for ocellus.service")
set(_work ${CMAKE_BINARY_DIR}/package-test)

# The Debian architecture the package is built for (same rule as toolchains/packaging.cmake).
if(DEFINED OCELLUS_DEBIAN_ARCH)
    set(_arch ${OCELLUS_DEBIAN_ARCH})
else()
    execute_process(COMMAND dpkg --print-architecture OUTPUT_VARIABLE _arch
                    OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
endif()

add_test(NAME systemd_verify COMMAND bash ${_pkg}/verify-unit.sh ${_unit} $<TARGET_FILE:ocellus>)
add_test(NAME systemd_security COMMAND bash ${_pkg}/security-unit.sh ${_unit} ${OCELLUS_MAX_EXPOSURE})

add_test(NAME package_build COMMAND bash ${_pkg}/package-build.sh ${CMAKE_CPACK_COMMAND} ${CMAKE_BINARY_DIR} ${_work}/deb)
# cpack builds in this build tree: never at the same time as another build of it (tests/layering).
set_tests_properties(package_build PROPERTIES FIXTURES_SETUP ocellus_deb RESOURCE_LOCK build_tree)
add_test(NAME package_contents COMMAND bash ${_pkg}/package-contents.sh ${_work}/deb ${PROJECT_VERSION} ${_arch}
                                       ${CMAKE_SOURCE_DIR}/tests/data/recordings/default)
add_test(NAME package_install COMMAND bash ${_pkg}/package-install.sh
                                      ${_work}/deb/ocellus_${PROJECT_VERSION}_${_arch}.deb ${_work}/install)
add_test(NAME package_maintscripts COMMAND bash ${_pkg}/package-maintscripts.sh
                                           ${_work}/deb/ocellus_${PROJECT_VERSION}_${_arch}.deb ${_work}/maint)
add_test(NAME package_depends COMMAND bash ${_pkg}/package-depends.sh
                                      ${_work}/deb/ocellus_${PROJECT_VERSION}_${_arch}.deb
                                      ${CMAKE_BINARY_DIR}/packaging/debian/hand-depends.txt)
set_tests_properties(package_contents package_install package_maintscripts package_depends
                     PROPERTIES FIXTURES_REQUIRED ocellus_deb)

set_tests_properties(systemd_verify systemd_security package_build package_contents package_install package_maintscripts
                     package_depends
                     PROPERTIES LABELS system SKIP_RETURN_CODE 77 TIMEOUT 600)
