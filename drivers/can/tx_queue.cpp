#include "can/tx_queue.h"

#include <cerrno>

namespace ocellus::can {

TxQueue::TxQueue(std::size_t capacity) : entries_(capacity == 0 ? 1 : capacity)
{
}

int TxQueue::push(const CanFrame& frame, const TxOptions& options)
{
    if (size_ == entries_.size()) {
        return -ENOBUFS;
    }
    for (Entry& e : entries_) {
        if (!e.used) {
            e.frame = frame;
            e.priority = options.priority == TxOptions::kPriorityFromId ? frame.id : options.priority;
            e.deadline_ns = options.deadline_ns;
            e.sequence = next_sequence_++;
            e.used = true;
            ++size_;
            front_cache_ = SIZE_MAX;
            return 0;
        }
    }
    return -ENOBUFS; // not reached: size_ < capacity means a free entry exists
}

std::size_t TxQueue::expire(int64_t now_ns)
{
    std::size_t dropped = 0;
    for (Entry& e : entries_) {
        if (e.used && e.deadline_ns != 0 && e.deadline_ns < now_ns) {
            e.used = false;
            --size_;
            ++dropped;
        }
    }
    if (dropped != 0) {
        front_cache_ = SIZE_MAX;
    }
    return dropped;
}

std::size_t TxQueue::find_front() const
{
    if (front_cache_ != SIZE_MAX) {
        return front_cache_;
    }
    std::size_t best = SIZE_MAX;
    for (std::size_t i = 0; i < entries_.size(); ++i) {
        const Entry& e = entries_[i];
        if (!e.used) {
            continue;
        }
        if (best == SIZE_MAX || e.priority < entries_[best].priority ||
            (e.priority == entries_[best].priority && e.sequence < entries_[best].sequence)) {
            best = i;
        }
    }
    front_cache_ = best;
    return best;
}

const CanFrame* TxQueue::front() const
{
    const std::size_t i = find_front();
    return i == SIZE_MAX ? nullptr : &entries_[i].frame;
}

void TxQueue::pop_front()
{
    const std::size_t i = find_front();
    if (i != SIZE_MAX) {
        entries_[i].used = false;
        --size_;
        front_cache_ = SIZE_MAX;
    }
}

} // namespace ocellus::can
