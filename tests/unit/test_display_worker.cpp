// DisplayWorker: live, the frame thread's submit() returns at once while a slow display (a page flip
// waiting for the vertical blank) shows the newest frame on the worker's thread; older waiting frames are
// dropped and counted; nothing is allocated per frame; a failing display is reported on the next
// submit(); in replay every frame is shown in order on the caller's thread.

#include "alloc_counter.h"
#include "runtime/display_worker.h"

#include <doctest/doctest.h>

#include <cerrno>
#include <chrono>
#include <mutex>
#include <thread>
#include <vector>

using namespace ocellus;

namespace {

constexpr int kWidth = 64;
constexpr int kHeight = 48;

// Records the first pixel of every frame shown and the thread that showed it; each show() takes
// `show_ms` (the vertical-blank wait of a real flip).
class SlowDisplay final : public Display {
public:
    explicit SlowDisplay(int show_ms, int fail_from = -1) : show_ms_(show_ms), fail_from_(fail_from)
    {
        info_.name = "slow test display";
        info_.width = kWidth;
        info_.height = kHeight;
        info_.refresh_hz = 60;
        shown_.reserve(1000);
    }
    DisplayState state() const override { return DisplayState::Configured; }
    const DisplayInfo& info() const override { return info_; }
    int show(const DisplayImage& image) override
    {
        std::this_thread::sleep_for(std::chrono::milliseconds(show_ms_));
        std::lock_guard lock(mutex_);
        const int n = calls_++;
        if (fail_from_ >= 0 && n >= fail_from_) {
            error_ = "scan-out failed";
            return -EIO;
        }
        shown_.push_back(image.data[0]);
        threads_.push_back(std::this_thread::get_id());
        return 0;
    }
    void close() override { }
    DisplayCounters counters() const override { return {}; }
    const std::string& last_error() const override { return error_; }

    std::vector<int> shown() const
    {
        std::lock_guard lock(mutex_);
        return shown_;
    }
    std::vector<std::thread::id> threads() const
    {
        std::lock_guard lock(mutex_);
        return threads_;
    }

private:
    DisplayInfo info_;
    const int show_ms_;
    const int fail_from_;
    mutable std::mutex mutex_;
    int calls_ = 0;
    std::vector<int> shown_;
    std::vector<std::thread::id> threads_;
    std::string error_;
};

} // namespace

TEST_CASE("live: submit() does not wait for the display, which shows the newest frame")
{
    auto display = std::make_unique<SlowDisplay>(20);
    SlowDisplay* d = display.get();
    DisplayWorker worker(std::move(display), kWidth, kHeight, false);
    worker.start();
    constexpr int kFrames = 40;
    double slowest_ms = 0;
    for (int i = 1; i <= kFrames; ++i) {
        cv::Mat& buffer = worker.acquire();
        REQUIRE(buffer.size() == cv::Size(kWidth, kHeight));
        REQUIRE(buffer.type() == CV_8UC4);
        const auto t0 = std::chrono::steady_clock::now();
        buffer.setTo(cv::Scalar::all(i));
        test::set_thread_allocation_counting(i > 2); // submit() alone
        const int rc = worker.submit();
        test::set_thread_allocation_counting(false);
        CHECK(rc == 0);
        slowest_ms = std::max(slowest_ms,
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    worker.stop();
    CHECK(test::allocation_count() == 0);
    MESSAGE("slowest fill + submit: " << slowest_ms << " ms (each show takes 20 ms)");
    CHECK(slowest_ms < 15.0);
    const DisplayWorkerCounters c = worker.counters();
    CHECK(c.submitted == kFrames);
    CHECK(c.shown + c.dropped == kFrames);
    CHECK(c.dropped > kFrames / 2); // 2 ms frames on a 20 ms display
    const std::vector<int> shown = d->shown();
    REQUIRE(!shown.empty());
    CHECK(shown.back() == kFrames); // stop() shows the newest frame before it returns
    for (std::size_t i = 1; i < shown.size(); ++i) {
        CHECK(shown[i] > shown[i - 1]); // never an older frame after a newer one
    }
    for (const std::thread::id& t : d->threads()) {
        CHECK(t != std::this_thread::get_id());
    }
    CHECK(worker.show_ms().count() == c.shown);
}

TEST_CASE("replay: every frame is shown in order on the caller's thread")
{
    auto display = std::make_unique<SlowDisplay>(1);
    SlowDisplay* d = display.get();
    DisplayWorker worker(std::move(display), kWidth, kHeight, true);
    worker.start();
    for (int i = 1; i <= 10; ++i) {
        worker.acquire().setTo(cv::Scalar::all(i));
        CHECK(worker.submit() == 0);
        CHECK(worker.counters().shown == static_cast<uint64_t>(i));
    }
    worker.stop();
    CHECK(d->shown() == std::vector<int> {1, 2, 3, 4, 5, 6, 7, 8, 9, 10});
    for (const std::thread::id& t : d->threads()) {
        CHECK(t == std::this_thread::get_id());
    }
    CHECK(worker.counters().dropped == 0);
}

TEST_CASE("a failing display is reported by the next submit() and counted")
{
    DisplayWorker worker(std::make_unique<SlowDisplay>(1, 2), kWidth, kHeight, false);
    worker.start();
    int failures = 0;
    for (int i = 0; i < 20 && failures == 0; ++i) {
        worker.acquire().setTo(cv::Scalar::all(i));
        failures += worker.submit() == -EIO ? 1 : 0;
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    worker.stop();
    CHECK(failures == 1);
    CHECK(worker.counters().errors >= 1);
    CHECK(worker.last_error() == "scan-out failed");

    // Synchronous: the error of this very frame.
    DisplayWorker sync(std::make_unique<SlowDisplay>(0, 0), kWidth, kHeight, true);
    CHECK(sync.submit() == -EIO);
    CHECK(sync.counters().errors == 1);
}
