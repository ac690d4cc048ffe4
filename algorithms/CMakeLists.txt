# algorithms/: pure computation. Standard library, OpenCV, Eigen and the SIMD library only: no /dev, no
# kernel headers, no threads of its own. Each sub-folder is a library (ocellus_algorithms_<folder>); all
# of them share this folder as include root and add themselves to ocellus_algorithms, the whole room.
add_library(ocellus_algorithms INTERFACE)

add_subdirectory(core)
add_subdirectory(stereo)
add_subdirectory(agv)
add_subdirectory(mot)
add_subdirectory(head)
add_subdirectory(slam)
add_subdirectory(sar)
add_subdirectory(calib)
