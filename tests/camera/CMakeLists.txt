ocellus_add_test(test_capture_logic SOURCES test_capture_logic.cpp
    LIBS ocellus_drivers_camera opencv_imgcodecs LABELS unit)
target_compile_definitions(test_capture_logic PRIVATE
    OCELLUS_TEST_DATA_OPENCV="/usr/share/doc/opencv-doc/examples/data")
ocellus_add_test(test_v4l2_open SOURCES test_v4l2_open.cpp LIBS ocellus_app_runtime LABELS unit)
ocellus_add_test(test_camera_calibration SOURCES test_camera_calibration.cpp LIBS ocellus_app_runtime LABELS unit)
