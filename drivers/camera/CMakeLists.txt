pkg_check_modules(TURBOJPEG REQUIRED IMPORTED_TARGET libturbojpeg)

add_library(ocellus_drivers_camera STATIC
    camera.cpp
    capture_logic.cpp
    frame.cpp
    mjpeg_decoder.cpp
    replay_camera.cpp
    v4l2_camera.cpp
    v4l2_stereo.cpp
    v4l2_enumerate.cpp)
target_include_directories(ocellus_drivers_camera PUBLIC ${PROJECT_SOURCE_DIR}/drivers)
target_link_libraries(ocellus_drivers_camera
    PUBLIC ocellus_algorithms_core ocellus_drivers_recording Threads::Threads
    PRIVATE ocellus_options opencv_imgcodecs opencv_videoio PkgConfig::TURBOJPEG)
target_link_libraries(ocellus_drivers INTERFACE ocellus_drivers_camera)
if(OCELLUS_WITH_LIBCAMERA)
    target_sources(ocellus_drivers_camera PRIVATE libcamera_camera.cpp)
    target_link_libraries(ocellus_drivers_camera PRIVATE PkgConfig::LIBCAMERA)
    target_compile_definitions(ocellus_drivers_camera PUBLIC OCELLUS_HAVE_LIBCAMERA=1)
endif()
