#pragma once
// CANopen CiA 301 client subset as pure functions with explicit state: NMT, heartbeat (producer
// frames and a consumer whose timeout is a fault), EMCY decoding, SYNC production, SDO expedited and
// segmented upload/download (client and server side, with timeouts and abort codes) and PDO mapping
// (pack/unpack by a configurable mapping, and the SDO writes that configure a mapping on a node).
// No bus here: every function takes or makes can::CanFrame values, and time is passed in (ns of
// CLOCK_MONOTONIC), so each is unit-tested without a bus (tests/canopen/test_cia301.cpp).
//
// Follows CiA 301 v4.2: 7.2.4 (SDO protocols: initiate/segment/abort, toggle bit, the n/e/s bits),
// 7.2.2 (PDO mapping, 0x1600/0x1A00 mapping words index<<16|sub<<8|bits, COB-ID bit 31 = invalid),
// 7.2.5 (SYNC), 7.2.7 (EMCY), 7.2.8 (NMT and heartbeat). Limits: no block transfer, no LSS, no
// SDO server-side timeouts (the simulated drive does not need them), at most 8 PDO entries of 8, 16
// or 32 bits.

#include "can/can_bus.h"

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace ocellus::canopen {

using can::CanFrame;

inline constexpr uint32_t kNmtCobId = 0x000;
inline constexpr uint32_t kSyncCobId = 0x080;
inline constexpr uint32_t kEmcyBase = 0x080; // + node
inline constexpr uint32_t kTpdoBase[4] = {0x180, 0x280, 0x380, 0x480}; // + node, node -> master
inline constexpr uint32_t kRpdoBase[4] = {0x200, 0x300, 0x400, 0x500}; // + node, master -> node
inline constexpr uint32_t kSdoServerToClient = 0x580; // + node
inline constexpr uint32_t kSdoClientToServer = 0x600; // + node
inline constexpr uint32_t kHeartbeatBase = 0x700; // + node
inline constexpr uint8_t kMaxNode = 127;

// ---- NMT and heartbeat -------------------------------------------------------------------------------

enum class NmtCommand : uint8_t {
    Start = 0x01,
    Stop = 0x02,
    EnterPreOperational = 0x80,
    ResetNode = 0x81,
    ResetCommunication = 0x82,
};
enum class NmtState : uint8_t {
    BootUp = 0x00,
    Stopped = 0x04,
    Operational = 0x05,
    PreOperational = 0x7F,
    Unknown = 0xFF
};
const char* to_string(NmtState state);

CanFrame make_nmt(NmtCommand command, uint8_t node); // node 0: every node
bool decode_nmt(const CanFrame& frame, NmtCommand* command, uint8_t* node);
CanFrame make_heartbeat(uint8_t node, NmtState state);
bool decode_heartbeat(const CanFrame& frame, uint8_t* node, NmtState* state);

// Watches one node's heartbeat. arm() starts the clock (a node never heard from also times out);
// check() reports the loss once per loss (counted), and a heartbeat after a loss clears it.
struct HeartbeatConsumer {
    uint8_t node = 0;
    int64_t timeout_ns = 0; // 0: not watched
    int64_t last_ns = -1;
    NmtState state = NmtState::Unknown;
    bool lost = false;
    uint64_t losses = 0;
    uint64_t boot_ups = 0; // a node that reboots sends a boot-up message: counted

    void arm(int64_t now_ns);
    bool on_frame(const CanFrame& frame, int64_t now_ns); // true when it was this node's heartbeat
    bool check(int64_t now_ns); // true while lost
};

// ---- EMCY --------------------------------------------------------------------------------------------

struct Emcy {
    uint8_t node = 0;
    uint16_t error_code = 0; // 0x0000: error reset / no error
    uint8_t error_register = 0; // object 0x1001
    std::array<uint8_t, 5> vendor {};
};
bool decode_emcy(const CanFrame& frame, Emcy* out); // false for SYNC (0x080) and non-EMCY frames
CanFrame make_emcy(const Emcy& emcy);
// The error code's class from CiA 301 table 21 ("current", "voltage", "temperature", ...), with the
// CiA 402 codes a drive sends ("following error" 0x8611, "over-current" 0x2310) named exactly.
const char* describe_emcy(uint16_t error_code);

// ---- SYNC --------------------------------------------------------------------------------------------

struct SyncProducer {
    int64_t period_ns = 0; // 0: disabled
    uint8_t counter_overflow = 0; // 0: no counter byte, else the counter runs 1..overflow
    int64_t next_ns = -1;
    uint8_t counter = 0;
    uint64_t sent = 0;

    // True with *out filled when a SYNC is due at now_ns (the first call is due at once).
    bool due(int64_t now_ns, CanFrame* out);
};

// ---- SDO ---------------------------------------------------------------------------------------------

namespace sdo_abort {
inline constexpr uint32_t kToggle = 0x05030000;
inline constexpr uint32_t kTimeout = 0x05040000;
inline constexpr uint32_t kBadCommand = 0x05040001;
inline constexpr uint32_t kOutOfMemory = 0x05040005;
inline constexpr uint32_t kUnsupported = 0x06010000;
inline constexpr uint32_t kWriteOnly = 0x06010001;
inline constexpr uint32_t kReadOnly = 0x06010002;
inline constexpr uint32_t kNoObject = 0x06020000;
inline constexpr uint32_t kNotMappable = 0x06040041;
inline constexpr uint32_t kMappingTooLong = 0x06040042;
inline constexpr uint32_t kLengthMismatch = 0x06070010;
inline constexpr uint32_t kNoSubindex = 0x06090011;
inline constexpr uint32_t kValueRange = 0x06090030;
inline constexpr uint32_t kGeneral = 0x08000000;
inline constexpr uint32_t kDeviceState = 0x08000022;
} // namespace sdo_abort
const char* describe_sdo_abort(uint32_t code);

CanFrame make_sdo_abort(uint32_t cob_id, uint16_t index, uint8_t sub, uint32_t code);

// One SDO transfer at a time to one node, as the protocol demands.
class SdoClient {
public:
    enum class Status : uint8_t { Idle, Busy, Done, Aborted, TimedOut };

    SdoClient(uint8_t node, std::size_t max_bytes = 256, int64_t timeout_ns = 100'000'000);

    // Each fills *out with the first request frame. -EBUSY during a transfer, -EMSGSIZE for data
    // longer than max_bytes, -EINVAL for an empty download.
    int start_upload(uint16_t index, uint8_t sub, int64_t now_ns, CanFrame* out);
    int start_download(
        uint16_t index, uint8_t sub, const uint8_t* data, std::size_t size, int64_t now_ns, CanFrame* out);
    int start_download_u32(
        uint16_t index, uint8_t sub, uint32_t value, std::size_t size, int64_t now_ns, CanFrame* out);

    // A received frame (any; others are ignored). True with *out filled when a frame must be sent
    // (the next segment request, or an abort for a protocol error).
    bool on_frame(const CanFrame& frame, int64_t now_ns, CanFrame* out);
    // True with *out filled (an abort with kTimeout) when the server did not answer in time.
    bool on_tick(int64_t now_ns, CanFrame* out);

    Status status() const { return status_; }
    uint32_t abort_code() const { return abort_code_; }
    uint16_t index() const { return index_; }
    uint8_t subindex() const { return sub_; }
    const uint8_t* data() const { return buffer_.data(); }
    std::size_t size() const { return size_; } // uploaded bytes
    uint32_t value_u32() const; // an uploaded value of up to 4 bytes, little-endian
    void finish(); // Done/Aborted/TimedOut -> Idle

    uint64_t transfers() const { return transfers_; }
    uint64_t aborts() const { return aborts_; }
    uint64_t timeouts() const { return timeouts_; }

private:
    bool fail(uint32_t code, CanFrame* out);
    void segment_request(CanFrame* out);

    uint8_t node_;
    int64_t timeout_ns_;
    std::vector<uint8_t> buffer_;
    std::size_t size_ = 0; // bytes to download, or uploaded so far
    std::size_t offset_ = 0; // next download byte
    std::size_t expected_ = 0; // upload size the server announced (0: unknown)
    bool upload_ = false;
    bool toggle_ = false;
    bool last_segment_sent_ = false;
    uint16_t index_ = 0;
    uint8_t sub_ = 0;
    int64_t deadline_ns_ = 0;
    Status status_ = Status::Idle;
    uint32_t abort_code_ = 0;
    uint64_t transfers_ = 0, aborts_ = 0, timeouts_ = 0;
};

// What an SDO server serves: read returns the bytes of an object (up to *size), write stores them;
// both return 0 or an SDO abort code.
class ObjectAccess {
public:
    virtual ~ObjectAccess() = default;
    virtual uint32_t read(uint16_t index, uint8_t sub, uint8_t* data, std::size_t capacity, std::size_t* size) = 0;
    virtual uint32_t write(uint16_t index, uint8_t sub, const uint8_t* data, std::size_t size) = 0;
};

// The server side (used by the simulated drive): expedited and segmented, both directions.
class SdoServer {
public:
    explicit SdoServer(uint8_t node, std::size_t max_bytes = 256);
    // A frame for this server (0x600 + node) gives true with the response in *out.
    bool on_frame(const CanFrame& frame, ObjectAccess& objects, CanFrame* out);

private:
    bool abort(uint32_t code, CanFrame* out);

    uint8_t node_;
    std::vector<uint8_t> buffer_;
    std::size_t size_ = 0, offset_ = 0;
    bool downloading_ = false, uploading_ = false, toggle_ = false;
    uint16_t index_ = 0;
    uint8_t sub_ = 0;
};

// ---- PDO ---------------------------------------------------------------------------------------------

struct PdoEntry {
    uint16_t index = 0;
    uint8_t sub = 0;
    uint8_t bits = 0; // 8, 16 or 32

    uint32_t word() const { return static_cast<uint32_t>(index) << 16 | static_cast<uint32_t>(sub) << 8 | bits; }
    static PdoEntry from_word(uint32_t word);
};

struct PdoMapping {
    static constexpr std::size_t kMaxEntries = 8;
    uint32_t cob_id = 0; // 11-bit identifier
    std::array<PdoEntry, kMaxEntries> entries {};
    uint8_t count = 0;

    std::size_t bytes() const;
    bool add(uint16_t index, uint8_t sub, uint8_t bits); // false when full
    bool valid(std::string* why) const; // entry sizes, total <= 8 bytes, identifier range
};

// values[i] is entry i's raw value (the low `bits` bits are used). 0 or -EINVAL.
int pack_pdo(const PdoMapping& mapping, const uint32_t* values, CanFrame* out);
// -EINVAL for a frame of another identifier, -EMSGSIZE for a frame shorter than the mapping.
int unpack_pdo(const PdoMapping& mapping, const CanFrame& frame, uint32_t* values);
int32_t sign_extend(uint32_t raw, uint8_t bits);

// One SDO write of an unsigned value.
struct SdoWrite {
    uint16_t index = 0;
    uint8_t sub = 0;
    uint32_t value = 0;
    uint8_t size = 0; // bytes
};

// The writes that configure PDO number `pdo` (0..3) on `node` with `mapping` (CiA 301 7.2.2.4:
// invalidate the COB-ID, clear the count, write the entries, set the count, validate).
// tpdo: node transmits (0x1800/0x1A00), else receives (0x1400/0x1600). transmission_type 1 = every
// SYNC, 254/255 = event-driven.
std::vector<SdoWrite> pdo_config_writes(bool tpdo, int pdo, const PdoMapping& mapping, uint8_t transmission_type);

} // namespace ocellus::canopen
