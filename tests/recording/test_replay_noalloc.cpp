// With preload, ReplayCamera::next() and dropping the frames allocate nothing: the steady-state
// frame loop of a replayed pipeline can be proven allocation-free (counted by a global operator new).
#include "camera/replay_camera.h"
#include "helpers.h"

#include <doctest/doctest.h>

#include <atomic>
#include <cstdlib>
#include <new>

namespace {
std::atomic<bool> g_counting {false};
std::atomic<long> g_allocations {0};
} // namespace

void* operator new(std::size_t size)
{
    if (g_counting.load(std::memory_order_relaxed)) {
        g_allocations.fetch_add(1, std::memory_order_relaxed);
    }
    if (void* p = std::malloc(size == 0 ? 1 : size)) {
        return p;
    }
    throw std::bad_alloc();
}
void* operator new[](std::size_t size)
{
    return operator new(size);
}
void* operator new(std::size_t size, const std::nothrow_t&) noexcept
{
    if (g_counting.load(std::memory_order_relaxed)) {
        g_allocations.fetch_add(1, std::memory_order_relaxed);
    }
    return std::malloc(size == 0 ? 1 : size);
}
void* operator new[](std::size_t size, const std::nothrow_t& tag) noexcept
{
    return operator new(size, tag);
}
void operator delete(void* p, const std::nothrow_t&) noexcept
{
    std::free(p);
}
void operator delete[](void* p, const std::nothrow_t&) noexcept
{
    std::free(p);
}
void operator delete(void* p) noexcept
{
    std::free(p);
}
void operator delete(void* p, std::size_t) noexcept
{
    std::free(p);
}
void operator delete[](void* p) noexcept
{
    std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept
{
    std::free(p);
}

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
            g_allocations = 0;
            g_counting = true;
            int rc = 0;
            while ((rc = cam->next(c, 1000)) == 0) {
                ++delivered;
                c.reset();
            }
            g_counting = false;
            CHECK(rc == -ENODATA);
            CHECK(delivered == 50);
            CHECK(g_allocations.load() == 0);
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
    g_allocations = 0;
    g_counting = true;
    const int rc = cam->next(c, 1000);
    g_counting = false;
    CHECK(rc == 0);
    CHECK(g_allocations.load() > 0);
}
