#include "runtime/queue.h"
#include "runtime/slow_stage.h"

#include <doctest/doctest.h>

#include <atomic>
#include <thread>
#include <vector>

using namespace ocellus;
using namespace std::chrono_literals;

TEST_CASE("LatestValue keeps the newest value and counts what it replaced")
{
    LatestValue<int> q;
    CHECK(q.publish(1));
    CHECK(q.publish(2));
    CHECK(q.publish(3));
    CHECK(q.dropped() == 2);
    CHECK(q.take(0ms) == 3);
    CHECK_FALSE(q.take(1ms).has_value());
    q.close();
    CHECK_FALSE(q.publish(4));
    CHECK(q.closed());
}

TEST_CASE("LatestValue with backpressure loses nothing")
{
    LatestValue<int> q(Backpressure::Block);
    constexpr int kCount = 5000;
    std::thread producer([&] {
        for (int i = 0; i < kCount; ++i) {
            REQUIRE(q.publish(int(i)));
        }
        q.close();
    });
    int expected = 0;
    while (auto v = q.take(1000ms)) {
        REQUIRE(*v == expected);
        ++expected;
    }
    producer.join();
    CHECK(expected == kCount);
    CHECK(q.dropped() == 0);
}

TEST_CASE("Fifo is lossless, ordered and bounded")
{
    Fifo<int, 4> f;
    for (int i = 0; i < 4; ++i) {
        CHECK(f.try_push(i));
    }
    CHECK_FALSE(f.try_push(99));
    CHECK(f.refused() == 1);
    CHECK_FALSE(f.push_wait(99, std::chrono::steady_clock::now() + 5ms));
    for (int i = 0; i < 4; ++i) {
        CHECK(f.pop_wait(0ms) == i);
    }
    CHECK_FALSE(f.pop_wait(1ms).has_value());

    SUBCASE("across threads")
    {
        Fifo<int, 8> g;
        constexpr int kCount = 10000;
        std::thread producer([&] {
            for (int i = 0; i < kCount; ++i) {
                REQUIRE(g.push_wait(i, std::chrono::steady_clock::now() + 5s));
            }
        });
        for (int i = 0; i < kCount; ++i) {
            auto v = g.pop_wait(5s);
            REQUIRE(v.has_value());
            REQUIRE(*v == i);
        }
        producer.join();
    }
}

TEST_CASE("SlowStage in deterministic mode delivers each result exactly delay frames late")
{
    for (int delay : {0, 1, 2, 5}) {
        CAPTURE(delay);
        SlowStage<int, int> stage(StageMode::Deterministic, delay, [](const int& x) {
            std::this_thread::sleep_for(std::chrono::microseconds(200 * (x % 3)));
            return x * 10;
        });
        stage.start();
        std::vector<std::pair<int64_t, int>> seen;
        constexpr int kFrames = 40;
        constexpr int kEvery = 3;
        for (int64_t frame = 0; frame < kFrames; ++frame) {
            if (frame % kEvery == 0) {
                REQUIRE(stage.submit(frame, static_cast<int>(frame)));
            }
            if (auto r = stage.collect(frame)) {
                seen.emplace_back(frame, *r);
            }
        }
        stage.stop();
        REQUIRE_FALSE(seen.empty());
        for (const auto& [frame, value] : seen) {
            const int64_t submitted = value / 10;
            CHECK(submitted % kEvery == 0);
            CHECK(frame == submitted + delay);
        }
        CHECK(stage.timing().count() >= seen.size());
    }
}

TEST_CASE("SlowStage in live mode skips work while busy and returns the newest result")
{
    std::atomic<int> calls {0};
    SlowStage<int, int> stage(StageMode::Live, 0, [&](const int& x) {
        ++calls;
        std::this_thread::sleep_for(20ms);
        return x;
    });
    stage.start();
    CHECK(stage.submit(0, 1));
    CHECK_FALSE(stage.submit(1, 2)); // the worker is still busy with the first job
    CHECK(stage.skipped() == 1);
    std::optional<int> r;
    for (int i = 0; i < 200 && !r; ++i) {
        std::this_thread::sleep_for(5ms);
        r = stage.collect(i);
    }
    stage.stop();
    CHECK(r == 1);
    CHECK(calls == 1);
}
