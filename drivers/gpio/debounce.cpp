#include "gpio/debounce.h"

namespace ocellus {

void Debouncer::reset(bool physical_level, int64_t debounce_ns, DebounceMode mode)
{
    debounce_ns_ = debounce_ns < 0 ? 0 : debounce_ns;
    mode_ = mode;
    accepted_ = physical_level;
    raw_ = physical_level;
    raw_since_ns_ = 0;
    lockout_until_ns_ = std::numeric_limits<int64_t>::min();
    window_edges_ = 0;
    bounces_ = 0;
}

int64_t Debouncer::deadline_ns() const
{
    if (window_edges_ == 0) {
        return kNever;
    }
    return mode_ == DebounceMode::Stable ? raw_since_ns_ + debounce_ns_ : lockout_until_ns_;
}

bool Debouncer::settle(int64_t now_ns, AcceptedChange& out)
{
    const int64_t deadline = deadline_ns();
    if (deadline == kNever || now_ns < deadline) {
        return false;
    }
    const uint32_t edges = window_edges_;
    window_edges_ = 0;
    if (raw_ == accepted_) {
        bounces_ += edges;
        return false;
    }
    bounces_ += edges - 1;
    accepted_ = raw_;
    out = {raw_, raw_since_ns_};
    if (mode_ == DebounceMode::Leading) {
        lockout_until_ns_ = deadline + debounce_ns_;
    }
    return true;
}

int Debouncer::edge(int64_t t_ns, bool physical_level, std::array<AcceptedChange, 2>& out, bool* lost)
{
    *lost = false;
    int n = 0;
    if (settle(t_ns, out[0])) {
        n = 1;
    }
    if (physical_level == raw_) {
        *lost = true;
        return n;
    }
    raw_ = physical_level;
    raw_since_ns_ = t_ns;
    if (mode_ == DebounceMode::Leading && window_edges_ == 0 && t_ns >= lockout_until_ns_) {
        // Outside a lockout the pin was at the accepted level, so this is a change: accept it now.
        accepted_ = raw_;
        lockout_until_ns_ = t_ns + debounce_ns_;
        out[n++] = {raw_, t_ns};
        return n;
    }
    ++window_edges_;
    return n;
}

} // namespace ocellus
