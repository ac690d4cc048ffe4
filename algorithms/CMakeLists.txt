# algorithms/: pure computation. Standard library, OpenCV and Eigen only: no /dev, no kernel headers,
# no threads of its own. Each sub-folder is a library; all of them share this folder as include root.
add_library(ocellus_algorithms_core STATIC
    core/image.cpp
    core/latency.cpp
    core/frame_stats.cpp)
target_include_directories(ocellus_algorithms_core PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ocellus_algorithms_core
    PUBLIC opencv_core opencv_imgproc Eigen3::Eigen
    PRIVATE ocellus_options)

# The room as one target for app/ and the tests to link.
add_library(ocellus_algorithms INTERFACE)
target_link_libraries(ocellus_algorithms INTERFACE ocellus_algorithms_core)
