# The projector display: the interface, the file sink (host tests) and the DRM/KMS backend (libdrm).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBDRM REQUIRED IMPORTED_TARGET libdrm)

add_library(ocellus_drivers_display STATIC
    display.cpp
    drm_display.cpp
    file_display.cpp)
target_include_directories(ocellus_drivers_display PUBLIC ${PROJECT_SOURCE_DIR}/drivers)
target_link_libraries(ocellus_drivers_display
    PRIVATE ocellus_options PkgConfig::LIBDRM opencv_core opencv_imgproc opencv_imgcodecs)
target_link_libraries(ocellus_drivers INTERFACE ocellus_drivers_display)
