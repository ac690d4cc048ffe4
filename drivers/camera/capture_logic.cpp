#include "camera/capture_logic.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cstdlib>

namespace ocellus {

std::string fourcc_name(uint32_t code)
{
    std::string name;
    for (int i = 0; i < 4; ++i) {
        const char c = static_cast<char>((code >> (8 * i)) & 0xff);
        if (c != ' ' && c != '\0') {
            name += std::isprint(static_cast<unsigned char>(c)) ? c : '?';
        }
    }
    return name;
}

const std::vector<CaptureFormat>& capture_formats()
{
    static const std::vector<CaptureFormat> formats = {
        {fourcc("GREY"), PixelFormat::Grey8, false},
        {fourcc("Y16 "), PixelFormat::Grey16, false},
        {fourcc("YUYV"), PixelFormat::Yuyv, false},
        {fourcc("NV12"), PixelFormat::Nv12, false},
        {fourcc("MJPG"), PixelFormat::Bgr8, true},
    };
    return formats;
}

std::optional<CaptureFormat> negotiate_format(
    std::string_view wanted, const std::vector<uint32_t>& offered, std::string* why)
{
    const auto is_offered = [&](uint32_t code) {
        return std::find(offered.begin(), offered.end(), code) != offered.end();
    };
    std::string offered_names;
    for (uint32_t code : offered) {
        offered_names += (offered_names.empty() ? "" : " ") + fourcc_name(code);
    }
    if (offered_names.empty()) {
        offered_names = "nothing";
    }
    if (wanted == "auto") {
        for (const CaptureFormat& f : capture_formats()) {
            if (is_offered(f.fourcc)) {
                return f;
            }
        }
        *why = "the device offers none of GREY Y16 YUYV NV12 MJPG (it offers " + offered_names + ")";
        return std::nullopt;
    }
    for (const CaptureFormat& f : capture_formats()) {
        if (fourcc_name(f.fourcc) == wanted) {
            if (is_offered(f.fourcc)) {
                return f;
            }
            *why = "format " + std::string(wanted) + " is not offered by the device (it offers " + offered_names + ")";
            return std::nullopt;
        }
    }
    *why = "format " + std::string(wanted) + " is not one Ocellus captures (GREY Y16 YUYV NV12 MJPG or auto)";
    return std::nullopt;
}

uint64_t SequenceTracker::update(uint32_t sequence)
{
    uint64_t gap = 0;
    if (started_) {
        if (sequence > last_) {
            gap = static_cast<uint64_t>(sequence - last_ - 1);
        } else {
            ++restarts_; // repeated or restarted count: not a loss we can measure
        }
    }
    started_ = true;
    last_ = sequence;
    drops_ += gap;
    return gap;
}

int Backoff::delay_ms(int attempt) const
{
    int64_t delay = std::max(initial_ms, 1);
    for (int i = 0; i < attempt && delay < max_ms; ++i) {
        delay *= 2;
    }
    return static_cast<int>(std::min<int64_t>(delay, max_ms));
}

namespace {
std::string_view trim(std::string_view s)
{
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front()))) {
        s.remove_prefix(1);
    }
    while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back()))) {
        s.remove_suffix(1);
    }
    return s;
}

bool parse_int(std::string_view s, int64_t* out)
{
    int base = 10;
    bool negative = false;
    if (!s.empty() && (s[0] == '-' || s[0] == '+')) {
        negative = s[0] == '-';
        s.remove_prefix(1);
    }
    if (s.size() > 2 && s[0] == '0' && (s[1] == 'x' || s[1] == 'X')) {
        base = 16;
        s.remove_prefix(2);
    }
    if (s.empty()) {
        return false;
    }
    int64_t v = 0;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v, base);
    if (ec != std::errc() || end != s.data() + s.size()) {
        return false;
    }
    *out = negative ? -v : v;
    return true;
}
} // namespace

std::string control_key(std::string_view driver_name)
{
    std::string key;
    bool pending_sep = false;
    for (char c : driver_name) {
        if (std::isalnum(static_cast<unsigned char>(c))) {
            if (pending_sep && !key.empty()) {
                key += '_';
            }
            pending_sep = false;
            key += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        } else {
            pending_sep = true;
        }
    }
    return key;
}

bool parse_controls(std::string_view text, std::vector<ControlSetting>* out, std::string* why)
{
    out->clear();
    while (!trim(text).empty()) {
        const size_t comma = text.find(',');
        const std::string_view entry = trim(text.substr(0, comma));
        text = comma == std::string_view::npos ? std::string_view {} : text.substr(comma + 1);
        const size_t eq = entry.find('=');
        if (eq == std::string_view::npos) {
            *why = "control \"" + std::string(entry) + "\" is not name=value";
            return false;
        }
        const std::string_view name = trim(entry.substr(0, eq));
        const std::string_view value = trim(entry.substr(eq + 1));
        ControlSetting setting;
        if (name.empty()) {
            *why = "control \"" + std::string(entry) + "\" has no name";
            return false;
        }
        if (!parse_int(value, &setting.value)) {
            *why = "control " + std::string(name) + ": value \"" + std::string(value) + "\" is not an integer";
            return false;
        }
        int64_t id = 0;
        if (std::isdigit(static_cast<unsigned char>(name[0])) && parse_int(name, &id)) {
            if (id <= 0 || id > 0xffffffffLL) {
                *why = "control id " + std::string(name) + " is out of range";
                return false;
            }
            setting.id = static_cast<uint32_t>(id);
        } else {
            setting.name = control_key(name);
        }
        out->push_back(setting);
    }
    return true;
}

bool StereoPairer::Ring::push(Entry e)
{
    const int cap = static_cast<int>(entries.size());
    if (count == cap) {
        return false;
    }
    entries[static_cast<size_t>((head + count) % cap)] = e;
    ++count;
    return true;
}

StereoPairer::Entry StereoPairer::Ring::pop()
{
    const Entry e = entries[static_cast<size_t>(head)];
    head = (head + 1) % static_cast<int>(entries.size());
    --count;
    return e;
}

StereoPairer::StereoPairer(int capacity, int64_t max_skew_ns) : max_skew_ns_(max_skew_ns)
{
    for (int s = 0; s < 2; ++s) {
        sides_[s].entries.resize(static_cast<size_t>(std::max(capacity, 1)));
        dropped_[s].entries.resize(static_cast<size_t>(std::max(capacity, 1)) + 1);
    }
}

void StereoPairer::drop_front(int side)
{
    const Entry e = sides_[side].pop();
    dropped_[side].push(e);
    ++unpaired_;
}

void StereoPairer::push(int side, int slot, int64_t t_ns)
{
    if (sides_[side].count == static_cast<int>(sides_[side].entries.size())) {
        drop_front(side);
    }
    sides_[side].push({slot, t_ns});
}

bool StereoPairer::pop_pair(Pair* pair)
{
    while (sides_[0].count > 0 && sides_[1].count > 0) {
        const Entry l = sides_[0].front();
        const Entry r = sides_[1].front();
        const int64_t skew = r.t_ns - l.t_ns;
        if (skew > max_skew_ns_) {
            drop_front(0); // left is too old for any right frame still to come
            continue;
        }
        if (-skew > max_skew_ns_) {
            drop_front(1);
            continue;
        }
        // Within the skew; but a later frame of one side may be closer still (the other side
        // skipped a frame). Prefer the closer one when it is already here.
        if (sides_[0].count > 1) {
            const Entry l2 =
                sides_[0]
                    .entries[static_cast<size_t>((sides_[0].head + 1) % static_cast<int>(sides_[0].entries.size()))];
            if (std::llabs(r.t_ns - l2.t_ns) < std::llabs(skew)) {
                drop_front(0);
                continue;
            }
        }
        if (sides_[1].count > 1) {
            const Entry r2 =
                sides_[1]
                    .entries[static_cast<size_t>((sides_[1].head + 1) % static_cast<int>(sides_[1].entries.size()))];
            if (std::llabs(r2.t_ns - l.t_ns) < std::llabs(skew)) {
                drop_front(1);
                continue;
            }
        }
        sides_[0].pop();
        sides_[1].pop();
        *pair = {l.slot, r.slot, skew};
        ++paired_;
        return true;
    }
    return false;
}

int StereoPairer::pop_unpaired(int* side)
{
    for (int s = 0; s < 2; ++s) {
        if (dropped_[s].count > 0) {
            *side = s;
            return dropped_[s].pop().slot;
        }
    }
    return -1;
}

bool split_side_by_side(const ImageView& whole, ImageView* left, ImageView* right)
{
    if (whole.empty() || whole.width % 2 != 0) {
        return false;
    }
    const int half = whole.width / 2;
    if ((whole.format == PixelFormat::Yuyv || whole.format == PixelFormat::Nv12) && half % 2 != 0) {
        return false;
    }
    *left = whole;
    left->width = half;
    *right = *left;
    right->data = whole.data + static_cast<ptrdiff_t>(half) * bytes_per_pixel(whole.format);
    return true;
}

} // namespace ocellus
