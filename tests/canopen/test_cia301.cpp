// CiA 301 as pure functions: NMT, heartbeat consumer, EMCY, SYNC, the SDO client against the SDO
// server without a bus, and PDO packing and mapping configuration.
#include "canopen/cia301.h"

#include <doctest/doctest.h>

#include <cstring>
#include <map>
#include <string>
#include <vector>

using namespace ocellus;
using namespace ocellus::canopen;

namespace {

// A tiny object dictionary: u32 objects plus one domain.
class Objects final : public ObjectAccess {
public:
    std::map<uint32_t, uint32_t> values {{0x10000000, 0x00020192}};
    std::vector<uint8_t> domain;
    uint32_t read(uint16_t index, uint8_t sub, uint8_t* data, std::size_t capacity, std::size_t* size) override
    {
        if (index == 0x2000) {
            if (domain.size() > capacity) {
                return sdo_abort::kOutOfMemory;
            }
            std::memcpy(data, domain.data(), domain.size());
            *size = domain.size();
            return 0;
        }
        const auto it = values.find(static_cast<uint32_t>(index) << 16 | sub);
        if (it == values.end()) {
            return sdo_abort::kNoObject;
        }
        std::memcpy(data, &it->second, 4);
        *size = 4;
        return 0;
    }
    uint32_t write(uint16_t index, uint8_t sub, const uint8_t* data, std::size_t size) override
    {
        if (index == 0x1000) {
            return sdo_abort::kReadOnly;
        }
        if (index == 0x2000) {
            domain.assign(data, data + size);
            return 0;
        }
        uint32_t v = 0;
        std::memcpy(&v, data, std::min<std::size_t>(size, 4));
        values[static_cast<uint32_t>(index) << 16 | sub] = v;
        return 0;
    }
};

// Runs a transfer between client and server until the client finishes; returns the frames exchanged.
int exchange(SdoClient& client, SdoServer& server, Objects& od, can::CanFrame request)
{
    int frames = 0;
    can::CanFrame reply;
    for (int i = 0; i < 1000 && client.status() == SdoClient::Status::Busy; ++i) {
        ++frames;
        if (!server.on_frame(request, od, &reply)) {
            break;
        }
        ++frames;
        if (!client.on_frame(reply, 0, &request)) {
            break;
        }
    }
    return frames;
}

} // namespace

TEST_CASE("NMT and heartbeat frames")
{
    const can::CanFrame start = make_nmt(NmtCommand::Start, 5);
    CHECK(start.id == 0x000);
    CHECK(start.len == 2);
    CHECK(start.data[0] == 0x01);
    CHECK(start.data[1] == 5);
    NmtCommand c;
    uint8_t node = 0;
    REQUIRE(decode_nmt(start, &c, &node));
    CHECK(c == NmtCommand::Start);
    CHECK_FALSE(decode_nmt(can::make_frame(0x000, {0x03, 5}), &c, &node)); // no such command
    CHECK_FALSE(decode_nmt(can::make_frame(0x000, {0x01}), &c, &node));

    struct Case {
        can::CanFrame frame;
        bool ok = false;
        uint8_t node = 0;
        NmtState state = NmtState::Unknown;
    };
    const Case cases[] = {
        {make_heartbeat(3, NmtState::Operational), true, 3, NmtState::Operational},
        {can::make_frame(0x77F, {0x7F}), true, 127, NmtState::PreOperational},
        {can::make_frame(0x705, {0x00}), true, 5, NmtState::BootUp},
        {can::make_frame(0x705, {0x85}), true, 5, NmtState::Operational}, // toggle bit ignored
        {can::make_frame(0x705, {0x33}), true, 5, NmtState::Unknown},
        {can::make_frame(0x700, {0x05}), false, 0, NmtState::Unknown},
        {can::make_frame(0x705, {0x05, 0}), false, 0, NmtState::Unknown},
    };
    for (const Case& k : cases) {
        uint8_t n = 0;
        NmtState s = NmtState::Unknown;
        CHECK(decode_heartbeat(k.frame, &n, &s) == k.ok);
        if (k.ok) {
            CHECK(n == k.node);
            CHECK(s == k.state);
        }
    }
}

TEST_CASE("heartbeat consumer: timeout is a fault, counted once")
{
    HeartbeatConsumer hb;
    hb.node = 4;
    hb.timeout_ns = 100;
    CHECK_FALSE(hb.check(1000)); // not armed
    hb.arm(1000);
    CHECK_FALSE(hb.check(1100));
    CHECK(hb.check(1101)); // never heard from: lost
    CHECK(hb.check(1200));
    CHECK(hb.losses == 1);
    CHECK_FALSE(hb.on_frame(make_heartbeat(5, NmtState::Operational), 1200)); // another node
    CHECK(hb.on_frame(make_heartbeat(4, NmtState::Operational), 1200));
    CHECK_FALSE(hb.lost);
    CHECK(hb.state == NmtState::Operational);
    CHECK_FALSE(hb.check(1300));
    CHECK(hb.check(1301));
    CHECK(hb.losses == 2);
    hb.on_frame(make_heartbeat(4, NmtState::BootUp), 1400);
    CHECK(hb.boot_ups == 1);
}

TEST_CASE("EMCY decoding")
{
    struct Case {
        can::CanFrame frame;
        bool ok = false;
        uint16_t code = 0;
        uint8_t reg = 0;
        const char* text = "";
    };
    const Case cases[] = {
        {can::make_frame(0x085, {0x10, 0x23, 0x03, 1, 2, 3, 4, 5}), true, 0x2310, 0x03, "over-current"},
        {can::make_frame(0x085, {0x11, 0x86, 0x01, 0, 0, 0, 0, 0}), true, 0x8611, 0x01, "following error"},
        {can::make_frame(0x085, {0x00, 0x00, 0x00, 0, 0, 0, 0, 0}), true, 0x0000, 0x00, "error reset"},
        {can::make_frame(0x085, {0x10, 0x42, 0x08, 0, 0, 0, 0, 0}), true, 0x4210, 0x08, "temperature"},
        {can::make_frame(0x080, {0x10, 0x23, 0x03, 0, 0, 0, 0, 0}), false, 0, 0, ""}, // SYNC's id
        {can::make_frame(0x085, {0x10, 0x23}), false, 0, 0, ""},
    };
    for (const Case& k : cases) {
        Emcy e;
        REQUIRE(decode_emcy(k.frame, &e) == k.ok);
        if (k.ok) {
            CHECK(e.node == 5);
            CHECK(e.error_code == k.code);
            CHECK(e.error_register == k.reg);
            CHECK(std::string(describe_emcy(e.error_code)).find(k.text) != std::string::npos);
            CHECK(make_emcy(e) == k.frame);
        }
    }
}

TEST_CASE("SYNC producer")
{
    SyncProducer s;
    s.period_ns = 10;
    s.counter_overflow = 3;
    can::CanFrame f;
    REQUIRE(s.due(100, &f));
    CHECK(f.id == 0x080);
    CHECK(f.len == 1);
    CHECK(f.data[0] == 1);
    CHECK_FALSE(s.due(109, &f));
    REQUIRE(s.due(110, &f));
    CHECK(f.data[0] == 2);
    REQUIRE(s.due(120, &f));
    CHECK(f.data[0] == 3);
    REQUIRE(s.due(130, &f));
    CHECK(f.data[0] == 1); // wrapped
    REQUIRE(s.due(500, &f)); // late: re-phased, not a burst
    CHECK_FALSE(s.due(505, &f));
    CHECK(s.sent == 5);
    SyncProducer plain;
    plain.period_ns = 10;
    REQUIRE(plain.due(0, &f));
    CHECK(f.len == 0);
}

TEST_CASE("SDO client and server")
{
    Objects od;
    SdoServer server(7);
    SdoClient client(7, 256, 1000);
    can::CanFrame req;

    SUBCASE("expedited upload")
    {
        REQUIRE(client.start_upload(0x1000, 0, 0, &req) == 0);
        CHECK(req.id == 0x607);
        CHECK(req.data[0] == 0x40);
        CHECK(exchange(client, server, od, req) == 2);
        REQUIRE(client.status() == SdoClient::Status::Done);
        CHECK(client.value_u32() == 0x00020192);
        CHECK(client.size() == 4);
    }
    SUBCASE("expedited download of 1, 2 and 4 bytes")
    {
        for (const std::size_t n : {std::size_t {1}, std::size_t {2}, std::size_t {4}}) {
            client.finish();
            REQUIRE(client.start_download_u32(0x6060, static_cast<uint8_t>(n), 0x12345678, n, 0, &req) == 0);
            CHECK(req.data[0] == (0x23 | (4 - n) << 2));
            CHECK(exchange(client, server, od, req) == 2);
            CHECK(client.status() == SdoClient::Status::Done);
            const uint32_t mask = n == 4 ? 0xFFFFFFFFu : (1u << (8 * n)) - 1;
            CHECK(od.values[0x60600000u | static_cast<uint32_t>(n)] == (0x12345678u & mask));
        }
    }
    SUBCASE("segmented download and upload")
    {
        std::vector<uint8_t> bytes(30);
        for (std::size_t i = 0; i < bytes.size(); ++i) {
            bytes[i] = static_cast<uint8_t>(i * 7 + 1);
        }
        REQUIRE(client.start_download(0x2000, 0, bytes.data(), bytes.size(), 0, &req) == 0);
        CHECK(req.data[0] == 0x21);
        // initiate + 5 segments (7*4 + 2), each answered
        CHECK(exchange(client, server, od, req) == 12);
        REQUIRE(client.status() == SdoClient::Status::Done);
        CHECK(od.domain == bytes);
        client.finish();
        REQUIRE(client.start_upload(0x2000, 0, 0, &req) == 0);
        CHECK(exchange(client, server, od, req) == 12);
        REQUIRE(client.status() == SdoClient::Status::Done);
        CHECK(std::vector<uint8_t>(client.data(), client.data() + client.size()) == bytes);
    }
    SUBCASE("server aborts")
    {
        const std::pair<uint16_t, uint32_t> cases[] = {{0x1000, sdo_abort::kReadOnly}, {0x5555, sdo_abort::kNoObject}};
        REQUIRE(client.start_download_u32(cases[0].first, 0, 1, 4, 0, &req) == 0);
        exchange(client, server, od, req);
        CHECK(client.status() == SdoClient::Status::Aborted);
        CHECK(client.abort_code() == cases[0].second);
        client.finish();
        REQUIRE(client.start_upload(cases[1].first, 0, 0, &req) == 0);
        exchange(client, server, od, req);
        CHECK(client.status() == SdoClient::Status::Aborted);
        CHECK(client.abort_code() == cases[1].second);
        CHECK(std::string(describe_sdo_abort(client.abort_code())).find("does not exist") != std::string::npos);
        CHECK(client.aborts() == 2);
    }
    SUBCASE("timeout sends an abort")
    {
        REQUIRE(client.start_upload(0x1000, 0, 0, &req) == 0);
        can::CanFrame out;
        CHECK_FALSE(client.on_tick(999, &out));
        CHECK(client.start_upload(0x1000, 0, 0, &req) == -EBUSY);
        REQUIRE(client.on_tick(1000, &out));
        CHECK(client.status() == SdoClient::Status::TimedOut);
        CHECK(out.id == 0x607);
        CHECK(out.data[0] == 0x80);
        CHECK(out.data[4] == 0x00);
        CHECK(out.data[7] == 0x05); // 0x05040000
        CHECK(client.timeouts() == 1);
        CHECK(client.aborts() == 0);
    }
    SUBCASE("toggle error")
    {
        std::vector<uint8_t> bytes(20, 0xAA);
        REQUIRE(client.start_download(0x2000, 0, bytes.data(), bytes.size(), 0, &req) == 0);
        can::CanFrame reply;
        REQUIRE(server.on_frame(req, od, &reply));
        REQUIRE(client.on_frame(reply, 0, &req)); // first segment, toggle 0
        REQUIRE(server.on_frame(req, od, &reply));
        reply.data[0] ^= 0x10; // a server that forgets to toggle
        REQUIRE(client.on_frame(reply, 0, &req));
        CHECK(client.status() == SdoClient::Status::Aborted);
        CHECK(client.abort_code() == sdo_abort::kToggle);
        CHECK(req.data[0] == 0x80);
    }
    SUBCASE("bad requests")
    {
        CHECK(client.start_download(0x2000, 0, nullptr, 0, 0, &req) == -EINVAL);
        std::vector<uint8_t> big(300);
        CHECK(client.start_download(0x2000, 0, big.data(), big.size(), 0, &req) == -EMSGSIZE);
        can::CanFrame reply;
        REQUIRE(server.on_frame(can::make_frame(0x607, {0xE0, 0, 0, 0, 0, 0, 0, 0}), od, &reply));
        CHECK(reply.data[0] == 0x80); // unknown command specifier
    }
}

TEST_CASE("PDO packing and mapping")
{
    PdoMapping m;
    m.cob_id = 0x181;
    REQUIRE(m.add(0x6041, 0, 16));
    REQUIRE(m.add(0x6064, 0, 32));
    REQUIRE(m.add(0x6061, 0, 8));
    std::string why;
    REQUIRE(m.valid(&why));
    CHECK(m.bytes() == 7);
    const uint32_t values[3] = {0x1237, static_cast<uint32_t>(-5000), 0x01};
    can::CanFrame f;
    REQUIRE(pack_pdo(m, values, &f) == 0);
    CHECK(f.id == 0x181);
    CHECK(f.len == 7);
    CHECK(f.data[0] == 0x37);
    CHECK(f.data[1] == 0x12);
    uint32_t back[3];
    REQUIRE(unpack_pdo(m, f, back) == 0);
    CHECK(sign_extend(back[1], 32) == -5000);
    CHECK(back[0] == 0x1237);
    f.len = 6;
    CHECK(unpack_pdo(m, f, back) == -EMSGSIZE);
    f.id = 0x182;
    CHECK(unpack_pdo(m, f, back) == -EINVAL);
    CHECK(sign_extend(0xFF, 8) == -1);
    CHECK(sign_extend(0x7FFF, 16) == 32767);

    PdoMapping bad = m;
    bad.add(0x606C, 0, 32); // 11 bytes
    CHECK_FALSE(bad.valid(&why));
    CHECK(why.find("exceeds 8") != std::string::npos);
    PdoMapping odd;
    odd.cob_id = 0x181;
    odd.add(0x6041, 0, 24);
    CHECK_FALSE(odd.valid(&why));
    CHECK(why.find("24 bits") != std::string::npos);
    CHECK(PdoEntry::from_word(0x60640020).index == 0x6064);
    CHECK(PdoEntry::from_word(0x60640020).bits == 32);

    const auto writes = pdo_config_writes(true, 0, m, 1);
    REQUIRE(writes.size() == 8);
    CHECK(writes[0].index == 0x1800);
    CHECK(writes[0].value == (0x181 | 0x80000000u)); // invalidate first
    CHECK(writes[2].index == 0x1A00);
    CHECK(writes[2].value == 0);
    CHECK(writes[3].value == 0x60410010);
    CHECK(writes[6].value == 3);
    CHECK(writes[7].value == 0x181); // valid again last
}
