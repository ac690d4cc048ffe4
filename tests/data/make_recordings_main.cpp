// ocellus-make-recordings [out-dir [opencv-doc-data-dir]]: re-creates the bundled recordings.
// Default out-dir is the current folder; run it as
//   ocellus-make-recordings tests/data/recordings
// after removing tests/data/recordings/default, .../stereo, .../agv, .../slam and .../sar, then commit
// the result.
//
// ocellus-make-recordings --agv WIDTHxHEIGHT DIR: the agv recording alone at another size (e.g. 640x480
// for frame-rate measurements), into DIR (which may not exist yet).
#include "make_recordings.h"

#include <cstdio>
#include <string>

int main(int argc, char** argv)
{
    std::string why;
    if (argc > 1 && std::string(argv[1]) == "--agv") {
        int width = 0;
        int height = 0;
        if (argc != 4 || std::sscanf(argv[2], "%dx%d", &width, &height) != 2 || width < 64 || height < 48) {
            std::fprintf(stderr, "usage: ocellus-make-recordings --agv WIDTHxHEIGHT DIR\n");
            return 2;
        }
        if (!ocellus::testdata::make_agv_recording(argv[3], width, height, &why)) {
            std::fprintf(stderr, "ocellus-make-recordings: %s\n", why.c_str());
            return 1;
        }
        return 0;
    }
    const std::string out = argc > 1 ? argv[1] : ".";
    const std::string data = argc > 2 ? argv[2] : ocellus::testdata::kOpenCvDocData;
    if (!ocellus::testdata::make_recordings(data, out, &why)) {
        std::fprintf(stderr, "ocellus-make-recordings: %s\n", why.c_str());
        return 1;
    }
    return 0;
}
