# drivers/can: the CanBus interface, SocketCAN, the in-process virtual bus, the candump log format.
add_library(ocellus_drivers_can STATIC
    can_bus.cpp
    candump_log.cpp
    error_frame.cpp
    socketcan_bus.cpp
    tx_queue.cpp
    virtual_can.cpp)
target_include_directories(ocellus_drivers_can PUBLIC ${PROJECT_SOURCE_DIR}/drivers)
target_link_libraries(ocellus_drivers_can PUBLIC Threads::Threads PRIVATE ocellus_options)
target_link_libraries(ocellus_drivers INTERFACE ocellus_drivers_can)
