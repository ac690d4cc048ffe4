# Stereo EKF SLAM: the filter's Jacobians, covariance, validation and loop closure; the simulator and
# the whole pipeline on simulated worlds.
ocellus_add_test(test_slam_ekf SOURCES test_slam_ekf.cpp LIBS ocellus_algorithms_slam opencv_imgcodecs LABELS unit)
