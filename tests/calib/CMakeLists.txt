# Camera calibration for the active head: the rotation method on generated rotation sets, the zoom/focus
# models, the calibration files.
ocellus_add_test(test_rotation_calib SOURCES test_rotation_calib.cpp rotation_set.cpp
    LIBS ocellus_algorithms_calib opencv_imgcodecs LABELS unit)
ocellus_add_test(test_calib_models SOURCES test_calib_models.cpp LIBS ocellus_algorithms_calib LABELS unit)
ocellus_add_test(test_rotation_render SOURCES test_rotation_render.cpp rotation_set.cpp
    LIBS ocellus_algorithms_calib opencv_imgcodecs LABELS unit)
add_test(NAME eval_calib_cli COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/eval_calib_test.sh $<TARGET_FILE:ocellus-eval>)
set_tests_properties(eval_calib_cli PROPERTIES LABELS system TIMEOUT 120 SKIP_RETURN_CODE 77)
