ocellus_add_test(test_capture_logic SOURCES test_capture_logic.cpp
    LIBS ocellus_drivers_camera opencv_imgcodecs LABELS unit)
target_compile_definitions(test_capture_logic PRIVATE
    OCELLUS_TEST_DATA_OPENCV="/usr/share/doc/opencv-doc/examples/data")
