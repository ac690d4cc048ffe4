# tests/data: the generator of the bundled recordings (added from tests/recording/CMakeLists.txt).
add_library(ocellus_testdata STATIC make_recordings.cpp ${PROJECT_SOURCE_DIR}/tests/sar/planar_sequence.cpp
    ${PROJECT_SOURCE_DIR}/tests/sar/panorama_scene.cpp)
target_include_directories(ocellus_testdata PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
                                            PRIVATE ${PROJECT_SOURCE_DIR}/tests/sar)
target_link_libraries(ocellus_testdata
    PUBLIC ocellus_drivers_recording ocellus_drivers_camera
    PRIVATE ocellus_agv_scene
    PRIVATE ocellus_slam_sim
    PRIVATE ocellus_options opencv_imgcodecs opencv_imgproc opencv_calib3d)

add_executable(ocellus-make-recordings make_recordings_main.cpp)
target_link_libraries(ocellus-make-recordings PRIVATE ocellus_testdata ocellus_options)
