// The operator surface's HTTP server, built on Debian's cpp-httplib (see README "Operator surface"
// for why that library). Routing, limits and counting live here; the preview, the recorder, the
// metrics registry and the mode overlays are their own files.
//
// Limits: cpp-httplib serves each connection on one worker thread; the pool has http.max_connections
// threads, MJPEG streams may hold all but kReservedThreads of them, and connections arriving while
// more than max_connections wait are answered 503 at once (shed). Requests whose line and headers
// exceed http.max_request_bytes get 431, larger bodies 413 (cpp-httplib refuses lines over 8 KiB
// itself with 414 or 400). Only routes registered below exist: there is no file serving at all.

#include "http/surface.h"

#include "http/assets.h"
#include "http/overlay.h"
#include "http/preview.h"
#include "http/recorder.h"
#include "http/threads.h"
#include "runtime/log.h"
#include "version.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cctype>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <ctime>
#include <deque>
#include <filesystem>
#include <fstream>
#include <functional>
#include <httplib.h>
#include <thread>
#include <unistd.h>

namespace ocellus {

namespace {

using Clock = std::chrono::steady_clock;
using nlohmann::json;

constexpr int kReservedThreads = 4; // never taken by streams: the page, the API and /metrics
constexpr int kLogLines = 40;
constexpr std::size_t kLatencyRing = 4096;
constexpr std::size_t kStatusLatencySamples = 1024;
constexpr auto kStreamWait = std::chrono::milliseconds(1000);
constexpr auto kFpsWindow = std::chrono::seconds(1);
constexpr time_t kReadTimeout_s = 5;
constexpr time_t kWriteTimeout_s = 2;
constexpr time_t kKeepAliveTimeout_s = 5;
constexpr std::size_t kKeepAliveMaxCount = 1000;
constexpr int kMaxLatencyQuery = static_cast<int>(kLatencyRing);
constexpr std::size_t kMaxRecordingName = 64;
constexpr const char* kBoundary = "ocellusframe";
constexpr double kPercentile50 = 50.0;
constexpr double kPercentile99 = 99.0;
constexpr double kPercent = 100.0;

// Set by the pool worker before it serves a connection that arrived while the pool was full.
thread_local bool t_shed = false;

// cpp-httplib's task queue with a bound: `threads` workers at a lower CPU priority, and connections
// beyond `max_waiting` queued ones marked to be answered 503 instead of being served.
class BoundedPool final : public httplib::TaskQueue {
public:
    BoundedPool(std::size_t threads, std::size_t max_waiting, std::atomic<uint64_t>* shed) :
        max_waiting_(max_waiting), shed_(shed)
    {
        for (std::size_t i = 0; i < threads; ++i) {
            threads_.emplace_back([this] { work(); });
        }
    }

    void enqueue(std::function<void()> fn) override
    {
        {
            std::lock_guard lock(mutex_);
            const bool shed = jobs_.size() >= max_waiting_;
            if (shed) {
                shed_->fetch_add(1, std::memory_order_relaxed);
            }
            jobs_.push_back({std::move(fn), shed});
        }
        cond_.notify_one();
    }

    void shutdown() override
    {
        {
            std::lock_guard lock(mutex_);
            shutdown_ = true;
        }
        cond_.notify_all();
        for (std::thread& t : threads_) {
            t.join();
        }
    }

private:
    struct Job {
        std::function<void()> fn;
        bool shed = false;
    };

    void work()
    {
        lower_this_thread_priority();
        while (true) {
            Job job;
            {
                std::unique_lock lock(mutex_);
                cond_.wait(lock, [&] { return !jobs_.empty() || shutdown_; });
                if (jobs_.empty()) {
                    return;
                }
                job = std::move(jobs_.front());
                jobs_.pop_front();
            }
            t_shed = job.shed;
            job.fn();
            t_shed = false;
        }
    }

    const std::size_t max_waiting_;
    std::atomic<uint64_t>* shed_;
    std::vector<std::thread> threads_;
    std::deque<Job> jobs_;
    bool shutdown_ = false;
    std::mutex mutex_;
    std::condition_variable cond_;
};

// Responses counted by status code; codes outside the list count as "other".
constexpr std::array<int, 14> kCountedCodes = {200, 204, 400, 401, 403, 404, 405, 409, 413, 414, 431, 500, 503, 0};

std::size_t code_slot(int code)
{
    for (std::size_t i = 0; i + 1 < kCountedCodes.size(); ++i) {
        if (kCountedCodes[i] == code) {
            return i;
        }
    }
    return kCountedCodes.size() - 1;
}

double ms_between(Clock::time_point a, Clock::time_point b)
{
    return std::chrono::duration<double, std::milli>(b - a).count();
}

double percentile(std::vector<float> values, double p)
{
    if (values.empty()) {
        return 0.0;
    }
    const auto rank = static_cast<std::size_t>(std::ceil(p / kPercent * static_cast<double>(values.size())));
    const auto nth = values.begin() + static_cast<std::ptrdiff_t>(std::clamp<std::size_t>(rank, 1, values.size()) - 1);
    std::nth_element(values.begin(), nth, values.end());
    return *nth;
}

// Latest frame-path latencies: written by the frame thread, read by HTTP threads, lock-free.
class LatencyRing {
public:
    void push(double ms)
    {
        const uint64_t i = total_.load(std::memory_order_relaxed);
        ring_[i % kLatencyRing].store(static_cast<float>(ms), std::memory_order_relaxed);
        total_.store(i + 1, std::memory_order_release);
    }
    uint64_t total() const { return total_.load(std::memory_order_acquire); }
    // The newest `n` samples (fewer when fewer were recorded), oldest first.
    std::vector<float> last(std::size_t n) const
    {
        const uint64_t total = this->total();
        n = std::min<std::size_t>({n, kLatencyRing, static_cast<std::size_t>(total)});
        std::vector<float> out(n);
        for (std::size_t k = 0; k < n; ++k) {
            out[k] = ring_[(total - n + k) % kLatencyRing].load(std::memory_order_relaxed);
        }
        return out;
    }

private:
    std::array<std::atomic<float>, kLatencyRing> ring_ {};
    std::atomic<uint64_t> total_ {0};
};

std::string utc_stamp()
{
    const std::time_t now = std::time(nullptr);
    std::tm tm {};
    gmtime_r(&now, &tm);
    char text[32];
    std::strftime(text, sizeof text, "rec-%Y%m%dT%H%M%SZ", &tm);
    return text;
}

bool valid_recording_name(const std::string& name)
{
    if (name.empty() || name.size() > kMaxRecordingName || name[0] == '.') {
        return false;
    }
    return std::all_of(name.begin(), name.end(), [](char c) {
        return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' || c == '_' ||
            c == '.';
    });
}

uint64_t resident_bytes()
{
    std::ifstream statm("/proc/self/statm");
    uint64_t pages = 0;
    uint64_t resident = 0;
    if (!(statm >> pages >> resident)) {
        return 0;
    }
    return resident * static_cast<uint64_t>(::sysconf(_SC_PAGESIZE));
}

class Surface final : public OperatorSurface {
public:
    Surface(const Config& config, const CameraInfo& camera) : config_(config), camera_(camera)
    {
        recorder_ = std::make_unique<ApiRecorder>(camera, config.record.fsync);
    }

    ~Surface() override { stop(); }

    bool init(ModeProcessor& processor, std::string* why)
    {
        overlay_ = make_overlay(config_.general.mode, processor, why);
        if (!overlay_) {
            return false;
        }
        actions_ = overlay_->actions();
        // The mode's own stages (stereo, tracking, ...), fed on the frame thread from its recorders.
        for (const auto& [name, recorder] : processor.stage_timings()) {
            if (name == "process" || name == "observer" || name == "frame_path" || name == "preview_encode") {
                continue; // the surface's own names
            }
            auto stage = std::make_unique<ModeStage>();
            stage->name = name;
            stage->recorder = recorder;
            mode_stages_.push_back(std::move(stage));
        }
        if (!preview_.configure(camera_, config_.http.stream_fps, config_.http.jpeg_quality, overlay_.get(), why)) {
            return false;
        }
        max_streams_ = std::max(1, config_.http.max_connections - kReservedThreads);
        register_metrics();
        overlay_->register_metrics(metrics_);
        setup_server();
        const std::string& host = config_.http.bind_address;
        if (config_.http.port == 0) {
            port_ = server_.bind_to_any_port(host);
        } else {
            port_ = server_.bind_to_port(host, config_.http.port) ? config_.http.port : -1;
        }
        if (port_ <= 0) {
            *why = "http: cannot listen on " + host + ":" + std::to_string(config_.http.port) +
                " (address in use or not local?)";
            return false;
        }
        return true;
    }

    void start() override
    {
        started_at_ = Clock::now();
        fps_t0_ = started_at_;
        running_.store(true);
        preview_.start();
        listener_ = std::thread([this] {
            lower_this_thread_priority();
            server_.listen_after_bind();
        });
        OCELLUS_LOG_INFO("operator surface on http://%s:%d/", config_.http.bind_address.c_str(), port_);
    }

    void stop() override
    {
        if (!running_.exchange(false)) {
            return;
        }
        server_.stop();
        if (listener_.joinable()) {
            listener_.join();
        }
        preview_.stop();
        recorder_->stop();
    }

    int port() const override { return port_; }
    MetricsRegistry& metrics() override { return metrics_; }

    void frame_processed(const FrameObservation& o, const ModeProcessor& processor) override
    {
        const auto t0 = Clock::now();
        overlay_->latch(processor, o);
        preview_.offer(*o.capture, t0);
        recorder_->offer(*o.capture);

        frames_processed_.store(o.frames_processed, std::memory_order_relaxed);
        queue_drops_.store(o.queue_drops, std::memory_order_relaxed);
        queue_depth_.store(o.queue_depth, std::memory_order_relaxed);
        stalls_.store(o.stalls, std::memory_order_relaxed);
        captures_.store(o.camera.captures, std::memory_order_relaxed);
        camera_drops_.store(o.camera.drops, std::memory_order_relaxed);
        skipped_.store(o.camera.skipped, std::memory_order_relaxed);
        timeouts_.store(o.camera.timeouts, std::memory_order_relaxed);
        errors_.store(o.camera.errors, std::memory_order_relaxed);
        reconnects_.store(o.camera.reconnects, std::memory_order_relaxed);
        if (t0 - fps_t0_ >= kFpsWindow) {
            fps_.store(static_cast<double>(o.frames_processed - fps_frames_) /
                    std::chrono::duration<double>(t0 - fps_t0_).count(),
                std::memory_order_relaxed);
            fps_t0_ = t0;
            fps_frames_ = o.frames_processed;
        }
        process_hist_.observe_ms(o.process_ms);
        process_ring_.push(o.process_ms);
        const double observer_ms = ms_between(t0, Clock::now());
        observer_hist_.observe_ms(observer_ms);
        path_hist_.observe_ms(o.process_ms + observer_ms);
        path_ring_.push(o.process_ms + observer_ms);
        for (const std::unique_ptr<ModeStage>& stage : mode_stages_) {
            const uint64_t count = stage->recorder->count();
            if (count != stage->seen) { // the stage ran for this frame (some run on every n-th only)
                stage->seen = count;
                const double ms = stage->recorder->last_ms();
                stage->ring.push(ms);
                stage->hist.observe_ms(ms);
            }
        }
    }

private:
    // ---- metrics ---------------------------------------------------------------------------------
    void register_metrics()
    {
        auto counter = [this](const char* name, const char* help, const std::string& labels,
                           const std::atomic<uint64_t>& v) {
            metrics_.counter(name, help, labels, [&v] { return v.load(std::memory_order_relaxed); });
        };
        counter("ocellus_frames_captured_total", "Captures the camera delivered.", "", captures_);
        counter("ocellus_frames_processed_total", "Captures the mode processed.", "", frames_processed_);
        counter("ocellus_frames_dropped_total", "Frames lost before processing, by where they were lost.",
            "where=\"queue\"", queue_drops_);
        counter("ocellus_frames_dropped_total", "", "where=\"camera\"", camera_drops_);
        counter("ocellus_camera_skipped_total", "Corrupt input frames skipped by policy (replay).", "", skipped_);
        counter("ocellus_camera_timeouts_total", "Camera waits that timed out.", "", timeouts_);
        counter("ocellus_camera_errors_total", "Camera I/O errors.", "", errors_);
        counter("ocellus_camera_reconnects_total", "Times the camera was reopened.", "", reconnects_);
        counter("ocellus_stalls_total", "Capture waits longer than camera.timeout_ms.", "", stalls_);
        metrics_.counter("ocellus_preview_frames_encoded_total", "Preview JPEG images encoded.", "",
            [this] { return preview_.encoded(); });
        metrics_.counter("ocellus_preview_frames_dropped_total",
            "Preview frames lost: replaced before the encoder took them, or skipped by a slow client.",
            "where=\"encoder\"", [this] { return preview_.dropped(); });
        counter("ocellus_preview_frames_dropped_total", "", "where=\"client\"", client_skipped_);
        metrics_.counter("ocellus_preview_encode_errors_total", "Preview images libturbojpeg failed to encode.", "",
            [this] { return preview_.errors(); });
        metrics_.counter("ocellus_recording_frames_written_total", "Frames written by API-started recordings.", "",
            [this] { return recorder_->total_written(); });
        for (std::size_t i = 0; i < kCountedCodes.size(); ++i) {
            const std::string code = kCountedCodes[i] == 0 ? "other" : std::to_string(kCountedCodes[i]);
            counter("ocellus_http_responses_total", "HTTP responses by status code.", "code=\"" + code + "\"",
                responses_[i]);
        }
        counter("ocellus_http_bad_requests_total", "HTTP requests answered with a 4xx status.", "", bad_requests_);
        counter("ocellus_http_connections_shed_total", "Connections answered 503 because every worker was busy.", "",
            shed_);
        counter("ocellus_http_stream_write_failures_total",
            "MJPEG streams that ended because a write failed or timed out (client gone or stalled).", "",
            stream_failures_);

        metrics_.gauge("ocellus_fps", "Frames processed per second over the last second.", "",
            [this] { return fps_.load(std::memory_order_relaxed); });
        metrics_.gauge("ocellus_queue_depth", "Items waiting in a queue, by queue.", "queue=\"frames\"",
            [this] { return static_cast<double>(queue_depth_.load(std::memory_order_relaxed)); });
        metrics_.gauge("ocellus_http_streams", "MJPEG clients connected.", "",
            [this] { return static_cast<double>(streams_.load(std::memory_order_relaxed)); });
        metrics_.gauge("ocellus_recording_active", "1 while an API-started recording runs.", "",
            [this] { return recorder_->status().active ? 1.0 : 0.0; });
        metrics_.gauge("process_resident_memory_bytes", "Resident memory of the ocellus process.", "",
            [] { return static_cast<double>(resident_bytes()); });
        register_thermal_zones(metrics_);

        const char* stage_help = "Latency of pipeline stages: process (the mode), observer (this surface's "
                                 "hook), frame_path (both), preview_encode (off the frame path), and the "
                                 "mode's own stages (inside process).";
        metrics_.histogram("ocellus_stage_latency_seconds", stage_help, "stage=\"process\"", &process_hist_);
        metrics_.histogram("ocellus_stage_latency_seconds", stage_help, "stage=\"observer\"", &observer_hist_);
        metrics_.histogram("ocellus_stage_latency_seconds", stage_help, "stage=\"frame_path\"", &path_hist_);
        metrics_.histogram(
            "ocellus_stage_latency_seconds", stage_help, "stage=\"preview_encode\"", &preview_.encode_latency());
        for (const std::unique_ptr<ModeStage>& stage : mode_stages_) {
            metrics_.histogram("ocellus_stage_latency_seconds", stage_help,
                "stage=\"" + escape_label_value(stage->name) + "\"", &stage->hist);
        }
    }

    // ---- replies ---------------------------------------------------------------------------------
    static void reply_json(httplib::Response& res, int status, const json& body)
    {
        res.status = status;
        res.set_header("Cache-Control", "no-store");
        res.set_content(body.dump(), "application/json");
    }
    static void reply_error(httplib::Response& res, int status, const std::string& message)
    {
        reply_json(res, status, {{"error", message}});
    }

    // The raw query must be key=value pairs joined by '&', keys of [A-Za-z0-9_], values with only
    // well-formed %XX escapes; cpp-httplib itself skips what it cannot parse.
    static bool well_formed_query(const std::string& target)
    {
        const auto q = target.find('?');
        if (q == std::string::npos) {
            return true;
        }
        const std::string_view query = std::string_view(target).substr(q + 1);
        std::size_t start = 0;
        while (start <= query.size()) {
            const std::size_t end = std::min(query.find('&', start), query.size());
            const std::string_view pair = query.substr(start, end - start);
            const std::size_t eq = pair.find('=');
            const std::string_view key = pair.substr(0, eq);
            if (key.empty() || !std::all_of(key.begin(), key.end(), [](char c) {
                    return std::isalnum(static_cast<unsigned char>(c)) != 0 || c == '_';
                })) {
                return false;
            }
            const std::string_view value = eq == std::string_view::npos ? std::string_view() : pair.substr(eq + 1);
            for (std::size_t i = 0; i < value.size(); ++i) {
                if (value[i] == '%' &&
                    (i + 2 >= value.size() || std::isxdigit(static_cast<unsigned char>(value[i + 1])) == 0 ||
                        std::isxdigit(static_cast<unsigned char>(value[i + 2])) == 0)) {
                    return false;
                }
            }
            start = end + 1;
        }
        return true;
    }

    // Only the named query keys are accepted, each at most once.
    static bool check_query(
        const httplib::Request& req, httplib::Response& res, std::initializer_list<const char*> keys)
    {
        if (!well_formed_query(req.target)) {
            reply_error(res, 400, "malformed query string");
            return false;
        }
        for (const auto& param : req.params) {
            const std::string& key = param.first; // a plain reference: clang 14 lambdas cannot capture bindings
            if (std::none_of(keys.begin(), keys.end(), [&](const char* k) { return key == k; })) {
                reply_error(res, 400, "unknown query parameter '" + key + "'");
                return false;
            }
            if (req.params.count(key) != 1) {
                reply_error(res, 400, "query parameter '" + key + "' given more than once");
                return false;
            }
        }
        return true;
    }

    static bool parse_int(const std::string& text, int min, int max, int* out)
    {
        if (text.empty() || text.size() > 9) {
            return false;
        }
        int v = 0;
        for (char c : text) {
            if (c < '0' || c > '9') {
                return false;
            }
            v = v * 10 + (c - '0');
        }
        if (v < min || v > max) {
            return false;
        }
        *out = v;
        return true;
    }

    bool camera_param(const httplib::Request& req, httplib::Response& res, int* camera) const
    {
        if (!check_query(req, res, {"camera"})) {
            return false;
        }
        *camera = 0;
        if (!req.has_param("camera")) {
            return true;
        }
        const std::string text = req.get_param_value("camera");
        int v = 0;
        if (!parse_int(text, 0, 1 << 20, &v)) {
            reply_error(res, 400, "camera must be a camera index (0, 1, ...), not '" + text + "'");
            return false;
        }
        if (v >= preview_.cameras()) {
            reply_error(res, 404,
                "no camera " + std::to_string(v) + " (this input has " + std::to_string(preview_.cameras()) + ")");
            return false;
        }
        *camera = v;
        return true;
    }

    bool authorised(const httplib::Request& req, httplib::Response& res) const
    {
        if (config_.http.token.empty()) {
            reply_error(res, 403, "control endpoints are disabled: http.token is not set");
            return false;
        }
        const std::string header = req.get_header_value("Authorization");
        const std::string prefix = "Bearer ";
        const std::string given = header.rfind(prefix, 0) == 0 ? header.substr(prefix.size()) : std::string();
        if (!secrets_equal(given, config_.http.token)) {
            res.set_header("WWW-Authenticate", "Bearer realm=\"ocellus\"");
            reply_error(res, 401, header.empty() ? "missing token (Authorization: Bearer ...)" : "wrong token");
            return false;
        }
        return true;
    }

    // ---- routes ----------------------------------------------------------------------------------
    void setup_server()
    {
        const auto threads = static_cast<std::size_t>(config_.http.max_connections);
        server_.new_task_queue = [this, threads] { return new BoundedPool(threads, threads, &shed_); };
        // Headers and body go out in separate writes: without TCP_NODELAY, Nagle's algorithm and the
        // client's delayed ACK add 40 ms to every answer.
        server_.set_tcp_nodelay(true);
        server_.set_payload_max_length(static_cast<std::size_t>(config_.http.max_request_bytes));
        server_.set_read_timeout(kReadTimeout_s);
        server_.set_write_timeout(kWriteTimeout_s);
        server_.set_keep_alive_timeout(kKeepAliveTimeout_s);
        server_.set_keep_alive_max_count(kKeepAliveMaxCount);
        // cpp-httplib calls the logger after the answer is written, the error handler before: a 4xx is
        // counted before the client can see it, so a client that reads the counter right after its own
        // refusal finds it counted.
        server_.set_logger([this](const httplib::Request&, const httplib::Response& res) {
            responses_[code_slot(res.status)].fetch_add(1, std::memory_order_relaxed);
        });
        server_.set_error_handler([this](const httplib::Request&, httplib::Response& res) {
            if (res.status >= 400 && res.status < 500) {
                bad_requests_.fetch_add(1, std::memory_order_relaxed);
            }
            if (res.body.empty()) {
                reply_json(res, res.status, {{"error", "HTTP " + std::to_string(res.status)}});
            }
        });
        server_.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
            if (t_shed) {
                res.set_header("Retry-After", "1");
                reply_error(res, 503, "server busy: every connection slot is taken");
                return httplib::Server::HandlerResponse::Handled;
            }
            std::size_t bytes = req.method.size() + req.target.size() + req.version.size() + req.body.size();
            for (const auto& [key, value] : req.headers) {
                bytes += key.size() + value.size() + 4;
            }
            if (bytes > static_cast<std::size_t>(config_.http.max_request_bytes)) {
                reply_error(res, 431, "request of " + std::to_string(bytes) + " bytes exceeds http.max_request_bytes");
                return httplib::Server::HandlerResponse::Handled;
            }
            return httplib::Server::HandlerResponse::Unhandled;
        });

        for (std::size_t i = 0; i < kEmbeddedAssetCount; ++i) {
            const EmbeddedAsset& asset = kEmbeddedAssets[i];
            const std::string path = asset.path == "/index.html" ? "/" : std::string(asset.path);
            server_.Get(path, [&asset](const httplib::Request& req, httplib::Response& res) {
                if (!check_query(req, res, {})) {
                    return;
                }
                res.set_header("Cache-Control", "no-cache");
                res.set_header("X-Content-Type-Options", "nosniff");
                res.set_header("Content-Security-Policy",
                    "default-src 'self'; img-src 'self' data:; style-src 'self'; script-src 'self'");
                res.set_content(asset.data.data(), asset.data.size(), std::string(asset.content_type));
            });
        }
        server_.Get(
            "/snapshot.jpg", [this](const httplib::Request& req, httplib::Response& res) { snapshot(req, res); });
        server_.Get("/stream.mjpg", [this](const httplib::Request& req, httplib::Response& res) { stream(req, res); });
        server_.Get("/metrics", [this](const httplib::Request& req, httplib::Response& res) {
            if (!check_query(req, res, {})) {
                return;
            }
            res.set_content(metrics_.render(), "text/plain; version=0.0.4; charset=utf-8");
        });
        server_.Get("/api/status", [this](const httplib::Request& req, httplib::Response& res) {
            if (check_query(req, res, {})) {
                reply_json(res, 200, status_json());
            }
        });
        server_.Get("/api/results", [this](const httplib::Request& req, httplib::Response& res) {
            if (check_query(req, res, {})) {
                reply_json(res, 200, {{"mode", config_.general.mode}, {"results", overlay_->results()}});
            }
        });
        server_.Get("/api/latency", [this](const httplib::Request& req, httplib::Response& res) { latency(req, res); });
        server_.Post("/api/record/start",
            [this](const httplib::Request& req, httplib::Response& res) { record_start(req, res); });
        server_.Post("/api/record/stop", [this](const httplib::Request& req, httplib::Response& res) {
            if (!authorised(req, res)) {
                return;
            }
            if (!recorder_->status().active) {
                reply_error(res, 409, "no recording is running");
                return;
            }
            reply_json(res, 200, recorder_json(recorder_->stop()));
        });
        for (const ModeAction& action : actions_) {
            server_.Post("/api/" + action.name, [this, &action](const httplib::Request& req, httplib::Response& res) {
                if (!authorised(req, res)) {
                    return;
                }
                json body = json::object();
                if (!req.body.empty()) {
                    body = json::parse(req.body, nullptr, false);
                    if (body.is_discarded()) {
                        reply_error(res, 400, "the request body is not JSON");
                        return;
                    }
                }
                const ActionReply reply = action.run(body);
                reply_json(res, reply.status, reply.body);
            });
        }
    }

    void snapshot(const httplib::Request& req, httplib::Response& res)
    {
        int camera = 0;
        if (!camera_param(req, res, &camera)) {
            return;
        }
        const PreviewImage image = preview_.latest(camera);
        if (!image.jpeg) {
            res.set_header("Retry-After", "1");
            reply_error(res, 503, "no preview image yet");
            return;
        }
        res.set_header("Cache-Control", "no-store");
        res.set_content(image.jpeg->data(), image.jpeg->size(), "image/jpeg");
    }

    void stream(const httplib::Request& req, httplib::Response& res)
    {
        int camera = 0;
        if (!camera_param(req, res, &camera)) {
            return;
        }
        if (streams_.fetch_add(1) >= max_streams_) {
            streams_.fetch_sub(1);
            res.set_header("Retry-After", "5");
            reply_error(res, 503, "too many MJPEG clients (" + std::to_string(max_streams_) + ")");
            return;
        }
        res.set_header("Cache-Control", "no-store");
        auto last = std::make_shared<uint64_t>(0);
        res.set_content_provider(
            std::string("multipart/x-mixed-replace; boundary=") + kBoundary,
            [this, camera, last](std::size_t /*offset*/, httplib::DataSink& sink) {
                while (running_.load()) {
                    const PreviewImage image = preview_.wait_newer(camera, *last, kStreamWait);
                    if (!image.jpeg || image.sequence <= *last) {
                        if (!sink.is_writable()) {
                            return false;
                        }
                        continue;
                    }
                    if (*last != 0 && image.sequence > *last + 1) {
                        client_skipped_.fetch_add(image.sequence - *last - 1, std::memory_order_relaxed);
                    }
                    *last = image.sequence;
                    char head[128];
                    const int n = std::snprintf(head, sizeof head,
                        "--%s\r\nContent-Type: image/jpeg\r\nContent-Length: %zu\r\n\r\n", kBoundary,
                        image.jpeg->size());
                    if (!sink.write(head, static_cast<std::size_t>(n)) ||
                        !sink.write(image.jpeg->data(), image.jpeg->size()) || !sink.write("\r\n", 2)) {
                        stream_failures_.fetch_add(1, std::memory_order_relaxed);
                        return false;
                    }
                    return true;
                }
                sink.done();
                return true;
            },
            [this](bool /*success*/) { streams_.fetch_sub(1); });
    }

    void latency(const httplib::Request& req, httplib::Response& res)
    {
        if (!check_query(req, res, {"last"})) {
            return;
        }
        int last = kMaxLatencyQuery;
        if (req.has_param("last") && !parse_int(req.get_param_value("last"), 1, kMaxLatencyQuery, &last)) {
            reply_error(res, 400, "last must be an integer from 1 to " + std::to_string(kMaxLatencyQuery));
            return;
        }
        reply_json(res, 200,
            {{"total", path_ring_.total()}, {"frame_path_ms", path_ring_.last(static_cast<std::size_t>(last))},
                {"process_ms", process_ring_.last(static_cast<std::size_t>(last))}});
    }

    // Control requests carry their arguments as a JSON body (whatever its Content-Type says).
    void record_start(const httplib::Request& req, httplib::Response& res)
    {
        if (!authorised(req, res)) {
            return;
        }
        std::string name = utc_stamp();
        if (!req.body.empty()) {
            const json body = json::parse(req.body, nullptr, false);
            if (body.is_discarded() || !body.is_object()) {
                reply_error(res, 400, "the request body is not a JSON object");
                return;
            }
            if (body.contains("name")) {
                if (!body["name"].is_string() || !valid_recording_name(body["name"].get<std::string>())) {
                    reply_error(res, 400, "name must be 1 to 64 of A-Z a-z 0-9 . _ - and not start with '.'");
                    return;
                }
                name = body["name"].get<std::string>();
            }
        }
        const std::string dir = (std::filesystem::path(config_.http.record_dir) / name).string();
        std::string why;
        if (recorder_->status().active) {
            reply_error(res, 409, "a recording is already running into " + recorder_->status().dir);
            return;
        }
        if (!recorder_->start(dir, &why)) {
            reply_error(res, 409, why);
            return;
        }
        reply_json(res, 200, recorder_json(recorder_->status()));
    }

    static json recorder_json(const RecorderStatus& s)
    {
        json j = {{"active", s.active}, {"dir", s.dir}, {"frames_written", s.frames_written}, {"dropped", s.dropped}};
        if (!s.error.empty()) {
            j["error"] = s.error;
        }
        return j;
    }

    json stage_json(const LatencyRing& ring) const
    {
        const std::vector<float> v = ring.last(kStatusLatencySamples);
        return {{"p50_ms", percentile(v, kPercentile50)}, {"p99_ms", percentile(v, kPercentile99)},
            {"count", ring.total()}};
    }

    json stages_json() const
    {
        json stages = {{"process", stage_json(process_ring_)}, {"frame_path", stage_json(path_ring_)}};
        for (const std::unique_ptr<ModeStage>& stage : mode_stages_) {
            stages[stage->name] = stage_json(stage->ring);
        }
        return stages;
    }

    json status_json()
    {
        const RecorderStatus rec = recorder_->status();
        json responses = json::object();
        for (std::size_t i = 0; i < kCountedCodes.size(); ++i) {
            const uint64_t n = responses_[i].load(std::memory_order_relaxed);
            if (n > 0) {
                responses[kCountedCodes[i] == 0 ? "other" : std::to_string(kCountedCodes[i])] = n;
            }
        }
        json actions = json::array();
        actions.push_back({{"name", "record/start"}, {"doc", "start recording the processed frames"}});
        actions.push_back({{"name", "record/stop"}, {"doc", "stop the recording"}});
        for (const ModeAction& a : actions_) {
            actions.push_back({{"name", a.name}, {"doc", a.doc}});
        }
        return {{"mode", config_.general.mode}, {"version", OCELLUS_VERSION},
            {"uptime_s", std::chrono::duration<double>(Clock::now() - started_at_).count()},
            {"camera",
                {{"name", camera_.name}, {"cameras", camera_.cameras}, {"width", camera_.width},
                    {"height", camera_.height}, {"format", std::string(to_string(camera_.format))},
                    {"rate_hz", camera_.rate_hz}}},
            {"fps", fps_.load()},
            {"frames",
                {{"captured", captures_.load()}, {"processed", frames_processed_.load()},
                    {"dropped_queue", queue_drops_.load()}, {"dropped_camera", camera_drops_.load()},
                    {"queue_depth", queue_depth_.load()}}},
            {"counters",
                {{"camera",
                     {{"captures", captures_.load()}, {"drops", camera_drops_.load()}, {"skipped", skipped_.load()},
                         {"timeouts", timeouts_.load()}, {"errors", errors_.load()},
                         {"reconnects", reconnects_.load()}}},
                    {"pipeline", {{"queue_drops", queue_drops_.load()}, {"stalls", stalls_.load()}}}}},
            {"stages", stages_json()},
            {"preview",
                {{"encoded", preview_.encoded()}, {"dropped_encoder", preview_.dropped()},
                    {"dropped_clients", client_skipped_.load()}, {"streams", streams_.load()},
                    {"fps_limit", config_.http.stream_fps}}},
            {"recording", recorder_json(rec)}, {"http", {{"responses", responses}, {"shed", shed_.load()}}},
            {"results", overlay_->results()}, {"actions", actions}, {"log", recent_log_lines(kLogLines)}};
    }

    const Config config_;
    const CameraInfo camera_;
    std::unique_ptr<ModeOverlay> overlay_;
    std::vector<ModeAction> actions_;
    PreviewEncoder preview_;
    std::unique_ptr<ApiRecorder> recorder_;
    MetricsRegistry metrics_;
    httplib::Server server_;
    std::thread listener_;
    int port_ = -1;
    int max_streams_ = 1;
    std::atomic<bool> running_ {false};
    Clock::time_point started_at_ = Clock::now();

    // Written by the frame thread.
    std::atomic<uint64_t> frames_processed_ {0}, queue_drops_ {0}, stalls_ {0}, captures_ {0}, camera_drops_ {0},
        skipped_ {0}, timeouts_ {0}, errors_ {0}, reconnects_ {0};
    std::atomic<int> queue_depth_ {0};
    std::atomic<double> fps_ {0.0};
    Clock::time_point fps_t0_ {};
    uint64_t fps_frames_ = 0;
    Histogram process_hist_, observer_hist_, path_hist_;
    LatencyRing process_ring_, path_ring_;
    struct ModeStage {
        std::string name;
        const LatencyRecorder* recorder = nullptr;
        uint64_t seen = 0; // recorder->count() at the last frame
        LatencyRing ring;
        Histogram hist;
    };
    std::vector<std::unique_ptr<ModeStage>> mode_stages_; // fixed at init

    // Written by HTTP threads.
    std::array<std::atomic<uint64_t>, kCountedCodes.size()> responses_ {};
    std::atomic<uint64_t> bad_requests_ {0}, shed_ {0}, stream_failures_ {0}, client_skipped_ {0};
    std::atomic<int> streams_ {0};
};

} // namespace

bool secrets_equal(const std::string& given, const std::string& expected)
{
    // Every byte of `expected` is compared whatever `given` holds; the loop never exits early.
    unsigned char diff = given.size() == expected.size() ? 0 : 1;
    for (std::size_t i = 0; i < expected.size(); ++i) {
        const unsigned char g = i < given.size() ? static_cast<unsigned char>(given[i]) : 0;
        diff |= static_cast<unsigned char>(g ^ static_cast<unsigned char>(expected[i]));
    }
    return diff == 0;
}

std::unique_ptr<OperatorSurface> OperatorSurface::create(
    const Config& config, const CameraInfo& camera, ModeProcessor& processor, std::string* why)
{
    auto surface = std::make_unique<Surface>(config, camera);
    if (!surface->init(processor, why)) {
        return nullptr;
    }
    return surface;
}

} // namespace ocellus
