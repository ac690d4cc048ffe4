// Guest test on the real kernel's vcan driver (label vm; run inside the QEMU guest, not by the
// default ctest run). Needs vcan0 up (`ip link add dev vcan0 type vcan && ip link set vcan0 up`)
// and can-utils' candump, cansend and canplayer on PATH; exits 77 (skipped) when vcan0 or the tools
// are missing, 0 when every check passes, 1 otherwise. Checks, with can-utils as independent peers:
//   1. frames Ocellus sends appear in candump's output with the right IDs and data
//   2. frames cansend injects are received, with kernel (SO_TIMESTAMP) receive times
//   3. kernel filters from candump-style filter text pass only matching frames
//   4. a candump -l log replays through Ocellus (LogReplay -> vcan0 -> candump), and a log Ocellus
//      writes replays with canplayer
//   5. with --fd-interface IF (a vcan with MTU 72: `ip link set IF mtu 72`): CAN FD frames both ways
//      with candump and cansend, BRS/ESI flags, classic frames on an FD socket, and the errors for FD
//      on a classic interface and for an FD frame on a socket without FD
//   6. a receiver with a small SO_RCVBUF that does not read while 200 frames arrive: the kernel drops
//      the surplus and SO_RXQ_OVFL reports it, received + dropped = sent
//   7. the simulated drive on another socket of vcan0 completes NMT, SDO, PDO, CiA 402 enable and
//      a profile-position move with the client.
#include "can/candump_log.h"
#include "can/socketcan_bus.h"
#include "canopen/cia402.h"
#include "canopen/sim_drive.h"
#include "canopen/supervisor.h"

#include <sys/socket.h>
#include <system_error>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <net/if.h>
#include <string>
#include <thread>
#include <unistd.h>
#include <vector>

using namespace ocellus;

namespace {

int shell(const std::string& command)
{
    // NOLINTNEXTLINE(concurrency-mt-unsafe): the test runs no other threads
    return std::system(command.c_str());
}

int failures = 0;
std::string figures; // the measured figures, printed in one line at the end

void figure(const std::string& what)
{
    figures += (figures.empty() ? "" : "; ") + what;
}

void check(bool ok, const std::string& what)
{
    std::printf("%s %s\n", ok ? "ok  " : "FAIL", what.c_str());
    if (!ok) {
        ++failures;
    }
}

const char* kIf = "vcan0";

bool have(const char* tool)
{
    return shell((std::string("command -v ") + tool + " >/dev/null 2>&1")) == 0;
}

void sleep_ms(int ms)
{
    std::this_thread::sleep_for(std::chrono::milliseconds(ms));
}

// Receivers (sockets without filters, such as candump's) the kernel lists on an interface.
int receivers(const char* interface = kIf)
{
    int n = 0;
    if (FILE* f = std::fopen("/proc/net/can/rcvlist_all", "r")) {
        char line[256];
        while (std::fgets(line, sizeof line, f) != nullptr) {
            const char* p = line;
            while (*p == ' ') {
                ++p;
            }
            n += std::strncmp(p, interface, std::strlen(interface)) == 0 && p[std::strlen(interface)] == ' ';
        }
        (void)std::fclose(f);
    }
    return n;
}

// Starts candump in the background writing a -L log to a file; returns the file name.
std::string start_candump(const std::string& name, int frames, const char* interface = kIf)
{
    std::string path = "/tmp/ocellus-vcan-" + name + ".log";
    const std::string cmd =
        "timeout 5 candump -L -n " + std::to_string(frames) + " " + interface + " > " + path + " 2>/dev/null &";
    const int before = receivers(interface);
    check(shell(cmd) == 0, "start candump");
    // Frames sent before candump's socket is bound are not in its output: wait until the kernel lists
    // one more receiver on vcan0 (a fixed sleep was too short under emulation on a loaded host).
    bool bound = false;
    for (int i = 0; i < 100 && !(bound = receivers(interface) > before); ++i) {
        sleep_ms(20);
    }
    check(bound, "candump bound to " + std::string(interface) + " (/proc/net/can/rcvlist_all)");
    return path;
}

std::string slurp(const std::string& path)
{
    std::string s;
    if (FILE* f = std::fopen(path.c_str(), "r")) {
        char buf[512];
        std::size_t n;
        while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) {
            s.append(buf, n);
        }
        (void)std::fclose(f);
    }
    return s;
}

can::CanLog wait_log(const std::string& path, std::size_t frames)
{
    can::CanLog log;
    for (int i = 0; i < 50; ++i) {
        log = can::parse_log(slurp(path));
        if (log.records.size() >= frames) {
            break;
        }
        sleep_ms(100);
    }
    return log;
}

bool receive_within(can::CanBus& bus, can::CanFrame& f, int ms)
{
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(ms);
    while (std::chrono::steady_clock::now() < until) {
        if (bus.receive(f) == 0) {
            return true;
        }
        bus.wait(10);
    }
    return false;
}

void test_send_seen_by_candump()
{
    can::SocketCanOptions o;
    o.interface = kIf;
    can::SocketCanBus bus(o);
    const int open_rc = bus.open();
    check(open_rc == 0, "open vcan0 " + bus.last_error());
    const std::string path = start_candump("send", 3);
    can::CanFrame a = can::make_frame(0x123, {0xDE, 0xAD, 0xBE, 0xEF});
    can::CanFrame b = can::make_frame(0x1ABCDE, {1, 2, 3, 4, 5, 6, 7, 8});
    b.extended = true;
    can::CanFrame c = can::make_frame(0x7FF, {});
    for (const can::CanFrame& f : {a, b, c}) {
        std::string line = can::format_log_line(0, kIf, f); // "(0.000000) vcan0 ID#DATA\n"
        line = line.substr(line.find(' ') + 1);
        line.erase(line.find_last_not_of('\n') + 1);
        check(bus.send(f) == 0, "send " + line);
    }
    const can::CanLog log = wait_log(path, 3);
    check(log.records.size() == 3 && log.problems.empty(), "candump printed 3 frames Ocellus parses");
    figure("candump saw " + std::to_string(log.records.size()) + "/3 frames sent");
    if (log.records.size() == 3) {
        check(log.records[0].frame == a && log.records[1].frame == b && log.records[2].frame == c,
            "candump saw the same IDs and data");
        check(log.records[0].interface == kIf, "candump names vcan0");
    }
    check(bus.counters().tx_frames == 3, "tx counter 3");
}

void test_cansend_received()
{
    can::SocketCanOptions o;
    o.interface = kIf;
    can::SocketCanBus bus(o);
    check(bus.open() == 0, "open vcan0");
    const int64_t before = can::realtime_ns();
    check(shell("cansend vcan0 321#CAFE && cansend vcan0 12345678#0102") == 0, "cansend");
    can::CanFrame f;
    const bool first = receive_within(bus, f, 1000);
    check(first && f == can::make_frame(0x321, {0xCA, 0xFE}), "cansend 321#CAFE received");
    check(f.t_ns >= before && f.t_ns < before + 2'000'000'000, "SO_TIMESTAMP receive time is plausible");
    can::CanFrame e = can::make_frame(0x12345678, {1, 2});
    e.extended = true;
    const bool second = receive_within(bus, f, 1000);
    check(second && f == e, "cansend 12345678#0102 received (extended)");
    figure("received " + std::to_string(int(first) + int(second)) + "/2 cansend frames");
}

void test_filters()
{
    can::SocketCanOptions o;
    o.interface = kIf;
    can::CanFilter filter;
    std::string why;
    check(can::parse_filter("180:780", &filter, &why), "parse filter");
    o.filters = {filter};
    can::SocketCanBus bus(o);
    check(bus.open() == 0, "open vcan0 with a filter");
    check(
        shell("cansend vcan0 201#01 && cansend vcan0 185#02 && cansend vcan0 00000185#03 && cansend vcan0 1FF#04") == 0,
        "cansend");
    std::vector<can::CanFrame> got;
    can::CanFrame f;
    while (receive_within(bus, f, 300)) {
        got.push_back(f);
    }
    check(got.size() == 2 && got[0].id == 0x185 && got[1].id == 0x1FF, "filter 180:780 passes 185 and 1FF only");
    figure("filter passed " + std::to_string(got.size()) + "/4");
}

void test_replay()
{
    // candump -l log -> Ocellus LogReplay -> vcan0 -> candump
    const can::CanLog in = can::parse_log("(1700000000.000000) can0 100#11\n"
                                          "(1700000000.010000) can0 101#2222\n"
                                          "(1700000000.020000) can0 20000004#0000000000000000\n"
                                          "(1700000000.030000) can0 102#333333\n");
    can::SocketCanOptions o;
    o.interface = kIf;
    can::SocketCanBus bus(o);
    check(bus.open() == 0, "open vcan0 for replay");
    const std::string path = start_candump("replay", 3);
    can::LogReplay replay(in, bus);
    check(replay.run() == 0 && replay.sent() == 3, "replay sent 3 frames (error frame skipped)");
    const can::CanLog seen = wait_log(path, 3);
    bool same = seen.records.size() == 3;
    for (std::size_t i = 0; same && i < 3; ++i) {
        same = seen.records[i].frame == in.records[i == 2 ? 3 : i].frame;
    }
    check(same, "candump saw the replayed frames");
    if (!same) {
        std::printf("candump -L output:\n%s", slurp(path).c_str());
    }
    if (seen.records.size() == 3) {
        const double gap_ms = static_cast<double>(seen.records[2].t_ns - seen.records[0].t_ns) * 1e-6;
        check(gap_ms > 20 && gap_ms < 200, "original timing kept (" + std::to_string(gap_ms) + " ms for 30 ms)");
        char text[64];
        std::snprintf(text, sizeof text, "replay 3/3 frames, %.1f ms for 30 ms", gap_ms);
        figure(text);
    }

    // A log Ocellus writes -> canplayer -> Ocellus
    const std::string log_path = "/tmp/ocellus-vcan-written.log";
    can::LogWriter w;
    check(w.open(log_path, "vcan0") == 0, "write a log");
    can::CanFrame a = can::make_frame(0x555, {5, 5});
    a.t_ns = 1700000000000000000;
    can::CanFrame b = can::make_frame(0x1234567, {7});
    b.extended = true;
    b.t_ns = 1700000000005000000;
    w.write(a);
    w.write(b);
    w.close();
    can::SocketCanBus rx(o);
    check(rx.open() == 0, "open vcan0 to receive canplayer");
    check(shell(("canplayer -I " + log_path)) == 0, "canplayer accepts the log Ocellus wrote");
    can::CanFrame f;
    check(receive_within(rx, f, 1000) && f == a, "canplayer frame 1 received");
    check(receive_within(rx, f, 1000) && f == b, "canplayer frame 2 received");
}

void test_fd(const char* fd_if)
{
    // FD asked for on the classic vcan0 (MTU 16): refused with the reason. (The message is built after
    // the call: argument evaluation order is unspecified.)
    can::SocketCanOptions classic;
    classic.interface = kIf;
    classic.fd = true;
    can::SocketCanBus refused(classic);
    const int refused_rc = refused.open();
    check(refused_rc == -EOPNOTSUPP && refused.last_error().find("MTU") != std::string::npos,
        "FD on classic vcan0 refused (" + std::to_string(refused_rc) + "): " + refused.last_error());

    can::SocketCanOptions o;
    o.interface = fd_if;
    o.fd = true;
    can::SocketCanBus bus(o);
    const int open_rc = bus.open();
    check(open_rc == 0, std::string("open ") + fd_if + " with FD: " + bus.last_error());
    const std::string path = start_candump("fd", 2, fd_if);
    can::CanFrame big;
    big.id = 0x123;
    big.fd = true;
    big.brs = true;
    big.len = 64;
    for (std::size_t i = 0; i < big.len; ++i) {
        big.data[i] = static_cast<uint8_t>(i * 3 + 1);
    }
    can::CanFrame mid = big;
    mid.id = 0x1234567;
    mid.extended = true;
    mid.brs = false;
    mid.esi = true;
    mid.len = 12;
    const bool sent = bus.send(big) == 0 && bus.send(mid) == 0;
    check(sent, "send FD frames of 64 and 12 bytes " + bus.last_error());
    const can::CanLog log = wait_log(path, 2);
    check(log.records.size() == 2 && log.problems.empty(), "candump printed 2 FD frames Ocellus parses");
    if (log.records.size() == 2) {
        check(log.records[0].frame == big && log.records[1].frame == mid, "candump saw the FD frames and flags");
    }
    figure("FD: candump saw " + std::to_string(log.records.size()) + "/2");

    can::SocketCanBus rx(o);
    check(rx.open() == 0, "open a second FD socket");
    check(shell(std::string("cansend ") + fd_if + " 456##3" + "00112233445566778899AABB && cansend " + fd_if +
              " 789#01") == 0,
        "cansend an FD frame with BRS+ESI and a classic frame");
    can::CanFrame f;
    can::CanFrame want;
    want.id = 0x456;
    want.fd = want.brs = want.esi = true;
    want.len = 12;
    for (std::size_t i = 0; i < 12; ++i) {
        want.data[i] = static_cast<uint8_t>(i * 0x11);
    }
    const bool got_fd = receive_within(rx, f, 1000) && f == want;
    check(got_fd, "FD frame 456##3 received with 12 bytes, BRS and ESI");
    const bool got_classic = receive_within(rx, f, 1000) && f == can::make_frame(0x789, {1}) && !f.fd;
    check(got_classic, "classic frame received on the FD socket");
    figure("FD: received " + std::to_string(int(got_fd) + int(got_classic)) + "/2 cansend frames");

    // An FD frame on a socket opened without FD is refused before the kernel sees it.
    can::SocketCanOptions plain;
    plain.interface = fd_if;
    can::SocketCanBus no_fd(plain);
    const bool no_fd_refused = no_fd.open() == 0 && no_fd.send(big) == -EINVAL;
    check(no_fd_refused, "FD frame on a socket without FD refused: " + no_fd.last_error());
}

void test_receive_overflow()
{
    can::SocketCanOptions ro;
    ro.interface = kIf;
    ro.receive_buffer_bytes = 4096; // the kernel doubles it; a few frames fit
    can::SocketCanBus rx(ro);
    can::SocketCanOptions to;
    to.interface = kIf;
    to.tx_queue_frames = 256;
    can::SocketCanBus tx(to);
    const int rx_rc = rx.open();
    const int tx_rc = tx.open();
    check(rx_rc == 0 && tx_rc == 0, "open a small-buffer receiver and a sender " + rx.last_error() + tx.last_error());
    constexpr int kFrames = 200;
    int refused = 0;
    for (int i = 0; i < kFrames; ++i) {
        refused += tx.send(can::make_frame(0x300, {static_cast<uint8_t>(i)})) != 0;
    }
    for (int i = 0; i < 1000 && tx.tx_pending() > 0; ++i) {
        (void)tx.flush();
        sleep_ms(1);
    }
    check(refused == 0 && tx.tx_pending() == 0 && tx.counters().tx_frames == kFrames,
        "200 frames sent (" + std::to_string(tx.counters().tx_frames) + " written, " + std::to_string(refused) +
            " refused)");
    sleep_ms(100);
    uint64_t received = 0;
    can::CanFrame f;
    while (receive_within(rx, f, 200)) {
        ++received;
    }
    // The drop count rides on the next queued frame: one more after the receiver drained.
    check(tx.send(can::make_frame(0x301, {1})) == 0, "send one frame after the drain");
    const bool last = receive_within(rx, f, 1000) && f.id == 0x301;
    received += last ? 1 : 0;
    const uint64_t dropped = rx.counters().rx_drops;
    check(last && dropped > 0 && received + dropped == kFrames + 1,
        "receive overflow counted: " + std::to_string(received) + " received + " + std::to_string(dropped) +
            " dropped (SO_RXQ_OVFL) of " + std::to_string(kFrames + 1));
    figure("overflow: " + std::to_string(received) + " received + " + std::to_string(dropped) + " dropped of " +
        std::to_string(kFrames + 1));
}

void test_drive_over_vcan()
{
    using namespace canopen;
    can::SocketCanOptions o;
    o.interface = kIf;
    can::SocketCanBus master_bus(o), drive_bus(o);
    check(master_bus.open() == 0 && drive_bus.open() == 0, "open two sockets for master and drive");
    SimulatedDrive sim(drive_bus);
    Cia402Drive drive(master_bus, DriveOptions {});
    CanopenMaster master(master_bus);
    master.add(drive);
    auto run_until = [&](const std::function<bool()>& done, int max_ms) {
        for (int i = 0; i < max_ms; ++i) {
            const int64_t now = can::monotonic_ns();
            sim.step(now);
            master.step(now);
            if (done()) {
                return true;
            }
            sleep_ms(1);
        }
        return false;
    };
    drive.configure(can::monotonic_ns());
    check(run_until([&] { return drive.configured() || drive.config_failed(); }, 5000) && drive.configured(),
        "NMT + SDO configuration over vcan0 " + drive.last_error());
    check(run_until([&] { return drive.nmt_state() == NmtState::Operational; }, 1000), "heartbeat says operational");
    check(drive.counters().sdo_transfers >= 20, "SDO transfers: " + std::to_string(drive.counters().sdo_transfers));
    drive.enable();
    check(run_until([&] { return drive.state() == DriveState::OperationEnabled; }, 2000), "CiA 402 enable via PDO");
    check(drive.move_to(0.5) == 0, "move_to(0.5 rad)");
    const auto t0 = std::chrono::steady_clock::now();
    check(run_until([&] { return !drive.moving_to_target() && drive.target_reached(); }, 10000),
        "profile-position move completed");
    const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    char text[96];
    std::snprintf(text, sizeof text, "drive: %llu SDO transfers, move to 0.5 rad in %.2f s (position %.4f rad)",
        static_cast<unsigned long long>(drive.counters().sdo_transfers), took, drive.position());
    figure(text);
    check(std::abs(drive.position() - 0.5) < 0.01,
        "position " + std::to_string(drive.position()) + " rad after " + std::to_string(took) + " s");
    check(drive.counters().tpdo > 0 && sim.counters().rpdo > 0, "PDOs both ways");
    std::printf("counters: %s\n", can::format_counters(master_bus.counters()).c_str());
}

} // namespace

int main(int argc, char** argv)
{
    const char* fd_if = nullptr;
    for (int i = 1; i < argc; ++i) {
        if (std::strcmp(argv[i], "--fd-interface") == 0 && i + 1 < argc) {
            fd_if = argv[++i];
        } else {
            std::fprintf(
                stderr, "test_can_vcan: unknown or incomplete argument '%s' (want --fd-interface IF)\n", argv[i]);
            return 2;
        }
    }
    if (if_nametoindex(kIf) == 0) {
        std::printf("skipped: no %s (ip link add dev vcan0 type vcan && ip link set vcan0 up)\n", kIf);
        return 77;
    }
    const int s = socket(PF_CAN, SOCK_RAW, 1);
    if (s < 0) {
        std::printf(
            "skipped: no PF_CAN raw sockets (%s)\n", std::error_code(errno, std::generic_category()).message().c_str());
        return 77;
    }
    close(s);
    for (const char* tool : {"candump", "cansend", "canplayer", "timeout"}) {
        if (!have(tool)) {
            std::printf("skipped: %s not on PATH\n", tool);
            return 77;
        }
    }
    test_send_seen_by_candump();
    test_cansend_received();
    test_filters();
    test_replay();
    if (fd_if != nullptr) {
        if (if_nametoindex(fd_if) == 0) {
            check(false, std::string("--fd-interface ") + fd_if + ": no such interface");
        } else {
            test_fd(fd_if);
        }
    }
    test_receive_overflow();
    test_drive_over_vcan();
    std::printf("figures: %s\n", figures.c_str());
    std::printf("%s: %d failure(s)\n", failures == 0 ? "PASS" : "FAIL", failures);
    return failures == 0 ? 0 : 1;
}
