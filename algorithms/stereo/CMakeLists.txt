# Stereo matching: census costs, box and semi-global aggregation, SIMD kernels with Google Highway.
pkg_check_modules(HWY REQUIRED IMPORTED_TARGET libhwy)
add_library(ocellus_algorithms_stereo STATIC
    census.cpp
    stereo_matcher.cpp
    stereo_simd.cpp)
target_include_directories(ocellus_algorithms_stereo PUBLIC ${PROJECT_SOURCE_DIR}/algorithms)
target_link_libraries(ocellus_algorithms_stereo
    PUBLIC ocellus_algorithms_core opencv_core
    PRIVATE opencv_calib3d
    PRIVATE PkgConfig::HWY ocellus_options)
# AVX-512 with byte popcount (Ice Lake and later, Zen 4) is opt-in in Highway 1.0; SVE is left out, NEON
# serves arm64.
target_compile_definitions(ocellus_algorithms_stereo PRIVATE HWY_WANT_AVX3_DL
    "HWY_DISABLED_TARGETS=(HWY_SVE|HWY_SVE2|HWY_SVE_256|HWY_SVE2_128)")
target_link_libraries(ocellus_algorithms INTERFACE ocellus_algorithms_stereo)
