# Camera calibration for the active head (Batista, Dias, Araujo, Almeida, ISR head, section 3): pure-
# rotation self-calibration, the parallax check, zoom/focus models, chessboard reference, files; and the
# projector-camera calibration of the sar mode by Gray-code structured light (Moreno and Taubin 2012).
add_library(ocellus_algorithms_calib STATIC
    calib_io.cpp
    chessboard.cpp
    klt_tracks.cpp
    projector_calib.cpp
    rotation_calib.cpp
    rotation_session.cpp
    zoom_focus_model.cpp)
target_include_directories(ocellus_algorithms_calib PUBLIC ${PROJECT_SOURCE_DIR}/algorithms)
target_link_libraries(ocellus_algorithms_calib
    PUBLIC ocellus_algorithms_core opencv_core opencv_imgproc opencv_calib3d opencv_video Eigen3::Eigen
    PRIVATE ocellus_options)
# structured_light (opencv_contrib, Debian's libopencv-contrib406) by its file: Debian's imported target also
# carries opencv_viz in its interface, which would make every binary load VTK at start for nothing (the
# library itself needs only phase_unwrapping, calib3d, imgproc and core).
target_link_libraries(ocellus_algorithms_calib PRIVATE $<TARGET_FILE:opencv_structured_light>)
target_link_libraries(ocellus_algorithms INTERFACE ocellus_algorithms_calib)
