#include "canopen/cia301.h"

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace ocellus::canopen {

namespace {

void put_u16(uint8_t* p, uint16_t v)
{
    p[0] = static_cast<uint8_t>(v);
    p[1] = static_cast<uint8_t>(v >> 8);
}
void put_u32(uint8_t* p, uint32_t v)
{
    for (int i = 0; i < 4; ++i) {
        p[i] = static_cast<uint8_t>(v >> (8 * i));
    }
}
uint16_t get_u16(const uint8_t* p)
{
    return static_cast<uint16_t>(p[0] | p[1] << 8);
}
uint32_t get_u32(const uint8_t* p)
{
    return static_cast<uint32_t>(p[0]) | static_cast<uint32_t>(p[1]) << 8 | static_cast<uint32_t>(p[2]) << 16 |
        static_cast<uint32_t>(p[3]) << 24;
}

CanFrame sdo_frame(uint32_t cob_id, uint8_t command, uint16_t index, uint8_t sub)
{
    CanFrame f;
    f.id = cob_id;
    f.len = 8;
    f.data[0] = command;
    put_u16(&f.data[1], index);
    f.data[3] = sub;
    return f;
}

// Command specifiers (bits 7..5 of byte 0).
constexpr uint8_t kCcsDownloadSegment = 0;
constexpr uint8_t kCcsInitiateDownload = 1;
constexpr uint8_t kCcsInitiateUpload = 2;
constexpr uint8_t kCcsUploadSegment = 3;
constexpr uint8_t kCsAbort = 4;
constexpr uint8_t kScsUploadSegment = 0;
constexpr uint8_t kScsDownloadSegment = 1;
constexpr uint8_t kScsInitiateUpload = 2;
constexpr uint8_t kScsInitiateDownload = 3;
constexpr std::size_t kSegmentBytes = 7;
constexpr std::size_t kExpeditedBytes = 4;

} // namespace

const char* to_string(NmtState s)
{
    switch (s) {
    case NmtState::BootUp: return "boot-up";
    case NmtState::Stopped: return "stopped";
    case NmtState::Operational: return "operational";
    case NmtState::PreOperational: return "pre-operational";
    case NmtState::Unknown: return "unknown";
    }
    return "?";
}

CanFrame make_nmt(NmtCommand command, uint8_t node)
{
    return can::make_frame(kNmtCobId, {static_cast<uint8_t>(command), node});
}

bool decode_nmt(const CanFrame& f, NmtCommand* command, uint8_t* node)
{
    if (f.id != kNmtCobId || f.extended || f.rtr || f.error || f.len != 2) {
        return false;
    }
    const uint8_t cs = f.data[0];
    if (cs != 0x01 && cs != 0x02 && cs != 0x80 && cs != 0x81 && cs != 0x82) {
        return false;
    }
    *command = static_cast<NmtCommand>(cs);
    *node = f.data[1];
    return true;
}

CanFrame make_heartbeat(uint8_t node, NmtState state)
{
    return can::make_frame(kHeartbeatBase + node, {static_cast<uint8_t>(state)});
}

bool decode_heartbeat(const CanFrame& f, uint8_t* node, NmtState* state)
{
    if (f.extended || f.rtr || f.error || f.len != 1 || f.id <= kHeartbeatBase || f.id > kHeartbeatBase + kMaxNode) {
        return false;
    }
    *node = static_cast<uint8_t>(f.id - kHeartbeatBase);
    const uint8_t s = f.data[0] & 0x7F;
    *state = s == 0x00 || s == 0x04 || s == 0x05 || s == 0x7F ? static_cast<NmtState>(s) : NmtState::Unknown;
    return true;
}

void HeartbeatConsumer::arm(int64_t now_ns)
{
    last_ns = now_ns;
    lost = false;
}

bool HeartbeatConsumer::on_frame(const CanFrame& f, int64_t now_ns)
{
    uint8_t n = 0;
    NmtState s = NmtState::Unknown;
    if (!decode_heartbeat(f, &n, &s) || n != node) {
        return false;
    }
    if (s == NmtState::BootUp) {
        ++boot_ups;
    }
    state = s;
    last_ns = now_ns;
    lost = false;
    return true;
}

bool HeartbeatConsumer::check(int64_t now_ns)
{
    if (timeout_ns <= 0 || last_ns < 0) {
        return false;
    }
    if (!lost && now_ns - last_ns > timeout_ns) {
        lost = true;
        ++losses;
    }
    return lost;
}

bool decode_emcy(const CanFrame& f, Emcy* out)
{
    if (f.extended || f.rtr || f.error || f.id <= kEmcyBase || f.id > kEmcyBase + kMaxNode || f.len != 8) {
        return false;
    }
    out->node = static_cast<uint8_t>(f.id - kEmcyBase);
    out->error_code = get_u16(&f.data[0]);
    out->error_register = f.data[2];
    std::copy(f.data.begin() + 3, f.data.begin() + 8, out->vendor.begin());
    return true;
}

CanFrame make_emcy(const Emcy& e)
{
    CanFrame f;
    f.id = kEmcyBase + e.node;
    f.len = 8;
    put_u16(&f.data[0], e.error_code);
    f.data[2] = e.error_register;
    std::copy(e.vendor.begin(), e.vendor.end(), f.data.begin() + 3);
    return f;
}

const char* describe_emcy(uint16_t code)
{
    switch (code) {
    case 0x0000: return "error reset or no error";
    case 0x2310: return "over-current (continuous)";
    case 0x8611: return "following error";
    case 0x8130: return "heartbeat or life guard error";
    case 0x8110: return "CAN overrun";
    case 0x8120: return "CAN error-passive";
    case 0x8140: return "recovered from bus-off";
    default: break;
    }
    switch (code >> 12) {
    case 0x1: return "generic error";
    case 0x2: return "current";
    case 0x3: return "voltage";
    case 0x4: return "temperature";
    case 0x5: return "device hardware";
    case 0x6: return "device software";
    case 0x7: return "additional modules";
    case 0x8: return "monitoring";
    case 0x9: return "external error";
    case 0xF: return "additional functions";
    case 0xFF: return "device specific";
    default: return "unknown error class";
    }
}

bool SyncProducer::due(int64_t now_ns, CanFrame* out)
{
    if (period_ns <= 0) {
        return false;
    }
    if (next_ns >= 0 && now_ns < next_ns) {
        return false;
    }
    next_ns = next_ns < 0 || now_ns - next_ns > period_ns ? now_ns + period_ns : next_ns + period_ns;
    *out = CanFrame {};
    out->id = kSyncCobId;
    if (counter_overflow >= 2) {
        counter = counter >= counter_overflow ? 1 : static_cast<uint8_t>(counter + 1);
        out->len = 1;
        out->data[0] = counter;
    }
    ++sent;
    return true;
}

const char* describe_sdo_abort(uint32_t code)
{
    switch (code) {
    case sdo_abort::kToggle: return "toggle bit not alternated";
    case sdo_abort::kTimeout: return "SDO protocol timed out";
    case sdo_abort::kBadCommand: return "client/server command specifier not valid or unknown";
    case sdo_abort::kOutOfMemory: return "out of memory";
    case sdo_abort::kUnsupported: return "unsupported access to an object";
    case sdo_abort::kWriteOnly: return "attempt to read a write only object";
    case sdo_abort::kReadOnly: return "attempt to write a read only object";
    case sdo_abort::kNoObject: return "object does not exist in the object dictionary";
    case sdo_abort::kNotMappable: return "object cannot be mapped to the PDO";
    case sdo_abort::kMappingTooLong: return "the number and length of the objects would exceed PDO length";
    case sdo_abort::kLengthMismatch: return "data type does not match, length of service parameter does not match";
    case sdo_abort::kNoSubindex: return "sub-index does not exist";
    case sdo_abort::kValueRange: return "invalid value for parameter";
    case sdo_abort::kGeneral: return "general error";
    case sdo_abort::kDeviceState: return "data cannot be transferred because of the present device state";
    default: return "unknown abort code";
    }
}

CanFrame make_sdo_abort(uint32_t cob_id, uint16_t index, uint8_t sub, uint32_t code)
{
    CanFrame f = sdo_frame(cob_id, kCsAbort << 5, index, sub);
    put_u32(&f.data[4], code);
    return f;
}

SdoClient::SdoClient(uint8_t node, std::size_t max_bytes, int64_t timeout_ns) :
    node_(node), timeout_ns_(timeout_ns), buffer_(std::max<std::size_t>(max_bytes, kExpeditedBytes))
{
}

int SdoClient::start_upload(uint16_t index, uint8_t sub, int64_t now_ns, CanFrame* out)
{
    if (status_ == Status::Busy) {
        return -EBUSY;
    }
    upload_ = true;
    index_ = index;
    sub_ = sub;
    size_ = 0;
    expected_ = 0;
    toggle_ = false;
    abort_code_ = 0;
    status_ = Status::Busy;
    deadline_ns_ = now_ns + timeout_ns_;
    *out = sdo_frame(kSdoClientToServer + node_, kCcsInitiateUpload << 5, index, sub);
    return 0;
}

int SdoClient::start_download(
    uint16_t index, uint8_t sub, const uint8_t* data, std::size_t size, int64_t now_ns, CanFrame* out)
{
    if (status_ == Status::Busy) {
        return -EBUSY;
    }
    if (size == 0) {
        return -EINVAL;
    }
    if (size > buffer_.size()) {
        return -EMSGSIZE;
    }
    upload_ = false;
    index_ = index;
    sub_ = sub;
    std::memcpy(buffer_.data(), data, size);
    size_ = size;
    offset_ = 0;
    toggle_ = false;
    last_segment_sent_ = false;
    abort_code_ = 0;
    status_ = Status::Busy;
    deadline_ns_ = now_ns + timeout_ns_;
    if (size <= kExpeditedBytes) {
        const uint8_t n = static_cast<uint8_t>(kExpeditedBytes - size);
        *out = sdo_frame(
            kSdoClientToServer + node_, static_cast<uint8_t>(kCcsInitiateDownload << 5 | n << 2 | 0x3), index, sub);
        std::memcpy(&out->data[4], data, size);
        offset_ = size;
    } else {
        *out = sdo_frame(kSdoClientToServer + node_, kCcsInitiateDownload << 5 | 0x1, index, sub);
        put_u32(&out->data[4], static_cast<uint32_t>(size));
    }
    return 0;
}

int SdoClient::start_download_u32(
    uint16_t index, uint8_t sub, uint32_t value, std::size_t size, int64_t now_ns, CanFrame* out)
{
    uint8_t bytes[4];
    put_u32(bytes, value);
    return start_download(index, sub, bytes, std::min<std::size_t>(size, 4), now_ns, out);
}

bool SdoClient::fail(uint32_t code, CanFrame* out)
{
    abort_code_ = code;
    status_ = Status::Aborted;
    ++aborts_;
    *out = make_sdo_abort(kSdoClientToServer + node_, index_, sub_, code);
    return true;
}

void SdoClient::segment_request(CanFrame* out)
{
    *out = CanFrame {};
    out->id = kSdoClientToServer + node_;
    out->len = 8;
    if (upload_) {
        out->data[0] = static_cast<uint8_t>(kCcsUploadSegment << 5 | (toggle_ ? 0x10 : 0));
        return;
    }
    const std::size_t n = std::min(kSegmentBytes, size_ - offset_);
    const bool last = offset_ + n == size_;
    out->data[0] = static_cast<uint8_t>(kCcsDownloadSegment << 5 | (toggle_ ? 0x10 : 0) |
        static_cast<uint8_t>(kSegmentBytes - n) << 1 | (last ? 1 : 0));
    std::memcpy(&out->data[1], buffer_.data() + offset_, n);
    offset_ += n;
    last_segment_sent_ = last;
}

bool SdoClient::on_frame(const CanFrame& f, int64_t now_ns, CanFrame* out)
{
    if (status_ != Status::Busy || f.id != kSdoServerToClient + node_ || f.extended || f.rtr || f.error) {
        return false;
    }
    if (f.len != 8) {
        return fail(sdo_abort::kGeneral, out);
    }
    const uint8_t cmd = f.data[0];
    const uint8_t scs = cmd >> 5;
    deadline_ns_ = now_ns + timeout_ns_;
    if (scs == kCsAbort) {
        abort_code_ = get_u32(&f.data[4]);
        status_ = Status::Aborted;
        ++aborts_;
        return false;
    }
    const bool initiate_reply = scs == kScsInitiateDownload || scs == kScsInitiateUpload;
    if (initiate_reply && (get_u16(&f.data[1]) != index_ || f.data[3] != sub_)) {
        return fail(sdo_abort::kGeneral, out);
    }
    if (!upload_) {
        if (scs == kScsInitiateDownload && offset_ == 0) {
            segment_request(out);
            return true;
        }
        if (scs == kScsInitiateDownload && offset_ == size_ && size_ <= kExpeditedBytes) {
            status_ = Status::Done;
            ++transfers_;
            return false;
        }
        if (scs == kScsDownloadSegment && offset_ > 0) {
            if (((cmd & 0x10) != 0) != toggle_) {
                return fail(sdo_abort::kToggle, out);
            }
            if (last_segment_sent_) {
                status_ = Status::Done;
                ++transfers_;
                return false;
            }
            toggle_ = !toggle_;
            segment_request(out);
            return true;
        }
        return fail(sdo_abort::kBadCommand, out);
    }
    if (scs == kScsInitiateUpload && size_ == 0 && !toggle_) {
        const bool expedited = (cmd & 0x2) != 0;
        const bool size_given = (cmd & 0x1) != 0;
        if (expedited) {
            const std::size_t n = size_given ? kExpeditedBytes - ((cmd >> 2) & 0x3) : kExpeditedBytes;
            std::memcpy(buffer_.data(), &f.data[4], n);
            size_ = n;
            status_ = Status::Done;
            ++transfers_;
            return false;
        }
        expected_ = size_given ? get_u32(&f.data[4]) : 0;
        if (expected_ > buffer_.size()) {
            return fail(sdo_abort::kOutOfMemory, out);
        }
        segment_request(out);
        return true;
    }
    if (scs == kScsUploadSegment) {
        if (((cmd & 0x10) != 0) != toggle_) {
            return fail(sdo_abort::kToggle, out);
        }
        const std::size_t n = kSegmentBytes - ((cmd >> 1) & 0x7);
        if (size_ + n > buffer_.size()) {
            return fail(sdo_abort::kOutOfMemory, out);
        }
        std::memcpy(buffer_.data() + size_, &f.data[1], n);
        size_ += n;
        if (cmd & 0x1) {
            if (expected_ != 0 && size_ != expected_) {
                return fail(sdo_abort::kLengthMismatch, out);
            }
            status_ = Status::Done;
            ++transfers_;
            return false;
        }
        toggle_ = !toggle_;
        segment_request(out);
        return true;
    }
    return fail(sdo_abort::kBadCommand, out);
}

bool SdoClient::on_tick(int64_t now_ns, CanFrame* out)
{
    if (status_ != Status::Busy || now_ns < deadline_ns_) {
        return false;
    }
    fail(sdo_abort::kTimeout, out);
    --aborts_;
    ++timeouts_;
    status_ = Status::TimedOut;
    return true;
}

uint32_t SdoClient::value_u32() const
{
    uint32_t v = 0;
    for (std::size_t i = 0; i < std::min<std::size_t>(size_, 4); ++i) {
        v |= static_cast<uint32_t>(buffer_[i]) << (8 * i);
    }
    return v;
}

void SdoClient::finish()
{
    if (status_ != Status::Busy) {
        status_ = Status::Idle;
    }
}

SdoServer::SdoServer(uint8_t node, std::size_t max_bytes) : node_(node), buffer_(std::max<std::size_t>(max_bytes, 8))
{
}

bool SdoServer::abort(uint32_t code, CanFrame* out)
{
    downloading_ = uploading_ = false;
    *out = make_sdo_abort(kSdoServerToClient + node_, index_, sub_, code);
    return true;
}

bool SdoServer::on_frame(const CanFrame& f, ObjectAccess& objects, CanFrame* out)
{
    if (f.id != kSdoClientToServer + node_ || f.extended || f.rtr || f.error) {
        return false;
    }
    if (f.len != 8) {
        return abort(sdo_abort::kGeneral, out);
    }
    const uint8_t cmd = f.data[0];
    const uint8_t ccs = cmd >> 5;
    const uint32_t cob = kSdoServerToClient + node_;
    switch (ccs) {
    case kCsAbort: downloading_ = uploading_ = false; return false;
    case kCcsInitiateDownload: {
        index_ = get_u16(&f.data[1]);
        sub_ = f.data[3];
        downloading_ = uploading_ = false;
        if (cmd & 0x2) { // expedited
            const std::size_t n = (cmd & 0x1) ? kExpeditedBytes - ((cmd >> 2) & 0x3) : kExpeditedBytes;
            const uint32_t code = objects.write(index_, sub_, &f.data[4], n);
            if (code != 0) {
                return abort(code, out);
            }
        } else {
            size_ = (cmd & 0x1) ? get_u32(&f.data[4]) : 0;
            if (size_ > buffer_.size()) {
                return abort(sdo_abort::kOutOfMemory, out);
            }
            offset_ = 0;
            toggle_ = false;
            downloading_ = true;
        }
        *out = sdo_frame(cob, kScsInitiateDownload << 5, index_, sub_);
        return true;
    }
    case kCcsDownloadSegment: {
        if (!downloading_) {
            return abort(sdo_abort::kBadCommand, out);
        }
        if (((cmd & 0x10) != 0) != toggle_) {
            return abort(sdo_abort::kToggle, out);
        }
        const std::size_t n = kSegmentBytes - ((cmd >> 1) & 0x7);
        if (offset_ + n > buffer_.size()) {
            return abort(sdo_abort::kOutOfMemory, out);
        }
        std::memcpy(buffer_.data() + offset_, &f.data[1], n);
        offset_ += n;
        *out = CanFrame {};
        out->id = cob;
        out->len = 8;
        out->data[0] = static_cast<uint8_t>(kScsDownloadSegment << 5 | (toggle_ ? 0x10 : 0));
        toggle_ = !toggle_;
        if (cmd & 0x1) {
            downloading_ = false;
            if (size_ != 0 && offset_ != size_) {
                return abort(sdo_abort::kLengthMismatch, out);
            }
            const uint32_t code = objects.write(index_, sub_, buffer_.data(), offset_);
            if (code != 0) {
                return abort(code, out);
            }
        }
        return true;
    }
    case kCcsInitiateUpload: {
        index_ = get_u16(&f.data[1]);
        sub_ = f.data[3];
        downloading_ = uploading_ = false;
        std::size_t n = 0;
        const uint32_t code = objects.read(index_, sub_, buffer_.data(), buffer_.size(), &n);
        if (code != 0) {
            return abort(code, out);
        }
        if (n <= kExpeditedBytes) {
            *out = sdo_frame(
                cob, static_cast<uint8_t>(kScsInitiateUpload << 5 | (kExpeditedBytes - n) << 2 | 0x3), index_, sub_);
            std::memcpy(&out->data[4], buffer_.data(), n);
        } else {
            *out = sdo_frame(cob, kScsInitiateUpload << 5 | 0x1, index_, sub_);
            put_u32(&out->data[4], static_cast<uint32_t>(n));
            size_ = n;
            offset_ = 0;
            toggle_ = false;
            uploading_ = true;
        }
        return true;
    }
    case kCcsUploadSegment: {
        if (!uploading_) {
            return abort(sdo_abort::kBadCommand, out);
        }
        if (((cmd & 0x10) != 0) != toggle_) {
            return abort(sdo_abort::kToggle, out);
        }
        const std::size_t n = std::min(kSegmentBytes, size_ - offset_);
        const bool last = offset_ + n == size_;
        *out = CanFrame {};
        out->id = cob;
        out->len = 8;
        out->data[0] = static_cast<uint8_t>(kScsUploadSegment << 5 | (toggle_ ? 0x10 : 0) |
            static_cast<uint8_t>(kSegmentBytes - n) << 1 | (last ? 1 : 0));
        std::memcpy(&out->data[1], buffer_.data() + offset_, n);
        offset_ += n;
        toggle_ = !toggle_;
        uploading_ = !last;
        return true;
    }
    default: return abort(sdo_abort::kBadCommand, out);
    }
}

PdoEntry PdoEntry::from_word(uint32_t w)
{
    return {static_cast<uint16_t>(w >> 16), static_cast<uint8_t>(w >> 8), static_cast<uint8_t>(w)};
}

std::size_t PdoMapping::bytes() const
{
    std::size_t bits = 0;
    for (std::size_t i = 0; i < count && i < kMaxEntries; ++i) {
        bits += entries[i].bits;
    }
    return (bits + 7) / 8;
}

bool PdoMapping::add(uint16_t index, uint8_t sub, uint8_t bits)
{
    if (count >= kMaxEntries) {
        return false;
    }
    entries[count++] = {index, sub, bits};
    return true;
}

bool PdoMapping::valid(std::string* why) const
{
    auto fail = [&](const std::string& reason) {
        if (why) {
            *why = reason;
        }
        return false;
    };
    if (cob_id == 0 || cob_id > can::kSffMask) {
        return fail("PDO COB-ID must be 0x001..0x7FF");
    }
    if (count > kMaxEntries) {
        return fail("more than 8 PDO entries");
    }
    for (std::size_t i = 0; i < count; ++i) {
        const uint8_t b = entries[i].bits;
        if (b != 8 && b != 16 && b != 32) {
            return fail("PDO entry " + std::to_string(i) + " has " + std::to_string(b) + " bits (8, 16 or 32)");
        }
    }
    if (bytes() > can::kClassicMaxLen) {
        return fail("PDO mapping of " + std::to_string(bytes()) + " bytes exceeds 8");
    }
    return true;
}

int pack_pdo(const PdoMapping& m, const uint32_t* values, CanFrame* out)
{
    if (!m.valid(nullptr)) {
        return -EINVAL;
    }
    *out = CanFrame {};
    out->id = m.cob_id;
    std::size_t pos = 0;
    for (std::size_t i = 0; i < m.count; ++i) {
        const std::size_t n = m.entries[i].bits / 8;
        for (std::size_t b = 0; b < n; ++b) {
            out->data[pos++] = static_cast<uint8_t>(values[i] >> (8 * b));
        }
    }
    out->len = static_cast<uint8_t>(pos);
    return 0;
}

int unpack_pdo(const PdoMapping& m, const CanFrame& f, uint32_t* values)
{
    if (f.id != m.cob_id || f.extended || f.rtr || f.error || !m.valid(nullptr)) {
        return -EINVAL;
    }
    if (f.len < m.bytes()) {
        return -EMSGSIZE;
    }
    std::size_t pos = 0;
    for (std::size_t i = 0; i < m.count; ++i) {
        const std::size_t n = m.entries[i].bits / 8;
        uint32_t v = 0;
        for (std::size_t b = 0; b < n; ++b) {
            v |= static_cast<uint32_t>(f.data[pos++]) << (8 * b);
        }
        values[i] = v;
    }
    return 0;
}

int32_t sign_extend(uint32_t raw, uint8_t bits)
{
    if (bits >= 32) {
        return static_cast<int32_t>(raw);
    }
    const uint32_t sign = 1u << (bits - 1);
    const uint32_t mask = (1u << bits) - 1;
    raw &= mask;
    return static_cast<int32_t>((raw ^ sign) - sign);
}

std::vector<SdoWrite> pdo_config_writes(bool tpdo, int pdo, const PdoMapping& m, uint8_t transmission_type)
{
    const uint16_t comm = static_cast<uint16_t>((tpdo ? 0x1800 : 0x1400) + pdo);
    const uint16_t map = static_cast<uint16_t>((tpdo ? 0x1A00 : 0x1600) + pdo);
    constexpr uint32_t kInvalid = 0x80000000u;
    std::vector<SdoWrite> w;
    w.push_back({comm, 1, m.cob_id | kInvalid, 4});
    w.push_back({comm, 2, transmission_type, 1});
    w.push_back({map, 0, 0, 1});
    for (std::size_t i = 0; i < m.count; ++i) {
        w.push_back({map, static_cast<uint8_t>(i + 1), m.entries[i].word(), 4});
    }
    w.push_back({map, 0, m.count, 1});
    w.push_back({comm, 1, m.cob_id, 4});
    return w;
}

} // namespace ocellus::canopen
