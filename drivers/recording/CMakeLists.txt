add_library(ocellus_drivers_recording STATIC
    asl.cpp
    writer.cpp)
target_include_directories(ocellus_drivers_recording PUBLIC ${PROJECT_SOURCE_DIR}/drivers)
target_link_libraries(ocellus_drivers_recording
    PUBLIC ocellus_algorithms_core
    PRIVATE ocellus_options opencv_imgcodecs)
target_link_libraries(ocellus_drivers INTERFACE ocellus_drivers_recording)
