// The in-process bus: the kernel's loopback semantics, filters, FD, receive overflow, bus-off and
// the transmit queue's priority and deadlines, and concurrent use from threads.
#include "can/error_frame.h"
#include "can/virtual_can.h"

#include <doctest/doctest.h>

#include <atomic>
#include <cerrno>
#include <thread>
#include <vector>

using namespace ocellus::can;

namespace {

std::vector<CanFrame> drain(CanBus& bus)
{
    std::vector<CanFrame> out;
    CanFrame f;
    while (bus.receive(f) == 0) {
        out.push_back(f);
    }
    return out;
}

} // namespace

TEST_CASE("loopback semantics")
{
    VirtualCanHub hub("vcan0");
    VirtualCanOptions own;
    own.receive_own = true;
    VirtualCanOptions no_loopback;
    no_loopback.loopback = false;
    VirtualCanBus a(hub), b(hub), c(hub, own), d(hub, no_loopback);

    REQUIRE(a.send(make_frame(0x123, {1, 2})) == 0);
    CHECK(drain(a).empty()); // no recv-own-msgs
    const auto at_b = drain(b);
    REQUIRE(at_b.size() == 1);
    CHECK(at_b[0] == make_frame(0x123, {1, 2}));
    CHECK(at_b[0].t_ns > 0);
    CHECK(drain(c).size() == 1);
    CHECK(drain(d).size() == 1);

    REQUIRE(c.send(make_frame(0x200, {})) == 0);
    CHECK(drain(c).size() == 1); // recv-own-msgs
    CHECK(drain(a).size() == 1);
    CHECK(drain(b).size() == 1);

    REQUIRE(d.send(make_frame(0x300, {})) == 0); // loopback off: nobody local sees it
    CHECK(drain(a).empty());
    CHECK(drain(b).empty());
    CHECK(hub.frames_on_wire() == 3);
    CHECK(a.counters().tx_frames == 1);
    CHECK(b.counters().rx_frames == 2);
}

TEST_CASE("filters, FD and error masks")
{
    VirtualCanHub hub;
    VirtualCanOptions filtered;
    CanFilter f;
    std::string why;
    REQUIRE(parse_filter("180:780", &f, &why)); // TPDO1 of every node
    filtered.filters = {f};
    filtered.error_mask = 0;
    VirtualCanOptions fd;
    fd.fd = true;
    fd.deliver_error_frames = true;
    VirtualCanBus tx(hub, fd), rx_filtered(hub, filtered), rx_classic(hub), rx_fd(hub, fd);

    CanFrame fd_frame = make_frame(0x185, {});
    fd_frame.fd = true;
    fd_frame.brs = true;
    fd_frame.len = 12;
    fd_frame.data[11] = 0xAB;
    REQUIRE(tx.send(make_frame(0x185, {5})) == 0);
    REQUIRE(tx.send(make_frame(0x205, {5})) == 0);
    REQUIRE(tx.send(fd_frame) == 0);

    CHECK(drain(rx_filtered).size() == 1); // the FD frame is not for a classic endpoint
    CHECK(drain(rx_classic).size() == 2);
    const auto at_fd = drain(rx_fd);
    REQUIRE(at_fd.size() == 3);
    CHECK(at_fd[2] == fd_frame);
    CHECK(rx_classic.send(fd_frame) == -EINVAL);
    CHECK(rx_classic.last_error().find("FD") != std::string::npos);

    hub.inject_error(make_ack_error_frame());
    const auto errors = drain(rx_fd);
    REQUIRE(errors.size() == 1);
    CHECK(errors[0].error);
    CHECK(rx_fd.counters().ack_errors == 1);
    CHECK(drain(rx_classic).empty()); // counted, not handed out
    CHECK(rx_classic.counters().ack_errors == 1);
    CHECK(drain(rx_filtered).empty());
    CHECK(rx_filtered.counters().error_frames == 0); // error mask 0
}

TEST_CASE("a full receive queue drops and counts")
{
    VirtualCanHub hub;
    VirtualCanOptions small;
    small.rx_queue_frames = 4;
    VirtualCanBus tx(hub), rx(hub, small);
    for (uint8_t i = 0; i < 10; ++i) {
        REQUIRE(tx.send(make_frame(0x100, {i})) == 0);
    }
    CHECK(rx.wait(0) == 0);
    const auto got = drain(rx);
    REQUIRE(got.size() == 4);
    CHECK(got[3].data[0] == 3);
    CHECK(rx.counters().rx_drops == 6);
    CHECK(rx.wait(0) == -ETIMEDOUT);
}

TEST_CASE("bus-off stops transmission until the controller restarts")
{
    VirtualCanHub hub;
    VirtualCanBus tx(hub), rx(hub);
    REQUIRE(tx.send(make_frame(0x10, {1})) == 0);
    hub.go_bus_off();
    CanFrame f;
    CHECK(tx.receive(f) == -EAGAIN); // decodes the error frame
    CHECK(tx.bus_state() == BusState::BusOff);
    CHECK(tx.send(make_frame(0x20, {2})) == -ENETDOWN);
    TxOptions soon;
    soon.deadline_ns = monotonic_ns() + 20000000; // 20 ms: expires while the bus is off
    CHECK(tx.send(make_frame(0x30, {3}), soon) == -ENETDOWN);
    CHECK(tx.tx_pending() == 2);
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    hub.restart();
    CHECK(tx.receive(f) == -EAGAIN); // restart decoded: the queue goes out
    CHECK(tx.bus_state() == BusState::Active);
    CHECK(tx.tx_pending() == 0);
    const auto got = drain(rx);
    REQUIRE(got.size() == 2);
    CHECK(got[1].data[0] == 2);
    const CanCounters c = tx.counters();
    CHECK(c.bus_off == 1);
    CHECK(c.restarts == 1);
    CHECK(c.tx_expired == 1);
    CHECK(c.tx_frames == 2);
}

TEST_CASE("queued frames leave in priority order; expired ones are dropped")
{
    VirtualCanHub hub;
    VirtualCanOptions small;
    small.tx_queue_frames = 4;
    VirtualCanBus tx(hub, small), rx(hub);
    hub.hold_transmissions(true);
    TxOptions urgent;
    urgent.priority = 0;
    TxOptions stale;
    stale.deadline_ns = monotonic_ns() + 20000000;
    CHECK(tx.send(make_frame(0x600, {1})) == 0);
    CHECK(tx.send(make_frame(0x080, {2})) == 0);
    CHECK(tx.send(make_frame(0x700, {3}), urgent) == 0);
    CHECK(tx.send(make_frame(0x050, {4}), stale) == 0);
    CHECK(tx.send(make_frame(0x001, {5})) == -ENOBUFS);
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    hub.hold_transmissions(false);
    CHECK(tx.flush() == 0);
    const auto got = drain(rx);
    REQUIRE(got.size() == 3);
    CHECK(got[0].id == 0x700);
    CHECK(got[1].id == 0x080);
    CHECK(got[2].id == 0x600);
    CHECK(tx.counters().tx_expired == 1);
    CHECK(tx.counters().tx_overflow == 1);
}

TEST_CASE("endpoints on threads")
{
    VirtualCanHub hub;
    VirtualCanOptions big;
    big.rx_queue_frames = 4096;
    big.tx_queue_frames = 16;
    constexpr int kFramesPerSender = 500;
    VirtualCanBus rx(hub, big);
    std::atomic<int> received {0};
    std::atomic<int> send_failures {0};
    std::thread reader([&] {
        CanFrame f;
        while (received.load() < 2 * kFramesPerSender) {
            if (rx.wait(1000) != 0) {
                break;
            }
            while (rx.receive(f) == 0) {
                ++received;
            }
        }
    });
    auto sender = [&](uint32_t id) {
        VirtualCanBus tx(hub, big);
        for (int i = 0; i < kFramesPerSender; ++i) {
            if (tx.send(make_frame(id, {static_cast<uint8_t>(i)})) != 0) {
                ++send_failures;
            }
        }
    };
    std::thread s1(sender, 0x101), s2(sender, 0x202);
    s1.join();
    s2.join();
    reader.join();
    CHECK(received.load() == 2 * kFramesPerSender);
    CHECK(rx.counters().rx_drops == 0);
    CHECK(send_failures.load() == 0);
}
