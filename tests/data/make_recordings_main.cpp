// ocellus-make-recordings [out-dir [opencv-doc-data-dir]]: re-creates the bundled recordings.
// Default out-dir is the current folder; run it as
//   ocellus-make-recordings tests/data/recordings
// after removing tests/data/recordings/default and .../stereo, then commit the result.
#include "make_recordings.h"

#include <cstdio>
#include <string>

int main(int argc, char** argv)
{
    const std::string out = argc > 1 ? argv[1] : ".";
    const std::string data = argc > 2 ? argv[2] : ocellus::testdata::kOpenCvDocData;
    std::string why;
    if (!ocellus::testdata::make_recordings(data, out, &why)) {
        std::fprintf(stderr, "ocellus-make-recordings: %s\n", why.c_str());
        return 1;
    }
    return 0;
}
