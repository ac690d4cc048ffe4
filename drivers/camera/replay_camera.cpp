#include "camera/replay_camera.h"

#include "recording/asl.h"

#include <system_error>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <algorithm>
#include <array>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <fcntl.h>
#include <filesystem>
#include <map>
#include <mutex>
#include <thread>
#include <unistd.h>
#include <vector>

namespace ocellus {

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr double kNsPerSecond = 1e9;
constexpr int kMaxBuffers = 64;
constexpr uint64_t kMaxPreloadBytes = uint64_t {2} << 30;
constexpr std::size_t kMaxImageFileBytes = std::size_t {256} << 20;

int imread_flags(PixelFormat format)
{
    switch (format) {
    case PixelFormat::Grey16: return cv::IMREAD_ANYDEPTH | cv::IMREAD_IGNORE_ORIENTATION;
    case PixelFormat::Bgr8: return cv::IMREAD_COLOR | cv::IMREAD_IGNORE_ORIENTATION;
    default: return cv::IMREAD_GRAYSCALE | cv::IMREAD_IGNORE_ORIENTATION;
    }
}

// The pool format for a decoded first frame (decoded with IMREAD_UNCHANGED).
PixelFormat format_of(const cv::Mat& m)
{
    if (m.channels() == 1) {
        return m.depth() == CV_16U ? PixelFormat::Grey16 : PixelFormat::Grey8;
    }
    return PixelFormat::Bgr8;
}

// Converts any decoded image to the pool format into `dst` (which keeps its memory when the size
// matches). Returns false when the size differs or the image cannot be converted.
bool convert_into(const cv::Mat& src, PixelFormat format, cv::Mat& dst)
{
    if (src.empty() || src.cols != dst.cols || src.rows != dst.rows) {
        return false;
    }
    const uchar* before = dst.data;
    try {
        cv::Mat tmp;
        const cv::Mat* s = &src;
        if (src.depth() != CV_8U && format != PixelFormat::Grey16) {
            src.convertTo(tmp, CV_8U, 1.0 / 256.0);
            s = &tmp;
        }
        switch (format) {
        case PixelFormat::Grey8:
        case PixelFormat::Grey16:
            if (s->channels() == 1) {
                s->copyTo(dst);
            } else {
                cv::cvtColor(*s, dst, s->channels() == 4 ? cv::COLOR_BGRA2GRAY : cv::COLOR_BGR2GRAY);
            }
            break;
        default:
            if (s->channels() == 3) {
                s->copyTo(dst);
            } else {
                cv::cvtColor(*s, dst, s->channels() == 4 ? cv::COLOR_BGRA2BGR : cv::COLOR_GRAY2BGR);
            }
            break;
        }
    } catch (const cv::Exception&) {
        return false;
    }
    return dst.data == before && dst.type() == mat_type(format);
}

// Reads a whole file into `buf` (keeping its capacity). 0 or -errno.
int read_file(const std::string& path, std::vector<uchar>& buf)
{
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        return -errno;
    }
    buf.clear();
    constexpr std::size_t kChunk = 1 << 16;
    for (;;) {
        const std::size_t old = buf.size();
        if (old > kMaxImageFileBytes) {
            ::close(fd);
            return -EFBIG;
        }
        buf.resize(old + kChunk);
        const ssize_t n = ::read(fd, buf.data() + old, kChunk);
        if (n < 0) {
            if (errno == EINTR) {
                buf.resize(old);
                continue;
            }
            const int err = errno;
            ::close(fd);
            return -err;
        }
        buf.resize(old + static_cast<std::size_t>(n));
        if (n == 0) {
            break;
        }
    }
    ::close(fd);
    return 0;
}

} // namespace

// One step of the replay plan, in delivery order.
struct PlanItem {
    enum class Kind : uint8_t { Capture, Corrupt, Unpaired };
    Kind kind = Kind::Capture;
    int64_t t_ns = 0;
    std::array<std::string, kMaxCameras> path; // image files (ASL, image pairs)
    std::array<std::string, kMaxCameras> where; // "<index file>:<line>" for messages
    std::string problem; // Corrupt / Unpaired: what is wrong
    std::array<cv::Mat, kMaxCameras> preloaded; // with preload
};

struct ReplayCamera::Impl {
    ReplayOptions options;
    CameraInfo info;
    std::string last_error;

    std::vector<PlanItem> plan; // ASL and image pairs, and preloaded videos
    cv::VideoCapture video;
    cv::Mat video_frame;
    int64_t video_frame_count = 0;
    double video_fps = 0;
    int64_t video_index = 0;

    std::unique_ptr<FramePool> pools[kMaxCameras];
    std::vector<uchar> file_buf;

    std::size_t position = 0; // next plan item
    int64_t loops = 0; // completed passes
    int64_t pass_offset_ns = 0; // added to recorded timestamps in the current pass
    int64_t pass_span_ns = 0; // last - first timestamp of one pass, plus one period
    int64_t delivered_in_pass = 0;
    uint64_t sequence = 0;
    Clock::time_point wall0;
    int64_t t0_ns = 0;

    mutable std::mutex counters_mutex;
    CameraCounters counters;

    // The one-byte members last, together (no padding between the larger ones).
    ReplayInput kind = ReplayInput::Asl;
    DeviceState state = DeviceState::Closed;
    bool video_streamed = false; // a video decoded in next()
    bool video_ended = false;
    bool paced = false; // realtime: the wall clock origin is set

    void count(uint64_t CameraCounters::*field, uint64_t n = 1)
    {
        std::lock_guard lock(counters_mutex);
        counters.*field += n;
    }

    int fail_io(std::string why)
    {
        last_error = std::move(why);
        count(&CameraCounters::errors);
        state = DeviceState::Faulted;
        return -EIO;
    }

    int64_t period_ns() const
    {
        const double rate = info.rate_hz > 0 ? info.rate_hz : options.rate_hz;
        return rate > 0 ? static_cast<int64_t>(std::llround(kNsPerSecond / rate)) : 0;
    }

    // Decodes image `path` into `dst`: a pool buffer (the pixels are copied in, its geometry must
    // match), or an empty Mat that receives a fresh image. Returns an empty string or the reason.
    // (cv::imdecode cannot decode into the pool buffer itself: it leaves a given Mat untouched when
    // no decoder recognises the data, so a failure would look like success.)
    std::string decode_file(const std::string& path, PixelFormat format, cv::Mat& dst)
    {
        const int rc = read_file(path, file_buf);
        if (rc != 0) {
            return path + ": cannot read: " + std::generic_category().message(-rc);
        }
        if (file_buf.empty()) {
            return path + ": empty file";
        }
        cv::Mat decoded;
        try {
            decoded = cv::imdecode(file_buf, imread_flags(format));
        } catch (const cv::Exception& e) {
            return path + ": cannot decode: " + e.err;
        }
        if (decoded.empty()) {
            return path + ": cannot decode (truncated or not an image)";
        }
        if (dst.empty()) {
            dst = decoded;
            return {};
        }
        if (decoded.rows != dst.rows || decoded.cols != dst.cols) {
            return path + ": size " + std::to_string(decoded.cols) + "x" + std::to_string(decoded.rows) +
                " differs from the first frame's " + std::to_string(dst.cols) + "x" + std::to_string(dst.rows);
        }
        if (!convert_into(decoded, format, dst)) {
            return path + ": cannot convert to " + std::string(to_string(format));
        }
        return {};
    }
};

namespace {

bool is_image_name(const std::string& name)
{
    std::string lower = name;
    std::transform(lower.begin(), lower.end(), lower.begin(), [](unsigned char c) { return std::tolower(c); });
    const auto ends = [&lower](std::string_view s) {
        return lower.size() >= s.size() && lower.compare(lower.size() - s.size(), s.size(), s) == 0;
    };
    return ends(".png") || ends(".jpg") || ends(".jpeg");
}

std::string where(const std::string& file, int line)
{
    return file + ":" + std::to_string(line);
}

// Builds the plan of an ASL recording. Returns false with the reason when cam0 has no index.
bool plan_asl(ReplayCamera::Impl& r, const std::string& root, std::string* why)
{
    const int cameras = fs::exists(root + "/cam1/data.csv") ? 2 : 1;
    r.info.cameras = cameras;
    asl::IndexFile index[kMaxCameras];
    std::string index_path[kMaxCameras];
    for (int c = 0; c < cameras; ++c) {
        const std::string cam = root + "/cam" + std::to_string(c);
        index_path[c] = cam + "/data.csv";
        std::string text;
        if (!asl::read_text_file(index_path[c], &text, why)) {
            return false;
        }
        index[c] = asl::parse_index(text, index_path[c]);
        std::string yaml;
        std::string yaml_why;
        const std::string yaml_path = cam + "/sensor.yaml";
        if (fs::exists(yaml_path)) {
            asl::SensorInfo sensor;
            if (asl::read_text_file(yaml_path, &yaml, &yaml_why) &&
                asl::parse_sensor_yaml(yaml, yaml_path, &sensor, &yaml_why)) {
                r.info.calibration[c] = sensor.calibration;
                if (c == 0) {
                    r.info.rate_hz = sensor.rate_hz;
                }
            } else if (!r.options.skip_corrupt) {
                *why = yaml_why;
                return false;
            } else {
                r.last_error = yaml_why + " (ignored)";
            }
        }
    }

    // Items keyed by (anchor timestamp, order): a capture at t sorts before the problems found after
    // it in either index, which sort before the next capture.
    struct Keyed {
        int64_t t;
        int order;
        PlanItem item;
    };
    std::vector<Keyed> keyed;
    std::map<int64_t, const asl::IndexEntry*> right;
    if (cameras == 2) {
        for (const asl::IndexEntry& e : index[1].entries) {
            right.emplace(e.t_ns, &e);
        }
    }
    std::map<int64_t, bool> left;
    for (const asl::IndexEntry& e : index[0].entries) {
        left.emplace(e.t_ns, true);
    }
    for (int c = 0; c < cameras; ++c) {
        const std::string data = root + "/cam" + std::to_string(c) + "/data/";
        std::size_t p = 0;
        int64_t anchor = INT64_MIN;
        const auto emit_problems_before = [&](int line) {
            while (p < index[c].problems.size() && index[c].problems[p].line < line) {
                PlanItem item;
                item.kind = PlanItem::Kind::Corrupt;
                item.problem = index[c].problems[p].to_string();
                keyed.push_back({anchor, 1, std::move(item)});
                ++p;
            }
        };
        for (const asl::IndexEntry& e : index[c].entries) {
            emit_problems_before(e.line);
            anchor = e.t_ns;
            PlanItem item;
            item.t_ns = e.t_ns;
            if (c == 0) {
                item.path[0] = data + e.filename;
                item.where[0] = where(index_path[0], e.line);
                if (cameras == 2) {
                    const auto it = right.find(e.t_ns);
                    if (it == right.end()) {
                        item.kind = PlanItem::Kind::Unpaired;
                        item.problem = item.where[0] + ": no cam1 frame at " + std::to_string(e.t_ns);
                    } else {
                        item.path[1] = root + "/cam1/data/" + it->second->filename;
                        item.where[1] = where(index_path[1], it->second->line);
                    }
                }
                keyed.push_back({e.t_ns, 0, std::move(item)});
            } else if (left.find(e.t_ns) == left.end()) {
                item.kind = PlanItem::Kind::Unpaired;
                item.problem = where(index_path[1], e.line) + ": no cam0 frame at " + std::to_string(e.t_ns);
                keyed.push_back({e.t_ns, 0, std::move(item)});
            }
        }
        emit_problems_before(INT32_MAX);
    }
    std::stable_sort(keyed.begin(), keyed.end(),
        [](const Keyed& a, const Keyed& b) { return a.t != b.t ? a.t < b.t : a.order < b.order; });
    r.plan.reserve(keyed.size());
    for (Keyed& k : keyed) {
        r.plan.push_back(std::move(k.item));
    }
    return true;
}

bool plan_image_pairs(ReplayCamera::Impl& r, const std::string& dir, std::string* why)
{
    std::vector<std::string> lefts;
    std::error_code ec;
    for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
        const std::string name = e.path().filename().string();
        if (name.rfind("left", 0) == 0 && is_image_name(name) && e.is_regular_file(ec)) {
            lefts.push_back(name);
        }
    }
    if (ec) {
        *why = dir + ": " + ec.message();
        return false;
    }
    if (lefts.empty()) {
        *why = dir + ": no cam0/data.csv, mav0/cam0/data.csv or left*.png|jpg images: not a recording";
        return false;
    }
    std::sort(lefts.begin(), lefts.end());
    r.info.cameras = 2;
    r.info.rate_hz = r.options.rate_hz;
    const int64_t period = r.period_ns();
    int64_t i = 0;
    for (const std::string& name : lefts) {
        PlanItem item;
        item.t_ns = i++ * period;
        const std::string right = "right" + name.substr(4);
        item.path[0] = (dir + "/").append(name);
        item.path[1] = (dir + "/").append(right);
        item.where[0] = item.path[0];
        item.where[1] = item.path[1];
        if (!fs::exists(item.path[1], ec)) {
            item.kind = PlanItem::Kind::Unpaired;
            item.problem = item.path[0] + ": no " + right;
        }
        r.plan.push_back(std::move(item));
    }
    return true;
}

} // namespace

ReplayCamera::ReplayCamera(std::unique_ptr<Impl> impl) : impl_(std::move(impl))
{
}
ReplayCamera::~ReplayCamera()
{
    // Release decoded memory before the pools check for outstanding handles.
    impl_->plan.clear();
}

const CameraInfo& ReplayCamera::info() const
{
    return impl_->info;
}
DeviceState ReplayCamera::state() const
{
    return impl_->state;
}
const std::string& ReplayCamera::last_error() const
{
    return impl_->last_error;
}
ReplayInput ReplayCamera::input_kind() const
{
    return impl_->kind;
}

CameraCounters ReplayCamera::counters() const
{
    std::lock_guard lock(impl_->counters_mutex);
    return impl_->counters;
}

int ReplayCamera::pool_size() const
{
    return impl_->pools[0] ? impl_->pools[0]->size() : 0;
}
int ReplayCamera::pool_free(int camera) const
{
    return camera >= 0 && camera < impl_->info.cameras ? impl_->pools[camera]->free_count() : 0;
}
const uint8_t* ReplayCamera::pool_buffer(int camera, int index) const
{
    return camera >= 0 && camera < impl_->info.cameras ? impl_->pools[camera]->buffer_data(index) : nullptr;
}

int64_t ReplayCamera::capture_count() const
{
    const Impl& r = *impl_;
    if (r.options.loop && r.options.max_frames > 0) {
        return r.options.max_frames;
    }
    int64_t n = 0;
    if (r.video_streamed) {
        n = r.video_frame_count;
    } else {
        for (const PlanItem& item : r.plan) {
            n += item.kind == PlanItem::Kind::Capture ? 1 : 0;
        }
    }
    return r.options.max_frames > 0 ? std::min(n, r.options.max_frames) : n;
}

int ReplayCamera::start()
{
    Impl& r = *impl_;
    if (r.state == DeviceState::Streaming) {
        return 0;
    }
    if (r.state != DeviceState::Configured) {
        r.last_error = r.info.name + ": start() in state " + to_string(r.state);
        return -EINVAL;
    }
    r.state = DeviceState::Streaming;
    r.paced = false;
    return 0;
}

void ReplayCamera::stop()
{
    if (impl_->state == DeviceState::Streaming) {
        impl_->state = DeviceState::Configured;
    }
}

int ReplayCamera::next(Capture& out, int timeout_ms)
{
    Impl& r = *impl_;
    if (r.state == DeviceState::Faulted) {
        return -EIO;
    }
    if (r.state != DeviceState::Streaming) {
        r.last_error = r.info.name + ": next() in state " + to_string(r.state);
        return -EINVAL;
    }
    const bool forever = timeout_ms < 0;
    const Clock::time_point deadline = Clock::now() + std::chrono::milliseconds(forever ? 0 : timeout_ms);
    const auto timed_out = [&r] {
        r.count(&CameraCounters::timeouts);
        return -EAGAIN;
    };
    const int64_t delivered = static_cast<int64_t>(r.counters.captures);
    if (r.options.max_frames > 0 && delivered >= r.options.max_frames) {
        return -ENODATA;
    }

    for (;;) {
        // End of a pass: loop or finish.
        const bool at_end = r.video_streamed
            ? (r.video_ended || (r.video_frame_count > 0 && r.video_index >= r.video_frame_count))
            : r.position >= r.plan.size();
        if (at_end) {
            if (!r.options.loop || r.delivered_in_pass == 0) {
                return -ENODATA;
            }
            r.position = 0;
            ++r.loops;
            r.pass_offset_ns += r.pass_span_ns;
            r.delivered_in_pass = 0;
            if (r.video_streamed) {
                try {
                    r.video.open(r.options.input, cv::CAP_FFMPEG);
                } catch (const cv::Exception& e) {
                    return r.fail_io(r.info.name + ": cannot reopen the video: " + e.err);
                }
                r.video_index = 0;
                r.video_ended = false;
            }
            continue;
        }

        int64_t t_ns = 0;
        const PlanItem* item = nullptr;
        if (r.video_streamed) {
            t_ns = static_cast<int64_t>(std::llround(static_cast<double>(r.video_index) * kNsPerSecond / r.video_fps));
        } else {
            item = &r.plan[r.position];
            if (item->kind == PlanItem::Kind::Unpaired) {
                r.count(&CameraCounters::drops);
                ++r.sequence;
                ++r.position;
                continue;
            }
            if (item->kind == PlanItem::Kind::Corrupt) {
                if (!r.options.skip_corrupt) {
                    return r.fail_io(item->problem);
                }
                r.last_error = item->problem;
                r.count(&CameraCounters::skipped);
                ++r.position;
                continue;
            }
            t_ns = item->t_ns;
        }
        t_ns += r.pass_offset_ns;

        // Pacing at the recorded timestamps.
        // The first capture after start() comes at once and sets the origin.
        if (r.options.realtime && r.paced) {
            const Clock::time_point due = r.wall0 + std::chrono::nanoseconds(t_ns - r.t0_ns);
            if (!forever && due > deadline) {
                std::this_thread::sleep_until(deadline);
                return timed_out();
            }
            std::this_thread::sleep_until(due);
        }

        // Buffers: wait for the pool rather than drop.
        cv::Mat pixels[kMaxCameras];
        Frame frames[kMaxCameras];
        for (int c = 0; c < r.info.cameras; ++c) {
            frames[c] =
                r.pools[c]->acquire_wait(&pixels[c], r.sequence, t_ns, forever ? Clock::time_point::max() : deadline);
            if (!frames[c]) {
                return timed_out(); // handles already taken go back to the pool here
            }
        }

        // Fill them.
        std::string problem;
        if (r.video_streamed) {
            bool ok = false;
            try {
                ok = r.video.read(r.video_frame);
            } catch (const cv::Exception&) {
                ok = false;
            }
            if (!ok || r.video_frame.empty()) {
                // The end, even if the container announced more frames than it holds.
                r.video_ended = true;
                r.video_frame_count = r.video_index;
                continue;
            }
            ++r.video_index;
            if (!convert_into(r.video_frame, r.info.format, pixels[0])) {
                problem = r.info.name + ": frame " + std::to_string(r.video_index - 1) + ": size " +
                    std::to_string(r.video_frame.cols) + "x" + std::to_string(r.video_frame.rows) +
                    " differs from the first frame's";
            }
        } else {
            for (int c = 0; c < r.info.cameras && problem.empty(); ++c) {
                if (r.options.preload) {
                    if (!convert_into(item->preloaded[c], r.info.format, pixels[c])) {
                        problem = item->where[c] + ": " + item->path[c] + ": cannot use the image";
                    }
                } else {
                    const std::string why = r.decode_file(item->path[c], r.info.format, pixels[c]);
                    if (!why.empty()) {
                        problem = item->where[c] + ": " + why;
                    }
                }
            }
            ++r.position;
        }
        if (!problem.empty()) {
            if (!r.options.skip_corrupt) {
                return r.fail_io(problem);
            }
            r.last_error = problem;
            r.count(&CameraCounters::skipped);
            continue; // the handles go back to the pool
        }

        out.reset();
        for (int c = 0; c < r.info.cameras; ++c) {
            out.frames[static_cast<std::size_t>(c)] = std::move(frames[c]);
        }
        out.cameras = r.info.cameras;
        out.sequence = r.sequence++;
        out.t_ns = t_ns;
        ++r.delivered_in_pass;
        r.count(&CameraCounters::captures);
        if (r.options.realtime && !r.paced) {
            r.paced = true;
            r.wall0 = Clock::now();
            r.t0_ns = t_ns;
        }
        return 0;
    }
}

namespace {

// Finds the geometry and format of the first decodable frame of camera `c` of the plan.
bool probe_plan(ReplayCamera::Impl& r, int c, int* width, int* height, PixelFormat* format)
{
    for (const PlanItem& item : r.plan) {
        if (item.kind != PlanItem::Kind::Capture) {
            continue;
        }
        cv::Mat m;
        std::vector<uchar> buf;
        if (read_file(item.path[c], buf) != 0 || buf.empty()) {
            continue;
        }
        try {
            m = cv::imdecode(buf, cv::IMREAD_UNCHANGED | cv::IMREAD_IGNORE_ORIENTATION);
        } catch (const cv::Exception&) {
            continue;
        }
        if (m.empty()) {
            continue;
        }
        *width = m.cols;
        *height = m.rows;
        *format = format_of(m);
        return true;
    }
    return false;
}

} // namespace

std::unique_ptr<Camera> open_replay_camera(const ReplayOptions& options, std::string* why)
{
    std::string local_why;
    std::string& reason = why != nullptr ? *why : local_why;
    auto r = std::make_unique<ReplayCamera::Impl>();
    r->options = options;
    r->info.name = options.input;
    if (options.input.empty()) {
        reason = "replay input not set";
        return nullptr;
    }
    if (options.buffers < 1 || options.buffers > kMaxBuffers) {
        reason = options.input + ": buffers must be in 1.." + std::to_string(kMaxBuffers);
        return nullptr;
    }
    if (!(options.rate_hz > 0) || !std::isfinite(options.rate_hz)) {
        reason = options.input + ": rate_hz must be positive";
        return nullptr;
    }
    std::error_code ec;
    const fs::file_status status = fs::status(options.input, ec);
    if (ec || !fs::exists(status)) {
        reason = options.input + ": no such file or folder";
        return nullptr;
    }

    int width[kMaxCameras] = {0, 0};
    int height[kMaxCameras] = {0, 0};
    PixelFormat format[kMaxCameras] = {PixelFormat::Grey8, PixelFormat::Grey8};

    if (fs::is_directory(status)) {
        std::string root = options.input;
        if (!fs::exists(root + "/cam0/data.csv") && fs::exists(root + "/mav0/cam0/data.csv")) {
            root += "/mav0";
        }
        if (fs::exists(root + "/cam0/data.csv")) {
            r->kind = ReplayInput::Asl;
            if (!plan_asl(*r, root, &reason)) {
                return nullptr;
            }
        } else {
            r->kind = ReplayInput::ImagePairs;
            if (!plan_image_pairs(*r, options.input, &reason)) {
                return nullptr;
            }
        }
        for (int c = 0; c < r->info.cameras; ++c) {
            if (!probe_plan(*r, c, &width[c], &height[c], &format[c])) {
                reason = options.input + ": no readable cam" + std::to_string(c) + " image";
                return nullptr;
            }
        }
        if (r->info.rate_hz <= 0) {
            // No sensor.yaml: the mean rate of the index.
            int64_t first = -1;
            int64_t last = -1;
            int64_t n = 0;
            for (const PlanItem& item : r->plan) {
                if (item.kind == PlanItem::Kind::Capture) {
                    first = first < 0 ? item.t_ns : first;
                    last = item.t_ns;
                    ++n;
                }
            }
            r->info.rate_hz = n > 1 && last > first
                ? static_cast<double>(n - 1) * kNsPerSecond / static_cast<double>(last - first)
                : 0.0;
        }
    } else {
        r->kind = ReplayInput::Video;
        try {
            if (!r->video.open(options.input, cv::CAP_FFMPEG)) {
                reason = options.input + ": cannot open as a video";
                return nullptr;
            }
            r->video_fps = r->video.get(cv::CAP_PROP_FPS);
            r->video_frame_count = static_cast<int64_t>(r->video.get(cv::CAP_PROP_FRAME_COUNT));
            if (!(r->video_fps > 0) || !std::isfinite(r->video_fps)) {
                r->video_fps = options.rate_hz;
            }
            if (r->video_frame_count < 0) {
                r->video_frame_count = 0;
            }
            if (!r->video.read(r->video_frame) || r->video_frame.empty()) {
                reason = options.input + ": no readable frame";
                return nullptr;
            }
            r->video.open(options.input, cv::CAP_FFMPEG); // back to the first frame, portably
        } catch (const cv::Exception& e) {
            reason = options.input + ": cannot open as a video: " + e.err;
            return nullptr;
        }
        r->info.cameras = 1;
        r->info.rate_hz = r->video_fps;
        width[0] = r->video_frame.cols;
        height[0] = r->video_frame.rows;
        format[0] = PixelFormat::Bgr8;
        r->video_streamed = true;
        if (options.preload) {
            // Decode the frames into plan items; from then on the video is replayed like a folder.
            int64_t i = 0;
            uint64_t bytes = 0;
            for (;;) {
                if (options.max_frames > 0 && i >= options.max_frames) {
                    break;
                }
                cv::Mat m;
                if (!r->video.read(m) || m.empty()) {
                    break;
                }
                bytes += m.total() * m.elemSize();
                if (bytes > kMaxPreloadBytes) {
                    reason = options.input + ": too large to preload; set max_frames";
                    return nullptr;
                }
                PlanItem item;
                item.t_ns = static_cast<int64_t>(std::llround(static_cast<double>(i) * kNsPerSecond / r->video_fps));
                item.where[0] = options.input + ": frame " + std::to_string(i);
                item.path[0] = options.input;
                item.preloaded[0] = std::move(m);
                r->plan.push_back(std::move(item));
                ++i;
            }
            r->video_streamed = false;
            r->video.release();
        }
    }
    r->info.width = width[0];
    r->info.height = height[0];
    r->info.format = format[0];
    if (r->info.cameras == 2 && (width[1] != width[0] || height[1] != height[0] || format[1] != format[0])) {
        reason = options.input + ": cam1 images (" + std::to_string(width[1]) + "x" + std::to_string(height[1]) +
            ") differ from cam0's (" + std::to_string(width[0]) + "x" + std::to_string(height[0]) + ")";
        return nullptr;
    }

    // Preload image files.
    if (options.preload && r->kind != ReplayInput::Video) {
        uint64_t bytes = 0;
        int64_t kept = 0;
        for (PlanItem& item : r->plan) {
            if (item.kind != PlanItem::Kind::Capture) {
                continue;
            }
            if (options.max_frames > 0 && !options.loop && kept >= options.max_frames) {
                break;
            }
            for (int c = 0; c < r->info.cameras && item.kind == PlanItem::Kind::Capture; ++c) {
                cv::Mat m;
                const std::string problem = r->decode_file(item.path[c], r->info.format, m);
                if (!problem.empty()) {
                    item.kind = PlanItem::Kind::Corrupt;
                    item.problem = item.where[c] + ": " + problem;
                    continue;
                }
                if (m.cols != width[0] || m.rows != height[0]) {
                    item.kind = PlanItem::Kind::Corrupt;
                    item.problem = item.where[c] + ": " + item.path[c] + ": size " + std::to_string(m.cols) + "x" +
                        std::to_string(m.rows) + " differs from the first frame's " + std::to_string(width[0]) + "x" +
                        std::to_string(height[0]);
                    continue;
                }
                bytes += m.total() * m.elemSize();
                if (bytes > kMaxPreloadBytes) {
                    reason = options.input + ": too large to preload; set max_frames";
                    return nullptr;
                }
                item.preloaded[c] = std::move(m);
            }
            kept += item.kind == PlanItem::Kind::Capture ? 1 : 0;
        }
    }

    // Span of one pass, for timestamps that keep increasing across loops.
    const int64_t period = std::max<int64_t>(1, r->period_ns());
    if (r->video_streamed) {
        r->pass_span_ns =
            static_cast<int64_t>(std::llround(static_cast<double>(r->video_frame_count) * kNsPerSecond / r->video_fps));
    } else {
        int64_t first = INT64_MIN;
        int64_t last = INT64_MIN;
        for (const PlanItem& item : r->plan) {
            if (item.kind == PlanItem::Kind::Capture) {
                first = first == INT64_MIN ? item.t_ns : first;
                last = item.t_ns;
            }
        }
        r->pass_span_ns = first == INT64_MIN ? period : last - first + period;
    }
    r->pass_span_ns = std::max<int64_t>(r->pass_span_ns, period);

    try {
        for (int c = 0; c < r->info.cameras; ++c) {
            r->pools[c] = std::make_unique<FramePool>(options.buffers, width[c], height[c], format[c]);
        }
    } catch (const std::exception& e) {
        reason = options.input + ": cannot allocate the frame pool: " + e.what();
        return nullptr;
    }
    r->state = DeviceState::Configured;
    return std::make_unique<ReplayCamera>(std::move(r));
}

int64_t replay_capture_count(const Camera& camera)
{
    const auto* replay = dynamic_cast<const ReplayCamera*>(&camera);
    return replay != nullptr ? replay->capture_count() : -1;
}

} // namespace ocellus
