# Tests on the real Linux kernel: each boots Debian 12's own kernel in QEMU (software emulation)
# with an initramfs built for the test by ocellus-vm.py, and passes when the guest script exits 0.
# They carry the label `vm` and are skipped (77) where QEMU or the kernel package is unavailable.
#
# ocellus_add_guest_binary(<name> SOURCES ... LIBS ...)
#   A doctest program that runs inside the guest (not on the host, so no host ctest entry).
#
# ocellus_add_vm_test(<name> SCRIPT <guest script>
#                     [ARCH amd64 arm64]        architectures the test supports (default both); it
#                                               runs for the one this build targets
#                     [BINARIES <targets>]      built programs, in the guest's PATH as /test/bin/<name>
#                     [MODULES <kmods>]         kernel modules (with dependencies); the script loads
#                                               them with `load_module NAME [PARAM=VALUE ...]`
#                     [HOST_TOOLS <paths>]      programs copied with their libraries to the same path,
#                                               e.g. /usr/bin/candump (for arm64: from the sysroot)
#                     [FILES <paths>]           data, in the guest's /test/data
#                     [QEMU_ARGS <args>]        extra QEMU arguments, e.g. -vga std
#                     [TIMEOUT <s>] [MEMORY_MB <mb>])
set(OCELLUS_VM_RUNNER ${CMAKE_CURRENT_SOURCE_DIR}/ocellus-vm.py)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "aarch64|arm64")
    set(OCELLUS_VM_ARCH arm64)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
    set(OCELLUS_VM_ARCH amd64)
else()
    set(OCELLUS_VM_ARCH "")
endif()

function(ocellus_add_guest_binary name)
    cmake_parse_arguments(G "" "" "SOURCES;LIBS" ${ARGN})
    add_executable(${name} ${G_SOURCES} $<TARGET_OBJECTS:ocellus_doctest_main>)
    target_link_libraries(${name} PRIVATE doctest::doctest ocellus_options ${G_LIBS})
    target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/tests)
    # Only the libraries the program uses go into the initramfs: a smaller image boots faster.
    target_link_options(${name} PRIVATE -Wl,--as-needed)
    set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests/vm)
endfunction()

function(ocellus_add_vm_test name)
    cmake_parse_arguments(V "" "SCRIPT;TIMEOUT;MEMORY_MB" "ARCH;BINARIES;MODULES;HOST_TOOLS;FILES;QEMU_ARGS" ${ARGN})
    if(NOT V_ARCH)
        set(V_ARCH amd64 arm64)
    endif()
    if(NOT OCELLUS_VM_ARCH IN_LIST V_ARCH)
        return()
    endif()
    if(NOT V_TIMEOUT)
        set(V_TIMEOUT 90)
    endif()
    if(NOT V_MEMORY_MB)
        set(V_MEMORY_MB 512)
    endif()
    set(cmd ${Python3_EXECUTABLE} ${OCELLUS_VM_RUNNER} --arch ${OCELLUS_VM_ARCH} --name ${name}
        --workdir ${CMAKE_CURRENT_BINARY_DIR}/${name} --script ${CMAKE_CURRENT_SOURCE_DIR}/${V_SCRIPT}
        --timeout-s ${V_TIMEOUT} --memory-mb ${V_MEMORY_MB})
    foreach(b IN LISTS V_BINARIES)
        list(APPEND cmd --binary $<TARGET_FILE:${b}>)
    endforeach()
    foreach(m IN LISTS V_MODULES)
        list(APPEND cmd --module ${m})
    endforeach()
    foreach(t IN LISTS V_HOST_TOOLS)
        list(APPEND cmd --host-tool ${t})
    endforeach()
    foreach(f IN LISTS V_FILES)
        list(APPEND cmd --file ${f})
    endforeach()
    foreach(a IN LISTS V_QEMU_ARGS)
        list(APPEND cmd --qemu-arg=${a})
    endforeach()
    add_test(NAME ${name} COMMAND ${cmd})
    # The ctest timeout is a backstop; the runner enforces V_TIMEOUT on QEMU itself.
    math(EXPR backstop "${V_TIMEOUT} + 120")
    set_tests_properties(${name} PROPERTIES LABELS vm SKIP_RETURN_CODE 77 TIMEOUT ${backstop}
        RESOURCE_LOCK ocellus_vm)
endfunction()

find_package(Python3 COMPONENTS Interpreter)

ocellus_add_guest_binary(test_v4l2_vivid SOURCES test_v4l2_vivid.cpp LIBS ocellus_drivers_camera)
ocellus_add_vm_test(vm_v4l2_vivid SCRIPT v4l2_vivid.sh BINARIES test_v4l2_vivid MODULES vivid TIMEOUT 120)
