#pragma once
// The command exchange of the head over UDP, after the three protocol levels of Batista et al.
// section 2.3: HeadServer is the exchange manager (one UDP socket, datagrams in, replies out to the
// sender), algorithms/head/protocol.h the interpreter (pure parser), and execute_request() the execute
// level that applies a request to the HeadDrives. The socket binds to 127.0.0.1 unless configured
// otherwise (head.bind_address); it is non-blocking and served from the owner's thread by poll(), so
// requests are executed on the same thread that steps the drives (no locks, deterministic in tests).
// Malformed datagrams get an error reply and are counted; so are requests the axes refuse.
// Error convention (app): open() returns 0 or -errno with the reason in last_error().

#include "actuators/head_drives.h"
#include "head/gaze.h"
#include "head/protocol.h"

#include <cstdint>
#include <functional>
#include <string>

namespace ocellus {

struct HeadServerCounters {
    uint64_t datagrams = 0;
    uint64_t malformed = 0; // rejected by the parser
    uint64_t refused = 0; // parsed, but the execute level answered ERR
    uint64_t replies = 0;
    uint64_t send_errors = 0;
    uint64_t truncated = 0; // datagrams longer than the receive buffer
};

class HeadServer {
public:
    HeadServer() = default;
    ~HeadServer();
    HeadServer(const HeadServer&) = delete;
    HeadServer& operator=(const HeadServer&) = delete;

    // port 0 picks a free port (see port()).
    int open(const std::string& bind_address, int port);
    void close();
    int port() const { return port_; }
    int fd() const { return fd_; }

    // Handles every datagram waiting (waits up to timeout_ms for the first). Returns the number handled
    // or -errno. execute gets each parsed request and returns the full reply line.
    using Execute = std::function<std::string(const head::Request&)>;
    int poll(int timeout_ms, const Execute& execute);

    const HeadServerCounters& counters() const { return counters_; }
    const std::string& last_error() const { return last_error_; }

private:
    int fd_ = -1;
    int port_ = 0;
    HeadServerCounters counters_;
    std::string last_error_;
};

// The execute level: applies r to the head and returns the reply ("<seq> OK ..." or "<seq> ERR ...").
// camera gives the dominant camera's intrinsics for GAZE.
std::string execute_request(const head::Request& r, HeadDrives& drives, const head::GazeParams& camera, int64_t now_ns);

} // namespace ocellus
