ocellus_add_test(test_core SOURCES test_core.cpp LIBS ocellus_algorithms LABELS unit)
ocellus_add_test(test_frame SOURCES test_frame.cpp LIBS ocellus_drivers_camera LABELS "unit;threaded")
ocellus_add_test(test_queue SOURCES test_queue.cpp LIBS ocellus_app_runtime LABELS "unit;threaded")
ocellus_add_test(test_pipeline SOURCES test_pipeline.cpp LIBS ocellus_app_runtime LABELS "replay;threaded")
ocellus_add_test(test_display_worker SOURCES test_display_worker.cpp ../alloc_counter.cpp LIBS ocellus_app_runtime
                 LABELS "unit;threaded")
# Counts heap allocations with a replaced operator new, so it runs without the sanitizers' allocator
# hooks getting in the way of the count only where they are absent; the count itself is exact either way.
ocellus_add_test(test_no_alloc SOURCES test_no_alloc.cpp ../alloc_counter.cpp LIBS ocellus_app_runtime LABELS "replay;threaded")
ocellus_add_test(test_yaml_subset SOURCES test_yaml_subset.cpp LIBS ocellus_algorithms_core LABELS unit)
