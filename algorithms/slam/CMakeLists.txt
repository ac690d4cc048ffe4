# Stereo EKF SLAM (Herath, Kodagoda, Dissanayake, IROS 2006): the filter, the KLT front end, the noise
# filter, feature validation and loop closure.
add_library(ocellus_algorithms_slam STATIC
    ekf_slam.cpp
    front_end.cpp
    stereo_slam.cpp
    occupancy_grid.cpp)
target_include_directories(ocellus_algorithms_slam PUBLIC ${PROJECT_SOURCE_DIR}/algorithms)
target_link_libraries(ocellus_algorithms_slam
    PUBLIC ocellus_algorithms_core ocellus_algorithms_stereo opencv_core opencv_imgproc opencv_video opencv_calib3d
        Eigen3::Eigen
    PRIVATE ocellus_options)
target_link_libraries(ocellus_algorithms INTERFACE ocellus_algorithms_slam)
