# Multi-target tracking (Cai, de Freitas, Little, ECCV 2006) and the MOTChallenge scores.
pkg_check_modules(HWY REQUIRED IMPORTED_TARGET libhwy)
add_library(ocellus_algorithms_mot STATIC
    assignment.cpp
    camera_motion.cpp
    colour_model.cpp
    colour_simd.cpp
    detector.cpp
    metrics.cpp
    sort_tracker.cpp
    tracker.cpp)
target_include_directories(ocellus_algorithms_mot PUBLIC ${PROJECT_SOURCE_DIR}/algorithms)
target_link_libraries(ocellus_algorithms_mot
    PUBLIC ocellus_algorithms_core opencv_core opencv_imgproc opencv_objdetect opencv_video opencv_calib3d
    PRIVATE PkgConfig::HWY ocellus_options)
# As in algorithms/stereo: AVX-512 opt-in, SVE left out (NEON serves arm64).
target_compile_definitions(ocellus_algorithms_mot PRIVATE HWY_WANT_AVX3_DL
    "HWY_DISABLED_TARGETS=(HWY_SVE|HWY_SVE2|HWY_SVE_256|HWY_SVE2_128)")
target_link_libraries(ocellus_algorithms INTERFACE ocellus_algorithms_mot)
