# Planar-object tracking for SAR (Lee and Jang 2018): threshold methods on known histograms, the outlier
# filter, the transfer of new features, duplicate rejection, pose; the tracker on generated sequences.
ocellus_add_test(test_sar_threshold SOURCES test_sar_threshold.cpp LIBS ocellus_algorithms_sar LABELS unit)
ocellus_add_test(test_sar_geometry SOURCES test_sar_geometry.cpp LIBS ocellus_algorithms_sar LABELS unit)
ocellus_add_test(test_sar_tracker SOURCES test_sar_tracker.cpp planar_sequence.cpp
    LIBS ocellus_algorithms_sar opencv_imgcodecs opencv_calib3d LABELS unit)
add_test(NAME eval_planar_cli COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/eval_planar_test.sh $<TARGET_FILE:ocellus-eval>)
set_tests_properties(eval_planar_cli PROPERTIES LABELS system TIMEOUT 120 SKIP_RETURN_CODE 77)
ocellus_add_test(test_sar_detection SOURCES test_sar_detection.cpp planar_sequence.cpp
    LIBS ocellus_algorithms_sar opencv_imgcodecs opencv_calib3d LABELS unit)
ocellus_add_test(test_sar_panorama SOURCES test_sar_panorama.cpp panorama_scene.cpp
    LIBS ocellus_algorithms_sar opencv_imgcodecs LABELS unit)
