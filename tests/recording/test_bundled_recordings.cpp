// The committed recordings under tests/data/recordings are exactly what the generator makes today:
// text files byte for byte, images pixel for pixel (PNG bytes may differ between zlib versions).
// Skipped (exit 77) when opencv-doc, the generator's source of images, is not installed.
#include "helpers.h"
#include "make_recordings.h"

#include <doctest/doctest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <set>

using namespace ocellus::test;


// The recordings were generated on x86-64 and must match there exactly. OpenCV's NEON paths for
// warping and resizing round some pixels differently (seen: by one grey level on arm64), so other
// processors allow one level: real drift is far larger.
#if defined(__x86_64__)
constexpr double kPixelTolerance = 0.0;
#else
constexpr double kPixelTolerance = 1.0;
#endif

namespace {

std::set<std::string> files_under(const std::string& root)
{
    std::set<std::string> files;
    for (const auto& e : fs::recursive_directory_iterator(root)) {
        if (e.is_regular_file()) {
            files.insert(fs::relative(e.path(), root).string());
        }
    }
    return files;
}

} // namespace

TEST_CASE("bundled recordings match the generator")
{
    require_opencv_doc();
    TempDir tmp;
    std::string why;
    REQUIRE_MESSAGE(ocellus::testdata::make_recordings(kOpenCvData, tmp.path(), &why), why);
    for (const char* name : {"default", "stereo", "agv", "slam", "sar", "panorama"}) {
        SUBCASE(name)
        {
            const std::string committed = kRecordings + "/" + name;
            const std::string fresh = tmp / name;
            const std::set<std::string> files = files_under(committed);
            CHECK(files == files_under(fresh));
            CHECK(files.size() > 20);
            for (const std::string& f : files) {
                INFO(name << "/" << f << " differs from the generator's: re-generate and review");
                if (f.size() > 4 && f.compare(f.size() - 4, 4, ".png") == 0) {
                    const cv::Mat a = cv::imread(committed + "/" + f, cv::IMREAD_UNCHANGED);
                    const cv::Mat b = cv::imread(fresh + "/" + f, cv::IMREAD_UNCHANGED);
                    REQUIRE(!a.empty());
                    REQUIRE(!b.empty());
                    CHECK(a.size() == b.size());
                    CHECK(a.type() == b.type());
                    CHECK(cv::norm(a, b, cv::NORM_INF) <= kPixelTolerance);
                } else {
                    CHECK(read_file(committed + "/" + f) == read_file(fresh + "/" + f));
                }
            }
        }
    }
}
