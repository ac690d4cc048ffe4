ocellus_add_test(test_display SOURCES test_display.cpp LIBS ocellus_drivers_display opencv_imgcodecs LABELS unit)

# Guest test for the amd64 VM (qemu-system-x86_64 -vga std, bochs-drm): mode set and a test pattern on
# screen for a screendump. Built, not run by ctest on the host; the VM harness runs it and treats exit 77
# as skipped.
add_executable(test_drm_bochs test_drm_bochs.cpp)
target_link_libraries(test_drm_bochs PRIVATE ocellus_drivers_display)
set_target_properties(test_drm_bochs PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
