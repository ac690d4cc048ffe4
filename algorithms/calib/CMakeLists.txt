# Camera calibration for the active head (Batista, Dias, Araujo, Almeida, ISR head, section 3): pure-
# rotation self-calibration, the parallax check, zoom/focus models, chessboard reference, files.
add_library(ocellus_algorithms_calib STATIC
    calib_io.cpp
    chessboard.cpp
    klt_tracks.cpp
    rotation_calib.cpp
    rotation_session.cpp
    zoom_focus_model.cpp)
target_include_directories(ocellus_algorithms_calib PUBLIC ${PROJECT_SOURCE_DIR}/algorithms)
target_link_libraries(ocellus_algorithms_calib
    PUBLIC ocellus_algorithms_core opencv_core opencv_imgproc opencv_calib3d opencv_video Eigen3::Eigen
    PRIVATE ocellus_options)
target_link_libraries(ocellus_algorithms INTERFACE ocellus_algorithms_calib)
