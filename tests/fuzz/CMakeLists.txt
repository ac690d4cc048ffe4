# libFuzzer targets. Each has a committed seed corpus in corpus/<name>/; `ctest -L fuzz` runs each for
# OCELLUS_FUZZ_SECONDS (60 by default) and fails on a crash, a leak or a sanitizer report.
set(OCELLUS_FUZZ_SECONDS 60 CACHE STRING "Seconds each fuzz target runs in the fuzz smoke test")

function(ocellus_add_fuzzer name)
    cmake_parse_arguments(F "" "" "SOURCES;LIBS" ${ARGN})
    add_executable(${name} ${F_SOURCES})
    target_link_libraries(${name} PRIVATE ocellus_options ${F_LIBS})
    target_link_options(${name} PRIVATE -fsanitize=fuzzer)
    set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/fuzz)
    set(work ${CMAKE_BINARY_DIR}/fuzz/${name}.corpus)
    add_test(NAME ${name}
             COMMAND ${CMAKE_COMMAND} -E env ASAN_OPTIONS=detect_leaks=1
                     sh -c "mkdir -p '${work}' && exec '$<TARGET_FILE:${name}>' -max_total_time=${OCELLUS_FUZZ_SECONDS} -max_len=65536 -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 '${work}' '${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name}'")
    set_tests_properties(${name} PROPERTIES LABELS fuzz TIMEOUT 900)
endfunction()

ocellus_add_fuzzer(fuzz_config SOURCES fuzz_config.cpp LIBS ocellus_app_config)
ocellus_add_fuzzer(fuzz_asl_index SOURCES fuzz_asl_index.cpp LIBS ocellus_drivers_recording)
ocellus_add_fuzzer(fuzz_calib_yaml SOURCES fuzz_calib_yaml.cpp LIBS ocellus_algorithms_core)
ocellus_add_fuzzer(fuzz_candump SOURCES fuzz_candump.cpp LIBS ocellus_drivers_can)
ocellus_add_fuzzer(fuzz_head_protocol SOURCES fuzz_head_protocol.cpp LIBS ocellus_algorithms_head)
