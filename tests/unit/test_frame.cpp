#include "camera/frame.h"

#include <doctest/doctest.h>

#include <thread>
#include <vector>

using namespace ocellus;

TEST_CASE("FramePool hands out zero-copy handles and recycles on the last release")
{
    FramePool pool(2, 8, 4, PixelFormat::Grey8);
    CHECK(pool.free_count() == 2);
    cv::Mat pixels;
    Frame a = pool.acquire(&pixels, 1, 100);
    REQUIRE(a);
    CHECK(a.view().data == pixels.data); // the handle views the pool's memory, no copy
    CHECK(a.sequence() == 1);
    CHECK(a.t_ns() == 100);
    CHECK(pool.free_count() == 1);

    SUBCASE("share keeps the buffer until both handles are gone")
    {
        Frame b = a.share();
        a.reset();
        CHECK(pool.free_count() == 1);
        CHECK(b.view().data == pixels.data);
        b.reset();
        CHECK(pool.free_count() == 2);
    }
    SUBCASE("moving transfers ownership")
    {
        Frame b = std::move(a);
        CHECK_FALSE(a);
        CHECK(b);
        b = Frame();
        CHECK(pool.free_count() == 2);
    }
    SUBCASE("an exhausted pool gives an empty handle and counts it")
    {
        Frame b = pool.acquire(nullptr, 2, 200);
        Frame c = pool.acquire(nullptr, 3, 300);
        CHECK(b);
        CHECK_FALSE(c);
        CHECK(pool.exhausted() == 1);
    }
}

TEST_CASE("Capture::reset releases every frame")
{
    FramePool pool(2, 8, 4, PixelFormat::Grey8);
    Capture cap;
    cap.frames[0] = pool.acquire(nullptr, 0, 0);
    cap.frames[1] = pool.acquire(nullptr, 0, 0);
    cap.cameras = 2;
    CHECK(pool.free_count() == 0);
    cap.reset();
    CHECK(pool.free_count() == 2);
    CHECK(cap.cameras == 0);
}

TEST_CASE("handles released on other threads return their buffers exactly once")
{
    constexpr int kBuffers = 4;
    constexpr int kRounds = 400; // each round starts three threads; ThreadSanitizer needs one race
    FramePool pool(kBuffers, 16, 16, PixelFormat::Grey8);
    for (int round = 0; round < kRounds; ++round) {
        Frame f = pool.acquire(nullptr, static_cast<uint64_t>(round), round);
        REQUIRE(f);
        std::vector<Frame> shares;
        for (int i = 0; i < 3; ++i) {
            shares.push_back(f.share());
        }
        std::vector<std::thread> threads;
        for (Frame& s : shares) {
            threads.emplace_back([frame = std::move(s)]() mutable { frame.reset(); });
        }
        f.reset();
        for (std::thread& t : threads) {
            t.join();
        }
        REQUIRE(pool.free_count() == kBuffers);
    }
}

TEST_CASE("FramePool::acquire_wait times out when full and wakes when a buffer is recycled")
{
    using namespace std::chrono_literals;
    FramePool pool(1, 8, 4, PixelFormat::Grey8);
    Frame held = pool.acquire(nullptr, 0, 0);
    REQUIRE(held);
    CHECK_FALSE(pool.acquire_wait(nullptr, 1, 1, std::chrono::steady_clock::now() + 10ms));
    CHECK(pool.exhausted() == 0);  // waiting is not exhaustion
    CHECK(pool.buffer_data(0) == held.view().data);
    CHECK(pool.buffer_data(1) == nullptr);

    std::thread releaser([&] {
        std::this_thread::sleep_for(20ms);
        held.reset();
    });
    Frame next = pool.acquire_wait(nullptr, 2, 2, std::chrono::steady_clock::time_point::max());
    releaser.join();
    REQUIRE(next);
    CHECK(next.sequence() == 2);
}
