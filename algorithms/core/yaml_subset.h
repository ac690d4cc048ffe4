#pragma once
// A strict reader of the subset of YAML that camera files are written in: EuRoC's and Ocellus's
// sensor.yaml, OpenCV FileStorage calibration files and ROS camera_info. It exists because OpenCV 4.6's
// own YAML parser spins without end on some malformed documents (found by fuzzing), and a corrupt file
// on a robot must give an error naming the file, the line and the fault, never a hang.
//
// The subset: top-level "key: value" lines; a value is a plain or quoted scalar, a [flow, list] of
// scalars (it may span lines), or, after a bare "key:" or a tag ("key: !!opencv-matrix"), a mapping of
// more indented "key: value" lines (one level). Comments, blank lines, "%" directives, "---" and "..."
// are skipped. Anything else (block lists, flow mappings, deeper nesting, tabs in the indentation,
// duplicate keys, an unclosed list or quote) is an error.

#include <opencv2/core/persistence.hpp>

#include <string>
#include <string_view>
#include <vector>

namespace ocellus::yaml {

struct Entry;
using Map = std::vector<Entry>;

struct Value {
    enum class Kind : unsigned char { Scalar, List, Mapping } kind = Kind::Scalar;
    std::string scalar;
    std::vector<std::string> items; // a list's scalars
    Map map; // a mapping's entries, in file order
    std::string tag; // a mapping's tag ("!!opencv-matrix"), empty when none
};

struct Entry {
    std::string key;
    Value value;
};

// Parses `text`; false with "line N: what" in *why.
bool parse(std::string_view text, Map* root, std::string* why);

// The value of `key` in `map`, nullptr when absent.
const Value* find(const Map& map, std::string_view key);

// Reads the file at `path` (at most `max_bytes`) and checks that it is in the subset, so that it can
// be handed to cv::FileStorage (READ | MEMORY): a mapping, no NUL, and every tagged mapping an
// `!!opencv-matrix` whose data holds exactly rows x cols x channels numbers (so that OpenCV allocates
// only what the file holds). False with the reason, naming the file and the line or key.
bool read_checked(const std::string& path, std::size_t max_bytes, std::string* text, std::string* why);

// cv::FileStorage of the YAML file at `path` (at most 4 MiB) once read_checked() accepted it: the way
// Ocellus opens calibration files, so that a mangled one is an error rather than a hang in OpenCV.
// False with the reason; OpenCV may still throw cv::Exception on values it cannot convert.
bool open_file_storage(const std::string& path, cv::FileStorage* fs, std::string* why);
// The same for a document in memory; `name` (a path) prefixes the reasons.
bool open_storage_text(std::string text, const std::string& name, cv::FileStorage* fs, std::string* why);

} // namespace ocellus::yaml
