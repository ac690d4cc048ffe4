# Tests. Labels:
#   unit      fast host tests of single parts (also run under qemu-user in the cross builds)
#   replay    whole-pipeline tests on bundled recordings with committed expected outputs
#   threaded  tests of the threaded runtime (run under ThreadSanitizer)
#   system    tests of the installed artefacts: systemd unit, Debian package, CLI behaviour
#   vm        tests against real kernel drivers in a QEMU guest
set(OCELLUS_TEST_DATA ${CMAKE_CURRENT_SOURCE_DIR}/data)

if(OCELLUS_BUILD_TESTS)
    add_library(ocellus_doctest_main OBJECT doctest_main.cpp)
    target_link_libraries(ocellus_doctest_main PUBLIC doctest::doctest)

    # ocellus_add_test(<name> SOURCES ... LIBS ... LABELS ... [ENV ...])
    function(ocellus_add_test name)
        cmake_parse_arguments(T "" "" "SOURCES;LIBS;LABELS;ENV" ${ARGN})
        add_executable(${name} ${T_SOURCES} $<TARGET_OBJECTS:ocellus_doctest_main>)
        target_link_libraries(${name} PRIVATE doctest::doctest ocellus_options ${T_LIBS})
        target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/tests)
        target_compile_definitions(${name} PRIVATE OCELLUS_TEST_DATA="${OCELLUS_TEST_DATA}"
                                                   OCELLUS_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
        set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
        add_test(NAME ${name} COMMAND ${name})
        set_tests_properties(${name} PROPERTIES LABELS "${T_LABELS}" SKIP_RETURN_CODE 77)
        if(T_ENV)
            set_tests_properties(${name} PROPERTIES ENVIRONMENT "${T_ENV}")
        endif()
    endfunction()

    add_subdirectory(unit)
    add_subdirectory(recording)
    add_subdirectory(config)
    add_subdirectory(layering)
    add_subdirectory(cli)
    add_subdirectory(http)
    if(NOT CMAKE_CROSSCOMPILING)
        add_subdirectory(package)
    endif()
endif()

if(OCELLUS_BUILD_FUZZERS)
    add_subdirectory(fuzz)
endif()
