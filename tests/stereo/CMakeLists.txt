# The census stereo matcher. The test runs the kernels once per instruction set compiled in, so it
# sees Highway's target list with the same definitions as algorithms/stereo.
pkg_check_modules(HWY_TEST REQUIRED IMPORTED_TARGET libhwy)
ocellus_add_test(test_stereo SOURCES test_stereo.cpp ../alloc_counter.cpp
    LIBS ocellus_algorithms_stereo PkgConfig::HWY_TEST opencv_imgproc LABELS unit)
target_compile_definitions(test_stereo PRIVATE HWY_WANT_AVX3_DL
    "HWY_DISABLED_TARGETS=(HWY_SVE|HWY_SVE2|HWY_SVE_256|HWY_SVE2_128)")
if(NOT CMAKE_CROSSCOMPILING)
    add_test(NAME eval_stereo_plot COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/eval_stereo_plot_test.sh
                                           $<TARGET_FILE:ocellus-eval>)
    set_tests_properties(eval_stereo_plot PROPERTIES LABELS system SKIP_RETURN_CODE 77 TIMEOUT 120)
endif()
