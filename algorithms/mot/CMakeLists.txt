# Multi-target tracking (Cai, de Freitas, Little, ECCV 2006) and the MOTChallenge scores.
add_library(ocellus_algorithms_mot STATIC
    assignment.cpp
    colour_model.cpp
    detector.cpp
    metrics.cpp
    sort_tracker.cpp
    tracker.cpp)
target_include_directories(ocellus_algorithms_mot PUBLIC ${PROJECT_SOURCE_DIR}/algorithms)
target_link_libraries(ocellus_algorithms_mot
    PUBLIC ocellus_algorithms_core opencv_core opencv_imgproc opencv_objdetect
    PRIVATE ocellus_options)
target_link_libraries(ocellus_algorithms INTERFACE ocellus_algorithms_mot)
