#include "modes/mot.h"

#include "modes/mode_util.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace ocellus {

namespace {
constexpr std::size_t kLiveResultCapacity = 10000; // as the other modes: the first minutes live
constexpr int kMaxTargets = 32;
constexpr int kMaxDetections = 64;

// "h11,h12,...,h33" into a homography; empty text: identity.
bool parse_homography(const std::string& text, cv::Matx33d* H, std::string* why)
{
    *H = cv::Matx33d::eye();
    if (text.empty()) {
        return true;
    }
    std::istringstream in(text);
    std::string part;
    int n = 0;
    while (std::getline(in, part, ',')) {
        char* end = nullptr;
        const double v = std::strtod(part.c_str(), &end);
        if (n >= 9) {
            *why = "mot.ground_homography: more than 9 numbers, want 9 (row-major h11..h33)";
            return false;
        }
        while (end != nullptr && (*end == ' ' || *end == '\t')) {
            ++end;
        }
        if (end == part.c_str() || *end != '\0' || !std::isfinite(v)) {
            *why = "mot.ground_homography: \"" + part + "\" is not a number";
            return false;
        }
        (*H)(n / 3, n % 3) = v;
        ++n;
    }
    if (n != 9) {
        *why = "mot.ground_homography: " + std::to_string(n) + " numbers, want 9 (row-major h11..h33)";
        return false;
    }
    if (std::abs(cv::determinant(*H)) < 1e-12) {
        *why = "mot.ground_homography is singular";
        return false;
    }
    return true;
}
} // namespace

bool MotProcessor::configure(
    const Config& config, const CameraInfo& camera, const ProcessorContext& context, std::string* why)
{
    if (camera.format != PixelFormat::Bgr8) {
        *why = "the mot mode tracks by colour and wants BGR frames; " + camera.name + " delivers " +
            std::string(to_string(camera.format)) + " (set camera.format = \"BGR3\")";
        return false;
    }
    context_ = context;
    params_.image_width = camera.width;
    params_.image_height = camera.height;
    params_.max_targets = kMaxTargets;
    params_.max_detections = kMaxDetections;
    params_.particles = config.mot.particles;
    params_.lambda = config.mot.lambda;
    params_.colour.hue_bins = config.mot.histogram_bins;
    params_.colour.sat_bins = config.mot.histogram_bins;
    params_.colour.value_bins = config.mot.histogram_bins;
    params_.association =
        config.mot.association == "hungarian" ? mot::Association::Hungarian : mot::Association::NearestGated;
    params_.motion_compensation = config.mot.motion_compensation;
    params_.dynamics_sigma = config.mot.dynamics_sigma;
    params_.damping = config.mot.damping;
    params_.detection_sigma = config.mot.detection_sigma;
    params_.detection_likelihood_px = config.mot.detection_likelihood_px;
    params_.gate = config.mot.gate;
    params_.max_spread = config.mot.max_spread;
    params_.max_missed_frames = config.mot.max_missed_frames;
    params_.max_occluded_frames = config.mot.max_occluded_frames;
    params_.birth_max_iou = config.mot.birth_max_iou;
    params_.confirm_frames = config.mot.confirm_frames;
    if (!parse_homography(config.mot.ground_homography, &params_.H_ground_from_image, why)) {
        return false;
    }
    if (!tracker_.configure(params_, why)) {
        *why = "mot: " + *why;
        return false;
    }
    current_.resize(kMaxDetections);
    detect_every_ = std::max(1, config.mot.detect_every);

    from_file_ = config.mot.detector == "file";
    if (from_file_) {
        if (!mot::read_mot_file(config.mot.detections, mot::MotFileKind::Detections, &file_detections_, why)) {
            *why = "mot.detections: " + *why;
            return false;
        }
        std::stable_sort(file_detections_.begin(), file_detections_.end(),
            [](const mot::MotBox& a, const mot::MotBox& b) { return a.frame < b.frame; });
    } else {
        mot::DetectorParams dp;
        dp.kind = config.mot.detector == "cascade" ? mot::DetectorKind::Cascade : mot::DetectorKind::Hog;
        dp.scale = config.mot.detect_scale;
        dp.max_detections = kMaxDetections;
        if (!detector_.configure(dp, why)) {
            *why = "mot.detector = \"" + config.mot.detector + "\": " + *why;
            return false;
        }
        detect_stage_ = std::make_unique<SlowStage<Frame, std::vector<mot::Detection>>>(
            context.deterministic ? StageMode::Deterministic : StageMode::Live, context.detect_delay_frames,
            [this](const Frame& frame) {
                std::vector<mot::Detection> out;
                detector_.detect(frame.view().mat(), &out);
                return out;
            });
    }
    capacity_ = context.expected_frames > 0 ? static_cast<std::size_t>(context.expected_frames) : kLiveResultCapacity;
    frames_.reserve(capacity_);
    records_.reserve(capacity_ * 8);
    return true;
}

void MotProcessor::start()
{
    if (detect_stage_) {
        detect_stage_->start();
    }
}

void MotProcessor::stop()
{
    if (detect_stage_) {
        detect_stage_->stop();
    }
}

void MotProcessor::process(int64_t frame_index, const Capture& capture)
{
    ++frames_seen_;
    const Frame& frame = capture.frames[0];
    current_count_ = 0;
    bool detector_ran = true; // a det.txt covers every frame
    if (from_file_) {
        const int mot_frame = static_cast<int>(frame_index) + 1; // MOTChallenge frames count from 1
        while (file_next_ < file_detections_.size() && file_detections_[file_next_].frame < mot_frame) {
            ++file_next_;
        }
        while (file_next_ < file_detections_.size() && file_detections_[file_next_].frame == mot_frame) {
            const mot::MotBox& b = file_detections_[file_next_++];
            if (current_count_ < current_.size()) {
                current_[current_count_++] = {b.left_px, b.top_px, b.width_px, b.height_px, b.confidence};
            }
        }
    } else {
        if (frame_index % detect_every_ == 0) {
            detect_stage_->submit(frame_index, frame.share());
        }
        std::optional<std::vector<mot::Detection>> d = detect_stage_->collect(frame_index);
        detector_ran = d.has_value();
        if (d) {
            current_count_ = std::min(d->size(), current_.size());
            std::copy_n(d->begin(), current_count_, current_.begin());
        }
    }
    detections_total_ += current_count_;

    const auto t0 = std::chrono::steady_clock::now();
    if (!tracker_.process(
            frame.view(), current_.data(), static_cast<int>(current_count_), &last_error_, detector_ran)) {
        ++failed_frames_;
        return;
    }
    track_ms_.record(ms_since(t0));

    if (frames_.size() < capacity_) {
        MotFrameResult r;
        r.t_ns = capture.t_ns;
        r.frame = frame_index;
        r.detections = static_cast<int>(current_count_);
        r.tracks = tracker_.track_count();
        r.first_track = records_.size();
        for (const mot::TrackOutput& t : last_tracks()) {
            records_.push_back({t.id, static_cast<float>(t.left_px), static_cast<float>(t.top_px),
                static_cast<float>(t.width_px), static_cast<float>(t.height_px)});
            max_id_ = std::max(max_id_, t.id);
        }
        frames_.push_back(r);
    }
}

StageTimings MotProcessor::stage_timings() const
{
    StageTimings t = {{"track", &track_ms_}};
    if (detect_stage_) {
        t.emplace_back("detect", &detect_stage_->timing());
    }
    return t;
}

uint64_t MotProcessor::digest() const
{
    uint64_t h = kFnvOffset;
    for (const MotFrameResult& r : frames_) {
        fnv1a(&h, &r.t_ns, sizeof r.t_ns);
        fnv1a(&h, &r.detections, sizeof r.detections);
        fnv1a(&h, &r.tracks, sizeof r.tracks);
        for (int i = 0; i < r.tracks; ++i) {
            const MotTrackRecord& t = records_[r.first_track + static_cast<std::size_t>(i)];
            const float box[] = {t.left_px, t.top_px, t.width_px, t.height_px};
            fnv1a(&h, &t.id, sizeof t.id);
            fnv1a(&h, box, sizeof box);
        }
    }
    return h;
}

std::vector<mot::MotBox> MotProcessor::result_boxes() const
{
    std::vector<mot::MotBox> out;
    for (const MotFrameResult& r : frames_) {
        for (int i = 0; i < r.tracks; ++i) {
            const MotTrackRecord& t = records_[r.first_track + static_cast<std::size_t>(i)];
            out.push_back({static_cast<int>(r.frame) + 1, t.id, t.left_px, t.top_px, t.width_px, t.height_px, 1.0});
        }
    }
    return out;
}

nlohmann::json MotProcessor::results() const
{
    nlohmann::json frames = nlohmann::json::array();
    for (const MotFrameResult& r : frames_) {
        nlohmann::json tracks = nlohmann::json::array();
        for (int i = 0; i < r.tracks; ++i) {
            const MotTrackRecord& t = records_[r.first_track + static_cast<std::size_t>(i)];
            tracks.push_back({t.id, std::round(t.left_px * 10) / 10, std::round(t.top_px * 10) / 10,
                std::round(t.width_px * 10) / 10, std::round(t.height_px * 10) / 10});
        }
        frames.push_back({{"t_ns", r.t_ns}, {"frame", r.frame}, {"detections", r.detections}, {"tracks", tracks}});
    }
    char digest_text[17];
    std::snprintf(digest_text, sizeof digest_text, "%016llx", static_cast<unsigned long long>(digest()));
    return {{"frames_seen", frames_seen_}, {"frames_kept", frames_.size()}, {"failed_frames", failed_frames_},
        {"detector", from_file_ ? "file" : "worker"},
        {"detect_skipped", detect_stage_ ? detect_stage_->skipped() : 0},
        {"detect_delay_frames", detect_stage_ && context_.deterministic ? context_.detect_delay_frames : 0},
        {"detections", detections_total_}, {"track_ids", max_id_}, {"last_error", last_error_},
        {"digest", digest_text}, {"frames", frames}};
}

std::string MotProcessor::status_text() const
{
    char text[96];
    std::snprintf(text, sizeof text, "tracks %d, ids %d, detections %zu", tracker_.track_count(), max_id_,
        current_count_);
    return text;
}

} // namespace ocellus
