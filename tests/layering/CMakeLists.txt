# The room boundaries are enforced by include paths: an algorithm that includes a driver header, or a
# driver that includes an app header, does not compile. Each case is built twice from one source: once
# linked like its room (must fail) and once with the forbidden room linked (must build), so that a
# failure for any other reason cannot pass the test.
function(ocellus_layering_case name source room_lib forbidden_lib)
    add_library(${name}_violation OBJECT EXCLUDE_FROM_ALL ${source})
    target_link_libraries(${name}_violation PRIVATE ${room_lib})
    add_library(${name}_control OBJECT EXCLUDE_FROM_ALL ${source})
    target_link_libraries(${name}_control PRIVATE ${room_lib} ${forbidden_lib})
    add_test(NAME ${name}_violation_fails
             COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target ${name}_violation)
    add_test(NAME ${name}_control_builds
             COMMAND ${CMAKE_COMMAND} --build ${CMAKE_BINARY_DIR} --target ${name}_control)
    set_tests_properties(${name}_violation_fails PROPERTIES WILL_FAIL TRUE LABELS layering RESOURCE_LOCK build_tree)
    set_tests_properties(${name}_control_builds PROPERTIES LABELS layering RESOURCE_LOCK build_tree)
endfunction()

ocellus_layering_case(layering_algorithms_driver algorithms_includes_driver.cpp ocellus_algorithms ocellus_drivers)
ocellus_layering_case(layering_drivers_app drivers_include_app.cpp ocellus_drivers ocellus_app_runtime)
