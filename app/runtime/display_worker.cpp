#include "runtime/display_worker.h"

#include <chrono>

namespace ocellus {

DisplayWorker::DisplayWorker(std::unique_ptr<Display> display, int width, int height, bool synchronous)
    : display_(std::move(display)), synchronous_(synchronous)
{
    for (cv::Mat& b : buffers_) {
        b = cv::Mat::zeros(height, width, CV_8UC4);
    }
}

DisplayWorker::~DisplayWorker()
{
    stop();
}

void DisplayWorker::start()
{
    std::lock_guard lock(mutex_);
    if (synchronous_ || running_) {
        return;
    }
    stopping_ = false;
    running_ = true;
    thread_ = std::thread([this] { run(); });
}

void DisplayWorker::stop()
{
    {
        std::lock_guard lock(mutex_);
        if (!running_) {
            return;
        }
        stopping_ = true;
    }
    wake_.notify_one();
    thread_.join();
    std::lock_guard lock(mutex_);
    running_ = false;
}

cv::Mat& DisplayWorker::acquire()
{
    return buffers_[static_cast<std::size_t>(writing_)];
}

int DisplayWorker::submit()
{
    if (synchronous_ || !running_) {
        {
            std::lock_guard lock(mutex_);
            ++counters_.submitted;
        }
        return show(writing_);
    }
    int rc = 0;
    {
        std::lock_guard lock(mutex_);
        ++counters_.submitted;
        if (queued_ >= 0) {
            ++counters_.dropped;
        }
        queued_ = writing_;
        rc = last_rc_;
        // The next buffer to write: neither the one waiting nor the one on its way to the screen.
        for (int b = 0; b < kBuffers; ++b) {
            if (b != queued_ && b != showing_) {
                writing_ = b;
                break;
            }
        }
    }
    wake_.notify_one();
    return rc;
}

int DisplayWorker::show(int buffer)
{
    const cv::Mat& m = buffers_[static_cast<std::size_t>(buffer)];
    const DisplayImage image {m.data, static_cast<int>(m.step), m.cols, m.rows, DisplayFormat::Xrgb8888};
    const auto t0 = std::chrono::steady_clock::now();
    const int rc = display_->show(image);
    show_ms_.record(ms_since(t0));
    std::lock_guard lock(mutex_);
    last_rc_ = rc;
    if (rc == 0) {
        ++counters_.shown;
    } else {
        ++counters_.errors;
        last_error_ = display_->last_error();
    }
    return rc;
}

void DisplayWorker::run()
{
    std::unique_lock lock(mutex_);
    for (;;) {
        wake_.wait(lock, [&] { return queued_ >= 0 || stopping_; });
        if (queued_ < 0) {
            return; // stopping, nothing left to show
        }
        showing_ = queued_;
        queued_ = -1;
        lock.unlock();
        (void)show(showing_);
        lock.lock();
        showing_ = -1;
    }
}

DisplayWorkerCounters DisplayWorker::counters() const
{
    std::lock_guard lock(mutex_);
    return counters_;
}

std::string DisplayWorker::last_error() const
{
    std::lock_guard lock(mutex_);
    return last_error_;
}

} // namespace ocellus
