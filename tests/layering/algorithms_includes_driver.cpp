// Compiled as if it were part of algorithms/: the driver header must not be found.
#include "camera/frame.h"

int layering_algorithms_driver_probe()
{
    return ocellus::kMaxCameras;
}
