# The synthetic stereo floor scenes (also compiled into ocellus-eval for `agv-scene`).
add_library(ocellus_agv_scene STATIC scene_renderer.cpp)
target_include_directories(ocellus_agv_scene PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ocellus_agv_scene PUBLIC ocellus_algorithms_agv PRIVATE ocellus_options)

ocellus_add_test(test_agv
    SOURCES test_agv_floor.cpp test_agv_lines.cpp test_agv_landmarks.cpp test_agv_localisation.cpp
            ../alloc_counter.cpp
    LIBS ocellus_agv_scene ocellus_algorithms opencv_imgcodecs
    LABELS unit)
