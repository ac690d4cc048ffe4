#pragma once
// The Ocellus configuration: one TOML file, every key with an in-code default (the member
// initialisers below), validated strictly by load_config(). The schema table in config.cpp is the
// single place where keys, types, ranges and documentation live; `ocellus config-reference` prints it.
//
// Error convention of the app room: failures become a clear message naming the file, line and key at
// fault, a log line, and a non-zero exit (2 for bad configuration or usage) or a safe state.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace ocellus {

// Each struct is the [table] of the same name in the file: `general.mode` is `mode` in [general].
struct GeneralConfig {
    std::string mode = "monitor"; // monitor | sar | agv | head | slam | mot
    std::string log_level = "info"; // error | warning | info | debug
    bool operator==(const GeneralConfig&) const = default;
};

struct CameraConfig {
    std::string backend = "replay"; // replay | v4l2 | libcamera
    std::string input; // replay: ASL folder, video file or image-pair folder
    std::string device = "/dev/video0";
    int width = 640;
    int height = 480;
    std::string format = "GREY"; // GREY | Y16 | YUYV | NV12 | MJPG | BGR3 | auto (v4l2: best offered)
    double rate_hz = 30.0;
    int buffers = 4;
    int timeout_ms = 1000; // a capture slower than this counts as a stall
    std::string controls; // v4l2: "name=value, ..." (v4l2-ctl names or numeric ids)
    bool dmabuf = true; // v4l2: export buffers as DMABUF where the driver can
    std::string mjpg_decode = "BGR"; // BGR | GREY: what MJPG frames are decoded to
    int reconnect_initial_ms = 100; // first delay before re-opening a lost device
    int reconnect_max_ms = 5000; // the delay doubles up to this
    std::string stereo = "none"; // none | pair | side_by_side
    std::string device_right; // stereo = "pair": the right camera's device
    double max_skew_ms = 5.0; // stereo = "pair": frames further apart are not a pair
    std::string libcamera_id; // libcamera: the camera's id ("" = the first one found)
    std::string calibration; // folder with cam0/sensor.yaml (and cam1/): replaces the camera's own calibration
    bool operator==(const CameraConfig&) const = default;
};

struct ReplayConfig {
    bool realtime = false; // pace frames at their recorded timestamps
    bool loop = false; // start again at the end
    int64_t max_frames = 0; // 0: all
    std::string on_error = "skip"; // skip | fail: what a corrupt frame or index line does
    bool preload = false; // decode the whole input into memory before starting
    int detect_delay_frames = 2; // slow-stage results arrive exactly this many frames late
    bool operator==(const ReplayConfig&) const = default;
};

struct RecordConfig {
    std::string output; // folder of the ASL recording
    int64_t frames = 0; // 0: until stopped
    bool fsync = false; // fsync each image and the index (power-loss safety, slower)
    bool operator==(const RecordConfig&) const = default;
};

struct MonitorConfig {
    int dark_level = 8;
    int bright_level = 247;
    int tile_px = 32;
    double min_eigenvalue = 100.0;
    int texture_every = 5; // run the texture measure on every n-th frame
    bool operator==(const MonitorConfig&) const = default;
};

struct CanConfig {
    std::string backend = "sim"; // sim | socketcan
    std::string interface = "can0";
    int bitrate = 500000;
    bool operator==(const CanConfig&) const = default;
};

struct CanopenConfig {
    int left_node = 1; // node id of the left wheel drive
    int right_node = 2;
    double counts_per_rev = 4096.0; // encoder counts per wheel revolution
    int sync_period_ms = 10;
    int heartbeat_timeout_ms = 100;
    int command_timeout_ms = 500; // no speed command for this long: quick stop
    bool operator==(const CanopenConfig&) const = default;
};

struct GpioConfig {
    std::string backend = "sim"; // sim | libgpiod
    std::string chip = "gpiochip0";
    std::string estop_line; // name or offset of the e-stop input, empty: none
    bool estop_active_low = true;
    std::string reset_line; // name or offset of the operator's reset button, empty: none
    bool reset_active_low = true;
    std::string projector_line; // name or offset of the projector-enable output (sar mode), empty: none
    bool projector_active_low = false;
    std::string panorama_line; // name or offset of the panorama capture button (panorama mode), empty: none
    bool panorama_active_low = true;
    bool operator==(const GpioConfig&) const = default;
};

struct SarConfig {
    std::string object; // image of the planar object
    int features = 500;
    int min_tracked = 40;
    int detect_every = 10;
    int interval_frames = 100; // adaptive threshold update interval
    std::string threshold_method = "otsu"; // otsu | intermodes | isodata | moments | percentile
    double object_width_m = 0.3; // printed width of the object image
    std::string content; // image projected onto the object; empty: the object image
    std::string camera_calibration; // camera_matrix + distortion_coefficients YAML; empty: the camera's own
    std::string projector_calibration; // projector_matrix, size and T_proj_from_cam YAML; empty: at the camera
    int max_features = 600; // scene features tracked at most
    int lk_window_px = 11;
    int verified_points = 600; // model corners a detection verifies by LK and NCC (0: ORB matches only)
    int lk_levels = 3;
    double duplicate_px = 4.0; // a detected feature this close to a tracked one is a duplicate
    int detect_delay_frames = 2; // deterministic replay: detection results arrive this many frames late
    bool operator==(const SarConfig&) const = default;
};

struct PanoramaConfig {
    int capture_every = 0; // replay: a capture every this many frames (0: only on a command or the button)
    std::string output; // PNG the mosaic is written to after every blend; empty: none
    int blend_delay_frames = 3; // deterministic replay: a blend takes effect this many frames after its capture
    int max_canvas_side = 8192;
    int bands = 5;
    std::string seam = "dp"; // dp | voronoi | graphcut
    bool gain_compensation = true;
    double max_overlap_residual = 20.0;
    int preview_width = 1280;
    int preview_height = 720;
    bool operator==(const PanoramaConfig&) const = default;
};

struct DisplayConfig {
    std::string backend = "auto"; // auto | file | drm | none (auto: file in replay, drm otherwise)
    std::string file = "/tmp/ocellus-projector.png"; // file display: PNG path, "{n}" numbers the frames
    std::string device; // drm: "/dev/dri/card0"; empty: the first card with a connected connector
    std::string connector; // drm: connector name; empty: the first connected one
    std::string mode; // drm: "WxH" or "WxH@Hz"; empty: the preferred mode
    bool operator==(const DisplayConfig&) const = default;
};

struct AgvConfig {
    int max_disparity = 112;
    int census_width = 9;
    int census_height = 7;
    std::string aggregation = "sgm4"; // wta | sgm4 | sgm8
    int p1 = 10;
    int p2 = 120;
    double camera_height_m = 0.8;
    double camera_tilt_deg = 10.0;
    double corridor_width_m = 0.8;
    double ttc_slow_s = 3.0;
    double ttc_stop_s = 1.0;
    int uniqueness_percent = 0;
    bool lr_check = true;
    int speckle_window_px = 200; // disparity islands smaller than this are invalidated; 0 off
    double speckle_range_px = 1.0; // neighbours within this disparity difference form one island
    bool half_resolution = false;
    bool row_range = false; // the paper's row-dependent disparity range (clips near walls, see config.cpp)
    double max_object_height_m = 0.3; // row range: tallest thing near the vehicle, below the camera
    double min_obstacle_height_m = 0.10;
    double stop_distance_m = 0.4;
    bool interleave = true; // landmarks (frame A) and lines (frame B) on alternate frames
    std::string landmarks; // "id:x,y,z,facing_deg[,floor]; ..." in the map frame
    std::string lines; // "x1,y1,x2,y2; ..." painted floor lines, axis-parallel
    double start_x_m = 0.0; // initial pose in the map
    double start_y_m = 0.0;
    double start_yaw_deg = 0.0;
    double speed_mps = 0.5; // cruise speed command
    double slow_speed_mps = 0.2; // after a slow-down command
    double wheel_radius_m = 0.1;
    double track_m = 0.5; // distance between the wheels
    double wheel_acceleration_radps2 = 20.0;
    double wheel_quick_stop_radps2 = 60.0;
    int64_t sim_estop_frame = -1; // simulation: press the e-stop at this frame (-1: never)
    bool operator==(const AgvConfig&) const = default;
};

struct HeadConfig {
    std::string bind_address = "127.0.0.1";
    int udp_port = 7411;
    bool home_at_start = true;
    std::string joints; // overrides of the ISR joint table (algorithms/head/head_model.h parse_joints)
    double focal_px = 500.0; // tracking camera focal length, pixels
    double pursuit_gain = 10.0; // 1/s
    double saccade_threshold_deg = 5.0;
    double command_latency_ms = 4.0; // command to motion, on top of the measured capture-to-command time
    int64_t sim_estop_frame = -1; // simulation: press the e-stop at this frame (-1: never)
    double calib_pan_deg = 20.0; // `ocellus calibrate rotation`: eye pan sweep, +- degrees
    double calib_tilt_deg = 15.0; // and eye tilt sweep
    int calib_pan_views = 5; // views per row
    int calib_tilt_views = 4; // rows
    std::string calib_output; // calibration YAML written by `ocellus calibrate rotation` ("": none)
    double left_oca_mm = 0.0; // lens position with the centre of projection on the eye's rotation centre
    double right_oca_mm = 0.0;
    double oca_probe_mm = 8.0; // `ocellus calibrate oca`: first samples this far either side of the start
    double oca_tolerance_mm = 0.5; // stop when the estimate moves less than this
    int oca_max_sweeps = 7; // rotation sweeps in all (the check at the result not counted)
    std::string switch_inputs = "sim"; // sim: from the simulated drives | gpio: read from GPIO lines
    std::string limit_lines; // "joint:negative_line,positive_line; ..." limit switches on GPIO
    bool switches_active_low = true; // home and limit switch lines read 0 when the switch is closed
    std::string lens_model; // zoom/focus model file for the camera model at run time ("": none)
    std::string target = "template"; // template | sar | mot: what the gaze follows
    int target_id = 0; // mot: the track followed, 0 = the oldest, held until it is lost
    bool operator==(const HeadConfig&) const = default;
};

struct SlamConfig {
    double sigma_u_px = 0.5;
    double sigma_v_px = 0.5;
    double sigma_d_px = 0.3;
    double depth_std_max_m = 0.1;
    double gate_sigma = 0.8;
    double accept_fraction = 0.8;
    bool first_estimate_jacobians = true; // FEJ-EKF: linearise at each landmark's first estimate
    int features = 100;
    std::string method = "slam3d"; // odometry | slam3d_batch | slam3d | slam3d_loop
    std::string matcher = "census"; // census | sgbm: the dense disparity sampled at each feature
    int max_disparity = 64; // disparity search range, pixels (a multiple of 16)
    int init_frames = 3; // delayed initialisation: frames a feature is tracked before it becomes a landmark
    int max_landmarks = 400;
    double max_depth_m = 10.0; // farther features are not used
    double odometry_sigma_v_mps = 0.045; // odometry noise per step: standard deviation of V
    double odometry_sigma_omega_radps = 0.045; // and of omega
    double loop_bound_m = 0.75; // loop closure: hypotheses within this (plus 3 sigma) of the new feature
    double loop_max_dissimilarity = 10.0; // loop closure: KLT dissimilarity (mean absolute grey difference)
    int loop_min_unseen_frames = 40; // loop closure: a landmark is old after this many frames unseen
    int retire_after = 3; // map management: observations before a landmark can be retired (0: never)
    double retire_rejected_fraction = 0.2; // retired when the validation left out more than this share
    int recycle_unseen_frames = 40; // map management: a full map reuses landmarks unseen this long (0: never)
    std::string output_dir = "/var/lib/ocellus/slam"; // trajectory, landmark map and grid are written here at stop
    double grid_resolution_m = 0.05; // occupancy grid cell size
    double grid_size_m = 20.0; // occupancy grid side, centred on the start pose
    bool operator==(const SlamConfig&) const = default;
};

struct MotConfig {
    std::string detector = "hog"; // hog | cascade | file
    std::string detections; // det.txt when detector = "file"
    int particles = 100;
    std::string association = "nearest"; // nearest | hungarian
    int histogram_bins = 10;
    double lambda = 20.0;
    int detect_every = 1; // run the detector on every n-th frame
    double detect_scale = 1.0; // resize before detection (above 1: smaller people)
    std::string ground_homography; // image -> ground, "h11,...,h33"; empty: the image plane
    bool motion_compensation = false; // follow a panning camera (background homography frame to frame)
    // Dynamics and gating, in ground units (the homography's; pixels without one).
    double dynamics_sigma = 4.0; // process noise per frame
    double damping = 1.0; // AR(2): A = (1 + damping) I, B = -damping I; 1: constant velocity, 0: random walk
    double detection_sigma = 3.0; // spread of the detection-driven proposal
    double detection_likelihood_px = 3.0; // the detection's foot point as an observation, image pixels (0: off)
    double gate = 30.0; // association gate
    double max_spread = 40.0; // a track whose particles spread wider is removed
    int max_missed_frames = 15; // a track without a detection for longer is removed
    int max_occluded_frames = 60; // frames hidden behind a nearer track do not count, up to this many
    double birth_max_iou = 0.3; // a detection no track takes starts one when it overlaps every track's box less
    int confirm_frames = 3; // a new track is reported once detected on this many detector runs in a row
    bool operator==(const MotConfig&) const = default;
};

struct HttpConfig {
    bool enabled = false; // serve the operator surface (status page, stream, metrics, API)
    std::string bind_address = "127.0.0.1";
    int port = 8080;
    std::string token; // control endpoints need it; empty: control endpoints are refused
    int max_connections = 64; // server threads = simultaneous connections (streams included)
    int max_request_bytes = 16384; // request line + headers + body
    double stream_fps = 10.0; // preview frames encoded per second (all clients share them)
    int jpeg_quality = 80;
    std::string record_dir = "/var/lib/ocellus/recordings"; // POST /api/record/start writes below it
    bool operator==(const HttpConfig&) const = default;
};

struct Config {
    std::string path; // the file it was read from ("" for defaults)
    GeneralConfig general;
    CameraConfig camera;
    ReplayConfig replay;
    RecordConfig record;
    MonitorConfig monitor;
    CanConfig can;
    CanopenConfig canopen;
    GpioConfig gpio;
    SarConfig sar;
    PanoramaConfig panorama;
    AgvConfig agv;
    HeadConfig head;
    SlamConfig slam;
    MotConfig mot;
    HttpConfig http;
    DisplayConfig display;
    bool operator==(const Config&) const = default;
};

struct ConfigError {
    std::string file;
    int line = 0; // 1-based, 0 when the error is not tied to a line
    int column = 0;
    std::string key; // dotted key path, e.g. "camera.width"
    std::string message;

    // "file:line:column: key: message", the form editors and CI logs understand.
    std::string to_string() const;
};

// Parses and validates `path`. Keys the file leaves out take their defaults (not the values already in
// `out`). Relative paths in the file are resolved against the file's folder. On failure returns false
// and appends every error found (not only the first) to `errors`; `out` is then unchanged. Never
// throws. `out` or `errors` may be null (to only validate, or to ignore the messages).
bool load_config(const std::string& path, Config* out, std::vector<ConfigError>* errors);

// The same from text in memory (`name` is used in messages and to resolve relative paths).
bool parse_config(std::string_view text, const std::string& name, Config* out, std::vector<ConfigError>* errors);

// Markdown table of every key: name, type, default, range or choices, meaning; then the constraints
// between keys.
std::string config_reference_markdown();

// A complete TOML file setting every key to its default, each with its one-line meaning as a comment.
std::string config_defaults_toml();

} // namespace ocellus
