// Frames released on another thread: next() waits on the pool's condition variable and replay
// never drops a frame for want of a buffer.
#include "camera/replay_camera.h"
#include "helpers.h"

#include <doctest/doctest.h>

#include <chrono>
#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>

using namespace ocellus;
using namespace ocellus::test;

TEST_CASE("a slow consumer thread: no drops, every capture in order")
{
    for (const bool preload : {false, true}) {
        SUBCASE(preload ? "preloaded" : "decoded")
        {
            ReplayOptions o;
            o.input = kRecordings + "/stereo";
            o.buffers = 2;
            o.preload = preload;
            std::string why;
            auto cam = open_replay_camera(o, &why);
            REQUIRE_MESSAGE(cam != nullptr, why);
            const int64_t expected = replay_capture_count(*cam);
            REQUIRE(expected == 20);

            std::mutex mutex;
            std::condition_variable ready;
            std::deque<Capture> queue;
            bool done = false;
            std::vector<uint64_t> sequences;
            std::thread consumer([&] {
                for (;;) {
                    Capture c;
                    {
                        std::unique_lock lock(mutex);
                        ready.wait(lock, [&] { return done || !queue.empty(); });
                        if (queue.empty()) {
                            return;
                        }
                        c = std::move(queue.front());
                        queue.pop_front();
                    }
                    std::this_thread::sleep_for(std::chrono::milliseconds(3)); // "processing"
                    sequences.push_back(c.sequence);
                    // c's frames go back to the pool here, on this thread.
                }
            });
            REQUIRE(cam->start() == 0);
            int rc = 0;
            int timeouts = 0;
            for (;;) {
                Capture c;
                rc = cam->next(c, 1); // short timeouts: some calls find the pool empty
                if (rc == -EAGAIN) {
                    ++timeouts;
                    continue;
                }
                if (rc != 0) {
                    break;
                }
                {
                    std::lock_guard lock(mutex);
                    queue.push_back(std::move(c));
                }
                ready.notify_one();
            }
            {
                std::lock_guard lock(mutex);
                done = true;
            }
            ready.notify_one();
            consumer.join();
            CHECK(rc == -ENODATA);
            REQUIRE(sequences.size() == static_cast<std::size_t>(expected));
            for (std::size_t i = 0; i < sequences.size(); ++i) {
                CHECK(sequences[i] == i);
            }
            const CameraCounters n = cam->counters();
            CHECK(n.drops == 0);
            CHECK(n.captures == static_cast<uint64_t>(expected));
            CHECK(n.timeouts == static_cast<uint64_t>(timeouts));
        }
    }
}
