# Camera calibration for the active head: the rotation method on generated rotation sets, the zoom/focus
# models, the calibration files.
ocellus_add_test(test_rotation_calib SOURCES test_rotation_calib.cpp rotation_set.cpp
    LIBS ocellus_algorithms_calib opencv_imgcodecs LABELS unit)
