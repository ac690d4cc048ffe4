ocellus_add_test(test_debounce SOURCES test_debounce.cpp LIBS ocellus_drivers_gpio LABELS unit)
ocellus_add_test(test_sim_gpio SOURCES test_sim_gpio.cpp LIBS ocellus_drivers_gpio LABELS "unit;threaded")

# Guest test for the arm64 VM (qemu-system-aarch64 -M virt: a PL061 as gpiochip0). Built, not run by
# ctest on the host; the VM harness runs it and treats exit 77 as skipped.
if(OCELLUS_WITH_GPIOD)
    add_executable(test_gpio_pl061 test_gpio_pl061.cpp)
    target_link_libraries(test_gpio_pl061 PRIVATE ocellus_drivers_gpio PkgConfig::GPIODCXX)
    set_target_properties(test_gpio_pl061 PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
endif()
ocellus_add_test(test_gpio_noalloc SOURCES test_gpio_noalloc.cpp ../alloc_counter.cpp
    LIBS ocellus_drivers_gpio ocellus_drivers_display LABELS unit)
