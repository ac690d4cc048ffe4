# drivers/: everything that opens a file descriptor, includes <linux/...>, libcamera or libgpiod, owns a
# hardware buffer or speaks a wire protocol. May use algorithms/core types (ImageView) but never app/.
# Each sub-folder is a library (ocellus_drivers_<folder>) with this folder as include root; each adds
# itself to ocellus_drivers, the whole room for app/ to link. common/ holds headers every folder shares.
add_library(ocellus_drivers INTERFACE)

add_subdirectory(recording)
add_subdirectory(camera)
add_subdirectory(can)
add_subdirectory(canopen)
add_subdirectory(gpio)
add_subdirectory(display)
