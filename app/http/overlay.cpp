// The overlays of the modes this build has and their registry. monitor, agv and head are here; sar,
// panorama, slam and mot have a file each (overlay_<mode>.cpp). A new mode adds its overlay and one line in
// make_overlay() below; nothing else in the server changes.

#include "http/overlay.h"

#include "http/overlay_draw.h"
#include "http/overlay_modes.h"
#include "modes/agv.h"
#include "modes/head.h"
#include "modes/monitor.h"
#include "modes/mot.h"
#include "modes/panorama.h"
#include "modes/sar.h"
#include "modes/slam.h"

#include <opencv2/imgproc.hpp>

#include <array>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <numbers>

namespace ocellus {

namespace {

using overlay::draw_band;
using overlay::kBandHeightPx;
using overlay::kTextColour;
using overlay::kTextY1;
using overlay::kTextY2;
using overlay::put_line;

// An action's body that carries nothing: none at all, or {}.
bool empty_body(const nlohmann::json& request)
{
    return request.is_null() || (request.is_object() && request.empty());
}

constexpr int kBarHeightPx = 6;
constexpr double kMaxLevel = 255.0;
const cv::Scalar kLevelColour(80, 200, 80);
const cv::Scalar kDarkColour(200, 80, 40);
const cv::Scalar kBrightColour(40, 80, 230);

// monitor: a band at the top with level, exposure, focus and texture, and a bar under it whose green
// part is the mean level and whose blue (dark) and red (bright) ends are the clipped fractions.
class MonitorOverlay final : public ModeOverlay {
public:
    void latch(const ModeProcessor& processor, const FrameObservation& observation) override
    {
        const auto& monitor = static_cast<const MonitorProcessor&>(processor);
        std::lock_guard lock(mutex_);
        last_ = monitor.last();
        frame_index_ = observation.frame_index;
        frames_seen_ = monitor.frames_seen();
    }

    void draw(int camera, cv::Mat& bgr) const override
    {
        if (camera != 0 || bgr.rows < kBandHeightPx + kBarHeightPx || bgr.cols < kBandHeightPx) {
            return; // the monitor measures the first camera only
        }
        MonitorFrameResult r;
        int64_t frame_index = 0;
        {
            std::lock_guard lock(mutex_);
            r = last_;
            frame_index = frame_index_;
        }
        draw_band(bgr);
        char line[128];
        std::snprintf(line, sizeof line, "frame %lld  level %.0f  focus %.0f", static_cast<long long>(frame_index),
            r.stats.mean_level, r.stats.focus);
        put_line(bgr, line, kTextY1);
        std::snprintf(line, sizeof line, "dark %.1f%%  bright %.1f%%  texture %d/%d", 100.0 * r.stats.dark_fraction,
            100.0 * r.stats.bright_fraction, r.textured_tiles, r.tiles);
        put_line(bgr, line, kTextY2);

        const int y = kBandHeightPx;
        const int w = bgr.cols;
        const int level_px = static_cast<int>(w * std::clamp(r.stats.mean_level / kMaxLevel, 0.0, 1.0));
        const int dark_px = static_cast<int>(w * std::clamp(r.stats.dark_fraction, 0.0, 1.0));
        const int bright_px = static_cast<int>(w * std::clamp(r.stats.bright_fraction, 0.0, 1.0));
        cv::rectangle(bgr, cv::Rect(0, y, level_px, kBarHeightPx), kLevelColour, cv::FILLED);
        cv::rectangle(bgr, cv::Rect(0, y, dark_px, kBarHeightPx / 2), kDarkColour, cv::FILLED);
        cv::rectangle(bgr, cv::Rect(w - bright_px, y, bright_px, kBarHeightPx / 2), kBrightColour, cv::FILLED);
    }

    nlohmann::json results() const override
    {
        std::lock_guard lock(mutex_);
        return {{"frame_index", frame_index_}, {"frames_seen", frames_seen_}, {"t_ns", last_.t_ns},
            {"mean_level", last_.stats.mean_level}, {"dark_fraction", last_.stats.dark_fraction},
            {"bright_fraction", last_.stats.bright_fraction}, {"focus", last_.stats.focus},
            {"textured_tiles", last_.textured_tiles}, {"tiles", last_.tiles}};
    }

private:
    mutable std::mutex mutex_;
    MonitorFrameResult last_;
    int64_t frame_index_ = -1;
    uint64_t frames_seen_ = 0;
};

constexpr std::size_t kMaxAgvBoxes = 64; // as agv::ObstacleParams::max_obstacles
constexpr std::size_t kMaxAgvLandmarks = 16;
constexpr double kFloorBandPx = 1.5; // disparity within this of the floor line: painted as floor
constexpr int kBorderPx = 4;
const cv::Scalar kGoColour(80, 200, 80);
const cv::Scalar kSlowColour(40, 190, 240);
const cv::Scalar kStopColour(40, 40, 230);
const cv::Scalar kBoxColour(0, 220, 255);
const cv::Scalar kLandmarkColour(255, 160, 40);
const cv::Vec3b kFloorColour(40, 110, 40);

const cv::Scalar& command_colour(agv::SpeedCommand c)
{
    return c == agv::SpeedCommand::Normal ? kGoColour : c == agv::SpeedCommand::Slow ? kSlowColour : kStopColour;
}

// agv: on the left view the obstacles' boxes with their distance and the landmarks (of the last frame
// A) with their ids and ranges; the right view is replaced by the disparity as a colour map (near warm,
// far cool, invalid black) with the pixels on the fitted floor line painted green (the floor mask the
// obstacles are separated from); a border in the colour of the speed command (green cruise, amber slow,
// red stop), and a band with the command, the nearest obstacle in the corridor, its time to collision,
// the pose and the drives' state. POST /api/drives/reset is the operator's reset after an e-stop.
class AgvOverlay final : public ModeOverlay {
public:
    explicit AgvOverlay(AgvProcessor& agv) : agv_(agv) { }

    void latch(const ModeProcessor& /*processor*/, const FrameObservation& observation) override
    {
        const std::span<const agv::Obstacle> obstacles = agv_.last_obstacles();
        const WheelDrivesSnapshot drives = agv_.drives().snapshot();
        std::lock_guard lock(mutex_);
        last_ = agv_.last();
        frame_index_ = observation.frame_index;
        frames_seen_ = agv_.frames_seen();
        drives_ = drives;
        boxes_ = std::min(obstacles.size(), kMaxAgvBoxes);
        for (std::size_t i = 0; i < boxes_; ++i) {
            obstacles_[i] = obstacles[i];
        }
        if (last_.kind == 'A') { // frame B finds no landmarks: keep those of the last frame A
            const std::span<const agv::LandmarkDetection> landmarks = agv_.last_landmarks();
            landmark_count_ = std::min(landmarks.size(), kMaxAgvLandmarks);
            std::copy_n(landmarks.begin(), landmark_count_, landmarks_.begin());
        }
        floor_ = agv_.last_floor();
        // Same size every frame: copyTo reuses the buffer after the first frame.
        const cv::Mat& disparity = agv_.disparity_q4();
        if (!disparity.empty()) {
            disparity.copyTo(disparity_);
        }
    }

    void draw(int camera, cv::Mat& bgr) const override
    {
        if (bgr.rows < 2 * kBandHeightPx || bgr.cols < 2 * kBandHeightPx) {
            return;
        }
        AgvFrameResult r;
        WheelDrivesSnapshot d;
        std::array<agv::Obstacle, kMaxAgvBoxes> boxes;
        std::size_t n = 0;
        int64_t frame_index = 0;
        {
            std::lock_guard lock(mutex_);
            r = last_;
            d = drives_;
            n = boxes_;
            std::copy_n(obstacles_.begin(), n, boxes.begin());
            frame_index = frame_index_;
        }
        const cv::Scalar& colour = command_colour(r.command);
        if (camera == 1) {
            draw_disparity(bgr);
            cv::rectangle(bgr, cv::Rect(0, 0, bgr.cols, bgr.rows), colour, kBorderPx);
            return;
        }
        cv::rectangle(bgr, cv::Rect(0, 0, bgr.cols, bgr.rows), colour, kBorderPx);
        if (camera != 0) {
            return;
        }
        char line[160];
        std::array<agv::LandmarkDetection, kMaxAgvLandmarks> landmarks;
        std::size_t landmark_count = 0;
        {
            std::lock_guard lock(mutex_);
            landmark_count = landmark_count_;
            std::copy_n(landmarks_.begin(), landmark_count, landmarks.begin());
        }
        for (std::size_t i = 0; i < landmark_count; ++i) {
            const agv::LandmarkDetection& l = landmarks[i];
            const cv::Rect box(cv::Point(static_cast<int>(l.u_left_px), l.row_top_px),
                cv::Point(static_cast<int>(l.u_right_px), l.row_bottom_px));
            cv::rectangle(bgr, box, kLandmarkColour, 2);
            std::snprintf(line, sizeof line, "L%d %.1f m", l.id, l.range_m);
            overlay::put_text(bgr, line, {box.x, std::min(box.br().y + 14, bgr.rows - 4)}, kLandmarkColour);
        }
        for (std::size_t i = 0; i < n; ++i) {
            const cv::Rect box = boxes[i].bbox_px & cv::Rect(0, 0, bgr.cols, bgr.rows);
            cv::rectangle(bgr, box, kBoxColour, 2);
            std::snprintf(line, sizeof line, "%.2f m", boxes[i].nearest_x_m);
            overlay::put_text(bgr, line, {box.x + 2, std::max(box.y - 4, kBandHeightPx + 12)}, kBoxColour);
        }
        draw_band(bgr);
        const char* command = r.estop ? "E-STOP" : agv::to_string(r.command);
        if (r.in_corridor) {
            char ttc[24] = "inf";
            if (r.ttc_s >= 0.0) {
                std::snprintf(ttc, sizeof ttc, "%.1f s", r.ttc_s);
            }
            std::snprintf(line, sizeof line, "%lld %s  nearest %.2f m  ttc %s", static_cast<long long>(frame_index),
                command, r.distance_m, ttc);
        } else {
            std::snprintf(line, sizeof line, "%lld %s  corridor clear  obstacles %d",
                static_cast<long long>(frame_index), command, r.obstacles);
        }
        put_line(bgr, line, kTextY1, colour);
        std::snprintf(line, sizeof line, "pose %.2f %.2f m %.0f deg  drives: %s%s", r.pose.x_m, r.pose.y_m,
            r.pose.yaw_rad * 180.0 / std::numbers::pi, d.tripped ? canopen::to_string(d.reason) : "running",
            d.awaiting_reset ? ", awaiting reset" : "");
        put_line(bgr, line, kTextY2);
    }

    nlohmann::json results() const override
    {
        // The drives' state as it is now (their own thread publishes it), the rest as of the last frame.
        const WheelDrivesSnapshot live = agv_.drives().snapshot();
        std::lock_guard lock(mutex_);
        nlohmann::json landmarks = nlohmann::json::array();
        for (std::size_t i = 0; i < landmark_count_; ++i) {
            const agv::LandmarkDetection& l = landmarks_[i];
            landmarks.push_back({{"id", l.id}, {"range_m", l.range_m}, {"bearing_rad", l.bearing_rad}});
        }
        nlohmann::json obstacles = nlohmann::json::array();
        for (std::size_t i = 0; i < boxes_; ++i) {
            const agv::Obstacle& o = obstacles_[i];
            obstacles.push_back({{"bbox_px", {o.bbox_px.x, o.bbox_px.y, o.bbox_px.width, o.bbox_px.height}},
                {"nearest_x_m", o.nearest_x_m}, {"min_y_m", o.min_y_m}, {"max_y_m", o.max_y_m},
                {"height_m", o.height_m}});
        }
        return {{"frame_index", frame_index_}, {"frames_seen", frames_seen_}, {"t_ns", last_.t_ns},
            {"command", agv::to_string(last_.command)}, {"estop", last_.estop}, {"v_cmd_mps", last_.v_cmd_mps},
            {"in_corridor", last_.in_corridor}, {"distance_m", last_.distance_m}, {"ttc_s", last_.ttc_s},
            {"obstacles", obstacles},
            {"pose", {{"x_m", last_.pose.x_m}, {"y_m", last_.pose.y_m}, {"yaw_rad", last_.pose.yaw_rad}}},
            {"landmarks", landmarks}, {"line_found", last_.line_found},
            {"floor",
                {{"fitted", floor_.fitted}, {"slope_px_per_row", floor_.slope_px_per_row},
                    {"offset_px", floor_.offset_px}}},
            {"drives",
                {{"tripped", live.tripped}, {"stop_reason", canopen::to_string(live.reason)},
                    {"awaiting_reset", live.awaiting_reset}, {"resets", live.resets},
                    {"measured_radps", {live.measured.left_radps, live.measured.right_radps}}}}};
    }

    std::vector<ModeAction> actions() override
    {
        return {{"drives/reset",
            "Operator reset after an e-stop: the drives restart on the next command once the e-stop is released.",
            [this](const nlohmann::json& /*request*/) -> ActionReply {
                WheelDrives& drives = agv_.drives();
                if (drives.estop_pressed()) {
                    return {409, {{"error", "the e-stop is still pressed: release it, then reset"}}};
                }
                const bool latched = drives.estop_latched();
                drives.request_reset();
                return {202, {{"reset", latched ? "requested" : "nothing to reset"}, {"awaiting_reset", latched}}};
            }}};
    }

    void register_metrics(MetricsRegistry& m) override
    {
        const WheelDrives* drives = &agv_.drives();
        using Read = uint64_t (*)(const WheelDrivesSnapshot&);
        struct Item {
            const char* name;
            const char* help;
            const char* labels;
            Read read;
        };
        static const Item kItems[] = {
            {"ocellus_can_frames_total", "CAN frames on the drives' bus.", "dir=\"tx\"",
                [](const WheelDrivesSnapshot& s) { return s.can.tx_frames; }},
            {"ocellus_can_frames_total", "", "dir=\"rx\"",
                [](const WheelDrivesSnapshot& s) { return s.can.rx_frames; }},
            {"ocellus_can_bus_off_total", "Bus-off events of the drives' CAN bus.", "",
                [](const WheelDrivesSnapshot& s) { return s.can.bus_off; }},
            {"ocellus_drive_sdo_timeouts_total", "SDO requests to a drive that timed out.", "drive=\"left\"",
                [](const WheelDrivesSnapshot& s) { return s.left.sdo_timeouts; }},
            {"ocellus_drive_sdo_timeouts_total", "", "drive=\"right\"",
                [](const WheelDrivesSnapshot& s) { return s.right.sdo_timeouts; }},
            {"ocellus_drive_faults_total", "Fault states a drive entered.", "drive=\"left\"",
                [](const WheelDrivesSnapshot& s) { return s.left.faults; }},
            {"ocellus_drive_faults_total", "", "drive=\"right\"",
                [](const WheelDrivesSnapshot& s) { return s.right.faults; }},
            {"ocellus_safety_trips_total", "Quick stops of the drives, by cause.", "cause=\"estop\"",
                [](const WheelDrivesSnapshot& s) { return s.supervisor.estop_trips; }},
            {"ocellus_safety_trips_total", "", "cause=\"command_timeout\"",
                [](const WheelDrivesSnapshot& s) { return s.supervisor.command_timeouts; }},
            {"ocellus_safety_trips_total", "", "cause=\"heartbeat\"",
                [](const WheelDrivesSnapshot& s) { return s.supervisor.heartbeat_trips; }},
            {"ocellus_drive_resets_total", "Operator resets that cleared an e-stop.", "",
                [](const WheelDrivesSnapshot& s) { return s.resets; }},
            {"ocellus_gpio_events_total", "Debounced edges of the e-stop and reset lines.", "",
                [](const WheelDrivesSnapshot& s) { return s.gpio.events; }},
            {"ocellus_gpio_bounces_total", "Raw edges of the e-stop and reset lines debounced away.", "",
                [](const WheelDrivesSnapshot& s) { return s.gpio.bounces; }},
            {"ocellus_gpio_errors_total", "Failed reads of the e-stop and reset lines.", "",
                [](const WheelDrivesSnapshot& s) { return s.gpio.errors; }},
        };
        for (const Item& item : kItems) {
            const Read read = item.read;
            m.counter(item.name, item.help, item.labels, [drives, read] { return read(drives->snapshot()); });
        }
        m.gauge("ocellus_drives_tripped", "1 while the drives are in quick stop.", "",
            [drives] { return drives->snapshot().tripped ? 1.0 : 0.0; });
        m.gauge("ocellus_drives_awaiting_reset", "1 while the e-stop is released and waits for the operator's reset.",
            "", [drives] { return drives->snapshot().awaiting_reset ? 1.0 : 0.0; });
    }

private:
    // The disparity colour map with the floor painted, into the right view's preview (same size).
    // Encoder thread only: draw_disparity_ and draw_grey_ are its buffers, sized on the first image.
    void draw_disparity(cv::Mat& bgr) const
    {
        agv::FloorFit floor;
        {
            std::lock_guard lock(mutex_);
            if (disparity_.size() != bgr.size() || disparity_.type() != CV_16S) {
                return;
            }
            disparity_.copyTo(draw_disparity_);
            floor = floor_;
        }
        const double scale = 255.0 / (16.0 * std::max(1, agv_.max_disparity_px()));
        draw_grey_.create(bgr.size(), CV_8UC1);
        for (int y = 0; y < bgr.rows; ++y) {
            const int16_t* d = draw_disparity_.ptr<int16_t>(y);
            uint8_t* g = draw_grey_.ptr<uint8_t>(y);
            for (int x = 0; x < bgr.cols; ++x) {
                g[x] = static_cast<uint8_t>(std::clamp(d[x] * scale, 0.0, 255.0));
            }
        }
        cv::applyColorMap(draw_grey_, bgr, cv::COLORMAP_JET); // near (large disparity) warm, far cool
        for (int y = 0; y < bgr.rows; ++y) {
            const int16_t* d = draw_disparity_.ptr<int16_t>(y);
            cv::Vec3b* out = bgr.ptr<cv::Vec3b>(y);
            const double floor_px = floor.disparity_px(y);
            for (int x = 0; x < bgr.cols; ++x) {
                if (d[x] < 0) {
                    out[x] = cv::Vec3b(0, 0, 0);
                } else if (std::abs(d[x] / 16.0 - floor_px) <= kFloorBandPx) {
                    out[x] = kFloorColour;
                }
            }
        }
    }

    AgvProcessor& agv_;
    mutable std::mutex mutex_;
    AgvFrameResult last_;
    std::array<agv::LandmarkDetection, kMaxAgvLandmarks> landmarks_ {};
    std::size_t landmark_count_ = 0;
    agv::FloorFit floor_;
    cv::Mat disparity_;
    mutable cv::Mat draw_disparity_;
    mutable cv::Mat draw_grey_;
    WheelDrivesSnapshot drives_;
    std::array<agv::Obstacle, kMaxAgvBoxes> obstacles_ {};
    std::size_t boxes_ = 0;
    int64_t frame_index_ = -1;
    uint64_t frames_seen_ = 0;
};

// head: the tracker's box, the gaze target (where the predicted target direction falls in the image)
// and the image centre; a band with the gaze command and the joints. Actions head/home and head/move
// queue protocol requests that the mode executes on its frame thread.
constexpr int kHeadCrossPx = 10;
constexpr int kHeadTemplatePx = 41; // the head mode's tracker template (TemplateTrackerParams default)
constexpr double kHalfTemplatePx = 0.5 * (kHeadTemplatePx - 1);
const cv::Scalar kTrackColour(80, 220, 80);
const cv::Scalar kLostColour(60, 60, 230);
const cv::Scalar kGazeColour(0, 220, 255);

class HeadOverlay final : public ModeOverlay {
public:
    explicit HeadOverlay(HeadProcessor& head) : head_(head) { }

    void latch(const ModeProcessor& /*processor*/, const FrameObservation& observation) override
    {
        const HeadDriveState d = head_.drive_state();
        std::lock_guard lock(mutex_);
        last_ = head_.last();
        camera_ = head_.camera_model();
        joints_ = d.joints;
        homed_ = d.homed;
        tripped_ = d.tripped;
        frame_index_ = observation.frame_index;
    }

    void draw(int camera, cv::Mat& bgr) const override
    {
        if (camera != 0 || bgr.rows < 2 * kBandHeightPx || bgr.cols < 2 * kBandHeightPx) {
            return;
        }
        HeadFrameResult r;
        head::GazeParams k;
        bool homed = false;
        bool tripped = false;
        int64_t frame_index = 0;
        {
            std::lock_guard lock(mutex_);
            r = last_;
            k = camera_;
            homed = homed_;
            tripped = tripped_;
            frame_index = frame_index_;
        }
        const cv::Point centre(static_cast<int>(k.cx_px), static_cast<int>(k.cy_px));
        cv::drawMarker(bgr, centre, kTextColour, cv::MARKER_CROSS, 2 * kHeadCrossPx, 1);
        const int half = kHeadTemplatePx / 2;
        const cv::Point at(static_cast<int>(r.u_px), static_cast<int>(r.v_px));
        if (frame_index >= 0) {
            cv::rectangle(bgr, cv::Rect(at.x - half, at.y - half, 2 * half + 1, 2 * half + 1),
                r.found ? kTrackColour : kLostColour, 2);
            const cv::Point2d g = gaze_pixel(r, k);
            if (std::isfinite(g.x) && std::isfinite(g.y)) {
                cv::circle(bgr, cv::Point(static_cast<int>(g.x), static_cast<int>(g.y)), kHeadCrossPx, kGazeColour, 2);
            }
        }
        draw_band(bgr);
        char line[160];
        std::snprintf(line, sizeof line, "%lld %s  target %s  gaze %.1f %.1f deg", static_cast<long long>(frame_index),
            tripped ? "STOPPED" : command_name(r.command), r.found ? "found" : "lost", deg(r.target_pan_rad),
            deg(r.target_tilt_rad));
        put_line(bgr, line, kTextY1, tripped ? kLostColour : kTextColour);
        std::snprintf(line, sizeof line, "pan %.1f tilt %.1f deg  eyes %.1f %.1f deg  %s", deg(r.pan_rad),
            deg(r.tilt_rad), deg(joints_at(head::Axis::LeftPan)), deg(joints_at(head::Axis::RightPan)),
            homed ? "homed" : "not homed");
        put_line(bgr, line, kTextY2);
    }

    nlohmann::json results() const override
    {
        const head::HeadModel& model = head_.model(); // fixed after configure
        const std::string reply = head_.last_operator_reply();
        std::lock_guard lock(mutex_);
        nlohmann::json joints = nlohmann::json::object();
        for (std::size_t i = 0; i < head::kAxisCount; ++i) {
            if (model.joints[i].present) {
                const auto a = static_cast<head::Axis>(i);
                joints[head::to_string(a)] = head::to_protocol_units(a, joints_[i]);
            }
        }
        const HeadFrameResult& r = last_;
        const cv::Point2d g = gaze_pixel(r, camera_);
        return {{"frame_index", frame_index_}, {"t_ns", r.t_ns}, {"command", command_name(r.command)},
            {"tracker",
                {{"found", r.found}, {"u_px", r.u_px}, {"v_px", r.v_px}, {"score", r.score},
                    {"box_px",
                        {r.u_px - kHalfTemplatePx, r.v_px - kHalfTemplatePx, kHeadTemplatePx, kHeadTemplatePx}}}},
            {"gaze_target",
                {{"pan_deg", deg(r.target_pan_rad)}, {"tilt_deg", deg(r.target_tilt_rad)},
                    {"u_px", std::isfinite(g.x) ? g.x : -1.0}, {"v_px", std::isfinite(g.y) ? g.y : -1.0}}},
            {"joints", joints}, {"homed", homed_}, {"tripped", tripped_},
            {"camera",
                {{"fx_px", camera_.fx_px}, {"fy_px", camera_.fy_px}, {"cx_px", camera_.cx_px},
                    {"cy_px", camera_.cy_px}}},
            {"last_command_reply", reply}};
    }

    std::vector<ModeAction> actions() override
    {
        return {{"head/home", "Home the head (body {\"axis\": \"neck_pan\"} for one joint; empty: every joint).",
                    [this](const nlohmann::json& request) { return home(request); }},
            {"head/move",
                "Move joints together: body {\"targets\": {\"neck_pan\": 10, ...}} in degrees, mm or 0..1 (lens).",
                [this](const nlohmann::json& request) { return move(request); }},
            {"head/reset", "Clear the axes' faults after an e-stop or a drive fault (refused while the cause remains).",
                [this](const nlohmann::json& request) -> ActionReply {
                    if (!empty_body(request)) {
                        return {400, {{"error", "body: expected {}"}}};
                    }
                    head::Request r;
                    r.verb = head::Verb::Reset;
                    return queue(r, {{"reset", "all"}});
                }}};
    }

private:
    static double deg(double rad) { return rad * 180.0 / std::numbers::pi; }
    static const char* command_name(head::GazeCommand::Kind k)
    {
        switch (k) {
        case head::GazeCommand::Kind::None: return "none";
        case head::GazeCommand::Kind::Hold: return "hold";
        case head::GazeCommand::Kind::Pursuit: return "pursuit";
        case head::GazeCommand::Kind::Saccade: return "saccade";
        }
        return "?";
    }
    double joints_at(head::Axis a) const { return joints_[head::index(a)]; }
    // Where the predicted target direction falls in the image: the inverse of the gaze controller's
    // pan_meas = pan - atan((u - cx) / fx) (a replayed camera looks along the head's zero pose).
    cv::Point2d gaze_pixel(const HeadFrameResult& r, const head::GazeParams& k) const
    {
        const double pan = head_.camera_on_head() ? r.pan_rad : 0.0;
        const double tilt = head_.camera_on_head() ? r.tilt_rad : 0.0;
        return {k.cx_px + k.fx_px * std::tan(pan - r.target_pan_rad),
            k.cy_px - k.fy_px * std::tan(r.target_tilt_rad - tilt)};
    }
    ActionReply queue(const head::Request& r, const nlohmann::json& queued)
    {
        if (head_.post_request(r) < 0) {
            return {503, {{"error", "the head's command queue is full: retry after the next frame"}}};
        }
        return {202, {{"queued", queued}}};
    }
    ActionReply home(const nlohmann::json& request)
    {
        head::Request r;
        r.verb = head::Verb::Home;
        if (request.is_object() && request.contains("axis")) {
            if (!request["axis"].is_string() || !head::parse_axis(request["axis"].get<std::string>(), &r.axis)) {
                return {400, {{"error", "axis: not a joint name (neck_pan, left_tilt, ...)"}}};
            }
            if (!head_.model().joint(r.axis).present) {
                return {400, {{"error", std::string("axis: the head has no ") + head::to_string(r.axis)}}};
            }
            r.has_axis = true;
        } else if (!empty_body(request)) {
            return {400, {{"error", "body: expected {} or {\"axis\": \"<joint>\"}"}}};
        }
        return queue(r, {{"home", r.has_axis ? head::to_string(r.axis) : "all"}});
    }
    ActionReply move(const nlohmann::json& request)
    {
        if (!request.is_object() || !request.contains("targets") || !request["targets"].is_object() ||
            request["targets"].empty() || request["targets"].size() > head::kAxisCount) {
            return {400, {{"error", "body: expected {\"targets\": {\"<joint>\": value, ...}}"}}};
        }
        const head::HeadModel& model = head_.model();
        head::Request r;
        r.verb = head::Verb::Move;
        for (const auto& [name, value] : request["targets"].items()) {
            head::Axis a;
            if (!head::parse_axis(name, &a) || !model.joint(a).present) {
                return {400, {{"error", "targets: " + name + " is not a joint of this head"}}};
            }
            if (!value.is_number() || !std::isfinite(value.get<double>())) {
                return {400, {{"error", "targets: " + name + " wants a number"}}};
            }
            const double v = value.get<double>();
            const head::JointSpec& j = model.joint(a);
            const double joint = head::to_joint_units(a, v);
            if (joint < j.min || joint > j.max) {
                return {400,
                    {{"error",
                        "targets: " + name + " " + std::to_string(v) + " is outside [" +
                            std::to_string(head::to_protocol_units(a, j.min)) + ", " +
                            std::to_string(head::to_protocol_units(a, j.max)) + "]"}}};
            }
            r.moves[r.move_count++] = {a, v};
        }
        return queue(r, {{"move", request["targets"]}});
    }

    HeadProcessor& head_;
    mutable std::mutex mutex_;
    HeadFrameResult last_;
    head::GazeParams camera_;
    head::JointVector joints_ {};
    bool homed_ = false;
    bool tripped_ = false;
    int64_t frame_index_ = -1;
};

// Any mode without an overlay of its own: the mode and frame on the preview, the frame in the results.
class PlainOverlay final : public ModeOverlay {
public:
    explicit PlainOverlay(std::string mode) : mode_(std::move(mode)) { }

    void latch(const ModeProcessor& /*processor*/, const FrameObservation& observation) override
    {
        std::lock_guard lock(mutex_);
        frame_index_ = observation.frame_index;
        frames_processed_ = observation.frames_processed;
        process_ms_ = observation.process_ms;
    }

    void draw(int camera, cv::Mat& bgr) const override
    {
        if (camera != 0 || bgr.rows < kBandHeightPx || bgr.cols < kBandHeightPx) {
            return;
        }
        int64_t frame_index = 0;
        double process_ms = 0.0;
        {
            std::lock_guard lock(mutex_);
            frame_index = frame_index_;
            process_ms = process_ms_;
        }
        draw_band(bgr);
        char line[128];
        std::snprintf(line, sizeof line, "%s  frame %lld  %.1f ms", mode_.c_str(), static_cast<long long>(frame_index),
            process_ms);
        put_line(bgr, line, kTextY1);
    }

    nlohmann::json results() const override
    {
        std::lock_guard lock(mutex_);
        return {{"mode", mode_}, {"frame_index", frame_index_}, {"frames_processed", frames_processed_},
            {"process_ms", process_ms_}};
    }

private:
    const std::string mode_;
    mutable std::mutex mutex_;
    int64_t frame_index_ = -1;
    uint64_t frames_processed_ = 0;
    double process_ms_ = 0.0;
};

} // namespace

std::unique_ptr<ModeOverlay> make_overlay(const std::string& mode, ModeProcessor& processor, std::string* why)
{
    if (mode == "monitor") {
        if (dynamic_cast<const MonitorProcessor*>(&processor) != nullptr) {
            return std::make_unique<MonitorOverlay>();
        }
    } else if (mode == "agv") {
        if (auto* agv = dynamic_cast<AgvProcessor*>(&processor)) {
            return std::make_unique<AgvOverlay>(*agv);
        }
    } else if (mode == "head") {
        if (auto* head = dynamic_cast<HeadProcessor*>(&processor)) {
            return std::make_unique<HeadOverlay>(*head);
        }
    } else if (mode == "sar") {
        if (auto* sar = dynamic_cast<SarProcessor*>(&processor)) {
            return make_sar_overlay(*sar);
        }
    } else if (mode == "panorama") {
        if (auto* panorama = dynamic_cast<PanoramaProcessor*>(&processor)) {
            return make_panorama_overlay(*panorama);
        }
    } else if (mode == "slam") {
        if (auto* slam = dynamic_cast<SlamProcessor*>(&processor)) {
            return make_slam_overlay(*slam);
        }
    } else if (mode == "mot") {
        if (auto* mot = dynamic_cast<MotProcessor*>(&processor)) {
            return make_mot_overlay(*mot);
        }
    } else {
        return std::make_unique<PlainOverlay>(mode);
    }
    *why = "the operator surface: the processor is not the \"" + mode + "\" mode's";
    return nullptr;
}

} // namespace ocellus
