#include "runtime/signals.h"

#include <atomic>
#include <csignal>
#include <unistd.h>

namespace ocellus {

namespace {
std::atomic<int> g_stop_count {0};
std::atomic<bool> g_internal_stop {false};

extern "C" void on_stop_signal(int signal)
{
    if (g_stop_count.fetch_add(1) >= 1) {
        _exit(128 + signal);
    }
}
} // namespace

void install_stop_signals()
{
    struct sigaction action { };
    action.sa_handler = on_stop_signal;
    sigemptyset(&action.sa_mask);
    action.sa_flags = SA_RESTART;
    sigaction(SIGINT, &action, nullptr);
    sigaction(SIGTERM, &action, nullptr);
    struct sigaction ignore { };
    ignore.sa_handler = SIG_IGN;
    sigemptyset(&ignore.sa_mask);
    sigaction(SIGPIPE, &ignore, nullptr); // a closed client socket is an error return, not a death
}

bool stop_requested()
{
    return g_stop_count.load(std::memory_order_relaxed) > 0 || g_internal_stop.load(std::memory_order_relaxed);
}

void request_stop()
{
    g_internal_stop.store(true);
}

void clear_stop_request()
{
    g_internal_stop.store(false);
    g_stop_count.store(0);
}

} // namespace ocellus
