#include "camera/frame.h"

#include <cassert>
#include <cstdio>
#include <cstdlib>

namespace ocellus {

FramePool::FramePool(int buffers, int width, int height, PixelFormat format) :
    width_(width),
    height_(height),
    format_(format),
    memory_(static_cast<std::size_t>(buffers)),
    buffers_(static_cast<std::size_t>(buffers))
{
    const int rows = format == PixelFormat::Nv12 ? height * 3 / 2 : height;
    free_.reserve(buffers_.size());
    for (std::size_t i = 0; i < buffers_.size(); ++i) {
        memory_[i].create(rows, width, mat_type(format));
        FrameBuffer& b = buffers_[i];
        b.view.data = memory_[i].data;
        b.view.stride_bytes = static_cast<int>(memory_[i].step[0]);
        b.view.width = width;
        b.view.height = height;
        b.view.format = format;
        b.index = static_cast<uint32_t>(i);
        b.source = this;
        free_.push_back(static_cast<uint32_t>(buffers_.size() - 1 - i));
    }
}

FramePool::~FramePool()
{
    // A handle that outlives its pool would point into freed memory: that is a programming error.
    if (outstanding_.load() != 0) {
        std::fprintf(stderr, "FramePool destroyed with %d frames still held\n", outstanding_.load());
        std::abort();
    }
}

Frame FramePool::acquire(cv::Mat* pixels, uint64_t sequence, int64_t t_ns)
{
    uint32_t index = 0;
    {
        std::lock_guard lock(mutex_);
        if (free_.empty()) {
            exhausted_.fetch_add(1, std::memory_order_relaxed);
            return Frame();
        }
        index = take_free_locked();
    }
    return hand_out(index, pixels, sequence, t_ns);
}

Frame FramePool::acquire_wait(
    cv::Mat* pixels, uint64_t sequence, int64_t t_ns, std::chrono::steady_clock::time_point deadline)
{
    uint32_t index = 0;
    {
        std::unique_lock lock(mutex_);
        const auto has_free = [this] { return !free_.empty(); };
        if (deadline == std::chrono::steady_clock::time_point::max()) {
            recycled_.wait(lock, has_free);
        } else if (!recycled_.wait_until(lock, deadline, has_free)) {
            return Frame();
        }
        index = take_free_locked();
    }
    return hand_out(index, pixels, sequence, t_ns);
}

uint32_t FramePool::take_free_locked()
{
    const uint32_t index = free_.back();
    free_.pop_back();
    return index;
}

Frame FramePool::hand_out(uint32_t index, cv::Mat* pixels, uint64_t sequence, int64_t t_ns)
{
    FrameBuffer& b = buffers_[index];
    b.sequence = sequence;
    b.view.t_ns = t_ns;
    b.refs.store(1, std::memory_order_relaxed);
    outstanding_.fetch_add(1, std::memory_order_relaxed);
    if (pixels != nullptr) {
        *pixels = memory_[index];
    }
    return Frame(&b);
}

const uint8_t* FramePool::buffer_data(int index) const
{
    return index >= 0 && index < size() ? memory_[static_cast<std::size_t>(index)].data : nullptr;
}

int FramePool::free_count() const
{
    std::lock_guard lock(mutex_);
    return static_cast<int>(free_.size());
}

void FramePool::recycle(FrameBuffer& buffer) noexcept
{
    assert(buffer.source == this);
    outstanding_.fetch_sub(1, std::memory_order_relaxed);
    {
        std::lock_guard lock(mutex_);
        free_.push_back(buffer.index); // never reallocates: capacity is the pool size
    }
    recycled_.notify_one();
}

} // namespace ocellus
