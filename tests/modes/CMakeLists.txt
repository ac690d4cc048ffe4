# Pipeline modes on bundled recordings: replay with committed expected outputs, determinism, e-stop.
ocellus_add_test(test_agv_mode SOURCES test_agv_mode.cpp LIBS ocellus_app_runtime ocellus_agv_scene LABELS "replay;threaded")
ocellus_add_test(test_wheel_odometry SOURCES test_wheel_odometry.cpp LIBS ocellus_app_runtime LABELS unit)
ocellus_add_test(test_wheel_drives SOURCES test_wheel_drives.cpp LIBS ocellus_app_runtime LABELS "threaded")
ocellus_add_test(test_mot_mode SOURCES test_mot_mode.cpp LIBS ocellus_app_runtime LABELS "replay;threaded")
ocellus_add_test(test_head_mode SOURCES test_head_mode.cpp LIBS ocellus_app_runtime LABELS "replay;threaded")
ocellus_add_test(test_slam_mode SOURCES test_slam_mode.cpp LIBS ocellus_app_runtime LABELS replay)
ocellus_add_test(test_sar_mode SOURCES test_sar_mode.cpp LIBS ocellus_app_runtime LABELS "replay;threaded")
ocellus_add_test(test_panorama_mode SOURCES test_panorama_mode.cpp LIBS ocellus_app_runtime LABELS "replay;threaded")
