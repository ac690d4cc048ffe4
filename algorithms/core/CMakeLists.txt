add_library(ocellus_algorithms_core STATIC
    image.cpp
    latency.cpp
    frame_stats.cpp
    text_file.cpp
    yaml_subset.cpp)
target_include_directories(ocellus_algorithms_core PUBLIC ${PROJECT_SOURCE_DIR}/algorithms)
target_link_libraries(ocellus_algorithms_core
    PUBLIC opencv_core opencv_imgproc Eigen3::Eigen
    PRIVATE ocellus_options)
target_link_libraries(ocellus_algorithms INTERFACE ocellus_algorithms_core)
