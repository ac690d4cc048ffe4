// The head's UDP command server on localhost against a head on simulated drives: a round trip of
// every verb, malformed and refused requests with their replies and counters, e-stop and reset.
#include "head/head_server.h"
#include "head_rig.h"

#include <sys/socket.h>

#include <arpa/inet.h>
#include <cmath>
#include <netinet/in.h>
#include <poll.h>
#include <string>
#include <unistd.h>

using namespace head_rig;

namespace {

struct Client {
    int fd = -1;
    sockaddr_in to {};
    explicit Client(int port)
    {
        fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
        REQUIRE(fd >= 0);
        to.sin_family = AF_INET;
        to.sin_port = htons(static_cast<uint16_t>(port));
        to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    }
    ~Client() { ::close(fd); }
    void send(const std::string& s)
    {
        REQUIRE(::sendto(fd, s.data(), s.size(), 0, reinterpret_cast<const sockaddr*>(&to), sizeof to) ==
            static_cast<ssize_t>(s.size()));
    }
    std::string receive()
    {
        pollfd p {fd, POLLIN, 0};
        if (::poll(&p, 1, 2000) != 1) {
            return "(no reply)";
        }
        char buf[2048];
        const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
        return n > 0 ? std::string(buf, static_cast<std::size_t>(n)) : "(error)";
    }
};

struct Fixture {
    Rig rig;
    HeadServer server;
    GazeParams camera;
    explicit Fixture(const HeadDrivesOptions& o = four_joints()) : rig(o)
    {
        REQUIRE_MESSAGE(server.open("127.0.0.1", 0) == 0, server.last_error());
        REQUIRE(server.port() > 0);
    }
    // Sends a request, serves it on this thread, returns the reply.
    std::string ask(Client& c, const std::string& request)
    {
        c.send(request);
        const int n =
            server.poll(2000, [&](const Request& r) { return execute_request(r, rig.head, camera, rig.t_ns); });
        REQUIRE(n == 1);
        return c.receive();
    }
};

} // namespace

TEST_CASE("UDP round trip: homing, moves, status, gaze and fixation")
{
    Fixture f;
    Client c(f.server.port());
    std::string reply = f.ask(c, "1 MOVE neck_pan 10");
    CHECK(reply == "1 ERR not-homed neck_pan: not homed\n");
    REQUIRE(f.rig.run_until([&] { return f.rig.head.homed(); }, 5000));
    reply = f.ask(c, "2 MOVE neck_pan 20 neck_tilt -5");
    CHECK(reply.rfind("2 OK duration=", 0) == 0);
    f.rig.run(600);
    reply = f.ask(c, "3 STATUS neck_pan");
    CHECK(reply.rfind("3 OK homed=1 tripped=0 neck_pan=", 0) == 0);
    const double pan_deg = std::stod(reply.substr(reply.find("neck_pan=") + 9));
    CHECK(pan_deg == doctest::Approx(20.0).epsilon(1e-3));
    CHECK(reply.find(":hold") != std::string::npos);
    CHECK(f.rig.head.sim_true_position(Axis::NeckPan) == doctest::Approx(20 * M_PI / 180).epsilon(1e-3));

    CHECK(f.ask(c, "4 MOVEV left_pan 10") == "4 OK\n");
    f.rig.run(200);
    CHECK(f.ask(c, "5 STOP") == "5 OK\n");
    f.rig.run(200);
    CHECK(f.rig.head.motion().axis(Axis::LeftPan).mode() == AxisMode::Hold);

    // GAZE: centre pixel (cx - fx, cy), left of centre -> pan left by atan(1) = 45 deg from 20 deg.
    CHECK(f.ask(c, "6 GAZE -180 240") == "6 OK\n");
    f.rig.run(700);
    CHECK(f.rig.head.sim_true_position(Axis::NeckPan) == doctest::Approx(65 * M_PI / 180).epsilon(2e-3));

    CHECK(f.ask(c, "7 FIXATE 1.0 0.3 0.4") == "7 OK\n");
    f.rig.run(800);
    const HeadPoses h = forward_kinematics(f.rig.head.motion().model().geometry, f.rig.head.positions());
    const Eigen::Vector3d pl = to_camera(h.left, {1.0, 0.3, 0.4});
    CHECK(std::abs(pl.x() / pl.z()) < 2e-3);
    CHECK(std::abs(pl.y() / pl.z()) < 2e-3);
    CHECK(f.ask(c, "8 FIXATE 0.08 0 0.14").rfind("8 ERR unreachable", 0) == 0);
    CHECK(f.ask(c, "9 HOME left_pan") == "9 OK homing\n");
    CHECK(f.server.counters().malformed == 0);
    CHECK(f.server.counters().refused == 2);
}

TEST_CASE("malformed and refused requests get error replies and are counted")
{
    Fixture f;
    Client c(f.server.port());
    REQUIRE(f.rig.run_until([&] { return f.rig.head.homed(); }, 5000));
    CHECK(f.ask(c, "hello").rfind("- ERR bad-seq", 0) == 0);
    CHECK(f.ask(c, "10 JUMP").rfind("10 ERR unknown-verb", 0) == 0);
    CHECK(f.ask(c, "11 MOVE neck_pan abc").rfind("11 ERR bad-number", 0) == 0);
    CHECK(f.ask(c, std::string(600, '7')).rfind("- ERR too-long", 0) == 0);
    CHECK(f.ask(c, "12 MOVE neck_tilt 50") == "12 ERR out-of-range neck_tilt: outside the soft limits\n");
    CHECK(f.ask(c, "13 MOVE neck_swing 1") == "13 ERR no-joint neck_swing: no such joint on this head\n");
    CHECK(f.ask(c, "14 STATUS baseline").rfind("14 ERR no-joint", 0) == 0);
    const HeadServerCounters& k = f.server.counters();
    CHECK(k.datagrams == 7);
    CHECK(k.malformed == 4);
    CHECK(k.refused == 3);
    CHECK(k.replies == 7);
    CHECK(k.truncated == 1);
}

TEST_CASE("e-stop over the protocol: moves refused until release and RESET")
{
    Fixture f;
    Client c(f.server.port());
    REQUIRE(f.rig.run_until([&] { return f.rig.head.homed(); }, 5000));
    f.rig.head.press_estop(f.rig.t_ns);
    f.rig.run(50);
    CHECK(f.ask(c, "1 STATUS").find("tripped=1") != std::string::npos);
    CHECK(f.ask(c, "2 MOVE neck_pan 5") == "2 ERR faulted neck_pan: axis in fault\n");
    CHECK(f.ask(c, "3 RESET").rfind("3 ERR busy", 0) == 0);
    f.rig.head.release_estop(f.rig.t_ns);
    f.rig.run(5);
    CHECK(f.ask(c, "4 RESET") == "4 OK\n");
    f.rig.run(100);
    CHECK(f.ask(c, "5 MOVE neck_pan 5").rfind("5 OK", 0) == 0);
}

TEST_CASE("HOME over the protocol brings a lens back to its centred position")
{
    HeadDrivesOptions o = four_joints("left_oca:0,80,40,400,1000");
    o.motion.model.geometry.left_oca_centred_m = 0.023;
    Fixture f(o);
    Client c(f.server.port());
    const auto lens_at = [&](double m) { // homing from 60 mm searches at a slow speed: about 7 s
        return f.rig.run_until(
            [&] {
                return f.rig.head.motion().axis(Axis::LeftOca).settled(1e-4) &&
                    std::abs(f.rig.head.sim_true_position(Axis::LeftOca) - m) < 1e-4;
            },
            10000);
    };
    REQUIRE(f.rig.run_until([&] { return f.rig.head.homed(); }, 5000));
    CHECK(lens_at(0.023)); // after homing at start
    CHECK(f.ask(c, "1 MOVE left_oca 60").rfind("1 OK", 0) == 0); // mm
    CHECK(lens_at(0.060));
    CHECK(f.ask(c, "2 HOME left_oca") == "2 OK homing\n");
    CHECK(lens_at(0.023));
    CHECK(f.ask(c, "3 MOVE left_oca 5").rfind("3 OK", 0) == 0);
    CHECK(lens_at(0.005));
    CHECK(f.ask(c, "4 HOME") == "4 OK homing\n");
    CHECK(lens_at(0.023));
    CHECK(f.ask(c, "5 STATUS left_oca").find("left_oca=23.0") != std::string::npos);
}

TEST_CASE("open() names a bad address and binds to loopback by default")
{
    HeadServer s;
    CHECK(s.open("localhost", 0) == -EINVAL);
    CHECK(s.last_error().find("head.bind_address") != std::string::npos);
    CHECK(s.open("127.0.0.1", 70000) == -EINVAL);
    REQUIRE(s.open("127.0.0.1", 0) == 0);
    sockaddr_in a {};
    socklen_t len = sizeof a;
    REQUIRE(::getsockname(s.fd(), reinterpret_cast<sockaddr*>(&a), &len) == 0);
    CHECK(ntohl(a.sin_addr.s_addr) == INADDR_LOOPBACK);
}
