// Loading and validating the Ocellus configuration.
//
// The file is TOML, parsed by toml++. kSchema below is the only list of keys: for each its dotted path,
// the Config member it sets (whose initialiser is the default), the accepted range or choices, whether it
// is a path, and a one-line meaning. Validation walks the parsed document against that table and
// collects every problem instead of stopping at the first, so a user fixes a file in one round.
// kRules holds the few constraints that tie two keys together; they are checked after all single keys
// and reported at the later of the two keys in the file.
//
// toml::parse_error and every other exception stay inside this file: both entry points turn them into
// ConfigError values and return false.

#include "config/config.h"

#include <sys/stat.h>
#include <system_error>

#include <toml++/toml.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstddef>
#include <exception>
#include <fcntl.h>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <string_view>
#include <tuple>
#include <type_traits>
#include <unistd.h>
#include <utility>
#include <variant>

namespace ocellus {

namespace {

// A config file larger than this is certainly not a config file.
constexpr std::size_t kMaxFileBytes = 1 << 20;
// Suggest a known name when an unknown one is within this many single-character edits.
constexpr std::size_t kMaxSuggestionDistance = 2;

using FieldRef = std::variant<std::string*, int*, int64_t*, double*, bool*>;
using FieldAccessor = FieldRef (*)(Config&);

// The Config member a key sets: field<&Config::camera, &CameraConfig::width>.
template <auto kSection, auto kMember>
FieldRef field(Config& config)
{
    return &((config.*kSection).*kMember);
}

// Closed interval [min, max] unless an end is marked open. Integer ranges are always closed.
struct Range {
    double min = 0.0;
    double max = 0.0;
    bool min_open = false;
    bool max_open = false;
};

struct KeySpec {
    std::string_view path {}; // dotted: "<table>.<key>", e.g. "camera.width"
    FieldAccessor field = nullptr;
    std::optional<Range> range {}; // numbers
    std::vector<std::string_view> choices {}; // enumerated strings
    int multiple_of = 0; // integers: must be a multiple of this (0: any)
    bool odd = false; // integers: must be odd
    bool is_path = false; // strings: relative values resolved against the file's folder
    std::string_view doc {};
};

// Every key of the configuration, one group per [table], in the order of Config.
const std::vector<KeySpec>& schema()
{
    static const std::vector<KeySpec> kSchema = {
        {.path = "general.mode",
            .field = &field<&Config::general, &GeneralConfig::mode>,
            .choices = {"monitor", "sar", "panorama", "agv", "head", "slam", "mot"},
            .doc = "What the appliance does: image-health monitor, planar-object tracking (SAR), panorama "
                   "stitching with a live preview, AGV obstacle stop, head tracking, stereo SLAM or multi-object "
                   "tracking."},
        {.path = "general.log_level",
            .field = &field<&Config::general, &GeneralConfig::log_level>,
            .choices = {"error", "warning", "info", "debug"},
            .doc = "Least severe log messages that are written."},

        {.path = "camera.backend",
            .field = &field<&Config::camera, &CameraConfig::backend>,
            .choices = {"replay", "v4l2", "libcamera"},
            .doc = "Frame source: a recording, a V4L2 device or a libcamera camera."},
        {.path = "camera.input",
            .field = &field<&Config::camera, &CameraConfig::input>,
            .is_path = true,
            .doc = "Replay input: ASL recording folder, video file or image-pair folder."},
        {.path = "camera.device",
            .field = &field<&Config::camera, &CameraConfig::device>,
            .doc = "Capture device of the v4l2 backend: a path, or a name in /dev/v4l/by-id or /dev/v4l/by-path."},
        {.path = "camera.width",
            .field = &field<&Config::camera, &CameraConfig::width>,
            .range = Range {16, 8192},
            .doc = "Frame width in pixels."},
        {.path = "camera.height",
            .field = &field<&Config::camera, &CameraConfig::height>,
            .range = Range {16, 8192},
            .doc = "Frame height in pixels."},
        {.path = "camera.format",
            .field = &field<&Config::camera, &CameraConfig::format>,
            .choices = {"GREY", "Y16", "YUYV", "NV12", "MJPG", "BGR3", "auto"},
            .doc = "Pixel format, as a V4L2 fourcc."},
        {.path = "camera.rate_hz",
            .field = &field<&Config::camera, &CameraConfig::rate_hz>,
            .range = Range {0, 1000, true, false},
            .doc = "Requested frame rate in frames per second."},
        {.path = "camera.buffers",
            .field = &field<&Config::camera, &CameraConfig::buffers>,
            .range = Range {2, 32},
            .doc = "Capture buffers queued to the driver."},
        {.path = "camera.timeout_ms",
            .field = &field<&Config::camera, &CameraConfig::timeout_ms>,
            .range = Range {10, 60000},
            .doc = "A capture slower than this, in milliseconds, counts as a stall."},
        {.path = "camera.controls",
            .field = &field<&Config::camera, &CameraConfig::controls>,
            .doc = "V4L2 controls set after every open, \"name=value, ...\": v4l2-ctl names "
                   "(exposure_time_absolute, gain, auto_exposure) or numeric ids (0x009a0902)."},
        {.path = "camera.dmabuf",
            .field = &field<&Config::camera, &CameraConfig::dmabuf>,
            .doc = "Export capture buffers as DMABUF (VIDIOC_EXPBUF) where the driver can."},
        {.path = "camera.mjpg_decode",
            .field = &field<&Config::camera, &CameraConfig::mjpg_decode>,
            .choices = {"BGR", "GREY"},
            .doc = "What MJPG frames are decoded to (libturbojpeg)."},
        {.path = "camera.reconnect_initial_ms",
            .field = &field<&Config::camera, &CameraConfig::reconnect_initial_ms>,
            .range = Range {1, 60000},
            .doc = "Delay before the first attempt to re-open a lost device, in milliseconds."},
        {.path = "camera.reconnect_max_ms",
            .field = &field<&Config::camera, &CameraConfig::reconnect_max_ms>,
            .range = Range {1, 600000},
            .doc = "The reconnect delay doubles after each failed attempt up to this, in milliseconds."},
        {.path = "camera.stereo",
            .field = &field<&Config::camera, &CameraConfig::stereo>,
            .choices = {"none", "pair", "side_by_side"},
            .doc = "v4l2 stereo: two devices paired by timestamp, or one device's frame split in halves."},
        {.path = "camera.device_right",
            .field = &field<&Config::camera, &CameraConfig::device_right>,
            .doc = "Right camera's device node when camera.stereo = \"pair\"."},
        {.path = "camera.max_skew_ms",
            .field = &field<&Config::camera, &CameraConfig::max_skew_ms>,
            .range = Range {0, 1000, true, false},
            .doc = "Largest timestamp difference of a stereo pair, in milliseconds; others are unpaired."},
        {.path = "camera.libcamera_id",
            .field = &field<&Config::camera, &CameraConfig::libcamera_id>,
            .doc = "Camera of the libcamera backend, by libcamera id (`cam --list`); empty: the first one."},
        {.path = "camera.calibration",
            .field = &field<&Config::camera, &CameraConfig::calibration>,
            .is_path = true,
            .doc = "Folder with cam0/sensor.yaml (and cam1/ for stereo), EuRoC layout: intrinsics and T_BS "
                   "mounting of a live camera, replacing a recording's own; empty: none."},

        {.path = "replay.realtime",
            .field = &field<&Config::replay, &ReplayConfig::realtime>,
            .doc = "Pace frames at their recorded timestamps; false replays as fast as possible."},
        {.path = "replay.loop",
            .field = &field<&Config::replay, &ReplayConfig::loop>,
            .doc = "Start again at the end of the input."},
        {.path = "replay.max_frames",
            .field = &field<&Config::replay, &ReplayConfig::max_frames>,
            .range = Range {0, 1e9},
            .doc = "Stop after this many frames; 0 plays them all."},
        {.path = "replay.on_error",
            .field = &field<&Config::replay, &ReplayConfig::on_error>,
            .choices = {"skip", "fail"},
            .doc = "What a corrupt frame or index line does: skip it (and count it) or fail the run."},
        {.path = "replay.preload",
            .field = &field<&Config::replay, &ReplayConfig::preload>,
            .doc = "Decode the whole input into memory before starting."},
        {.path = "replay.detect_delay_frames",
            .field = &field<&Config::replay, &ReplayConfig::detect_delay_frames>,
            .range = Range {0, 100},
            .doc = "Slow-stage results arrive exactly this many frames late, so replays are "
                   "deterministic."},

        {.path = "record.output",
            .field = &field<&Config::record, &RecordConfig::output>,
            .is_path = true,
            .doc = "Folder of the ASL recording that is written; empty: nothing is recorded."},
        {.path = "record.frames",
            .field = &field<&Config::record, &RecordConfig::frames>,
            .range = Range {0, 1e9},
            .doc = "Frames to record; 0 records until stopped."},
        {.path = "record.fsync",
            .field = &field<&Config::record, &RecordConfig::fsync>,
            .doc = "fsync each image and the index: safe against power loss, but slower."},

        {.path = "monitor.dark_level",
            .field = &field<&Config::monitor, &MonitorConfig::dark_level>,
            .range = Range {0, 255},
            .doc = "Pixels at or below this 8-bit level count as under-exposed."},
        {.path = "monitor.bright_level",
            .field = &field<&Config::monitor, &MonitorConfig::bright_level>,
            .range = Range {0, 255},
            .doc = "Pixels at or above this 8-bit level count as over-exposed."},
        {.path = "monitor.tile_px",
            .field = &field<&Config::monitor, &MonitorConfig::tile_px>,
            .range = Range {4, 512},
            .doc = "Side of the square tiles of the texture measure, in pixels."},
        {.path = "monitor.min_eigenvalue",
            .field = &field<&Config::monitor, &MonitorConfig::min_eigenvalue>,
            .range = Range {0, 1e9},
            .doc = "A tile whose smaller structure-tensor eigenvalue is below this counts as "
                   "textureless."},
        {.path = "monitor.texture_every",
            .field = &field<&Config::monitor, &MonitorConfig::texture_every>,
            .range = Range {1, 1000},
            .doc = "Run the texture measure on every n-th frame."},

        {.path = "can.backend",
            .field = &field<&Config::can, &CanConfig::backend>,
            .choices = {"sim", "socketcan"},
            .doc = "CAN bus: an in-process simulated bus or a Linux SocketCAN interface."},
        {.path = "can.interface",
            .field = &field<&Config::can, &CanConfig::interface>,
            .doc = "SocketCAN interface name."},
        {.path = "can.bitrate",
            .field = &field<&Config::can, &CanConfig::bitrate>,
            .range = Range {10000, 1000000},
            .doc = "CAN bit rate in bit/s."},

        {.path = "canopen.left_node",
            .field = &field<&Config::canopen, &CanopenConfig::left_node>,
            .range = Range {1, 127},
            .doc = "CANopen node id of the left wheel drive."},
        {.path = "canopen.right_node",
            .field = &field<&Config::canopen, &CanopenConfig::right_node>,
            .range = Range {1, 127},
            .doc = "CANopen node id of the right wheel drive."},
        {.path = "canopen.counts_per_rev",
            .field = &field<&Config::canopen, &CanopenConfig::counts_per_rev>,
            .range = Range {0, 1e9, true, false},
            .doc = "Encoder counts per wheel revolution (drive units to wheel radians)."},
        {.path = "canopen.sync_period_ms",
            .field = &field<&Config::canopen, &CanopenConfig::sync_period_ms>,
            .range = Range {1, 1000},
            .doc = "Period of the SYNC the master produces; the drives send their feedback on it."},
        {.path = "canopen.heartbeat_timeout_ms",
            .field = &field<&Config::canopen, &CanopenConfig::heartbeat_timeout_ms>,
            .range = Range {10, 10000},
            .doc = "A drive whose heartbeat is missing this long is lost: every drive goes to quick stop."},
        {.path = "canopen.command_timeout_ms",
            .field = &field<&Config::canopen, &CanopenConfig::command_timeout_ms>,
            .range = Range {0, 60000},
            .doc = "No speed command for this long puts every drive into quick stop; 0: no watchdog."},

        {.path = "gpio.backend",
            .field = &field<&Config::gpio, &GpioConfig::backend>,
            .choices = {"sim", "libgpiod"},
            .doc = "GPIO lines: simulated or through libgpiod."},
        {.path = "gpio.chip",
            .field = &field<&Config::gpio, &GpioConfig::chip>,
            .doc = "GPIO chip name or device node of the libgpiod backend."},
        {.path = "gpio.estop_line",
            .field = &field<&Config::gpio, &GpioConfig::estop_line>,
            .doc = "Name or offset of the emergency-stop input line; empty: no e-stop input."},
        {.path = "gpio.estop_active_low",
            .field = &field<&Config::gpio, &GpioConfig::estop_active_low>,
            .doc = "The e-stop input reads low when the stop is pressed."},
        {.path = "gpio.reset_line",
            .field = &field<&Config::gpio, &GpioConfig::reset_line>,
            .doc = "Name or offset of the operator's reset button: after an e-stop the drives stay stopped "
                   "until it is pressed with the e-stop released (or POST /api/drives/reset); empty: no button."},
        {.path = "gpio.reset_active_low",
            .field = &field<&Config::gpio, &GpioConfig::reset_active_low>,
            .doc = "The reset button reads low when pressed."},
        {.path = "gpio.projector_line",
            .field = &field<&Config::gpio, &GpioConfig::projector_line>,
            .doc = "Name or offset of the projector-enable output of the sar mode: active while the object is "
                   "tracked and the projection is on the display, inactive when it is lost and at stop; empty: none."},
        {.path = "gpio.projector_active_low",
            .field = &field<&Config::gpio, &GpioConfig::projector_active_low>,
            .doc = "The projector-enable line is driven low to enable the projector."},
        {.path = "gpio.panorama_line",
            .field = &field<&Config::gpio, &GpioConfig::panorama_line>,
            .doc = "Name or offset of the panorama mode's capture button: each press blends the current frame "
                   "into the mosaic; empty: none."},
        {.path = "gpio.panorama_active_low",
            .field = &field<&Config::gpio, &GpioConfig::panorama_active_low>,
            .doc = "The capture button pulls its line low when pressed."},

        {.path = "sar.object",
            .field = &field<&Config::sar, &SarConfig::object>,
            .is_path = true,
            .doc = "Image of the planar object to find and track."},
        {.path = "sar.features",
            .field = &field<&Config::sar, &SarConfig::features>,
            .range = Range {10, 10000},
            .doc = "Features detected in the object image and in each detection frame."},
        {.path = "sar.min_tracked",
            .field = &field<&Config::sar, &SarConfig::min_tracked>,
            .range = Range {4, 10000},
            .doc = "With fewer tracked features than this the object counts as lost and is detected "
                   "again."},
        {.path = "sar.detect_every",
            .field = &field<&Config::sar, &SarConfig::detect_every>,
            .range = Range {1, 1000},
            .doc = "Run feature detection on every n-th frame."},
        {.path = "sar.interval_frames",
            .field = &field<&Config::sar, &SarConfig::interval_frames>,
            .range = Range {1, 100000},
            .doc = "Frames between updates of the adaptive threshold."},
        {.path = "sar.threshold_method",
            .field = &field<&Config::sar, &SarConfig::threshold_method>,
            .choices = {"otsu", "intermodes", "isodata", "moments", "percentile"},
            .doc = "Histogram method that picks the adaptive threshold."},
        {.path = "sar.object_width_m",
            .field = &field<&Config::sar, &SarConfig::object_width_m>,
            .range = Range {0, 100, true, false},
            .doc = "Width of the physical object (the printed object image), in metres: the unit of the poses."},
        {.path = "sar.content",
            .field = &field<&Config::sar, &SarConfig::content>,
            .is_path = true,
            .doc = "Image projected onto the object, stretched over it; empty: the object image itself."},
        {.path = "sar.camera_calibration",
            .field = &field<&Config::sar, &SarConfig::camera_calibration>,
            .is_path = true,
            .doc = "Camera intrinsics, an OpenCV YAML with camera_matrix and distortion_coefficients (as "
                   "`ocellus calibrate` writes); empty: the camera's own (a recording's cam0/sensor.yaml)."},
        {.path = "sar.projector_calibration",
            .field = &field<&Config::sar, &SarConfig::projector_calibration>,
            .is_path = true,
            .doc = "Projector calibration, an OpenCV YAML with projector_width, projector_height, projector_matrix "
                   "(3x3) and T_proj_from_cam (4x4, metres: the camera-to-projector transform X); empty: a "
                   "projector at the camera with the camera's intrinsics and resolution (replay)."},
        {.path = "sar.max_features",
            .field = &field<&Config::sar, &SarConfig::max_features>,
            .range = Range {4, 65536},
            .doc = "Scene features tracked at most; detected features beyond it are dropped."},
        {.path = "sar.verified_points",
            .field = &field<&Config::sar, &SarConfig::verified_points>,
            .range = Range {0, 5000},
            .doc = "Corners of the object image a detection projects by its ORB fit and keeps when they track and "
                   "correlate there (0: the ORB matches alone)."},
        {.path = "sar.lk_window_px",
            .field = &field<&Config::sar, &SarConfig::lk_window_px>,
            .range = Range {3, 63},
            .odd = true,
            .doc = "Window of the pyramidal Lucas-Kanade tracking, in pixels."},
        {.path = "sar.lk_levels",
            .field = &field<&Config::sar, &SarConfig::lk_levels>,
            .range = Range {0, 8},
            .doc = "Pyramid levels of the Lucas-Kanade tracking above the full-resolution image."},
        {.path = "sar.duplicate_px",
            .field = &field<&Config::sar, &SarConfig::duplicate_px>,
            .range = Range {0, 100},
            .doc = "A detected feature closer than this to a tracked one, in pixels, is a duplicate and dropped."},
        {.path = "sar.detect_delay_frames",
            .field = &field<&Config::sar, &SarConfig::detect_delay_frames>,
            .range = Range {1, 100},
            .doc = "Deterministic replay: a detection result reaches the tracker exactly this many frames after the "
                   "frame it ran on (live: as soon as the worker finishes)."},

        {.path = "panorama.capture_every",
            .field = &field<&Config::panorama, &PanoramaConfig::capture_every>,
            .range = Range {0, 1000000},
            .doc = "A capture every this many frames, as if the button were pressed (for replays); 0: captures "
                   "only on POST /api/panorama/capture or the button (gpio.panorama_line)."},
        {.path = "panorama.output",
            .field = &field<&Config::panorama, &PanoramaConfig::output>,
            .is_path = true,
            .doc = "PNG file the mosaic is written to after every blend (written aside, then renamed over it); "
                   "empty: not written."},
        {.path = "panorama.blend_delay_frames",
            .field = &field<&Config::panorama, &PanoramaConfig::blend_delay_frames>,
            .range = Range {1, 1000},
            .doc = "Deterministic replay: a blend takes effect exactly this many frames after its capture (live: "
                   "as soon as the blending thread finishes)."},
        {.path = "panorama.max_canvas_side",
            .field = &field<&Config::panorama, &PanoramaConfig::max_canvas_side>,
            .range = Range {64, 32768},
            .doc = "Largest side of the mosaic, in pixels; a capture that would grow it beyond is refused."},
        {.path = "panorama.bands",
            .field = &field<&Config::panorama, &PanoramaConfig::bands>,
            .range = Range {1, 10},
            .doc = "Levels of the multi-band blending across the seam."},
        {.path = "panorama.seam",
            .field = &field<&Config::panorama, &PanoramaConfig::seam>,
            .choices = {"dp", "voronoi", "graphcut"},
            .doc = "How the seam between the mosaic and a new frame is found: dynamic programming, Voronoi "
                   "(nearest centre) or graph cut."},
        {.path = "panorama.gain_compensation",
            .field = &field<&Config::panorama, &PanoramaConfig::gain_compensation>,
            .doc = "Scale a captured frame to the mosaic's brightness over their overlap before blending."},
        {.path = "panorama.max_overlap_residual",
            .field = &field<&Config::panorama, &PanoramaConfig::max_overlap_residual>,
            .range = Range {0, 255},
            .doc = "A capture whose frame differs from the mosaic where they overlap by more than this mean "
                   "absolute grey difference is refused and the mosaic kept (a wrong live homography); 0: no check."},
        {.path = "panorama.preview_width",
            .field = &field<&Config::panorama, &PanoramaConfig::preview_width>,
            .range = Range {16, 8192},
            .doc = "Width of the live preview (the mosaic with the frame over it) sent to the display."},
        {.path = "panorama.preview_height",
            .field = &field<&Config::panorama, &PanoramaConfig::preview_height>,
            .range = Range {16, 8192},
            .doc = "Height of the live preview."},

        {.path = "agv.max_disparity",
            .field = &field<&Config::agv, &AgvConfig::max_disparity>,
            .range = Range {16, 256},
            .multiple_of = 16,
            .doc = "Largest disparity searched, in pixels."},
        {.path = "agv.census_width",
            .field = &field<&Config::agv, &AgvConfig::census_width>,
            .range = Range {3, 9},
            .odd = true,
            .doc = "Width of the census transform window, in pixels."},
        {.path = "agv.census_height",
            .field = &field<&Config::agv, &AgvConfig::census_height>,
            .range = Range {3, 7},
            .odd = true,
            .doc = "Height of the census transform window, in pixels."},
        {.path = "agv.aggregation",
            .field = &field<&Config::agv, &AgvConfig::aggregation>,
            .choices = {"wta", "sgm4", "sgm8"},
            .doc = "Cost aggregation: winner-takes-all, or semi-global matching along 4 or 8 paths."},
        {.path = "agv.p1",
            .field = &field<&Config::agv, &AgvConfig::p1>,
            .range = Range {1, 1000},
            .doc = "SGM penalty for a disparity change of one pixel between neighbours."},
        {.path = "agv.p2",
            .field = &field<&Config::agv, &AgvConfig::p2>,
            .range = Range {1, 10000},
            .doc = "SGM penalty for a disparity change of more than one pixel between neighbours."},
        {.path = "agv.camera_height_m",
            .field = &field<&Config::agv, &AgvConfig::camera_height_m>,
            .range = Range {0, 10, true, false},
            .doc = "Height of the camera above the floor, in metres."},
        {.path = "agv.camera_tilt_deg",
            .field = &field<&Config::agv, &AgvConfig::camera_tilt_deg>,
            .range = Range {-90, 90},
            .doc = "Downward tilt of the camera's optical axis, in degrees."},
        {.path = "agv.corridor_width_m",
            .field = &field<&Config::agv, &AgvConfig::corridor_width_m>,
            .range = Range {0, 20, true, false},
            .doc = "Width of the driving corridor checked for obstacles, in metres."},
        {.path = "agv.ttc_slow_s",
            .field = &field<&Config::agv, &AgvConfig::ttc_slow_s>,
            .range = Range {0, 60, true, false},
            .doc = "Below this time to collision, in seconds, the vehicle is told to slow down."},
        {.path = "agv.ttc_stop_s",
            .field = &field<&Config::agv, &AgvConfig::ttc_stop_s>,
            .range = Range {0, 60, true, false},
            .doc = "Below this time to collision, in seconds, the vehicle is told to stop."},

        {.path = "agv.uniqueness_percent",
            .field = &field<&Config::agv, &AgvConfig::uniqueness_percent>,
            .range = Range {0, 100},
            .doc = "Uniqueness test: the best matching cost must beat every other by this many percent; 0: off."},
        {.path = "agv.lr_check",
            .field = &field<&Config::agv, &AgvConfig::lr_check>,
            .doc = "Left-right consistency check of the disparities."},
        {.path = "agv.speckle_window_px",
            .field = &field<&Config::agv, &AgvConfig::speckle_window_px>,
            .range = Range {0, 1000000},
            .doc = "Speckle filter: connected regions of the disparity image smaller than this many pixels "
                   "(neighbours within `agv.speckle_range_px` of each other) are invalidated; isolated "
                   "mismatches on the floor would be false obstacles. 0 turns it off."},
        {.path = "agv.speckle_range_px",
            .field = &field<&Config::agv, &AgvConfig::speckle_range_px>,
            .range = Range {0, 64, true, false},
            .doc = "Speckle filter: the largest disparity difference, in pixels, between neighbours of one "
                   "region."},
        {.path = "agv.half_resolution",
            .field = &field<&Config::agv, &AgvConfig::half_resolution>,
            .doc = "Match a 2x2-averaged pair and scale the disparities back up (the paper's half-resolution mode)."},
        {.path = "agv.row_range",
            .field = &field<&Config::agv, &AgvConfig::row_range>,
            .doc = "Search each row only up to the disparity of the highest object plane (paper section 3.5), from "
                   "camera_height_m and camera_tilt_deg. Off by default: walls and wall landmarks rise through that "
                   "plane, and rows above its horizon search only 16 disparities, so a wall nearer than f B / 16 "
                   "loses its disparity. Turn it on only where nothing near is taller."},
        {.path = "agv.max_object_height_m",
            .field = &field<&Config::agv, &AgvConfig::max_object_height_m>,
            .range = Range {0, 10, true, false},
            .doc = "Row range: height of the tallest thing near the vehicle, below the camera, in metres."},
        {.path = "agv.min_obstacle_height_m",
            .field = &field<&Config::agv, &AgvConfig::min_obstacle_height_m>,
            .range = Range {0, 10, true, false},
            .doc = "Obstacles lower than this, in metres, are ignored (the paper: 10 cm)."},
        {.path = "agv.stop_distance_m",
            .field = &field<&Config::agv, &AgvConfig::stop_distance_m>,
            .range = Range {0, 100},
            .doc = "Stop whatever the speed when an obstacle in the corridor is this close, in metres."},
        {.path = "agv.interleave",
            .field = &field<&Config::agv, &AgvConfig::interleave>,
            .doc = "Look for landmarks and floor lines on alternate frames (the paper's frames A and B); false: both "
                   "every frame."},
        {.path = "agv.landmarks",
            .field = &field<&Config::agv, &AgvConfig::landmarks>,
            .doc = "Landmarks of the map: \"id:x,y,z,facing_deg[,floor]; ...\" in metres and degrees (facing: the "
                   "direction from the landmark towards its reader)."},
        {.path = "agv.lines",
            .field = &field<&Config::agv, &AgvConfig::lines>,
            .doc = "Painted floor lines of the map, parallel to its axes: \"x1,y1,x2,y2; ...\" in metres."},
        {.path = "agv.start_x_m",
            .field = &field<&Config::agv, &AgvConfig::start_x_m>,
            .range = Range {-1e6, 1e6},
            .doc = "Initial x of the vehicle in the map, in metres."},
        {.path = "agv.start_y_m",
            .field = &field<&Config::agv, &AgvConfig::start_y_m>,
            .range = Range {-1e6, 1e6},
            .doc = "Initial y of the vehicle in the map, in metres."},
        {.path = "agv.start_yaw_deg",
            .field = &field<&Config::agv, &AgvConfig::start_yaw_deg>,
            .range = Range {-360, 360},
            .doc = "Initial heading of the vehicle in the map, in degrees counter-clockwise from x."},
        {.path = "agv.speed_mps",
            .field = &field<&Config::agv, &AgvConfig::speed_mps>,
            .range = Range {0, 10},
            .doc = "Cruise speed commanded to the wheels with no obstacle in the way, in m/s."},
        {.path = "agv.slow_speed_mps",
            .field = &field<&Config::agv, &AgvConfig::slow_speed_mps>,
            .range = Range {0, 10},
            .doc = "Speed commanded after a slow-down, in m/s."},
        {.path = "agv.wheel_radius_m",
            .field = &field<&Config::agv, &AgvConfig::wheel_radius_m>,
            .range = Range {0, 10, true, false},
            .doc = "Radius of the drive wheels, in metres."},
        {.path = "agv.track_m",
            .field = &field<&Config::agv, &AgvConfig::track_m>,
            .range = Range {0, 10, true, false},
            .doc = "Distance between the two drive wheels, in metres."},
        {.path = "agv.wheel_acceleration_radps2",
            .field = &field<&Config::agv, &AgvConfig::wheel_acceleration_radps2>,
            .range = Range {0, 1e4, true, false},
            .doc = "Profile acceleration of the wheel drives, in rad/s^2 of the wheel."},
        {.path = "agv.wheel_quick_stop_radps2",
            .field = &field<&Config::agv, &AgvConfig::wheel_quick_stop_radps2>,
            .range = Range {0, 1e4, true, false},
            .doc = "Quick-stop deceleration of the wheel drives, in rad/s^2 of the wheel."},
        {.path = "agv.sim_estop_frame",
            .field = &field<&Config::agv, &AgvConfig::sim_estop_frame>,
            .range = Range {-1, 1e12},
            .doc = "Simulation and tests: press the e-stop at this frame index; -1: never."},

        {.path = "head.bind_address",
            .field = &field<&Config::head, &HeadConfig::bind_address>,
            .doc = "Local IP address of the head's UDP socket."},
        {.path = "head.udp_port",
            .field = &field<&Config::head, &HeadConfig::udp_port>,
            .range = Range {1, 65535},
            .doc = "UDP port of the head's socket."},
        {.path = "head.home_at_start",
            .field = &field<&Config::head, &HeadConfig::home_at_start>,
            .doc = "Move the head to its home position at start."},
        {.path = "head.joints",
            .field = &field<&Config::head, &HeadConfig::joints>,
            .doc =
                "Joint overrides of the ISR head table, \"name:min,max,vmax,amax,counts[,node[,home_line[,home_pos]]]; "
                "...\" in degrees, mm or 0..1 (lens); \"name:off\" removes a joint; empty: the paper's table."},
        {.path = "head.focal_px",
            .field = &field<&Config::head, &HeadConfig::focal_px>,
            .range = Range {0, 1e5, true, false},
            .doc = "Focal length of the tracking camera in pixels, for gaze control."},
        {.path = "head.pursuit_gain",
            .field = &field<&Config::head, &HeadConfig::pursuit_gain>,
            .range = Range {0, 100},
            .doc = "Smooth pursuit: velocity per radian of predicted gaze error, in 1/s."},
        {.path = "head.saccade_threshold_deg",
            .field = &field<&Config::head, &HeadConfig::saccade_threshold_deg>,
            .range = Range {0, 90, true, false},
            .doc = "Gaze errors larger than this, in degrees, are corrected by a saccade instead of pursuit."},
        {.path = "head.command_latency_ms",
            .field = &field<&Config::head, &HeadConfig::command_latency_ms>,
            .range = Range {0, 1000, false, true},
            .doc =
                "Delay from a gaze command to motion, added to the measured capture-to-command time for prediction."},
        {.path = "head.sim_estop_frame",
            .field = &field<&Config::head, &HeadConfig::sim_estop_frame>,
            .range = Range {-1, 1e12},
            .doc = "Simulation and tests: press the e-stop at this frame index; -1: never."},
        {.path = "head.calib_pan_deg",
            .field = &field<&Config::head, &HeadConfig::calib_pan_deg>,
            .range = Range {0, 45, true, false},
            .doc = "`ocellus calibrate rotation`: the eye pans from -this to +this, in degrees."},
        {.path = "head.calib_tilt_deg",
            .field = &field<&Config::head, &HeadConfig::calib_tilt_deg>,
            .range = Range {0, 45, true, false},
            .doc = "`ocellus calibrate rotation`: the eye tilts from -this to +this, in degrees."},
        {.path = "head.calib_pan_views",
            .field = &field<&Config::head, &HeadConfig::calib_pan_views>,
            .range = Range {2, 50},
            .doc = "`ocellus calibrate rotation`: views per row of the serpentine pan/tilt schedule."},
        {.path = "head.calib_tilt_views",
            .field = &field<&Config::head, &HeadConfig::calib_tilt_views>,
            .range = Range {2, 50},
            .doc = "`ocellus calibrate rotation`: rows of the schedule (tilt steps)."},
        {.path = "head.calib_output",
            .field = &field<&Config::head, &HeadConfig::calib_output>,
            .is_path = true,
            .doc =
                "OpenCV FileStorage YAML that `ocellus calibrate rotation` writes (--output overrides); empty: none."},
        {.path = "head.left_oca_mm",
            .field = &field<&Config::head, &HeadConfig::left_oca_mm>,
            .range = Range {-1000, 1000},
            .doc =
                "Position of the left lens (left_oca joint), in mm, at which its centre of projection is on the eye's "
                "rotation centre (`ocellus calibrate oca` measures it); the lens moves there each time it is homed (at "
                "start, and on a HOME over UDP)."},
        {.path = "head.right_oca_mm",
            .field = &field<&Config::head, &HeadConfig::right_oca_mm>,
            .range = Range {-1000, 1000},
            .doc = "The same for the right lens (right_oca joint)."},
        {.path = "head.oca_probe_mm",
            .field = &field<&Config::head, &HeadConfig::oca_probe_mm>,
            .range = Range {0, 1000, true, false},
            .doc = "`ocellus calibrate oca`: the first rotation sweeps put the lens this far either side of its start, "
                   "in mm."},
        {.path = "head.oca_tolerance_mm",
            .field = &field<&Config::head, &HeadConfig::oca_tolerance_mm>,
            .range = Range {0, 100, true, false},
            .doc =
                "`ocellus calibrate oca`: done when the lens position of least parallax moves less than this, in mm."},
        {.path = "head.oca_max_sweeps",
            .field = &field<&Config::head, &HeadConfig::oca_max_sweeps>,
            .range = Range {4, 50},
            .doc = "`ocellus calibrate oca`: rotation sweeps at most, before the check at the result."},
        {.path = "head.target",
            .field = &field<&Config::head, &HeadConfig::target>,
            .choices = {"template", "sar", "mot"},
            .doc = "What the gaze follows: the patch at the image centre of the first frame, the SAR planar tracker's "
                   "object (sar.* keys; the centre of its outline; no projection), or a multi-target tracker's track "
                   "(mot.* keys; the centre of its box)."},
        {.path = "head.target_id",
            .field = &field<&Config::head, &HeadConfig::target_id>,
            .range = Range {0, 1000000},
            .doc = "With head.target = \"mot\": the track id followed; 0: the oldest track, held until it is lost, "
                   "then the oldest again."},
        {.path = "head.switch_inputs",
            .field = &field<&Config::head, &HeadConfig::switch_inputs>,
            .choices = {"sim", "gpio"},
            .doc = "Home and limit switches: computed from the simulated drives' true positions, or read from GPIO "
                   "lines (the joints' home_line, head.limit_lines) on gpio.backend."},
        {.path = "head.limit_lines",
            .field = &field<&Config::head, &HeadConfig::limit_lines>,
            .doc = "Limit switches on GPIO lines (gpio.chip): \"joint:negative_line,positive_line; ...\" "
                   "(\"-\" for none); home switches are the joints' home_line in head.joints."},
        {.path = "head.switches_active_low",
            .field = &field<&Config::head, &HeadConfig::switches_active_low>,
            .doc = "Home and limit switch lines read 0 while the switch is closed."},
        {.path = "head.lens_model",
            .field = &field<&Config::head, &HeadConfig::lens_model>,
            .is_path = true,
            .doc = "Zoom/focus model file (algorithms/calib/zoom_focus_model.h); the camera model follows the "
                   "left zoom and focus joints through its look-up table. Empty: fixed intrinsics."},

        {.path = "slam.sigma_u_px",
            .field = &field<&Config::slam, &SlamConfig::sigma_u_px>,
            .range = Range {0, 100, true, false},
            .doc = "Standard deviation of a feature's column measurement, in pixels."},
        {.path = "slam.sigma_v_px",
            .field = &field<&Config::slam, &SlamConfig::sigma_v_px>,
            .range = Range {0, 100, true, false},
            .doc = "Standard deviation of a feature's row measurement, in pixels."},
        {.path = "slam.sigma_d_px",
            .field = &field<&Config::slam, &SlamConfig::sigma_d_px>,
            .range = Range {0, 100, true, false},
            .doc = "Standard deviation of a feature's disparity measurement, in pixels."},
        {.path = "slam.depth_std_max_m",
            .field = &field<&Config::slam, &SlamConfig::depth_std_max_m>,
            .range = Range {0, 100, true, false},
            .doc = "Features whose depth standard deviation exceeds this, in metres, are not used."},
        {.path = "slam.gate_sigma",
            .field = &field<&Config::slam, &SlamConfig::gate_sigma>,
            .range = Range {0, 100, true, false},
            .doc = "Matching gate, in standard deviations of the predicted measurement."},
        {.path = "slam.accept_fraction",
            .field = &field<&Config::slam, &SlamConfig::accept_fraction>,
            .range = Range {0, 1, true, false},
            .doc = "Fraction of matched features that must agree for a pose update to be accepted."},
        {.path = "slam.first_estimate_jacobians",
            .field = &field<&Config::slam, &SlamConfig::first_estimate_jacobians>,
            .doc = "Linearise each observation at the landmark's first estimate and the motion between the "
                   "propagated poses (FEJ-EKF), so the filter gains no heading it cannot observe; false: the "
                   "standard EKF of the paper."},
        {.path = "slam.features",
            .field = &field<&Config::slam, &SlamConfig::features>,
            .range = Range {1, 10000},
            .doc = "Features tracked per frame."},
        {.path = "slam.method",
            .field = &field<&Config::slam, &SlamConfig::method>,
            .choices = {"odometry", "slam3d_batch", "slam3d", "slam3d_loop"},
            .doc = "EKF update: none (dead reckoning), innovation gating + batch update, feature validation (paper "
                   "IV.B), or feature validation with loop closure (paper V)."},
        {.path = "slam.matcher",
            .field = &field<&Config::slam, &SlamConfig::matcher>,
            .choices = {"census", "sgbm"},
            .doc = "Dense stereo matcher whose disparity each feature samples: Ocellus census SGM or OpenCV SGBM."},
        {.path = "slam.max_disparity",
            .field = &field<&Config::slam, &SlamConfig::max_disparity>,
            .range = Range {16, 256},
            .multiple_of = 16,
            .doc = "Disparity search range of the stereo matcher, in pixels."},
        {.path = "slam.init_frames",
            .field = &field<&Config::slam, &SlamConfig::init_frames>,
            .range = Range {1, 100},
            .doc = "Delayed initialisation: frames a feature must be tracked with a consistent position before it "
                   "becomes a landmark."},
        {.path = "slam.max_landmarks",
            .field = &field<&Config::slam, &SlamConfig::max_landmarks>,
            .range = Range {1, 4000},
            .doc = "Landmarks in the map (the EKF's size, allocated at start); past it new landmarks replace old "
                   "ones (slam.recycle_unseen_frames)."},
        {.path = "slam.max_depth_m",
            .field = &field<&Config::slam, &SlamConfig::max_depth_m>,
            .range = Range {0, 1000, true, false},
            .doc = "Features farther than this, in metres, are not used; also the longest occupancy-grid ray."},
        {.path = "slam.odometry_sigma_v_mps",
            .field = &field<&Config::slam, &SlamConfig::odometry_sigma_v_mps>,
            .range = Range {0, 10, true, false},
            .doc = "Odometry noise: standard deviation of the forward speed of each step, in m/s."},
        {.path = "slam.odometry_sigma_omega_radps",
            .field = &field<&Config::slam, &SlamConfig::odometry_sigma_omega_radps>,
            .range = Range {0, 10, true, false},
            .doc = "Odometry noise: standard deviation of the turn rate of each step, in rad/s."},
        {.path = "slam.loop_bound_m",
            .field = &field<&Config::slam, &SlamConfig::loop_bound_m>,
            .range = Range {0, 100, true, false},
            .doc = "Loop closure: old landmarks within this distance (plus 3 sigma) of a new feature are "
                   "hypotheses, in metres."},
        {.path = "slam.loop_max_dissimilarity",
            .field = &field<&Config::slam, &SlamConfig::loop_max_dissimilarity>,
            .range = Range {0, 255, true, false},
            .doc = "Loop closure: largest KLT dissimilarity (mean absolute grey difference) of an accepted match."},
        {.path = "slam.loop_min_unseen_frames",
            .field = &field<&Config::slam, &SlamConfig::loop_min_unseen_frames>,
            .range = Range {1, 1000000},
            .doc = "Loop closure: a landmark unseen for this many frames is old (a loop-closure candidate)."},
        {.path = "slam.retire_after",
            .field = &field<&Config::slam, &SlamConfig::retire_after>,
            .range = Range {0, 1000},
            .doc = "Map management (slam3d, slam3d_loop): once a landmark has been offered to the feature "
                   "validation this many times, it is retired (no longer observed) if the validation left out more "
                   "than slam.retire_rejected_fraction of them; 0: never."},
        {.path = "slam.retire_rejected_fraction",
            .field = &field<&Config::slam, &SlamConfig::retire_rejected_fraction>,
            .range = Range {0, 1, false, true},
            .doc = "Map management: share of a landmark's observations the validation may leave out before the "
                   "landmark is retired."},
        {.path = "slam.recycle_unseen_frames",
            .field = &field<&Config::slam, &SlamConfig::recycle_unseen_frames>,
            .range = Range {0, 1000000},
            .doc = "Map management: once the map holds slam.max_landmarks, a new landmark takes the place of a "
                   "retired one, or else of the least observed among those unseen for this many frames (it is "
                   "marginalised out of the filter); 0: a full map takes no new landmarks."},
        {.path = "slam.output_dir",
            .field = &field<&Config::slam, &SlamConfig::output_dir>,
            .is_path = true,
            .doc = "Folder the trajectory (TUM), landmark map (CSV) and occupancy grid (map_server PGM + YAML) "
                   "are written to when the mode stops; created if missing."},
        {.path = "slam.grid_resolution_m",
            .field = &field<&Config::slam, &SlamConfig::grid_resolution_m>,
            .range = Range {0.005, 10},
            .doc = "Cell size of the occupancy grid, in metres."},
        {.path = "slam.grid_size_m",
            .field = &field<&Config::slam, &SlamConfig::grid_size_m>,
            .range = Range {0, 10000, true, false},
            .doc = "Side of the square occupancy grid, centred on the start pose, in metres."},

        {.path = "mot.detector",
            .field = &field<&Config::mot, &MotConfig::detector>,
            .choices = {"hog", "cascade", "file"},
            .doc = "Person detector: OpenCV HOG, a cascade classifier, or detections read from a file."},
        {.path = "mot.detections",
            .field = &field<&Config::mot, &MotConfig::detections>,
            .is_path = true,
            .doc = "MOTChallenge det.txt read when mot.detector = \"file\"."},
        {.path = "mot.particles",
            .field = &field<&Config::mot, &MotConfig::particles>,
            .range = Range {1, 10000},
            .doc = "Particles per track."},
        {.path = "mot.association",
            .field = &field<&Config::mot, &MotConfig::association>,
            .choices = {"nearest", "hungarian"},
            .doc = "Detection-to-track association: nearest neighbour or the Hungarian method."},
        {.path = "mot.histogram_bins",
            .field = &field<&Config::mot, &MotConfig::histogram_bins>,
            .range = Range {2, 256},
            .doc = "Bins per channel of the colour-histogram appearance model."},
        {.path = "mot.lambda",
            .field = &field<&Config::mot, &MotConfig::lambda>,
            .range = Range {0, 1000, true, false},
            .doc = "Sharpness of the appearance likelihood (larger: sharper)."},
        {.path = "mot.detect_every",
            .field = &field<&Config::mot, &MotConfig::detect_every>,
            .range = Range {1, 1000},
            .doc = "Run the person detector (hog, cascade) on every n-th frame, on a worker thread."},
        {.path = "mot.detect_scale",
            .field = &field<&Config::mot, &MotConfig::detect_scale>,
            .range = Range {0.25, 4},
            .doc = "Resize the frame by this factor before detection; above 1 finds smaller (farther) people."},
        {.path = "mot.ground_homography",
            .field = &field<&Config::mot, &MotConfig::ground_homography>,
            .doc = "Image-to-ground-plane homography, nine row-major numbers \"h11,...,h33\", in which "
                   "targets move and are associated; empty: the image plane."},
        {.path = "mot.motion_compensation",
            .field = &field<&Config::mot, &MotConfig::motion_compensation>,
            .doc = "Camera-motion compensation: the frame-to-frame homography of the background (corners "
                   "outside the tracks, Lucas-Kanade, RANSAC) is chained onto the ground mapping, for a "
                   "panning camera. Off by default: a fixed camera does not need it, and it costs about 2.5 ms "
                   "a frame at 768x576 (`ocellus-bench mot`)."},
        {.path = "mot.dynamics_sigma",
            .field = &field<&Config::mot, &MotConfig::dynamics_sigma>,
            .range = Range {0, 10000, true, false},
            .doc = "Process noise of the AR(2) dynamics per frame, in ground units (the ground homography's; pixels "
                   "without one)."},
        {.path = "mot.damping",
            .field = &field<&Config::mot, &MotConfig::damping>,
            .range = Range {0, 1},
            .doc = "AR(2) dynamics x_t = (1 + d) x_t-1 - d x_t-2 + noise: 1 keeps the velocity (constant velocity), "
                   "lower lets it decay through an occlusion, 0 is a random walk."},
        {.path = "mot.detection_sigma",
            .field = &field<&Config::mot, &MotConfig::detection_sigma>,
            .range = Range {0, 10000, true, false},
            .doc = "Spread of the detection-driven part of the boosted proposal, in ground units."},
        {.path = "mot.detection_likelihood_px",
            .field = &field<&Config::mot, &MotConfig::detection_likelihood_px>,
            .range = Range {0, 1000},
            .doc = "The detection given to a track is also an observation: its foot point weights each particle by a "
                   "Gaussian of this standard deviation in image pixels, besides the colour likelihood (about the "
                   "detector's own box jitter). 0 uses the detection in the proposal only, as the paper does."},
        {.path = "mot.gate",
            .field = &field<&Config::mot, &MotConfig::gate>,
            .range = Range {0, 100000, true, false},
            .doc = "Association gate: a detection farther than this from a track, in ground units, does not update it "
                   "(and may start a track)."},
        {.path = "mot.max_spread",
            .field = &field<&Config::mot, &MotConfig::max_spread>,
            .range = Range {0, 100000, true, false},
            .doc = "A track whose particles spread wider than this (standard deviation, ground units) is removed."},
        {.path = "mot.max_missed_frames",
            .field = &field<&Config::mot, &MotConfig::max_missed_frames>,
            .range = Range {0, 10000},
            .doc = "A track with no detection for more than this many frames (not counting those it is hidden behind "
                   "a nearer track) is removed."},
        {.path = "mot.max_occluded_frames",
            .field = &field<&Config::mot, &MotConfig::max_occluded_frames>,
            .range = Range {0, 10000},
            .doc = "Frames without a detection while a nearer track's box covers at least 0.3 of a track's box do not "
                   "count toward mot.max_missed_frames, up to this many frames without a detection in all: the track "
                   "waits for the person to come out from behind. At or below mot.max_missed_frames: no wait."},
        {.path = "mot.birth_max_iou",
            .field = &field<&Config::mot, &MotConfig::birth_max_iou>,
            .range = Range {0, 1},
            .doc =
                "A detection inside a track's gate that no track takes starts a new track when its box overlaps "
                "every track's box less than this (IoU): a person walking next to another's track, or back into view "
                "after their own was lost. 0 starts tracks only from detections outside every gate, as the paper "
                "does."},
        {.path = "mot.confirm_frames",
            .field = &field<&Config::mot, &MotConfig::confirm_frames>,
            .range = Range {1, 100},
            .doc = "A new track is reported, and gets its identity, once the detector has found it this many times "
                   "in a row from its first (each detector run: every mot.detect_every-th frame, every frame of a "
                   "det.txt); one it misses before then is dropped, so a false detection does not become a track. "
                   "1 reports every track from its first frame."},

        {.path = "http.enabled",
            .field = &field<&Config::http, &HttpConfig::enabled>,
            .doc = "Serve the operator surface: status page, MJPEG preview, Prometheus metrics and the "
                   "JSON API (`ocellus run --http-port N` also enables it)."},
        {.path = "http.bind_address",
            .field = &field<&Config::http, &HttpConfig::bind_address>,
            .doc = "Local IPv4 address the server listens on; 0.0.0.0 exposes it to the network."},
        {.path = "http.port",
            .field = &field<&Config::http, &HttpConfig::port>,
            .range = Range {1, 65535},
            .doc = "TCP port of the server."},
        {.path = "http.token",
            .field = &field<&Config::http, &HttpConfig::token>,
            .doc = "Secret the control endpoints (POST /api/...) need in `Authorization: Bearer`; empty "
                   "refuses every control request."},
        {.path = "http.max_connections",
            .field = &field<&Config::http, &HttpConfig::max_connections>,
            .range = Range {4, 1024},
            .doc = "Connections served at once (each MJPEG client holds one, all but 4 may be streams); "
                   "up to as many again wait, further ones are answered 503."},
        {.path = "http.max_request_bytes",
            .field = &field<&Config::http, &HttpConfig::max_request_bytes>,
            .range = Range {1024, 1048576},
            .doc = "Largest request (headers plus body) in bytes; larger ones get 413 or 431."},
        {.path = "http.stream_fps",
            .field = &field<&Config::http, &HttpConfig::stream_fps>,
            .range = Range {0, 60, true, false},
            .doc = "Preview frames encoded per second; every stream and snapshot client shares them."},
        {.path = "http.jpeg_quality",
            .field = &field<&Config::http, &HttpConfig::jpeg_quality>,
            .range = Range {10, 100},
            .doc = "JPEG quality of the preview (libjpeg scale)."},
        {.path = "http.record_dir",
            .field = &field<&Config::http, &HttpConfig::record_dir>,
            .is_path = true,
            .doc = "Folder under which POST /api/record/start creates one ASL recording per request."},

        {.path = "display.backend",
            .field = &field<&Config::display, &DisplayConfig::backend>,
            .choices = {"auto", "file", "drm", "none"},
            .doc = "Output of the sar mode (the projector) and the panorama mode (its live preview): PNG files, "
                   "DRM/KMS, or none; auto: file with the replay camera, drm otherwise."},
        {.path = "display.file",
            .field = &field<&Config::display, &DisplayConfig::file>,
            .is_path = true,
            .doc = "File display: the PNG each projector frame is written to (replacing the last); \"{n}\" in the "
                   "name numbers the frames."},
        {.path = "display.device",
            .field = &field<&Config::display, &DisplayConfig::device>,
            .doc = "DRM display: the card (\"/dev/dri/card0\"); empty: the first card with a connected connector."},
        {.path = "display.connector",
            .field = &field<&Config::display, &DisplayConfig::connector>,
            .doc = "DRM display: the connector (\"HDMI-A-1\"); empty: the first connected one."},
        {.path = "display.mode",
            .field = &field<&Config::display, &DisplayConfig::mode>,
            .doc = "DRM display: \"WxH\" or \"WxH@Hz\"; empty: the connector's preferred mode. It must hold the "
                   "projector resolution."},
    };
    return kSchema;
}

// A constraint between keys, checked once every key on its own is valid.
struct Rule {
    std::vector<std::string_view> keys; // the keys it reads; reported at the one latest in the file
    std::string_view doc;
    // Empty when the rule holds, else the message.
    std::string (*check)(const Config&);
};

const std::vector<Rule>& rules()
{
    static const std::vector<Rule> kRules = {
        {{"monitor.dark_level", "monitor.bright_level"}, "`monitor.dark_level` < `monitor.bright_level`",
            [](const Config& c) -> std::string {
                if (c.monitor.dark_level < c.monitor.bright_level) {
                    return {};
                }
                return "monitor.dark_level = " + std::to_string(c.monitor.dark_level) +
                    " must be less than monitor.bright_level = " + std::to_string(c.monitor.bright_level);
            }},
        {{"slam.grid_resolution_m", "slam.grid_size_m"}, "`slam.grid_size_m` / `slam.grid_resolution_m` <= 8192 cells",
            [](const Config& c) -> std::string {
                constexpr double kMaxGridCells = 8192;
                if (c.slam.grid_size_m / c.slam.grid_resolution_m <= kMaxGridCells) {
                    return {};
                }
                return "slam.grid_size_m = " + std::to_string(c.slam.grid_size_m) +
                    " over slam.grid_resolution_m = " + std::to_string(c.slam.grid_resolution_m) +
                    " is more than 8192 cells a side";
            }},
        {{"sar.min_tracked", "sar.features"}, "`sar.min_tracked` <= `sar.features`",
            [](const Config& c) -> std::string {
                if (c.sar.min_tracked <= c.sar.features) {
                    return {};
                }
                return "sar.min_tracked = " + std::to_string(c.sar.min_tracked) +
                    " must not exceed sar.features = " + std::to_string(c.sar.features);
            }},
        {{"sar.min_tracked", "sar.max_features"}, "`sar.min_tracked` <= `sar.max_features`",
            [](const Config& c) -> std::string {
                if (c.sar.min_tracked <= c.sar.max_features) {
                    return {};
                }
                return "sar.min_tracked = " + std::to_string(c.sar.min_tracked) +
                    " must not exceed sar.max_features = " + std::to_string(c.sar.max_features);
            }},
        {{"gpio.projector_line", "gpio.estop_line", "gpio.reset_line"},
            "`gpio.projector_line` is not `gpio.estop_line` or `gpio.reset_line`",
            [](const Config& c) -> std::string {
                const std::string& p = c.gpio.projector_line;
                if (!p.empty() && (p == c.gpio.estop_line || p == c.gpio.reset_line)) {
                    return "gpio.projector_line = \"" + p +
                        "\" is already an input (gpio.estop_line or gpio.reset_line)";
                }
                return {};
            }},
        {{"gpio.panorama_line", "gpio.projector_line", "gpio.estop_line", "gpio.reset_line"},
            "`gpio.panorama_line` is not another configured line",
            [](const Config& c) -> std::string {
                const std::string& p = c.gpio.panorama_line;
                if (!p.empty() && (p == c.gpio.projector_line || p == c.gpio.estop_line || p == c.gpio.reset_line)) {
                    return "gpio.panorama_line = \"" + p +
                        "\" is already in use (gpio.projector_line, gpio.estop_line or gpio.reset_line)";
                }
                return {};
            }},
        {{"gpio.reset_line", "gpio.estop_line"}, "`gpio.reset_line` needs `gpio.estop_line`, on another line",
            [](const Config& c) -> std::string {
                if (c.gpio.reset_line.empty()) {
                    return {};
                }
                if (c.gpio.estop_line.empty()) {
                    return "gpio.reset_line = \"" + c.gpio.reset_line +
                        "\" needs gpio.estop_line: the reset button clears e-stop trips of that line";
                }
                if (c.gpio.reset_line == c.gpio.estop_line) {
                    return "gpio.reset_line and gpio.estop_line are both \"" + c.gpio.reset_line + "\"";
                }
                return {};
            }},
        {{"agv.census_width", "agv.census_height"},
            "`agv.census_width` * `agv.census_height` <= 64 (the census bits fit in 64 bits)",
            [](const Config& c) -> std::string {
                constexpr int kMaxCensusBits = 64;
                if (c.agv.census_width * c.agv.census_height <= kMaxCensusBits) {
                    return {};
                }
                return "census window " + std::to_string(c.agv.census_width) + "x" +
                    std::to_string(c.agv.census_height) + " has more than " + std::to_string(kMaxCensusBits) +
                    " pixels";
            }},
        {{"agv.p1", "agv.p2"}, "`agv.p1` < `agv.p2`",
            [](const Config& c) -> std::string {
                if (c.agv.p1 < c.agv.p2) {
                    return {};
                }
                return "agv.p1 = " + std::to_string(c.agv.p1) +
                    " must be less than agv.p2 = " + std::to_string(c.agv.p2);
            }},
        {{"agv.ttc_stop_s", "agv.ttc_slow_s"}, "`agv.ttc_stop_s` < `agv.ttc_slow_s`",
            [](const Config& c) -> std::string {
                if (c.agv.ttc_stop_s < c.agv.ttc_slow_s) {
                    return {};
                }
                return "agv.ttc_stop_s must be less than agv.ttc_slow_s";
            }},
        {{"mot.detector", "mot.detections"}, "`mot.detections` is set when `mot.detector` = `\"file\"`",
            [](const Config& c) -> std::string {
                if (c.mot.detector != "file" || !c.mot.detections.empty()) {
                    return {};
                }
                return "mot.detector = \"file\" needs mot.detections (the det.txt to read)";
            }},
    };
    return kRules;
}

// ---- small helpers -------------------------------------------------------------------------------------

enum class ValueType { kString, kInteger, kFloat, kBoolean };

ValueType value_type(const FieldRef& ref)
{
    switch (ref.index()) {
    case 0: return ValueType::kString;
    case 1:
    case 2: return ValueType::kInteger;
    case 3: return ValueType::kFloat;
    default: return ValueType::kBoolean;
    }
}

std::string_view type_name(ValueType type)
{
    switch (type) {
    case ValueType::kString: return "string";
    case ValueType::kInteger: return "integer";
    case ValueType::kFloat: return "float";
    case ValueType::kBoolean: return "boolean";
    }
    return "?";
}

std::string_view type_name(toml::node_type type)
{
    switch (type) {
    case toml::node_type::string: return "string";
    case toml::node_type::integer: return "integer";
    case toml::node_type::floating_point: return "float";
    case toml::node_type::boolean: return "boolean";
    case toml::node_type::date: return "date";
    case toml::node_type::time: return "time";
    case toml::node_type::date_time: return "date-time";
    case toml::node_type::array: return "array";
    case toml::node_type::table: return "table";
    case toml::node_type::none: break;
    }
    return "nothing";
}

std::string_view section_of(std::string_view path)
{
    const auto dot = path.find('.');
    return dot == std::string_view::npos ? std::string_view {} : path.substr(0, dot);
}

std::string_view leaf_of(std::string_view path)
{
    const auto dot = path.find('.');
    return dot == std::string_view::npos ? path : path.substr(dot + 1);
}

// The tables, in schema order.
std::vector<std::string_view> sections()
{
    std::vector<std::string_view> names;
    for (const KeySpec& spec : schema()) {
        const std::string_view section = section_of(spec.path);
        if (!section.empty() && std::find(names.begin(), names.end(), section) == names.end()) {
            names.push_back(section);
        }
    }
    return names;
}

// The key names (without the table) accepted in `section`.
std::vector<std::string_view> keys_of(std::string_view section)
{
    std::vector<std::string_view> names;
    for (const KeySpec& spec : schema()) {
        if (section_of(spec.path) == section) {
            names.push_back(leaf_of(spec.path));
        }
    }
    return names;
}

// The first table that has a key named `leaf`, or empty.
std::string_view table_holding(std::string_view leaf)
{
    for (const KeySpec& spec : schema()) {
        if (leaf_of(spec.path) == leaf) {
            return section_of(spec.path);
        }
    }
    return {};
}

const KeySpec* find_spec(std::string_view path)
{
    for (const KeySpec& spec : schema()) {
        if (spec.path == path) {
            return &spec;
        }
    }
    return nullptr;
}

// Optimal string alignment distance (Levenshtein plus adjacent transpositions), or a value above
// `limit` as soon as the distance is certain to exceed it.
std::size_t edit_distance(std::string_view a, std::string_view b, std::size_t limit)
{
    const std::size_t length_gap = a.size() > b.size() ? a.size() - b.size() : b.size() - a.size();
    if (length_gap > limit) {
        return limit + 1;
    }
    std::vector<std::size_t> before(b.size() + 1), previous(b.size() + 1), current(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) {
        previous[j] = j;
    }
    for (std::size_t i = 1; i <= a.size(); ++i) {
        current[0] = i;
        for (std::size_t j = 1; j <= b.size(); ++j) {
            const std::size_t cost = a[i - 1] == b[j - 1] ? 0 : 1;
            current[j] = std::min({previous[j] + 1, current[j - 1] + 1, previous[j - 1] + cost});
            if (i > 1 && j > 1 && a[i - 1] == b[j - 2] && a[i - 2] == b[j - 1]) {
                current[j] = std::min(current[j], before[j - 2] + 1);
            }
        }
        std::swap(before, previous);
        std::swap(previous, current);
    }
    return previous[b.size()];
}

// The closest of `candidates` within kMaxSuggestionDistance edits, or empty.
std::string_view suggest(std::string_view name, const std::vector<std::string_view>& candidates)
{
    std::string_view best;
    std::size_t best_distance = kMaxSuggestionDistance + 1;
    for (std::string_view candidate : candidates) {
        const std::size_t distance = edit_distance(name, candidate, kMaxSuggestionDistance);
        if (distance < best_distance) {
            best = candidate;
            best_distance = distance;
        }
    }
    return best;
}

std::string join(const std::vector<std::string_view>& names, std::string_view separator, std::string_view before = "",
    std::string_view after = "")
{
    std::string text;
    for (std::size_t i = 0; i < names.size(); ++i) {
        if (i > 0) {
            text += separator;
        }
        text += before;
        text += names[i];
        text += after;
    }
    return text;
}

// A string value as TOML would write it, with control characters escaped.
std::string quote(std::string_view text)
{
    constexpr std::size_t kMaxShown = 80;
    std::string quoted = "\"";
    for (std::size_t i = 0; i < text.size() && i < kMaxShown; ++i) {
        const unsigned char c = static_cast<unsigned char>(text[i]);
        if (c == '"' || c == '\\') {
            quoted += '\\';
            quoted += static_cast<char>(c);
        } else if (c < 0x20 || c == 0x7f) {
            constexpr char kHex[] = "0123456789abcdef";
            quoted += "\\u00";
            quoted += kHex[c >> 4];
            quoted += kHex[c & 0xf];
        } else {
            quoted += static_cast<char>(c);
        }
    }
    if (text.size() > kMaxShown) {
        quoted += "...";
    }
    quoted += '"';
    return quoted;
}

// Shortest text that reads back as `value`: "0.5", "1000", "nan".
std::string format_number(double value)
{
    if (std::isnan(value)) {
        return "nan";
    }
    if (std::isinf(value)) {
        return value > 0 ? "inf" : "-inf";
    }
    // Whole numbers in plain digits ("1000000000", not "1e+09") while that is exact.
    constexpr double kMaxPlainInteger = 1e15;
    if (value == std::trunc(value) && std::fabs(value) < kMaxPlainInteger) {
        return std::to_string(static_cast<int64_t>(value));
    }
    char buffer[64];
    const auto result = std::to_chars(buffer, buffer + sizeof buffer, value);
    return std::string(buffer, result.ptr);
}

// A float as a TOML float literal: always with a point or exponent ("30.0").
std::string format_float(double value)
{
    std::string text = format_number(value);
    if (text.find_first_of(".eian") == std::string::npos) {
        text += ".0";
    }
    return text;
}

std::string format_range(const Range& range, ValueType type)
{
    if (type == ValueType::kInteger) {
        return std::to_string(static_cast<int64_t>(range.min)) + ".." + std::to_string(static_cast<int64_t>(range.max));
    }
    return std::string(range.min_open ? "(" : "[") + format_number(range.min) + ", " + format_number(range.max) +
        (range.max_open ? ")" : "]");
}

std::string format_default(const FieldRef& ref)
{
    struct Visitor {
        std::string operator()(const std::string* v) const { return quote(*v); }
        std::string operator()(const int* v) const { return std::to_string(*v); }
        std::string operator()(const int64_t* v) const { return std::to_string(*v); }
        std::string operator()(const double* v) const { return format_float(*v); }
        std::string operator()(const bool* v) const { return *v ? "true" : "false"; }
    };
    return std::visit(Visitor {}, ref);
}

struct Position {
    int line = 0;
    int column = 0;
    bool operator<(const Position& other) const { return std::tie(line, column) < std::tie(other.line, other.column); }
};

Position position_of(const toml::source_region& region)
{
    return {static_cast<int>(region.begin.line), static_cast<int>(region.begin.column)};
}

// Where a key is written; falls back to its value when toml++ has no position for the key itself
// (tables that only exist implicitly, as in [camera.extra]).
Position position_of(const toml::key& key, const toml::node& value)
{
    const Position at_key = position_of(key.source());
    return at_key.line > 0 ? at_key : position_of(value.source());
}

// ---- validation ----------------------------------------------------------------------------------------

class Validator {
public:
    Validator(
        const std::string& name, std::filesystem::path base_dir, Config* config, std::vector<ConfigError>* errors) :
        name_(name), base_dir_(std::move(base_dir)), config_(config), errors_(errors)
    {
    }

    void validate(const toml::table& root)
    {
        const std::vector<std::string_view> tables = sections();
        for (const auto& [key, node] : root) {
            const std::string_view name = key.str();
            if (std::find(tables.begin(), tables.end(), name) != tables.end()) {
                validate_section(name, key, node);
            } else {
                unknown_at_top(key, node, tables);
            }
        }
        check_rules();
    }

private:
    void error(Position at, std::string key, std::string message)
    {
        errors_->push_back({name_, at.line, at.column, std::move(key), std::move(message)});
        ++error_count_;
    }

    void validate_section(std::string_view section, const toml::key& key, const toml::node& node)
    {
        const toml::table* table = node.as_table();
        if (table == nullptr) {
            error(position_of(key, node), std::string(section),
                "expected table, got " + std::string(type_name(node.type())));
            return;
        }
        for (const auto& [child_key, child] : *table) {
            const std::string path = std::string(section) + "." + std::string(child_key.str());
            if (const KeySpec* spec = find_spec(path)) {
                apply(*spec, child_key, child);
                continue;
            }
            const std::vector<std::string_view> known = keys_of(section);
            const std::string_view near = suggest(child_key.str(), known);
            std::string message = child.is_table()
                ? "unknown table [" + path + "]"
                : "unknown key '" + std::string(child_key.str()) + "' in [" + std::string(section) + "]";
            if (!near.empty()) {
                message += "; did you mean '" + std::string(near) + "'?";
            } else if (const std::string_view home = table_holding(child_key.str()); !home.empty()) {
                message += "; '" + std::string(child_key.str()) + "' belongs in [" + std::string(home) + "]";
            }
            message += "; [" + std::string(section) + "] accepts: " + join(known, ", ");
            error(position_of(child_key, child), path, std::move(message));
        }
    }

    // The top level holds only tables; a key there is most likely one of a table's keys.
    void unknown_at_top(const toml::key& key, const toml::node& node, const std::vector<std::string_view>& tables)
    {
        const std::string name(key.str());
        const bool is_table = node.is_table() || node.is_array_of_tables();
        std::string message;
        if (is_table) {
            message = "unknown table [" + name + "]";
            const std::string_view near = suggest(name, tables);
            if (!near.empty()) {
                message += "; did you mean [" + std::string(near) + "]?";
            }
        } else {
            message = "unknown key '" + name + "' at the top level";
            std::vector<std::string_view> leaves;
            for (const KeySpec& spec : schema()) {
                leaves.push_back(leaf_of(spec.path));
            }
            const std::string_view near = suggest(name, leaves);
            if (!near.empty()) {
                for (const KeySpec& spec : schema()) {
                    if (leaf_of(spec.path) == near) {
                        message += "; did you mean '" + std::string(near) + "' in [" +
                            std::string(section_of(spec.path)) + "]?";
                        break;
                    }
                }
            }
            message += "; the top level holds only tables";
        }
        message += "; the tables are " + join(tables, ", ", "[", "]");
        error(position_of(key, node), name, std::move(message));
    }

    void apply(const KeySpec& spec, const toml::key& key, const toml::node& node)
    {
        const std::string path(spec.path);
        const Position at = position_of(node.source()).line > 0 ? position_of(node.source()) : position_of(key, node);
        const FieldRef ref = spec.field(*config_);
        const ValueType expected = value_type(ref);
        const std::size_t errors_before = error_count_;
        auto wrong_type = [&] {
            error(at, path,
                "expected " + std::string(type_name(expected)) + ", got " + std::string(type_name(node.type())));
        };

        switch (expected) {
        case ValueType::kString: {
            const auto* value = node.as_string();
            if (value == nullptr) {
                wrong_type();
                break;
            }
            const std::string& text = value->get();
            if (!spec.choices.empty() &&
                std::find(spec.choices.begin(), spec.choices.end(), text) == spec.choices.end()) {
                std::string message =
                    path + " = " + quote(text) + " is not one of " + join(spec.choices, ", ", "\"", "\"");
                const std::string_view near = suggest(text, spec.choices);
                if (!near.empty()) {
                    message += "; did you mean \"" + std::string(near) + "\"?";
                }
                error(at, path, std::move(message));
                break;
            }
            *std::get<std::string*>(ref) = spec.is_path ? resolve(text) : text;
            break;
        }
        case ValueType::kInteger: {
            const auto* value = node.as_integer();
            if (value == nullptr) {
                wrong_type();
                break;
            }
            const int64_t number = value->get();
            if (!check_integer(spec, at, number)) {
                break;
            }
            if (std::holds_alternative<int*>(ref)) {
                *std::get<int*>(ref) = static_cast<int>(number);
            } else {
                *std::get<int64_t*>(ref) = number;
            }
            break;
        }
        case ValueType::kFloat: {
            double number = 0.0;
            if (const auto* real = node.as_floating_point()) {
                number = real->get();
            } else if (const auto* integer = node.as_integer()) {
                number = static_cast<double>(integer->get());
            } else {
                wrong_type();
                break;
            }
            if (spec.range && !in_range(*spec.range, number)) {
                error(at, path,
                    path + " = " + format_number(number) + " is outside " + format_range(*spec.range, expected));
                break;
            }
            *std::get<double*>(ref) = number;
            break;
        }
        case ValueType::kBoolean: {
            const auto* value = node.as_boolean();
            if (value == nullptr) {
                wrong_type();
                break;
            }
            *std::get<bool*>(ref) = value->get();
            break;
        }
        }
        if (error_count_ == errors_before) {
            set_at_[spec.path] = at;
        } else {
            failed_.push_back(spec.path);
        }
    }

    bool check_integer(const KeySpec& spec, Position at, int64_t number)
    {
        const std::string path(spec.path);
        Range range = spec.range.value_or(Range {static_cast<double>(std::numeric_limits<int>::min()),
            static_cast<double>(std::numeric_limits<int>::max())});
        if (!in_range(range, static_cast<double>(number))) {
            error(at, path,
                path + " = " + std::to_string(number) + " is outside " + format_range(range, ValueType::kInteger));
            return false;
        }
        if (spec.multiple_of > 0 && number % spec.multiple_of != 0) {
            error(at, path,
                path + " = " + std::to_string(number) + " is not a multiple of " + std::to_string(spec.multiple_of));
            return false;
        }
        if (spec.odd && number % 2 == 0) {
            error(at, path, path + " = " + std::to_string(number) + " is not odd");
            return false;
        }
        return true;
    }

    static bool in_range(const Range& range, double value)
    {
        // Written so that NaN fails every comparison and is rejected.
        const bool above_min = range.min_open ? value > range.min : value >= range.min;
        const bool below_max = range.max_open ? value < range.max : value <= range.max;
        return above_min && below_max;
    }

    std::string resolve(const std::string& value) const
    {
        if (value.empty() || base_dir_.empty()) {
            return value;
        }
        const std::filesystem::path path(value);
        if (path.is_absolute()) {
            return value;
        }
        return (base_dir_ / path).lexically_normal().string();
    }

    void check_rules()
    {
        for (const Rule& rule : rules()) {
            bool skipped = false;
            std::optional<Position> latest;
            std::string_view latest_key;
            for (std::string_view key : rule.keys) {
                if (std::find(failed_.begin(), failed_.end(), key) != failed_.end()) {
                    skipped = true;
                }
                const auto found = set_at_.find(key);
                if (found != set_at_.end() && (!latest || *latest < found->second)) {
                    latest = found->second;
                    latest_key = key;
                }
            }
            // A rule whose keys are all defaults holds (the defaults are tested to satisfy it); one
            // whose key already failed on its own would only repeat that error.
            if (skipped || !latest) {
                continue;
            }
            std::string message = rule.check(*config_);
            if (!message.empty()) {
                error(*latest, std::string(latest_key), std::move(message));
            }
        }
    }

    const std::string& name_;
    std::filesystem::path base_dir_;
    Config* config_;
    std::vector<ConfigError>* errors_;
    std::size_t error_count_ = 0;
    std::map<std::string_view, Position> set_at_; // keys set without error, where
    std::vector<std::string_view> failed_; // keys set with an error
};

bool parse_with_base(std::string_view text, const std::string& name, const std::filesystem::path& base_dir, Config* out,
    std::vector<ConfigError>* errors)
{
    std::vector<ConfigError> found;
    try {
        Config parsed;
        parsed.path = name;
        toml::table root;
        try {
            root = toml::parse(text, std::string_view(name));
        } catch (const toml::parse_error& e) {
            const Position at = position_of(e.source());
            found.push_back({name, at.line, at.column, "", "syntax error: " + std::string(e.description())});
        }
        if (found.empty()) {
            Validator(name, base_dir, &parsed, &found).validate(root);
        }
        std::stable_sort(found.begin(), found.end(), [](const ConfigError& a, const ConfigError& b) {
            return std::tie(a.line, a.column) < std::tie(b.line, b.column);
        });
        if (found.empty()) {
            if (out != nullptr) {
                *out = std::move(parsed);
            }
            return true;
        }
    } catch (const std::exception& e) {
        found.push_back({name, 0, 0, "", std::string("internal error: ") + e.what()});
    } catch (...) {
        found.push_back({name, 0, 0, "", "internal error"});
    }
    if (errors != nullptr) {
        errors->insert(errors->end(), std::make_move_iterator(found.begin()), std::make_move_iterator(found.end()));
    }
    return false;
}

// Reads a whole regular file, or says why not.
std::optional<std::string> read_file(const std::string& path, std::string* why)
{
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        *why = "cannot open: " + std::generic_category().message(errno);
        return std::nullopt;
    }
    struct FdCloser {
        int fd;
        ~FdCloser() { ::close(fd); }
    } closer {fd};
    struct stat info { };
    if (::fstat(fd, &info) != 0) {
        *why = "cannot read: " + std::generic_category().message(errno);
        return std::nullopt;
    }
    if (S_ISDIR(info.st_mode)) {
        *why = "cannot read: is a directory";
        return std::nullopt;
    }
    std::string text;
    char buffer[16384];
    for (;;) {
        const ssize_t n = ::read(fd, buffer, sizeof buffer);
        if (n < 0) {
            if (errno == EINTR) {
                continue;
            }
            *why = "cannot read: " + std::generic_category().message(errno);
            return std::nullopt;
        }
        if (n == 0) {
            break;
        }
        text.append(buffer, static_cast<std::size_t>(n));
        if (text.size() > kMaxFileBytes) {
            *why = "cannot read: larger than " + std::to_string(kMaxFileBytes) + " bytes";
            return std::nullopt;
        }
    }
    return text;
}

// Escapes what would break a markdown table cell.
std::string markdown_cell(std::string_view text)
{
    std::string cell;
    for (const char c : text) {
        if (c == '|') {
            cell += '\\';
        }
        cell += c;
    }
    return cell;
}

} // namespace

std::string ConfigError::to_string() const
{
    std::string text = file.empty() ? "<config>" : file;
    text += ':';
    if (line > 0) {
        text += std::to_string(line) + ':' + std::to_string(column) + ':';
    }
    text += ' ';
    if (!key.empty()) {
        text += key + ": ";
    }
    text += message;
    return text;
}

bool load_config(const std::string& path, Config* out, std::vector<ConfigError>* errors)
{
    try {
        std::string why;
        const std::optional<std::string> text = read_file(path, &why);
        if (!text) {
            if (errors != nullptr) {
                errors->push_back({path, 0, 0, "", why});
            }
            return false;
        }
        std::error_code ec;
        std::filesystem::path absolute = std::filesystem::absolute(path, ec);
        if (ec) {
            absolute = path;
        }
        return parse_with_base(*text, path, absolute.parent_path(), out, errors);
    } catch (const std::exception& e) {
        if (errors != nullptr) {
            errors->push_back({path, 0, 0, "", std::string("internal error: ") + e.what()});
        }
    } catch (...) {
        if (errors != nullptr) {
            errors->push_back({path, 0, 0, "", "internal error"});
        }
    }
    return false;
}

bool parse_config(std::string_view text, const std::string& name, Config* out, std::vector<ConfigError>* errors)
{
    try {
        return parse_with_base(text, name, std::filesystem::path(name).parent_path(), out, errors);
    } catch (...) {
        // parse_with_base catches everything itself; only building the base path can get here.
        if (errors != nullptr) {
            errors->push_back({name, 0, 0, "", "internal error"});
        }
    }
    return false;
}

std::string config_reference_markdown()
{
    Config defaults;
    std::string text = "| Key | Type | Default | Range or choices | Meaning |\n"
                       "|---|---|---|---|---|\n";
    for (const KeySpec& spec : schema()) {
        const FieldRef ref = spec.field(defaults);
        const ValueType type = value_type(ref);
        std::string type_text(type_name(type));
        if (spec.is_path) {
            type_text += " (path)";
        }
        std::string limits;
        if (spec.range) {
            limits = format_range(*spec.range, type);
        }
        if (spec.multiple_of > 0) {
            limits += ", multiple of " + std::to_string(spec.multiple_of);
        }
        if (spec.odd) {
            limits += ", odd";
        }
        if (!spec.choices.empty()) {
            limits = join(spec.choices, ", ", "`\"", "\"`");
        }
        text += "| `" + std::string(spec.path) + "` | " + type_text + " | `" + markdown_cell(format_default(ref)) +
            "` | " + markdown_cell(limits) + " | " + markdown_cell(spec.doc) + " |\n";
    }
    text += "\nThe key `camera.width` is `width` in the `[camera]` table. Relative paths are resolved against the "
            "folder of the configuration file. "
            "A float key also accepts an integer. Constraints between keys:\n\n";
    for (const Rule& rule : rules()) {
        text += "- " + std::string(rule.doc) + "\n";
    }
    return text;
}

std::string config_defaults_toml()
{
    Config defaults;
    std::string text;
    std::string_view current;
    for (const KeySpec& spec : schema()) {
        const std::string_view section = section_of(spec.path);
        if (section != current) {
            text += (text.empty() ? "[" : "\n[") + std::string(section) + "]\n";
            current = section;
        }
        text += "# " + std::string(spec.doc) + "\n";
        text += std::string(leaf_of(spec.path)) + " = " + format_default(spec.field(defaults)) + "\n";
    }
    return text;
}

} // namespace ocellus
