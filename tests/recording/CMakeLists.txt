# tests/recording: the ASL parsers, the recording writer and the replay camera.
add_subdirectory(${OCELLUS_TEST_DATA} ${CMAKE_CURRENT_BINARY_DIR}/data)

ocellus_add_test(test_asl SOURCES test_asl.cpp LIBS ocellus_drivers_recording LABELS unit)
ocellus_add_test(test_recording_writer SOURCES test_recording_writer.cpp
                 LIBS ocellus_drivers_recording ocellus_drivers_camera opencv_imgcodecs LABELS unit)
ocellus_add_test(test_replay_camera SOURCES test_replay_camera.cpp
                 LIBS ocellus_drivers_camera opencv_imgcodecs LABELS unit)
ocellus_add_test(test_replay_inputs SOURCES test_replay_inputs.cpp
                 LIBS ocellus_drivers_camera opencv_imgcodecs opencv_videoio LABELS unit)
ocellus_add_test(test_replay_threaded SOURCES test_replay_threaded.cpp
                 LIBS ocellus_drivers_camera Threads::Threads LABELS "unit;threaded")
# (GDAL's internal lock order, reached through imgcodecs, is suppressed by tests/tsan.supp, which the
# tsan test preset passes in TSAN_OPTIONS.)
# Regenerates every bundled recording (minutes under qemu-user): labelled replay, so the cross-built
# unit runs leave it to the host.
ocellus_add_test(test_bundled_recordings SOURCES test_bundled_recordings.cpp
                 LIBS ocellus_testdata opencv_imgcodecs LABELS replay)
ocellus_add_test(test_replay_noalloc SOURCES test_replay_noalloc.cpp ../alloc_counter.cpp LIBS ocellus_drivers_camera LABELS unit)
