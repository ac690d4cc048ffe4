# Active vision head (Batista, Dias, Araujo, Almeida, "The ISR Multi-Degrees-of-Freedom Active Vision
# Robot Head"): the joint model, kinematics, motion profiles, the position loop, homing, gaze control
# and the pure parser of the ASCII command protocol.
add_library(ocellus_algorithms_head STATIC
    head_model.cpp
    kinematics.cpp
    profile.cpp
    pid.cpp
    homing.cpp
    axis_control.cpp
    gaze.cpp
    protocol.cpp
    template_tracker.cpp)
target_include_directories(ocellus_algorithms_head PUBLIC ${PROJECT_SOURCE_DIR}/algorithms)
target_link_libraries(ocellus_algorithms_head
    PUBLIC ocellus_algorithms_core Eigen3::Eigen opencv_core opencv_imgproc
    PRIVATE ocellus_options)
target_link_libraries(ocellus_algorithms INTERFACE ocellus_algorithms_head)
