# tests/can: the CAN bus interface, the virtual bus, SocketCAN error paths and the candump log format.
ocellus_add_test(test_can_frame SOURCES test_can_frame.cpp LIBS ocellus_drivers_can LABELS unit)
ocellus_add_test(test_virtual_can SOURCES test_virtual_can.cpp LIBS ocellus_drivers_can LABELS "unit;threaded")
ocellus_add_test(test_candump_log SOURCES test_candump_log.cpp LIBS ocellus_drivers_can LABELS unit)
# can-utils' log2asc accepts what Ocellus writes (its own main: exits 77 without can-utils).
add_executable(test_candump_can_utils test_candump_can_utils.cpp)
target_link_libraries(test_candump_can_utils PRIVATE ocellus_options ocellus_drivers_can)
set_target_properties(test_candump_can_utils PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_test(NAME test_candump_can_utils COMMAND test_candump_can_utils)
set_tests_properties(test_candump_can_utils PROPERTIES LABELS unit SKIP_RETURN_CODE 77)
# Guest test against the kernel's vcan driver (label vm): built here, run inside the QEMU guest by
# the VM harness, not by the default ctest run. It exits 77 (skipped) without vcan0 or can-utils.
add_executable(test_can_vcan test_can_vcan.cpp)
target_link_libraries(test_can_vcan PRIVATE ocellus_options ocellus_drivers_can ocellus_drivers_canopen)
set_target_properties(test_can_vcan PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
