// The preview overlays of the sar, slam and mot modes on their bundled inputs: latch() on the frame
// thread allocates nothing after a warm-up, draw() paints what the mode found where it found it, and
// results() agrees with the mode's own per-frame results.

#include "alloc_counter.h"
#include "config/config.h"
#include "core/image.h"
#include "http/overlay.h"
#include "modes/mode_replay.h"
#include "modes/mot.h"
#include "modes/panorama.h"
#include "modes/sar.h"
#include "modes/slam.h"
#include "runtime/pipeline.h"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <opencv2/imgcodecs.hpp>

#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

using namespace ocellus;

namespace {

constexpr int64_t kWarmupFrames = 5;

// Latches every frame into the overlay (counting the frame thread's allocations after the warm-up)
// and keeps the newest frame of each camera as BGR.
class LatchingObserver final : public FrameObserver {
public:
    explicit LatchingObserver(ModeOverlay& overlay) : overlay_(overlay) { }

    void frame_processed(const FrameObservation& o, const ModeProcessor& processor) override
    {
        const bool count = o.frame_index >= kWarmupFrames;
        test::set_thread_allocation_counting(count);
        overlay_.latch(processor, o);
        test::set_thread_allocation_counting(false);
        ++latched_;
        for (int i = 0; i < o.capture->cameras && i < 2; ++i) {
            to_bgr(o.capture->frames[i].view(), frames_[i]);
        }
    }

    const cv::Mat& frame(int camera) const { return frames_[camera]; }
    int64_t latched() const { return latched_; }

private:
    ModeOverlay& overlay_;
    cv::Mat frames_[2];
    int64_t latched_ = 0;
};

struct OverlayRun {
    std::unique_ptr<ModeOverlay> overlay;
    nlohmann::json results;
    cv::Mat raw[2];
    cv::Mat drawn[2];
    uint64_t latch_allocations = 0;
    int64_t frames = 0;
};

OverlayRun run_with_overlay(const Config& config, ModeProcessor& processor, int64_t max_frames)
{
    std::unique_ptr<Camera> camera = test::open_mode_replay(config, max_frames, processor);
    std::string why;
    OverlayRun run;
    run.overlay = make_overlay(config.general.mode, processor, &why);
    REQUIRE_MESSAGE(run.overlay, why);
    LatchingObserver observer(*run.overlay);
    PipelineOptions po;
    po.deterministic = true;
    po.observer = &observer;
    Notifier notifier;
    PipelineResult result;
    test::reset_allocation_count();
    run_pipeline(*camera, processor, po, notifier, &result);
    run.latch_allocations = test::allocation_count();
    REQUIRE_MESSAGE(result.ok, result.error);
    run.frames = observer.latched();
    run.results = run.overlay->results();
    const char* dump = std::getenv("OCELLUS_OVERLAY_DUMP"); // a folder for the drawn previews
    for (int i = 0; i < 2; ++i) {
        if (!observer.frame(i).empty()) {
            run.raw[i] = observer.frame(i).clone();
            run.drawn[i] = run.raw[i].clone();
            run.overlay->draw(i, run.drawn[i]);
            if (dump != nullptr) {
                const std::string path = std::string(dump) + "/" + config.general.mode + "_cam" + std::to_string(i) + ".png";
                CHECK_MESSAGE(cv::imwrite(path, run.drawn[i]), path);
            }
        }
    }
    return run;
}

int count_colour(const cv::Mat& bgr, const cv::Vec3b& colour)
{
    int n = 0;
    for (int y = 0; y < bgr.rows; ++y) {
        const auto* p = bgr.ptr<cv::Vec3b>(y);
        for (int x = 0; x < bgr.cols; ++x) {
            n += p[x] == colour ? 1 : 0;
        }
    }
    return n;
}

// Whether draw() changed a pixel within one of `at`.
bool changed(const OverlayRun& run, int camera, cv::Point at)
{
    const cv::Mat& a = run.drawn[camera];
    const cv::Mat& b = run.raw[camera];
    for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
            const cv::Point p(at.x + dx, at.y + dy);
            if (cv::Rect(0, 0, a.cols, a.rows).contains(p) && a.at<cv::Vec3b>(p) != b.at<cv::Vec3b>(p)) {
                return true;
            }
        }
    }
    return false;
}

} // namespace

TEST_CASE("sar overlay: features, outline, pose and the projection inset")
{
    const Config config = test::load_mode_config(std::string(OCELLUS_SOURCE_DIR) + "/config/sar.toml");
    SarProcessor sar;
    const OverlayRun run = run_with_overlay(config, sar, 0);
    CHECK(run.latch_allocations == 0);
    REQUIRE(!sar.frames().empty());
    const SarFrameResult& last = sar.frames().back();
    const nlohmann::json& r = run.results;
    CHECK(r["frame_index"].get<int64_t>() == run.frames - 1);
    CHECK(r["tracking"].get<bool>() == last.tracking);
    CHECK(r["features"].get<int>() == last.features);
    CHECK(r["threshold_px"].get<double>() == doctest::Approx(last.threshold_px));
    REQUIRE_MESSAGE(last.tracking, "the bundled recording ends with the object tracked");
    REQUIRE(last.pose_ok);
    REQUIRE(r["corners_px"].size() == 4);
    for (std::size_t i = 0; i < 4; ++i) {
        CHECK(r["corners_px"][i][0].get<double>() == doctest::Approx(last.corners_px[i].x));
    }
    CHECK(r["pose"]["t_m"][2].get<double>() == doctest::Approx(last.T_cam_from_world.t[2]));

    const cv::Mat& drawn = run.drawn[0];
    // Every tracked feature is a filled green disc.
    const int green = count_colour(drawn, cv::Vec3b(80, 220, 80)) - count_colour(run.raw[0], cv::Vec3b(80, 220, 80));
    CHECK(green >= 3 * last.features);
    // The outline passes through the corners.
    for (const cv::Point2f& c : last.corners_px) {
        const cv::Point p(cvRound(c.x), cvRound(c.y));
        if (cv::Rect(0, 0, drawn.cols, drawn.rows).contains(p)) {
            CHECK(changed(run, 0, p));
        }
    }
    // The inset (projector aspect, 160 wide) in the lower right, with its border.
    const SarGeometry& g = sar.geometry();
    const int inset_h = 160 * g.projector_height / g.projector_width;
    const cv::Point inset_corner(drawn.cols - 6 - 160, drawn.rows - 6 - inset_h);
    CHECK(drawn.at<cv::Vec3b>(inset_corner) == cv::Vec3b(200, 200, 200));
    // The projection of a tracked object is not black.
    const cv::Mat inset = drawn(cv::Rect(inset_corner.x + 2, inset_corner.y + 14, 156, inset_h - 16));
    CHECK(cv::countNonZero(inset.reshape(1)) > inset.total() / 20);
    // The band is darker than the frame under it.
    CHECK(cv::mean(drawn(cv::Rect(0, 0, drawn.cols, 44)))[1] < cv::mean(run.raw[0](cv::Rect(0, 0, drawn.cols, 44)))[1]);
}

TEST_CASE("panorama overlay: features, the preview inset, the mosaic and the capture actions")
{
    Config config = test::load_mode_config(std::string(OCELLUS_SOURCE_DIR) + "/config/panorama.toml");
    config.display.backend = "none";
    config.panorama.output.clear();
    PanoramaProcessor panorama;
    const OverlayRun run = run_with_overlay(config, panorama, 0);
    CHECK(run.latch_allocations == 0);
    const PanoramaFrameResult& last = panorama.last();
    const nlohmann::json& r = run.results;
    CHECK(r["frame_index"].get<int64_t>() == run.frames - 1);
    REQUIRE_MESSAGE(last.tracking, "the bundled recording ends with the mosaic tracked");
    CHECK(r["tracking"] == true);
    CHECK(r["features"].get<int>() == last.features);
    REQUIRE(panorama.mosaic() != nullptr);
    CHECK(r["mosaic"]["width"].get<int>() == panorama.mosaic()->image.cols);
    CHECK(r["mosaic"]["frames"].get<int>() == panorama.mosaic()->frames);
    CHECK(r["counters"]["blends_applied"].get<uint64_t>() == panorama.counters().blends_applied);
    CHECK(r["last_blend"]["ok"] == true);
    REQUIRE(r["outline_px"].size() == 4);
    CHECK(r["outline_px"][2][0].get<double>() == doctest::Approx(last.outline_px[2].x));

    const cv::Mat& drawn = run.drawn[0];
    const int green = count_colour(drawn, cv::Vec3b(80, 220, 80)) - count_colour(run.raw[0], cv::Vec3b(80, 220, 80));
    CHECK(green >= 3 * last.features);
    // The inset (the preview's aspect, 240 wide) in the lower right, with its border, not black.
    const cv::Mat& preview = panorama.preview();
    const int inset_h = 240 * preview.rows / preview.cols;
    const cv::Point inset_corner(drawn.cols - 6 - 240, drawn.rows - 6 - inset_h);
    REQUIRE(cv::Rect(0, 0, drawn.cols, drawn.rows).contains(inset_corner));
    CHECK(drawn.at<cv::Vec3b>(inset_corner) == cv::Vec3b(200, 200, 200));
    const cv::Mat inset = drawn(cv::Rect(inset_corner.x + 2, inset_corner.y + 14, 236, inset_h - 16));
    CHECK(cv::countNonZero(inset.reshape(1)) > inset.total() / 4);

    // The actions: a capture and a reset are requested of the processor.
    std::string why;
    std::unique_ptr<ModeOverlay> overlay = make_overlay("panorama", panorama, &why);
    REQUIRE(overlay);
    std::vector<ModeAction> actions = overlay->actions();
    REQUIRE(actions.size() == 2);
    CHECK(actions[0].name == "panorama/capture");
    CHECK(actions[1].name == "panorama/reset");
    const ActionReply capture = actions[0].run(nlohmann::json::object());
    CHECK(capture.status == 202);
    CHECK(actions[1].run(nlohmann::json::object()).status == 202);
}

TEST_CASE("slam overlay: features on the left view, the map as a top view on the right")
{
    Config config = test::load_mode_config(std::string(OCELLUS_SOURCE_DIR) + "/config/slam.toml");
    config.slam.output_dir.clear(); // no files
    SlamProcessor slam;
    constexpr int64_t kFrames = 40;
    const OverlayRun run = run_with_overlay(config, slam, kFrames);
    CHECK(run.latch_allocations == 0);
    REQUIRE(run.frames == kFrames);
    const SlamFrameResult& last = slam.last();
    const nlohmann::json& r = run.results;
    CHECK(r["pose"]["x_m"].get<double>() == doctest::Approx(last.pose.x()));
    CHECK(r["landmarks"].get<int>() == last.landmarks);
    CHECK(r["landmarks_xy_m"].size() == static_cast<std::size_t>(slam.filter().ekf().num_landmarks()));
    REQUIRE(last.landmarks > 0);
    // The grid counts are those of the copy latched at most 5 frames ago: near the live grid's.
    CHECK(r["grid"]["free_cells"].get<int>() > 0);
    CHECK(r["grid"]["free_cells"].get<int>() <= slam.grid().free_cells());

    // Left view: a circle around each feature.
    int features_changed = 0;
    for (const slam::StereoFeature& f : slam.features()) {
        features_changed += changed(run, 0, cv::Point(cvRound(f.u_px) + 3, cvRound(f.v_px))) ? 1 : 0;
    }
    CHECK(features_changed >= static_cast<int>(slam.features().size()) * 3 / 4);
    // Right view: the top view replaces the image. Unknown cells are grey, free ones white, landmarks
    // orange discs, the robot a red triangle.
    const cv::Mat& top = run.drawn[1];
    REQUIRE(!top.empty());
    const double pixels = static_cast<double>(top.total());
    CHECK(count_colour(top, cv::Vec3b(128, 128, 128)) > 0.2 * pixels);
    CHECK(count_colour(top, cv::Vec3b(255, 255, 255)) > 0);
    CHECK(count_colour(top, cv::Vec3b(40, 160, 255)) > 0);
    CHECK(count_colour(top, cv::Vec3b(40, 40, 230)) > 0);
}

TEST_CASE("mot overlay: boxes with identities, detections and trails")
{
    const std::string video = "/usr/share/doc/opencv-doc/examples/data/vtest.avi";
    if (!std::filesystem::exists(video)) {
        MESSAGE("opencv-doc is not installed: skipped");
        return;
    }
    Config config = test::load_mode_config(std::string(OCELLUS_SOURCE_DIR) + "/config/mot.toml");
    REQUIRE(config.camera.input == video);
    config.mot.particles = 30; // faster under the sanitizers; the overlay does not depend on it
    MotProcessor mot;
    constexpr int64_t kFrames = 16;
    const OverlayRun run = run_with_overlay(config, mot, kFrames);
    CHECK(run.latch_allocations == 0);
    const nlohmann::json& r = run.results;
    const std::span<const mot::TrackOutput> tracks = mot.last_tracks();
    REQUIRE(r["tracks"].size() == tracks.size());
    REQUIRE(tracks.size() >= 2);
    CHECK(r["identities"].get<int>() >= static_cast<int>(tracks.size()));
    const cv::Rect image(0, 0, run.drawn[0].cols, run.drawn[0].rows);
    for (std::size_t i = 0; i < tracks.size(); ++i) {
        CHECK(r["tracks"][i]["id"].get<int>() == tracks[i].id);
        CHECK(r["tracks"][i]["box_px"][2].get<double>() == doctest::Approx(tracks[i].width_px));
        // The box's left edge is painted.
        const cv::Point left(cvRound(tracks[i].left_px), cvRound(tracks[i].top_px + 0.5 * tracks[i].height_px));
        if (image.contains(left)) {
            CHECK(changed(run, 0, left));
        }
    }
    CHECK(r["detections_px"].size() == mot.last_detections().size());
}
