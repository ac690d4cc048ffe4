# Active vision head: kinematics, profiles, PID, homing, gaze, the command protocol; closed loop on
# simulated CiA 402 drives over the virtual bus; the UDP server on localhost.
ocellus_add_test(test_head_kinematics SOURCES test_head_kinematics.cpp LIBS ocellus_algorithms_head LABELS unit)
ocellus_add_test(test_head_motion SOURCES test_head_motion.cpp LIBS ocellus_algorithms_head LABELS unit)
ocellus_add_test(test_head_gaze SOURCES test_head_gaze.cpp LIBS ocellus_algorithms_head LABELS unit)
ocellus_add_test(test_head_protocol SOURCES test_head_protocol.cpp LIBS ocellus_algorithms_head LABELS unit)
ocellus_add_test(test_head_closed_loop SOURCES test_head_closed_loop.cpp LIBS ocellus_app_head LABELS unit)
ocellus_add_test(test_head_server SOURCES test_head_server.cpp LIBS ocellus_app_head LABELS unit)
ocellus_add_test(test_head_tracker SOURCES test_head_tracker.cpp LIBS ocellus_algorithms_head opencv_imgcodecs LABELS unit)
