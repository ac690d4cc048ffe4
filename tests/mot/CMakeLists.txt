# Multi-target tracking: the MOTChallenge scores against hand-computed cases, the tracker on generated
# sequences.
ocellus_add_test(test_mot_metrics SOURCES test_mot_metrics.cpp LIBS ocellus_algorithms_mot LABELS unit)
ocellus_add_test(test_mot_tracker SOURCES test_mot_tracker.cpp synth_sequence.cpp ../alloc_counter.cpp
    LIBS ocellus_algorithms_mot opencv_imgproc LABELS unit)
