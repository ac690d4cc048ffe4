#pragma once
// Intrinsics of a motorised zoom lens as functions of the zoom and focus motor positions (Batista et
// al., section 1 and 3: "bivariate cubic polynomials ... a least square fit of the model to collected
// data"). Each of fx, fy, cx, cy, k1 is p(z, f) = sum over a + b <= 3 of c_ab z^a f^b (10 terms) in
// motor positions mapped to [-1, 1] over the calibrated range (for conditioning), fitted by linear
// least squares (column-pivoted QR) to calibrations taken at several (zoom, focus) settings. For real
// time use, ZoomFocusLut tabulates the model on a regular grid at configure() and looks up by bilinear
// interpolation without allocating. Both are stored in OpenCV FileStorage YAML next to the calibration.
// Limits: positions outside the fitted range are clamped to it (a cubic extrapolates badly); a fit
// needs at least 10 well spread settings.

#include "calib/rotation_calib.h"

#include <array>
#include <string>
#include <vector>

namespace ocellus::calib {

constexpr int kZoomFocusTerms = 10;
constexpr int kZoomFocusFields = 5; // fx, fy, cx, cy, k1

struct ZoomFocusSample {
    double zoom = 0; // motor position (counts or any unit, as long as it is consistent)
    double focus = 0;
    Intrinsics intrinsics;
};

struct ZoomFocusModel {
    double zoom_min = 0;
    double zoom_max = 1;
    double focus_min = 0;
    double focus_max = 1;
    std::array<std::array<double, kZoomFocusTerms>, kZoomFocusFields> coefficients{};
    double rms_fx_px = 0; // fit residuals
    double rms_cx_px = 0;

    bool valid(std::string* why) const;
    Intrinsics evaluate(double zoom, double focus) const;
};

bool fit_zoom_focus(const std::vector<ZoomFocusSample>& samples, ZoomFocusModel* out, std::string* why);
bool write_zoom_focus_yaml(const std::string& path, const ZoomFocusModel& m, std::string* why);
bool read_zoom_focus_yaml(const std::string& path, ZoomFocusModel* m, std::string* why);

class ZoomFocusLut {
public:
    bool configure(const ZoomFocusModel& m, int zoom_steps, int focus_steps, std::string* why);
    Intrinsics lookup(double zoom, double focus) const; // no allocation

private:
    ZoomFocusModel model_;
    // Index of grid cell (zoom step iz, focus step jf) in table_.
    std::size_t cell(int iz, int jf) const
    {
        return static_cast<std::size_t>(iz) * static_cast<std::size_t>(nf_) + static_cast<std::size_t>(jf);
    }
    int nz_ = 0;
    int nf_ = 0;
    std::vector<std::array<double, kZoomFocusFields>> table_; // nz_ x nf_, zoom-major
};

} // namespace ocellus::calib
