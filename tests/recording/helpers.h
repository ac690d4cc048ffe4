#pragma once
// Small helpers shared by the recording tests: temporary folders, file edits, a skip for absent data.

#include <doctest/doctest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace ocellus::test {

namespace fs = std::filesystem;

inline const std::string kRecordings = std::string(OCELLUS_TEST_DATA) + "/recordings";
inline const std::string kOpenCvData = "/usr/share/doc/opencv-doc/examples/data";

// A fresh folder under $TMPDIR, removed with everything in it when the object goes.
class TempDir {
public:
    TempDir()
    {
        const char* base = std::getenv("TMPDIR");
        std::string templ = std::string(base != nullptr ? base : "/tmp") + "/ocellus-test-XXXXXX";
        std::vector<char> buf(templ.begin(), templ.end());
        buf.push_back('\0');
        REQUIRE(::mkdtemp(buf.data()) != nullptr);
        path_ = buf.data();
    }
    ~TempDir()
    {
        std::error_code ec;
        fs::remove_all(path_, ec);
    }
    TempDir(const TempDir&) = delete;
    TempDir& operator=(const TempDir&) = delete;
    const std::string& path() const { return path_; }
    std::string operator/(const std::string& child) const { return path_ + "/" + child; }

private:
    std::string path_;
};

inline std::string read_file(const std::string& path)
{
    std::ifstream f(path, std::ios::binary);
    std::ostringstream s;
    s << f.rdbuf();
    return s.str();
}

inline void write_file(const std::string& path, const std::string& text)
{
    std::ofstream f(path, std::ios::binary | std::ios::trunc);
    f << text;
    REQUIRE(f.good());
}

inline std::vector<std::string> lines_of(const std::string& text)
{
    std::vector<std::string> lines;
    std::istringstream s(text);
    std::string line;
    while (std::getline(s, line)) {
        lines.push_back(line);
    }
    return lines;
}

inline std::string join_lines(const std::vector<std::string>& lines, const char* eol = "\n")
{
    std::string out;
    for (const std::string& l : lines) {
        out += l;
        out += eol;
    }
    return out;
}

// Copies a bundled recording into `dir`/name and returns its path.
inline std::string copy_recording(const std::string& name, const TempDir& dir)
{
    const std::string to = dir / name;
    fs::copy(kRecordings + "/" + name, to, fs::copy_options::recursive);
    return to;
}

// Exits with ctest's skip code when opencv-doc's sample data is absent.
inline void require_opencv_doc()
{
    if (!fs::exists(kOpenCvData + "/vtest.avi") || !fs::exists(kOpenCvData + "/left01.jpg")) {
        std::fprintf(stderr, "skipped: %s (opencv-doc) is not installed\n", kOpenCvData.c_str());
        std::_Exit(77);
    }
}

} // namespace ocellus::test
