# tests/can: the CAN bus interface, the virtual bus, SocketCAN error paths and the candump log format.
ocellus_add_test(test_can_frame SOURCES test_can_frame.cpp LIBS ocellus_drivers_can LABELS unit)
ocellus_add_test(test_virtual_can SOURCES test_virtual_can.cpp LIBS ocellus_drivers_can LABELS "unit;threaded")
ocellus_add_test(test_candump_log SOURCES test_candump_log.cpp LIBS ocellus_drivers_can LABELS unit)
