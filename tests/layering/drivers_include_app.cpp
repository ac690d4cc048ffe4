// Compiled as if it were part of drivers/: the app header must not be found.
#include "runtime/queue.h"

int layering_drivers_app_probe()
{
    ocellus::LatestValue<int> q;
    return q.depth();
}
