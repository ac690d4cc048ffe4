// Guest test for the amd64 VM: the DRM display against a real KMS driver, bochs-drm on QEMU's standard
// VGA (`-vga std`).
//
//   test_drm_bochs [--device /dev/dri/card0] [--mode 1024x768] [--expect FILE.ppm]
//                  [--hold-file PATH | --hold-ms N]
//   test_drm_bochs --pattern-only WxH --expect FILE.ppm
//
// Opens the display (mode set), shows a GREY frame and then the XRGB8888 test pattern (display.h,
// fill_test_pattern) with page flips, prints "OCELLUS-DRM-SHOWN <w>x<h>" once the pattern is on screen,
// and keeps it there until PATH exists, N ms passed, or SIGUSR1/SIGTERM/SIGINT arrives (default: a
// signal, at most 60 s). --expect writes the image a QEMU monitor `screendump` (binary PPM, P6) of the
// guest display must equal, byte for byte after the header; with --pattern-only it writes that image for
// a WxH mode and exits without touching a device (so the host can make it). Exits 0 on success, 1 on a
// failure, 77 when there is no DRM device (the harness reports that as skipped).

#include "display/drm_display.h"

#include <system_error>

#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <glob.h>
#include <memory>
#include <string>
#include <unistd.h>
#include <vector>

using namespace ocellus;

namespace {

constexpr int kSkip = 77;
constexpr int kDefaultHoldMs = 60'000;
constexpr int kPollMs = 20;

std::string errno_text(int err)
{
    return std::generic_category().message(err); // thread-safe, unlike strerror()
}

bool any_drm_device()
{
    glob_t found {};
    const bool any = glob("/dev/dri/card*", 0, nullptr, &found) == 0 && found.gl_pathc > 0;
    globfree(&found);
    return any;
}

bool write_ppm(const std::string& path, const std::vector<uint8_t>& xrgb, int width, int height)
{
    FILE* file = std::fopen(path.c_str(), "wb");
    if (file == nullptr) {
        return false;
    }
    std::fprintf(file, "P6\n%d %d\n255\n", width, height);
    std::vector<uint8_t> rgb(static_cast<size_t>(width) * 3);
    bool ok = true;
    for (int y = 0; y < height && ok; ++y) {
        const uint8_t* row = xrgb.data() + static_cast<size_t>(y) * static_cast<size_t>(width) * 4;
        for (int x = 0; x < width; ++x) {
            rgb[static_cast<size_t>(x) * 3 + 0] = row[x * 4 + 2];
            rgb[static_cast<size_t>(x) * 3 + 1] = row[x * 4 + 1];
            rgb[static_cast<size_t>(x) * 3 + 2] = row[x * 4 + 0];
        }
        ok = std::fwrite(rgb.data(), 1, rgb.size(), file) == rgb.size();
    }
    return std::fclose(file) == 0 && ok;
}

int64_t now_ms()
{
    timespec ts {};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<int64_t>(ts.tv_sec) * 1000 + ts.tv_nsec / 1'000'000;
}

} // namespace

int main(int argc, char** argv)
{
    DrmDisplayOptions options;
    std::string expect;
    std::string hold_file;
    int hold_ms = -1;
    std::string pattern_only;
    for (int i = 1; i < argc; ++i) {
        const std::string arg = argv[i];
        const bool has_value = i + 1 < argc;
        if (arg == "--device" && has_value) {
            options.device = argv[++i];
        } else if (arg == "--mode" && has_value) {
            options.mode = argv[++i];
        } else if (arg == "--expect" && has_value) {
            expect = argv[++i];
        } else if (arg == "--hold-file" && has_value) {
            hold_file = argv[++i];
        } else if (arg == "--pattern-only" && has_value) {
            pattern_only = argv[++i];
        } else if (arg == "--hold-ms" && has_value) {
            hold_ms = std::atoi(argv[++i]);
        } else {
            std::fprintf(stderr, "test_drm_bochs: unknown or incomplete argument '%s'\n", arg.c_str());
            return 2;
        }
    }
    if (!pattern_only.empty()) {
        int width = 0;
        int height = 0;
        if (std::sscanf(pattern_only.c_str(), "%dx%d", &width, &height) != 2 || width <= 0 || height <= 0 ||
            expect.empty()) {
            std::fprintf(stderr, "test_drm_bochs: --pattern-only wants WxH (got '%s') and --expect FILE\n",
                pattern_only.c_str());
            return 2;
        }
        std::vector<uint8_t> pattern(static_cast<size_t>(width) * static_cast<size_t>(height) * 4);
        fill_test_pattern(pattern.data(), width * 4, width, height);
        return write_ppm(expect, pattern, width, height) ? 0 : 1;
    }
    if (options.device.empty() ? !any_drm_device() : access(options.device.c_str(), F_OK) != 0) {
        std::printf("skipped: no DRM device\n");
        return kSkip;
    }

    // Block the hold signals before anything else so none is lost while the pattern goes up.
    sigset_t hold_signals;
    sigemptyset(&hold_signals);
    sigaddset(&hold_signals, SIGUSR1);
    sigaddset(&hold_signals, SIGTERM);
    sigaddset(&hold_signals, SIGINT);
    sigprocmask(SIG_BLOCK, &hold_signals, nullptr);

    std::unique_ptr<Display> display;
    std::string why;
    const int64_t t0 = now_ms();
    if (int err = open_drm_display(options, display, &why); err < 0) {
        std::printf("FAIL: open: %s (%s)\n", why.c_str(), errno_text(-err).c_str());
        return 1;
    }
    const DisplayInfo info = display->info();
    std::printf("ok: mode set on %s: %dx%d@%d in %lld ms\n", info.name.c_str(), info.width, info.height,
        info.refresh_hz, static_cast<long long>(now_ms() - t0));

    int failures = 0;
    // A GREY frame (vertical ramp) first, so both conversions and a page flip run.
    std::vector<uint8_t> grey(static_cast<size_t>(info.width) * static_cast<size_t>(info.height));
    for (int y = 0; y < info.height; ++y) {
        std::memset(grey.data() + static_cast<size_t>(y) * static_cast<size_t>(info.width), y * 256 / info.height,
            static_cast<size_t>(info.width));
    }
    if (display->show({grey.data(), info.width, info.width, info.height, DisplayFormat::Grey8}) != 0) {
        std::printf("FAIL: show GREY: %s\n", display->last_error().c_str());
        ++failures;
    }
    std::vector<uint8_t> pattern(static_cast<size_t>(info.width) * static_cast<size_t>(info.height) * 4);
    fill_test_pattern(pattern.data(), info.width * 4, info.width, info.height);
    if (display->show({pattern.data(), info.width * 4, info.width, info.height, DisplayFormat::Xrgb8888}) != 0) {
        std::printf("FAIL: show XRGB8888: %s\n", display->last_error().c_str());
        ++failures;
    }
    const DisplayCounters c = display->counters();
    std::printf("counters: frames %llu flips %llu flip_timeouts %llu fallbacks %llu errors %llu\n",
        static_cast<unsigned long long>(c.frames), static_cast<unsigned long long>(c.flips),
        static_cast<unsigned long long>(c.flip_timeouts), static_cast<unsigned long long>(c.fallbacks),
        static_cast<unsigned long long>(c.errors));
    if (c.frames != 2) {
        std::printf("FAIL: %llu frames shown, want 2\n", static_cast<unsigned long long>(c.frames));
        ++failures;
    }
    if (!expect.empty()) {
        if (write_ppm(expect, pattern, info.width, info.height)) {
            std::printf("ok: expected screen written to %s\n", expect.c_str());
        } else {
            std::printf("FAIL: cannot write %s: %s\n", expect.c_str(), errno_text(errno).c_str());
            ++failures;
        }
    }
    std::printf("OCELLUS-DRM-SHOWN %dx%d\n", info.width, info.height);
    std::fflush(stdout);

    // Hold the pattern on screen for the screendump.
    const int64_t until = now_ms() + (hold_ms >= 0 ? hold_ms : kDefaultHoldMs);
    for (;;) {
        if (!hold_file.empty() && access(hold_file.c_str(), F_OK) == 0) {
            break;
        }
        const int64_t left = until - now_ms();
        if (left <= 0) {
            break;
        }
        const timespec wait {0, static_cast<long>(std::min<int64_t>(left, kPollMs)) * 1'000'000};
        if (sigtimedwait(&hold_signals, nullptr, &wait) > 0) {
            break;
        }
    }
    display->close();
    std::printf("%s: %d failure(s)\n", failures == 0 ? "PASS" : "FAIL", failures);
    return failures == 0 ? 0 : 1;
}
