# Planar-object tracking for spatial augmented reality (Lee and Jang, ETRI Journal 40(2), 2018): the
# adaptive outlier filter, the detection step and its transfer, pose and the projection image, and the
# panorama (OpenCV's stitching detail API for seams and multi-band blending).
add_library(ocellus_algorithms_sar STATIC
    adaptive_threshold.cpp
    detection.cpp
    outlier_filter.cpp
    panorama.cpp
    planar_tracker.cpp
    pose.cpp
    threshold.cpp)
target_include_directories(ocellus_algorithms_sar PUBLIC ${PROJECT_SOURCE_DIR}/algorithms)
target_link_libraries(ocellus_algorithms_sar
    PUBLIC ocellus_algorithms_core opencv_core opencv_imgproc opencv_features2d opencv_calib3d opencv_video
    PRIVATE opencv_stitching
    PRIVATE ocellus_options)
target_link_libraries(ocellus_algorithms INTERFACE ocellus_algorithms_sar)
