# The operator surface (app/http/): unit tests of its parts, and end-to-end tests of `ocellus run` with
# the server on, driven by a real browser (chromium), a real Prometheus, wrk and raw sockets.
ocellus_add_test(test_http SOURCES test_http.cpp LIBS ocellus_app_http LABELS unit)

if(NOT CMAKE_CROSSCOMPILING)
    foreach(case api agv head modes bad_requests browser prometheus load)
        add_test(NAME http_${case}
                 COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/${case}_test.py $<TARGET_FILE:ocellus> ${CMAKE_SOURCE_DIR}
                         ${CMAKE_CURRENT_BINARY_DIR}/${case})
        set_tests_properties(http_${case} PROPERTIES LABELS system SKIP_RETURN_CODE 77 TIMEOUT 180)
    endforeach()
    # Two attempts of alternating phases, then wrk; slow in a sanitizer build on a loaded machine.
    # Alone, so that other tests running beside it do not move the p99 it compares.
    set_tests_properties(http_load PROPERTIES TIMEOUT 300 RUN_SERIAL TRUE)
    if(OCELLUS_SANITIZE)
        set_tests_properties(http_load PROPERTIES ENVIRONMENT OCELLUS_P99_RISE_LIMIT=1.0)
    endif()
endif()
ocellus_add_test(test_surface_noalloc SOURCES test_surface_noalloc.cpp ../alloc_counter.cpp LIBS ocellus_app_http
                 LABELS unit)
ocellus_add_test(test_overlays SOURCES test_overlays.cpp ../alloc_counter.cpp LIBS ocellus_app_http opencv_imgcodecs
                 LABELS replay)
