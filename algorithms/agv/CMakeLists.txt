add_library(ocellus_algorithms_agv STATIC
    geometry.cpp
    obstacles.cpp
    collision.cpp
    floor_lines.cpp
    landmarks.cpp
    localisation.cpp
    navigator.cpp)
target_include_directories(ocellus_algorithms_agv PUBLIC ${PROJECT_SOURCE_DIR}/algorithms)
target_link_libraries(ocellus_algorithms_agv
    PUBLIC ocellus_algorithms_core opencv_core opencv_imgproc
    PRIVATE ocellus_options)
target_link_libraries(ocellus_algorithms INTERFACE ocellus_algorithms_agv)
