// With preload, ReplayCamera::next() and dropping the frames allocate nothing: the steady-state
// frame loop of a replayed pipeline can be proven allocation-free (counted by a global operator new).
#include "alloc_counter.h"
#include "camera/replay_camera.h"
#include "helpers.h"

#include <doctest/doctest.h>

using namespace ocellus;
using namespace ocellus::test;

TEST_CASE("preloaded replay: next() does not allocate")
{
    for (const char* name : {"default", "stereo"}) {
        SUBCASE(name)
        {
            ReplayOptions o;
            o.input = kRecordings + "/" + name;
            o.preload = true;
            o.loop = true;
            o.max_frames = 50; // two and a half passes
            std::string why;
            auto cam = open_replay_camera(o, &why);
            REQUIRE_MESSAGE(cam != nullptr, why);
            REQUIRE(cam->start() == 0);
            Capture c;
            int delivered = 0;
            reset_allocation_count();
            set_allocation_counting(true);
            int rc = 0;
            while ((rc = cam->next(c, 1000)) == 0) {
                ++delivered;
                c.reset();
            }
            set_allocation_counting(false);
            CHECK(rc == -ENODATA);
            CHECK(delivered == 50);
            CHECK(allocation_count() == 0);
        }
    }
}

TEST_CASE("the allocation counter sees the allocations of decoding")
{
    ReplayOptions o;
    o.input = kRecordings + "/default";
    std::string why;
    auto cam = open_replay_camera(o, &why);
    REQUIRE_MESSAGE(cam != nullptr, why);
    REQUIRE(cam->start() == 0);
    Capture c;
    reset_allocation_count();
    set_allocation_counting(true);
    const int rc = cam->next(c, 1000);
    set_allocation_counting(false);
    CHECK(rc == 0);
    CHECK(allocation_count() > 0);
}
