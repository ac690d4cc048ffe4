# drivers/canopen: CiA 301 client subset, CiA 402 drives, a simulated drive and the safety supervisor.
add_library(ocellus_drivers_canopen STATIC
    cia301.cpp
    cia402.cpp
    sim_drive.cpp
    supervisor.cpp)
target_include_directories(ocellus_drivers_canopen PUBLIC ${PROJECT_SOURCE_DIR}/drivers)
target_link_libraries(ocellus_drivers_canopen PUBLIC ocellus_drivers_can PRIVATE ocellus_options)
target_link_libraries(ocellus_drivers INTERFACE ocellus_drivers_canopen)
