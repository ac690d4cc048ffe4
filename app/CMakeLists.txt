# app/: decides when things run, on which thread, and what is done with results: pipelines, policy,
# configuration, the command line and systemd glue. Links both other rooms.
configure_file(version.h.in ${CMAKE_CURRENT_BINARY_DIR}/generated/version.h @ONLY)

add_library(ocellus_app_config STATIC config/config.cpp)
target_include_directories(ocellus_app_config PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ocellus_app_config PRIVATE ocellus_options tomlplusplus::tomlplusplus)

add_library(ocellus_app_runtime STATIC
    tools/json_out.cpp
    runtime/log.cpp
    runtime/notify.cpp
    runtime/signals.cpp
    runtime/pipeline.cpp
    runtime/display_worker.cpp
    modes/monitor.cpp
    modes/agv.cpp
    modes/mot.cpp
    modes/head.cpp
    modes/slam.cpp
    modes/panorama.cpp
    modes/sar.cpp
    head/calibrate_rotation.cpp
    sar/calibrate_projector.cpp
    head/head_switches.cpp
    actuators/wheel_drives.cpp
    actuators/wheel_odometry.cpp
    actuators/gpio_estop.cpp
    modes/modes.cpp
    runtime/record.cpp
    runtime/sources.cpp)
target_include_directories(ocellus_app_runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                                                      ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(ocellus_app_runtime
    PUBLIC ocellus_app_config ocellus_app_head ocellus_algorithms ocellus_drivers nlohmann_json::nlohmann_json Threads::Threads
    PRIVATE ocellus_options opencv_imgcodecs)
if(OCELLUS_WITH_SYSTEMD)
    target_link_libraries(ocellus_app_runtime PRIVATE PkgConfig::SYSTEMD)
    target_compile_definitions(ocellus_app_runtime PRIVATE OCELLUS_WITH_SYSTEMD=1)
endif()

# The active head: joints on CiA 402 drives and the UDP command server.
add_library(ocellus_app_head STATIC actuators/head_drives.cpp actuators/head_runner.cpp head/head_server.cpp)
target_include_directories(ocellus_app_head PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(ocellus_app_head PUBLIC ocellus_algorithms_head ocellus_drivers_canopen PRIVATE ocellus_options)

add_subdirectory(http)

add_executable(ocellus main.cpp)
target_link_libraries(ocellus PRIVATE ocellus_app_runtime ocellus_app_http ocellus_options)

# Host tools: evaluation against ground truth and benchmarks against peers. Both write JSON
# {"task", "input", "methods": {name: {metric: value}}}.
add_executable(ocellus-eval tools/eval_main.cpp tools/stereo_tools.cpp)
target_link_libraries(ocellus-eval PRIVATE ocellus_app_runtime ocellus_options opencv_imgcodecs opencv_calib3d opencv_stereo opencv_videoio)
add_executable(ocellus-bench tools/bench_main.cpp tools/stereo_tools.cpp)
target_link_libraries(ocellus-bench PRIVATE ocellus_app_runtime ocellus_options opencv_imgcodecs opencv_calib3d opencv_stereo)
target_sources(ocellus-eval PRIVATE tools/eval_mot.cpp ${PROJECT_SOURCE_DIR}/tests/mot/synth_sequence.cpp)
target_sources(ocellus-eval PRIVATE tools/eval_agv.cpp ${PROJECT_SOURCE_DIR}/tests/agv/scene_renderer.cpp)
target_sources(ocellus-eval PRIVATE tools/eval_slam.cpp ${PROJECT_SOURCE_DIR}/tests/slam/slam_sim.cpp)
target_link_libraries(ocellus-eval PRIVATE tomlplusplus::tomlplusplus)
target_sources(ocellus-bench PRIVATE tools/bench_slam.cpp)
target_sources(ocellus-bench PRIVATE tools/bench_mot.cpp ${PROJECT_SOURCE_DIR}/tests/mot/synth_sequence.cpp)
target_compile_definitions(ocellus-eval PRIVATE
    OCELLUS_SLAM_DEFAULT_WORLD="${PROJECT_SOURCE_DIR}/tests/slam/default_world.toml")
target_sources(ocellus-eval PRIVATE tools/eval_planar.cpp tools/planar_runner.cpp ${PROJECT_SOURCE_DIR}/tests/sar/planar_sequence.cpp)
target_sources(ocellus-bench PRIVATE tools/planar_runner.cpp ${PROJECT_SOURCE_DIR}/tests/sar/planar_sequence.cpp)
target_sources(ocellus-eval PRIVATE tools/eval_calib.cpp ${PROJECT_SOURCE_DIR}/tests/calib/rotation_set.cpp)
target_link_libraries(ocellus-eval PRIVATE ocellus_algorithms_calib opencv_stitching)
target_compile_definitions(ocellus-bench PRIVATE
    OCELLUS_DEFAULT_RECORDING="${CMAKE_SOURCE_DIR}/tests/data/recordings/default")
