# Active vision head: kinematics, profiles, PID, homing, gaze, the command protocol; closed loop on
# simulated CiA 402 drives over the virtual bus; the UDP server on localhost.
ocellus_add_test(test_head_kinematics SOURCES test_head_kinematics.cpp LIBS ocellus_algorithms_head LABELS unit)
ocellus_add_test(test_head_motion SOURCES test_head_motion.cpp LIBS ocellus_algorithms_head LABELS unit)
ocellus_add_test(test_head_gaze SOURCES test_head_gaze.cpp LIBS ocellus_algorithms_head LABELS unit)
ocellus_add_test(test_head_protocol SOURCES test_head_protocol.cpp LIBS ocellus_algorithms_head LABELS unit)
ocellus_add_test(test_head_closed_loop SOURCES test_head_closed_loop.cpp LIBS ocellus_app_head LABELS unit)
ocellus_add_test(test_head_runner SOURCES test_head_runner.cpp LIBS ocellus_app_head LABELS "unit;threaded")
ocellus_add_test(test_head_server SOURCES test_head_server.cpp LIBS ocellus_app_head LABELS unit)
ocellus_add_test(test_head_tracker SOURCES test_head_tracker.cpp LIBS ocellus_algorithms_head opencv_imgcodecs LABELS unit)
# `ocellus calibrate rotation` on the simulated head with a rendered camera (tests/calib/rotation_set.h).
add_executable(head_rotation_views rotation_views.cpp ${CMAKE_SOURCE_DIR}/tests/calib/rotation_set.cpp)
target_include_directories(head_rotation_views PRIVATE ${CMAKE_SOURCE_DIR}/tests)
target_link_libraries(head_rotation_views PRIVATE ocellus_algorithms_calib opencv_imgcodecs ocellus_options)
# Optimised even in the debug build: ray casting 20 views at -O0 takes minutes.
target_compile_options(head_rotation_views PRIVATE -O2)
set_target_properties(head_rotation_views PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_test(NAME calibrate_rotation_cli COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/calibrate_rotation_test.sh
    $<TARGET_FILE:ocellus> $<TARGET_FILE:head_rotation_views>)
set_tests_properties(calibrate_rotation_cli PROPERTIES LABELS system TIMEOUT 600 SKIP_RETURN_CODE 77)
ocellus_add_test(test_head_switches SOURCES test_head_switches.cpp LIBS ocellus_app_runtime LABELS unit)
ocellus_add_test(test_head_lens SOURCES test_head_lens.cpp LIBS ocellus_app_runtime LABELS unit)
# `ocellus calibrate oca` in process: a camera on the simulated head renders the scene from the joints.
ocellus_add_test(test_head_oca SOURCES test_head_oca.cpp ${CMAKE_SOURCE_DIR}/tests/calib/rotation_set.cpp
    LIBS ocellus_app_runtime LABELS unit)
# The ray casting optimised even in the debug build (as head_rotation_views).
set_source_files_properties(${CMAKE_SOURCE_DIR}/tests/calib/rotation_set.cpp TARGET_DIRECTORY test_head_oca
    PROPERTIES COMPILE_OPTIONS -O2)
