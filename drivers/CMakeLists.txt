# drivers/: everything that opens a file descriptor, includes <linux/...>, libcamera or libgpiod, owns a
# hardware buffer or speaks a wire protocol. May use algorithms/core types (ImageView) but never app/.
add_library(ocellus_drivers_camera STATIC
    camera/camera.cpp
    camera/frame.cpp
    camera/replay_camera.cpp
    camera/v4l2_enumerate.cpp)
target_include_directories(ocellus_drivers_camera PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ocellus_drivers_camera
    PUBLIC ocellus_algorithms_core ocellus_drivers_recording Threads::Threads
    PRIVATE ocellus_options opencv_imgcodecs opencv_videoio)

add_library(ocellus_drivers_recording STATIC
    recording/asl.cpp
    recording/writer.cpp)
target_include_directories(ocellus_drivers_recording PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ocellus_drivers_recording
    PUBLIC ocellus_algorithms_core
    PRIVATE ocellus_options opencv_imgcodecs)

add_library(ocellus_drivers INTERFACE)
target_link_libraries(ocellus_drivers INTERFACE ocellus_drivers_camera ocellus_drivers_recording)
