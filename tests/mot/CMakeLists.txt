# Multi-target tracking: the MOTChallenge scores against hand-computed cases, the tracker on generated
# sequences.
ocellus_add_test(test_mot_metrics SOURCES test_mot_metrics.cpp LIBS ocellus_algorithms_mot LABELS unit)
ocellus_add_test(test_mot_tracker SOURCES test_mot_tracker.cpp synth_sequence.cpp ../alloc_counter.cpp
    LIBS ocellus_algorithms_mot opencv_imgproc LABELS unit)
add_test(NAME eval_mot_cli COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/eval_mot_test.sh $<TARGET_FILE:ocellus-eval>)
set_tests_properties(eval_mot_cli PROPERTIES LABELS system TIMEOUT 120)
ocellus_add_test(test_mot_camera_motion SOURCES test_mot_camera_motion.cpp synth_sequence.cpp
    LIBS ocellus_algorithms_mot opencv_imgproc LABELS unit)
ocellus_add_test(test_mot_colour_simd SOURCES test_mot_colour_simd.cpp LIBS ocellus_algorithms_mot opencv_imgproc
    LABELS unit)
add_test(NAME eval_mot_seq_cli COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/eval_mot_seq_test.sh $<TARGET_FILE:ocellus-eval>)
set_tests_properties(eval_mot_seq_cli PROPERTIES LABELS system TIMEOUT 300)
