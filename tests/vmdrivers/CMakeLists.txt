# Real-kernel driver tests (label vm): SocketCAN on vcan, the head's CANopen master on vcan, DRM on
# bochs-drm, libgpiod on the PL061 and the e-stop path from a PL061 edge to a quick-stop frame on vcan,
# each in a QEMU guest booted with Debian's kernel by tests/vm/ocellus-vm.py. The guest programs are
# built by tests/can, tests/display and tests/gpio (test_estop_pl061 and test_head_vcan here); the
# guest scripts here load the modules, set the devices up and carry the host-side steps (`#vm:` lines:
# monitor commands on a console marker, a host check of the screendump). Missing QEMU or kernel:
# skipped (77).

# ocellus_add_vm_test reads these from the calling directory (tests/vm sets them for its own).
set(OCELLUS_VM_RUNNER ${CMAKE_SOURCE_DIR}/tests/vm/ocellus-vm.py)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "aarch64|arm64")
    set(OCELLUS_VM_ARCH arm64)
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
    set(OCELLUS_VM_ARCH amd64)
else()
    set(OCELLUS_VM_ARCH "")
endif()
find_package(Python3 COMPONENTS Interpreter)

# The guest programs link with --as-needed, as ocellus_add_guest_binary does: only the libraries they
# use go into the initramfs (without it OpenCV's whole dependency tree, ~190 MB, does not fit).
foreach(guest test_can_vcan test_drm_bochs test_gpio_pl061)
    if(TARGET ${guest})
        target_link_options(${guest} PRIVATE -Wl,--as-needed)
    endif()
endforeach()

# SocketCAN against the kernel's CAN core and vcan, with can-utils as peers (from the host on amd64,
# the Debian arm64 package on arm64).
ocellus_add_vm_test(vm_can_vcan SCRIPT can_vcan.sh BINARIES test_can_vcan MODULES can-raw vcan
    HOST_TOOLS /usr/bin/candump /usr/bin/cansend /usr/bin/canplayer TIMEOUT 60)

# The DRM display on bochs-drm (QEMU -vga std); the host compares a monitor screendump with the pattern.
ocellus_add_vm_test(vm_drm_bochs SCRIPT drm_bochs.sh ARCH amd64 BINARIES test_drm_bochs MODULES bochs
    QEMU_ARGS -vga std TIMEOUT 60)

# libgpiod on the virt machine's PL061; the monitor's system_powerdown pulses line 3.
if(TARGET test_gpio_pl061)
    ocellus_add_vm_test(vm_gpio_pl061 SCRIPT gpio_pl061.sh ARCH arm64 BINARIES test_gpio_pl061 TIMEOUT 60)
endif()

# E-stop latency on the real kernel: PL061 line 3 (pulsed by system_powerdown) as the e-stop, the
# CANopen master, supervisor and simulated drive on vcan0; edge to quick-stop frame, bounded at 20 ms in
# the emulated guest (the 5 ms goal is asserted by the host test tests/canopen/test_estop_latency).
if(TARGET test_gpio_pl061)
    add_executable(test_estop_pl061 test_estop_pl061.cpp)
    target_link_libraries(test_estop_pl061 PRIVATE ocellus_options ocellus_drivers_gpio ocellus_drivers_can
        ocellus_drivers_canopen)
    target_link_options(test_estop_pl061 PRIVATE -Wl,--as-needed)
    set_target_properties(test_estop_pl061 PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests/vm)
    ocellus_add_vm_test(vm_estop_pl061 SCRIPT estop_pl061.sh ARCH arm64 BINARIES test_estop_pl061
        MODULES can-raw vcan TIMEOUT 60)
endif()

# The head on real SocketCAN: the head mode's real-time runner and CANopen master on vcan0, four
# simulated drives on sockets of their own (tests/head/runner_scenario.h).
add_executable(test_head_vcan test_head_vcan.cpp)
target_include_directories(test_head_vcan PRIVATE ${CMAKE_SOURCE_DIR}/tests/head)
target_link_libraries(test_head_vcan PRIVATE ocellus_options ocellus_app_head ocellus_drivers_can)
target_link_options(test_head_vcan PRIVATE -Wl,--as-needed)
set_target_properties(test_head_vcan PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests/vm)
ocellus_add_vm_test(vm_head_vcan SCRIPT head_vcan.sh BINARIES test_head_vcan MODULES can-raw vcan TIMEOUT 90)

# Wheel odometry heard listen-only on real SocketCAN (the slam mode on a live camera): the agv mode's
# wheel-drive master and two simulated drives on vcan0, WheelOdometry on a socket of its own.
add_executable(test_wheel_odometry_vcan test_wheel_odometry_vcan.cpp)
target_link_libraries(test_wheel_odometry_vcan PRIVATE ocellus_options ocellus_app_runtime)
target_link_options(test_wheel_odometry_vcan PRIVATE -Wl,--as-needed)
set_target_properties(test_wheel_odometry_vcan PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests/vm)
ocellus_add_vm_test(vm_wheel_odometry_vcan SCRIPT wheel_odometry_vcan.sh BINARIES test_wheel_odometry_vcan
    MODULES can-raw vcan TIMEOUT 90)
