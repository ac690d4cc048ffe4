# GPIO lines: the interface, the debouncer, the simulated backend, and with OCELLUS_WITH_GPIOD the
# libgpiod 1.6 backend (OCELLUS_HAVE_GPIOD is then defined for users of the library).
add_library(ocellus_drivers_gpio STATIC
    debounce.cpp
    gpio.cpp
    sim_gpio.cpp)
target_include_directories(ocellus_drivers_gpio PUBLIC ${PROJECT_SOURCE_DIR}/drivers)
target_link_libraries(ocellus_drivers_gpio PUBLIC Threads::Threads PRIVATE ocellus_options)
if(OCELLUS_WITH_GPIOD)
    target_sources(ocellus_drivers_gpio PRIVATE gpiod_lines.cpp)
    target_link_libraries(ocellus_drivers_gpio PRIVATE PkgConfig::GPIODCXX)
    target_compile_definitions(ocellus_drivers_gpio PUBLIC OCELLUS_HAVE_GPIOD=1)
endif()
target_link_libraries(ocellus_drivers INTERFACE ocellus_drivers_gpio)
