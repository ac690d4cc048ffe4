# Camera calibration for the active head: the rotation method on generated rotation sets, the zoom/focus
# models, the calibration files.
ocellus_add_test(test_rotation_calib SOURCES test_rotation_calib.cpp rotation_set.cpp
    LIBS ocellus_algorithms_calib opencv_imgcodecs LABELS unit)
ocellus_add_test(test_calib_models SOURCES test_calib_models.cpp LIBS ocellus_algorithms_calib LABELS unit)
ocellus_add_test(test_rotation_render SOURCES test_rotation_render.cpp rotation_set.cpp
    LIBS ocellus_algorithms_calib opencv_imgcodecs LABELS unit)
add_test(NAME eval_calib_cli COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/eval_calib_test.sh $<TARGET_FILE:ocellus-eval>)
set_tests_properties(eval_calib_cli PROPERTIES LABELS system TIMEOUT 120 SKIP_RETURN_CODE 77)
# Projector-camera calibration by Gray-code structured light on a rendered projector-camera scene; the
# result file is read back by the sar mode's reader (app runtime).
ocellus_add_test(test_projector_calib SOURCES test_projector_calib.cpp projector_scene.cpp
    LIBS ocellus_algorithms_calib ocellus_app_runtime LABELS unit)
ocellus_add_test(test_projector_capture SOURCES test_projector_capture.cpp projector_scene.cpp
    LIBS ocellus_algorithms_calib ocellus_app_runtime LABELS unit)
# Writes the rendered scene's captures in the layout of `ocellus calibrate projector --captures` (cli test).
add_executable(write_projector_captures write_projector_captures.cpp projector_scene.cpp)
target_include_directories(write_projector_captures PRIVATE ${CMAKE_SOURCE_DIR}/tests)
target_link_libraries(write_projector_captures PRIVATE ocellus_algorithms_calib opencv_imgcodecs ocellus_options)
set_target_properties(write_projector_captures PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
