# Stereo EKF SLAM: the filter's Jacobians, covariance, validation and loop closure; the simulator and
# the whole pipeline on simulated worlds.
ocellus_add_test(test_slam_ekf SOURCES test_slam_ekf.cpp LIBS ocellus_algorithms_slam opencv_imgcodecs LABELS unit)
ocellus_add_test(test_slam_sim SOURCES test_slam_sim.cpp slam_sim.cpp
    LIBS ocellus_algorithms_slam opencv_imgcodecs tomlplusplus::tomlplusplus LABELS unit)
add_test(NAME eval_slam_cli COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/eval_slam_test.sh $<TARGET_FILE:ocellus-eval>
    ${CMAKE_CURRENT_SOURCE_DIR}/tiny_world.toml)
set_tests_properties(eval_slam_cli PROPERTIES LABELS system TIMEOUT 120)
ocellus_add_test(test_occupancy_grid SOURCES test_occupancy_grid.cpp LIBS ocellus_algorithms_slam LABELS unit)
# The simulator as a library, for the bundled slam recording (tests/data/make_recordings.cpp).
add_library(ocellus_slam_sim STATIC slam_sim.cpp)
target_include_directories(ocellus_slam_sim PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ocellus_slam_sim PUBLIC ocellus_algorithms_slam
    PRIVATE ocellus_options opencv_imgcodecs opencv_imgproc tomlplusplus::tomlplusplus)
