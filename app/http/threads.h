#pragma once
// Thread priority of the operator surface: its threads yield the CPU to the frame path.

#include <sys/resource.h>
#include <sys/syscall.h>

#include <unistd.h>

namespace ocellus {

// Nice increment of every operator-surface thread (server workers, listener, encoder, recorder).
inline constexpr int kSurfaceNice = 10;

// Raises the calling thread's nice value (Linux: setpriority on a thread id affects that thread only).
// Lowering priority needs no privilege; a failure leaves the thread as it was.
inline void lower_this_thread_priority()
{
    const auto tid = static_cast<id_t>(::syscall(SYS_gettid));
    (void)::setpriority(PRIO_PROCESS, tid, ::getpriority(PRIO_PROCESS, tid) + kSurfaceNice);
}

} // namespace ocellus
