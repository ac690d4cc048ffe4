// Calibration files (OpenCV FileStorage YAML) as Ocellus opens them: the subset check, then OpenCV's
// reader on what passed it, then the nodes the readers use. Must end (no hang), must not crash.

#include "core/yaml_subset.h"

#include <opencv2/core.hpp>

#include <cstddef>
#include <cstdint>
#include <exception>
#include <string>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, std::size_t size)
{
    cv::FileStorage fs;
    std::string why;
    try {
        if (ocellus::yaml::open_storage_text(std::string(reinterpret_cast<const char*>(data), size), "fuzz.yaml",
                &fs, &why)) {
            cv::Mat K;
            fs["camera_matrix"] >> K;
            (void)fs["image_width"].isInt();
            cv::Mat T; // the projector calibration's nodes (calib/projector_calib.h)
            fs["T_proj_from_cam"] >> T;
            for (const cv::FileNode& n : fs["poses"]) {
                (void)static_cast<std::string>(n);
            }
        }
    } catch (const std::exception&) {
        // a value OpenCV cannot convert: the readers catch this (std::exception) and name the file
    }
    return 0;
}
