# Command-line behaviour of the ocellus binary, end to end.
set(cli_cases version usage check_config_ok check_config_unknown_key check_config_bad_value replay_report
    replay_http replay_slam_outputs replay_missing_input record_kill9 run_default)
foreach(case IN LISTS cli_cases)
    add_test(NAME cli_${case}
             COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh ${case} $<TARGET_FILE:ocellus> ${CMAKE_SOURCE_DIR})
    set_tests_properties(cli_${case} PROPERTIES LABELS system SKIP_RETURN_CODE 77 TIMEOUT 300)
endforeach()

add_test(NAME cli_sd_notify COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/notify_test.py $<TARGET_FILE:ocellus>
                                    ${CMAKE_SOURCE_DIR})
set_tests_properties(cli_sd_notify PROPERTIES LABELS "system;threaded" TIMEOUT 60)

# ocellus calibrate projector on the rendered projector-camera scene's captures (tests/calib).
add_test(NAME cli_calibrate_projector
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh calibrate_projector $<TARGET_FILE:ocellus> ${CMAKE_SOURCE_DIR}
                 $<TARGET_FILE:write_projector_captures>)
set_tests_properties(cli_calibrate_projector PROPERTIES LABELS system SKIP_RETURN_CODE 77 TIMEOUT 300)
