# tests/canopen: CiA 301/402 pure functions, the closed loop with the simulated drive on the virtual
# bus, and the e-stop latency measurement.
ocellus_add_test(test_cia301 SOURCES test_cia301.cpp LIBS ocellus_drivers_canopen LABELS unit)
ocellus_add_test(test_cia402 SOURCES test_cia402.cpp LIBS ocellus_drivers_canopen LABELS unit)
ocellus_add_test(test_canopen_closed_loop SOURCES test_canopen_closed_loop.cpp LIBS ocellus_drivers_canopen LABELS unit)
ocellus_add_test(test_estop_latency SOURCES test_estop_latency.cpp LIBS ocellus_drivers_canopen ocellus_app_runtime
                 LABELS "unit;threaded")
